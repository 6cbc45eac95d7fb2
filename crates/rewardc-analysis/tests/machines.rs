//! The checker's analysis of reward machines: overlapping guards (with
//! witnesses the interpreter confirms), unreachable and inescapable
//! stages, living bonuses inside the automaton, the stages' range, and
//! the confirmation of stage-potential shaping.

use rewardc_analysis::{lint, lints::LINTS, LintConfig};
use rewardc_diagnostics::{Code, Diagnostic, SourceFile};
use rewardc_ir::{Batch, Type};
use std::path::Path;

fn checked(
    src: &str,
) -> (
    rewardc_syntax::ast::File,
    rewardc_check::Checked,
    SourceFile,
) {
    let source = SourceFile::new("test.reward", src);
    let file = rewardc_syntax::parse(src).expect("parses");
    let checked = rewardc_check::check(&file, &source).unwrap_or_else(|ds| {
        panic!(
            "does not check: {}",
            ds.iter()
                .map(|d| d.message.clone())
                .collect::<Vec<_>>()
                .join("; ")
        )
    });
    (file, checked, source)
}

fn lints(src: &str) -> Vec<Diagnostic> {
    let (file, c, source) = checked(src);
    lint(&file, &c, &source)
}

fn codes(src: &str) -> Vec<Code> {
    lints(src).iter().map(|d| d.code).collect()
}

/// `both guards hold in stage `S` for `a` = 1, `v` = vec3(1, 2, 3), `b` = true`
/// as (stage, [(name, lanes)]).
fn witness(note: &str) -> (String, Vec<(String, Vec<f64>)>) {
    let rest = note
        .strip_prefix("both guards hold in stage `")
        .expect("a witness note");
    let (stage, rest) = rest.split_once('`').unwrap();
    let mut values = Vec::new();
    if let Some(list) = rest.strip_prefix(" for ") {
        for item in list.split(", `") {
            let item = item.trim_start_matches('`');
            let (name, value) = item.split_once("` = ").expect("`NAME` = VALUE");
            let lanes: Vec<f64> = match value {
                "true" => vec![1.0],
                "false" => vec![0.0],
                v if v.starts_with("vec") => {
                    let inner = &v[v.find('(').unwrap() + 1..v.len() - 1];
                    inner.split(", ").map(|x| x.parse().unwrap()).collect()
                }
                v => vec![v.parse().unwrap_or_else(|_| panic!("a number: {v:?}"))],
            };
            values.push((name.to_string(), lanes));
        }
    }
    (stage.to_string(), values)
}

/// Checks every `overlapping-guards` finding on `src` with the interpreter:
/// a program of the same declarations plus `term both = if (G1) and (G2)
/// then 1 else 0` is evaluated at the witness (the machine in the stage it
/// names, every other input at a value of its range), and must pay 1.
/// Returns how many findings were checked.
fn witnesses_hold(src: &str) -> usize {
    let (file, c, source) = checked(src);
    let found: Vec<Diagnostic> = lint(&file, &c, &source)
        .into_iter()
        .filter(|d| d.code == Code::OverlappingGuards)
        .collect();
    for d in &found {
        let text = |span: rewardc_diagnostics::Span| src[span.start..span.end].to_string();
        let guards: Vec<String> = d.labels.iter().map(|l| text(l.span)).collect();
        assert_eq!(guards.len(), 2, "{}", d.message);
        let note = d
            .notes
            .iter()
            .find(|n| n.starts_with("both guards hold"))
            .expect("a witness");
        let (stage, values) = witness(note);
        let probe = format!(
            "{src}\nterm both_guards = if ({}) and ({}) then 1 else 0\n",
            guards[0], guards[1]
        );
        let (_, pc, _) = checked(&probe);
        let p = pc.program.program();
        let machine = &p.machines[0];
        let stage_index = machine.stages.iter().position(|s| s.name == stage).unwrap() as f64;
        let mut columns: Vec<Vec<f64>> = Vec::new();
        for input in &p.inputs {
            let given = values.iter().find(|(n, _)| *n == input.name);
            let lanes = match (given, input.name == machine.name) {
                (Some((_, l)), _) => l.clone(),
                (None, true) => vec![stage_index],
                (None, false) => match &input.range {
                    Some(r) => {
                        let lo = r.lo.lanes();
                        (0..input.ty.width())
                            .map(|k| lo[if lo.len() == 1 { 0 } else { k }])
                            .collect()
                    }
                    None => vec![0.0; input.ty.width()],
                },
            };
            assert_eq!(lanes.len(), input.ty.width(), "{}", input.name);
            columns.push(lanes);
        }
        let bools: Vec<Vec<u8>> = columns
            .iter()
            .zip(&p.inputs)
            .map(|(c, i)| {
                if i.ty == Type::Bool {
                    c.iter().map(|&x| u8::from(x != 0.0)).collect()
                } else {
                    vec![]
                }
            })
            .collect();
        let (_, params) = rewardc_ir::eval::resolve_params(&pc.program, &[]);
        let ev = rewardc_interp::evaluate(
            &pc.program,
            &params,
            &Batch::of_inputs(&p.inputs, 1, &columns, &bools),
        )
        .expect("evaluates");
        let k = p
            .terms
            .iter()
            .position(|t| t.name == "both_guards")
            .unwrap();
        assert_eq!(
            ev.terms[k][0], 1.0,
            "{}: the witness `{note}` does not make both `{}` and `{}` true",
            d.message, guards[0], guards[1]
        );
    }
    found.len()
}

fn root() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn every_witness_of_overlapping_guards_makes_both_guards_true() {
    let mut checked_findings = 0;
    let dir = root().join("tests/ui/lints");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "reward"))
        .collect();
    files.sort();
    for f in files {
        checked_findings += witnesses_hold(&std::fs::read_to_string(f).unwrap());
    }
    // Witnesses over vectors, bools, states and lets.
    let more = [
        "reward r\ninput grip: vec3 in vec3(1, 0.3, 0.4) .. vec3(1.6, 1.2, 0.9)\ninput object: vec3 in vec3(1, 0.3, 0.4) .. vec3(1.6, 1.2, 0.9)\nlet d = dist(grip, object)\nmachine m {\n    stage a\n    stage b\n    stage c\n    a -> b when d < 0.1\n    a -> c when object.z > 0.8\n}\n",
        "reward r\ninput d: scalar in 0 .. 1\nstate reached: bool init false next reached or d < 0.012\nmachine m {\n    stage a\n    stage b\n    stage c\n    a -> b when reached\n    a -> c when d > 0.5 and reached\n}\n",
        "reward r\ninput d: scalar\ninput ok: bool\nmachine m {\n    stage a\n    stage b\n    stage c\n    a -> b when d > 1000 or ok\n    a -> c when d < -3 or not ok\n}\n",
    ];
    for src in more {
        let n = witnesses_hold(src);
        assert!(n > 0, "no overlap found in\n{src}");
        checked_findings += n;
    }
    assert!(checked_findings >= 5, "{checked_findings}");
}

/// A machine with two edges out of its first stage, guarded by `g1` and `g2`.
fn two_edges(inputs: &str, g1: &str, g2: &str) -> String {
    format!("reward r\n{inputs}machine m {{\n    stage a\n    stage b\n    stage c\n    a -> b when {g1}\n    a -> c when {g2}\n}}\n")
}

#[test]
fn guards_proved_exclusive_are_not_reported() {
    let d = "input d: scalar in 0 .. 1\ninput e: scalar\ninput ok: bool\n";
    for (g1, g2) in [
        ("d < 0.02", "d >= 0.02"),
        ("d < 0.02", "not (d < 0.02)"),
        ("d <= 0.02", "d > 0.02"),
        ("d < 0.02 and ok", "d > 0.05 or not ok"),
        ("e > 1000 or ok", "e < -3 and not ok"),
        ("e < d", "e >= d"),
        ("e < d", "d < e"),
        ("ok", "not ok"),
        // The same quantity written twice, and a constraint the range of
        // `d` makes impossible.
        ("abs(e - 1) < 0.5", "abs(e - 1) > 0.6"),
        ("d > 0.5", "d < 0.7 and d > 2"),
    ] {
        let src = two_edges(d, g1, g2);
        assert!(
            !codes(&src).contains(&Code::OverlappingGuards),
            "`{g1}` and `{g2}` are exclusive:\n{:#?}",
            lints(&src)
        );
    }
    // NaN makes both `not (e < 1)` and `not (e >= 1)` true: not exclusive,
    // though no finite witness exists, so nothing is claimed either way.
    let src = two_edges(d, "not (e < 1)", "not (e >= 1)");
    assert!(!codes(&src).contains(&Code::OverlappingGuards));
}

#[test]
fn a_shadowed_edge_is_said_to_be_never_taken() {
    let src = two_edges("input d: scalar in 0 .. 1\n", "d < 0.5", "d < 0.1");
    let ds = lints(&src);
    let d = ds
        .iter()
        .find(|d| d.code == Code::OverlappingGuards)
        .expect("W0018");
    assert!(
        d.notes
            .iter()
            .any(|n| n.contains("`a -> c` is never taken")),
        "{:?}",
        d.notes
    );
    // A partial overlap is not a shadow.
    let src = two_edges("input d: scalar in 0 .. 1\n", "d < 0.5", "d > 0.25");
    let ds = lints(&src);
    let d = ds
        .iter()
        .find(|d| d.code == Code::OverlappingGuards)
        .expect("W0018");
    assert!(
        !d.notes.iter().any(|n| n.contains("never taken")),
        "{:?}",
        d.notes
    );
}

#[test]
fn reachability_follows_guards_that_can_hold() {
    // `c` has no edge in; `d` only an edge whose guard is always false;
    // `e` only an edge from `d`; `f` is behind an always-true guard.
    let src = "reward r\ninput x: scalar in 0 .. 1\nmachine m {\n    stage a\n    stage b\n    stage c\n    stage d\n    stage e\n    stage f\n    a -> b when x > 0.5\n    b -> d when x > 2\n    d -> e when x > 0.5\n    b -> a when x >= 0\n    b -> f when x < 0.1\n}\n";
    let ds = lints(src);
    let unreachable: Vec<&str> = ds
        .iter()
        .filter(|d| d.code == Code::UnreachableStage)
        .map(|d| d.message.split('`').nth(1).unwrap())
        .collect();
    assert_eq!(unreachable, vec!["c", "d", "e", "f"], "{ds:#?}");
    // No finding of constant-condition on the machine's own selects.
    assert!(
        !ds.iter().any(|d| d.code == Code::ConstantCondition),
        "{ds:#?}"
    );
}

#[test]
fn a_stage_no_run_can_leave_is_noted_unless_it_ends_the_task() {
    let base = |extra: &str| {
        format!("reward r\ninput x: scalar in 0 .. 1\nmachine m {{\n    stage a\n    stage stuck\n    stage done\n    a -> stuck when x > 0.9\n    a -> done when x < 0.1\n}}\n{extra}")
    };
    let noted = |src: &str| -> Vec<String> {
        lints(src)
            .into_iter()
            .filter(|d| d.code == Code::InescapableStage)
            .map(|d| d.message)
            .collect()
    };
    // `stuck` is not last and nothing reads it; `done` is last.
    assert_eq!(
        noted(&base("")),
        vec!["stage `stuck` of machine `m` has no edge out"]
    );
    // Read by name, it is a final stage too.
    assert!(noted(&base("success m.stuck\n")).is_empty());
    assert!(noted(&base("term t = if next.m.stuck then -1 else 0\n")).is_empty());
}

#[test]
fn living_bonuses_inside_the_automaton() {
    let bonus = |src: &str| -> Vec<String> {
        lints(src)
            .into_iter()
            .filter(|d| d.code == Code::MachineLivingBonus)
            .map(|d| d.message)
            .collect()
    };
    // A positive stage the machine may leave is not one.
    let leave = "reward r\ninput x: scalar in 0 .. 1\nmachine m {\n    stage a pays 1\n    stage b\n    a -> b when x > 0.5\n}\n";
    assert!(bonus(leave).is_empty());
    // Nor a cycle that pays nothing a lap.
    let even = "reward r\ninput x: scalar in 0 .. 1\nmachine m {\n    stage a\n    stage b\n    a -> b when x > 0.5 pays 1\n    b -> a when x < 0.4 pays -1\n}\n";
    assert!(bonus(even).is_empty());
    // A stage's pay counts once per visit: a three-stage cycle.
    let three = "reward r\ninput x: scalar in 0 .. 1\nmachine m {\n    stage a\n    stage b pays 0.25\n    stage c\n    a -> b when x > 0.5\n    b -> c when x > 0.6\n    c -> a when x < 0.1\n}\n";
    assert_eq!(
        bonus(three),
        vec!["machine `m` can cycle `a -> b -> c -> a`, paying at least 0.25 a lap"]
    );
    // A sink whose pay depends on the inputs, positive for all of them.
    let sink = "reward r\ninput x: scalar in 0 .. 1\nmachine m {\n    stage a\n    stage b pays 0.1 + x\n    a -> b when x > 0.5\n}\n";
    assert_eq!(
        bonus(sink),
        vec!["stage `b` of machine `m` pays at least 0.1 on every step once reached, and is never left"]
    );
}

#[test]
fn the_stage_range_is_what_a_run_reaches() {
    // `done` is never reached, so `success m.done` is impossible (W0007),
    // and a term paid only in it is zero (W0013).
    let src = "reward r\ninput x: scalar in 0 .. 1\nmachine m {\n    stage a\n    stage b\n    stage done\n    a -> b when x > 0.5\n    b -> done when x > 2\n}\nsuccess m.done\nterm t = if success then 0 else -1\nterm late = if m.done then 5 else 0\n";
    let c = codes(src);
    assert!(c.contains(&Code::SuccessImpossible), "{c:?}");
    assert!(c.contains(&Code::ZeroTerm), "{c:?}");
    // Reached, neither fires; and a large machine reward dominates the
    // sparse success signal (W0001) as any term does.
    let src = "reward r\ninput x: scalar in 0 .. 1\nmachine m {\n    stage a\n    stage b\n    stage done\n    a -> b when x > 0.5\n    b -> done when x > 0.9 pays 1000\n}\nsuccess m.done\nterm t = if success then 0 else -1\n";
    let c = codes(src);
    assert!(!c.contains(&Code::SuccessImpossible), "{c:?}");
    assert!(c.contains(&Code::DominantTerm), "{c:?}");
}

#[test]
fn stage_potential_is_confirmed_and_the_machine_term_is_not_flagged() {
    let src = "reward r\ninput x: scalar in 0 .. 1 from observation[0:1]\ninput g: scalar in 0 .. 1 from desired_goal\nparam gamma = 0.9\nmachine m {\n    stage a pays -1\n    stage b pays -1\n    stage done\n    a -> b when x > 0.5\n    b -> done when abs(x - g) < 0.05\n}\nsuccess m.done\nterm sparse = if success then 0 else -1\nterm approach = -abs(x - g)\nshaping progress = potential(m)\n";
    let ds = lints(src);
    let notes: Vec<&Diagnostic> = ds
        .iter()
        .filter(|d| d.code == Code::StagePotential)
        .collect();
    assert_eq!(notes.len(), 1, "{ds:#?}");
    assert!(
        notes[0]
            .notes
            .iter()
            .any(|n| n.ends_with("PHI(a) = -1.9, PHI(b) = -1, PHI(done) = 0")),
        "{:?}",
        notes[0].notes
    );
    let invariance: Vec<&str> = ds
        .iter()
        .filter(|d| d.code == Code::PolicyInvariance)
        .map(|d| d.message.as_str())
        .collect();
    assert_eq!(
        invariance,
        vec!["term `approach` is not potential-based and may change the optimal policy"]
    );
    // An ordinary potential is not a stage potential.
    let plain = "reward r\ninput x: scalar in 0 .. 1 from achieved_goal\ninput g: scalar in 0 .. 1 from desired_goal\nparam gamma = 0.9\nsuccess abs(x - g) < 0.05\nterm sparse = if success then 0 else -1\nshaping near = -abs(x - g)\n";
    assert!(!codes(plain).contains(&Code::StagePotential));
}

#[test]
fn the_machine_lints_are_registered_in_code_order() {
    let new = [
        Code::OverlappingGuards,
        Code::UnreachableStage,
        Code::InescapableStage,
        Code::MachineLivingBonus,
        Code::StagePotential,
    ];
    for c in new {
        assert!(LINTS.iter().any(|l| l.code() == c), "{c:?}");
    }
    // A file without machines costs the machine lints nothing to report.
    let src = "reward r\ninput x: scalar in 0 .. 1\nterm t = -x\n";
    let (file, c, source) = checked(src);
    let out = rewardc_analysis::run(&file, &c, &source, &LintConfig::default(), LINTS);
    assert!(out.iter().all(|d| !new.contains(&d.code)));
}
