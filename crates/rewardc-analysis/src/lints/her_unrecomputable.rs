//! `her-unrecomputable` (W0014).

use super::Lint;
use crate::context::Context;
use rewardc_diagnostics::{Code, Diagnostic, Span};
use rewardc_ir::{NodeId, Source};

/// ## What it does
///
/// In a goal-conditioned reward (one with an input `from desired_goal`),
/// reports a term or `success` that reads an input `from info.KEY`.
///
/// ## Why it matters
///
/// Hindsight experience replay (HER) takes stored transitions, swaps in a
/// goal that was actually achieved, and recomputes their reward. It can
/// recompute everything the reward reads from `achieved_goal`,
/// `desired_goal`, `observation` and `action`, which are stored with the
/// transition, but not the step's `info`: that was computed once, by the
/// environment, for the original goal. A reward that reads `info` (a
/// distance, an `is_success` flag) gives relabeled transitions the
/// original goal's value, and HER then learns from wrong rewards. If the
/// info value does not depend on the goal at all (a contact force, say),
/// allow the lint on that line.
///
/// ## Example
///
/// ```reward
/// reward from_info
/// input achieved: vec3 from achieved_goal
/// input goal: vec3 from desired_goal
/// input distance: scalar in 0 .. 2 from info.distance
/// success distance < 0.05
/// term sparse = if success then 0 else -1
/// ```
///
/// ## Fix
///
/// Compute the value from the goal-space inputs instead:
///
/// ```reward
/// reward from_info
/// input achieved: vec3 from achieved_goal
/// input goal: vec3 from desired_goal
/// success dist(achieved, goal) < 0.05
/// term sparse = if success then 0 else -1
/// ```
pub struct HerUnrecomputable;

impl Lint for HerUnrecomputable {
    fn code(&self) -> Code {
        Code::HerUnrecomputable
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        if !cx.is_goal_conditioned() {
            return;
        }
        let mut users: Vec<(String, NodeId, Span)> = Vec::new();
        if let (Some(node), Some(span)) = (cx.program.success, cx.map.success) {
            users.push(("`success`".into(), node, span));
        }
        for (k, t) in cx.program.terms.iter().enumerate() {
            users.push((format!("term `{}`", t.name), t.value, cx.term_span(k)));
        }
        for (who, node, span) in users {
            for &i in &cx.deps.node(node).inputs {
                let Some(src @ Source::Info { .. }) = cx.input_source(i) else {
                    continue;
                };
                let name = cx.input_name(i);
                out.push(
                    Diagnostic::new(
                        Code::HerUnrecomputable,
                        format!("{who} reads `{name}` from `{src}`, which HER cannot recompute for a relabeled goal"),
                    )
                    .primary(span, format!("reads `{name}`"))
                    .secondary(cx.input_span(i), format!("`{name}` comes from `{src}`"))
                    .note("HER relabels stored transitions with another goal and recomputes their reward; `info` was computed by the environment for the original goal")
                    .help(format!(
                        "compute `{name}` from inputs `from achieved_goal`, `from desired_goal` or `from observation[..]`; \
                         if it does not depend on the goal, write `# rewardc: allow(her-unrecomputable)` above this line"
                    )),
                );
            }
        }
    }
}
