//! Node evaluation and constant folding: the lanes of one node computed
//! from its operands' lanes, with the semantics of [`crate::ops`].
//!
//! The interpreter runs [`eval_node`] over a program's arena once per row;
//! the checker folds params and range bounds with [`eval_constant_with`]
//! and hosts resolve params with [`resolve_params`]. Sharing one node
//! evaluator keeps a folded constant bit-identical to the value the
//! interpreter (and so the JIT) computes for the same node.

use crate::ops::{self, OneLane};
use crate::{Node, NodeId, Op, Type, ValidProgram, Value};

/// A bool lane: 1.0 or 0.0.
pub fn lane_of(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// Where each node's lanes start in a row's buffer, and the buffer's length.
pub fn offsets(nodes: &[Node]) -> (Vec<usize>, usize) {
    let mut offsets = Vec::with_capacity(nodes.len());
    let mut len = 0;
    for node in nodes {
        offsets.push(len);
        len += node.ty.width();
    }
    (offsets, len)
}

/// Evaluates node `i` of `nodes` into its lanes of `vals`, reading the
/// lanes of its operands (which precede it) from the same buffer.
/// `input(index, out)` and `param(index, out)` write an input's or a
/// param's lanes.
pub fn eval_node(
    nodes: &[Node],
    offsets: &[usize],
    i: usize,
    vals: &mut [f64],
    input: &dyn Fn(usize, &mut [f64]),
    param: &dyn Fn(usize, &mut [f64]),
) {
    let node = &nodes[i];
    let (done, rest) = vals.split_at_mut(offsets[i]);
    let out = &mut rest[..node.ty.width()];
    let at = |id: NodeId| {
        let id = id as usize;
        &done[offsets[id]..offsets[id] + nodes[id].ty.width()]
    };
    // Lane `k` of an operand, a scalar broadcasting to every lane.
    let lane = |v: &[f64], k: usize| if v.len() == 1 { v[0] } else { v[k] };
    let l = &mut OneLane;
    match &node.op {
        Op::Const { value } => out.copy_from_slice(&value.lanes()),
        Op::Input { index } => input(*index as usize, out),
        Op::Param { index } => {
            param(*index as usize, out);
            if node.ty == Type::Bool {
                // As a bool param is read: non-zero (NaN included) is true.
                out[0] = lane_of(out[0] != 0.0);
            }
        }
        Op::Unary { op, arg } => op.eval(at(*arg), out),
        Op::Binary { op, lhs, rhs } => op.eval(at(*lhs), at(*rhs), out),
        Op::Select {
            cond,
            then,
            otherwise,
        } => {
            let arm = if at(*cond)[0] != 0.0 { then } else { otherwise };
            out.copy_from_slice(at(*arm));
        }
        Op::Component { arg, axis } => out[0] = at(*arg)[*axis as usize],
        Op::MakeVec3 { x, y, z } => {
            out.copy_from_slice(&[at(*x)[0], at(*y)[0], at(*z)[0]]);
        }
        Op::Slice { arg, start, end } => {
            out.copy_from_slice(&at(*arg)[*start as usize..*end as usize]);
        }
        Op::Concat { parts } => {
            let mut k = 0;
            for &p in parts {
                let v = at(p);
                out[k..k + v.len()].copy_from_slice(v);
                k += v.len();
            }
        }
        Op::Tolerance {
            sigmoid,
            x,
            lo,
            hi,
            margin,
            value_at_margin,
        } => {
            let (x, lo, hi) = (at(*x), at(*lo), at(*hi));
            let (m, v) = (at(*margin)[0], at(*value_at_margin)[0]);
            for (k, o) in out.iter_mut().enumerate() {
                *o = ops::tolerance(l, *sigmoid, lane(x, k), lane(lo, k), lane(hi, k), m, v);
            }
        }
        Op::Norm { norm, arg, params } => {
            let p: Vec<f64> = params.iter().map(|&p| at(p)[0]).collect();
            out[0] = ops::mjpc_norm(l, *norm, at(*arg), &p);
        }
    }
}

/// Evaluates constant node `id` of `nodes` (a prefix of a program's arena,
/// as built by the checker) given the values of the params. Returns `None`
/// when the node reads an input or a param without a value.
pub fn eval_constant(nodes: &[Node], params: &[Value], id: NodeId) -> Option<Value> {
    eval_constant_with(nodes, &|k| params.get(k), id)
}

/// [`eval_constant`] with param `k`'s value given by `param(k)`. Its cost
/// is that of the nodes `id` depends on, whatever the arena's size.
pub fn eval_constant_with<'v>(
    nodes: &[Node],
    param: &dyn Fn(usize) -> Option<&'v Value>,
    id: NodeId,
) -> Option<Value> {
    // The nodes `id` needs, renumbered into a small arena of their own.
    let mut needed = std::collections::BTreeSet::new();
    let mut stack = vec![id];
    while let Some(i) = stack.pop() {
        if !needed.insert(i) {
            continue;
        }
        match nodes[i as usize].op {
            Op::Input { .. } => return None,
            Op::Param { index } if param(index as usize).is_none() => return None,
            ref op => stack.extend(op.operands()),
        }
    }
    let local: std::collections::HashMap<NodeId, NodeId> = needed
        .iter()
        .enumerate()
        .map(|(k, &i)| (i, k as NodeId))
        .collect();
    let arena: Vec<Node> = needed
        .iter()
        .map(|&i| {
            let mut node = nodes[i as usize].clone();
            for o in node.op.operands_mut() {
                *o = local[o];
            }
            node
        })
        .collect();
    let (offsets, len) = offsets(&arena);
    let mut vals = vec![0.0; len];
    let param_lanes = |index: usize, out: &mut [f64]| {
        out.copy_from_slice(&param(index).expect("checked above").lanes());
    };
    let input = |_: usize, _: &mut [f64]| unreachable!("constant nodes read no input");
    for i in 0..arena.len() {
        eval_node(&arena, &offsets, i, &mut vals, &input, &param_lanes);
    }
    let last = arena.last().expect("`id` itself");
    let o = offsets[arena.len() - 1];
    Value::from_lanes(last.ty, &vals[o..o + last.ty.width()])
}

/// The values of every param: each override where given, else its default
/// expression evaluated over the params before it (so a param defined from
/// an overridden one follows it). Returns the values and the flat array the
/// backends read.
pub fn resolve_params(
    program: &ValidProgram,
    overrides: &[(usize, Value)],
) -> (Vec<Value>, Vec<f64>) {
    let p = program.program();
    let mut values: Vec<Value> = Vec::with_capacity(p.params.len());
    for (i, param) in p.params.iter().enumerate() {
        let v = match overrides.iter().rev().find(|(k, _)| *k == i) {
            Some((_, v)) => v.clone(),
            // Validation guarantees a param's value reads only literals and earlier params.
            None => eval_constant(&p.nodes, &values, param.value)
                .unwrap_or_else(|| param.default.clone()),
        };
        values.push(v);
    }
    let flat = values.iter().flat_map(Value::lanes).collect();
    (values, flat)
}

/// What a host sets at an episode's start, given the param values
/// ([`resolve_params`]): each state's `init`, then each `prev.action`
/// input's (its `init`, or zeros), as `(input index, value)` pairs in input
/// order (a state's pair names its old-value input).
pub fn initial_values(program: &ValidProgram, params: &[Value]) -> Vec<(usize, Value)> {
    let p = program.program();
    let zeros = |ty: Type| Value::from_lanes(ty, &vec![0.0; ty.width()]).expect("the width fits");
    let mut out: Vec<(usize, Value)> = p
        .states
        .iter()
        .map(|s| {
            // Validation guarantees `init` reads only constants and params.
            let v = eval_constant(&p.nodes, params, s.init).unwrap_or_else(|| zeros(s.ty));
            (s.slot as usize, v)
        })
        .collect();
    for (i, input) in p.inputs.iter().enumerate() {
        if let Some(crate::Source::Action { prev: true, .. }) = input.source {
            let v = input
                .init
                .and_then(|n| eval_constant(&p.nodes, params, n))
                .unwrap_or_else(|| zeros(input.ty));
            out.push((i, v));
        }
    }
    out.sort_by_key(|(i, _)| *i);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::BinaryOp;
    use std::cell::Cell;

    fn node(ty: Type, op: Op) -> Node {
        Node { ty, op }
    }

    /// `count` params `p_i = p_{i-1} + 1` (`p_0 = 1`), laid out as the
    /// checker does: each param's expression, then its `Param` node.
    fn chain(count: usize) -> (Vec<Node>, Vec<NodeId>) {
        let mut nodes = vec![node(
            Type::Scalar,
            Op::Const {
                value: Value::Scalar(1.0),
            },
        )];
        let mut values = Vec::new();
        for i in 0..count {
            let value = if i == 0 {
                0
            } else {
                let p = nodes.len() as NodeId - 1;
                nodes.push(node(
                    Type::Scalar,
                    Op::Binary {
                        op: BinaryOp::Add,
                        lhs: p,
                        rhs: 0,
                    },
                ));
                nodes.len() as NodeId - 1
            };
            values.push(value);
            nodes.push(node(Type::Scalar, Op::Param { index: i as u32 }));
        }
        (nodes, values)
    }

    /// Folding one param's default reads the params its expression names,
    /// not every node before it: finishing 8,000 params one after another
    /// (as the checker does) does the same work per param as finishing
    /// 2,000. Counted in param reads, so the test does not depend on timing.
    #[test]
    fn folding_a_param_reads_only_its_operands() {
        for count in [2_000, 8_000] {
            let (nodes, values) = chain(count);
            let reads = Cell::new(0usize);
            let mut defaults: Vec<Value> = Vec::new();
            for &v in &values {
                let param = |k: usize| {
                    reads.set(reads.get() + 1);
                    defaults.get(k)
                };
                let value = eval_constant_with(&nodes, &param, v).expect("constant");
                defaults.push(value);
            }
            // One read to collect the operand and one to evaluate it, per param but the first.
            assert_eq!(reads.get(), 2 * (count - 1), "{count} params");
            assert_eq!(defaults.last(), Some(&Value::Scalar(count as f64)));
        }
    }
}
