//! Lowering: one pass over the AST that resolves names, checks types and
//! the rules of the language, and emits IR nodes. Errors are collected, not
//! thrown: an ill-typed expression becomes poison, `Err(ErrorGuaranteed)`,
//! that suppresses follow-on errors, so each mistake is reported once. Only
//! the [`Sink`] makes an [`ErrorGuaranteed`], so no value can go missing
//! without an error saying why; [`unlowered`] checks the converse at the
//! end: every declaration that lowered without error reached the IR.
//!
//! This file owns the driver ([`lower`]) and its invariants, and the state
//! every part shares (the [`Lowerer`], its scope and the lowered values).
//! The parts, each a set of the `Lowerer`'s methods:
//!
//! - [`decls`]: each declaration (inputs and their ranges, params, lets,
//!   terms, `success`), the scope they are declared in;
//! - [`shaping`]: `shaping` terms and their potential, lowered over the
//!   next state and again over the previous one (`prev`): inputs' `prev.`
//!   copies, and the lets, terms and `success` it reads lowered over them;
//! - [`expr`]: expressions (literals, names, operators, `if`, components,
//!   indexing and slices);
//! - [`calls`]: calls of built-in functions, from the registry, and
//!   `tolerance` with its constant arguments and domains;
//! - [`memory`]: what persists across steps: `state` declarations, reward
//!   machines (lowered to a stage state, nested selects and a term),
//!   `next.NAME` and `MACHINE.STAGE`, and a `prev.action` input's `init`;
//! - [`stage_potential`]: `shaping NAME = potential(MACHINE)`, the value
//!   iteration over a machine's stages and the shaping term over them.

mod calls;
mod decls;
mod expr;
mod memory;
mod shaping;
mod stage_potential;

use crate::{Known, Partial, SourceMap};
use rewardc_diagnostics::{Code, Diagnostic, ErrorGuaranteed, Sink, Span};
use rewardc_ir::{self as ir, Node, NodeId, Op, Program, Type};
use rewardc_syntax::ast;
use shaping::Potential;
use std::collections::{HashMap, HashSet};

/// A lowered expression, or the proof that its error was reported.
type Lowered = Result<Typed, ErrorGuaranteed>;

#[derive(Debug, Clone, Copy)]
enum Kind<'f> {
    Input {
        index: usize,
    },
    Param,
    /// A let or plain term, with its defining expression: re-lowered over
    /// the previous state when a `shaping` potential reads it.
    Let {
        expr: &'f ast::Expr,
    },
    Term {
        expr: &'f ast::Expr,
    },
    /// A `shaping` term: its value reads two states, so it has no
    /// expression over one.
    Shaping,
    /// A `state`: its value is the one before the step; `memory` indexes
    /// [`Lowerer::memory`].
    State {
        memory: usize,
    },
    /// A reward machine: its value is the stage index before the step.
    Machine {
        memory: usize,
    },
}

impl Kind<'_> {
    fn word(self) -> &'static str {
        match self {
            Kind::Input { .. } => "input",
            Kind::Param => "param",
            Kind::Let { .. } => "let",
            Kind::Term { .. } => "term",
            Kind::Shaping => "shaping term",
            Kind::State { .. } => "state",
            Kind::Machine { .. } => "machine",
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Binding<'f> {
    kind: Kind<'f>,
    span: Span,
    /// `Err` when the declaration itself had an error.
    value: Lowered,
    /// The declaration's position in the file.
    order: usize,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Typed {
    node: NodeId,
    ty: Type,
}

/// What an expression may refer to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Context<'a> {
    Transition,
    /// A param's value, an input's range or an `init`: literals and
    /// earlier params only; `code` is the error's when something else is read.
    Constant {
        what: &'a str,
        code: Code,
    },
}

/// What the checker keeps of a state or machine while lowering the rest.
#[derive(Debug, Clone)]
struct Memory {
    /// The value after the step (`next.NAME`), once the update has lowered.
    next: Option<Lowered>,
    /// A machine's stage names, in order.
    stages: Vec<String>,
}

struct Lowerer<'f> {
    nodes: Vec<Node>,
    node_spans: Vec<Span>,
    scope: HashMap<String, Binding<'f>>,
    /// The previous-state copy of each input, once created.
    prev_inputs: HashMap<usize, Typed>,
    potential: Option<Potential>,
    success_expr: Option<&'f ast::Expr>,
    /// Every declared name and its span, for "declared later" hints.
    all_names: HashMap<&'f str, Span>,
    /// The `success` declaration's keyword, value and position.
    success: Option<(Span, Lowered, usize)>,
    /// The position of the declaration being lowered.
    order: usize,
    sink: Sink,
    program: Program,
    map: SourceMap,
    /// Range bound nodes per input, evaluated once params are known.
    ranges: Vec<(usize, Typed, Typed, Span)>,
    line_of: &'f dyn Fn(Span) -> usize,
    /// How many unknown names have been searched for a suggestion
    /// (at most [`crate::MAX_NAME_SUGGESTIONS`]).
    suggestions: usize,
    /// Each state and machine declared so far.
    memory: Vec<Memory>,
}

/// What each declaration gives: its type and IR slot, or the proof of an
/// error (its own or one it reads).
type Facts = Result<Known, ErrorGuaranteed>;

/// A lowered file and what is known of each declaration, or every error
/// and what is known anyway.
type LoweredFile = Result<(Program, SourceMap, Vec<Known>), (Vec<Diagnostic>, Box<Partial>)>;

/// Lowers a file to (unvalidated, uncompacted) IR with what is known of
/// each declaration, or returns every error and what is known anyway.
pub(crate) fn lower<'f>(file: &'f ast::File, line_of: &'f dyn Fn(Span) -> usize) -> LoweredFile {
    let mut all_names = HashMap::new();
    for d in &file.decls {
        if let Some(n) = d.kind.name() {
            all_names.entry(n.name.as_str()).or_insert(n.span);
        }
    }
    let mut l = Lowerer {
        nodes: Vec::new(),
        node_spans: Vec::new(),
        scope: HashMap::new(),
        prev_inputs: HashMap::new(),
        potential: None,
        success_expr: None,
        all_names,
        success: None,
        order: 0,
        sink: Sink::new(),
        program: Program {
            version: ir::IR_VERSION,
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
        map: SourceMap {
            header: file.name.span,
            ..SourceMap::default()
        },
        ranges: Vec::new(),
        line_of,
        suggestions: 0,
        memory: Vec::new(),
    };
    let mut results = Vec::with_capacity(file.decls.len());
    let mut facts = Vec::with_capacity(file.decls.len());
    for (order, decl) in file.decls.iter().enumerate() {
        l.order = order;
        let (result, known) = l.decl(decl);
        results.push(result);
        facts.push(known);
    }
    if file.decls.iter().all(|d| {
        !matches!(
            d.kind,
            ast::DeclKind::Term { .. }
                | ast::DeclKind::Shaping { .. }
                | ast::DeclKind::Machine { .. }
        )
    }) {
        l.error(
            Diagnostic::new(
                Code::MissingTerm,
                format!("reward `{}` declares no term", file.name.name),
            )
            .primary(file.name.span, "this reward has no term")
            .help("add a term, e.g. `term sparse = if success then 0 else -1`"),
        );
    }
    for d in unlowered(file, &l.program, &results) {
        l.error(d);
    }
    let ranges = std::mem::take(&mut l.ranges);
    let mut program = l.program;
    program.nodes = l.nodes;
    l.map.nodes = l.node_spans;
    let partial = |mut program: Program, map: SourceMap, decls: Vec<Facts>| {
        decls::bound_inputs(&mut program, &ranges);
        Box::new(Partial {
            program,
            source_map: map,
            decls,
        })
    };
    if let Err(errors) = l.sink.finish() {
        return Err((errors, partial(program, l.map, facts)));
    }
    // No error was reported, so every declaration is known.
    let known: Vec<Known> = match facts.iter().copied().collect() {
        Ok(known) => known,
        Err(_) => {
            let d = internal_error(
                file.name.span,
                "a declaration carries the proof of an error that was not reported",
            );
            return Err((vec![d], partial(program, l.map, facts)));
        }
    };
    match decls::evaluate_ranges(&mut program, &ranges) {
        Ok(()) => Ok((program, l.map, known)),
        // A range error leaves every declaration's type and slot known.
        Err(errors) => {
            let decls = known.into_iter().map(Ok).collect();
            Err((errors, partial(program, l.map, decls)))
        }
    }
}

/// An internal compiler error: the checker broke one of its own rules.
pub(crate) fn internal_error(span: Span, what: &str) -> Diagnostic {
    Diagnostic::new(
        Code::InternalError,
        format!("internal compiler error: {what}"),
    )
    .primary(span, "while compiling this")
    .note("this is a bug in rewardc, not in the reward")
    .help("report it with this file; until it is fixed, try writing the declaration another way")
}

/// The invariant lowering ends with: a declaration that lowered without an
/// error is in the IR. One that is not is an internal error, reported
/// rather than dropped (a lost term would silently change the reward).
fn unlowered(
    file: &ast::File,
    program: &Program,
    results: &[Result<(), ErrorGuaranteed>],
) -> Vec<Diagnostic> {
    let inputs: HashSet<&str> = program.inputs.iter().map(|i| i.name.as_str()).collect();
    let params: HashSet<&str> = program.params.iter().map(|p| p.name.as_str()).collect();
    let lets: HashSet<&str> = program.lets.iter().map(|l| l.name.as_str()).collect();
    let terms: HashSet<&str> = program.terms.iter().map(|t| t.name.as_str()).collect();
    let states: HashSet<&str> = program.states.iter().map(|s| s.name.as_str()).collect();
    let machines: HashSet<&str> = program.machines.iter().map(|m| m.name.as_str()).collect();
    let mut out = Vec::new();
    for (decl, result) in file.decls.iter().zip(results) {
        if result.is_err() {
            continue;
        }
        let name = decl.kind.name().map_or("", |n| n.name.as_str());
        let reached = match &decl.kind {
            ast::DeclKind::Input { .. } => inputs.contains(name),
            ast::DeclKind::Param { .. } => params.contains(name),
            ast::DeclKind::Let { .. } => lets.contains(name),
            ast::DeclKind::Term { .. } | ast::DeclKind::Shaping { .. } => terms.contains(name),
            ast::DeclKind::Success { .. } => program.success.is_some(),
            ast::DeclKind::State { .. } => states.contains(name),
            ast::DeclKind::Machine { .. } => {
                machines.contains(name) && states.contains(name) && terms.contains(name)
            }
        };
        if !reached {
            let (what, span) = match decl.kind.name() {
                Some(name) => (
                    format!("{} `{}`", decl.kind.keyword(), name.name),
                    name.span,
                ),
                None => ("`success`".to_string(), decl.keyword_span),
            };
            out.push(internal_error(
                span,
                &format!(
                    "{what} was checked without error but is missing from the compiled reward"
                ),
            ));
        }
    }
    out
}

impl<'f> Lowerer<'f> {
    fn emit(&mut self, ty: Type, op: Op, span: Span) -> Typed {
        self.nodes.push(Node { ty, op });
        self.node_spans.push(span);
        Typed {
            node: (self.nodes.len() - 1) as NodeId,
            ty,
        }
    }

    fn error(&mut self, d: Diagnostic) -> ErrorGuaranteed {
        self.sink.emit_error(d)
    }
}

/// The constants declared before a file's first line.
fn predeclared(name: &str) -> Option<f64> {
    match name {
        "pi" => Some(std::f64::consts::PI),
        "inf" => Some(f64::INFINITY),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rewardc_diagnostics::SourceFile;

    /// The end-of-lowering invariant turns a declaration that lowered
    /// without error but is missing from the IR into an internal error.
    #[test]
    fn a_lost_declaration_is_an_internal_error() {
        let text = "reward r\ninput x: scalar\nlet l = x\nsuccess x > 0\nterm a = x\nterm b = l";
        let file = rewardc_syntax::parse(text).unwrap();
        let source = SourceFile::new("r.reward", text);
        let line_of = |span: Span| source.line_col(span.start).line;
        let (mut program, _, _) = lower(&file, &line_of).unwrap();
        let ok = vec![Ok(()); file.decls.len()];
        assert!(unlowered(&file, &program, &ok).is_empty());
        program.terms.retain(|t| t.name != "b");
        program.lets.clear();
        program.success = None;
        let lost = unlowered(&file, &program, &ok);
        let messages: Vec<&str> = lost.iter().map(|d| d.message.as_str()).collect();
        assert_eq!(
            messages,
            [
                "internal compiler error: let `l` was checked without error but is missing from the compiled reward",
                "internal compiler error: `success` was checked without error but is missing from the compiled reward",
                "internal compiler error: term `b` was checked without error but is missing from the compiled reward",
            ]
        );
        assert!(lost
            .iter()
            .all(|d| d.code == Code::InternalError && d.is_error()));
        // A declaration whose error was reported may be missing.
        let mut sink = Sink::new();
        let reported = sink.emit_error(Diagnostic::new(Code::UnknownName, "x"));
        let results: Vec<_> = (0..file.decls.len())
            .map(|i| if i == 0 { Ok(()) } else { Err(reported) })
            .collect();
        assert!(unlowered(&file, &program, &results).is_empty());
        assert!(sink.finish().is_err());
    }
}
