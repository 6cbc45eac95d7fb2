//! `asin-acos-domain` (W0017).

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
        for (id, node) in cx.program.nodes.iter().enumerate() {
            let Op::Unary { op, arg } = node.op else {
                continue;
            };
            let name = match op {
                UnaryOp::Asin => "asin",
                UnaryOp::Acos => "acos",
                _ => continue,
            };
            let lanes = cx.ranges.node(arg).intervals();
            let outside = |l: usize| {
                let i = lanes[l];
                !i.is_empty() && (i.lo < -1.0 || i.hi > 1.0)
            };
            let bad: Vec<usize> = (0..lanes.len()).filter(|&l| outside(l)).collect();
            if bad.is_empty() {
                continue;
            }
            let o = cx.operand(id as u32, 0);
            let (text, bare) = (&o.text, &o.bare);
            let always = bad.iter().all(|&l| lanes[l].lo > 1.0 || lanes[l].hi < -1.0);
            let which = super::lanes_phrase(&bad, lanes.len());
            let mut d = Diagnostic::new(
                Code::AsinAcosDomain,
                format!(
                    "`{name}` of `{text}`, which {} outside [-1, 1]{which}",
                    if always { "is always" } else { "can be" }
                ),
            )
            .primary(o.span, cx.value_text(arg))
            .note(format!(
                "`{name}` is NaN outside [-1, 1], and a NaN term makes the total NaN"
            ));
            if let Some(n) = cx.defaults_note(arg) {
                d = d.note(n);
            }
            out.push(d.help(format!(
                "clamp the argument, e.g. `{name}(clamp({bare}, -1, 1))`, or narrow the declared ranges"
            )));
        }
    }
}
