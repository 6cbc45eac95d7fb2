//! `unused-input` (W0010).

use super::Lint;
use crate::context::Context;
use rewardc_diagnostics::{Code, Diagnostic};

/// ## What it does
///
/// Reports an input that no term and no `success` uses, directly or through
/// lets.
///
/// ## Why it matters
///
/// Every declared input must still be supplied by the host on every step,
/// so an unused one costs a column of data and suggests a mistake: a term
/// that was meant to read it reads something else, or a penalty was
/// deleted but its input was not.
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
/// ```
///
/// ## Fix
///
/// Remove the input, or use it:
///
/// ```reward
/// reward reach
/// input achieved: vec3 from achieved_goal
/// input goal: vec3 from desired_goal
/// success dist(achieved, goal) < 0.05
/// term sparse = if success then 0 else -1
/// ```
pub struct UnusedInput;

impl Lint for UnusedInput {
    fn code(&self) -> Code {
        Code::UnusedInput
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        for (i, input) in cx.program.inputs.iter().enumerate() {
            // Previous-state copies made for `shaping` are not declared by the user.
            if input.prev_of.is_some() || cx.usage.is_used(&input.name) {
                continue;
            }
            // A machine is a term (its reward), so only a `state` is a state here.
            let (what, help) = if input.source == Some(rewardc_ir::Source::State) {
                (
                    "state",
                    format!("read it (or `next.{}`) in a term: a host keeps and feeds back every state on every step", input.name),
                )
            } else {
                (
                    "input",
                    "use it in a term: a host must supply every declared input on every step"
                        .to_string(),
                )
            };
            let d = Diagnostic::new(
                Code::UnusedInput,
                format!(
                    "{what} `{}` is not used by any term or `success`",
                    input.name
                ),
            )
            .primary(cx.input_span(i as u32), "never used");
            out.push(
                super::unused_note(cx, d, &input.name)
                    .help(format!("remove `{}`, or {help}", input.name)),
            );
        }
    }
}
