//! `nan-power` (W0006).

use super::Lint;
use crate::context::Context;
use rewardc_diagnostics::{Code, Diagnostic};
use rewardc_ir::{BinaryOp, Op};

/// ## What it does
///
/// Reports `BASE ^ EXPONENT` when, with the inputs in their declared ranges,
/// the base can be negative while the exponent can be a fraction: the one
/// way `^` turns numbers into NaN. Integer exponents are fine (`x ^ 2` of a
/// negative `x` is positive).
///
/// ## Why it matters
///
/// `(-8) ^ (1/3)` is NaN in IEEE arithmetic, not -2: a negative number has
/// no real fractional power. A NaN term makes the total NaN and every
/// comparison with it false. Shapes such as `(x - target) ^ 0.5`, meant
/// for a distance, go wrong as soon as `x` passes the target.
///
/// ## Example
///
/// ```reward
/// reward soft_distance
/// input height: scalar in 0.35 .. 0.9 from observation[2:3]
/// param target = 0.6
/// term approach = -(height - target) ^ 0.5
/// ```
///
/// ## Fix
///
/// Raise a non-negative base, e.g. the distance's absolute value:
///
/// ```reward
/// reward soft_distance
/// input height: scalar in 0.35 .. 0.9 from observation[2:3]
/// param target = 0.6
/// term approach = -abs(height - target) ^ 0.5
/// ```
pub struct NanPower;

impl Lint for NanPower {
    fn code(&self) -> Code {
        Code::NanPower
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        for (id, node) in cx.program.nodes.iter().enumerate() {
            let Op::Binary {
                op: BinaryOp::Pow,
                lhs,
                rhs,
            } = node.op
            else {
                continue;
            };
            let (base, exp) = (cx.ranges.scalar(lhs), cx.ranges.scalar(rhs));
            // A finite negative base with a finite fractional exponent.
            let negative_base = !base.is_empty() && base.lo < 0.0 && base.hi > f64::NEG_INFINITY;
            let fractional = !exp.is_empty()
                && (!exp.is_point() || (exp.lo.is_finite() && exp.lo.fract() != 0.0));
            if !(negative_base && fractional) {
                continue;
            }
            let (base_at, exp_at) = (cx.operand(id as u32, 0), cx.operand(id as u32, 1));
            let (b, e, bare) = (&base_at.text, &exp_at.text, &base_at.bare);
            let exp_what = if exp.is_point() {
                "is not an integer"
            } else {
                "can be a fraction"
            };
            let mut d = Diagnostic::new(
                Code::NanPower,
                format!("`{b} ^ {e}` can be NaN: the base can be negative and the exponent {exp_what}"),
            )
            .primary(base_at.span, cx.value_text(lhs))
            .secondary(exp_at.span, cx.value_text(rhs))
            .note("a negative number raised to a fractional power is NaN, and a NaN term makes the total NaN");
            if let Some(n) = cx.defaults_note(id as u32) {
                d = d.note(n);
            }
            out.push(d.help(format!(
                "raise a non-negative base, e.g. `abs({bare}) ^ {e}` or `max({bare}, 0) ^ {e}`"
            )));
        }
    }
}
