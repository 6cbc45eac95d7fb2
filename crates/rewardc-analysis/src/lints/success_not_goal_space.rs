//! `success-not-goal-space` (W0015).

use super::Lint;
use crate::context::Context;
use rewardc_diagnostics::{Code, Diagnostic};
use rewardc_ir::Source;

/// ## What it does
///
/// In a goal-conditioned reward (one with an input `from desired_goal`),
/// reports a `success` that reads an input outside goal space: anything
/// but inputs `from achieved_goal` and `from desired_goal` (params are
/// fine). Inputs `from info.KEY` are reported by `her-unrecomputable`
/// instead.
///
/// ## Why it matters
///
/// HER decides whether a relabeled transition succeeded from its achieved
/// and desired goals alone: Gymnasium-Robotics' `compute_reward` takes
/// `achieved_goal`, `desired_goal` and `info`, and goal-conditioned
/// algorithms assume that success means "the achieved goal is close to the
/// desired one". A success that also reads the observation or the action
/// (the gripper's position, its speed) can disagree with what the
/// relabeled goal means, and the value it needs may not be at hand where
/// the reward is recomputed. Put such conditions in a term instead.
///
/// ## Example
///
/// ```reward
/// reward still
/// input grip: vec3 from observation[0:3]
/// input achieved: vec3 from achieved_goal
/// input goal: vec3 from desired_goal
/// success dist(achieved, goal) < 0.05 and dist(grip, achieved) < 0.02
/// term sparse = if success then 0 else -1
/// ```
///
/// ## Fix
///
/// Keep `success` in goal space, and reward the other condition in a term:
///
/// ```reward
/// reward still
/// input grip: vec3 from observation[0:3]
/// input achieved: vec3 from achieved_goal
/// input goal: vec3 from desired_goal
/// success dist(achieved, goal) < 0.05
/// term sparse = if success then 0 else -1
/// term holding = if dist(grip, achieved) < 0.02 then 0 else -0.1
/// ```
pub struct SuccessNotGoalSpace;

impl Lint for SuccessNotGoalSpace {
    fn code(&self) -> Code {
        Code::SuccessNotGoalSpace
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        let (Some(node), Some(span)) = (cx.program.success, cx.map.success) else {
            return;
        };
        if !cx.is_goal_conditioned() {
            return;
        }
        let outside: Vec<u32> = cx
            .deps
            .node(node)
            .inputs
            .iter()
            .copied()
            .filter(|&i| match cx.input_source(i) {
                Some(s) => !s.is_goal() && !matches!(s, Source::Info { .. }),
                None => true,
            })
            .collect();
        if outside.is_empty() {
            return;
        }
        let names: Vec<String> = outside
            .iter()
            .map(|&i| format!("`{}`", cx.input_name(i)))
            .collect();
        let (list, which) = match names.as_slice() {
            [one] => (one.clone(), "which is not in goal space"),
            [init @ .., last] => (
                format!("{} and {last}", init.join(", ")),
                "which are not in goal space",
            ),
            [] => unreachable!(),
        };
        let mut d = Diagnostic::new(
            Code::SuccessNotGoalSpace,
            format!("`success` reads {list}, {which}"),
        )
        .primary(span, "reads inputs outside goal space");
        for &i in &outside {
            let name = cx.input_name(i);
            let from = match cx.input_source(i) {
                Some(s) => format!("`{name}` comes from `{s}`"),
                None => format!("`{name}` has no `from` clause"),
            };
            d = d.secondary(cx.input_span(i), from);
        }
        out.push(
            d.note("HER recomputes success for relabeled goals from `achieved_goal` and `desired_goal`; a success that reads other state may be wrong for them")
                .help("decide `success` from inputs `from achieved_goal` and `from desired_goal` only, and reward other conditions in a term"),
        );
    }
}
