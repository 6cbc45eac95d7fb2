//! What persists across the steps of an episode.
//!
//! - `state NAME: TYPE init EXPR next EXPR`: the state's value before the
//!   step is an input the host supplies (source [`ir::Source::State`]),
//!   `init` a constant, `next` the value the kernel returns.
//! - `machine NAME { ... }`: a scalar state holding the stage's index
//!   (0 for the first stage), whose `next` is nested selects over the
//!   edges in file order, and a term `NAME` paying the stage's reward and
//!   the taken edge's; [`ir::Machine`] keeps the structure.
//! - `next.NAME` (and `next.MACHINE.STAGE`) reads a value after the step,
//!   `MACHINE.STAGE` whether the machine is in a stage before it.
//!
//! One rule for reads: a name is its value before the step's update,
//! `next.` its value after. In file order a state's update can only read
//! `next.` of the states declared before it, so the one cycle possible is
//! an update reading its own new value, which is an error.

use super::{Context, Facts, Kind, Lowered, Lowerer, Memory, Typed};
use crate::{Known, Slot};
use rewardc_diagnostics::{suggest, Code, Diagnostic, ErrorGuaranteed, Span};
use rewardc_ir::{self as ir, BinaryOp, NodeId, Op, Type, Value};
use rewardc_syntax::ast;

/// A machine's edge once its parts have lowered.
struct Edge {
    from: u32,
    to: u32,
    guard: Typed,
    pays: Option<Typed>,
}

impl<'f> Lowerer<'f> {
    fn constant(&mut self, x: f64, span: Span) -> Typed {
        self.emit(
            Type::Scalar,
            Op::Const {
                value: Value::Scalar(x),
            },
            span,
        )
    }

    fn binary_node(&mut self, ty: Type, op: BinaryOp, lhs: Typed, rhs: Typed, span: Span) -> Typed {
        self.emit(
            ty,
            Op::Binary {
                op,
                lhs: lhs.node,
                rhs: rhs.node,
            },
            span,
        )
    }

    fn select_node(&mut self, cond: Typed, then: Typed, otherwise: Typed, span: Span) -> Typed {
        self.emit(
            then.ty,
            Op::Select {
                cond: cond.node,
                then: then.node,
                otherwise: otherwise.node,
            },
            span,
        )
    }

    /// `stage == k`, for a stage index.
    fn in_stage(&mut self, stage: Typed, k: usize, span: Span) -> Typed {
        let k = self.constant(k as f64, span);
        self.binary_node(Type::Bool, BinaryOp::Eq, stage, k, span)
    }

    /// An `init` (of a state or a `prev.action` input): constant, of type `ty`.
    fn init_value(&mut self, what: &str, ty: Type, init: &'f ast::Expr) -> Lowered {
        let v = self.expr(
            init,
            Context::Constant {
                what,
                code: Code::NonConstantInit,
            },
        )?;
        if v.ty == ty {
            return Ok(v);
        }
        Err(self.error(
            Diagnostic::new(
                Code::StateTypeMismatch,
                format!("{what} must be {ty}, but it is {}", v.ty),
            )
            .primary(init.span, format!("this is {}", v.ty))
            .help(example_help(ty)),
        ))
    }

    /// The `init` of input `name` of type `ty`: allowed on `prev.action` only.
    pub(super) fn input_init(
        &mut self,
        name: &ast::Ident,
        ty: Type,
        source: Option<&ir::Source>,
        init: &'f ast::Expr,
    ) -> Result<NodeId, ErrorGuaranteed> {
        if !matches!(source, Some(ir::Source::Action { prev: true, .. })) {
            let from = match source {
                Some(s) => format!("reads `{s}`"),
                None => "has no `from` clause".to_string(),
            };
            return Err(self.error(
                Diagnostic::new(
                    Code::InitWithoutPrevAction,
                    format!("input `{}` has an `init`, but it {from}", name.name),
                )
                .primary(init.span, "an initial value for an input the host reads at every step")
                .note("only an input from `prev.action[A:B]` has a value to start from: the action before an episode's first step")
                .help("remove the `init`, or declare a `state` for a value kept across steps"),
            ));
        }
        let what = format!("the init of input `{}`", name.name);
        Ok(self.init_value(&what, ty, init)?.node)
    }

    /// The input that holds the old value of state (or machine) `name`.
    fn state_input(&mut self, name: &ast::Ident, ty: Type) -> (u32, Typed) {
        let index = self.program.inputs.len();
        self.program.inputs.push(ir::Input {
            name: name.name.clone(),
            ty,
            range: None,
            source: Some(ir::Source::State),
            prev_of: None,
            init: None,
        });
        self.map.inputs.push(name.span);
        let node = self.emit(
            ty,
            Op::Input {
                index: index as u32,
            },
            name.span,
        );
        (index as u32, node)
    }

    /// `state NAME: TYPE init EXPR next EXPR`.
    pub(super) fn state(
        &mut self,
        name: &ast::Ident,
        ty: &ast::Ident,
        init: &'f ast::Expr,
        next: &'f ast::Expr,
    ) -> (Result<(), ErrorGuaranteed>, Facts) {
        let t = self.declared_type(ty);
        let what = format!("the init of state `{}`", name.name);
        let init_v = match t {
            Ok(t) => self.init_value(&what, t, init),
            Err(e) => Err(e),
        };
        let memory = self.memory.len();
        self.memory.push(Memory {
            next: None,
            stages: Vec::new(),
        });
        let old = t.map(|t| self.state_input(name, t));
        let declared = self.declare(name, Kind::State { memory }, old.map(|(_, v)| v));
        let next_v = self.expr(next, Context::Transition);
        let next_v = match (next_v, t) {
            (Ok(v), Ok(t)) if v.ty != t => Err(self.error(
                Diagnostic::new(
                    Code::StateTypeMismatch,
                    format!(
                        "the next value of state `{}` must be {t}, but it is {}",
                        name.name, v.ty
                    ),
                )
                .primary(next.span, format!("this is {}", v.ty))
                .secondary(ty.span, format!("`{}` is declared {t} here", name.name))
                .help(example_help(t)),
            )),
            (v, _) => v,
        };
        self.memory[memory].next = Some(next_v);
        let index = self.program.states.len();
        let facts = match (old, init_v, next_v) {
            (Ok((slot, old)), Ok(init_v), Ok(next_v)) => {
                if declared.is_ok() {
                    self.program.states.push(ir::State {
                        name: name.name.clone(),
                        ty: old.ty,
                        init: init_v.node,
                        next: next_v.node,
                        slot,
                    });
                }
                Ok(Known {
                    ty: old.ty,
                    slot: Slot::State(index),
                })
            }
            (Err(e), ..) | (_, Err(e), _) | (.., Err(e)) => Err(e),
        };
        (facts.and(declared), facts)
    }

    /// `machine NAME { stage ... edge ... }`.
    pub(super) fn machine(
        &mut self,
        name: &ast::Ident,
        items: &'f [ast::MachineItem],
    ) -> (Result<(), ErrorGuaranteed>, Facts) {
        let mut status: Result<(), ErrorGuaranteed> = Ok(());
        let mut stages: Vec<(&'f ast::Ident, Option<&'f ast::Expr>)> = Vec::new();
        for item in items {
            if let ast::MachineItem::Stage { name: s, pays, .. } = item {
                if let Some((first, _)) = stages.iter().find(|(o, _)| o.name == s.name) {
                    let d = Diagnostic::new(
                        Code::DuplicateStage,
                        format!("machine `{}` declares stage `{}` twice", name.name, s.name),
                    )
                    .primary(s.span, "declared again here")
                    .secondary(first.span, "first declared here")
                    .help("rename one of them");
                    status = Err(self.error(d));
                    continue;
                }
                stages.push((s, pays.as_ref()));
            }
        }
        if stages.is_empty() {
            status = Err(self.error(
                Diagnostic::new(
                    Code::EmptyMachine,
                    format!("machine `{}` declares no stage", name.name),
                )
                .primary(name.span, "a machine without stages")
                .note("a machine is in one of its stages at every step, starting in the first")
                .help("declare its stages, e.g. `stage reach` and `stage done`, and the edges between them"),
            ));
        }
        let memory = self.memory.len();
        self.memory.push(Memory {
            next: None,
            stages: stages.iter().map(|(s, _)| s.name.clone()).collect(),
        });
        let (slot, stage) = self.state_input(name, Type::Scalar);
        let declared = self.declare(name, Kind::Machine { memory }, Ok(stage));
        // Each stage's reward, then each edge, as written.
        let mut stage_pays: Vec<Option<Typed>> = Vec::new();
        for (s, pays) in &stages {
            let what = format!("the reward of stage `{}`", s.name);
            match pays.map(|p| self.scalar_pays(&what, p)).transpose() {
                Ok(p) => stage_pays.push(p),
                Err(e) => status = Err(e),
            }
        }
        let mut edges: Vec<Edge> = Vec::new();
        let mut seen: Vec<(&str, &str, Span)> = Vec::new();
        for item in items {
            let ast::MachineItem::Edge {
                from,
                to,
                guard,
                pays,
            } = item
            else {
                continue;
            };
            let shown = format!("{} -> {}", from.name, to.name);
            if let Some(&(.., first)) = seen
                .iter()
                .find(|(f, t, _)| *f == from.name && *t == to.name)
            {
                status = Err(self.error(
                    Diagnostic::new(
                        Code::DuplicateStage,
                        format!("machine `{}` declares edge `{shown}` twice", name.name),
                    )
                    .primary(from.span.to(to.span), "declared again here")
                    .secondary(first, "first declared here")
                    .help("join the two guards with `or` in one edge"),
                ));
            }
            seen.push((&from.name, &to.name, from.span.to(to.span)));
            let ends = [from, to].map(|s| self.stage_index(name, memory, s));
            let g = self.expr(guard, Context::Transition).and_then(|g| {
                if g.ty == Type::Bool {
                    return Ok(g);
                }
                Err(self.error(
                    Diagnostic::new(
                        Code::GuardNotBool,
                        format!(
                            "the guard of edge `{shown}` must be bool, but it is {}",
                            g.ty
                        ),
                    )
                    .primary(guard.span, format!("this is {}", g.ty))
                    .help("compare it, e.g. `when dist(grip, object) < 0.02`"),
                ))
            });
            let what = format!("the reward of edge `{shown}`");
            let p = pays
                .as_ref()
                .map(|p| self.scalar_pays(&what, p))
                .transpose();
            match (ends, g, p) {
                ([Ok(from), Ok(to)], Ok(guard), Ok(pays)) => edges.push(Edge {
                    from: from as u32,
                    to: to as u32,
                    guard,
                    pays,
                }),
                ([Err(e), _] | [_, Err(e)], ..) | (_, Err(e), _) | (.., Err(e)) => status = Err(e),
            }
        }
        let lowered = status.map(|()| self.machine_nodes(name, stage, &stage_pays, &edges));
        self.memory[memory].next = Some(lowered.map(|(next, _)| next));
        let term_index = self.program.terms.len();
        let state_index = self.program.states.len();
        let facts = lowered.map(|(next, term)| {
            if declared.is_ok() {
                let init = self.constant(0.0, name.span);
                self.program.states.push(ir::State {
                    name: name.name.clone(),
                    ty: Type::Scalar,
                    init: init.node,
                    next: next.node,
                    slot,
                });
                // Declared already (as the machine), so pushed here, not by `push_term`.
                self.program.terms.push(ir::Term {
                    name: name.name.clone(),
                    value: term.node,
                    potential: None,
                });
                self.map.terms.push(name.span);
                self.program.machines.push(ir::Machine {
                    name: name.name.clone(),
                    state: state_index as u32,
                    term: term_index as u32,
                    stages: stages
                        .iter()
                        .zip(&stage_pays)
                        .map(|((s, _), p)| ir::Stage {
                            name: s.name.clone(),
                            pays: p.map(|p| p.node),
                        })
                        .collect(),
                    edges: edges
                        .iter()
                        .map(|e| ir::Edge {
                            from: e.from,
                            to: e.to,
                            guard: e.guard.node,
                            pays: e.pays.map(|p| p.node),
                        })
                        .collect(),
                });
            }
            Known {
                ty: Type::Scalar,
                slot: Slot::Machine(state_index),
            }
        });
        (facts.and(declared), facts)
    }

    /// The next stage (the first edge in file order whose source is the
    /// stage and whose guard holds, else the same stage) and the machine's
    /// reward (the stage's, plus the taken edge's).
    fn machine_nodes(
        &mut self,
        name: &ast::Ident,
        stage: Typed,
        stage_pays: &[Option<Typed>],
        edges: &[Edge],
    ) -> (Typed, Typed) {
        let span = name.span;
        let taken: Vec<Typed> = edges
            .iter()
            .map(|e| {
                let here = self.in_stage(stage, e.from as usize, span);
                self.binary_node(Type::Bool, BinaryOp::And, here, e.guard, span)
            })
            .collect();
        let mut next = stage;
        let mut edge_pay = None;
        for (e, &t) in edges.iter().zip(&taken).rev() {
            let to = self.constant(f64::from(e.to), span);
            next = self.select_node(t, to, next, span);
            if edge_pay.is_some() || e.pays.is_some() {
                let pays = match e.pays {
                    Some(p) => p,
                    None => self.constant(0.0, span),
                };
                let rest = match edge_pay {
                    Some(r) => r,
                    None => self.constant(0.0, span),
                };
                edge_pay = Some(self.select_node(t, pays, rest, span));
            }
        }
        let mut stage_pay = None;
        for (k, p) in stage_pays.iter().enumerate().rev() {
            let Some(p) = *p else {
                continue;
            };
            let here = self.in_stage(stage, k, span);
            let rest = match stage_pay {
                Some(r) => r,
                None => self.constant(0.0, span),
            };
            stage_pay = Some(self.select_node(here, p, rest, span));
        }
        let term = match (stage_pay, edge_pay) {
            (Some(a), Some(b)) => self.binary_node(Type::Scalar, BinaryOp::Add, a, b, span),
            (Some(a), None) | (None, Some(a)) => a,
            (None, None) => self.constant(0.0, span),
        };
        (next, term)
    }

    /// A `pays` expression: scalar.
    fn scalar_pays(&mut self, what: &str, pays: &'f ast::Expr) -> Lowered {
        let v = self.expr(pays, Context::Transition)?;
        if v.ty == Type::Scalar {
            return Ok(v);
        }
        Err(self.error(
            Diagnostic::new(
                Code::TypeMismatch,
                format!("{what} must be scalar, but it is {}", v.ty),
            )
            .primary(pays.span, format!("this is {}", v.ty))
            .help(example_help(Type::Scalar)),
        ))
    }

    /// The index of stage `stage` of machine `machine`.
    fn stage_index(
        &mut self,
        machine: &ast::Ident,
        memory: usize,
        stage: &ast::Ident,
    ) -> Result<usize, ErrorGuaranteed> {
        let stages = &self.memory[memory].stages;
        if let Some(k) = stages.iter().position(|s| *s == stage.name) {
            return Ok(k);
        }
        let mut d = Diagnostic::new(
            Code::UnknownStage,
            format!("machine `{}` has no stage `{}`", machine.name, stage.name),
        )
        .primary(stage.span, "not a stage of this machine");
        d = match suggest(&stage.name, stages.iter().map(String::as_str)) {
            Some(s) => d.help(format!("did you mean `{s}`?")),
            None if stages.is_empty() => d,
            None => d.note(format!(
                "its stages are {}",
                stages
                    .iter()
                    .map(|s| format!("`{s}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
        };
        Err(self.error(d))
    }

    /// `base.member`: a machine's stage, or a misspelt component.
    pub(super) fn member(
        &mut self,
        base: &ast::Ident,
        member: &ast::Ident,
        ctx: Context<'_>,
    ) -> Lowered {
        let Some(b) = self.scope.get(&base.name).copied() else {
            return Err(self.unknown_name(base));
        };
        let Kind::Machine { memory } = b.kind else {
            // What the grammar said of `v.w` before machines had stages.
            return Err(self.error(
                Diagnostic::new(
                    Code::SyntaxError,
                    format!("expected `x`, `y` or `z` after `{}.`", base.name),
                )
                .primary(member.span, format!("found `{}`", member.name)),
            ));
        };
        if let Context::Constant { what, code } = ctx {
            return Err(self.not_constant(what, code, base, &b.kind, b.span));
        }
        let stage = b.value?;
        let k = self.stage_index(base, memory, member)?;
        Ok(self.in_stage(stage, k, base.span.to(member.span)))
    }

    /// `next.NAME` or `next.MACHINE.STAGE`.
    pub(super) fn next_value(
        &mut self,
        e: &ast::Expr,
        name: &ast::Ident,
        member: Option<&ast::Ident>,
        ctx: Context<'_>,
    ) -> Lowered {
        let Some(b) = self.scope.get(&name.name).copied() else {
            return Err(self.unknown_name(name));
        };
        if let Context::Constant { what, code } = ctx {
            return Err(self.not_constant(what, code, name, &b.kind, b.span));
        }
        let memory = match b.kind {
            Kind::State { memory } | Kind::Machine { memory } => memory,
            other => {
                return Err(self.error(
                    Diagnostic::new(
                        Code::InvalidStateRead,
                        format!(
                            "`next.{}` reads a state after the step, but `{}` is {} {}",
                            name.name,
                            name.name,
                            article(other.word()),
                            other.word()
                        ),
                    )
                    .primary(e.span, "not a state")
                    .secondary(b.span, format!("`{}` declared here", name.name))
                    .note("only a `state` or a `machine` has a value after the step; every other name is the same within a step")
                    .help(format!("read `{}` itself", name.name)),
                ))
            }
        };
        let machine = matches!(b.kind, Kind::Machine { .. });
        match (machine, member) {
            (false, Some(m)) => {
                return Err(self.error(
                    Diagnostic::new(
                        Code::SyntaxError,
                        format!("expected `x`, `y` or `z` after `next.{}.`", name.name),
                    )
                    .primary(m.span, format!("found `{}`", m.name)),
                ))
            }
            (true, None) => {
                return Err(self.error(
                    Diagnostic::new(
                        Code::InvalidStateRead,
                        format!("`next.{}` is a machine, not a value", name.name),
                    )
                    .primary(e.span, "a machine's stage is read by name")
                    .help(format!(
                        "write `next.{}.STAGE` for whether it is in a stage after the step",
                        name.name
                    )),
                ))
            }
            _ => {}
        }
        let next = match self.memory[memory].next {
            Some(v) => v?,
            None => {
                let what = if machine { "machine" } else { "state" };
                return Err(self.error(
                    Diagnostic::new(
                        Code::StateCycle,
                        format!(
                            "the update of {what} `{}` reads its own value after the update",
                            name.name
                        ),
                    )
                    .primary(e.span, "the value this update computes")
                    .secondary(b.span, format!("`{}` declared here", name.name))
                    .note("an update reads the values before the step (`NAME`) and the updates declared before it (`next.NAME`)")
                    .help(format!("read `{}`, its value before the step", name.name)),
                ));
            }
        };
        match member {
            Some(m) => {
                let k = self.stage_index(name, memory, m)?;
                Ok(self.in_stage(next, k, e.span))
            }
            None => Ok(next),
        }
    }

    /// A machine's name used as a value.
    pub(super) fn machine_as_value(
        &mut self,
        name: &ast::Ident,
        b: &super::Binding<'f>,
    ) -> ErrorGuaranteed {
        let stage = match b.kind {
            Kind::Machine { memory } => self.memory[memory].stages.first().cloned(),
            _ => None,
        };
        let example = stage.unwrap_or_else(|| "STAGE".to_string());
        self.error(
            Diagnostic::new(
                Code::InvalidStateRead,
                format!("machine `{}` is not a value", name.name),
            )
            .primary(name.span, "a machine, used as a value")
            .secondary(b.span, format!("`{}` declared here", name.name))
            .note(format!(
                "its reward is the term `{}`; its stage is read one stage at a time",
                name.name
            ))
            .help(format!(
                "write `{}.{example}` for whether it is in stage `{example}` before the step",
                name.name
            )),
        )
    }

    fn not_constant(
        &mut self,
        what: &str,
        code: Code,
        name: &ast::Ident,
        kind: &Kind<'_>,
        declared: Span,
    ) -> ErrorGuaranteed {
        self.error(
            Diagnostic::new(
                code,
                format!(
                    "{what} must be constant, but it uses {} `{}`",
                    kind.word(),
                    name.name
                ),
            )
            .primary(
                name.span,
                format!("{} `{}` is not a constant", kind.word(), name.name),
            )
            .secondary(declared, format!("`{}` declared here", name.name))
            .help(super::expr::constant_help(code, "")),
        )
    }
}

fn article(word: &str) -> &'static str {
    if word.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    }
}

/// A value of type `ty` to suggest.
fn example_help(ty: Type) -> String {
    match ty {
        Type::Scalar => "write a number, e.g. `0`".to_string(),
        Type::Bool => "write `true` or `false`, or a comparison".to_string(),
        Type::Vec(n) => format!("write a {ty}, e.g. `vec(...)` of {n} numbers"),
    }
}
