//! `goal-dependent-state` (W0023, a note).

use super::Lint;
use crate::context::Context;
use crate::goal::{goal_dependent_states_with, GoalDependence, GoalPath};
use rewardc_diagnostics::{Code, Diagnostic};

/// ## What it does
///
/// Notes a reward whose state depends on the desired goal: a `state` or
/// a machine whose update reads an input `from desired_goal`, through
/// lets, guards or other states (`achieved_goal` and
/// `prev.achieved_goal` are what the agent did, and do not count). It
/// names each such state and says what relabeling it costs.
///
/// ## Why it matters
///
/// Hindsight experience replay (HER) replaces the goal of a stored
/// transition and recomputes its reward. A state that depends on the
/// goal has, for the new goal, another value than the one stored: it
/// must be recomputed from the episode's start up to the transition,
/// so a relabeled sample at step index `t` of its episode costs up to
/// `t + 1` rows of the kernel instead of one. `rewardc.her.RewardHerReplayBuffer`
/// stores each transition's state and recomputes what depends on the
/// goal, batched over the sample; the rest it takes as stored. A plain
/// HER buffer (Stable-Baselines3's `HerReplayBuffer`) calls
/// `compute_reward` on one transition at a time, which cannot recompute
/// the episode, so `rewardc.wrap`'s `compute_reward` refuses such a
/// reward rather than return the stored goal's state.
///
/// ## Example
///
/// ```reward
/// reward placed_once
/// input object: vec3 from achieved_goal
/// input goal: vec3 from desired_goal
/// state placed: bool init false next placed or dist(object, goal) < 0.05
/// term bonus = if next.placed then 1 else 0
/// ```
///
/// ## Fix
///
/// Nothing, when the memory is meant: train with
/// `RewardHerReplayBuffer`. A state over what the agent did alone (the
/// achieved goal, the observation) is relabeled as stored, at no cost:
///
/// ```reward
/// reward placed_once
/// input object: vec3 from achieved_goal
/// input goal: vec3 from desired_goal
/// state lifted: bool init false next lifted or object.z > 0.45
/// term bonus = if next.lifted and dist(object, goal) < 0.05 then 1 else 0
/// ```
pub struct GoalDependentState;

impl Lint for GoalDependentState {
    fn code(&self) -> Code {
        Code::GoalDependentState
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        let dependent = goal_dependent_states_with(cx.program, &cx.deps);
        let Some(first) = dependent.first() else {
            return;
        };
        let p = cx.program;
        let name = |k: u32| p.states[k as usize].name.as_str();
        let what = |k: u32| {
            let kind = if p.machines.iter().any(|m| m.state == k) {
                "machine"
            } else {
                "state"
            };
            format!("{kind} `{}`", name(k))
        };
        let span = |k: u32| cx.input_span(p.states[k as usize].slot);
        let why = |d: &GoalDependence| match d.path {
            GoalPath::Reads { input } => {
                format!("reads `{}`, the desired goal", cx.input_name(input))
            }
            GoalPath::Through { state } => {
                format!("reads {}, which depends on the goal", what(state))
            }
        };
        let listed: Vec<String> = dependent.iter().map(|d| what(d.state)).collect();
        // The subject, its verb, and the pronouns for it as object and subject.
        let (subject, verb, it, they) = match listed.as_slice() {
            [one] => (one.clone(), "depends", "it", "it is"),
            [init @ .., last] => (
                format!("{} and {last}", init.join(", ")),
                "depend",
                "them",
                "they are",
            ),
            [] => unreachable!("at least one state"),
        };
        let steps = cx.config.episode_steps;
        let mut d = Diagnostic::new(
            Code::GoalDependentState,
            format!("{subject} {verb} on the desired goal, so a relabeled reward recomputes {it} along the stored episode"),
        )
        .primary(span(first.state), why(first));
        for other in &dependent[1..] {
            d = d.secondary(span(other.state), why(other));
        }
        out.push(
            d.note(format!(
                "for a relabeled goal, {they} recomputed from the episode's start up to the transition: a sample at step index `t` of its episode \
                 costs `t + 1` kernel rows (up to {steps} in an episode of {steps} steps), against 1 without goal-dependent state"
            ))
            .note("a plain HER buffer (Stable-Baselines3's `HerReplayBuffer`, which calls `compute_reward` on one transition) cannot relabel it: `compute_reward` refuses it")
            .help("train with `rewardc.her.RewardHerReplayBuffer`, which stores each transition's state and recomputes what depends on the goal"),
        );
    }
}
