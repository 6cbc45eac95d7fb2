//! `log-of-non-positive` (W0004).

use super::domain::{self, Operand, Wording};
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
        domain::check(
            cx,
            Code::LogOfNonPositive,
            out,
            |op| match *op {
                Op::Unary {
                    op: UnaryOp::Log,
                    arg,
                } => Some(Operand::argument("log", arg)),
                _ => None,
            },
            |i| !i.is_empty() && i.lo <= 0.0,
            |f| {
                let bare = f.bare;
                if f.any(|i| i.lo < 0.0) {
                    Wording {
                        what: if f.all(|i| i.hi < 0.0) { "is always negative" } else { "can be negative" },
                        note: "the log of a negative number is NaN, and a NaN term makes the total NaN".to_string(),
                        help: format!("keep the argument positive, e.g. `log(max({bare}, 1e-6))`, or narrow the declared ranges"),
                    }
                } else {
                    Wording {
                        what: if f.all(|i| i.hi == 0.0) { "is always zero" } else { "can be zero" },
                        note: "`log(0)` is `-inf`, which swamps every other term and turns into NaN when multiplied by zero".to_string(),
                        help: format!("add a small margin, e.g. `log({bare} + 1e-6)`"),
                    }
                }
            },
        );
    }
}
