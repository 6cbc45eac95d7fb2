//! `dominant-term` (W0001).

use super::Lint;
use crate::context::Context;
use crate::fmt;
use crate::interval::Interval;
use rewardc_diagnostics::{Code, Diagnostic, Severity};
use rewardc_ir::{Op, UnaryOp};

/// ## What it does
///
/// Reports a term whose largest size per step, the largest `|value|` it can
/// take with the inputs in their declared ranges, is at least 10 times that
/// of the success signal: the terms that read `success`, such as the sparse
/// `if success then 0 else -1`. The message gives both ranges, the ratio,
/// and what each adds up to over an episode of 50 steps (Fetch's length).
///
/// ## Why it matters
///
/// The success signal says what the task is; a shaping term is only a hint
/// on the way. When the hint is several times larger, the return is decided
/// by the hint and reaching the goal barely changes it, so the agent learns
/// to please the shaping term instead of solving the task. The paper this
/// project reproduces (reward engineering for Fetch pick and place) found
/// this only after training: its z cost was so high that "the robot
/// preferred to not move in the z-direction", and the weights of two rewards
/// had to be rescaled by a factor of 10. The declared ranges (`in LO .. HI`)
/// bound every term, so rewardc can say it before a single step is
/// simulated. Terms whose range is unbounded (an input without a range) are
/// not compared; declare the ranges to get this check. Nor are `shaping`
/// terms: their per-step range, `gamma * PHI(next) - PHI(prev)` over any two
/// states, says little about one step, and over an episode they telescope.
///
/// The threshold is 10x by default (`LintConfig::dominance_ratio`). A term
/// between 3x and 10x (`LintConfig::dominance_note_ratio`) gets the same
/// report as a note, which `--deny-warnings` does not fail on: the paper's
/// shaped rewards outweigh the sparse signal by 7x to 11x over the Fetch
/// workspace, and each of them should be told by how much.
///
/// ## Example
///
/// ```reward
/// reward z_heavy
/// input grip: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from observation[0:3]
/// input achieved: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from achieved_goal
/// input goal: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from desired_goal
/// success dist(achieved, goal) < 0.05
/// term sparse = if success then 0 else -1
/// term z_first = -sum(vec3(1, 1, 20) * abs(grip - goal))
/// ```
///
/// ## Fix
///
/// Scale the shaping term down until the success signal is at least of its
/// size, here by a factor of 10; or, when the shaping is meant to lead,
/// allow the lint on that term with `# rewardc: allow(dominant-term)`.
///
/// ```reward
/// reward z_heavy
/// input grip: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from observation[0:3]
/// input achieved: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from achieved_goal
/// input goal: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from desired_goal
/// success dist(achieved, goal) < 0.05
/// term sparse = if success then 0 else -1
/// term z_first = -sum(vec3(0.1, 0.1, 2) * abs(grip - goal))
/// ```
pub struct DominantTerm;

impl Lint for DominantTerm {
    fn code(&self) -> Code {
        Code::DominantTerm
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        let signal = cx.success_terms();
        let Some(sig) = signal
            .iter()
            .map(|&k| cx.term_range(k))
            .reduce(Interval::add)
        else {
            return;
        };
        let sig_mag = sig.magnitude();
        if sig.is_empty() || !sig.is_bounded() || sig_mag <= 0.0 {
            return;
        }
        let names: Vec<String> = signal
            .iter()
            .map(|&k| format!("`{}`", cx.term_name(k)))
            .collect();
        let sig_name = names.join(" + ");
        let steps = cx.config.episode_steps as f64;
        for k in 0..cx.program.terms.len() {
            if signal.contains(&k) || cx.is_shaping(k) {
                continue;
            }
            let r = cx.term_range(k);
            if r.is_empty() || !r.is_bounded() {
                continue;
            }
            let ratio = r.magnitude() / sig_mag;
            if ratio < cx.config.dominance_note_ratio {
                continue;
            }
            let severity = if ratio >= cx.config.dominance_ratio {
                Severity::Warning
            } else {
                Severity::Note
            };
            let name = cx.term_name(k);
            let mut d = Diagnostic::new(
                Code::DominantTerm,
                format!(
                    "term `{name}` (range {}) outweighs the success signal {sig_name} (range {}) by {} per step",
                    fmt::range(&r),
                    fmt::range(&sig),
                    fmt::ratio(ratio)
                ),
            )
            .primary(cx.term_span(k), format!("up to {} per step", fmt::num(r.magnitude())))
            .with_severity(severity);
            for &s in &signal {
                d = d.secondary(
                    cx.term_span(s),
                    format!(
                        "the success signal: {} per step",
                        fmt::range(&cx.term_range(s))
                    ),
                );
            }
            d = d.note(format!(
                "over an episode of {} steps `{name}` can add up to {}, while {sig_name} adds at most {} (no success in the whole episode): \
                 the return depends far more on `{name}` than on reaching the goal",
                cx.config.episode_steps,
                fmt::num(extreme(&r) * steps),
                fmt::num(extreme(&sig) * steps),
            ));
            if let Some(axes) = per_axis(cx, cx.program.terms[k].value, sig_mag) {
                d = d.note(axes);
            }
            if let Some(n) = cx.defaults_note(cx.program.terms[k].value) {
                d = d.note(n);
            }
            d = d
                .note(
                    "the paper behind rewardc's Fetch rewards found this only after training: its z cost was so high that \
                     \"the robot preferred to not move in the z-direction\", and two of its rewards needed their weights rescaled by a factor of 10",
                )
                .help(format!(
                    "scale `{name}` down by a factor of {} or more so that reaching the goal outweighs it, \
                     or write `# rewardc: allow(dominant-term)` above it if the shaping is meant to lead",
                    fmt::num(ratio.ceil())
                ));
            out.push(d);
        }
    }
}

/// The end of `r` farthest from zero (what a run of worst steps adds up to).
fn extreme(r: &Interval) -> f64 {
    if r.lo.abs() >= r.hi.abs() {
        r.lo
    } else {
        r.hi
    }
}

/// For a term that is (minus) the `sum` of a vec3, how much each axis
/// contributes, e.g. "per axis `z_first` reaches x 0.6, y 0.9 and z 5.5:
/// the z axis alone is 5.5x the success signal".
fn per_axis(cx: &Context<'_>, mut id: u32, sig_mag: f64) -> Option<String> {
    let nodes = &cx.program.nodes;
    if let Op::Unary {
        op: UnaryOp::Neg,
        arg,
    } = nodes[id as usize].op
    {
        id = arg;
    }
    let Op::Unary {
        op: UnaryOp::Sum | UnaryOp::Norm1,
        arg,
    } = nodes[id as usize].op
    else {
        return None;
    };
    let lanes = cx.ranges.node(arg).intervals();
    if lanes.len() != 3 {
        return None;
    }
    let mags: Vec<f64> = lanes.iter().map(Interval::magnitude).collect();
    let (axis, &top) = mags.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    let axis = ["x", "y", "z"][axis];
    let mut text = format!(
        "per axis it reaches x {}, y {} and z {}",
        fmt::num(mags[0]),
        fmt::num(mags[1]),
        fmt::num(mags[2])
    );
    if top > sig_mag {
        text.push_str(&format!(
            ": the {axis} axis alone is {} the success signal",
            fmt::ratio(top / sig_mag)
        ));
    }
    Some(text)
}
