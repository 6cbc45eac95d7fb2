//! Checking: name resolution, type checking, param constness and the rules
//! of the language, then lowering to IR.
//!
//! [`check`] collects every error in a file (not only the first) and, on
//! success, returns the [`ValidProgram`] with a [`SourceMap`] that ties IR
//! nodes and declarations back to source spans for later passes (lints).

pub mod builtins;
mod compact;
mod lower;
mod sources;

use rewardc_diagnostics::{Diagnostic, SourceFile, Span};
use rewardc_ir::ValidProgram;
use rewardc_syntax::ast;

/// How many unknown names in one file get a "did you mean" suggestion.
/// Each search compares the name with every name in scope, so without a
/// bound a file of many unknown names would take time quadratic in its
/// size; the ones after the first `MAX_NAME_SUGGESTIONS` are reported
/// without a suggestion.
pub const MAX_NAME_SUGGESTIONS: usize = 100;

/// A built-in function as editors and documentation show it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BuiltinInfo {
    pub name: &'static str,
    /// How a call is written: `clamp(x, lo, hi)`.
    pub signature: &'static str,
    /// What it computes, in one line.
    pub doc: &'static str,
}

/// Every built-in function, from the checker's registry.
pub fn builtins() -> Vec<BuiltinInfo> {
    builtins::BUILTINS
        .iter()
        .map(|b| BuiltinInfo {
            name: b.name,
            signature: b.signature,
            doc: b.doc,
        })
        .collect()
}

/// Source spans of IR entities, kept beside the IR (never inside it).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SourceMap {
    /// The span of the expression each IR node came from.
    pub nodes: Vec<Span>,
    /// Name spans of inputs, params, lets and terms, by index.
    pub inputs: Vec<Span>,
    pub params: Vec<Span>,
    pub lets: Vec<Span>,
    pub terms: Vec<Span>,
    /// The span of the `success` declaration's expression.
    pub success: Option<Span>,
    /// The `reward NAME` header's name.
    pub header: Span,
}

/// A checked program: its IR and where each part came from.
#[derive(Debug, Clone)]
pub struct Checked {
    pub program: ValidProgram,
    pub source_map: SourceMap,
}

/// Checks `file` and lowers it to validated IR, or returns every error found.
pub fn check(file: &ast::File, source: &SourceFile) -> Result<Checked, Vec<Diagnostic>> {
    let line_of = |span: Span| source.line_col(span.start).line;
    let (program, source_map) = lower::lower(file, &line_of)?;
    let (program, source_map) = compact::compact(program, source_map);
    let program = rewardc_ir::validate(program).map_err(|e| {
        // The checker only builds well-formed IR; anything else is a compiler bug.
        vec![lower::internal_error(
            file.name.span,
            &format!("lowering produced invalid IR: {e}"),
        )]
    })?;
    Ok(Checked {
        program,
        source_map,
    })
}
