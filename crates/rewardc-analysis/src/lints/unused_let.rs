//! `unused-let` (W0012).

use super::Lint;
use crate::context::Context;
use rewardc_diagnostics::{Code, Diagnostic};

/// ## What it does
///
/// Reports a `let` that no term and no `success` uses, directly or through
/// other lets.
///
/// ## Why it matters
///
/// An unused let is dead code at best; more often it is a term that was
/// meant to be added to the reward and never was (`let` where `term` was
/// meant), so the reward silently lacks it.
///
/// ## Example
///
/// ```reward
/// reward reach
/// input grip: vec3 from observation[0:3]
/// input achieved: vec3 from achieved_goal
/// input goal: vec3 from desired_goal
/// success dist(achieved, goal) < 0.05
/// term sparse = if success then 0 else -1
/// let approach = -dist(grip, achieved)
/// ```
///
/// ## Fix
///
/// Make it a term if it belongs in the reward, or remove it:
///
/// ```reward
/// reward reach
/// input grip: vec3 from observation[0:3]
/// input achieved: vec3 from achieved_goal
/// input goal: vec3 from desired_goal
/// success dist(achieved, goal) < 0.05
/// term sparse = if success then 0 else -1
/// term approach = -dist(grip, achieved)
/// ```
pub struct UnusedLet;

impl Lint for UnusedLet {
    fn code(&self) -> Code {
        Code::UnusedLet
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        for (i, l) in cx.program.lets.iter().enumerate() {
            if cx.usage.is_used(&l.name) {
                continue;
            }
            let d = Diagnostic::new(
                Code::UnusedLet,
                format!("let `{}` is not used by any term or `success`", l.name),
            )
            .primary(cx.map.lets[i], "never used");
            let help = if l.ty == rewardc_ir::Type::Scalar {
                format!(
                    "write `term {}` if it belongs in the reward, or remove it",
                    l.name
                )
            } else {
                format!("use `{}` in a term, or remove it", l.name)
            };
            out.push(super::unused_note(cx, d, &l.name).help(help));
        }
    }
}
