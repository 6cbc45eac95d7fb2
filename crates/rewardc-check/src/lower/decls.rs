//! Declarations: each one lowered in file order into its part of the
//! program (inputs, params, lets, terms, `success`), declared in the scope
//! for the ones after it, with what it gives them ([`Facts`]). Input ranges
//! are collected here and evaluated once every param is known.

use super::{internal_error, predeclared, Binding, Context, Facts, Kind, Lowered, Lowerer, Typed};
use crate::{sources, Known, Slot};
use rewardc_diagnostics::{suggest, Code, Diagnostic, ErrorGuaranteed, Sink, Span};
use rewardc_ir::{self as ir, NodeId, Op, Program, Type, Value};
use rewardc_syntax::{ast, KEYWORDS};

/// For a [`Partial`]: sets each input's range from its bound nodes where
/// they evaluate (with the params at their defaults) to a range that is not
/// empty and has no NaN bound. An input whose range has an error, or whose
/// bounds read a param with one, stays unbounded, which the interval
/// analysis reads soundly as "any value of its type".
pub(super) fn bound_inputs(program: &mut Program, ranges: &[(usize, Typed, Typed, Span)]) {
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

fn reserved(name: &ast::Ident) -> Diagnostic {
    Diagnostic::new(
        Code::ReservedName,
        format!("`{}` is a keyword and cannot be used as a name", name.name),
    )
    .primary(name.span, "reserved keyword")
    .help(format!("choose another name, e.g. `{}_`", name.name))
}

/// Computes the declared ranges from their (constant) bound nodes.
pub(super) fn evaluate_ranges(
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
    /// Declares `name`, reporting keywords and redefinitions.
    pub(super) fn declare(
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
    pub(super) fn decl(&mut self, decl: &'f ast::Decl) -> (Result<(), ErrorGuaranteed>, Facts) {
        let known = |ty: Type, slot: Slot| Known { ty, slot };
        match &decl.kind {
            ast::DeclKind::Input {
                name,
                ty,
                range,
                source,
                init,
            } => self.input(name, ty, range.as_ref(), source.as_ref(), init.as_ref()),
            ast::DeclKind::State {
                name,
                ty,
                init,
                next,
            } => self.state(name, ty, init, next),
            ast::DeclKind::Machine { name, items, .. } => self.machine(name, items),
            ast::DeclKind::Param { name, value } => {
                let what = format!("param `{}`", name.name);
                let v = self.expr(
                    value,
                    Context::Constant {
                        what: &what,
                        code: Code::NonConstantParam,
                    },
                );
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

    /// The type an input or a state declares.
    pub(super) fn declared_type(&mut self, ty: &ast::Ident) -> Result<Type, ErrorGuaranteed> {
        match parse_type(&ty.name) {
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
        }
    }

    fn input(
        &mut self,
        name: &ast::Ident,
        ty: &ast::Ident,
        range: Option<&(ast::Expr, ast::Expr)>,
        source: Option<&ast::SourceRef>,
        init: Option<&'f ast::Expr>,
    ) -> (Result<(), ErrorGuaranteed>, Facts) {
        // Errors that leave the input usable (a bad source or range).
        let mut status = Ok(());
        let t = self.declared_type(ty);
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
            let constant = Context::Constant {
                what: &what,
                code: Code::NonConstantParam,
            };
            let a = self.expr(lo, constant);
            let b = self.expr(hi, constant);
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
        let init = match (init, t) {
            (Some(e), Ok(t)) => match self.input_init(name, t, source.as_ref(), e) {
                Ok(node) => Some(node),
                Err(e) => {
                    status = Err(e);
                    None
                }
            },
            _ => None,
        };
        let value = t.map(|t| {
            self.program.inputs.push(ir::Input {
                name: name.name.clone(),
                ty: t,
                range: None,
                source,
                prev_of: None,
                init,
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

    pub(super) fn push_term(&mut self, name: &ast::Ident, v: Typed, potential: Option<NodeId>) {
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
