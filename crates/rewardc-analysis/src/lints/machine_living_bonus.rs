//! `machine-living-bonus` (W0021).

use super::Lint;
use crate::context::Context;
use crate::fmt;
use crate::machines::MachineFacts;
use rewardc_diagnostics::{Code, Diagnostic};

/// ## What it does
///
/// Reports a reward machine that pays a positive reward forever, whatever
/// the agent does once it gets there, in one of two shapes:
///
/// - a reached stage that no edge can leave and whose `pays` is positive
///   for every input within the declared ranges;
/// - a cycle of stages, each reached, through edges that can be taken,
///   whose stages and edges pay at least a positive amount per lap (the
///   lower ends of their `pays`, a stage's counted once per visit).
///
/// A stage the machine may stay in by choice (its guards not holding)
/// while it could leave is not reported.
///
/// ## Why it matters
///
/// It is `positive-living-reward` inside the automaton. In a stage that
/// is never left, every further step earns its pay: the reward no longer
/// depends on the behaviour, and where reaching the goal ends the episode
/// the agent earns more by not reaching it. Around a cycle, the agent can
/// earn more by going back and forth (grasp, drop, grasp again) than by
/// finishing the task.
///
/// ## Example
///
/// ```reward
/// reward pick
/// input d: scalar in 0 .. 1 from observation[0:1]
/// input h: scalar in 0.4 .. 1 from observation[1:2]
/// machine task {
///     stage reach
///     stage lifted pays 1
///     reach -> lifted when d < 0.02 and h > 0.5
/// }
/// ```
///
/// ## Fix
///
/// Pay the stage once, on the edge into it:
///
/// ```reward
/// reward pick
/// input d: scalar in 0 .. 1 from observation[0:1]
/// input h: scalar in 0.4 .. 1 from observation[1:2]
/// machine task {
///     stage reach
///     stage lifted
///     reach -> lifted when d < 0.02 and h > 0.5 pays 50
/// }
/// ```
pub struct MachineLivingBonus;

/// The lower end of a `pays` (0 without one); `None` when it is NaN-prone
/// or never computed.
fn least(cx: &Context<'_>, pays: Option<rewardc_ir::NodeId>) -> Option<f64> {
    match pays {
        None => Some(0.0),
        Some(p) => {
            let r = cx.ranges.scalar(p);
            (!r.is_empty() && !r.nan).then_some(r.lo)
        }
    }
}

/// The most stages a cycle may have: machines are small, and the search
/// for cycles is exponential in the worst case.
const MAX_CYCLE: usize = 12;

/// A simple cycle through takeable edges between reached stages, as its
/// edges, paying at least a positive amount per lap (the first one found).
fn positive_cycle(cx: &Context<'_>, m: &MachineFacts<'_>) -> Option<(Vec<usize>, f64)> {
    let stage_pay: Vec<Option<f64>> = m.machine.stages.iter().map(|s| least(cx, s.pays)).collect();
    let edge_pay: Vec<Option<f64>> = m.machine.edges.iter().map(|e| least(cx, e.pays)).collect();
    let usable = |j: usize| {
        let e = &m.machine.edges[j];
        m.takeable[j] && m.reachable[e.from as usize] && m.reachable[e.to as usize]
    };
    // Depth-first from each stage as the cycle's smallest stage.
    for start in 0..m.machine.stages.len() {
        let mut stack: Vec<(usize, Vec<usize>)> = vec![(start, vec![])];
        let mut steps = 0;
        while let Some((at, path)) = stack.pop() {
            steps += 1;
            if steps > 10_000 {
                break;
            }
            for j in m.edges_from(at) {
                let to = m.machine.edges[j].to as usize;
                if !usable(j) || to < start {
                    continue;
                }
                let mut p = path.clone();
                p.push(j);
                if to == start {
                    let lap: Option<f64> = p
                        .iter()
                        .map(|&j| {
                            let from = m.machine.edges[j].from as usize;
                            Some(stage_pay[from]? + edge_pay[j]?)
                        })
                        .sum();
                    if let Some(lap) = lap.filter(|&l| l > 0.0) {
                        return Some((p, lap));
                    }
                    continue;
                }
                let visited = path.iter().any(|&k| m.machine.edges[k].from as usize == to);
                if !visited && p.len() < MAX_CYCLE {
                    stack.push((to, p));
                }
            }
        }
    }
    None
}

impl Lint for MachineLivingBonus {
    fn code(&self) -> Code {
        Code::MachineLivingBonus
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        let steps = cx.config.episode_steps;
        for m in &cx.machines {
            let machine = &m.machine.name;
            for k in 0..m.machine.stages.len() {
                let Some(pays) = m.machine.stages[k].pays else {
                    continue;
                };
                let r = cx.ranges.scalar(pays);
                if !m.reachable[k] || !m.is_sink(k) || r.is_empty() || r.nan || r.lo <= 0.0 {
                    continue;
                }
                let name = m.stage_name(k);
                let amount = if r.is_point() {
                    fmt::num(r.lo)
                } else {
                    format!("at least {}", fmt::num(r.lo))
                };
                let mut d = Diagnostic::new(
                    Code::MachineLivingBonus,
                    format!("stage `{name}` of machine `{machine}` pays {amount} on every step once reached, and is never left"),
                )
                .primary(m.stages[k].pays.unwrap_or(m.stages[k].name), "paid on every step in the stage, whatever the agent does")
                .secondary(m.stages[k].name, "no edge out of this stage can be taken")
                .note(format!(
                    "over an episode of {steps} steps it adds up to {}: when reaching the goal ends the episode, the agent earns more by not reaching it",
                    fmt::num(r.lo * f64::from(steps))
                ));
                if let Some(n) = cx.defaults_note(pays) {
                    d = d.note(n);
                }
                out.push(d.help(format!(
                    "pay it once, on the edge into `{name}` (`... -> {name} when ... pays ...`), or make it a per-step cost"
                )));
            }
            if let Some((cycle, lap)) = positive_cycle(cx, m) {
                let mut stages: Vec<&str> = cycle
                    .iter()
                    .map(|&j| m.stage_name(m.machine.edges[j].from as usize))
                    .collect();
                stages.push(stages[0]);
                let mut d = Diagnostic::new(
                    Code::MachineLivingBonus,
                    format!(
                        "machine `{machine}` can cycle `{}`, paying at least {} a lap",
                        stages.join(" -> "),
                        fmt::num(lap)
                    ),
                )
                .primary(m.edges[cycle[0]].ends, "the cycle starts here");
                for &j in &cycle[1..] {
                    d = d.secondary(m.edges[j].ends, "and goes on here");
                }
                out.push(
                    d.note("every lap pays again, so going round the cycle can earn more than finishing the task")
                        .help("pay progress once: let the edges back cost what the edges forward pay, or pay the stages of the cycle nothing"),
                );
            }
        }
    }
}
