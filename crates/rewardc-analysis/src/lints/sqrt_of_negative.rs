//! `sqrt-of-negative` (W0003).

use super::domain::{self, Operand, Wording};
use super::Lint;
use crate::context::Context;
use rewardc_diagnostics::{Code, Diagnostic};
use rewardc_ir::{Op, UnaryOp};

/// ## What it does
///
/// Reports a `sqrt` whose argument can be negative with the inputs in their
/// declared ranges (for a vec3, in any component), naming the argument and
/// its range.
///
/// ## Why it matters
///
/// The square root of a negative number is NaN. A NaN term makes the total
/// NaN, every comparison with NaN is false, and one NaN reward in a replay
/// buffer can turn a critic's weights into NaN. It happens only at the edge
/// of the input space, so it is rarely seen in a quick test and often seen
/// after hours of training.
///
/// ## Example
///
/// ```reward
/// reward lift
/// input height: scalar in 0.35 .. 0.9 from observation[2:3]
/// param table = 0.42
/// term lift = sqrt(height - table)
/// ```
///
/// ## Fix
///
/// Keep the argument non-negative, e.g. with `max(..., 0)`, or declare the
/// range the input really has:
///
/// ```reward
/// reward lift
/// input height: scalar in 0.35 .. 0.9 from observation[2:3]
/// param table = 0.42
/// term lift = sqrt(max(height - table, 0))
/// ```
pub struct SqrtOfNegative;

impl Lint for SqrtOfNegative {
    fn code(&self) -> Code {
        Code::SqrtOfNegative
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        domain::check(
            cx,
            Code::SqrtOfNegative,
            out,
            |op| match *op {
                Op::Unary {
                    op: UnaryOp::Sqrt,
                    arg,
                } => Some(Operand::argument("sqrt", arg)),
                _ => None,
            },
            |i| !i.is_empty() && i.lo < 0.0,
            |f| {
                Wording {
                what: if f.all(|i| i.hi < 0.0) {
                    "is always negative"
                } else {
                    "can be negative"
                },
                note: "the square root of a negative number is NaN, and a NaN term makes the total NaN".to_string(),
                help: format!("keep the argument non-negative, e.g. `sqrt(max({}, 0))`, or narrow the declared ranges", f.bare),
            }
            },
        );
    }
}
