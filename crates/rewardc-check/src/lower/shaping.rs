//! `shaping` terms: `shaping NAME = PHI` lowers to
//! `gamma * PHI(next) - PHI(prev)`. The potential is checked to read only
//! the state, then lowered twice: over the next state as any expression,
//! and over the previous one, where inputs read their `prev.` copies and
//! the lets, terms and `success` it reads are lowered again (memoized).

use super::{internal_error, Binding, Context, Kind, Lowered, Lowerer, Typed};
use rewardc_diagnostics::{Code, Diagnostic, ErrorGuaranteed, Span};
use rewardc_ir::{self as ir, BinaryOp, Op, Type};
use rewardc_syntax::ast;
use std::collections::{HashMap, HashSet};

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

/// The names and `success`s `e` reads, in source order. The argument of a
/// `potential(...)` call is not read: such a call has its own error.
fn reads<'e>(e: &'e ast::Expr, out: &mut Vec<Read<'e>>) {
    let mut skipped: Vec<Span> = Vec::new();
    e.walk(&mut |e| {
        if let ast::ExprKind::Call { func, args } = &e.kind {
            if func.name == "potential" {
                skipped.extend(args.iter().map(|a| a.span));
            }
        }
    });
    let inside = |s: Span| skipped.iter().any(|k| k.start <= s.start && s.end <= k.end);
    e.walk(&mut |e| match &e.kind {
        ast::ExprKind::Name(name)
        | ast::ExprKind::Member { base: name, .. }
        | ast::ExprKind::Next { name, .. }
            if !inside(e.span) =>
        {
            out.push(Read::Name(name))
        }
        ast::ExprKind::Success => out.push(Read::Success(e.span)),
        _ => {}
    });
}

/// While lowering a `shaping` potential: which state it is evaluated in.
#[derive(Debug, Clone, Default)]
pub(super) struct Potential {
    /// Lowering `PHI(prev)`: inputs read their previous-state copies.
    pub(super) prev: bool,
    /// Lets, terms and success already lowered over the previous state.
    memo: HashMap<String, Lowered>,
}

impl<'f> Lowerer<'f> {
    /// `shaping NAME = PHI` lowers to `gamma * PHI(next) - PHI(prev)`, which is
    /// potential-based by construction (Ng, Harada & Russell 1999) as long as
    /// PHI reads only the state: goals, observations, inputs a host supplies.
    pub(super) fn shaping(&mut self, name: &ast::Ident, value: &'f ast::Expr) -> Lowered {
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
        if let ast::ExprKind::Call { func, args } = &value.kind {
            if func.name == "potential" {
                return self.stage_potential(name, value, func, args, gamma);
            }
        }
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
                    Kind::State { .. } | Kind::Machine { .. } => (
                        Code::PotentialNotState,
                        format!("reads {} `{key}`, which is kept across steps", kind.word()),
                        format!("`{key}` is a {}", kind.word()),
                        "`PHI(prev)` reads every input as it was before the step; a state's value before that is one step older still, which no host keeps".to_string(),
                        format!("use `{key}` in a plain `term`, or a potential over observations and goals"),
                    ),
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
                        Some(src @ (ir::Source::Action { .. } | ir::Source::Info { .. } | ir::Source::Episode { .. })) => (
                            Code::PotentialNotState,
                            format!("reads `{key}`, which is not part of the state"),
                            format!("`{key}` comes from `{src}`"),
                            "a potential is a function of the state; one that reads actions, step info or the episode's time is not potential-based".to_string(),
                            "use a plain `term` for it, or a potential over observations and goals".to_string(),
                        ),
                        Some(src) if src.is_prev() => (
                            Code::InvalidPrevSource,
                            format!("reads `{key}`, which is read before the step"),
                            format!("`{key}` comes from `{src}`"),
                            "`PHI(prev)` is computed from the observation before the step, so on this input it would need the one two steps back, which no host keeps".to_string(),
                            format!("read `{}` in the potential instead (its `PHI(prev)` reads it before the step), or use `{key}` in a plain `term`", src.to_string().trim_start_matches("prev.")),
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
    pub(super) fn potential_name(
        &mut self,
        name: &ast::Ident,
        b: &Binding<'f>,
        ctx: Context<'_>,
    ) -> Lowered {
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
                if let Some(
                    ir::Source::Action { .. }
                    | ir::Source::Info { .. }
                    | ir::Source::Episode { .. }
                    | ir::Source::State,
                ) = &source
                {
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
            Kind::Let { .. }
            | Kind::Term { .. }
            | Kind::Shaping
            | Kind::State { .. }
            | Kind::Machine { .. }
                if !prev =>
            {
                b.value
            }
            Kind::State { .. } | Kind::Machine { .. } => Err(self.error(internal_error(
                name.span,
                "a potential's previous state reads a state",
            ))),
            Kind::Let { expr } | Kind::Term { expr } => self.prev_of_expr(&name.name, expr, ctx),
            Kind::Shaping => Err(self.error(internal_error(
                name.span,
                "a potential's previous state reads a shaping term",
            ))),
        }
    }

    /// Lowers a let, term or success over the previous state (memoized).
    pub(super) fn prev_of_expr(
        &mut self,
        key: &str,
        expr: &'f ast::Expr,
        ctx: Context<'_>,
    ) -> Lowered {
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
}
