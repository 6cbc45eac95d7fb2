//! Shared helpers: the IR builder and input columns of `rewardc-fuzzgen`
//! (shared with the fuzz targets), a hand-written program and the
//! differential check.

#![allow(dead_code, reason = "each test file uses a different subset")]

pub use rewardc_fuzzgen::ir::Builder;
pub use rewardc_fuzzgen::values::{batch, Data};
use rewardc_ir::{BinaryOp, Evaluation, Type, UnaryOp, ValidProgram, Value};

/// The axes_priority reward of `rewards/paper/axes_priority.reward`, as the
/// checker lowers it. Inputs: grip, achieved, goal (all vec3).
pub fn axes_priority() -> ValidProgram {
    let mut b = Builder::new("axes_priority");
    let grip = b.input("grip", Type::VEC3);
    let achieved = b.input("achieved", Type::VEC3);
    let goal = b.input("goal", Type::VEC3);
    let threshold = b.param("threshold", Value::Scalar(0.05));
    let weights = b.param("weights", Value::Vec(vec![10.0, 5.0, 1.0]));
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
