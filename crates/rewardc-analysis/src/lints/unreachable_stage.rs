//! `unreachable-stage` (W0019).

use super::Lint;
use crate::context::Context;
use rewardc_diagnostics::{Code, Diagnostic};

/// ## What it does
///
/// Reports a stage of a reward machine that no run of edges from the
/// first stage reaches. An edge counts when it can be taken: its guard can
/// be true within the declared ranges (the interval analysis, with the
/// states at their fixpoint), and no earlier edge out of the same stage
/// has a guard that is always true. So a stage is reported both when no
/// edge leads to it and when every edge that does has a guard that can
/// never hold, or starts in a stage that is itself never reached.
///
/// ## Why it matters
///
/// A stage that is never reached pays nothing and reads nothing: its
/// `pays`, its edges out and every `MACHINE.STAGE` test of it are dead.
/// Usually an edge is missing or points to the wrong stage, or a guard's
/// threshold lies outside the range of what it compares (a distance
/// compared with a negative number), and the task the machine describes
/// cannot be completed.
///
/// ## Example
///
/// ```reward
/// reward pick
/// input d: scalar in 0 .. 1 from observation[0:1]
/// input h: scalar in 0.4 .. 1 from observation[1:2]
/// machine task {
///     stage reach
///     stage grasp
///     stage lift pays 1
///     reach -> grasp when d < 0.02
///     grasp -> lift when h < 0.3
/// }
/// ```
///
/// ## Fix
///
/// Give the stage an edge that can be taken:
///
/// ```reward
/// reward pick
/// input d: scalar in 0 .. 1 from observation[0:1]
/// input h: scalar in 0.4 .. 1 from observation[1:2]
/// machine task {
///     stage reach
///     stage grasp
///     stage lift pays 1
///     reach -> grasp when d < 0.02
///     grasp -> lift when h > 0.5
/// }
/// ```
pub struct UnreachableStage;

impl Lint for UnreachableStage {
    fn code(&self) -> Code {
        Code::UnreachableStage
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        for m in &cx.machines {
            let first = m.stage_name(0);
            for k in 0..m.machine.stages.len() {
                if m.reachable[k] {
                    continue;
                }
                let name = m.stage_name(k);
                let mut d = Diagnostic::new(
                    Code::UnreachableStage,
                    format!(
                        "stage `{name}` of machine `{}` is never reached",
                        m.machine.name
                    ),
                )
                .primary(
                    m.stages[k].name,
                    format!("no run of edges from `{first}` reaches it"),
                );
                let into: Vec<usize> = (0..m.machine.edges.len())
                    .filter(|&j| {
                        m.machine.edges[j].to as usize == k && m.machine.edges[j].from as usize != k
                    })
                    .collect();
                if into.is_empty() {
                    d = d.note(format!("no edge leads to `{name}`"));
                }
                for &j in &into {
                    let from = m.machine.edges[j].from as usize;
                    let e = m.edge_text(j);
                    if !m.takeable[j] {
                        let g = m.machine.edges[j].guard;
                        let why = if cx.ranges.node(g).bool_set().can_be_true {
                            "an earlier edge out of the same stage is always taken".to_string()
                        } else {
                            format!("its guard is always false within the declared ranges{}", {
                                let notes = cx.explain_condition(g);
                                if notes.is_empty() {
                                    String::new()
                                } else {
                                    format!(" ({})", notes.join("; "))
                                }
                            })
                        };
                        d = d.secondary(m.edges[j].guard, format!("`{e}` is never taken"));
                        d = d.note(format!("`{e}` is never taken: {why}"));
                    } else if !m.reachable[from] {
                        d = d.secondary(
                            m.edges[j].ends,
                            format!("`{}` is never reached either", m.stage_name(from)),
                        );
                    }
                }
                out.push(d.help(format!(
                    "add an edge into `{name}` from a stage that is reached, with a guard that can hold, or remove the stage"
                )));
            }
        }
    }
}
