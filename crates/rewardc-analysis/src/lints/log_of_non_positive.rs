//! `log-of-non-positive` (W0004).

use super::Lint;
use crate::context::Context;
use rewardc_diagnostics::{Code, Diagnostic};
use rewardc_ir::{Op, UnaryOp};

/// ## What it does
///
/// Reports a `log` whose argument can be zero or negative with the inputs
/// in their declared ranges (for a vec3, in any component), naming the
/// argument and its range.
///
/// ## Why it matters
///
/// `log(0)` is `-inf` and the log of a negative number is NaN. Either one
/// poisons the total: `-inf` swamps every other term and becomes NaN as
/// soon as it meets `+inf` or a zero weight, and NaN makes every comparison
/// false. A popular shape, `-log(dist(achieved, goal))`, is `+inf` exactly
/// when the task is solved.
///
/// ## Example
///
/// ```reward
/// reward log_distance
/// input achieved: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from achieved_goal
/// input goal: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from desired_goal
/// term closeness = -log(dist(achieved, goal))
/// ```
///
/// ## Fix
///
/// Keep the argument away from zero with a small margin:
///
/// ```reward
/// reward log_distance
/// input achieved: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from achieved_goal
/// input goal: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from desired_goal
/// term closeness = -log(dist(achieved, goal) + 0.01)
/// ```
pub struct LogOfNonPositive;

impl Lint for LogOfNonPositive {
    fn code(&self) -> Code {
        Code::LogOfNonPositive
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        for (id, node) in cx.program.nodes.iter().enumerate() {
            let Op::Unary {
                op: UnaryOp::Log,
                arg,
            } = node.op
            else {
                continue;
            };
            let lanes = cx.ranges.node(arg).intervals();
            let bad: Vec<usize> = (0..lanes.len())
                .filter(|&l| !lanes[l].is_empty() && lanes[l].lo <= 0.0)
                .collect();
            if bad.is_empty() {
                continue;
            }
            let negative = bad.iter().any(|&l| lanes[l].lo < 0.0);
            let o = cx.operand(id as u32, 0);
            let (text, bare) = (&o.text, &o.bare);
            let which = super::lanes_phrase(&bad, lanes.len());
            let (what, note, help) = if negative {
                (
                    if bad.iter().all(|&l| lanes[l].hi < 0.0) { "is always negative" } else { "can be negative" },
                    "the log of a negative number is NaN, and a NaN term makes the total NaN",
                    format!("keep the argument positive, e.g. `log(max({bare}, 1e-6))`, or narrow the declared ranges"),
                )
            } else {
                (
                    if bad.iter().all(|&l| lanes[l].hi == 0.0) { "is always zero" } else { "can be zero" },
                    "`log(0)` is `-inf`, which swamps every other term and turns into NaN when multiplied by zero",
                    format!("add a small margin, e.g. `log({bare} + 1e-6)`"),
                )
            };
            let mut d = Diagnostic::new(
                Code::LogOfNonPositive,
                format!("`log` of `{text}`, which {what}{which}"),
            )
            .primary(o.span, cx.value_text(arg))
            .note(note);
            if let Some(n) = cx.defaults_note(arg) {
                d = d.note(n);
            }
            out.push(d.help(help));
        }
    }
}
