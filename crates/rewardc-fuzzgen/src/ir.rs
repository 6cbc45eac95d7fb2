//! Well-typed IR programs: a node-by-node [`Builder`] that types nodes as
//! the validator does, and [`program`], which draws a random program from
//! it (every op kind, every unary and binary op, scalar/vector broadcasting
//! over vectors of widths 1 to 7,
//! nested selects, bool inputs and params, several terms, with or without
//! success, and states of every type whose updates read their old values
//! and whose new values terms read).

use crate::values::SPECIAL;
use arbitrary::{Result, Unstructured};
use rewardc_ir::{
    validate, BinaryOp, Input, MjpcNorm, Node, NodeId, Op, Param, Program, Sigmoid, State, Term,
    Type, UnaryOp, ValidProgram, Value, IR_VERSION,
};
use std::collections::HashMap;

/// Builds a [`Program`] node by node, giving each node the type its op computes.
pub struct Builder {
    pub p: Program,
}

impl Builder {
    pub fn new(name: &str) -> Builder {
        Builder {
            p: Program {
                version: IR_VERSION,
                name: name.into(),
                inputs: vec![],
                params: vec![],
                lets: vec![],
                success: None,
                terms: vec![],
                nodes: vec![],
                states: vec![],
                machines: vec![],
            },
        }
    }

    pub fn ty(&self, id: NodeId) -> Type {
        self.p.nodes[id as usize].ty
    }

    fn push(&mut self, ty: Type, op: Op) -> NodeId {
        self.p.nodes.push(Node { ty, op });
        (self.p.nodes.len() - 1) as NodeId
    }

    pub fn input(&mut self, name: &str, ty: Type) -> NodeId {
        // Through serde, so fields the IR gains later take their defaults.
        let input: Input = serde_json::from_value(serde_json::json!({ "name": name, "ty": ty }))
            .expect("an input from its name and type");
        self.p.inputs.push(input);
        let index = (self.p.inputs.len() - 1) as u32;
        self.push(ty, Op::Input { index })
    }

    pub fn param(&mut self, name: &str, default: Value) -> NodeId {
        let ty = default.ty();
        let value = self.constant(default.clone());
        self.p.params.push(Param {
            name: name.into(),
            ty,
            default,
            value,
        });
        let index = (self.p.params.len() - 1) as u32;
        self.push(ty, Op::Param { index })
    }

    pub fn constant(&mut self, value: Value) -> NodeId {
        self.push(value.ty(), Op::Const { value })
    }

    pub fn scalar(&mut self, x: f64) -> NodeId {
        self.constant(Value::Scalar(x))
    }

    pub fn unary(&mut self, op: UnaryOp, arg: NodeId) -> NodeId {
        let ty = match op {
            _ if op.is_reduction() => Type::Scalar,
            UnaryOp::Finite => Type::Bool,
            _ => self.ty(arg),
        };
        self.push(ty, Op::Unary { op, arg })
    }

    pub fn binary(&mut self, op: BinaryOp, lhs: NodeId, rhs: NodeId) -> NodeId {
        let ty = if op.is_arithmetic() {
            if self.ty(lhs).is_vec() {
                self.ty(lhs)
            } else {
                self.ty(rhs)
            }
        } else if op.is_comparison() || matches!(op, BinaryOp::And | BinaryOp::Or) {
            Type::Bool
        } else {
            match op {
                BinaryOp::QuatMul => Type::VEC4,
                BinaryOp::QuatRotate => Type::VEC3,
                _ => Type::Scalar,
            }
        };
        self.push(ty, Op::Binary { op, lhs, rhs })
    }

    /// Any other op, of the given result type (checked by `finish`).
    pub fn op(&mut self, ty: Type, op: Op) -> NodeId {
        self.push(ty, op)
    }

    pub fn select(&mut self, cond: NodeId, then: NodeId, otherwise: NodeId) -> NodeId {
        let ty = self.ty(then);
        self.push(
            ty,
            Op::Select {
                cond,
                then,
                otherwise,
            },
        )
    }

    pub fn component(&mut self, arg: NodeId, axis: u16) -> NodeId {
        self.push(Type::Scalar, Op::Component { arg, axis })
    }

    pub fn make_vec3(&mut self, x: NodeId, y: NodeId, z: NodeId) -> NodeId {
        self.push(Type::VEC3, Op::MakeVec3 { x, y, z })
    }

    pub fn term(&mut self, name: &str, value: NodeId) {
        let term: Term =
            serde_json::from_value(serde_json::json!({ "name": name, "value": value }))
                .expect("a term from its name and value");
        self.p.terms.push(term);
    }

    pub fn success(&mut self, value: NodeId) {
        self.p.success = Some(value);
    }

    /// A state's old value: an input of its name and type from a state.
    pub fn state_input(&mut self, name: &str, ty: Type) -> NodeId {
        let input: Input = serde_json::from_value(
            serde_json::json!({ "name": name, "ty": ty, "source": { "kind": "state" } }),
        )
        .expect("a state's input");
        self.p.inputs.push(input);
        let index = (self.p.inputs.len() - 1) as u32;
        self.push(ty, Op::Input { index })
    }

    /// Declares state `name`, whose old value is node `old` (from
    /// [`Builder::state_input`]), starting at `init` and updated to `next`.
    pub fn state(&mut self, name: &str, old: NodeId, init: NodeId, next: NodeId) {
        let Op::Input { index } = self.p.nodes[old as usize].op else {
            panic!("a state's old value is an input node")
        };
        let ty = self.ty(old);
        self.p.states.push(State {
            name: name.into(),
            ty,
            init,
            next,
            slot: index,
        });
    }

    /// Validates the program; the builder only makes valid ones, so a
    /// failure is a bug in the builder or the validator.
    pub fn finish(self) -> ValidProgram {
        let json = self.p.to_json_pretty();
        validate(self.p).unwrap_or_else(|e| panic!("invalid built program: {e}\n{json}"))
    }
}

/// The nodes built so far, by type.
struct Pools {
    b: Builder,
    pools: HashMap<Type, Vec<NodeId>>,
}

/// The vector widths generated: one lane, the pair, vec3, the quaternion,
/// and odd widths whose two-row blocks straddle registers.
const WIDTHS: [u16; 6] = [1, 2, 3, 4, 5, 7];

fn vec_of(r: usize) -> Type {
    Type::Vec(WIDTHS[r % WIDTHS.len()])
}

impl Pools {
    fn add(&mut self, id: NodeId) -> NodeId {
        let ty = self.b.ty(id);
        self.pools.entry(ty).or_default().push(id);
        id
    }

    /// A node of type `ty`, mostly one of the last few (so chains get deep);
    /// a new constant if there is none yet.
    fn pick(&mut self, ty: Type, r: u16) -> NodeId {
        let pool = self.pools.get(&ty).map(Vec::as_slice).unwrap_or(&[]);
        if pool.is_empty() {
            let x = |k: usize| SPECIAL[(r as usize + k) % SPECIAL.len()];
            let value = match ty {
                Type::Scalar => Value::Scalar(x(0)),
                Type::Bool => Value::Bool(r & 1 == 0),
                Type::Vec(n) => Value::Vec((0..n as usize).map(|k| x(7 * k)).collect()),
            };
            let id = self.b.constant(value);
            return self.add(id);
        }
        let r = r as usize;
        if r & 3 != 0 {
            pool[pool.len() - 1 - (r / 4) % pool.len().min(4)]
        } else {
            pool[(r / 4) % pool.len()]
        }
    }

    /// A scalar, or a vector of type `vec` when `wide`.
    fn numeric(&mut self, wide: bool, vec: Type, r: u16) -> NodeId {
        self.pick(if wide { vec } else { Type::Scalar }, r)
    }
}

// The op lists come from the op table, in its order.
const UNARY: &[UnaryOp] = UnaryOp::NUMERIC;
const ARITH: &[BinaryOp] = BinaryOp::ARITHMETIC;
const COMPARE: &[BinaryOp] = BinaryOp::COMPARISONS;
const REDUCE: &[UnaryOp] = UnaryOp::REDUCTIONS;

/// A scalar, a bool or a vector of one of [`WIDTHS`].
fn any_type(u: &mut Unstructured<'_>) -> Result<Type> {
    Ok(match u.int_in_range(0..=3)? {
        0 => Type::Scalar,
        1 => Type::Bool,
        _ => vec_of(u.arbitrary::<u8>()? as usize),
    })
}

/// A random well-typed program of at most `max_steps` nodes past its
/// inputs and params.
pub fn program(u: &mut Unstructured<'_>, max_steps: usize) -> Result<ValidProgram> {
    let mut p = Pools {
        b: Builder::new("generated"),
        pools: HashMap::new(),
    };
    for i in 0..u.int_in_range(0..=4)? {
        let ty = any_type(u)?;
        let id = p.b.input(&format!("in{i}"), ty);
        p.add(id);
    }
    for i in 0..u.int_in_range(0..=3)? {
        let default = match any_type(u)? {
            Type::Scalar => Value::Scalar(crate::values::number(u)?),
            Type::Bool => Value::Bool(crate::values::number(u)? < 0.5),
            Type::Vec(n) => Value::Vec(
                (0..n)
                    .map(|_| crate::values::number(u))
                    .collect::<Result<_>>()?,
            ),
        };
        let id = p.b.param(&format!("p{i}"), default);
        p.add(id);
    }
    let steps = u.int_in_range(1..=max_steps.max(1))?;
    for _ in 0..steps {
        let (kind, k): (u8, u8) = (u.arbitrary()?, u.arbitrary()?);
        let (a, b, c): (u16, u16, u16) = (u.arbitrary()?, u.arbitrary()?, u.arbitrary()?);
        let k = k as usize;
        // The vector type of this step's vector operands.
        let vec = vec_of(c as usize / 7);
        let id = match kind % 16 {
            0 => {
                let x = p.numeric(k & 16 != 0, vec, a);
                p.b.unary(UNARY[k % UNARY.len()], x)
            }
            1 => {
                let x = p.pick(Type::Bool, a);
                p.b.unary(UnaryOp::Not, x)
            }
            2 => {
                let x = p.pick(vec, a);
                p.b.unary(REDUCE[k % REDUCE.len()], x)
            }
            // Arithmetic is the bulk of real rewards: two kinds of sixteen.
            3 | 4 => {
                let shape = k / ARITH.len();
                let x = p.numeric(shape & 1 != 0, vec, a);
                let y = p.numeric(shape & 2 != 0, vec, b);
                p.b.binary(ARITH[k % ARITH.len()], x, y)
            }
            5 => {
                let (x, y) = (p.pick(Type::Scalar, a), p.pick(Type::Scalar, b));
                p.b.binary(BinaryOp::Pow, x, y)
            }
            6 => {
                let (x, y) = (p.pick(Type::Scalar, a), p.pick(Type::Scalar, b));
                p.b.binary(COMPARE[k % COMPARE.len()], x, y)
            }
            7 => {
                let (x, y) = (p.pick(Type::Bool, a), p.pick(Type::Bool, b));
                let op = if k & 1 == 0 {
                    BinaryOp::And
                } else {
                    BinaryOp::Or
                };
                p.b.binary(op, x, y)
            }
            8 => {
                let (x, y) = (p.pick(vec, a), p.pick(vec, b));
                p.b.binary(BinaryOp::Dot, x, y)
            }
            9 => {
                let ty = match k % 3 {
                    0 => Type::Scalar,
                    1 => Type::Bool,
                    _ => vec,
                };
                let cond = p.pick(Type::Bool, c);
                let (x, y) = (p.pick(ty, a), p.pick(ty, b));
                p.b.select(cond, x, y)
            }
            10 => match k % 4 {
                0 => {
                    let x = p.pick(vec, a);
                    p.b.component(x, (k / 4) as u16 % vec.width() as u16)
                }
                1 => {
                    let x = p.pick(Type::Scalar, a);
                    let y = p.pick(Type::Scalar, b);
                    let z = p.pick(Type::Scalar, c);
                    p.b.make_vec3(x, y, z)
                }
                2 => {
                    let x = p.pick(vec, a);
                    let n = vec.width() as u16;
                    let start = (k / 4) as u16 % n;
                    let end = start + 1 + b % (n - start);
                    p.b.op(Type::Vec(end - start), Op::Slice { arg: x, start, end })
                }
                _ => {
                    let x = p.numeric(k & 4 != 0, vec, a);
                    let y = p.numeric(k & 8 != 0, vec_of(b as usize), b);
                    let width = p.b.ty(x).width() + p.b.ty(y).width();
                    p.b.op(
                        Type::vec(width).expect("a small width"),
                        Op::Concat { parts: vec![x, y] },
                    )
                }
            },
            11 => {
                let x = |r: usize| SPECIAL[r % SPECIAL.len()];
                let value = match k % 3 {
                    0 => Value::Scalar(x(a as usize)),
                    1 => Value::Bool(a % 2 == 0),
                    _ => Value::Vec(
                        (0..vec.width())
                            .map(|i| x(a as usize + i * b as usize))
                            .collect(),
                    ),
                };
                p.b.constant(value)
            }
            12 => {
                let x = p.numeric(k & 1 != 0, vec, a);
                p.b.unary(UnaryOp::Finite, x)
            }
            13 => {
                let q = p.pick(Type::VEC4, a);
                match k % 4 {
                    0 => p.b.unary(UnaryOp::QuatConj, q),
                    1 => {
                        let r = p.pick(Type::VEC4, b);
                        p.b.binary(BinaryOp::QuatMul, q, r)
                    }
                    2 => {
                        let v = p.pick(Type::VEC3, b);
                        p.b.binary(BinaryOp::QuatRotate, q, v)
                    }
                    _ => {
                        let r = p.pick(Type::VEC4, b);
                        p.b.binary(BinaryOp::QuatAngle, q, r)
                    }
                }
            }
            14 => {
                let x = p.numeric(k & 1 != 0, vec, a);
                let lo = p.numeric(k & 2 != 0, vec, b);
                let hi = p.numeric(k & 4 != 0, vec, c);
                let margin = p.pick(Type::Scalar, a ^ b);
                let value_at_margin = p.pick(Type::Scalar, b ^ c);
                let sigmoid = Sigmoid::ALL[(k / 8) % Sigmoid::ALL.len()];
                let ty = [x, lo, hi]
                    .into_iter()
                    .map(|n| p.b.ty(n))
                    .find(|t| t.is_vec())
                    .unwrap_or(Type::Scalar);
                p.b.op(
                    ty,
                    Op::Tolerance {
                        sigmoid,
                        x,
                        lo,
                        hi,
                        margin,
                        value_at_margin,
                    },
                )
            }
            _ => {
                let norm = MjpcNorm::ALL[k % MjpcNorm::ALL.len()];
                let arg = p.numeric(k & 8 != 0, vec, a);
                let params = (0..norm.param_count())
                    .map(|i| p.pick(Type::Scalar, b.wrapping_add(i as u16)))
                    .collect();
                p.b.op(Type::Scalar, Op::Norm { norm, arg, params })
            }
        };
        p.add(id);
    }
    for i in 0..u.int_in_range(1..=3)? {
        let id = p.pick(Type::Scalar, u.arbitrary()?);
        p.b.term(&format!("t{i}"), id);
    }
    if u.arbitrary()? {
        let id = p.pick(Type::Bool, u.arbitrary()?);
        p.b.success(id);
    }
    // States last, so the draws above are those of a program without them.
    for i in 0..u.int_in_range(0..=3)? {
        let ty = any_type(u)?;
        let old = p.b.state_input(&format!("s{i}"), ty);
        let (a, b): (u16, u16) = (u.arbitrary()?, u.arbitrary()?);
        // The init: a constant (or param) of the type; the update mixes the
        // old value with a node of the program.
        let init = match p.pools.get(&ty).and_then(|pool| {
            pool.iter().copied().find(|&n| {
                matches!(
                    p.b.p.nodes[n as usize].op,
                    Op::Const { .. } | Op::Param { .. }
                )
            })
        }) {
            Some(n) if a & 1 == 0 => n,
            _ => {
                let x = |k: usize| SPECIAL[(a as usize + k) % SPECIAL.len()];
                p.b.constant(match ty {
                    Type::Scalar => Value::Scalar(x(0)),
                    Type::Bool => Value::Bool(a & 2 == 0),
                    Type::Vec(n) => Value::Vec((0..n as usize).map(|k| x(3 * k)).collect()),
                })
            }
        };
        let other = p.pick(ty, b);
        let next = match ty {
            Type::Bool if a & 4 == 0 => p.b.binary(BinaryOp::Or, old, other),
            Type::Bool => p.b.binary(BinaryOp::And, old, other),
            _ if a & 4 == 0 => {
                p.b.binary(ARITH[(a as usize / 8) % ARITH.len()], old, other)
            }
            _ => {
                let cond = p.pick(Type::Bool, a);
                p.b.select(cond, old, other)
            }
        };
        p.b.state(&format!("s{i}"), old, init, next);
        // A term reads the state before and after its update.
        let (before, after) = match ty {
            Type::Bool => {
                let zero = p.b.scalar(0.0);
                let one = p.b.scalar(1.0);
                (p.b.select(old, one, zero), p.b.select(next, one, zero))
            }
            Type::Scalar => (old, next),
            Type::Vec(_) => (p.b.unary(UnaryOp::Sum, old), p.b.unary(UnaryOp::Sum, next)),
        };
        let both = p.b.binary(BinaryOp::Sub, after, before);
        p.b.term(&format!("state{i}"), both);
    }
    Ok(p.b.finish())
}
