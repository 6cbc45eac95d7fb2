//! `zero-term` (W0013).

use super::Lint;
use crate::context::Context;
use rewardc_diagnostics::{Code, Diagnostic};

/// ## What it does
///
/// Reports a term that is zero for every input within the declared ranges,
/// whatever values its params are given. (A term that is zero only with a
/// param's default, such as `w * d` with `param w = 0`, is a switch that is
/// off, and is left alone.)
///
/// ## Why it matters
///
/// A term that is always zero adds nothing to the reward. It is usually a
/// mistake: a weight of zero written as a literal, both arms of an `if`
/// equal, or a `step` of something that can never be positive.
///
/// ## Example
///
/// ```reward
/// reward lift
/// input height: scalar in 0.35 .. 0.9 from observation[2:3]
/// term lifted = step(0.2 - height)
/// ```
///
/// ## Fix
///
/// Compare against a value the input can reach:
///
/// ```reward
/// reward lift
/// input height: scalar in 0.35 .. 0.9 from observation[2:3]
/// term lifted = step(height - 0.5)
/// ```
pub struct ZeroTerm;

impl Lint for ZeroTerm {
    fn code(&self) -> Code {
        Code::ZeroTerm
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        let zero = |i: &crate::Interval| !i.nan && i.lo == 0.0 && i.hi == 0.0;
        for (k, term) in cx.program.terms.iter().enumerate() {
            if !zero(&cx.ranges.terms[k]) || !zero(&cx.any_params.terms[k]) {
                continue;
            }
            out.push(
                Diagnostic::new(
                    Code::ZeroTerm,
                    format!(
                        "term `{}` is zero for every input within the declared ranges",
                        term.name
                    ),
                )
                .primary(cx.term_span(k), "always 0")
                .help(format!(
                    "remove `{}`, or check its weights and the ranges of the inputs it reads",
                    term.name
                )),
            );
        }
    }
}
