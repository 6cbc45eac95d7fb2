//! `inescapable-stage` (W0020, a note).

use super::Lint;
use crate::context::Context;
use crate::machines::stage_read_by_name;
use rewardc_diagnostics::{Code, Diagnostic};

/// ## What it does
///
/// Notes a reached stage of a reward machine that no run can leave,
/// unless it looks like where the task ends:
///
/// - a stage with edges out whose guards can never be taken (each always
///   false within the declared ranges, or shadowed by an earlier edge
///   whose guard is always true) is always reported;
/// - a stage with no edge out is reported unless it is the machine's last
///   stage or another declaration reads it by name (`MACHINE.STAGE` in
///   `success` or a term), the usual shapes of a final stage.
///
/// A stage that pays a positive reward and cannot be left is
/// `machine-living-bonus`'s concern, and is left to it.
///
/// ## Why it matters
///
/// Once in such a stage, the machine stays in it for the rest of the
/// episode, so nothing the agent does afterwards changes the stage, and
/// the stages after it are out of reach. Where the edges out were written
/// and cannot fire, a threshold or a range is wrong; where there are none,
/// an edge may be missing (back to an earlier stage after dropping the
/// object, for one).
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
///     grasp -> reach when d < 0
/// }
/// term grasped = if task.grasp then 0.1 else 0
/// ```
///
/// ## Fix
///
/// Give the stage an edge out that can be taken:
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
///     grasp -> reach when d > 0.05
/// }
/// term grasped = if task.grasp then 0.1 else 0
/// ```
pub struct InescapableStage;

impl Lint for InescapableStage {
    fn code(&self) -> Code {
        Code::InescapableStage
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        for m in &cx.machines {
            let last = m.machine.stages.len() - 1;
            for k in 0..m.machine.stages.len() {
                if !m.reachable[k] || !m.is_sink(k) {
                    continue;
                }
                let pays = m.machine.stages[k].pays.map(|p| cx.ranges.scalar(p));
                if pays.is_some_and(|r| !r.is_empty() && r.lo > 0.0) {
                    continue;
                }
                let name = m.stage_name(k);
                let machine = &m.machine.name;
                let out_edges = m.edges_from(k);
                let d = if out_edges.is_empty() {
                    if k == last || stage_read_by_name(cx.file, machine, name) {
                        continue;
                    }
                    Diagnostic::new(
                        Code::InescapableStage,
                        format!("stage `{name}` of machine `{machine}` has no edge out"),
                    )
                    .primary(m.stages[k].name, "once in it, the machine stays for the rest of the episode")
                    .help(format!(
                        "add an edge out of `{name}`, or, if the task ends in it, declare it last or read `{machine}.{name}` in `success`"
                    ))
                } else {
                    let mut d = Diagnostic::new(
                        Code::InescapableStage,
                        format!("stage `{name}` of machine `{machine}` is never left: no edge out of it can be taken"),
                    )
                    .primary(m.stages[k].name, "once in it, the machine stays for the rest of the episode");
                    for &j in &out_edges {
                        let g = m.machine.edges[j].guard;
                        let label = if cx.ranges.node(g).bool_set().can_be_true {
                            "shadowed by an earlier edge whose guard is always true"
                        } else {
                            "always false within the declared ranges"
                        };
                        d = d.secondary(m.edges[j].guard, label);
                        for n in cx.explain_condition(g) {
                            d = d.note(n);
                        }
                    }
                    d.help("check the guards' thresholds against the inputs' declared ranges")
                };
                out.push(d);
            }
        }
    }
}
