//! The reference interpreter: evaluates a [`ValidProgram`] one transition
//! at a time, node by node, with nalgebra for the vector lanes.
//!
//! It is deliberately simple: it is the oracle that the JIT must match bit
//! for bit, and its semantics are those of [`rewardc_ir::ops`].

use nalgebra::Vector3;
use rewardc_ir::{
    ops, Batch, BatchError, BinaryOp, Column, Evaluation, Node, NodeId, Op, Outputs, UnaryOp,
    ValidProgram, Value,
};

#[derive(Debug, Clone, Copy)]
enum Val {
    S(f64),
    B(bool),
    V(Vector3<f64>),
}

impl Val {
    fn s(self) -> f64 {
        match self {
            Val::S(x) => x,
            _ => unreachable!("validated IR: scalar expected"),
        }
    }
    fn b(self) -> bool {
        match self {
            Val::B(x) => x,
            _ => unreachable!("validated IR: bool expected"),
        }
    }
    fn v(self) -> Vector3<f64> {
        match self {
            Val::V(x) => x,
            _ => unreachable!("validated IR: vec3 expected"),
        }
    }
    fn arr(self) -> [f64; 3] {
        let v = self.v();
        [v.x, v.y, v.z]
    }
    fn from_value(v: &Value) -> Val {
        match *v {
            Value::Scalar(x) => Val::S(x),
            Value::Bool(b) => Val::B(b),
            Value::Vec3(a) => Val::V(Vector3::from(a)),
        }
    }
    fn to_value(self) -> Value {
        match self {
            Val::S(x) => Value::Scalar(x),
            Val::B(b) => Value::Bool(b),
            Val::V(v) => Value::Vec3([v.x, v.y, v.z]),
        }
    }
}

fn unary(op: UnaryOp, a: Val) -> Val {
    let lanewise = |f: fn(f64) -> f64| match a {
        Val::S(x) => Val::S(f(x)),
        Val::V(v) => Val::V(v.map(f)),
        Val::B(_) => unreachable!("validated IR: numeric operand expected"),
    };
    match op {
        UnaryOp::Neg => lanewise(|x| -x),
        UnaryOp::Not => Val::B(!a.b()),
        UnaryOp::Abs => lanewise(f64::abs),
        UnaryOp::Sqrt => lanewise(f64::sqrt),
        UnaryOp::Exp => lanewise(ops::exp),
        UnaryOp::Log => lanewise(ops::log),
        UnaryOp::Tanh => lanewise(ops::tanh),
        UnaryOp::Step => lanewise(ops::step),
        UnaryOp::Norm => Val::S(ops::norm3(a.arr())),
        UnaryOp::Norm1 => Val::S(ops::norm1_3(a.arr())),
        UnaryOp::Sum => Val::S(ops::sum3(a.arr())),
    }
}

fn arith(op: BinaryOp) -> fn(f64, f64) -> f64 {
    match op {
        BinaryOp::Add => |a, b| a + b,
        BinaryOp::Sub => |a, b| a - b,
        BinaryOp::Mul => |a, b| a * b,
        BinaryOp::Div => |a, b| a / b,
        BinaryOp::Min => ops::min,
        BinaryOp::Max => ops::max,
        _ => unreachable!("not lanewise: {op:?}"),
    }
}

fn binary(op: BinaryOp, a: Val, b: Val) -> Val {
    match op {
        _ if op.is_arithmetic() => {
            let f = arith(op);
            match (a, b) {
                (Val::S(x), Val::S(y)) => Val::S(f(x, y)),
                (Val::V(x), Val::V(y)) => Val::V(x.zip_map(&y, f)),
                (Val::V(x), Val::S(y)) => Val::V(x.map(|l| f(l, y))),
                (Val::S(x), Val::V(y)) => Val::V(y.map(|l| f(x, l))),
                _ => unreachable!("validated IR: numeric operands expected"),
            }
        }
        BinaryOp::Pow => Val::S(ops::pow(a.s(), b.s())),
        BinaryOp::And => Val::B(a.b() & b.b()),
        BinaryOp::Or => Val::B(a.b() | b.b()),
        BinaryOp::Dot => Val::S(ops::dot3(a.arr(), b.arr())),
        _ => Val::B(ops::compare(op, a.s(), b.s())),
    }
}

/// Evaluates node `op` given the values of earlier nodes.
fn eval_op(op: &Op, vals: &[Val], input: impl Fn(usize) -> Val, params: &[Val]) -> Val {
    let at = |id: u32| vals[id as usize];
    match op {
        Op::Const { value } => Val::from_value(value),
        Op::Input { index } => input(*index as usize),
        Op::Param { index } => params[*index as usize],
        Op::Unary { op, arg } => unary(*op, at(*arg)),
        Op::Binary { op, lhs, rhs } => binary(*op, at(*lhs), at(*rhs)),
        Op::Select {
            cond,
            then,
            otherwise,
        } => {
            if at(*cond).b() {
                at(*then)
            } else {
                at(*otherwise)
            }
        }
        Op::Component { arg, axis } => Val::S(at(*arg).v()[*axis as usize]),
        Op::MakeVec3 { x, y, z } => Val::V(Vector3::new(at(*x).s(), at(*y).s(), at(*z).s())),
    }
}

/// Evaluates constant node `id` of `nodes` (a prefix of a program's arena,
/// as built by the checker) given the values of the params. Returns `None`
/// when the node reads an input or a param without a value.
pub fn eval_constant(nodes: &[Node], params: &[Value], id: NodeId) -> Option<Value> {
    let id = id as usize;
    let mut needed = vec![false; id + 1];
    needed[id] = true;
    for i in (0..=id).rev() {
        if needed[i] {
            match nodes[i].op {
                Op::Input { .. } => return None,
                Op::Param { index } if index as usize >= params.len() => return None,
                ref op => op
                    .operands()
                    .into_iter()
                    .for_each(|o| needed[o as usize] = true),
            }
        }
    }
    let params: Vec<Val> = params.iter().map(Val::from_value).collect();
    let mut vals = vec![Val::S(0.0); id + 1];
    for i in 0..=id {
        if needed[i] {
            vals[i] = eval_op(
                &nodes[i].op,
                &vals,
                |_| unreachable!("constant nodes read no input"),
                &params,
            );
        }
    }
    Some(vals[id].to_value())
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
            Some((_, v)) => *v,
            // Validation guarantees a param's value reads only literals and earlier params.
            None => eval_constant(&p.nodes, &values, param.value).unwrap_or(param.default),
        };
        values.push(v);
    }
    let flat = values.iter().flat_map(Value::lanes).collect();
    (values, flat)
}

fn read_params(program: &ValidProgram, flat: &[f64]) -> Vec<Val> {
    let layout = program.layout();
    program
        .program()
        .params
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let o = layout.param_offsets[i];
            match p.ty {
                rewardc_ir::Type::Scalar => Val::S(flat[o]),
                rewardc_ir::Type::Bool => Val::B(flat[o] != 0.0),
                rewardc_ir::Type::Vec3 => Val::V(Vector3::new(flat[o], flat[o + 1], flat[o + 2])),
            }
        })
        .collect()
}

/// Evaluates every transition of `batch` into `out`, after checking that
/// `params`, `batch` and `out` fit the program.
pub fn evaluate_into(
    program: &ValidProgram,
    params: &[f64],
    batch: &Batch<'_>,
    out: &mut Outputs<'_>,
) -> Result<(), BatchError> {
    program.check_call(params, batch, out)?;
    let p = program.program();
    let live = &program.layout().live;
    let params = read_params(program, params);
    let mut vals = vec![Val::S(0.0); p.nodes.len()];
    for row in 0..batch.n {
        let input = |i: usize| match batch.columns[i] {
            Column::Scalar(s) => Val::S(s[row]),
            Column::Bool(s) => Val::B(s[row] != 0),
            Column::Vec3(s) => Val::V(Vector3::new(s[3 * row], s[3 * row + 1], s[3 * row + 2])),
        };
        for (i, node) in p.nodes.iter().enumerate() {
            if live[i] {
                vals[i] = eval_op(&node.op, &vals, input, &params);
            }
        }
        // The total sums the terms in declaration order, starting from the first.
        let mut total = 0.0;
        for (k, term) in p.terms.iter().enumerate() {
            let v = vals[term.value as usize].s();
            out.terms[k][row] = v;
            total = if k == 0 { v } else { total + v };
        }
        out.total[row] = total;
        if let (Some(s), Some(buf)) = (p.success, out.success.as_deref_mut()) {
            buf[row] = u8::from(vals[s as usize].b());
        }
    }
    Ok(())
}

/// Evaluates `batch` into freshly allocated buffers.
pub fn evaluate(
    program: &ValidProgram,
    params: &[f64],
    batch: &Batch<'_>,
) -> Result<Evaluation, BatchError> {
    let mut ev = Evaluation::zeros(program, batch.n);
    evaluate_into(program, params, batch, &mut ev.outputs())?;
    Ok(ev)
}
