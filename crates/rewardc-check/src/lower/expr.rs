//! Expressions: literals, names (and the constants declared before the
//! file), `success`, unary and binary operators, `if`, components, indexing
//! and slices. Calls are lowered in [`super::calls`], and names inside a
//! `shaping` potential in [`super::shaping`].

use super::{internal_error, predeclared, Context, Kind, Lowered, Lowerer, Typed};
use rewardc_diagnostics::{suggest, Code, Diagnostic, ErrorGuaranteed, Span};
use rewardc_ir::{BinaryOp, Op, Type, UnaryOp, Value};
use rewardc_syntax::ast;

impl<'f> Lowerer<'f> {
    pub(super) fn expr(&mut self, e: &ast::Expr, ctx: Context<'_>) -> Lowered {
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
                if let Context::Constant { what, code } = ctx {
                    if !matches!(b.kind, Kind::Param) {
                        return Err(self.error(
                            Diagnostic::new(
                                code,
                                format!(
                                    "{what} must be constant, but it uses {} `{}`",
                                    b.kind.word(),
                                    name.name
                                ),
                            )
                            .primary(
                                name.span,
                                format!("{} `{}` is not a constant", b.kind.word(), name.name),
                            )
                            .secondary(b.span, format!("`{}` declared here", name.name))
                            .help(constant_help(
                                code,
                                "; compute values from inputs with `let`",
                            )),
                        ));
                    }
                }
                if let Kind::Machine { .. } = b.kind {
                    return Err(self.machine_as_value(name, &b));
                }
                b.value
            }
            K::Member { base, member } => self.member(base, member, ctx),
            K::Next { name, member } => self.next_value(e, name, member.as_ref(), ctx),
            K::Success => {
                if let Context::Constant { what, code } = ctx {
                    return Err(self.error(
                        Diagnostic::new(
                            code,
                            format!("{what} must be constant, but it uses `success`"),
                        )
                        .primary(e.span, "`success` is not a constant")
                        .help(constant_help(code, "")),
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

    pub(super) fn unknown_name(&mut self, name: &ast::Ident) -> ErrorGuaranteed {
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
}

/// What a constant context may read, for the help of an error `code` there.
pub(super) fn constant_help(code: Code, more: &str) -> String {
    match code {
        Code::NonConstantInit => "an `init` is the value before an episode's first transition: it may use only literals and params".to_string(),
        _ => format!("params and ranges may use only literals and earlier params{more}"),
    }
}
