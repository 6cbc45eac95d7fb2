//! Calls of built-in functions: the entry is found in the registry
//! ([`crate::builtins`]) by name and argument count, its arguments are typed
//! by its [`Shape`] and it lowers as its [`Lowering`] says. `tolerance` has
//! its own rules: a bare sigmoid name, constant margins, and the domains
//! dm_control rejects at run time reported as errors.

use super::{Context, Lowered, Lowerer, Typed};
use crate::builtins::{self, Lowering, Shape};
use rewardc_diagnostics::{suggest, Code, Diagnostic, ErrorGuaranteed};
use rewardc_ir::{self as ir, ops, BinaryOp, NodeId, Op, Type, UnaryOp, Value};
use rewardc_syntax::ast;

impl<'f> Lowerer<'f> {
    pub(super) fn call(
        &mut self,
        e: &ast::Expr,
        func: &ast::Ident,
        args: &[ast::Expr],
        ctx: Context<'_>,
    ) -> Lowered {
        let (entries, width) = builtins::lookup(&func.name);
        if entries.is_empty() && func.name == "potential" {
            let d = self.misplaced_potential(func);
            return Err(self.error(d));
        }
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
                    code: Code::NonConstantParam,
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
                    code: Code::NonConstantParam,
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
