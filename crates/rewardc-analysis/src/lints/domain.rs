//! What the domain lints share (`sqrt-of-negative`, `log-of-non-positive`,
//! `division-by-zero`, `asin-acos-domain`): each finds the operations whose
//! operand, with the inputs in their declared ranges, can leave the
//! operation's domain in some lane, and reports it in one form: "LEAD
//! `OPERAND`, which WHAT LANES" at the operand with its range, a note on
//! what the operation then gives, the param defaults the range assumed,
//! and a help. A lint says only which operand it reads, which values are
//! outside the domain, and how a finding is worded.

use crate::context::Context;
use crate::interval::Interval;
use rewardc_diagnostics::{Code, Diagnostic};
use rewardc_ir::{NodeId, Op};

/// The operand a domain lint reads in one operation.
pub(super) struct Operand {
    /// Its node.
    pub arg: NodeId,
    /// Its position among the operation's operands.
    pub k: usize,
    /// The operation's name as written, e.g. `log` or `/`.
    pub name: &'static str,
    /// What the message says before the operand, e.g. "`log` of".
    pub lead: String,
}

impl Operand {
    /// The argument of the built-in function `name`.
    pub fn argument(name: &'static str, arg: NodeId) -> Operand {
        Operand {
            arg,
            k: 0,
            name,
            lead: format!("`{name}` of"),
        }
    }
}

/// A finding: the lanes of the operand's range that leave the domain.
pub(super) struct Finding<'a> {
    /// The operation's name as written ([`Operand::name`]).
    pub name: &'static str,
    /// The operand's node.
    pub arg: NodeId,
    /// The operand's range, one interval per lane.
    pub lanes: &'a [Interval],
    /// The lanes that leave the domain (at least one).
    pub bad: &'a [usize],
    /// The operand as written, without enclosing parentheses.
    pub bare: &'a str,
}

impl Finding<'_> {
    /// Whether every lane that leaves the domain satisfies `f`.
    pub fn all(&self, f: impl Fn(Interval) -> bool) -> bool {
        self.bad.iter().all(|&l| f(self.lanes[l]))
    }

    /// Whether some lane that leaves the domain satisfies `f`.
    pub fn any(&self, f: impl Fn(Interval) -> bool) -> bool {
        self.bad.iter().any(|&l| f(self.lanes[l]))
    }
}

/// How a finding is worded.
pub(super) struct Wording {
    /// What the operand does, e.g. "can be zero".
    pub what: &'static str,
    /// What the operation then gives.
    pub note: String,
    pub help: String,
}

/// Reports, under `code`, every operation of the program whose operand
/// (`operand` picks it, or skips the operation) has a lane for which
/// `outside` holds, worded by `word`.
pub(super) fn check(
    cx: &Context<'_>,
    code: Code,
    out: &mut Vec<Diagnostic>,
    operand: impl Fn(&Op) -> Option<Operand>,
    outside: impl Fn(Interval) -> bool,
    word: impl Fn(&Finding<'_>) -> Wording,
) {
    for (id, node) in cx.program.nodes.iter().enumerate() {
        let Some(Operand { arg, k, name, lead }) = operand(&node.op) else {
            continue;
        };
        let lanes = cx.ranges.node(arg).intervals();
        let bad: Vec<usize> = (0..lanes.len()).filter(|&l| outside(lanes[l])).collect();
        if bad.is_empty() {
            continue;
        }
        let o = cx.operand(id as u32, k);
        let which = super::lanes_phrase(&bad, lanes.len());
        let Wording { what, note, help } = word(&Finding {
            name,
            arg,
            lanes: &lanes,
            bad: &bad,
            bare: &o.bare,
        });
        let mut d = Diagnostic::new(code, format!("{lead} `{}`, which {what}{which}", o.text))
            .primary(o.span, cx.value_text(arg))
            .note(note);
        if let Some(n) = cx.defaults_note(arg) {
            d = d.note(n);
        }
        out.push(d.help(help));
    }
}
