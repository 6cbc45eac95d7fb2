//! One pass over the AST that resolves names, checks types and the rules
//! of the language, and emits IR nodes. Errors are collected, not thrown:
//! an ill-typed expression becomes poison, `Err(ErrorGuaranteed)`, that
//! suppresses follow-on errors, so each mistake is reported once. Only the
//! [`Sink`] makes an [`ErrorGuaranteed`], so no value can go missing without
//! an error saying why; [`unlowered`] checks the converse at the end: every
//! declaration that lowered without error reached the IR.

use crate::builtins::{self, Lowering, Shape};
use crate::{sources, Known, Partial, Slot, SourceMap};
use rewardc_diagnostics::{suggest, Code, Diagnostic, ErrorGuaranteed, Sink, Span};
use rewardc_ir::{self as ir, ops, BinaryOp, Node, NodeId, Op, Program, Type, UnaryOp, Value};
use rewardc_syntax::{ast, KEYWORDS};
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
}

impl Kind<'_> {
    fn word(self) -> &'static str {
        match self {
            Kind::Input { .. } => "input",
            Kind::Param => "param",
            Kind::Let { .. } => "let",
            Kind::Term { .. } => "term",
            Kind::Shaping => "shaping term",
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

/// A let, term or `success` a potential reads, directly or not: lowered
/// over the previous state, in declaration order, before the potential.
struct Dependency<'f> {
    order: usize,
    key: String,
    expr: &'f ast::Expr,
}

/// What an expression reads.
enum Read<'e> {
    Name(&'e ast::Ident),
    Success(Span),
}

/// The names and `success`s `e` reads, in source order.
fn reads<'e>(e: &'e ast::Expr, out: &mut Vec<Read<'e>>) {
    e.walk(&mut |e| match &e.kind {
        ast::ExprKind::Name(name) => out.push(Read::Name(name)),
        ast::ExprKind::Success => out.push(Read::Success(e.span)),
        _ => {}
    });
}

/// While lowering a `shaping` potential: which state it is evaluated in.
#[derive(Debug, Clone, Default)]
struct Potential {
    /// Lowering `PHI(prev)`: inputs read their previous-state copies.
    prev: bool,
    /// Lets, terms and success already lowered over the previous state.
    memo: HashMap<String, Lowered>,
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
    /// A param's value or an input's range: literals and earlier params only.
    Constant {
        what: &'a str,
    },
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
}

/// What each declaration gives: its type and IR slot, or the proof of an
/// error (its own or one it reads).
type Facts = Result<Known, ErrorGuaranteed>;

/// A lowered file and what is known of each declaration, or every error
/// and what is known anyway.
type LoweredFile = Result<(Program, SourceMap, Vec<Known>), (Vec<Diagnostic>, Box<Partial>)>;

/// Lowers a file to (unvalidated, uncompacted) IR with what is known of
/// each declaration, or returns every error and what is known anyway.
pub fn lower<'f>(file: &'f ast::File, line_of: &'f dyn Fn(Span) -> usize) -> LoweredFile {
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
        },
        map: SourceMap {
            header: file.name.span,
            ..SourceMap::default()
        },
        ranges: Vec::new(),
        line_of,
        suggestions: 0,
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
            ast::DeclKind::Term { .. } | ast::DeclKind::Shaping { .. }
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
        bound_inputs(&mut program, &ranges);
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
    match evaluate_ranges(&mut program, &ranges) {
        Ok(()) => Ok((program, l.map, known)),
        // A range error leaves every declaration's type and slot known.
        Err(errors) => {
            let decls = known.into_iter().map(Ok).collect();
            Err((errors, partial(program, l.map, decls)))
        }
    }
}

/// For a [`Partial`]: sets each input's range from its bound nodes where
/// they evaluate (with the params at their defaults) to a range that is not
/// empty and has no NaN bound. An input whose range has an error, or whose
/// bounds read a param with one, stays unbounded, which the interval
/// analysis reads soundly as "any value of its type".
fn bound_inputs(program: &mut Program, ranges: &[(usize, Typed, Typed, Span)]) {
    let params = &program.params;
    let default = |k: usize| params.get(k).map(|p| &p.default);
    let mut found = Vec::new();
    for &(index, lo, hi, _) in ranges {
        let lo = ir::eval::eval_constant_with(&program.nodes, &default, lo.node);
        let hi = ir::eval::eval_constant_with(&program.nodes, &default, hi.node);
        let (Some(lo), Some(hi)) = (lo, hi) else {
            continue;
        };
        let ok = lo
            .lanes()
            .into_iter()
            .zip(hi.lanes())
            .all(|(a, b)| !a.is_nan() && !b.is_nan() && a <= b);
        if ok {
            found.push((index, ir::Range { lo, hi }));
        }
    }
    for (index, range) in found {
        program.inputs[index].range = Some(range);
    }
}

/// An internal compiler error: the checker broke one of its own rules.
pub fn internal_error(span: Span, what: &str) -> Diagnostic {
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
pub fn unlowered(
    file: &ast::File,
    program: &Program,
    results: &[Result<(), ErrorGuaranteed>],
) -> Vec<Diagnostic> {
    let inputs: HashSet<&str> = program.inputs.iter().map(|i| i.name.as_str()).collect();
    let params: HashSet<&str> = program.params.iter().map(|p| p.name.as_str()).collect();
    let lets: HashSet<&str> = program.lets.iter().map(|l| l.name.as_str()).collect();
    let terms: HashSet<&str> = program.terms.iter().map(|t| t.name.as_str()).collect();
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

fn reserved(name: &ast::Ident) -> Diagnostic {
    Diagnostic::new(
        Code::ReservedName,
        format!("`{}` is a keyword and cannot be used as a name", name.name),
    )
    .primary(name.span, "reserved keyword")
    .help(format!("choose another name, e.g. `{}_`", name.name))
}

/// Computes the declared ranges from their (constant) bound nodes.
fn evaluate_ranges(
    program: &mut Program,
    ranges: &[(usize, Typed, Typed, Span)],
) -> Result<(), Vec<Diagnostic>> {
    if ranges.is_empty() {
        return Ok(());
    }
    let valid = rewardc_ir::validate(program.clone()).map_err(|e| {
        vec![internal_error(
            ranges[0].3,
            &format!("lowering produced invalid IR: {e}"),
        )]
    })?;
    let (params, _) = ir::eval::resolve_params(&valid, &[]);
    let mut sink = Sink::new();
    for &(index, lo, hi, span) in ranges {
        let lo = ir::eval::eval_constant(&valid.program().nodes, &params, lo.node);
        let hi = ir::eval::eval_constant(&valid.program().nodes, &params, hi.node);
        let (Some(lo), Some(hi)) = (lo, hi) else {
            // The checker let only constant bounds through.
            sink.emit_error(internal_error(span, "a range bound is not constant"));
            continue;
        };
        let lanes = lo.lanes().into_iter().zip(hi.lanes());
        let name = &program.inputs[index].name;
        let axes = ["x", "y", "z"];
        let mut ok = true;
        for (k, (a, b)) in lanes.enumerate() {
            if a.is_nan() || b.is_nan() {
                sink.emit_error(
                    Diagnostic::new(
                        Code::InvalidRange,
                        format!("the range of input `{name}` has a NaN bound"),
                    )
                    .primary(span, "NaN bound")
                    .help("write the range with finite or infinite numbers, e.g. `-1 .. 1`"),
                );
                ok = false;
                break;
            }
            if a > b {
                let which = if lo.ty() == Type::VEC3 {
                    format!(" on `{}`", axes[k])
                } else {
                    String::new()
                };
                sink.emit_error(
                    Diagnostic::new(
                        Code::InvalidRange,
                        format!("the range of input `{name}` is empty{which}: {a} > {b}"),
                    )
                    .primary(span, "lower bound above upper bound")
                    .help("write the range as `LO .. HI` with LO <= HI"),
                );
                ok = false;
                break;
            }
        }
        if ok {
            program.inputs[index].range = Some(ir::Range { lo, hi });
        }
    }
    sink.finish()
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

    /// Declares `name`, reporting keywords and redefinitions.
    fn declare(
        &mut self,
        name: &ast::Ident,
        kind: Kind<'f>,
        value: Lowered,
    ) -> Result<(), ErrorGuaranteed> {
        if KEYWORDS.contains(&name.name.as_str()) {
            return Err(self.error(reserved(name)));
        }
        if predeclared(&name.name).is_some() {
            let d = Diagnostic::new(
                Code::Redefinition,
                format!("the name `{}` is declared more than once", name.name),
            )
            .primary(name.span, format!("`{}` redeclared here", name.name))
            .note(format!(
                "`{}` is a constant declared before the file's first line",
                name.name
            ))
            .help("rename it");
            return Err(self.error(d));
        }
        if let Some(prev) = self.scope.get(&name.name) {
            let d = Diagnostic::new(
                Code::Redefinition,
                format!("the name `{}` is declared more than once", name.name),
            )
            .primary(name.span, format!("`{}` redeclared here", name.name))
            .secondary(
                prev.span,
                format!(
                    "first declared here as {} `{}`",
                    prev.kind.word(),
                    name.name
                ),
            )
            .help("rename one of them");
            return Err(self.error(d));
        }
        self.scope.insert(
            name.name.clone(),
            Binding {
                kind,
                span: name.span,
                value,
                order: self.order,
            },
        );
        Ok(())
    }

    /// Lowers one declaration: `Ok` means it reached the IR without error;
    /// beside it, what the declaration gives the ones after it (an input
    /// with a bad source still has its type, and so on).
    fn decl(&mut self, decl: &'f ast::Decl) -> (Result<(), ErrorGuaranteed>, Facts) {
        let known = |ty: Type, slot: Slot| Known { ty, slot };
        match &decl.kind {
            ast::DeclKind::Input {
                name,
                ty,
                range,
                source,
            } => self.input(name, ty, range.as_ref(), source.as_ref()),
            ast::DeclKind::Param { name, value } => {
                let what = format!("param `{}`", name.name);
                let v = self.expr(value, Context::Constant { what: &what });
                let index = self.program.params.len();
                let typed = v.map(|v| {
                    let index = index as u32;
                    // The default is computed once all params are known; see `finish_params`.
                    self.program.params.push(ir::Param {
                        name: name.name.clone(),
                        ty: v.ty,
                        default: zero(v.ty),
                        value: v.node,
                    });
                    self.map.params.push(name.span);
                    self.emit(v.ty, Op::Param { index }, name.span)
                });
                let declared = self.declare(name, Kind::Param, typed);
                let facts = typed.and_then(|t| {
                    self.finish_param(name.span)?;
                    Ok(known(t.ty, Slot::Param(index)))
                });
                (facts.and(declared), facts)
            }
            ast::DeclKind::Let { name, value } => {
                let v = self.expr(value, Context::Transition);
                let index = self.program.lets.len();
                if let Ok(v) = v {
                    self.program.lets.push(ir::Let {
                        name: name.name.clone(),
                        ty: v.ty,
                        value: v.node,
                    });
                    self.map.lets.push(name.span);
                }
                let declared = self.declare(name, Kind::Let { expr: value }, v);
                let facts = v.map(|v| known(v.ty, Slot::Let(index)));
                (facts.and(declared), facts)
            }
            ast::DeclKind::Term { name, value } => {
                let v = self.expr(value, Context::Transition);
                let v = v.and_then(|v| {
                    if v.ty == Type::Scalar {
                        return Ok(v);
                    }
                    let help = match v.ty {
                        Type::Vec(_) => {
                            "reduce it to a scalar, e.g. with `sum(...)`, `norm(...)` or `.x`"
                        }
                        _ => "turn it into a number, e.g. `if COND then 1 else 0`",
                    };
                    Err(self.error(
                        Diagnostic::new(
                            Code::TypeMismatch,
                            format!(
                                "term `{}` must be scalar, but its value is {}",
                                name.name, v.ty
                            ),
                        )
                        .primary(value.span, format!("this is {}", v.ty))
                        .help(help),
                    ))
                });
                let index = self.program.terms.len();
                if let Ok(v) = v {
                    self.push_term(name, v, None);
                }
                let declared = self.declare(name, Kind::Term { expr: value }, v);
                let facts = self.term_facts(v, index, declared);
                (facts.and(declared), facts)
            }
            ast::DeclKind::Shaping { name, value } => {
                let index = self.program.terms.len();
                let v = self.shaping(name, value);
                let declared = self.declare(name, Kind::Shaping, v);
                let facts = self.term_facts(v, index, declared);
                (facts.and(declared), facts)
            }
            ast::DeclKind::Success { value } => {
                if let Some((first, ..)) = self.success {
                    let e = self.error(
                        Diagnostic::new(
                            Code::DuplicateSuccess,
                            "`success` is declared more than once",
                        )
                        .primary(decl.keyword_span, "second `success` declared here")
                        .secondary(first, "first declared here")
                        .help(
                            "combine the conditions with `and` / `or` in one `success` declaration",
                        ),
                    );
                    return (Err(e), Err(e));
                }
                let v = self.expr(value, Context::Transition);
                let v = v.and_then(|v| {
                    if v.ty == Type::Bool {
                        return Ok(v);
                    }
                    Err(self.error(
                        Diagnostic::new(
                            Code::TypeMismatch,
                            format!("`success` must be bool, but its value is {}", v.ty),
                        )
                        .primary(value.span, format!("this is {}", v.ty))
                        .help("compare it, e.g. `success d < threshold`"),
                    ))
                });
                if let Ok(v) = v {
                    self.program.success = Some(v.node);
                    self.map.success = Some(value.span);
                }
                self.success = Some((decl.keyword_span, v, self.order));
                self.success_expr = Some(value);
                (v.map(|_| ()), v.map(|v| known(v.ty, Slot::Success)))
            }
        }
    }

    /// What a term that lowered to `v` gives: it is `program.terms[index]`
    /// when `push_term` put it there, which it does unless the name was
    /// already declared (an error `declared` holds).
    fn term_facts(
        &mut self,
        v: Lowered,
        index: usize,
        declared: Result<(), ErrorGuaranteed>,
    ) -> Facts {
        let v = v?;
        if self.program.terms.len() > index {
            return Ok(Known {
                ty: v.ty,
                slot: Slot::Term(index),
            });
        }
        match declared {
            Err(e) => Err(e),
            Ok(()) => Err(self.error(internal_error(
                self.map.header,
                "a term that checked is missing from the compiled reward",
            ))),
        }
    }

    /// Computes the default of the param just pushed from the params before it.
    fn finish_param(&mut self, span: Span) -> Result<(), ErrorGuaranteed> {
        let i = self.program.params.len() - 1;
        let value = self.program.params[i].value;
        let before = &self.program.params[..i];
        let default = |k: usize| before.get(k).map(|p| &p.default);
        match ir::eval::eval_constant_with(&self.nodes, &default, value) {
            Some(v) => {
                self.program.params[i].default = v;
                Ok(())
            }
            // The checker let only constant values through.
            None => Err(self.error(internal_error(span, "a param's value is not constant"))),
        }
    }

    fn input(
        &mut self,
        name: &ast::Ident,
        ty: &ast::Ident,
        range: Option<&(ast::Expr, ast::Expr)>,
        source: Option<&ast::SourceRef>,
    ) -> (Result<(), ErrorGuaranteed>, Facts) {
        // Errors that leave the input usable (a bad source or range).
        let mut status = Ok(());
        let t = match parse_type(&ty.name) {
            Ok(t) => Ok(t),
            Err(width) => {
                let other = ty.name.as_str();
                let mut d = Diagnostic::new(Code::TypeMismatch, format!("unknown type `{other}`"))
                    .primary(ty.span, "not a type");
                if let Some(n) = width {
                    d = d.note(format!(
                        "a vector has 1 to {} components, not {n}",
                        ir::MAX_WIDTH
                    ));
                } else {
                    d = d.note("the types are `scalar`, `bool` and `vecN` (`vec3`, `vec[N]`) for N from 1 to 1024");
                    if let Some(s) = suggest(other, ["scalar", "bool", "vec3"]) {
                        d = d.help(format!("did you mean `{s}`?"));
                    }
                }
                Err(self.error(d))
            }
        };
        let source = match (source, t) {
            (Some(src), Ok(t)) => match sources::resolve(src, t, &name.name) {
                Ok(s) => Some(s),
                Err(d) => {
                    status = Err(self.error(d));
                    None
                }
            },
            _ => None,
        };
        let index = self.program.inputs.len();
        let mut bounds = None;
        if let Some((lo, hi)) = range {
            let what = format!("the range of input `{}`", name.name);
            let a = self.expr(lo, Context::Constant { what: &what });
            let b = self.expr(hi, Context::Constant { what: &what });
            match (t, a, b) {
                (Ok(t), Ok(a), Ok(b)) => {
                    let span = lo.span.to(hi.span);
                    if t == Type::Bool {
                        status = Err(self.error(
                            Diagnostic::new(
                                Code::InvalidRange,
                                format!("bool input `{}` cannot have a range", name.name),
                            )
                            .primary(span, "range of a bool")
                            .help("remove the `in LO .. HI` clause"),
                        ));
                    } else if [a.ty, b.ty]
                        .iter()
                        .any(|&bt| bt != t && !(t.is_vec() && bt == Type::Scalar))
                    {
                        let (bad, bad_span) = if a.ty != t {
                            (a.ty, lo.span)
                        } else {
                            (b.ty, hi.span)
                        };
                        status = Err(self.error(
                            Diagnostic::new(
                                Code::InvalidRange,
                                format!("the range of {t} input `{}` must have {t}{} bounds, but one is {bad}", name.name, if t.is_vec() { " or scalar" } else { "" }),
                            )
                            .primary(bad_span, format!("this is {bad}"))
                            .help(if t.is_vec() { format!("write `LO .. HI` with numbers (the same for every component) or {t} values") } else { "write `LO .. HI` with numbers".to_string() }),
                        ));
                    } else {
                        bounds = Some((a, b, span));
                    }
                }
                (Err(e), ..) | (_, Err(e), _) | (.., Err(e)) => status = Err(e),
            }
        }
        let value = t.map(|t| {
            self.program.inputs.push(ir::Input {
                name: name.name.clone(),
                ty: t,
                range: None,
                source,
                prev_of: None,
            });
            self.map.inputs.push(name.span);
            if let Some((a, b, span)) = bounds {
                self.ranges.push((index, a, b, span));
            }
            self.emit(
                t,
                Op::Input {
                    index: index as u32,
                },
                name.span,
            )
        });
        let declared = self.declare(name, Kind::Input { index }, value);
        let facts = value.map(|v| Known {
            ty: v.ty,
            slot: Slot::Input(index),
        });
        (facts.and(declared).and(status), facts)
    }

    fn unknown_name(&mut self, name: &ast::Ident) -> ErrorGuaranteed {
        let mut d = Diagnostic::new(Code::UnknownName, format!("unknown name `{}`", name.name))
            .primary(name.span, "not declared before this use");
        if let Some(later) = self.all_names.get(name.name.as_str()) {
            if later.start > name.span.start {
                let line = (self.line_of)(*later);
                d = d
                    .secondary(*later, "declared here, after its use")
                    .help(format!(
                        "move the declaration of `{}` (line {line}) above this use",
                        name.name
                    ));
                return self.error(d);
            }
        }
        // Each search reads the whole scope: bounded, so that a file of
        // many unknown names checks in time linear in its size.
        self.suggestions += 1;
        if self.suggestions <= crate::MAX_NAME_SUGGESTIONS {
            if let Some(s) = suggest(&name.name, self.scope.keys().map(String::as_str)) {
                d = d.help(format!("did you mean `{s}`?"));
            }
        } else if self.suggestions == crate::MAX_NAME_SUGGESTIONS + 1 {
            d = d.note(format!(
                "this file has more than {} unknown names; the rest are reported without suggestions",
                crate::MAX_NAME_SUGGESTIONS
            ));
        }
        self.error(d)
    }

    fn push_term(&mut self, name: &ast::Ident, v: Typed, potential: Option<NodeId>) {
        // A name already bound is a redefinition, which `declare` reports.
        if !self.scope.contains_key(&name.name) {
            self.program.terms.push(ir::Term {
                name: name.name.clone(),
                value: v.node,
                potential,
            });
            self.map.terms.push(name.span);
        }
    }

    /// `shaping NAME = PHI` lowers to `gamma * PHI(next) - PHI(prev)`, which is
    /// potential-based by construction (Ng, Harada & Russell 1999) as long as
    /// PHI reads only the state: goals, observations, inputs a host supplies.
    fn shaping(&mut self, name: &ast::Ident, value: &'f ast::Expr) -> Lowered {
        let gamma = match self.scope.get("gamma").copied() {
            Some(Binding {
                kind: Kind::Param,
                value: Ok(g),
                ..
            }) if g.ty == Type::Scalar => Ok(g),
            Some(Binding {
                kind: Kind::Param,
                value: Err(e),
                ..
            }) => return Err(e),
            Some(Binding {
                kind: Kind::Param,
                value: Ok(g),
                span,
                ..
            }) => {
                let ty = g.ty;
                return Err(self.error(
                    Diagnostic::new(
                        Code::ShapingWithoutDiscount,
                        format!(
                            "shaping term `{}` needs a scalar param `gamma`, but `gamma` is {ty}",
                            name.name
                        ),
                    )
                    .primary(name.span, "shaping needs a scalar discount")
                    .secondary(span, format!("`gamma` is declared {ty} here"))
                    .help("declare the discount as a number, e.g. `param gamma = 0.95`"),
                ));
            }
            _ => Err(self.error(
                Diagnostic::new(Code::ShapingWithoutDiscount, format!("shaping term `{}` needs a scalar param `gamma`", name.name))
                    .primary(name.span, "shaping needs the discount `gamma`")
                    .note("a shaping term contributes `gamma * PHI(next) - PHI(prev)`; it keeps the optimal policy only when `gamma` is the discount the agent is trained with")
                    .help("declare it before this term, e.g. `param gamma = 0.95`"),
            )),
        };
        let dependencies = self.potential_reads(name, value);
        self.potential = Some(Potential::default());
        let next = self.expr(value, Context::Transition);
        let next = next.and_then(|v| {
            if v.ty == Type::Scalar {
                return Ok(v);
            }
            Err(self.error(
                Diagnostic::new(
                    Code::TypeMismatch,
                    format!(
                        "the potential of shaping term `{}` must be scalar, but it is {}",
                        name.name, v.ty
                    ),
                )
                .primary(value.span, format!("this is {}", v.ty))
                .help("reduce it to a scalar, e.g. `-sum(w * abs(achieved - goal))`"),
            ))
        });
        let result = match (gamma, next, dependencies) {
            (Ok(gamma), Ok(next), Ok(dependencies)) => {
                self.shaping_value(name, value, gamma, next, dependencies)
            }
            (Err(e), ..) | (_, Err(e), _) | (.., Err(e)) => Err(e),
        };
        self.potential = None;
        result
    }

    /// `gamma * next - PHI(prev)`, once `PHI(next)` has lowered.
    fn shaping_value(
        &mut self,
        name: &ast::Ident,
        value: &'f ast::Expr,
        gamma: Typed,
        next: Typed,
        mut dependencies: Vec<Dependency<'f>>,
    ) -> Lowered {
        self.potential.as_mut().expect("inside a potential").prev = true;
        // In declaration order, each one's own reads are already lowered, so
        // a long chain of lets costs no recursion.
        dependencies.sort_by_key(|d| d.order);
        for d in dependencies {
            let v = self.expr(d.expr, Context::Transition);
            self.potential
                .as_mut()
                .expect("inside a potential")
                .memo
                .insert(d.key, v);
        }
        let prev = self.expr(value, Context::Transition)?;
        let scaled = self.emit(
            Type::Scalar,
            Op::Binary {
                op: BinaryOp::Mul,
                lhs: gamma.node,
                rhs: next.node,
            },
            value.span,
        );
        let v = self.emit(
            Type::Scalar,
            Op::Binary {
                op: BinaryOp::Sub,
                lhs: scaled.node,
                rhs: prev.node,
            },
            value.span,
        );
        self.push_term(name, v, Some(next.node));
        Ok(v)
    }

    /// Reports every read of the potential of shaping term `shaping` that is
    /// not a function of the state: an input from an action or step info, or
    /// another shaping term, read directly or through lets, terms and
    /// `success`. Returns the lets, terms and `success` it reads, for
    /// lowering over the previous state.
    fn potential_reads(
        &mut self,
        shaping: &ast::Ident,
        value: &'f ast::Expr,
    ) -> Result<Vec<Dependency<'f>>, ErrorGuaranteed> {
        let mut status = Ok(());
        let mut seen = HashSet::new();
        let mut dependencies = Vec::new();
        // Each expression with the name the potential reads it through.
        let mut stack: Vec<(&'f ast::Expr, Option<(&'f str, Span)>)> = vec![(value, None)];
        let mut found = Vec::new();
        while let Some((expr, via)) = stack.pop() {
            found.clear();
            reads(expr, &mut found);
            for read in &found {
                let (key, span) = match read {
                    Read::Name(id) => (id.name.as_str(), id.span),
                    Read::Success(span) => ("success", *span),
                };
                let (kind, declared) = match read {
                    Read::Name(id) => match self.scope.get(&id.name) {
                        // Poisoned or unknown: lowering reports it.
                        Some(b) if b.value.is_ok() => (b.kind, b.span),
                        _ => continue,
                    },
                    Read::Success(_) => match (self.success, self.success_expr) {
                        (Some((keyword, Ok(_), _)), Some(expr)) => (Kind::Term { expr }, keyword),
                        _ => continue,
                    },
                };
                let (code, message, label, note, help) = match kind {
                    Kind::Param => continue,
                    Kind::Let { expr } | Kind::Term { expr } => {
                        if seen.insert(key) {
                            let order = match read {
                                Read::Success(_) => self.success.map_or(0, |s| s.2),
                                Read::Name(_) => self.scope[key].order,
                            };
                            dependencies.push(Dependency {
                                order,
                                key: key.to_string(),
                                expr,
                            });
                            stack.push((expr, via.or(Some((key, span)))));
                        }
                        continue;
                    }
                    Kind::Input { index } => match &self.program.inputs[index].source {
                        Some(src) if src.is_prev() => (
                            Code::InvalidPrevSource,
                            format!("reads `{key}`, which is read before the step"),
                            format!("`{key}` comes from `{src}`"),
                            "`PHI(prev)` is computed from the observation before the step, so on this input it would need the one two steps back, which no host keeps".to_string(),
                            format!("read `{}` in the potential instead (its `PHI(prev)` reads it before the step), or use `{key}` in a plain `term`", src.to_string().trim_start_matches("prev.")),
                        ),
                        Some(src @ (ir::Source::Action { .. } | ir::Source::Info { .. })) => (
                            Code::PotentialNotState,
                            format!("reads `{key}`, which is not part of the state"),
                            format!("`{key}` comes from `{src}`"),
                            "a potential is a function of the state; one that reads actions or step info is not potential-based".to_string(),
                            "use a plain `term` for it, or a potential over observations and goals".to_string(),
                        ),
                        _ => continue,
                    },
                    Kind::Shaping => (
                        Code::PotentialReadsShaping,
                        format!("reads shaping term `{key}`, which is not a function of the state"),
                        format!("`{key}` reads both the next and the previous state"),
                        "a shaping term's value is `gamma * PHI(next) - PHI(prev)`: it depends on two states, so a potential, evaluated on one state, cannot read it".to_string(),
                        format!("name the potential of `{key}` with `let` and read that name instead: `let phi = ...`, then `shaping {key} = phi` and `phi` here"),
                    ),
                };
                let mut d = Diagnostic::new(
                    code,
                    format!("the potential of shaping term `{}` {message}", shaping.name),
                )
                .primary(span, label)
                .secondary(declared, "declared here");
                if let Some((name, at)) = via {
                    d = d.secondary(
                        at,
                        format!("the potential reads `{key}` through `{name}` here"),
                    );
                }
                status = Err(self.error(d.note(note).help(help)));
            }
        }
        status.map(|()| dependencies)
    }

    /// A name inside a potential. Over the previous state every input (but
    /// the goal, which is the same for both states) reads its previous-state
    /// copy, and lets and terms are re-lowered. [`Self::potential_reads`]
    /// has already reported every read that is not state.
    fn potential_name(&mut self, name: &ast::Ident, b: &Binding<'f>, ctx: Context<'_>) -> Lowered {
        let p = self.potential.as_ref().expect("inside a potential");
        let prev = p.prev;
        match b.kind {
            Kind::Param => b.value,
            Kind::Input { index } => {
                let value = b.value?;
                let source = self.program.inputs[index].source.clone();
                if !prev || source == Some(ir::Source::DesiredGoal) {
                    return Ok(value);
                }
                if let Some(ir::Source::Action { .. } | ir::Source::Info { .. }) = &source {
                    return Err(self.error(internal_error(
                        name.span,
                        "a potential's previous state reads an input that is not state",
                    )));
                }
                if let Some(t) = self.prev_inputs.get(&index) {
                    return Ok(*t);
                }
                let input = self.program.inputs[index].clone();
                let new_index = self.program.inputs.len();
                self.program.inputs.push(ir::Input {
                    name: format!("prev.{}", input.name),
                    prev_of: Some(index as u32),
                    ..input
                });
                self.map.inputs.push(b.span);
                if let Some(&(_, lo, hi, span)) = self.ranges.iter().find(|r| r.0 == index) {
                    self.ranges.push((new_index, lo, hi, span));
                }
                let t = self.emit(
                    value.ty,
                    Op::Input {
                        index: new_index as u32,
                    },
                    name.span,
                );
                self.prev_inputs.insert(index, t);
                Ok(t)
            }
            Kind::Let { .. } | Kind::Term { .. } | Kind::Shaping if !prev => b.value,
            Kind::Let { expr } | Kind::Term { expr } => self.prev_of_expr(&name.name, expr, ctx),
            Kind::Shaping => Err(self.error(internal_error(
                name.span,
                "a potential's previous state reads a shaping term",
            ))),
        }
    }

    /// Lowers a let, term or success over the previous state (memoized).
    fn prev_of_expr(&mut self, key: &str, expr: &'f ast::Expr, ctx: Context<'_>) -> Lowered {
        if let Some(v) = self.potential.as_ref().and_then(|p| p.memo.get(key)) {
            return *v;
        }
        let v = self.expr(expr, ctx);
        self.potential
            .as_mut()
            .expect("inside a potential")
            .memo
            .insert(key.to_string(), v);
        v
    }

    fn expr(&mut self, e: &ast::Expr, ctx: Context<'_>) -> Lowered {
        use ast::ExprKind as K;
        match &e.kind {
            K::Number { value, text } => {
                if !value.is_finite() {
                    return Err(self.error(
                        Diagnostic::new(
                            Code::InvalidNumber,
                            format!("number `{text}` does not fit in an f64"),
                        )
                        .primary(e.span, "too large")
                        .help("the largest finite value is about 1.8e308"),
                    ));
                }
                Ok(self.emit(
                    Type::Scalar,
                    Op::Const {
                        value: Value::Scalar(*value),
                    },
                    e.span,
                ))
            }
            K::Bool(b) => Ok(self.emit(
                Type::Bool,
                Op::Const {
                    value: Value::Bool(*b),
                },
                e.span,
            )),
            K::Name(name) => {
                let Some(b) = self.scope.get(&name.name).copied() else {
                    if let Some(x) = predeclared(&name.name) {
                        return Ok(self.emit(
                            Type::Scalar,
                            Op::Const {
                                value: Value::Scalar(x),
                            },
                            e.span,
                        ));
                    }
                    return Err(self.unknown_name(name));
                };
                if self.potential.is_some() {
                    return self.potential_name(name, &b, ctx);
                }
                if let Context::Constant { what } = ctx {
                    if !matches!(b.kind, Kind::Param) {
                        return Err(self.error(
                            Diagnostic::new(Code::NonConstantParam, format!("{what} must be constant, but it uses {} `{}`", b.kind.word(), name.name))
                                .primary(name.span, format!("{} `{}` is not a constant", b.kind.word(), name.name))
                                .secondary(b.span, format!("`{}` declared here", name.name))
                                .help("params and ranges may use only literals and earlier params; compute values from inputs with `let`"),
                        ));
                    }
                }
                b.value
            }
            K::Success => {
                if let Context::Constant { what } = ctx {
                    return Err(self.error(
                        Diagnostic::new(
                            Code::NonConstantParam,
                            format!("{what} must be constant, but it uses `success`"),
                        )
                        .primary(e.span, "`success` is not a constant")
                        .help("params and ranges may use only literals and earlier params"),
                    ));
                }
                if self.potential.as_ref().is_some_and(|p| p.prev) {
                    return match self.success_expr {
                        Some(expr) => self.prev_of_expr("success", expr, ctx),
                        None => Err(self.error(internal_error(
                            e.span,
                            "a potential's previous state reads an undeclared `success`",
                        ))),
                    };
                }
                match self.success {
                    Some((_, v, _)) => v,
                    None => {
                        let d = Diagnostic::new(Code::UnknownName, "unknown name `success`")
                            .primary(e.span, "`success` is not declared before this use")
                            .help("declare the success predicate first, e.g. `success dist(achieved, goal) < 0.05`");
                        Err(self.error(d))
                    }
                }
            }
            K::Unary { op, arg } => {
                let a = self.expr(arg, ctx)?;
                match (op, a.ty) {
                    (ast::UnaryOp::Neg, Type::Scalar | Type::Vec(_)) => Ok(self.emit(
                        a.ty,
                        Op::Unary {
                            op: UnaryOp::Neg,
                            arg: a.node,
                        },
                        e.span,
                    )),
                    (ast::UnaryOp::Not, Type::Bool) => Ok(self.emit(
                        Type::Bool,
                        Op::Unary {
                            op: UnaryOp::Not,
                            arg: a.node,
                        },
                        e.span,
                    )),
                    (ast::UnaryOp::Neg, t) => Err(self.error(
                        Diagnostic::new(
                            Code::TypeMismatch,
                            format!("unary `-` takes a scalar or vec3, but its operand is {t}"),
                        )
                        .primary(arg.span, format!("this is {t}"))
                        .help("use `not` to negate a bool"),
                    )),
                    (ast::UnaryOp::Not, t) => Err(self.error(
                        Diagnostic::new(
                            Code::TypeMismatch,
                            format!("`not` takes a bool, but its operand is {t}"),
                        )
                        .primary(arg.span, format!("this is {t}"))
                        .help("compare it first, e.g. `not (x > 0)`"),
                    )),
                }
            }
            K::Binary {
                op,
                op_span,
                lhs,
                rhs,
            } => {
                let a = self.expr(lhs, ctx);
                let b = self.expr(rhs, ctx);
                let (a, b) = (a?, b?);
                self.binary(*op, *op_span, e.span, (a, lhs.span), (b, rhs.span))
            }
            K::If {
                cond,
                then,
                otherwise,
            } => {
                let c = self.expr(cond, ctx);
                let t = self.expr(then, ctx);
                let o = self.expr(otherwise, ctx);
                let c = c.and_then(|c| {
                    if c.ty == Type::Bool {
                        return Ok(c);
                    }
                    Err(self.error(
                        Diagnostic::new(
                            Code::TypeMismatch,
                            format!("the condition of `if` must be bool, but it is {}", c.ty),
                        )
                        .primary(cond.span, format!("this is {}", c.ty))
                        .help("compare it, e.g. `if x > 0 then ...`"),
                    ))
                });
                let (c, t, o) = (c?, t?, o?);
                if t.ty != o.ty {
                    return Err(self.error(
                        Diagnostic::new(
                            Code::TypeMismatch,
                            format!(
                                "the arms of `if` have different types: {} and {}",
                                t.ty, o.ty
                            ),
                        )
                        .primary(otherwise.span, format!("this is {}", o.ty))
                        .secondary(then.span, format!("this is {}", t.ty))
                        .help("both arms must have the same type"),
                    ));
                }
                Ok(self.emit(
                    t.ty,
                    Op::Select {
                        cond: c.node,
                        then: t.node,
                        otherwise: o.node,
                    },
                    e.span,
                ))
            }
            K::Component {
                arg,
                axis,
                axis_span,
            } => {
                let a = self.expr(arg, ctx)?;
                let c = ["x", "y", "z"][*axis as usize];
                if !a.ty.is_vec() {
                    return Err(self.error(
                        Diagnostic::new(
                            Code::TypeMismatch,
                            format!("`.{c}` takes a vector, but its operand is {}", a.ty),
                        )
                        .primary(arg.span, format!("this is {}", a.ty))
                        .secondary(*axis_span, "component access"),
                    ));
                }
                if *axis as usize >= a.ty.width() {
                    return Err(self.error(
                        Diagnostic::new(
                            Code::IndexOutOfRange,
                            format!(
                                "`.{c}` is component {axis}, but its operand is {} (components 0 to {})",
                                a.ty,
                                a.ty.width() - 1
                            ),
                        )
                        .primary(*axis_span, format!("component {axis}"))
                        .secondary(arg.span, format!("this is {}", a.ty))
                        .help("index the components that exist, e.g. `v[0]`"),
                    ));
                }
                Ok(self.emit(
                    Type::Scalar,
                    Op::Component {
                        arg: a.node,
                        axis: u16::from(*axis),
                    },
                    e.span,
                ))
            }
            K::Index {
                arg,
                start,
                end,
                index_span,
            } => {
                let a = self.expr(arg, ctx)?;
                self.index(e.span, (a, arg.span), *start, *end, *index_span)
            }
            K::Call { func, args } => self.call(e, func, args, ctx),
        }
    }

    /// `v[i]` (`end` is `None`) or `v[start:end]`.
    fn index(
        &mut self,
        span: Span,
        (a, arg_span): (Typed, Span),
        start: u64,
        end: Option<u64>,
        index_span: Span,
    ) -> Lowered {
        let written = match end {
            Some(end) => format!("[{start}:{end}]"),
            None => format!("[{start}]"),
        };
        if !a.ty.is_vec() {
            return Err(self.error(
                Diagnostic::new(
                    Code::TypeMismatch,
                    format!("`{written}` takes a vector, but its operand is {}", a.ty),
                )
                .primary(arg_span, format!("this is {}", a.ty))
                .secondary(index_span, "indexing"),
            ));
        }
        let width = a.ty.width() as u64;
        let out_of_range = |what: String, help: String| {
            Diagnostic::new(Code::IndexOutOfRange, what)
                .primary(index_span, "out of range")
                .secondary(arg_span, format!("this is {}", a.ty))
                .help(help)
        };
        match end {
            None if start >= width => Err(self.error(out_of_range(
                format!(
                    "index {start} is out of range for {} (indices 0 to {})",
                    a.ty,
                    width - 1
                ),
                format!("use an index below {width}"),
            ))),
            None => Ok(self.emit(
                Type::Scalar,
                Op::Component {
                    arg: a.node,
                    axis: start as u16,
                },
                span,
            )),
            Some(end) if end <= start => Err(self.error(out_of_range(
                format!("the slice `{written}` is empty: it ends at or before its start"),
                "write `[a:b]` with a < b; `[a:b]` holds components a to b - 1".into(),
            ))),
            Some(end) if end > width => Err(self.error(out_of_range(
                format!(
                    "the slice `{written}` is out of range for {}: it ends at {end}, past its width {width}",
                    a.ty
                ),
                format!("end the slice at {width} or before"),
            ))),
            Some(end) => Ok(self.emit(
                Type::Vec((end - start) as u16),
                Op::Slice {
                    arg: a.node,
                    start: start as u16,
                    end: end as u16,
                },
                span,
            )),
        }
    }

    fn binary(
        &mut self,
        op: ast::BinaryOp,
        op_span: Span,
        span: Span,
        a: (Typed, Span),
        b: (Typed, Span),
    ) -> Lowered {
        use ast::BinaryOp as A;
        let ((a, a_span), (b, b_span)) = (a, b);
        let sym = op.symbol();
        let mismatch = |want: &str, help: &str| {
            let (bad, bad_span) = match want {
                "bool" => {
                    if a.ty != Type::Bool {
                        (a.ty, a_span)
                    } else {
                        (b.ty, b_span)
                    }
                }
                "scalar" => {
                    if a.ty != Type::Scalar {
                        (a.ty, a_span)
                    } else {
                        (b.ty, b_span)
                    }
                }
                _ => {
                    if a.ty == Type::Bool {
                        (a.ty, a_span)
                    } else {
                        (b.ty, b_span)
                    }
                }
            };
            let side = if bad_span == a_span { "left" } else { "right" };
            Diagnostic::new(
                Code::TypeMismatch,
                format!("`{sym}` takes {want} operands, but the {side} operand is {bad}"),
            )
            .primary(bad_span, format!("this is {bad}"))
            .secondary(op_span, "operator")
            .help(help.to_string())
        };
        let (ir_op, ty) = match op {
            A::Add | A::Sub | A::Mul | A::Div => {
                let ty = match (a.ty, b.ty) {
                    (Type::Bool, _) | (_, Type::Bool) => {
                        let d = mismatch("scalar or vector", "arithmetic takes numbers; turn a bool into one with `if COND then 1 else 0`");
                        return Err(self.error(d));
                    }
                    (Type::Scalar, t) | (t, Type::Scalar) => t,
                    (x, y) if x == y => x,
                    (x, y) => {
                        return Err(self.error(
                            Diagnostic::new(
                                Code::TypeMismatch,
                                format!("`{sym}` takes two vectors of one width, but the operands are {x} and {y}"),
                            )
                            .primary(b_span, format!("this is {y}"))
                            .secondary(a_span, format!("this is {x}"))
                            .help("slice one to the other's width, e.g. `v[0:3]`, or build one with `vec(...)`"),
                        ));
                    }
                };
                let o = match op {
                    A::Add => BinaryOp::Add,
                    A::Sub => BinaryOp::Sub,
                    A::Mul => BinaryOp::Mul,
                    _ => BinaryOp::Div,
                };
                (o, ty)
            }
            A::Pow => {
                if (a.ty, b.ty) != (Type::Scalar, Type::Scalar) {
                    let d = mismatch("scalar", "`^` is scalar power; for a vec3 raise each component, e.g. `v.x ^ 2`, or use `dot(v, v)`");
                    return Err(self.error(d));
                }
                (BinaryOp::Pow, Type::Scalar)
            }
            A::Lt | A::Le | A::Gt | A::Ge | A::Eq | A::Ne => {
                if (a.ty, b.ty) != (Type::Scalar, Type::Scalar) {
                    let d = mismatch(
                        "scalar",
                        "compare scalars, e.g. `norm(v) < 0.05` or `v.x > 0`",
                    );
                    return Err(self.error(d));
                }
                let o = match op {
                    A::Lt => BinaryOp::Lt,
                    A::Le => BinaryOp::Le,
                    A::Gt => BinaryOp::Gt,
                    A::Ge => BinaryOp::Ge,
                    A::Eq => BinaryOp::Eq,
                    _ => BinaryOp::Ne,
                };
                (o, Type::Bool)
            }
            A::And | A::Or => {
                if (a.ty, b.ty) != (Type::Bool, Type::Bool) {
                    let d = mismatch("bool", "combine conditions, e.g. `x > 0 and y > 0`");
                    return Err(self.error(d));
                }
                (
                    if op == A::And {
                        BinaryOp::And
                    } else {
                        BinaryOp::Or
                    },
                    Type::Bool,
                )
            }
        };
        Ok(self.emit(
            ty,
            Op::Binary {
                op: ir_op,
                lhs: a.node,
                rhs: b.node,
            },
            span,
        ))
    }

    fn call(
        &mut self,
        e: &ast::Expr,
        func: &ast::Ident,
        args: &[ast::Expr],
        ctx: Context<'_>,
    ) -> Lowered {
        let (entries, width) = builtins::lookup(&func.name);
        if entries.is_empty() {
            let mut d = Diagnostic::new(
                Code::UnknownFunction,
                format!("unknown function `{}`", func.name),
            )
            .primary(func.span, "not a built-in function");
            let names = builtins::BUILTINS.iter().map(|b| b.name);
            if let Some(s) = suggest(&func.name, names) {
                d = d.help(format!("did you mean `{s}`?"));
            } else if self.scope.contains_key(&func.name) {
                d = d.help(format!("`{}` is a value, not a function", func.name));
            } else {
                d = d.note(format!(
                    "the built-in functions are {}",
                    builtins::names("")
                ));
            }
            let reported = self.error(d);
            for a in args {
                // Their own errors are worth reporting too; their values are not needed.
                let _ = self.expr(a, ctx);
            }
            return Err(reported);
        }
        let Some(builtin) = entries.iter().copied().find(|b| b.accepts(args.len())) else {
            for a in args {
                let _ = self.expr(a, ctx);
            }
            let counts = match entries.as_slice() {
                [b] if b.arity() == usize::MAX => format!("at least {}", b.required()),
                [b] if b.required() < b.arity() => format!("{} to {}", b.required(), b.arity()),
                [b] => b.arity().to_string(),
                many => {
                    let n: Vec<String> = many.iter().map(|b| b.arity().to_string()).collect();
                    n.join(" or ")
                }
            };
            let s = if counts == "1" { "" } else { "s" };
            let calls: Vec<String> = entries
                .iter()
                .map(|b| format!("`{}`", b.signature))
                .collect();
            return Err(self.error(
                Diagnostic::new(
                    Code::ArgumentCount,
                    format!(
                        "`{}` takes {counts} argument{s}, but {} {} given",
                        func.name,
                        args.len(),
                        if args.len() == 1 { "was" } else { "were" }
                    ),
                )
                .primary(
                    e.span,
                    format!(
                        "{} argument{}",
                        args.len(),
                        if args.len() == 1 { "" } else { "s" }
                    ),
                )
                .help(format!("call it as {}", calls.join(" or "))),
            ));
        };
        if builtin.shape == Shape::Tolerance {
            return self.tolerance(e, args, ctx);
        }
        let values: Vec<Lowered> = args.iter().map(|a| self.expr(a, ctx)).collect();
        let values: Vec<Typed> = values.into_iter().collect::<Result<_, _>>()?;
        let calls: Vec<String> = entries
            .iter()
            .map(|b| format!("`{}`", b.signature))
            .collect();
        let calls = calls.join(" or ");
        let bad = |me: &mut Self, i: usize, want: &str| {
            me.error(
                Diagnostic::new(
                    Code::TypeMismatch,
                    format!(
                        "`{}` takes {want}, but argument {} is {}",
                        func.name,
                        i + 1,
                        values[i].ty
                    ),
                )
                .primary(args[i].span, format!("this is {}", values[i].ty))
                .help(format!("call it as {calls}")),
            )
        };
        // Two vector arguments of different widths.
        let widths = |me: &mut Self| -> Result<Type, ErrorGuaranteed> {
            let mut wide: Option<(usize, Type)> = None;
            for (i, v) in values.iter().enumerate() {
                if !v.ty.is_vec() {
                    continue;
                }
                match wide {
                    None => wide = Some((i, v.ty)),
                    Some((_, t)) if t == v.ty => {}
                    Some((j, t)) => {
                        return Err(me.error(
                            Diagnostic::new(
                                Code::TypeMismatch,
                                format!(
                                    "`{}` takes vectors of one width, but argument {} is {t} and argument {} is {}",
                                    func.name,
                                    j + 1,
                                    i + 1,
                                    v.ty
                                ),
                            )
                            .primary(args[i].span, format!("this is {}", v.ty))
                            .secondary(args[j].span, format!("this is {t}"))
                            .help("slice one to the other's width, e.g. `v[0:3]`"),
                        ))
                    }
                }
            }
            Ok(wide.map_or(Type::Scalar, |(_, t)| t))
        };
        let ty = match builtin.shape {
            Shape::Componentwise | Shape::Norm => {
                if let Some(i) = values.iter().position(|v| v.ty == Type::Bool) {
                    return Err(bad(self, i, "scalar or vector arguments"));
                }
                if builtin.shape == Shape::Norm {
                    if let Some(i) = values.iter().skip(1).position(|v| v.ty != Type::Scalar) {
                        return Err(bad(self, i + 1, "a residual and scalar params"));
                    }
                    Type::Scalar
                } else {
                    widths(self)?
                }
            }
            Shape::Reduce => {
                if let Some(i) = values.iter().position(|v| !v.ty.is_vec()) {
                    return Err(bad(self, i, "vector arguments"));
                }
                widths(self)?;
                Type::Scalar
            }
            Shape::Predicate => {
                if values[0].ty == Type::Bool {
                    return Err(bad(self, 0, "a scalar or vector argument"));
                }
                Type::Bool
            }
            Shape::Quaternion => {
                let want: Vec<Type> = builtin
                    .params()
                    .iter()
                    .map(|p| if *p == "v" { Type::VEC3 } else { Type::VEC4 })
                    .collect();
                if let Some(i) = (0..values.len()).find(|&i| values[i].ty != want[i]) {
                    let w = want[i];
                    return Err(bad(self, i, &format!("{w} for `{}`", builtin.params()[i])));
                }
                match builtin.lowering {
                    Lowering::Binary(BinaryOp::QuatAngle) => Type::Scalar,
                    Lowering::Binary(BinaryOp::QuatRotate) => Type::VEC3,
                    _ => Type::VEC4,
                }
            }
            Shape::Construct => {
                if let Some(i) = values.iter().position(|v| v.ty == Type::Bool) {
                    return Err(bad(self, i, "scalar or vector arguments"));
                }
                let total: usize = values.iter().map(|v| v.ty.width()).sum();
                if let Some(n) = width {
                    if total != n {
                        return Err(self.error(
                            Diagnostic::new(
                                Code::TypeMismatch,
                                format!(
                                    "`{}` builds a vector of width {n}, but its arguments have {total} components",
                                    func.name
                                ),
                            )
                            .primary(e.span, format!("{total} components"))
                            .help(format!("give {n} components, or write `vec(...)` for a vector of any width")),
                        ));
                    }
                }
                match Type::vec(total) {
                    Some(t) => t,
                    None => {
                        return Err(self.error(
                            Diagnostic::new(
                                Code::TypeMismatch,
                                format!(
                                    "`{}` builds a vector of {total} components, but a vector has 1 to {}",
                                    func.name,
                                    ir::MAX_WIDTH
                                ),
                            )
                            .primary(e.span, format!("{total} components")),
                        ));
                    }
                }
            }
            Shape::Tolerance => unreachable!("handled above"),
        };
        let v = |i: usize| values[i].node;
        let span = e.span;
        let unary = |me: &mut Self, op: UnaryOp, ty: Type, arg: NodeId| {
            me.emit(ty, Op::Unary { op, arg }, span)
        };
        let bin = |me: &mut Self, op: BinaryOp, ty: Type, lhs: NodeId, rhs: NodeId| {
            me.emit(ty, Op::Binary { op, lhs, rhs }, span)
        };
        Ok(match builtin.lowering {
            Lowering::Unary(op) => unary(self, op, ty, v(0)),
            Lowering::Binary(op) => bin(self, op, ty, v(0), v(1)),
            Lowering::OfDifference(op) => {
                let diff = bin(self, BinaryOp::Sub, values[0].ty, v(0), v(1));
                unary(self, op, ty, diff.node)
            }
            Lowering::Clamp => {
                let lower_ty = if values[0].ty.is_vec() {
                    values[0].ty
                } else {
                    values[1].ty
                };
                let lower = bin(self, BinaryOp::Max, lower_ty, v(0), v(1));
                bin(self, BinaryOp::Min, ty, lower.node, v(2))
            }
            Lowering::Concat if ty == Type::VEC3 && values.iter().all(|v| v.ty == Type::Scalar) => {
                // As `vec3(x, y, z)` always lowered.
                self.emit(
                    ty,
                    Op::MakeVec3 {
                        x: v(0),
                        y: v(1),
                        z: v(2),
                    },
                    span,
                )
            }
            Lowering::Concat => self.emit(
                ty,
                Op::Concat {
                    parts: values.iter().map(|v| v.node).collect(),
                },
                span,
            ),
            Lowering::Norm(norm) => self.emit(
                ty,
                Op::Norm {
                    norm,
                    arg: v(0),
                    params: values[1..].iter().map(|v| v.node).collect(),
                },
                span,
            ),
            Lowering::Tolerance => unreachable!("handled above"),
        })
    }

    /// `tolerance(x, lo, hi, margin = 0, sigmoid = gaussian,
    /// value_at_margin = 0.1)`: `sigmoid` is a bare word, `margin` and
    /// `value_at_margin` are constant, and the domains dm_control rejects
    /// at run time are errors here.
    fn tolerance(&mut self, e: &ast::Expr, args: &[ast::Expr], ctx: Context<'_>) -> Lowered {
        let span = e.span;
        let mut values: Vec<Lowered> = args[..3].iter().map(|a| self.expr(a, ctx)).collect();
        let margin = match args.get(3) {
            Some(a) => self.expr(
                a,
                Context::Constant {
                    what: "the margin of `tolerance`",
                },
            ),
            None => Ok(self.emit(
                Type::Scalar,
                Op::Const {
                    value: Value::Scalar(0.0),
                },
                span,
            )),
        };
        let sigmoid = match args.get(4) {
            None => Ok(ir::Sigmoid::Gaussian),
            Some(a) => match &a.kind {
                ast::ExprKind::Name(n) if ir::Sigmoid::from_name(&n.name).is_some() => {
                    Ok(ir::Sigmoid::from_name(&n.name).expect("just matched"))
                }
                _ => {
                    let names: Vec<String> = ir::Sigmoid::ALL
                        .iter()
                        .map(|s| format!("`{}`", s.name()))
                        .collect();
                    Err(self.error(
                        Diagnostic::new(
                            Code::InvalidTolerance,
                            "the sigmoid of `tolerance` must be one of its eight names",
                        )
                        .primary(a.span, "not a sigmoid name")
                        .note(format!("the sigmoids are {}", names.join(", ")))
                        .help("write the name bare, e.g. `tolerance(x, 0, 1, 0.5, long_tail)`"),
                    ))
                }
            },
        };
        let vam = match args.get(5) {
            Some(a) => self.expr(
                a,
                Context::Constant {
                    what: "the value_at_margin of `tolerance`",
                },
            ),
            None => Ok(self.emit(
                Type::Scalar,
                Op::Const {
                    value: Value::Scalar(0.1),
                },
                span,
            )),
        };
        values.push(margin);
        values.push(vam);
        let sigmoid = sigmoid?;
        let values: Vec<Typed> = values.into_iter().collect::<Result<_, _>>()?;
        let arg_span = |i: usize| args.get(i).map_or(span, |a| a.span);
        for (i, v) in values.iter().enumerate() {
            let scalar_only = i >= 3;
            if v.ty == Type::Bool || (scalar_only && v.ty != Type::Scalar) {
                let want = if scalar_only {
                    "a scalar"
                } else {
                    "a scalar or vector"
                };
                let which = ["x", "lo", "hi", "margin", "value_at_margin"][i];
                return Err(self.error(
                    Diagnostic::new(
                        Code::TypeMismatch,
                        format!("`tolerance` takes {want} for `{which}`, but it is {}", v.ty),
                    )
                    .primary(
                        arg_span(if i == 4 { 5 } else { i }),
                        format!("this is {}", v.ty),
                    ),
                ));
            }
        }
        let mut wide = Type::Scalar;
        for (i, v) in values[..3].iter().enumerate() {
            if v.ty.is_vec() {
                if wide.is_vec() && wide != v.ty {
                    return Err(self.error(
                        Diagnostic::new(
                            Code::TypeMismatch,
                            format!("`tolerance` takes vectors of one width, but its arguments are {wide} and {}", v.ty),
                        )
                        .primary(arg_span(i), format!("this is {}", v.ty)),
                    ));
                }
                wide = v.ty;
            }
        }
        // The domains dm_control checks, on the constant arguments.
        let constant = |me: &Self, t: Typed| {
            let params = &me.program.params;
            let default = |k: usize| params.get(k).map(|p| &p.default);
            ir::eval::eval_constant_with(&me.nodes, &default, t.node)
        };
        let num = |v: Option<Value>| match v {
            Some(Value::Scalar(x)) => Some(vec![x]),
            Some(Value::Vec(l)) => Some(l),
            _ => None,
        };
        let (lo, hi) = (
            num(constant(self, values[1])),
            num(constant(self, values[2])),
        );
        let margin = num(constant(self, values[3])).map(|m| m[0]);
        let vam = num(constant(self, values[4])).map(|v| v[0]);
        let invalid = |me: &mut Self, at: usize, message: String, help: &str| {
            me.error(
                Diagnostic::new(Code::InvalidTolerance, message)
                    .primary(arg_span(at), "outside what dm_control accepts")
                    .help(help.to_string()),
            )
        };
        let domain = ops::tolerance_domain(sigmoid, lo.as_deref(), hi.as_deref(), margin, vam);
        if let Err(why) = domain {
            let (at, message, help) = match &why {
                ops::ToleranceDomain::ReversedBounds { .. } => (
                    1,
                    why.to_string(),
                    "write the lower bound first: `tolerance(x, lo, hi)` with lo <= hi",
                ),
                ops::ToleranceDomain::NegativeMargin(_) => (
                    3,
                    why.to_string(),
                    "give a margin of 0 (an indicator of the bounds) or more",
                ),
                ops::ToleranceDomain::ValueAtMargin { value, domain } => (
                    5,
                    format!(
                        "the value_at_margin of `tolerance` with sigmoid `{}` must satisfy {domain}, but it is {value}",
                        sigmoid.name()
                    ),
                    "give a value_at_margin strictly between 0 and 1, e.g. 0.1",
                ),
            };
            return Err(invalid(self, at, message, help));
        }
        Ok(self.emit(
            wide,
            Op::Tolerance {
                sigmoid,
                x: values[0].node,
                lo: values[1].node,
                hi: values[2].node,
                margin: values[3].node,
                value_at_margin: values[4].node,
            },
            span,
        ))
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

/// A type as written (`scalar`, `bool`, `vecN`, `vec[N]`), or, when it is
/// not one, the width it asked for if it is a vector of a bad width.
fn parse_type(text: &str) -> Result<Type, Option<u64>> {
    let digits = text
        .strip_prefix("vec[")
        .and_then(|t| t.strip_suffix(']'))
        .or_else(|| text.strip_prefix("vec").filter(|d| !d.starts_with('[')));
    match digits {
        Some(d) if !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()) => {
            let n = d.parse::<u64>().unwrap_or(u64::MAX);
            usize::try_from(n).ok().and_then(Type::vec).ok_or(Some(n))
        }
        _ => Type::parse(text).filter(|t| !t.is_vec()).ok_or(None),
    }
}

fn zero(t: Type) -> Value {
    match t {
        Type::Scalar => Value::Scalar(0.0),
        Type::Bool => Value::Bool(false),
        Type::Vec(n) => Value::Vec(vec![0.0; n as usize]),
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
