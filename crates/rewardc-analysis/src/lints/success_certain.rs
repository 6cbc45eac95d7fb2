//! `success-certain` (W0008).

use super::Lint;
use crate::context::Context;
use rewardc_diagnostics::{Code, Diagnostic};

/// ## What it does
///
/// Reports a `success` condition that is true for every input within the
/// declared ranges, with the ranges of the values it compares.
///
/// ## Why it matters
///
/// A success that always holds makes the success signal a constant: every
/// episode succeeds at the first step and there is nothing to learn. The
/// usual causes are a threshold larger than the workspace (metres where
/// centimetres were meant) or a comparison the wrong way round.
///
/// ## Example
///
/// ```reward
/// reward reach
/// input achieved: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from achieved_goal
/// input goal: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from desired_goal
/// param threshold = 5
/// success dist(achieved, goal) < threshold
/// term sparse = if success then 0 else -1
/// ```
///
/// ## Fix
///
/// Use a threshold in the inputs' unit (here metres):
///
/// ```reward
/// reward reach
/// input achieved: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from achieved_goal
/// input goal: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from desired_goal
/// param threshold = 0.05
/// success dist(achieved, goal) < threshold
/// term sparse = if success then 0 else -1
/// ```
pub struct SuccessCertain;

impl Lint for SuccessCertain {
    fn code(&self) -> Code {
        Code::SuccessCertain
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        let (Some(node), Some(set), Some(span)) =
            (cx.program.success, cx.ranges.success, cx.map.success)
        else {
            return;
        };
        if set.can_be_false {
            return;
        }
        let mut d = Diagnostic::new(
            Code::SuccessCertain,
            "`success` is always true within the declared ranges",
        )
        .primary(span, "always true");
        for n in cx.explain_condition(node) {
            d = d.note(n);
        }
        if let Some(n) = cx.defaults_note(node) {
            d = d.note(n);
        }
        out.push(d.help("a success that always holds teaches nothing: check the threshold and the direction of the comparison against the inputs' declared ranges"));
    }
}
