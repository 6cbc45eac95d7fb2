//! `stage-potential` (W0022, a note).

use super::Lint;
use crate::context::Context;
use crate::fmt;
use crate::machines::MachineFacts;
use rewardc_diagnostics::{Code, Diagnostic};
use rewardc_ir::{eval, BinaryOp, NodeId, Op, Program};

/// ## What it does
///
/// Confirms, for each `shaping NAME = potential(MACHINE)`, that the term
/// the compiler made of it is potential-based over the machine's stages:
/// it reads the IR, not the declaration, and checks that the term is
/// `gamma * PHI(next stage) - PHI(stage)` with `gamma` the reward's
/// `param gamma`, `PHI(stage)` a function of the stage before the step
/// alone, and `PHI(next stage)` the same function of the stage after it.
/// The note lists each stage's potential, as value iteration over the
/// machine computed it.
///
/// ## Why it matters
///
/// A reward machine's reward depends on its stage, so the environment's
/// state together with the stage is what a policy must see (Icarte et
/// al.'s cross product). Over that state, a shaping term
/// `gamma * PHI(u') - PHI(u)` of the stage is potential-based, and by Ng,
/// Harada & Russell (1999) it leaves the optimal policy unchanged, while
/// the value iteration's potential (each stage's value on the best path
/// through the machine, as Camacho et al. and Icarte et al. shape it)
/// pays every step that moves the machine forward. The note says the
/// invariance holds for the compiled term, not only for what was meant;
/// the term is exempt from `policy-invariance`. It holds for the agent's
/// discount: train with the `gamma` the reward declares.
///
/// ## Example
///
/// ```reward
/// reward pick
/// input d: scalar in 0 .. 1 from observation[0:1]
/// input h: scalar in 0.4 .. 1 from observation[1:2]
/// param gamma = 0.9
/// machine task {
///     stage reach
///     stage grasp
///     stage lifted
///     reach -> grasp when d < 0.02 pays 1
///     grasp -> lifted when h > 0.5 pays 1
///     grasp -> reach when d > 0.05
/// }
/// shaping progress = potential(task)
/// ```
///
/// ## Fix
///
/// Nothing: the note confirms what was asked for. Without the shaping
/// term, the machine's reward alone is left:
///
/// ```reward
/// reward pick
/// input d: scalar in 0 .. 1 from observation[0:1]
/// input h: scalar in 0.4 .. 1 from observation[1:2]
/// param gamma = 0.9
/// machine task {
///     stage reach
///     stage grasp
///     stage lifted
///     reach -> grasp when d < 0.02 pays 1
///     grasp -> lifted when h > 0.5 pays 1
///     grasp -> reach when d > 0.05
/// }
/// ```
pub struct StagePotential;

impl Lint for StagePotential {
    fn code(&self) -> Code {
        Code::StagePotential
    }

    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>) {
        let p = cx.program;
        for (k, term) in p.terms.iter().enumerate() {
            let Some(next) = term.potential else {
                continue;
            };
            let Some((gamma, prev)) = potential_based(p, term.value, next) else {
                continue;
            };
            let Some(m) = cx.machines.iter().find(|m| {
                cx.deps.node(prev).inputs.iter().eq([&m.stage_input])
                    && substituted(p, next, prev, m.stage_input, m.next_stage, 0)
            }) else {
                continue;
            };
            let phi = stage_values(p, m, prev);
            let listed: Vec<String> = phi
                .iter()
                .enumerate()
                .map(|(s, v)| format!("PHI({}) = {}", m.stage_name(s), fmt::num(*v)))
                .collect();
            let g = &p.params[gamma];
            out.push(
                Diagnostic::new(
                    Code::StagePotential,
                    format!(
                        "shaping term `{}` is potential-based over the stages of machine `{}`, so it leaves the optimal policy unchanged",
                        term.name, m.machine.name
                    ),
                )
                .primary(cx.term_span(k), format!("`gamma * PHI(next stage) - PHI(stage)`, with `gamma` the reward's `param gamma` = {}", crate::context::value(&g.default)))
                .note(format!("the potential of each stage, from value iteration over `{}`: {}", m.machine.name, listed.join(", ")))
                .note("it keeps the optimal policy over the observation and the stage together (Ng, Harada & Russell 1999): train with the same discount"),
            );
        }
    }
}

/// For a term whose value is `gamma * next - prev`, with `gamma` the param
/// named `gamma`: that param's index and `prev`.
fn potential_based(p: &Program, value: NodeId, next: NodeId) -> Option<(usize, NodeId)> {
    let Op::Binary {
        op: BinaryOp::Sub,
        lhs,
        rhs: prev,
    } = p.nodes[value as usize].op
    else {
        return None;
    };
    let Op::Binary {
        op: BinaryOp::Mul,
        lhs: g,
        rhs,
    } = p.nodes[lhs as usize].op
    else {
        return None;
    };
    let Op::Param { index } = p.nodes[g as usize].op else {
        return None;
    };
    (rhs == next && p.params[index as usize].name == "gamma").then_some((index as usize, prev))
}

/// How deep [`substituted`] follows the two expressions: a stage table is
/// a chain of selects, three nodes a stage.
const MAX_DEPTH: usize = 256;

/// Whether node `a` computes what node `b` does with input `input`
/// replaced by node `by`: the same operations on operands that do.
fn substituted(p: &Program, a: NodeId, b: NodeId, input: u32, by: NodeId, depth: usize) -> bool {
    if depth > MAX_DEPTH {
        return false;
    }
    let (x, y) = (&p.nodes[a as usize], &p.nodes[b as usize]);
    if let Op::Input { index } = y.op {
        if index == input {
            return a == by;
        }
    }
    if a == b {
        // Shared by both: it must not read the replaced input.
        return !reads_input(p, a, input);
    }
    if x.ty != y.ty || std::mem::discriminant(&x.op) != std::mem::discriminant(&y.op) {
        return false;
    }
    let (xs, ys) = (x.op.operands(), y.op.operands());
    let mut ours = x.op.clone();
    for (slot, &o) in ours.operands_mut().into_iter().zip(&ys) {
        *slot = o;
    }
    ours == y.op
        && xs.len() == ys.len()
        && xs
            .iter()
            .zip(&ys)
            .all(|(&i, &j)| substituted(p, i, j, input, by, depth + 1))
}

fn reads_input(p: &Program, id: NodeId, input: u32) -> bool {
    let mut stack = vec![id];
    let mut seen = std::collections::HashSet::new();
    while let Some(n) = stack.pop() {
        if !seen.insert(n) {
            continue;
        }
        match p.nodes[n as usize].op {
            Op::Input { index } if index == input => return true,
            ref op => stack.extend(op.operands()),
        }
    }
    false
}

/// `PHI` at each stage: node `prev` evaluated with the stage input at the
/// stage's index, the params at their defaults.
fn stage_values(p: &Program, m: &MachineFacts<'_>, prev: NodeId) -> Vec<f64> {
    let params = crate::guards::param_values(p);
    let (offsets, len) = eval::offsets(&p.nodes);
    (0..m.machine.stages.len())
        .map(|s| {
            let mut vals = vec![0.0; len];
            let input = |index: usize, out: &mut [f64]| {
                out.fill(if index == m.stage_input as usize {
                    s as f64
                } else {
                    0.0
                })
            };
            let param = |index: usize, out: &mut [f64]| out.copy_from_slice(&params[index].lanes());
            for i in 0..=prev as usize {
                eval::eval_node(&p.nodes, &offsets, i, &mut vals, &input, &param);
            }
            vals[offsets[prev as usize]]
        })
        .collect()
}
