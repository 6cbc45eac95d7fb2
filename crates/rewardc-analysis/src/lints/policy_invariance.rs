//! `policy-invariance` (W0016, a note).

use super::Lint;
use crate::context::Context;
use rewardc_diagnostics::{Code, Diagnostic};

/// ## What it does
///
/// Notes each term that depends on the state (or the action) and is
/// neither the success signal (a term that reads `success`) nor a
/// `shaping` term, which is potential-based by construction. It is a note,
/// not a warning: changing the optimal policy is often the point.
///
/// ## Why it matters
///
/// Ng, Harada & Russell (1999) showed that adding a shaping reward
/// `F(s, s') = gamma * PHI(s') - PHI(s)`, for any potential `PHI` of the
/// state, never changes which policy is optimal, and that other shaping
/// rewards can: an agent may learn to collect the shaping reward instead
/// of solving the task. A term such as `-sum(w * abs(grip - goal))` is not
/// of that form, so the optimal policy of the shaped reward may differ from
/// the sparse task's. The paper's shaped rewards do this on purpose (the
/// arm learns to settle one axis first), so the note describes them
/// truthfully rather than flagging an error. When only faster learning is
/// wanted, write the term as a potential.
///
/// ## Example
///
/// ```reward
/// reward shaped
/// input grip: vec3 from observation[0:3]
/// input achieved: vec3 from achieved_goal
/// input goal: vec3 from desired_goal
/// success dist(achieved, goal) < 0.05
/// term sparse = if success then 0 else -1
/// term approach = -0.1 * dist(grip, goal)
/// ```
///
/// ## Fix
///
/// Nothing, if the term is meant to change the behaviour. To shape
/// learning without changing the optimal policy, declare it as a potential
/// with `shaping NAME = PHI` (which needs the agent's discount as
/// `param gamma`):
///
/// ```reward
/// reward shaped
/// input grip: vec3 from observation[0:3]
/// input achieved: vec3 from achieved_goal
/// input goal: vec3 from desired_goal
/// param gamma = 0.98
/// success dist(achieved, goal) < 0.05
/// term sparse = if success then 0 else -1
/// shaping approach = -0.1 * dist(grip, goal)
/// ```
pub struct PolicyInvariance;

impl Lint for PolicyInvariance {
    fn code(&self) -> Code {
        Code::PolicyInvariance
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        let signal = cx.success_terms();
        if signal.is_empty() {
            return;
        }
        for (k, term) in cx.program.terms.iter().enumerate() {
            let deps = cx.deps.node(term.value);
            // A machine's own term is the task's reward, as the success signal is.
            let machine = cx.machines.iter().any(|m| m.machine.term as usize == k);
            if signal.contains(&k) || cx.is_shaping(k) || machine || deps.inputs.is_empty() {
                continue;
            }
            let mut names: Vec<String> = Vec::new();
            for &i in &deps.inputs {
                let n = format!("`{}`", cx.input_name(i));
                if !names.contains(&n) {
                    names.push(n);
                }
            }
            out.push(
                Diagnostic::new(
                    Code::PolicyInvariance,
                    format!("term `{}` is not potential-based and may change the optimal policy", term.name),
                )
                .primary(cx.term_span(k), format!("depends on {}", names.join(", ")))
                .note("a term of the form `gamma * PHI(next) - PHI(prev)` never changes which policy is optimal (Ng, Harada & Russell 1999); other state-dependent terms can")
                .note("this may be intended: the paper's shaped rewards change how the arm moves on purpose")
                .help(format!(
                    "to speed up learning without changing the optimal policy, write it as a potential: `shaping {} = ...` with `param gamma`",
                    term.name
                )),
            );
        }
    }
}
