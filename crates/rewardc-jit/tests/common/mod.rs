//! Shared helpers: a small IR builder that types nodes as the validator
//! does, owned input columns, and the differential check.

#![allow(dead_code, reason = "each test file uses a different subset")]

use rewardc_ir::{
    validate, Batch, BinaryOp, Column, Evaluation, Input, Node, NodeId, Op, Param, Program, Term,
    Type, UnaryOp, ValidProgram, Value, IR_VERSION,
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

    pub fn finish(self) -> ValidProgram {
        let json = self.p.to_json_pretty();
        validate(self.p).unwrap_or_else(|e| panic!("invalid test program: {e}\n{json}"))
    }
}

/// Owned data for one input column.
#[derive(Debug, Clone)]
pub enum Data {
    Scalar(Vec<f64>),
    Bool(Vec<u8>),
    Vec3(Vec<f64>),
}

impl Data {
    pub fn column(&self) -> Column<'_> {
        match self {
            Data::Scalar(v) => Column::Scalar(v),
            Data::Bool(v) => Column::Bool(v),
            Data::Vec3(v) => Column::Vec3(v),
        }
    }
}

pub fn batch(n: usize, data: &[Data]) -> Batch<'_> {
    Batch {
        n,
        columns: data.iter().map(Data::column).collect(),
    }
}

/// The axes_priority reward of `rewards/paper/axes_priority.reward`, as the
/// checker lowers it. Inputs: grip, achieved, goal (all vec3).
pub fn axes_priority() -> ValidProgram {
    let mut b = Builder::new("axes_priority");
    let grip = b.input("grip", Type::Vec3);
    let achieved = b.input("achieved", Type::Vec3);
    let goal = b.input("goal", Type::Vec3);
    let threshold = b.param("threshold", Value::Scalar(0.05));
    let weights = b.param("weights", Value::Vec3([10.0, 5.0, 1.0]));
    let diff = b.binary(BinaryOp::Sub, achieved, goal);
    let d = b.unary(UnaryOp::Norm, diff);
    let success = b.binary(BinaryOp::Lt, d, threshold);
    b.success(success);
    let zero = b.scalar(0.0);
    let minus_one = b.scalar(-1.0);
    let sparse = b.select(success, zero, minus_one);
    b.term("sparse", sparse);
    let off = b.binary(BinaryOp::Sub, grip, goal);
    let off = b.unary(UnaryOp::Abs, off);
    let weighted = b.binary(BinaryOp::Mul, weights, off);
    let sum = b.unary(UnaryOp::Sum, weighted);
    let axes = b.unary(UnaryOp::Neg, sum);
    b.term("axes", axes);
    b.finish()
}

/// Evaluates with both backends and asserts they agree bit for bit.
pub fn assert_same(program: &ValidProgram, params: &[f64], n: usize, data: &[Data]) -> Evaluation {
    let batch = batch(n, data);
    let want = rewardc_interp::evaluate(program, params, &batch).expect("interpreter accepts");
    let kernel = rewardc_jit::compile(program).expect("compiles");
    let got = kernel.evaluate(params, &batch).expect("JIT accepts");
    assert!(
        want.bit_eq(&got),
        "JIT differs from the interpreter\nprogram: {}\nparams: {params:?}\ninputs: {data:?}\n\
         interpreter: {want:?}\njit: {got:?}",
        program.program().to_json_pretty()
    );
    got
}
