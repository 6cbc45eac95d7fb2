//! One pass over the AST that resolves names, checks types and the rules
//! of the language, and emits IR nodes. Errors are collected, not thrown:
//! an ill-typed expression becomes "poison" (`None`) that suppresses
//! follow-on errors, so each mistake is reported once.

use crate::builtins::{self, Builtin, Shape};
use crate::{sources, SourceMap};
use rewardc_diagnostics::{suggest, Code, Diagnostic, Span};
use rewardc_ir::{self as ir, BinaryOp, Node, NodeId, Op, Program, Type, UnaryOp, Value};
use rewardc_syntax::{ast, KEYWORDS};
use std::collections::HashMap;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Input,
    Param,
    Let,
    Term,
}

impl Kind {
    fn word(self) -> &'static str {
        match self {
            Kind::Input => "input",
            Kind::Param => "param",
            Kind::Let => "let",
            Kind::Term => "term",
        }
    }
}

#[derive(Debug, Clone)]
struct Binding<'f> {
    kind: Kind,
    span: Span,
    /// `None` when the declaration itself had an error.
    value: Option<Typed>,
    /// The defining expression of a let or term, re-lowered over the
    /// previous state when a `shaping` potential uses it.
    expr: Option<&'f ast::Expr>,
    /// For an input, its index.
    input: Option<usize>,
}

/// While lowering a `shaping` potential: which state it is evaluated in.
#[derive(Debug, Clone, Default)]
struct Potential {
    /// The shaping term's name, for messages.
    term: String,
    /// Lowering `PHI(prev)`: inputs read their previous-state copies.
    prev: bool,
    /// Lets, terms and success already lowered over the previous state.
    memo: HashMap<String, Option<Typed>>,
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
    success: Option<(Span, Option<Typed>)>,
    diags: Vec<Diagnostic>,
    program: Program,
    map: SourceMap,
    /// Range bound nodes per input, evaluated once params are known.
    ranges: Vec<(usize, Typed, Typed, Span)>,
    line_of: &'f dyn Fn(Span) -> usize,
}

/// Lowers a file to (unvalidated, uncompacted) IR, or returns every error.
pub fn lower<'f>(
    file: &'f ast::File,
    line_of: &'f dyn Fn(Span) -> usize,
) -> Result<(Program, SourceMap), Vec<Diagnostic>> {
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
        diags: Vec::new(),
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
    };
    for decl in &file.decls {
        l.decl(decl);
    }
    if file.decls.iter().all(|d| {
        !matches!(
            d.kind,
            ast::DeclKind::Term { .. } | ast::DeclKind::Shaping { .. }
        )
    }) {
        l.diags.push(
            Diagnostic::new(
                Code::MissingTerm,
                format!("reward `{}` declares no term", file.name.name),
            )
            .primary(file.name.span, "this reward has no term")
            .help("add a term, e.g. `term sparse = if success then 0 else -1`"),
        );
    }
    if !l.diags.is_empty() {
        return Err(l.diags);
    }
    let ranges = std::mem::take(&mut l.ranges);
    let mut program = l.program;
    program.nodes = l.nodes;
    l.map.nodes = l.node_spans;
    evaluate_ranges(&mut program, &ranges)?;
    Ok((program, l.map))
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
        vec![Diagnostic::new(
            Code::InvalidIr,
            format!("internal error: lowering produced invalid IR: {e}"),
        )]
    })?;
    let (params, _) = rewardc_interp::resolve_params(&valid, &[]);
    let mut diags = Vec::new();
    for &(index, lo, hi, span) in ranges {
        let lo = rewardc_interp::eval_constant(&valid.program().nodes, &params, lo.node);
        let hi = rewardc_interp::eval_constant(&valid.program().nodes, &params, hi.node);
        let (Some(lo), Some(hi)) = (lo, hi) else {
            continue;
        };
        let lanes = lo.lanes().into_iter().zip(hi.lanes());
        let name = &program.inputs[index].name;
        let axes = ["x", "y", "z"];
        let mut ok = true;
        for (k, (a, b)) in lanes.enumerate() {
            if a.is_nan() || b.is_nan() {
                diags.push(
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
                let which = if lo.ty() == Type::Vec3 {
                    format!(" on `{}`", axes[k])
                } else {
                    String::new()
                };
                diags.push(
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
    if diags.is_empty() {
        Ok(())
    } else {
        Err(diags)
    }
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

    fn error(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    /// Declares `name`, reporting keywords and redefinitions. Returns false
    /// when the name cannot be bound.
    fn declare(&mut self, name: &ast::Ident, kind: Kind, value: Option<Typed>) -> bool {
        self.declare_with(name, kind, value, None, None)
    }

    fn declare_with(
        &mut self,
        name: &ast::Ident,
        kind: Kind,
        value: Option<Typed>,
        expr: Option<&'f ast::Expr>,
        input: Option<usize>,
    ) -> bool {
        if KEYWORDS.contains(&name.name.as_str()) {
            self.error(reserved(name));
            return false;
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
            self.error(d);
            return false;
        }
        self.scope.insert(
            name.name.clone(),
            Binding {
                kind,
                span: name.span,
                value,
                expr,
                input,
            },
        );
        true
    }

    fn decl(&mut self, decl: &'f ast::Decl) {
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
                let typed = v.map(|v| {
                    let index = self.program.params.len() as u32;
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
                self.declare(name, Kind::Param, typed);
                if typed.is_some() {
                    self.finish_param();
                }
            }
            ast::DeclKind::Let { name, value } => {
                let v = self.expr(value, Context::Transition);
                if let Some(v) = v {
                    self.program.lets.push(ir::Let {
                        name: name.name.clone(),
                        ty: v.ty,
                        value: v.node,
                    });
                    self.map.lets.push(name.span);
                }
                self.declare_with(name, Kind::Let, v, Some(value), None);
            }
            ast::DeclKind::Term { name, value } => {
                let v = self.expr(value, Context::Transition);
                let v = v.and_then(|v| {
                    if v.ty == Type::Scalar {
                        return Some(v);
                    }
                    let help = match v.ty {
                        Type::Vec3 => {
                            "reduce it to a scalar, e.g. with `sum(...)`, `norm(...)` or `.x`"
                        }
                        _ => "turn it into a number, e.g. `if COND then 1 else 0`",
                    };
                    self.error(
                        Diagnostic::new(
                            Code::TypeMismatch,
                            format!(
                                "term `{}` must be scalar, but its value is {}",
                                name.name, v.ty
                            ),
                        )
                        .primary(value.span, format!("this is {}", v.ty))
                        .help(help),
                    );
                    None
                });
                if let Some(v) = v {
                    self.push_term(name, v, None);
                }
                self.declare_with(name, Kind::Term, v, Some(value), None);
            }
            ast::DeclKind::Shaping { name, value } => {
                let v = self.shaping(name, value);
                self.declare_with(name, Kind::Term, v, None, None);
            }
            ast::DeclKind::Success { value } => {
                if let Some((first, _)) = self.success {
                    self.error(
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
                    return;
                }
                let v = self.expr(value, Context::Transition);
                let v = v.and_then(|v| {
                    if v.ty == Type::Bool {
                        return Some(v);
                    }
                    self.error(
                        Diagnostic::new(
                            Code::TypeMismatch,
                            format!("`success` must be bool, but its value is {}", v.ty),
                        )
                        .primary(value.span, format!("this is {}", v.ty))
                        .help("compare it, e.g. `success d < threshold`"),
                    );
                    None
                });
                if let Some(v) = v {
                    self.program.success = Some(v.node);
                    self.map.success = Some(value.span);
                }
                self.success = Some((decl.keyword_span, v));
                self.success_expr = Some(value);
            }
        }
    }

    /// Computes the default of the param just pushed from the params before it.
    fn finish_param(&mut self) {
        let i = self.program.params.len() - 1;
        let value = self.program.params[i].value;
        let defaults: Vec<Value> = self.program.params[..i].iter().map(|p| p.default).collect();
        if let Some(v) = rewardc_interp::eval_constant(&self.nodes, &defaults, value) {
            self.program.params[i].default = v;
        }
    }

    fn input(
        &mut self,
        name: &ast::Ident,
        ty: &ast::Ident,
        range: Option<&(ast::Expr, ast::Expr)>,
        source: Option<&ast::SourceRef>,
    ) {
        let t = match ty.name.as_str() {
            "scalar" => Some(Type::Scalar),
            "bool" => Some(Type::Bool),
            "vec3" => Some(Type::Vec3),
            other => {
                let mut d = Diagnostic::new(Code::TypeMismatch, format!("unknown type `{other}`"))
                    .primary(ty.span, "not a type")
                    .note("the types are `scalar`, `bool` and `vec3`");
                if let Some(s) = suggest(other, ["scalar", "bool", "vec3"]) {
                    d = d.help(format!("did you mean `{s}`?"));
                }
                self.error(d);
                None
            }
        };
        let source = match (source, t) {
            (Some(src), Some(t)) => match sources::resolve(src, t, &name.name) {
                Ok(s) => Some(s),
                Err(d) => {
                    self.error(d);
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
            if let (Some(t), Some(a), Some(b)) = (t, a, b) {
                let span = lo.span.to(hi.span);
                if t == Type::Bool {
                    self.error(
                        Diagnostic::new(
                            Code::InvalidRange,
                            format!("bool input `{}` cannot have a range", name.name),
                        )
                        .primary(span, "range of a bool")
                        .help("remove the `in LO .. HI` clause"),
                    );
                } else if a.ty != t || b.ty != t {
                    let (bad, bad_span) = if a.ty != t {
                        (a.ty, lo.span)
                    } else {
                        (b.ty, hi.span)
                    };
                    self.error(
                        Diagnostic::new(
                            Code::InvalidRange,
                            format!("the range of {t} input `{}` must have {t} bounds, but one is {bad}", name.name),
                        )
                        .primary(bad_span, format!("this is {bad}"))
                        .help(if t == Type::Vec3 { "write `vec3(x0, y0, z0) .. vec3(x1, y1, z1)`" } else { "write `LO .. HI` with numbers" }),
                    );
                } else {
                    bounds = Some((a, b, span));
                }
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
        self.declare_with(name, Kind::Input, value, None, Some(index));
    }

    fn unknown_name(&mut self, name: &ast::Ident) {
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
                self.error(d);
                return;
            }
        }
        let candidates: Vec<&str> = self.scope.keys().map(String::as_str).collect();
        if let Some(s) = suggest(&name.name, candidates.iter().copied()) {
            d = d.help(format!("did you mean `{s}`?"));
        }
        self.error(d);
    }

    fn push_term(&mut self, name: &ast::Ident, v: Typed, potential: Option<NodeId>) {
        if self.program.terms.iter().all(|t| t.name != name.name) {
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
    fn shaping(&mut self, name: &ast::Ident, value: &'f ast::Expr) -> Option<Typed> {
        let gamma = match self.scope.get("gamma") {
            Some(Binding {
                kind: Kind::Param,
                value: Some(g),
                ..
            }) if g.ty == Type::Scalar => Some(*g),
            Some(Binding {
                kind: Kind::Param,
                value: None,
                ..
            }) => return None,
            Some(Binding {
                kind: Kind::Param,
                value: Some(g),
                span,
                ..
            }) => {
                let (ty, span) = (g.ty, *span);
                self.error(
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
                );
                return None;
            }
            _ => {
                self.error(
                    Diagnostic::new(Code::ShapingWithoutDiscount, format!("shaping term `{}` needs a scalar param `gamma`", name.name))
                        .primary(name.span, "shaping needs the discount `gamma`")
                        .note("a shaping term contributes `gamma * PHI(next) - PHI(prev)`; it keeps the optimal policy only when `gamma` is the discount the agent is trained with")
                        .help("declare it before this term, e.g. `param gamma = 0.95`"),
                );
                None
            }
        };
        self.potential = Some(Potential {
            term: name.name.clone(),
            ..Potential::default()
        });
        let next = self.expr(value, Context::Transition);
        let next = next.and_then(|v| {
            if v.ty == Type::Scalar {
                return Some(v);
            }
            self.error(
                Diagnostic::new(
                    Code::TypeMismatch,
                    format!(
                        "the potential of shaping term `{}` must be scalar, but it is {}",
                        name.name, v.ty
                    ),
                )
                .primary(value.span, format!("this is {}", v.ty))
                .help("reduce it to a scalar, e.g. `-sum(w * abs(achieved - goal))`"),
            );
            None
        });
        let result = match (gamma, next) {
            (Some(gamma), Some(next)) => {
                self.potential.as_mut().unwrap().prev = true;
                let prev = self.expr(value, Context::Transition);
                prev.map(|prev| {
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
                    v
                })
            }
            _ => None,
        };
        self.potential = None;
        result
    }

    /// A name inside a potential: inputs must be state, and over the previous
    /// state every input (but the goal, which is the same for both states)
    /// reads its previous-state copy, and lets and terms are re-lowered.
    fn potential_name(
        &mut self,
        name: &ast::Ident,
        b: &Binding<'f>,
        ctx: Context<'_>,
    ) -> Option<Typed> {
        let p = self.potential.as_ref().expect("inside a potential");
        let prev = p.prev;
        match b.kind {
            Kind::Param => b.value,
            Kind::Input => {
                let index = b.input?;
                let value = b.value?;
                let source = self.program.inputs[index].source.clone();
                if let Some(src @ (ir::Source::Action { .. } | ir::Source::Info { .. })) = &source {
                    if !prev {
                        let term = p.term.clone();
                        self.error(
                            Diagnostic::new(Code::PotentialNotState, format!("the potential of shaping term `{term}` reads `{}`, which is not part of the state", name.name))
                                .primary(name.span, format!("`{}` comes from `{src}`", name.name))
                                .secondary(b.span, "declared here")
                                .note("a potential is a function of the state; one that reads actions or step info is not potential-based")
                                .help("use a plain `term` for it, or a potential over observations and goals"),
                        );
                    }
                    return None;
                }
                if !prev || source == Some(ir::Source::DesiredGoal) {
                    return Some(value);
                }
                if let Some(t) = self.prev_inputs.get(&index) {
                    return Some(*t);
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
                Some(t)
            }
            Kind::Let | Kind::Term if !prev => b.value,
            Kind::Let | Kind::Term => self.prev_of_expr(&name.name, b.expr, ctx),
        }
    }

    /// Lowers a let, term or success over the previous state (memoized).
    fn prev_of_expr(
        &mut self,
        key: &str,
        expr: Option<&'f ast::Expr>,
        ctx: Context<'_>,
    ) -> Option<Typed> {
        if let Some(v) = self.potential.as_ref().and_then(|p| p.memo.get(key)) {
            return *v;
        }
        // A shaping term referenced from another potential has no plain expression.
        let v = self.expr(expr?, ctx);
        self.potential
            .as_mut()
            .expect("inside a potential")
            .memo
            .insert(key.to_string(), v);
        v
    }

    fn expr(&mut self, e: &ast::Expr, ctx: Context<'_>) -> Option<Typed> {
        use ast::ExprKind as K;
        match &e.kind {
            K::Number { value, text } => {
                if !value.is_finite() {
                    self.error(
                        Diagnostic::new(
                            Code::InvalidNumber,
                            format!("number `{text}` does not fit in an f64"),
                        )
                        .primary(e.span, "too large")
                        .help("the largest finite value is about 1.8e308"),
                    );
                    return None;
                }
                Some(self.emit(
                    Type::Scalar,
                    Op::Const {
                        value: Value::Scalar(*value),
                    },
                    e.span,
                ))
            }
            K::Bool(b) => Some(self.emit(
                Type::Bool,
                Op::Const {
                    value: Value::Bool(*b),
                },
                e.span,
            )),
            K::Name(name) => {
                let Some(b) = self.scope.get(&name.name).cloned() else {
                    self.unknown_name(name);
                    return None;
                };
                if self.potential.is_some() {
                    return self.potential_name(name, &b, ctx);
                }
                if let Context::Constant { what } = ctx {
                    if b.kind != Kind::Param {
                        self.error(
                            Diagnostic::new(Code::NonConstantParam, format!("{what} must be constant, but it uses {} `{}`", b.kind.word(), name.name))
                                .primary(name.span, format!("{} `{}` is not a constant", b.kind.word(), name.name))
                                .secondary(b.span, format!("`{}` declared here", name.name))
                                .help("params and ranges may use only literals and earlier params; compute values from inputs with `let`"),
                        );
                        return None;
                    }
                }
                b.value
            }
            K::Success => {
                if let Context::Constant { what } = ctx {
                    self.error(
                        Diagnostic::new(
                            Code::NonConstantParam,
                            format!("{what} must be constant, but it uses `success`"),
                        )
                        .primary(e.span, "`success` is not a constant")
                        .help("params and ranges may use only literals and earlier params"),
                    );
                    return None;
                }
                if self.potential.as_ref().is_some_and(|p| p.prev) {
                    return self.prev_of_expr("success", self.success_expr, ctx);
                }
                match self.success {
                    Some((_, v)) => v,
                    None => {
                        let mut d = Diagnostic::new(Code::UnknownName, "unknown name `success`")
                            .primary(e.span, "`success` is not declared before this use");
                        d = d.help("declare the success predicate first, e.g. `success dist(achieved, goal) < 0.05`");
                        self.error(d);
                        None
                    }
                }
            }
            K::Unary { op, arg } => {
                let a = self.expr(arg, ctx)?;
                match (op, a.ty) {
                    (ast::UnaryOp::Neg, Type::Scalar | Type::Vec3) => Some(self.emit(
                        a.ty,
                        Op::Unary {
                            op: UnaryOp::Neg,
                            arg: a.node,
                        },
                        e.span,
                    )),
                    (ast::UnaryOp::Not, Type::Bool) => Some(self.emit(
                        Type::Bool,
                        Op::Unary {
                            op: UnaryOp::Not,
                            arg: a.node,
                        },
                        e.span,
                    )),
                    (ast::UnaryOp::Neg, t) => {
                        self.error(
                            Diagnostic::new(
                                Code::TypeMismatch,
                                format!("unary `-` takes a scalar or vec3, but its operand is {t}"),
                            )
                            .primary(arg.span, format!("this is {t}"))
                            .help("use `not` to negate a bool"),
                        );
                        None
                    }
                    (ast::UnaryOp::Not, t) => {
                        self.error(
                            Diagnostic::new(
                                Code::TypeMismatch,
                                format!("`not` takes a bool, but its operand is {t}"),
                            )
                            .primary(arg.span, format!("this is {t}"))
                            .help("compare it first, e.g. `not (x > 0)`"),
                        );
                        None
                    }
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
                        return Some(c);
                    }
                    self.error(
                        Diagnostic::new(
                            Code::TypeMismatch,
                            format!("the condition of `if` must be bool, but it is {}", c.ty),
                        )
                        .primary(cond.span, format!("this is {}", c.ty))
                        .help("compare it, e.g. `if x > 0 then ...`"),
                    );
                    None
                });
                let (c, t, o) = (c?, t?, o?);
                if t.ty != o.ty {
                    self.error(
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
                    );
                    return None;
                }
                Some(self.emit(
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
                if a.ty != Type::Vec3 {
                    let c = ["x", "y", "z"][*axis as usize];
                    self.error(
                        Diagnostic::new(
                            Code::TypeMismatch,
                            format!("`.{c}` takes a vec3, but its operand is {}", a.ty),
                        )
                        .primary(arg.span, format!("this is {}", a.ty))
                        .secondary(*axis_span, "component access"),
                    );
                    return None;
                }
                Some(self.emit(
                    Type::Scalar,
                    Op::Component {
                        arg: a.node,
                        axis: *axis,
                    },
                    e.span,
                ))
            }
            K::Call { func, args } => self.call(e, func, args, ctx),
        }
    }

    fn binary(
        &mut self,
        op: ast::BinaryOp,
        op_span: Span,
        span: Span,
        a: (Typed, Span),
        b: (Typed, Span),
    ) -> Option<Typed> {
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
                    (Type::Scalar, Type::Scalar) => Type::Scalar,
                    (Type::Vec3, Type::Vec3)
                    | (Type::Vec3, Type::Scalar)
                    | (Type::Scalar, Type::Vec3) => Type::Vec3,
                    _ => {
                        let d = mismatch("scalar or vec3", "arithmetic takes numbers; turn a bool into one with `if COND then 1 else 0`");
                        self.error(d);
                        return None;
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
                    self.error(d);
                    return None;
                }
                (BinaryOp::Pow, Type::Scalar)
            }
            A::Lt | A::Le | A::Gt | A::Ge | A::Eq | A::Ne => {
                if (a.ty, b.ty) != (Type::Scalar, Type::Scalar) {
                    let d = mismatch(
                        "scalar",
                        "compare scalars, e.g. `norm(v) < 0.05` or `v.x > 0`",
                    );
                    self.error(d);
                    return None;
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
                    self.error(d);
                    return None;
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
        Some(self.emit(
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
    ) -> Option<Typed> {
        let Some((builtin, arity, shape)) = builtins::lookup(&func.name) else {
            let mut d = Diagnostic::new(
                Code::UnknownFunction,
                format!("unknown function `{}`", func.name),
            )
            .primary(func.span, "not a built-in function");
            let names = builtins::BUILTINS.iter().map(|b| b.0);
            if let Some(s) = suggest(&func.name, names) {
                d = d.help(format!("did you mean `{s}`?"));
            } else if self.scope.contains_key(&func.name) {
                d = d.help(format!("`{}` is a value, not a function", func.name));
            } else {
                d = d.note("the built-in functions are abs, sqrt, exp, log, tanh, step, min, max, clamp, norm, norm1, dist, dist1, dot, sum and vec3");
            }
            self.error(d);
            for a in args {
                self.expr(a, ctx);
            }
            return None;
        };
        let values: Vec<Option<Typed>> = args.iter().map(|a| self.expr(a, ctx)).collect();
        if args.len() != arity {
            let s = if arity == 1 { "" } else { "s" };
            self.error(
                Diagnostic::new(
                    Code::ArgumentCount,
                    format!(
                        "`{}` takes {arity} argument{s}, but {} {} given",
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
                .help(format!("call it as `{}`", builtins::signature(builtin))),
            );
            return None;
        }
        let values: Vec<Typed> = values.into_iter().collect::<Option<_>>()?;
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
                .help(format!("call it as `{}`", builtins::signature(builtin))),
            );
        };
        match shape {
            Shape::Componentwise => {
                if let Some(i) = values.iter().position(|v| v.ty == Type::Bool) {
                    bad(self, i, "scalar or vec3 arguments");
                    return None;
                }
            }
            Shape::Reduce => {
                if let Some(i) = values.iter().position(|v| v.ty != Type::Vec3) {
                    bad(self, i, "vec3 arguments");
                    return None;
                }
            }
            Shape::Construct => {
                if let Some(i) = values.iter().position(|v| v.ty != Type::Scalar) {
                    bad(self, i, "scalar arguments");
                    return None;
                }
            }
        }
        let wide = if values.iter().any(|v| v.ty == Type::Vec3) {
            Type::Vec3
        } else {
            Type::Scalar
        };
        let v = |i: usize| values[i].node;
        let span = e.span;
        let unary = |me: &mut Self, op: UnaryOp, ty: Type, arg: NodeId| {
            me.emit(ty, Op::Unary { op, arg }, span)
        };
        let bin = |me: &mut Self, op: BinaryOp, ty: Type, lhs: NodeId, rhs: NodeId| {
            me.emit(ty, Op::Binary { op, lhs, rhs }, span)
        };
        Some(match builtin {
            Builtin::Abs => unary(self, UnaryOp::Abs, wide, v(0)),
            Builtin::Sqrt => unary(self, UnaryOp::Sqrt, wide, v(0)),
            Builtin::Exp => unary(self, UnaryOp::Exp, wide, v(0)),
            Builtin::Log => unary(self, UnaryOp::Log, wide, v(0)),
            Builtin::Tanh => unary(self, UnaryOp::Tanh, wide, v(0)),
            Builtin::Step => unary(self, UnaryOp::Step, wide, v(0)),
            Builtin::Min => bin(self, BinaryOp::Min, wide, v(0), v(1)),
            Builtin::Max => bin(self, BinaryOp::Max, wide, v(0), v(1)),
            Builtin::Clamp => {
                let lower = bin(
                    self,
                    BinaryOp::Max,
                    if values[0].ty == Type::Vec3 || values[1].ty == Type::Vec3 {
                        Type::Vec3
                    } else {
                        Type::Scalar
                    },
                    v(0),
                    v(1),
                );
                bin(self, BinaryOp::Min, wide, lower.node, v(2))
            }
            Builtin::Norm => unary(self, UnaryOp::Norm, Type::Scalar, v(0)),
            Builtin::Norm1 => unary(self, UnaryOp::Norm1, Type::Scalar, v(0)),
            Builtin::Sum => unary(self, UnaryOp::Sum, Type::Scalar, v(0)),
            Builtin::Dist | Builtin::Dist1 => {
                let diff = bin(self, BinaryOp::Sub, Type::Vec3, v(0), v(1));
                let op = if builtin == Builtin::Dist {
                    UnaryOp::Norm
                } else {
                    UnaryOp::Norm1
                };
                unary(self, op, Type::Scalar, diff.node)
            }
            Builtin::Dot => bin(self, BinaryOp::Dot, Type::Scalar, v(0), v(1)),
            Builtin::Vec3 => self.emit(
                Type::Vec3,
                Op::MakeVec3 {
                    x: v(0),
                    y: v(1),
                    z: v(2),
                },
                span,
            ),
        })
    }
}

fn zero(t: Type) -> Value {
    match t {
        Type::Scalar => Value::Scalar(0.0),
        Type::Bool => Value::Bool(false),
        Type::Vec3 => Value::Vec3([0.0; 3]),
    }
}
