//! The interval analysis through state: a state's range is the fixpoint of
//! its `next` from its `init` (widened where it keeps growing), a machine's
//! stage the range of its stage indices; the lints read states through it.

use rewardc_analysis::{analyze, lint, AbstractValue, Interval};
use rewardc_diagnostics::{Code, SourceFile};

fn checked(
    src: &str,
) -> (
    rewardc_syntax::ast::File,
    rewardc_check::Checked,
    SourceFile,
) {
    let source = SourceFile::new("test.reward", src);
    let file = rewardc_syntax::parse(src).expect("parses");
    let checked = rewardc_check::check(&file, &source).expect("checks");
    (file, checked, source)
}

/// The set of state `name`'s value before the step.
fn state_range(src: &str, name: &str) -> AbstractValue {
    let (_, c, _) = checked(src);
    let p = c.program.program();
    let slot = p.states[p.state_index(name).expect("a state")].slot;
    let node = p
        .nodes
        .iter()
        .position(|n| matches!(n.op, rewardc_ir::Op::Input { index } if index == slot))
        .expect("its input node");
    analyze(&c.program).nodes[node].clone()
}

fn scalar(lo: f64, hi: f64) -> AbstractValue {
    AbstractValue::Scalar(Interval::new(lo, hi))
}

#[test]
fn a_running_best_converges_to_the_hull_of_its_init_and_its_input() {
    let src = "reward r\ninput h: scalar in 0.5 .. 2\nstate best: scalar init 0 next max(best, h)\nterm t = next.best - best\n";
    assert_eq!(state_range(src, "best"), scalar(0.0, 2.0));
}

#[test]
fn a_counter_is_widened_and_a_clamped_one_converges() {
    let counter = "reward r\nstate count: scalar init 0 next count + 1\nterm t = count\n";
    let AbstractValue::Scalar(i) = state_range(counter, "count") else {
        panic!("a scalar")
    };
    assert!(i.hi == f64::INFINITY, "{i:?}");
    let clamped = "reward r\nstate count: scalar init 0 next min(count + 1, 3)\nterm t = count\n";
    assert_eq!(state_range(clamped, "count"), scalar(0.0, 3.0));
}

#[test]
fn a_latch_can_be_either_and_a_stage_ranges_over_the_stages() {
    let src = "reward r\ninput d: scalar in 0 .. 1\nstate reached: bool init false next reached or d < 0.012\nmachine m {\n    stage a\n    stage b\n    stage c\n    a -> b when reached\n    b -> c when d > 0.5\n}\nterm t = if reached then 1 else 0\n";
    let AbstractValue::Bool(b) = state_range(src, "reached") else {
        panic!("a bool")
    };
    assert!(b.can_be_true && b.can_be_false);
    assert_eq!(state_range(src, "m"), scalar(0.0, 2.0));
}

#[test]
fn success_impossible_and_certain_read_states_through_the_fixpoint() {
    // `count` never exceeds 3, so `success` never holds: W0007.
    let src = "reward r\nstate count: scalar init 0 next min(count + 1, 3)\nsuccess count > 5\nterm t = if success then 0 else -1\n";
    let (file, c, source) = checked(src);
    let codes: Vec<Code> = lint(&file, &c, &source).iter().map(|d| d.code).collect();
    assert!(codes.contains(&Code::SuccessImpossible), "{codes:?}");
    // A state that can grow past 5 does not fire it.
    let src = "reward r\nstate count: scalar init 0 next count + 1\nsuccess count > 5\nterm t = if success then 0 else -1\n";
    let (file, c, source) = checked(src);
    let codes: Vec<Code> = lint(&file, &c, &source).iter().map(|d| d.code).collect();
    assert!(!codes.contains(&Code::SuccessImpossible), "{codes:?}");
}
