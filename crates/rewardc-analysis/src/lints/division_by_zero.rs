//! `division-by-zero` (W0005).

use super::Lint;
use crate::context::Context;
use rewardc_diagnostics::{Code, Diagnostic};
use rewardc_ir::{BinaryOp, Op};

/// ## What it does
///
/// Reports a division whose divisor can be zero with the inputs in their
/// declared ranges (for a vec3, in any component), naming the divisor and
/// its range. A divisor read from an input without a declared range can be
/// anything, zero included.
///
/// ## Why it matters
///
/// Dividing by zero gives `inf` or `-inf`, and `0 / 0` is NaN. Inverse
/// distances (`1 / dist(achieved, goal)`) are the classic case: the reward
/// is infinite exactly when the task is solved, and the value function
/// diverges.
///
/// ## Example
///
/// ```reward
/// reward inverse
/// input achieved: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from achieved_goal
/// input goal: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from desired_goal
/// term closeness = 0.01 / dist(achieved, goal)
/// ```
///
/// ## Fix
///
/// Keep the divisor away from zero, or use a bounded shape:
///
/// ```reward
/// reward inverse
/// input achieved: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from achieved_goal
/// input goal: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from desired_goal
/// term closeness = 0.01 / (dist(achieved, goal) + 0.01)
/// ```
pub struct DivisionByZero;

impl Lint for DivisionByZero {
    fn code(&self) -> Code {
        Code::DivisionByZero
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        for (id, node) in cx.program.nodes.iter().enumerate() {
            let Op::Binary {
                op: BinaryOp::Div,
                rhs,
                ..
            } = node.op
            else {
                continue;
            };
            let lanes = cx.ranges.node(rhs).intervals();
            let bad: Vec<usize> = (0..lanes.len())
                .filter(|&l| lanes[l].contains_zero())
                .collect();
            if bad.is_empty() {
                continue;
            }
            let o = cx.operand(id as u32, 1);
            let (text, bare) = (&o.text, &o.bare);
            let which = super::lanes_phrase(&bad, lanes.len());
            let non_negative = bad.iter().all(|&l| lanes[l].lo >= 0.0);
            let unranged = cx
                .deps
                .node(rhs)
                .inputs
                .iter()
                .any(|&i| cx.program.inputs[i as usize].range.is_none());
            let help = if non_negative {
                format!("keep the divisor away from zero, e.g. `({bare} + 1e-6)` or `max({bare}, 1e-6)`")
            } else if unranged {
                "declare the ranges of the inputs the divisor reads, or keep it away from zero"
                    .to_string()
            } else {
                "keep the divisor away from zero, or narrow the declared ranges so that it cannot cross zero".to_string()
            };
            let mut d = Diagnostic::new(
                Code::DivisionByZero,
                format!(
                    "division by `{text}`, which {}{which}",
                    if bad
                        .iter()
                        .all(|&l| lanes[l].lo == 0.0 && lanes[l].hi == 0.0)
                    {
                        "is always zero"
                    } else {
                        "can be zero"
                    }
                ),
            )
            .primary(o.span, cx.value_text(rhs))
            .note("dividing by zero gives `inf` or `-inf`, and `0 / 0` is NaN");
            if let Some(n) = cx.defaults_note(rhs) {
                d = d.note(n);
            }
            out.push(d.help(help));
        }
    }
}
