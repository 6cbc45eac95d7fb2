//! `shaping NAME = potential(MACHINE)`: potential-based shaping over a
//! reward machine's stages.
//!
//! Each stage's potential is its value under the best path through the
//! machine, by value iteration over the machine as a deterministic
//! decision process (Camacho et al. 2019; Icarte et al. 2022): in stage
//! `u` the agent may stay (unless a guard out of `u` is always true) or
//! take any edge out of `u` whose guard can hold, and
//!
//! ```text
//! V(u) = pays(u) + max( gamma * V(u)                      if it may stay,
//!                       pays(e) + gamma * V(to(e))        for each edge e out of u )
//! ```
//!
//! with `gamma` the default of `param gamma`, a `pays` that reads inputs
//! counted as 0, and a guard that folds to a constant taken as it folds.
//! `PHI = V` (Ng, Harada & Russell's ideal potential: on the best path the
//! shaped reward `r + gamma * V(u') - V(u)` is 0, elsewhere negative).
//! Any potential keeps the optimal policy, so these choices change how
//! fast an agent learns, never what is optimal.
//!
//! The term lowers to ordinary IR: `gamma * PHI(next stage) - PHI(stage)`,
//! `PHI` a table of constants selected by the stage index (before the
//! step: the machine's state input; after it: its `next`).

use super::{internal_error, Binding, Kind, Lowered, Lowerer, Typed};
use rewardc_diagnostics::{suggest, Code, Diagnostic, Span};
use rewardc_ir::{self as ir, BinaryOp, Op, Type, Value};
use rewardc_syntax::ast;

/// An edge of the machine as the value iteration sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Move {
    pub from: usize,
    pub to: usize,
    /// What taking it pays (0 unless its `pays` is constant).
    pub pays: f64,
    /// Its guard, when it folds to a constant.
    pub guard: Option<bool>,
}

/// The most rounds of value iteration; with `gamma` < 1 it converges long
/// before (the error shrinks by `gamma` each round).
const MAX_ROUNDS: usize = 1_000_000;

/// The value of each stage (stage 0 first), given what each pays per step,
/// the edges, and the discount (in `[0, 1)`).
pub fn stage_values(stage_pays: &[f64], moves: &[Move], gamma: f64) -> Vec<f64> {
    let n = stage_pays.len();
    // Per stage: the edges it can take (up to the first whose guard is
    // always true) and whether it may stay.
    let mut options: Vec<Vec<Move>> = vec![Vec::new(); n];
    let mut may_stay = vec![true; n];
    for m in moves {
        if m.from >= n || m.to >= n || !may_stay[m.from] || m.guard == Some(false) {
            continue;
        }
        options[m.from].push(*m);
        if m.guard == Some(true) {
            may_stay[m.from] = false;
        }
    }
    let mut v = vec![0.0f64; n];
    for _ in 0..MAX_ROUNDS {
        let mut next = v.clone();
        for u in 0..n {
            let stay = may_stay[u].then(|| gamma * v[u]);
            let best = options[u]
                .iter()
                .map(|m| m.pays + gamma * v[m.to])
                .chain(stay)
                .fold(f64::NEG_INFINITY, f64::max);
            next[u] = stage_pays[u] + best;
        }
        let change = v
            .iter()
            .zip(&next)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let scale = next.iter().map(|x| x.abs()).fold(1.0, f64::max);
        v = next;
        if change <= 1e-12 * scale {
            break;
        }
    }
    v
}

impl<'f> Lowerer<'f> {
    /// `potential(...)` anywhere but as a whole shaping potential.
    pub(super) fn misplaced_potential(&mut self, func: &ast::Ident) -> Diagnostic {
        Diagnostic::new(
            Code::InvalidStagePotential,
            "`potential(...)` stands only as a whole shaping potential",
        )
        .primary(func.span, "not a function of the transition")
        .note("a machine's potential is a table of its stages' values, paid as `gamma * PHI(next stage) - PHI(stage)`")
        .help("declare it on its own: `shaping NAME = potential(MACHINE)`")
    }

    /// `shaping name = potential(ARGS)`, with `gamma` the checked discount.
    pub(super) fn stage_potential(
        &mut self,
        name: &ast::Ident,
        value: &'f ast::Expr,
        func: &ast::Ident,
        args: &'f [ast::Expr],
        gamma: Lowered,
    ) -> Lowered {
        let machine =
            match args {
                [ast::Expr {
                    kind: ast::ExprKind::Name(m),
                    ..
                }] => m,
                _ => return Err(self.error(
                    Diagnostic::new(
                        Code::InvalidStagePotential,
                        "`potential` takes the name of one machine",
                    )
                    .primary(value.span, "not one machine's name")
                    .help(
                        "write `potential(MACHINE)`, MACHINE a machine declared before this term",
                    ),
                )),
            };
        let binding = self.scope.get(&machine.name).copied();
        let memory = match binding {
            Some(Binding { value: Err(e), .. }) => return Err(e),
            Some(Binding {
                kind: Kind::Machine { memory },
                ..
            }) => memory,
            other => {
                let mut d = Diagnostic::new(
                    Code::InvalidStagePotential,
                    format!(
                        "`potential` takes a machine, but `{}` is not one",
                        machine.name
                    ),
                )
                .primary(
                    machine.span,
                    match other {
                        Some(b) => format!("{} `{}`", article_word(b.kind.word()), machine.name),
                        None => "not declared before this term".to_string(),
                    },
                );
                if let Some(b) = other {
                    d = d.secondary(b.span, format!("`{}` declared here", machine.name));
                }
                let machines = self.program.machines.iter().map(|m| m.name.as_str());
                if let Some(s) = suggest(&machine.name, machines) {
                    d = d.help(format!("did you mean `{s}`?"));
                } else {
                    d = d.help("declare a `machine` before this term and name it here");
                }
                return Err(self.error(d));
            }
        };
        let stage = binding.expect("a machine's binding").value?;
        let next = match self.memory[memory].next {
            Some(v) => v?,
            None => {
                return Err(self.error(internal_error(
                    machine.span,
                    "a machine without its next stage",
                )))
            }
        };
        let gamma = gamma?;
        let Some(m) = self
            .program
            .machines
            .iter()
            .find(|m| m.name == machine.name)
            .cloned()
        else {
            return Err(self.error(internal_error(
                machine.span,
                "a machine missing from the compiled reward",
            )));
        };
        let g = self.discount(gamma);
        if !(0.0..1.0).contains(&g) {
            let shown = if g.is_nan() {
                "NaN".to_string()
            } else {
                format!("{g}")
            };
            return Err(self.error(
                Diagnostic::new(
                    Code::InvalidStagePotential,
                    format!("the potential of machine `{}` needs a discount in [0, 1), but `gamma` is {shown}", machine.name),
                )
                .primary(func.span, "value iteration over the machine's stages")
                .note("with `gamma` >= 1 a stage that pays on every step has no finite value")
                .help("declare the agent's discount, e.g. `param gamma = 0.98`"),
            ));
        }
        let params: Vec<Value> = self
            .program
            .params
            .iter()
            .map(|p| p.default.clone())
            .collect();
        let folded = |nodes: &[ir::Node], id: ir::NodeId| {
            ir::eval::eval_constant_with(nodes, &|k| params.get(k), id)
        };
        let scalar = |v: Option<Value>| match v {
            Some(Value::Scalar(x)) if x.is_finite() => x,
            _ => 0.0,
        };
        let stage_pays: Vec<f64> = m
            .stages
            .iter()
            .map(|s| scalar(s.pays.and_then(|p| folded(&self.nodes, p))))
            .collect();
        let moves: Vec<Move> = m
            .edges
            .iter()
            .map(|e| Move {
                from: e.from as usize,
                to: e.to as usize,
                pays: scalar(e.pays.and_then(|p| folded(&self.nodes, p))),
                guard: match folded(&self.nodes, e.guard) {
                    Some(Value::Bool(b)) => Some(b),
                    _ => None,
                },
            })
            .collect();
        let phi = stage_values(&stage_pays, &moves, g);
        let span = value.span;
        let before = self.stage_table(stage, &phi, span);
        let after = self.stage_table(next, &phi, span);
        let scaled = self.emit(
            Type::Scalar,
            Op::Binary {
                op: BinaryOp::Mul,
                lhs: gamma.node,
                rhs: after.node,
            },
            span,
        );
        let v = self.emit(
            Type::Scalar,
            Op::Binary {
                op: BinaryOp::Sub,
                lhs: scaled.node,
                rhs: before.node,
            },
            span,
        );
        self.push_term(name, v, Some(after.node));
        Ok(v)
    }

    /// The default of the discount `gamma` (a scalar param).
    fn discount(&self, gamma: Typed) -> f64 {
        match self.nodes[gamma.node as usize].op {
            Op::Param { index } => match self.program.params[index as usize].default {
                Value::Scalar(g) => g,
                _ => f64::NAN,
            },
            _ => f64::NAN,
        }
    }

    /// `values[stage]`: `if stage == 0 then v0 else if stage == 1 then v1 ... else v(n-1)`.
    fn stage_table(&mut self, stage: Typed, values: &[f64], span: Span) -> Typed {
        let constant = |l: &mut Self, x: f64| {
            l.emit(
                Type::Scalar,
                Op::Const {
                    value: Value::Scalar(x),
                },
                span,
            )
        };
        let last = values.len().saturating_sub(1);
        let mut table = constant(self, values.get(last).copied().unwrap_or(0.0));
        for k in (0..last).rev() {
            let index = constant(self, k as f64);
            let here = self.emit(
                Type::Bool,
                Op::Binary {
                    op: BinaryOp::Eq,
                    lhs: stage.node,
                    rhs: index.node,
                },
                span,
            );
            let v = constant(self, values[k]);
            table = self.emit(
                Type::Scalar,
                Op::Select {
                    cond: here.node,
                    then: v.node,
                    otherwise: table.node,
                },
                span,
            );
        }
        table
    }
}

fn article_word(word: &str) -> String {
    if word.starts_with(['a', 'e', 'i', 'o', 'u']) {
        format!("an {word}")
    } else {
        format!("a {word}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn edge(from: usize, to: usize, pays: f64) -> Move {
        Move {
            from,
            to,
            pays,
            guard: None,
        }
    }

    #[test]
    fn a_chain_discounts_its_final_payment() {
        // reach -> grasp -> done, the last edge paying 1.
        let v = stage_values(&[0.0, 0.0, 0.0], &[edge(0, 1, 0.0), edge(1, 2, 1.0)], 0.5);
        assert_eq!(v, vec![0.5, 1.0, 0.0]);
    }

    #[test]
    fn a_stage_paying_forever_is_worth_its_geometric_sum() {
        let v = stage_values(&[0.0, 1.0], &[edge(0, 1, 0.0)], 0.5);
        assert!((v[1] - 2.0).abs() < 1e-9, "{v:?}");
        assert!((v[0] - 1.0).abs() < 1e-9, "{v:?}");
    }

    #[test]
    fn step_costs_make_far_stages_worth_less() {
        // Every stage but the last costs 1 a step: V = -(1 + gamma + ...).
        let v = stage_values(&[-1.0, -1.0, 0.0], &[edge(0, 1, 0.0), edge(1, 2, 0.0)], 0.9);
        assert!((v[1] + 1.0).abs() < 1e-9, "{v:?}");
        assert!((v[0] + 1.9).abs() < 1e-9, "{v:?}");
        assert_eq!(v[2], 0.0);
    }

    #[test]
    fn guards_that_fold_decide_what_can_be_taken() {
        // The edge to the paying stage never holds; an always-true edge
        // forbids staying and shadows the edges after it.
        let never = Move {
            guard: Some(false),
            ..edge(0, 1, 10.0)
        };
        let v = stage_values(&[0.0, 0.0], &[never], 0.5);
        assert_eq!(v, vec![0.0, 0.0]);
        let always = Move {
            guard: Some(true),
            ..edge(0, 1, -1.0)
        };
        let v = stage_values(&[0.0, 0.0], &[always, edge(0, 1, 5.0)], 0.5);
        assert_eq!(v, vec![-1.0, 0.0]);
    }
}
