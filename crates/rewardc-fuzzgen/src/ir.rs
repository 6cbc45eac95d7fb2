//! Well-typed IR programs: a node-by-node [`Builder`] that types nodes as
//! the validator does, and [`program`], which draws a random program from
//! it (every op kind, every unary and binary op, scalar/vec3 broadcasting,
//! nested selects, bool inputs and params, several terms, with or without
//! success).

use crate::values::SPECIAL;
use arbitrary::{Result, Unstructured};
use rewardc_ir::{
    validate, BinaryOp, Input, Node, NodeId, Op, Param, Program, Term, Type, UnaryOp, ValidProgram,
    Value, IR_VERSION,
};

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
        let value = self.constant(default);
        self.p.params.push(Param {
            name: name.into(),
            ty: default.ty(),
            default,
            value,
        });
        let index = (self.p.params.len() - 1) as u32;
        self.push(default.ty(), Op::Param { index })
    }

    pub fn constant(&mut self, value: Value) -> NodeId {
        self.push(value.ty(), Op::Const { value })
    }

    pub fn scalar(&mut self, x: f64) -> NodeId {
        self.constant(Value::Scalar(x))
    }

    pub fn unary(&mut self, op: UnaryOp, arg: NodeId) -> NodeId {
        let ty = match op {
            UnaryOp::Norm | UnaryOp::Norm1 | UnaryOp::Sum => Type::Scalar,
            _ => self.ty(arg),
        };
        self.push(ty, Op::Unary { op, arg })
    }

    pub fn binary(&mut self, op: BinaryOp, lhs: NodeId, rhs: NodeId) -> NodeId {
        let ty = if op.is_arithmetic() {
            if self.ty(lhs) == Type::Vec3 || self.ty(rhs) == Type::Vec3 {
                Type::Vec3
            } else {
                Type::Scalar
            }
        } else if op.is_comparison() || matches!(op, BinaryOp::And | BinaryOp::Or) {
            Type::Bool
        } else {
            Type::Scalar
        };
        self.push(ty, Op::Binary { op, lhs, rhs })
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

    pub fn component(&mut self, arg: NodeId, axis: u8) -> NodeId {
        self.push(Type::Scalar, Op::Component { arg, axis })
    }

    pub fn make_vec3(&mut self, x: NodeId, y: NodeId, z: NodeId) -> NodeId {
        self.push(Type::Vec3, Op::MakeVec3 { x, y, z })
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
    scalar: Vec<NodeId>,
    bool: Vec<NodeId>,
    vec3: Vec<NodeId>,
}

impl Pools {
    fn add(&mut self, id: NodeId) -> NodeId {
        match self.b.ty(id) {
            Type::Scalar => self.scalar.push(id),
            Type::Bool => self.bool.push(id),
            Type::Vec3 => self.vec3.push(id),
        }
        id
    }

    /// A node of type `ty`, mostly one of the last few (so chains get deep);
    /// a new constant if there is none yet.
    fn pick(&mut self, ty: Type, r: u16) -> NodeId {
        let pool = match ty {
            Type::Scalar => &self.scalar,
            Type::Bool => &self.bool,
            Type::Vec3 => &self.vec3,
        };
        if pool.is_empty() {
            let x = |k: u16| SPECIAL[(r as usize + k as usize) % SPECIAL.len()];
            let value = match ty {
                Type::Scalar => Value::Scalar(x(0)),
                Type::Bool => Value::Bool(r & 1 == 0),
                Type::Vec3 => Value::Vec3([x(0), x(7), x(13)]),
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

    fn numeric(&mut self, vec3: bool, r: u16) -> NodeId {
        self.pick(if vec3 { Type::Vec3 } else { Type::Scalar }, r)
    }
}

const UNARY: &[UnaryOp] = &[
    UnaryOp::Neg,
    UnaryOp::Abs,
    UnaryOp::Sqrt,
    UnaryOp::Exp,
    UnaryOp::Log,
    UnaryOp::Tanh,
    UnaryOp::Step,
];
const ARITH: &[BinaryOp] = &[
    BinaryOp::Add,
    BinaryOp::Sub,
    BinaryOp::Mul,
    BinaryOp::Div,
    BinaryOp::Min,
    BinaryOp::Max,
];
const COMPARE: &[BinaryOp] = &[
    BinaryOp::Lt,
    BinaryOp::Le,
    BinaryOp::Gt,
    BinaryOp::Ge,
    BinaryOp::Eq,
    BinaryOp::Ne,
];
const REDUCE: &[UnaryOp] = &[UnaryOp::Norm, UnaryOp::Norm1, UnaryOp::Sum];
const TYPES: [Type; 3] = [Type::Scalar, Type::Bool, Type::Vec3];

/// A random well-typed program of at most `max_steps` nodes past its
/// inputs and params.
pub fn program(u: &mut Unstructured<'_>, max_steps: usize) -> Result<ValidProgram> {
    let mut p = Pools {
        b: Builder::new("generated"),
        scalar: vec![],
        bool: vec![],
        vec3: vec![],
    };
    for i in 0..u.int_in_range(0..=4)? {
        let id = p.b.input(&format!("in{i}"), *u.choose(&TYPES)?);
        p.add(id);
    }
    for i in 0..u.int_in_range(0..=3)? {
        let v = [
            crate::values::number(u)?,
            crate::values::number(u)?,
            crate::values::number(u)?,
        ];
        let default = match u.choose(&TYPES)? {
            Type::Scalar => Value::Scalar(v[0]),
            Type::Bool => Value::Bool(v[0] < 0.5),
            Type::Vec3 => Value::Vec3(v),
        };
        let id = p.b.param(&format!("p{i}"), default);
        p.add(id);
    }
    let steps = u.int_in_range(1..=max_steps.max(1))?;
    for _ in 0..steps {
        let (kind, k): (u8, u8) = (u.arbitrary()?, u.arbitrary()?);
        let (a, b, c): (u16, u16, u16) = (u.arbitrary()?, u.arbitrary()?, u.arbitrary()?);
        let k = k as usize;
        let id = match kind % 12 {
            0 => {
                let x = p.numeric(k & 16 != 0, a);
                p.b.unary(UNARY[k % UNARY.len()], x)
            }
            1 => {
                let x = p.pick(Type::Bool, a);
                p.b.unary(UnaryOp::Not, x)
            }
            2 => {
                let x = p.pick(Type::Vec3, a);
                p.b.unary(REDUCE[k % REDUCE.len()], x)
            }
            // Arithmetic is the bulk of real rewards: two kinds of twelve.
            3 | 4 => {
                let shape = k / ARITH.len();
                let x = p.numeric(shape & 1 != 0, a);
                let y = p.numeric(shape & 2 != 0, b);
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
                let (x, y) = (p.pick(Type::Vec3, a), p.pick(Type::Vec3, b));
                p.b.binary(BinaryOp::Dot, x, y)
            }
            9 => {
                let ty = TYPES[k % 3];
                let cond = p.pick(Type::Bool, c);
                let (x, y) = (p.pick(ty, a), p.pick(ty, b));
                p.b.select(cond, x, y)
            }
            10 => {
                if k & 1 == 0 {
                    let x = p.pick(Type::Vec3, a);
                    p.b.component(x, (k / 2 % 3) as u8)
                } else {
                    let x = p.pick(Type::Scalar, a);
                    let y = p.pick(Type::Scalar, b);
                    let z = p.pick(Type::Scalar, c);
                    p.b.make_vec3(x, y, z)
                }
            }
            _ => {
                let x = |r: u16| SPECIAL[r as usize % SPECIAL.len()];
                let value = match k % 3 {
                    0 => Value::Scalar(x(a)),
                    1 => Value::Bool(a % 2 == 0),
                    _ => Value::Vec3([x(a), x(b), x(c)]),
                };
                p.b.constant(value)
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
    Ok(p.b.finish())
}
