//! Static analysis of reward programs: a sound interval analysis over the
//! IR, and the reward-design lints built on it (`rewardc check`).
//!
//! ```text
//! validated IR ──analyze──▶ Ranges (every node, term, the total, success)
//!      + SourceMap + AST ──lint──▶ warnings and notes (W0001…)
//! ```
//!
//! [`analyze`] computes, from the inputs' declared ranges (`in LO .. HI`;
//! an input without one is unbounded), a set that holds every value each
//! node can take: an [`Interval`] per lane plus whether NaN is possible, or
//! a [`BoolSet`]. It is sound: for any inputs inside their ranges, the value
//! the backends compute lies in the set (`tests/intervals.rs` checks this
//! against the interpreter on random programs).
//!
//! [`lint`] runs every pass in [`lints::LINTS`] (one file each under
//! `src/lints/`) and drops the findings a `# rewardc: allow(NAME)` comment
//! silences.

pub mod analysis;
mod context;
mod deps;
pub mod fmt;
pub mod goal;
mod guards;
pub mod interval;
pub mod lints;
pub mod machines;
mod suppress;
mod usage;

pub use analysis::{
    analyze, analyze_partial, analyze_with, input_range, AbstractValue, ParamValues, Ranges,
};
pub use context::Context;
pub use goal::{goal_dependent_states, GoalDependence, GoalPath};
pub use interval::{BoolSet, Interval};
pub use lints::{Lint, LINTS};
pub use suppress::Suppressions;

use rewardc_check::Checked;
use rewardc_diagnostics::{Diagnostic, SourceFile};
use rewardc_syntax::ast;

/// Settings of the lints.
#[derive(Debug, Clone, PartialEq)]
pub struct LintConfig {
    /// `dominant-term` warns about a term at least this many times larger
    /// than the success signal (10x, as the lint's specification asks).
    pub dominance_ratio: f64,
    /// ... and notes (without warning) a term at least this many times larger.
    pub dominance_note_ratio: f64,
    /// The episode length used to say what a term adds up to (Fetch: 50).
    pub episode_steps: u32,
}

impl Default for LintConfig {
    fn default() -> LintConfig {
        LintConfig {
            dominance_ratio: 10.0,
            dominance_note_ratio: 3.0,
            episode_steps: 50,
        }
    }
}

/// Runs every lint on a checked program with the default settings, and
/// drops what suppression comments in `source` allow.
pub fn lint(file: &ast::File, checked: &Checked, source: &SourceFile) -> Vec<Diagnostic> {
    lint_with(file, checked, source, &LintConfig::default())
}

/// [`lint`] with explicit settings.
pub fn lint_with(
    file: &ast::File,
    checked: &Checked,
    source: &SourceFile,
    config: &LintConfig,
) -> Vec<Diagnostic> {
    let suppressions = Suppressions::parse(source);
    run(file, checked, source, config, LINTS)
        .into_iter()
        .filter(|d| !suppressions.allows(d, source))
        .collect()
}

/// Runs `passes` without looking at suppression comments, ordered by
/// position and deduplicated (a `shaping` potential is lowered twice, so a
/// finding in it would otherwise be reported twice).
pub fn run(
    file: &ast::File,
    checked: &Checked,
    source: &SourceFile,
    config: &LintConfig,
    passes: &[&dyn Lint],
) -> Vec<Diagnostic> {
    let cx = Context::new(file, checked, source, config);
    let mut out = Vec::new();
    for pass in passes {
        pass.check(&cx, &mut out);
    }
    let key = |d: &Diagnostic| (d.primary_span().map(|s| (s.start, s.end)), d.code);
    let mut seen = std::collections::HashSet::new();
    out.retain(|d| seen.insert((key(d), d.message.clone())));
    out.sort_by_key(|d| key(d));
    out
}
