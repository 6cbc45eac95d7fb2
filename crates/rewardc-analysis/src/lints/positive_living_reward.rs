//! `positive-living-reward` (W0002).

use super::Lint;
use crate::context::Context;
use crate::fmt;
use rewardc_diagnostics::{Code, Diagnostic};

/// ## What it does
///
/// Reports a term that reads no input and is positive: the agent is paid the
/// same amount on every step, whatever it does.
///
/// ## Why it matters
///
/// A reward paid per step is a reward for staying alive. Where reaching the
/// goal (or failing) ends the episode, every extra step earns more, so the
/// best policy is to avoid ending it: to hover near the goal instead of
/// reaching it. Where episodes have a fixed length, the constant changes
/// nothing but the scale of the returns. A constant per-step cost (a
/// negative term) has the opposite, usually intended, effect: it asks for
/// speed.
///
/// ## Example
///
/// ```reward
/// reward alive
/// input achieved: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from achieved_goal
/// input goal: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from desired_goal
/// param bonus = 0.1
/// success dist(achieved, goal) < 0.05
/// term sparse = if success then 1 else 0
/// term alive = bonus
/// ```
///
/// ## Fix
///
/// Make the per-step constant a cost, or pay the bonus only on success:
///
/// ```reward
/// reward alive
/// input achieved: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from achieved_goal
/// input goal: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from desired_goal
/// param bonus = 0.1
/// success dist(achieved, goal) < 0.05
/// term sparse = if success then 1 else 0
/// term living_cost = -bonus
/// ```
pub struct PositiveLivingReward;

impl Lint for PositiveLivingReward {
    fn code(&self) -> Code {
        Code::PositiveLivingReward
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        for (k, term) in cx.program.terms.iter().enumerate() {
            let r = cx.term_range(k);
            if !cx.deps.is_constant(term.value) || r.is_empty() || r.nan || r.lo <= 0.0 {
                continue;
            }
            let name = &term.name;
            let amount = if r.is_point() {
                format!("a constant {}", fmt::num(r.lo))
            } else {
                format!("at least {}", fmt::num(r.lo))
            };
            let mut d = Diagnostic::new(Code::PositiveLivingReward, format!("term `{name}` pays {amount} on every step"))
                .primary(cx.term_span(k), "paid on every step, whatever the agent does")
                .note(format!(
                    "over an episode of {} steps it adds {}: when reaching the goal ends the episode, the agent earns more by not reaching it",
                    cx.config.episode_steps,
                    fmt::num(r.lo * cx.config.episode_steps as f64)
                ));
            if let Some(n) = cx.defaults_note(term.value) {
                d = d.note(n);
            }
            out.push(d.help(format!(
                "make `{name}` a per-step cost (negative), or pay it only on success: `if success then ... else 0`"
            )));
        }
    }
}
