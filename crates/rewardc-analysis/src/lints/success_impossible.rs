//! `success-impossible` (W0007).

use super::Lint;
use crate::context::Context;
use rewardc_diagnostics::{Code, Diagnostic};

/// ## What it does
///
/// Reports a `success` condition that is false for every input within the
/// declared ranges, with the ranges of the values it compares.
///
/// ## Why it matters
///
/// If the agent can never succeed, the success signal is a constant and
/// teaches nothing; HER cannot help either, since no relabeled goal
/// succeeds. The usual causes are a threshold in the wrong unit
/// (centimetres against metres), a comparison the wrong way round, or
/// ranges that do not overlap.
///
/// ## Example
///
/// ```reward
/// reward reach
/// input achieved: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from achieved_goal
/// input goal: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from desired_goal
/// success dist(achieved, goal) > 5
/// term sparse = if success then 0 else -1
/// ```
///
/// ## Fix
///
/// Compare the right way, with a threshold in the inputs' unit:
///
/// ```reward
/// reward reach
/// input achieved: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from achieved_goal
/// input goal: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from desired_goal
/// param threshold = 0.05
/// success dist(achieved, goal) < threshold
/// term sparse = if success then 0 else -1
/// ```
pub struct SuccessImpossible;

impl Lint for SuccessImpossible {
    fn code(&self) -> Code {
        Code::SuccessImpossible
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        let (Some(node), Some(set), Some(span)) =
            (cx.program.success, cx.ranges.success, cx.map.success)
        else {
            return;
        };
        if set.can_be_true {
            return;
        }
        let mut d = Diagnostic::new(
            Code::SuccessImpossible,
            "`success` is never true within the declared ranges",
        )
        .primary(span, "always false");
        for n in cx.explain_condition(node) {
            d = d.note(n);
        }
        if let Some(n) = cx.defaults_note(node) {
            d = d.note(n);
        }
        out.push(d.help("the agent can never succeed: check the threshold and the direction of the comparison against the inputs' declared ranges"));
    }
}
