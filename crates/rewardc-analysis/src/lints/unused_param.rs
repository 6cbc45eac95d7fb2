//! `unused-param` (W0011).

use super::Lint;
use crate::context::Context;
use rewardc_diagnostics::{Code, Diagnostic};

/// ## What it does
///
/// Reports a param that no term and no `success` uses, directly or through
/// lets, other params or input ranges.
///
/// ## Why it matters
///
/// A param is a knob a user overrides (`rewardc eval --param`, a sweep in
/// Python). One that nothing reads does nothing when it is turned: a sweep
/// over it measures noise. Often a term was meant to use it and uses a
/// literal instead.
///
/// ## Example
///
/// ```reward
/// reward reach
/// input achieved: vec3 from achieved_goal
/// input goal: vec3 from desired_goal
/// param threshold = 0.05
/// success dist(achieved, goal) < 0.05
/// term sparse = if success then 0 else -1
/// ```
///
/// ## Fix
///
/// Use the param where its value was written out:
///
/// ```reward
/// reward reach
/// input achieved: vec3 from achieved_goal
/// input goal: vec3 from desired_goal
/// param threshold = 0.05
/// success dist(achieved, goal) < threshold
/// term sparse = if success then 0 else -1
/// ```
pub struct UnusedParam;

impl Lint for UnusedParam {
    fn code(&self) -> Code {
        Code::UnusedParam
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        for (i, param) in cx.program.params.iter().enumerate() {
            if cx.usage.is_used(&param.name) {
                continue;
            }
            let d = Diagnostic::new(
                Code::UnusedParam,
                format!(
                    "param `{}` is not used by any term or `success`",
                    param.name
                ),
            )
            .primary(cx.map.params[i], "never used");
            out.push(super::unused_note(cx, d, &param.name).help(format!(
                "remove `{}`, or use it where its value is written out: overriding it changes nothing",
                param.name
            )));
        }
    }
}
