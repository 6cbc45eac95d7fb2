//! `division-by-zero` (W0005).

use super::domain::{self, Operand, Wording};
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
        domain::check(
            cx,
            Code::DivisionByZero,
            out,
            |op| match *op {
                Op::Binary {
                    op: BinaryOp::Div,
                    rhs,
                    ..
                } => Some(Operand {
                    arg: rhs,
                    k: 1,
                    name: "/",
                    lead: "division by".to_string(),
                }),
                _ => None,
            },
            |i| i.contains_zero(),
            |f| {
                let bare = f.bare;
                let unranged = cx
                    .deps
                    .node(f.arg)
                    .inputs
                    .iter()
                    .any(|&i| cx.program.inputs[i as usize].range.is_none());
                let help = if f.all(|i| i.lo >= 0.0) {
                    format!("keep the divisor away from zero, e.g. `({bare} + 1e-6)` or `max({bare}, 1e-6)`")
                } else if unranged {
                    "declare the ranges of the inputs the divisor reads, or keep it away from zero"
                        .to_string()
                } else {
                    "keep the divisor away from zero, or narrow the declared ranges so that it cannot cross zero".to_string()
                };
                Wording {
                    what: if f.all(|i| i.lo == 0.0 && i.hi == 0.0) {
                        "is always zero"
                    } else {
                        "can be zero"
                    },
                    note: "dividing by zero gives `inf` or `-inf`, and `0 / 0` is NaN".to_string(),
                    help,
                }
            },
        );
    }
}
