//! Every lint firing and not firing, suppression comments, and the paper's
//! rewards: exactly the findings that describe them, and nothing else.

use rewardc_analysis::{lint, lint_with, LintConfig};
use rewardc_diagnostics::{render_human, Code, Diagnostic, Severity, SourceFile};
use std::path::Path;

fn compile(
    src: &str,
) -> (
    rewardc_syntax::ast::File,
    rewardc_check::Checked,
    SourceFile,
) {
    let source = SourceFile::new("test.reward", src);
    let file = rewardc_syntax::parse(src)
        .unwrap_or_else(|d| panic!("does not parse: {}", render_human(&d, &source)));
    let checked = rewardc_check::check(&file, &source).unwrap_or_else(|ds| {
        panic!(
            "does not check:\n{}",
            ds.iter()
                .map(|d| render_human(d, &source))
                .collect::<String>()
        )
    });
    (file, checked, source)
}

fn diags(src: &str) -> Vec<Diagnostic> {
    let (file, checked, source) = compile(src);
    lint(&file, &checked, &source)
}

fn codes(src: &str) -> Vec<Code> {
    diags(src).iter().map(|d| d.code).collect()
}

fn only(src: &str, code: Code) -> Vec<Diagnostic> {
    diags(src).into_iter().filter(|d| d.code == code).collect()
}

fn fires(src: &str, code: Code) -> Diagnostic {
    let mut found = only(src, code);
    assert!(
        !found.is_empty(),
        "{} does not fire on:\n{src}\ngot: {:?}",
        code.name(),
        codes(src)
    );
    found.remove(0)
}

fn quiet(src: &str, code: Code) {
    let found = only(src, code);
    assert!(
        found.is_empty(),
        "{} fires on:\n{src}\n{:?}",
        code.name(),
        found.iter().map(|d| &d.message).collect::<Vec<_>>()
    );
}

/// The style every lint message follows: one line, lowercase start, no trailing period.
fn well_formed(d: &Diagnostic) {
    assert!(
        !d.message.contains('\n'),
        "multi-line message: {}",
        d.message
    );
    assert!(!d.message.ends_with('.'), "trailing period: {}", d.message);
    let first = d.message.chars().next().unwrap();
    assert!(!first.is_uppercase(), "capitalised: {}", d.message);
    assert!(
        d.primary_span().is_some(),
        "no primary label: {}",
        d.message
    );
    assert!(d.help.is_some(), "no help: {}", d.message);
}

const WORKSPACE: &str = "vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9)";

fn fetch(body: &str) -> String {
    format!(
        "reward t\ninput grip: vec3 in {WORKSPACE} from observation[0:3]\ninput achieved: vec3 in {WORKSPACE} from achieved_goal\n\
         input goal: vec3 in {WORKSPACE} from desired_goal\nsuccess dist(achieved, goal) < 0.05\nterm sparse = if success then 0 else -1\n{body}"
    )
}

fn paper(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../rewards/paper")
        .join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

// ---- dominant-term -------------------------------------------------------

#[test]
fn dominant_term_fires_on_the_papers_shaped_rewards() {
    // 10x and more is a warning; 3x to 10x the same report as a note.
    for (file, term, ratio, total, severity) in [
        ("z_priority.reward", "z_first", "7x", "-350", Severity::Note),
        (
            "axes_priority.reward",
            "axes",
            "11x",
            "-552.5",
            Severity::Warning,
        ),
        (
            "manhattan.reward",
            "manhattan",
            "8.5x",
            "-425",
            Severity::Note,
        ),
    ] {
        let d = fires(&paper(file), Code::DominantTerm);
        well_formed(&d);
        assert_eq!(d.severity, severity, "{file}");
        assert!(
            d.message.contains(&format!("term `{term}`")),
            "{}",
            d.message
        );
        assert!(
            d.message.contains("`sparse` (range [-1, 0])"),
            "{}",
            d.message
        );
        assert!(d.message.contains(&format!("by {ratio}")), "{}", d.message);
        let notes = d.notes.join("\n");
        assert!(
            notes.contains("50 steps") && notes.contains(total) && notes.contains("-50"),
            "{notes}"
        );
        assert!(
            notes.contains("the robot preferred to not move in the z-direction"),
            "{notes}"
        );
        // Both terms are labelled.
        assert_eq!(d.labels.len(), 2);
    }
    let d = fires(&paper("z_priority.reward"), Code::DominantTerm);
    assert!(d.message.contains("(range [-7, 0])"), "{}", d.message);
    assert!(
        d.notes
            .iter()
            .any(|n| n.contains("z 5.5") && n.contains("the z axis alone is 5.5x")),
        "{:?}",
        d.notes
    );
}

#[test]
fn dominant_term_is_quiet_on_small_or_unbounded_shaping() {
    quiet(&paper("vanilla.reward"), Code::DominantTerm);
    quiet(
        &fetch("term z_first = -sum(vec3(0.1, 0.1, 1) * abs(grip - goal))"),
        Code::DominantTerm,
    );
    // Without ranges nothing can be compared.
    quiet(
        "reward t\ninput grip: vec3 from observation[0:3]\ninput achieved: vec3 from achieved_goal\ninput goal: vec3 from desired_goal\n\
         success dist(achieved, goal) < 0.05\nterm sparse = if success then 0 else -1\nterm far = -100 * dist(grip, goal)",
        Code::DominantTerm,
    );
    // Without a success signal there is nothing to dominate.
    quiet(
        &format!("reward t\ninput grip: vec3 in {WORKSPACE}\nterm big = -100 * norm(grip)"),
        Code::DominantTerm,
    );
}

#[test]
fn dominant_term_threshold_is_configurable() {
    let (file, checked, source) = compile(&paper("z_priority.reward"));
    let config = LintConfig {
        dominance_note_ratio: 10.0,
        ..LintConfig::default()
    };
    let found = lint_with(&file, &checked, &source, &config);
    assert!(found.iter().all(|d| d.code != Code::DominantTerm));
    let config = LintConfig {
        dominance_ratio: 5.0,
        ..LintConfig::default()
    };
    let found = lint_with(&file, &checked, &source, &config);
    let d = found.iter().find(|d| d.code == Code::DominantTerm).unwrap();
    assert_eq!(d.severity, Severity::Warning);
    let config = LintConfig {
        episode_steps: 100,
        ..LintConfig::default()
    };
    let found = lint_with(&file, &checked, &source, &config);
    let d = found.iter().find(|d| d.code == Code::DominantTerm).unwrap();
    assert!(
        d.notes[0].contains("100 steps") && d.notes[0].contains("-700"),
        "{}",
        d.notes[0]
    );
}

// ---- positive-living-reward ------------------------------------------------

#[test]
fn positive_living_reward() {
    let d = fires(
        &fetch("param bonus = 0.1\nterm alive = bonus"),
        Code::PositiveLivingReward,
    );
    well_formed(&d);
    assert_eq!(d.message, "term `alive` pays a constant 0.1 on every step");
    fires(&fetch("term alive = 1 + 0.5"), Code::PositiveLivingReward);
    quiet(&fetch("term cost = -0.1"), Code::PositiveLivingReward);
    quiet(
        &fetch("term bonus = if success then 1 else 0"),
        Code::PositiveLivingReward,
    );
    // Positive but state-dependent: not a living reward.
    quiet(
        &fetch("term near = exp(-dist(grip, goal))"),
        Code::PositiveLivingReward,
    );
}

// ---- NaN risks ---------------------------------------------------------------

#[test]
fn sqrt_of_negative() {
    let d = fires(
        "reward t\ninput h: scalar in 0.35 .. 0.9\nterm t = sqrt(h - 0.42)",
        Code::SqrtOfNegative,
    );
    well_formed(&d);
    assert_eq!(d.message, "`sqrt` of `h - 0.42`, which can be negative");
    assert!(d.labels[0].message.contains("[-0.07"), "{:?}", d.labels);
    let d = fires("reward t\nterm t = sqrt(-1)", Code::SqrtOfNegative);
    assert!(d.message.contains("always negative"));
    let d = fires(
        &format!("reward t\ninput v: vec3 in {WORKSPACE}\nterm t = sum(sqrt(v - vec3(0, 0.5, 0)))"),
        Code::SqrtOfNegative,
    );
    assert!(d.message.ends_with("in component y"), "{}", d.message);
    quiet(
        "reward t\ninput h: scalar in 0.35 .. 0.9\nterm t = sqrt(max(h - 0.42, 0))",
        Code::SqrtOfNegative,
    );
    quiet(&fetch("term t = -dist(grip, goal)"), Code::SqrtOfNegative);
}

/// `x * x` is never negative, however `x` is spelled twice: the same
/// component, let, call or arithmetic on both sides is one value.
#[test]
fn a_square_written_twice_is_not_negative() {
    for square in [
        "s[0] * s[0] + s[1] * s[1]",
        "(s[0] - 1) * (s[0] - 1)",
        "abs(s[2]) * abs(s[2])",
        "u * u",
    ] {
        quiet(
            &format!("reward t\ninput s: vec3\nlet u = s[1] * 2\nterm t = sqrt({square})"),
            Code::SqrtOfNegative,
        );
    }
    // Two different values still multiply to anything.
    fires(
        "reward t\ninput s: vec3\nterm t = sqrt(s[0] * s[1])",
        Code::SqrtOfNegative,
    );
    fires(
        "reward t\ninput s: vec3\nterm t = sqrt((s[0] - 1) * (s[0] - 2))",
        Code::SqrtOfNegative,
    );
}

#[test]
fn asin_acos_domain() {
    let d = fires(
        "reward t\ninput c: scalar in -1 .. 1\nterm t = acos(c * 1.5)",
        Code::AsinAcosDomain,
    );
    well_formed(&d);
    assert_eq!(
        d.message,
        "`acos` of `c * 1.5`, which can be outside [-1, 1]"
    );
    assert!(
        d.labels[0].message.contains("[-1.5, 1.5]"),
        "{:?}",
        d.labels
    );
    let d = fires("reward t\nterm t = asin(2)", Code::AsinAcosDomain);
    assert!(d.message.contains("is always outside"), "{}", d.message);
    // An input without a range can be anything.
    fires(
        "reward t\ninput c: scalar\nterm t = asin(c)",
        Code::AsinAcosDomain,
    );
    let d = fires(
        "reward t\ninput v: vec3 in -1 .. 1\nterm t = sum(asin(v * vec3(1, 2, 1)))",
        Code::AsinAcosDomain,
    );
    assert!(d.message.ends_with("in component y"), "{}", d.message);
    for quiet_src in [
        "reward t\ninput c: scalar in -1 .. 1\nterm t = acos(c) + asin(c)",
        "reward t\ninput c: scalar\nterm t = acos(clamp(c, -1, 1))",
        "reward t\ninput c: scalar in -3 .. 3\nterm t = asin(c / 3) + acos(tanh(c))",
    ] {
        quiet(quiet_src, Code::AsinAcosDomain);
    }
}

#[test]
fn log_of_non_positive() {
    let d = fires(
        &fetch("term t = -log(dist(achieved, goal))"),
        Code::LogOfNonPositive,
    );
    well_formed(&d);
    assert_eq!(
        d.message,
        "`log` of `dist(achieved, goal)`, which can be zero"
    );
    let d = fires(
        "reward t\ninput x: scalar in -1 .. 1\nterm t = log(x)",
        Code::LogOfNonPositive,
    );
    assert!(d.message.ends_with("can be negative"));
    quiet(
        &fetch("term t = -log(dist(achieved, goal) + 0.01)"),
        Code::LogOfNonPositive,
    );
}

#[test]
fn division_by_zero() {
    let d = fires(
        &fetch("term t = 0.01 / dist(achieved, goal)"),
        Code::DivisionByZero,
    );
    well_formed(&d);
    assert_eq!(
        d.message,
        "division by `dist(achieved, goal)`, which can be zero"
    );
    assert!(d.labels[0].message.contains("[0, 1.213]"), "{:?}", d.labels);
    // An unranged divisor can be zero.
    fires(
        "reward t\ninput x: scalar\ninput y: scalar\nterm t = x / y",
        Code::DivisionByZero,
    );
    quiet(
        &fetch("term t = 0.01 / (dist(achieved, goal) + 0.01)"),
        Code::DivisionByZero,
    );
    quiet(
        "reward t\ninput x: scalar\nterm t = x / 2",
        Code::DivisionByZero,
    );
}

/// The NaN-risk lints name the lanes of any width: `x y z` on a vec3, indices
/// elsewhere (a vec4 divisor once indexed past `x y z` and panicked; found by
/// the libFuzzer campaign, `regressions/parse_bytes/lanes-past-z`).
#[test]
fn nan_risk_lanes_of_any_width() {
    let d = fires(
        "reward t\ninput v: vec4 in 1 .. 2\nterm t = sum(1 / (v - vec4(1.5, 1.5, 1.5, 0)))",
        Code::DivisionByZero,
    );
    well_formed(&d);
    assert!(
        d.message.ends_with("in components [0], [1] and [2]"),
        "{}",
        d.message
    );
    let d = fires(
        "reward t\ninput v: vec4 in 1 .. 2\nterm t = sum(sqrt(v - vec4(0, 0, 0, 1.5)))",
        Code::SqrtOfNegative,
    );
    assert!(d.message.ends_with("in component [3]"), "{}", d.message);
    let d = fires(
        "reward t\ninput v: vec[7]\nterm t = sum(log(v))",
        Code::LogOfNonPositive,
    );
    assert!(d.message.ends_with("in every component"), "{}", d.message);
    let d = fires(
        "reward t\ninput v: vec2 in 1 .. 2\nterm t = sum(1 / (v - vec2(0, 1.5)))",
        Code::DivisionByZero,
    );
    assert!(d.message.ends_with("in component [1]"), "{}", d.message);
    let d = fires(
        &format!(
            "reward t\ninput v: vec3 in {WORKSPACE}\nterm t = sum(sqrt(v - vec3(1.2, 0.5, 0)))"
        ),
        Code::SqrtOfNegative,
    );
    assert!(
        d.message.ends_with("in components x and y"),
        "{}",
        d.message
    );
}

#[test]
fn nan_power() {
    let d = fires(
        "reward t\ninput h: scalar in 0.35 .. 0.9\nterm t = -(h - 0.6) ^ 0.5",
        Code::NanPower,
    );
    well_formed(&d);
    assert_eq!(
        d.message,
        "`(h - 0.6) ^ 0.5` can be NaN: the base can be negative and the exponent is not an integer"
    );
    assert_eq!(
        d.help.as_deref(),
        Some("raise a non-negative base, e.g. `abs(h - 0.6) ^ 0.5` or `max(h - 0.6, 0) ^ 0.5`")
    );
    fires(
        "reward t\ninput x: scalar in -1 .. 1\ninput y: scalar in 1 .. 3\nterm t = x ^ y",
        Code::NanPower,
    );
    // Integer exponents of negative bases are fine.
    quiet(
        "reward t\ninput x: scalar in -1 .. 1\nterm t = x ^ 2 + x ^ 3 + x ^ -2",
        Code::NanPower,
    );
    quiet(
        "reward t\ninput h: scalar in 0.35 .. 0.9\nterm t = -abs(h - 0.6) ^ 0.5",
        Code::NanPower,
    );
}

// ---- success ---------------------------------------------------------------------

#[test]
fn success_impossible_and_certain() {
    let src = |cond: &str| {
        format!(
            "reward t\ninput achieved: vec3 in {WORKSPACE} from achieved_goal\ninput goal: vec3 in {WORKSPACE} from desired_goal\n\
             param threshold = 0.05\nsuccess {cond}\nterm sparse = if success then 0 else -1"
        )
    };
    let d = fires(&src("dist(achieved, goal) > 5"), Code::SuccessImpossible);
    well_formed(&d);
    assert_eq!(
        d.message,
        "`success` is never true within the declared ranges"
    );
    assert!(
        d.notes
            .iter()
            .any(|n| n.contains("`dist(achieved, goal)` is in [0, 1.213]")),
        "{:?}",
        d.notes
    );
    quiet(&src("dist(achieved, goal) > 5"), Code::SuccessCertain);
    let d = fires(
        &src("dist(achieved, goal) < threshold * 100"),
        Code::SuccessCertain,
    );
    well_formed(&d);
    assert!(
        d.notes
            .iter()
            .any(|n| n.contains("default params (`threshold` = 0.05)")),
        "{:?}",
        d.notes
    );
    for ok in [
        "dist(achieved, goal) < threshold",
        "achieved.z > 0.5 and goal.z > 0.5",
    ] {
        quiet(&src(ok), Code::SuccessImpossible);
        quiet(&src(ok), Code::SuccessCertain);
    }
    // Unranged inputs: anything is possible.
    quiet(
        "reward t\ninput x: scalar\nsuccess x > 1e300\nterm t = if success then 1 else 0",
        Code::SuccessImpossible,
    );
}

#[test]
fn constant_condition() {
    let d = fires(
        "reward t\ninput h: scalar in 0.35 .. 0.9\nterm t = if h > 40 then 1 else 0",
        Code::ConstantCondition,
    );
    well_formed(&d);
    assert_eq!(
        d.message,
        "condition `h > 40` is always false within the declared ranges"
    );
    assert!(d
        .labels
        .iter()
        .any(|l| !l.primary && l.message == "never chosen"));
    fires(
        "reward t\ninput h: scalar in 0.35 .. 0.9\nterm t = if h > 0 or h < -1 then 1 else 0",
        Code::ConstantCondition,
    );
    quiet(
        "reward t\ninput h: scalar in 0.35 .. 0.9\nterm t = if h > 0.4 then 1 else 0",
        Code::ConstantCondition,
    );
    // A param switch is meant to be constant.
    quiet(
        "reward t\ninput h: scalar\nparam on = true\nterm t = if on then h else 0",
        Code::ConstantCondition,
    );
    // Conditions on a constant `success` are left to the success lints.
    let src = format!(
        "reward t\ninput achieved: vec3 in {WORKSPACE} from achieved_goal\ninput goal: vec3 in {WORKSPACE} from desired_goal\n\
         success dist(achieved, goal) > 5\nterm sparse = if success then 0 else -1"
    );
    quiet(&src, Code::ConstantCondition);
}

// ---- unused declarations ---------------------------------------------------------

#[test]
fn unused_input_param_let() {
    let src = "reward t\nparam lo = 0\ninput a: scalar\ninput b: scalar\ninput c: scalar in lo .. 1\nparam w = 2\nparam w2 = w * 2\nparam dead = 1\n\
               let x = a * w2\nlet y = b\nlet z = y + 1\nterm t = x + c";
    let found = diags(src);
    let msgs: Vec<&str> = found.iter().map(|d| d.message.as_str()).collect();
    assert!(
        msgs.contains(&"input `b` is not used by any term or `success`"),
        "{msgs:?}"
    );
    assert!(
        msgs.contains(&"param `dead` is not used by any term or `success`"),
        "{msgs:?}"
    );
    assert!(
        msgs.contains(&"let `y` is not used by any term or `success`"),
        "{msgs:?}"
    );
    assert!(
        msgs.contains(&"let `z` is not used by any term or `success`"),
        "{msgs:?}"
    );
    for used in ["`a`", "`c`", "`lo`", "`w`", "`w2`", "`x`"] {
        assert!(
            !msgs
                .iter()
                .any(|m| m.contains(&format!(" {used} is not used"))),
            "{used} reported: {msgs:?}"
        );
    }
    let b = found
        .iter()
        .find(|d| d.message.starts_with("input `b`"))
        .unwrap();
    well_formed(b);
    assert!(b.notes.iter().any(|n| n.contains("`y`")), "{:?}", b.notes);
    for d in &found {
        well_formed(d);
    }
    quiet(&paper("vanilla.reward"), Code::UnusedInput);
    quiet(&paper("manhattan.reward"), Code::UnusedParam);
    quiet(&paper("axes_priority.reward"), Code::UnusedLet);
    // `success` uses what it reads; a shaping term uses `gamma`.
    quiet(
        "reward t\ninput x: scalar\nparam k = 1\nsuccess x > k\nterm t = if success then 1 else 0",
        Code::UnusedParam,
    );
}

#[test]
fn zero_term() {
    let d = fires(
        "reward t\ninput h: scalar in 0.35 .. 0.9\nterm t = step(0.2 - h)",
        Code::ZeroTerm,
    );
    well_formed(&d);
    assert_eq!(
        d.message,
        "term `t` is zero for every input within the declared ranges"
    );
    fires(
        "reward t\ninput h: scalar in 0 .. 1\nterm t = 0 * h",
        Code::ZeroTerm,
    );
    fires(&fetch("term t = if success then 0 else 0"), Code::ZeroTerm);
    quiet(
        "reward t\ninput h: scalar in 0.35 .. 0.9\nterm t = step(h - 0.5)",
        Code::ZeroTerm,
    );
    // A weight that is zero only by default is a switch, not a mistake.
    quiet(
        "reward t\ninput h: scalar in 0 .. 1\nparam w = 0\nterm t = w * h",
        Code::ZeroTerm,
    );
}

// ---- HER -----------------------------------------------------------------------

#[test]
fn her_unrecomputable() {
    let src = "reward t\ninput achieved: vec3 from achieved_goal\ninput goal: vec3 from desired_goal\n\
               input distance: scalar in 0 .. 2 from info.distance\nsuccess distance < 0.05\nterm sparse = if success then 0 else -1\n\
               term near = -distance";
    let found = only(src, Code::HerUnrecomputable);
    let msgs: Vec<&str> = found.iter().map(|d| d.message.as_str()).collect();
    assert!(msgs.contains(&"`success` reads `distance` from `info.distance`, which HER cannot recompute for a relabeled goal"), "{msgs:?}");
    assert!(msgs.contains(&"term `near` reads `distance` from `info.distance`, which HER cannot recompute for a relabeled goal"), "{msgs:?}");
    for d in &found {
        well_formed(d);
    }
    // The sparse term reads `success`, hence `distance`, too.
    assert_eq!(found.len(), 3);
    // Not goal-conditioned: HER does not apply.
    quiet(
        "reward t\ninput d: scalar from info.distance\nterm t = -d",
        Code::HerUnrecomputable,
    );
    for p in [
        "vanilla.reward",
        "z_priority.reward",
        "axes_priority.reward",
        "manhattan.reward",
    ] {
        quiet(&paper(p), Code::HerUnrecomputable);
    }
}

#[test]
fn success_not_goal_space() {
    let src = "reward t\ninput grip: vec3 from observation[0:3]\ninput speed: scalar\ninput achieved: vec3 from achieved_goal\n\
               input goal: vec3 from desired_goal\nsuccess dist(achieved, goal) < 0.05 and dist(grip, achieved) < 0.02 and speed < 1\n\
               term sparse = if success then 0 else -1";
    let d = fires(src, Code::SuccessNotGoalSpace);
    well_formed(&d);
    assert_eq!(
        d.message,
        "`success` reads `grip` and `speed`, which are not in goal space"
    );
    assert!(d
        .labels
        .iter()
        .any(|l| l.message == "`speed` has no `from` clause"));
    assert!(d
        .labels
        .iter()
        .any(|l| l.message == "`grip` comes from `observation[0:3]`"));
    let one = "reward t\ninput grip: vec3 from observation[0:3]\ninput achieved: vec3 from achieved_goal\ninput goal: vec3 from desired_goal\n\
               success dist(grip, goal) < 0.05\nterm sparse = if success then 0 else -1";
    assert_eq!(
        fires(one, Code::SuccessNotGoalSpace).message,
        "`success` reads `grip`, which is not in goal space"
    );
    // Params are fine, and so are goal-space inputs.
    for p in [
        "vanilla.reward",
        "z_priority.reward",
        "axes_priority.reward",
        "manhattan.reward",
    ] {
        quiet(&paper(p), Code::SuccessNotGoalSpace);
    }
    // Not goal-conditioned.
    quiet("reward t\ninput x: scalar from observation[0:1]\nsuccess x > 0\nterm t = if success then 1 else 0", Code::SuccessNotGoalSpace);
}

// ---- policy invariance ----------------------------------------------------------

#[test]
fn policy_invariance_is_a_note() {
    for (file, term) in [
        ("z_priority.reward", "z_first"),
        ("axes_priority.reward", "axes"),
        ("manhattan.reward", "manhattan"),
    ] {
        let d = fires(&paper(file), Code::PolicyInvariance);
        well_formed(&d);
        assert_eq!(d.severity, Severity::Note);
        assert_eq!(
            d.message,
            format!("term `{term}` is not potential-based and may change the optimal policy")
        );
        assert!(d
            .notes
            .iter()
            .any(|n| n.contains("Ng, Harada & Russell 1999")));
    }
    quiet(&paper("vanilla.reward"), Code::PolicyInvariance);
    // A constant living cost is not state-dependent.
    quiet(&fetch("term cost = -0.01"), Code::PolicyInvariance);
    // A `shaping` term is potential-based by construction.
    let shaped = fetch("param gamma = 0.98\nshaping approach = -0.1 * dist(grip, goal)");
    quiet(&shaped, Code::PolicyInvariance);
    quiet(&shaped, Code::UnusedParam);
    // Without a success signal there is no task to be invariant to.
    quiet(
        "reward t\ninput x: scalar\nterm t = -x",
        Code::PolicyInvariance,
    );
}

// ---- suppression -----------------------------------------------------------------

#[test]
fn allow_comments_suppress_on_the_line_and_the_line_above() {
    let base = fetch("term z_first = -sum(vec3(1, 1, 10) * abs(grip - goal))");
    assert!(codes(&base).contains(&Code::DominantTerm));
    let above = fetch(
        "# rewardc: allow(dominant-term)\nterm z_first = -sum(vec3(1, 1, 10) * abs(grip - goal))",
    );
    assert!(!codes(&above).contains(&Code::DominantTerm));
    assert!(
        codes(&above).contains(&Code::PolicyInvariance),
        "only the named lint is allowed"
    );
    let same = fetch("term z_first = -sum(vec3(1, 1, 10) * abs(grip - goal)) # rewardc: allow(policy-invariance, W0001)");
    assert!(
        !codes(&same).contains(&Code::DominantTerm)
            && !codes(&same).contains(&Code::PolicyInvariance)
    );
    // Two lines above is too far.
    let far = fetch(
        "# rewardc: allow(dominant-term)\n\nterm z_first = -sum(vec3(1, 1, 10) * abs(grip - goal))",
    );
    assert!(codes(&far).contains(&Code::DominantTerm));
}

// ---- the paper's rewards -------------------------------------------------------

#[test]
fn the_papers_rewards_get_exactly_the_findings_that_describe_them() {
    assert_eq!(codes(&paper("vanilla.reward")), Vec::<Code>::new());
    for file in [
        "z_priority.reward",
        "axes_priority.reward",
        "manhattan.reward",
    ] {
        assert_eq!(
            codes(&paper(file)),
            vec![Code::DominantTerm, Code::PolicyInvariance],
            "{file}"
        );
    }
}

#[test]
fn every_shipped_reward_lints_without_panicking() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../rewards");
    let mut stack = vec![dir];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "reward") {
                let text = std::fs::read_to_string(&p).unwrap();
                let source = SourceFile::new(p.display().to_string(), text.as_str());
                let Ok(file) = rewardc_syntax::parse(&text) else {
                    continue;
                };
                let Ok(checked) = rewardc_check::check(&file, &source) else {
                    continue;
                };
                for d in lint(&file, &checked, &source) {
                    well_formed(&d);
                    assert_ne!(d.severity, Severity::Error);
                }
            }
        }
    }
}

mod fuzz {
    use super::*;
    use proptest::prelude::*;

    /// splitmix64, driven by proptest's seed.
    struct Rng(u64);

    impl Rng {
        fn below(&mut self, n: usize) -> usize {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) % n as u64) as usize
        }
        fn pick<'a>(&mut self, xs: &[&'a str]) -> &'a str {
            xs[self.below(xs.len())]
        }
    }

    #[derive(Clone, Copy, PartialEq)]
    enum Ty {
        S,
        V,
        B,
    }

    /// A random, well-typed reward in source form.
    struct Gen {
        rng: Rng,
        names: Vec<(String, Ty)>,
        success: bool,
    }

    impl Gen {
        fn name(&mut self, ty: Ty) -> Option<String> {
            let of: Vec<&String> = self
                .names
                .iter()
                .filter(|n| n.1 == ty)
                .map(|n| &n.0)
                .collect();
            if of.is_empty() {
                None
            } else {
                Some(of[self.rng.below(of.len())].clone())
            }
        }

        fn expr(&mut self, ty: Ty, depth: usize) -> String {
            let leaf = depth == 0 || self.rng.below(3) == 0;
            match ty {
                Ty::S if leaf => match self.rng.below(3) {
                    0 => self
                        .rng
                        .pick(&["0", "1", "-1", "0.5", "2", "0.05", "1e300", "0.0"])
                        .to_string(),
                    _ => self.name(Ty::S).unwrap_or_else(|| "x".into()),
                },
                Ty::S => {
                    let d = depth - 1;
                    match self.rng.below(9) {
                        0 => format!(
                            "{}({})",
                            self.rng
                                .pick(&["abs", "sqrt", "log", "exp", "tanh", "step"]),
                            self.expr(Ty::S, d)
                        ),
                        1 | 2 => format!(
                            "({} {} {})",
                            self.expr(Ty::S, d),
                            self.rng.pick(&["+", "-", "*", "/", "^"]),
                            self.expr(Ty::S, d)
                        ),
                        3 => format!(
                            "{}({}, {})",
                            self.rng.pick(&["min", "max"]),
                            self.expr(Ty::S, d),
                            self.expr(Ty::S, d)
                        ),
                        4 => format!(
                            "clamp({}, {}, {})",
                            self.expr(Ty::S, d),
                            self.expr(Ty::S, d),
                            self.expr(Ty::S, d)
                        ),
                        5 => format!(
                            "{}({})",
                            self.rng.pick(&["norm", "norm1", "sum"]),
                            self.expr(Ty::V, d)
                        ),
                        6 => format!(
                            "{}({}, {})",
                            self.rng.pick(&["dist", "dist1", "dot"]),
                            self.expr(Ty::V, d),
                            self.expr(Ty::V, d)
                        ),
                        7 => format!(
                            "(if {} then {} else {})",
                            self.expr(Ty::B, d),
                            self.expr(Ty::S, d),
                            self.expr(Ty::S, d)
                        ),
                        _ => format!(
                            "{}.{}",
                            self.expr(Ty::V, 0),
                            self.rng.pick(&["x", "y", "z"])
                        ),
                    }
                }
                Ty::V if leaf => self.name(Ty::V).unwrap_or_else(|| "v".into()),
                Ty::V => {
                    let d = depth - 1;
                    match self.rng.below(4) {
                        0 => format!(
                            "vec3({}, {}, {})",
                            self.expr(Ty::S, d),
                            self.expr(Ty::S, d),
                            self.expr(Ty::S, d)
                        ),
                        1 => format!(
                            "({} {} {})",
                            self.expr(Ty::V, d),
                            self.rng.pick(&["+", "-", "*", "/"]),
                            self.expr(Ty::V, d)
                        ),
                        2 => format!("({} * {})", self.expr(Ty::S, d), self.expr(Ty::V, d)),
                        _ => format!(
                            "{}({})",
                            self.rng.pick(&["abs", "sqrt", "step"]),
                            self.expr(Ty::V, d)
                        ),
                    }
                }
                Ty::B if leaf => match self.rng.below(3) {
                    0 if self.success => "success".into(),
                    _ => format!(
                        "{} {} {}",
                        self.expr(Ty::S, 0),
                        self.rng.pick(&["<", ">", "<=", ">=", "==", "!="]),
                        self.expr(Ty::S, 0)
                    ),
                },
                Ty::B => {
                    let d = depth - 1;
                    match self.rng.below(3) {
                        0 => format!(
                            "({} {} {})",
                            self.expr(Ty::B, d),
                            self.rng.pick(&["and", "or"]),
                            self.expr(Ty::B, d)
                        ),
                        1 => format!("not ({})", self.expr(Ty::B, d)),
                        _ => format!("{} < {}", self.expr(Ty::S, d), self.expr(Ty::S, d)),
                    }
                }
            }
        }

        fn program(seed: u64) -> String {
            let mut g = Gen {
                rng: Rng(seed),
                names: vec![],
                success: false,
            };
            let mut src = String::from("reward r\n");
            let range = |g: &mut Gen| -> &'static str {
                g.rng.pick(&[
                    " in -1 .. 1",
                    " in 0 .. 2",
                    " in 0.5 .. 0.5",
                    " in -3 .. -1",
                    "",
                ])
            };
            let n_inputs = 1 + g.rng.below(3);
            for i in 0..n_inputs {
                let (ty, decl) = match g.rng.below(3) {
                    0 => {
                        let r = g.rng.pick(&[
                            "",
                            " in vec3(-1, 0, 0.5) .. vec3(1, 2, 0.5)",
                            " in vec3(1, 1, 1) .. vec3(1, 1, 1)",
                        ]);
                        let from = g.rng.pick(&[
                            "achieved_goal",
                            "desired_goal",
                            "observation[0:3]",
                            "info.pos",
                        ]);
                        (Ty::V, format!("input v{i}: vec3{r} from {from}"))
                    }
                    1 => (
                        Ty::S,
                        format!(
                            "input s{i}: scalar{} from {}",
                            range(&mut g),
                            g.rng.pick(&["observation[3:4]", "info.d", "action[0:1]"])
                        ),
                    ),
                    _ => (Ty::S, format!("input s{i}: scalar{}", range(&mut g))),
                };
                src.push_str(&decl);
                src.push('\n');
                g.names.push((
                    decl.split(':').next().unwrap()["input ".len()..].to_string(),
                    ty,
                ));
            }
            g.names.push(("x".into(), Ty::S));
            g.names.push(("v".into(), Ty::V));
            src.push_str("input x: scalar in -2 .. 3\ninput v: vec3 in vec3(-1, 0, 0.5) .. vec3(1, 2, 0.5) from achieved_goal\n");
            src.push_str(
                "input goal: vec3 in vec3(-1, 0, 0.5) .. vec3(1, 2, 0.5) from desired_goal\n",
            );
            g.names.push(("goal".into(), Ty::V));
            for i in 0..g.rng.below(3) {
                let value = g.rng.pick(&["0", "1", "0.05", "-2", "vec3(1, 2, 3)"]);
                src.push_str(&format!("param p{i} = {value}\n"));
                g.names.push((
                    format!("p{i}"),
                    if value.starts_with("vec3") {
                        Ty::V
                    } else {
                        Ty::S
                    },
                ));
            }
            for i in 0..g.rng.below(4) {
                let ty = if g.rng.below(4) == 0 { Ty::V } else { Ty::S };
                let e = g.expr(ty, 3);
                src.push_str(&format!("let l{i} = {e}\n"));
                g.names.push((format!("l{i}"), ty));
            }
            if g.rng.below(3) > 0 {
                let e = g.expr(Ty::B, 2);
                src.push_str(&format!("success {e}\n"));
                g.success = true;
            }
            for i in 0..1 + g.rng.below(3) {
                if g.rng.below(5) == 0 {
                    src.push_str("# rewardc: allow(dominant-term, zero-term)\n");
                }
                let e = g.expr(Ty::S, 4);
                src.push_str(&format!("term t{i} = {e}\n"));
            }
            src
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

        /// Random well-typed rewards lint without panicking, with well-formed
        /// messages whose labels lie inside the source.
        #[test]
        fn lints_never_panic(seed in any::<u64>()) {
            let src = Gen::program(seed);
            let source = SourceFile::new("f.reward", src.as_str());
            let file = rewardc_syntax::parse(&src).map_err(|d| TestCaseError::fail(format!("{}\n{src}", render_human(&d, &source))))?;
            let checked = rewardc_check::check(&file, &source).map_err(|ds| {
                TestCaseError::fail(format!("{}\n{src}", ds.iter().map(|d| render_human(d, &source)).collect::<String>()))
            })?;
            let found = lint(&file, &checked, &source);
            if std::env::var_os("FUZZ_SHOW").is_some() && !found.is_empty() {
                eprintln!("=====\n{src}{}", found.iter().map(|d| render_human(d, &source)).collect::<Vec<_>>().join("\n"));
            }
            for d in found {
                well_formed(&d);
                for l in &d.labels {
                    prop_assert!(l.span.start <= l.span.end && l.span.end <= src.len(), "{:?} outside the source", l.span);
                }
            }
        }
    }
}
