//! `sqrt-of-negative` (W0003).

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
        for (id, node) in cx.program.nodes.iter().enumerate() {
            let Op::Unary {
                op: UnaryOp::Sqrt,
                arg,
            } = node.op
            else {
                continue;
            };
            let lanes = cx.ranges.node(arg).intervals();
            let bad: Vec<usize> = (0..lanes.len())
                .filter(|&l| !lanes[l].is_empty() && lanes[l].lo < 0.0)
                .collect();
            if bad.is_empty() {
                continue;
            }
            let o = cx.operand(id as u32, 0);
            let (text, bare) = (&o.text, &o.bare);
            let always = bad.iter().all(|&l| lanes[l].hi < 0.0);
            let which = super::lanes_phrase(&bad, lanes.len());
            let mut d = Diagnostic::new(
                Code::SqrtOfNegative,
                format!(
                    "`sqrt` of `{text}`, which {}{which}",
                    if always {
                        "is always negative"
                    } else {
                        "can be negative"
                    }
                ),
            )
            .primary(o.span, cx.value_text(arg))
            .note(
                "the square root of a negative number is NaN, and a NaN term makes the total NaN",
            );
            if let Some(n) = cx.defaults_note(arg) {
                d = d.note(n);
            }
            out.push(d.help(format!("keep the argument non-negative, e.g. `sqrt(max({bare}, 0))`, or narrow the declared ranges")));
        }
    }
}
