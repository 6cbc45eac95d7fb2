//! `overlapping-guards` (W0018).

use super::Lint;
use crate::context::{value, Context};
use crate::guards::{implies, overlap, Overlap};
use rewardc_diagnostics::{Code, Diagnostic};
use rewardc_ir::Value;

/// ## What it does
///
/// For every stage of a reward machine, checks each pair of edges out of
/// it: when their guards can hold on the same step, it reports the pair
/// with a witness, inputs within the declared ranges for which both guards
/// are true. Guards proved exclusive (by their comparisons: `d < 0.02`
/// and `d >= 0.02`) and guards for which the search finds no witness are
/// not reported; an edge whose guard can never hold is
/// `inescapable-stage`'s or `unreachable-stage`'s concern.
///
/// ## Why it matters
///
/// On each step a machine takes the first edge, in file order, whose guard
/// holds. Where two guards overlap, the later edge is never taken on the
/// steps where both hold: part of it is shadowed, silently. An automaton
/// whose guards out of each stage are mutually exclusive means the same
/// whatever order its edges are written in, which is what a reader of the
/// file (and of Icarte et al.'s reward machines) assumes.
///
/// ## Example
///
/// ```reward
/// reward pick
/// input d: scalar in 0 .. 1 from observation[0:1]
/// input grip: scalar in 0 .. 0.1 from observation[1:2]
/// machine task {
///     stage reach
///     stage grasp pays 0.1
///     stage lost
///     reach -> grasp when d < 0.02
///     reach -> lost when grip < 0.01
///     grasp -> reach when d > 0.05
/// }
/// ```
///
/// ## Fix
///
/// Make the guards exclusive, so that the order of the edges does not
/// matter:
///
/// ```reward
/// reward pick
/// input d: scalar in 0 .. 1 from observation[0:1]
/// input grip: scalar in 0 .. 0.1 from observation[1:2]
/// machine task {
///     stage reach
///     stage grasp pays 0.1
///     stage lost
///     reach -> grasp when d < 0.02 and grip >= 0.01
///     reach -> lost when grip < 0.01
///     grasp -> reach when d > 0.05
/// }
/// ```
pub struct OverlappingGuards;

impl Lint for OverlappingGuards {
    fn code(&self) -> Code {
        Code::OverlappingGuards
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        for m in &cx.machines {
            for k in 0..m.machine.stages.len() {
                if !m.reachable[k] {
                    continue;
                }
                let edges: Vec<usize> = m
                    .edges_from(k)
                    .into_iter()
                    .filter(|&j| m.takeable[j])
                    .collect();
                for (x, &a) in edges.iter().enumerate() {
                    for &b in &edges[x + 1..] {
                        let (ga, gb) = (m.machine.edges[a].guard, m.machine.edges[b].guard);
                        let Overlap::Witness(w) = overlap(cx, m.stage_input, k, ga, gb) else {
                            continue;
                        };
                        let (ea, eb) = (m.edge_text(a), m.edge_text(b));
                        let assignment: Vec<String> = w
                            .iter()
                            .map(|(i, v)| format!("`{}` = {}", cx.input_name(*i), exact(v)))
                            .collect();
                        let when = if assignment.is_empty() {
                            "on every step in the stage".to_string()
                        } else {
                            format!("for {}", assignment.join(", "))
                        };
                        let mut d = Diagnostic::new(
                            Code::OverlappingGuards,
                            format!(
                                "the guards of `{ea}` and `{eb}` in machine `{}` can hold on the same step",
                                m.machine.name
                            ),
                        )
                        .primary(m.edges[b].guard, format!("`{eb}` is not taken when this and the guard of `{ea}` both hold"))
                        .secondary(m.edges[a].guard, format!("`{ea}` comes first, so it is taken"))
                        .note(format!("both guards hold in stage `{}` {when}", m.stage_name(k)));
                        if let Some(n) = cx.defaults_note(ga).or_else(|| cx.defaults_note(gb)) {
                            d = d.note(n);
                        }
                        let (ta, tb) = (cx.snippet(m.edges[a].guard), cx.snippet(m.edges[b].guard));
                        let shadowed = implies(cx, m.stage_input, k, gb, ga);
                        if shadowed {
                            d = d.note(format!("`{eb}` is never taken: whenever its guard holds, so does the guard of `{ea}`"));
                        }
                        let help = if shadowed {
                            format!("if `{eb}` is the more specific case, write it before `{ea}`; else remove it")
                        } else if ta.ends_with("...") || tb.ends_with("...") {
                            format!("make the guards exclusive (`and not` the guard of `{ea}` in the guard of `{eb}`), so the order of the edges does not matter")
                        } else {
                            format!("make the guards exclusive, e.g. `{eb} when {tb} and not ({ta})`, so the order of the edges does not matter")
                        };
                        out.push(d.help(help));
                    }
                }
            }
        }
    }
}

/// A witness's value as the language writes it, each number exactly: in
/// the messages' short form where that reads back as the same number.
fn exact(v: &Value) -> String {
    let num = |x: f64| {
        let short = crate::fmt::num(x);
        if short.parse::<f64>() == Ok(x) {
            short
        } else {
            format!("{x:?}")
        }
    };
    match v {
        Value::Scalar(x) => num(*x),
        Value::Vec(l) => {
            let lanes: Vec<String> = l.iter().map(|&x| num(x)).collect();
            format!("vec{}({})", l.len(), lanes.join(", "))
        }
        Value::Bool(_) => value(v),
    }
}
