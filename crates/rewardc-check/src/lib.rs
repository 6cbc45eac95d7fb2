//! Checking: name resolution, type checking, param constness and the rules
//! of the language, then lowering to IR.
//!
//! [`check`] collects every error in a file (not only the first) and, on
//! success, returns the [`ValidProgram`] with a [`SourceMap`] that ties IR
//! nodes and declarations back to source spans for later passes (lints).
//!
//! [`check_with_partial`] also says, when a file has errors, what is known
//! about it anyway (a [`Partial`]): the type and IR slot of every
//! declaration that checked, and the proof of an error for every one that
//! did not (its own error, or that of a declaration it reads). Editors use
//! it to keep hover and ranges working around a mistake, as they do in a
//! file without one.

pub mod builtins;
mod compact;
mod lower;
mod sources;

use rewardc_diagnostics::{Diagnostic, ErrorGuaranteed, SourceFile, Span};
use rewardc_ir::{Program, Type, ValidProgram};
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

/// Where a declaration's value is in the IR.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    /// `program.inputs[i]`.
    Input(usize),
    /// `program.params[i]`.
    Param(usize),
    /// `program.lets[i]`.
    Let(usize),
    /// `program.terms[i]` (plain and `shaping` terms).
    Term(usize),
    /// `program.success`.
    Success,
    /// `program.states[i]`.
    State(usize),
    /// A machine whose stage is `program.states[i]` (and whose reward is the
    /// term of its name).
    Machine(usize),
}

/// What the checker knows about a declaration that checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Known {
    pub ty: Type,
    pub slot: Slot,
}

/// A checked program: its IR and where each part came from.
#[derive(Debug, Clone)]
pub struct Checked {
    pub program: ValidProgram,
    pub source_map: SourceMap,
    /// One entry per declaration of the file, in file order (`file.decls`).
    pub decls: Vec<Known>,
}

/// What is known about a file that did not check: the IR of the
/// declarations that did, and per declaration what it is or the proof that
/// an error was reported for it.
///
/// Its program is never a [`ValidProgram`] and no backend takes it: it may
/// lack the terms that had errors (or every term), and an input whose range
/// was not evaluated is unbounded in it. Each of its nodes is well formed
/// (the checker emits a node only once its operands have lowered), so the
/// interval analysis may run over it; only the checker makes one.
#[derive(Debug, Clone)]
pub struct Partial {
    program: Program,
    source_map: SourceMap,
    decls: Vec<Result<Known, ErrorGuaranteed>>,
}

impl Partial {
    /// The IR of the declarations that checked (and node debris of those
    /// that did not, which no declaration reads).
    pub fn program(&self) -> &Program {
        &self.program
    }

    pub fn source_map(&self) -> &SourceMap {
        &self.source_map
    }

    /// One entry per declaration of the file, in file order: `Err` when the
    /// declaration had an error or reads one that had.
    pub fn decls(&self) -> &[Result<Known, ErrorGuaranteed>] {
        &self.decls
    }
}

/// Checks `file` and lowers it to validated IR, or returns every error found.
pub fn check(file: &ast::File, source: &SourceFile) -> Result<Checked, Vec<Diagnostic>> {
    check_with_partial(file, source).map_err(|(errors, _)| errors)
}

/// [`check`], and for a file with errors what is known about it anyway.
/// The errors are exactly those [`check`] returns.
pub fn check_with_partial(
    file: &ast::File,
    source: &SourceFile,
) -> Result<Checked, (Vec<Diagnostic>, Box<Partial>)> {
    let line_of = |span: Span| source.line_col(span.start).line;
    let (program, source_map, decls) = lower::lower(file, &line_of)?;
    let (program, source_map) = compact::compact(program, source_map);
    match rewardc_ir::validate(program) {
        Ok(program) => Ok(Checked {
            program,
            source_map,
            decls,
        }),
        Err(e) => {
            // The checker only builds well-formed IR; anything else is a
            // compiler bug, and nothing of the program can be trusted.
            let mut sink = rewardc_diagnostics::Sink::new();
            let proof = sink.emit_error(lower::internal_error(
                file.name.span,
                &format!("lowering produced invalid IR: {e}"),
            ));
            let partial = Box::new(Partial::nothing_known(file, source_map.header, proof));
            Err((sink.finish().expect_err("an error was emitted"), partial))
        }
    }
}

impl Partial {
    /// A `Partial` that knows no declaration (each with `proof`).
    fn nothing_known(file: &ast::File, header: Span, proof: ErrorGuaranteed) -> Partial {
        Partial {
            program: Program {
                version: rewardc_ir::IR_VERSION,
                name: file.name.name.clone(),
                inputs: vec![],
                params: vec![],
                lets: vec![],
                success: None,
                terms: vec![],
                nodes: vec![],
                states: vec![],
                machines: vec![],
            },
            source_map: SourceMap {
                header,
                ..SourceMap::default()
            },
            decls: vec![Err(proof); file.decls.len()],
        }
    }
}
