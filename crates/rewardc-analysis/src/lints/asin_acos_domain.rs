//! `asin-acos-domain` (W0017).

use super::domain::{self, Operand, Wording};
use super::Lint;
use crate::context::Context;
use rewardc_diagnostics::{Code, Diagnostic};
use rewardc_ir::{Op, UnaryOp};

/// ## What it does
///
/// Reports an `asin` or `acos` whose argument can lie outside `[-1, 1]`
/// with the inputs in their declared ranges (for a vector, in any
/// component), naming the argument and its range.
///
/// ## Why it matters
///
/// `asin` and `acos` are defined on `[-1, 1]` only: outside it they are
/// NaN, and a NaN term makes the total NaN. The argument is often a cosine
/// computed from data, such as a dot product of two unit vectors, which
/// rounding can push just past 1, so the NaN appears rarely and late.
///
/// ## Example
///
/// ```reward
/// reward upright
/// input up: vec3 in -1 .. 1 from observation[0:3]
/// term tilt = -acos(up.z * 1.01)
/// ```
///
/// ## Fix
///
/// Clamp the argument into the domain, or declare the range the input
/// really has:
///
/// ```reward
/// reward upright
/// input up: vec3 in -1 .. 1 from observation[0:3]
/// term tilt = -acos(clamp(up.z * 1.01, -1, 1))
/// ```
pub struct AsinAcosDomain;

impl Lint for AsinAcosDomain {
    fn code(&self) -> Code {
        Code::AsinAcosDomain
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        domain::check(
            cx,
            Code::AsinAcosDomain,
            out,
            |op| match *op {
                Op::Unary {
                    op: UnaryOp::Asin,
                    arg,
                } => Some(Operand::argument("asin", arg)),
                Op::Unary {
                    op: UnaryOp::Acos,
                    arg,
                } => Some(Operand::argument("acos", arg)),
                _ => None,
            },
            |i| !i.is_empty() && (i.lo < -1.0 || i.hi > 1.0),
            |f| {
                let (name, bare) = (f.name, f.bare);
                Wording {
                    what: if f.all(|i| i.lo > 1.0 || i.hi < -1.0) {
                        "is always outside [-1, 1]"
                    } else {
                        "can be outside [-1, 1]"
                    },
                    note: format!("`{name}` is NaN outside [-1, 1], and a NaN term makes the total NaN"),
                    help: format!("clamp the argument, e.g. `{name}(clamp({bare}, -1, 1))`, or narrow the declared ranges"),
                }
            },
        );
    }
}
