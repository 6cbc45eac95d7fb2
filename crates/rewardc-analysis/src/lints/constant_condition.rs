//! `constant-condition` (W0009).

use super::Lint;
use crate::context::Context;
use rewardc_diagnostics::{Code, Diagnostic};
use rewardc_ir::Op;
use std::collections::BTreeSet;

/// ## What it does
///
/// Reports the condition of an `if` that has the same value for every input
/// within the declared ranges, and labels the arm that is never chosen.
/// Conditions that read only params are left alone (they are switches a
/// user overrides), and so are conditions on `success`, which
/// `success-impossible` and `success-certain` cover.
///
/// ## Why it matters
///
/// A constant condition means one arm of the `if` can never matter: a
/// penalty that never applies, a bonus that is always paid. It is usually a
/// threshold in the wrong unit or a comparison against the wrong input.
///
/// ## Example
///
/// ```reward
/// reward lift
/// input height: scalar in 0.35 .. 0.9 from observation[2:3]
/// term lifted = if height > 40 then 1 else 0
/// ```
///
/// ## Fix
///
/// Compare against a value the input can reach (here metres, not
/// centimetres):
///
/// ```reward
/// reward lift
/// input height: scalar in 0.35 .. 0.9 from observation[2:3]
/// term lifted = if height > 0.4 then 1 else 0
/// ```
pub struct ConstantCondition;

impl Lint for ConstantCondition {
    fn code(&self) -> Code {
        Code::ConstantCondition
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        let mut seen = BTreeSet::new();
        for (id, node) in cx.program.nodes.iter().enumerate() {
            let Op::Select { cond, .. } = node.op else {
                continue;
            };
            let id = id as u32;
            let deps = cx.deps.node(cond);
            // A machine's own selects (taking an edge, paying a stage) are
            // the machine lints' concern, which name the edge and the stage.
            if deps.success
                || cx.is_machine_internal(cond)
                || (deps.inputs.is_empty() && !deps.params.is_empty())
                || !seen.insert(cond)
            {
                continue;
            }
            let Some(value) = cx.ranges.node(cond).bool_set().constant() else {
                continue;
            };
            let (c, dead) = (cx.operand(id, 0), cx.operand(id, if value { 2 } else { 1 }));
            let kept = if value { "`then`" } else { "`else`" };
            let mut d = Diagnostic::new(
                Code::ConstantCondition,
                format!(
                    "condition `{}` is always {value} within the declared ranges",
                    c.bare
                ),
            )
            .primary(c.span, format!("always {value}"))
            .secondary(dead.span, "never chosen");
            for n in cx.explain_condition(cond) {
                d = d.note(n);
            }
            if let Some(n) = cx.defaults_note(cond) {
                d = d.note(n);
            }
            out.push(d.help(format!("keep only the {kept} arm, or check the comparison against the declared ranges of the inputs it reads")));
        }
    }
}
