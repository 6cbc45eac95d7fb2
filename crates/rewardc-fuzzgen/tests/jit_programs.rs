//! Hand-written programs: the axes_priority shape, IEEE edge cases of each
//! operation, bool inputs and params, large batches, threads.

mod common;

use common::*;
use rewardc_ir::{ops, BinaryOp, NodeId, Type, UnaryOp, Value};

/// Values where IEEE arithmetic has its corner cases.
const EDGES: &[f64] = &[
    0.0,
    -0.0,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NAN,
    f64::MAX,
    f64::MIN,
    f64::MIN_POSITIVE,
    5e-324,
    -5e-324,
    1e300,
    -1e-300,
    1.0,
    -1.0,
    0.5,
    2.0,
    -8.0,
    1.0 / 3.0,
    0.05,
];

/// Every ordered pair of `EDGES`, as two scalar columns.
fn pairs() -> (usize, Vec<Data>) {
    let (a, b): (Vec<f64>, Vec<f64>) = EDGES
        .iter()
        .flat_map(|&a| EDGES.iter().map(move |&b| (a, b)))
        .unzip();
    (a.len(), vec![Data::Scalar(a), Data::Scalar(b)])
}

/// A program over scalar inputs `a`, `b` with one term per `make`.
fn two_scalars(make: &[fn(&mut Builder, NodeId, NodeId) -> NodeId]) -> rewardc_ir::ValidProgram {
    let mut b = Builder::new("edges");
    let x = b.input("a", Type::Scalar);
    let y = b.input("b", Type::Scalar);
    for (k, f) in make.iter().enumerate() {
        let t = f(&mut b, x, y);
        b.term(&format!("t{k}"), t);
    }
    b.finish()
}

fn bits(xs: &[f64]) -> Vec<u64> {
    xs.iter()
        .map(|x| {
            if x.is_nan() {
                f64::NAN.to_bits()
            } else {
                x.to_bits()
            }
        })
        .collect()
}

#[test]
fn axes_priority_matches_the_interpreter() {
    let program = axes_priority();
    let params = program.default_params();
    for n in [0usize, 1, 2, 3, 7, 8, 33, 256] {
        let vec3 = |seed: f64| {
            Data::Vec(
                3,
                (0..3 * n)
                    .map(|k| ((k as f64 + seed) * 0.37).sin())
                    .collect(),
            )
        };
        assert_same(&program, &params, n, &[vec3(0.0), vec3(1.0), vec3(2.0)]);
        // Edge values in every lane position of the stored rows.
        let edges = |skip: usize| {
            Data::Vec(
                3,
                (0..3 * n)
                    .map(|k| EDGES[(k * 7 + skip) % EDGES.len()])
                    .collect(),
            )
        };
        assert_same(&program, &params, n, &[edges(0), edges(3), edges(5)]);
    }
}

#[test]
fn axes_priority_values() {
    let program = axes_priority();
    let params = program.default_params();
    // At the goal: success, sparse 0, axes -0 (a negated +0 sum); the total
    // is 0 + -0 = +0. Off the goal by (0.1, 0.2, 0.3): 10*0.1 + 5*0.2 + 0.3.
    let grip = Data::Vec(3, vec![1.0, 2.0, 3.0, 1.1, 2.2, 3.3]);
    let achieved = Data::Vec(3, vec![1.0, 2.0, 3.0, 0.0, 0.0, 0.0]);
    let goal = Data::Vec(3, vec![1.0, 2.0, 3.0, 1.0, 2.0, 3.0]);
    let ev = assert_same(&program, &params, 2, &[grip, achieved, goal]);
    assert_eq!(ev.success, Some(vec![1, 0]));
    assert_eq!(bits(&ev.terms[0]), bits(&[0.0, -1.0]));
    assert_eq!(ev.terms[1][0].to_bits(), (-0.0f64).to_bits());
    assert_eq!(ev.total[0].to_bits(), 0.0f64.to_bits());
    let axes = -((10.0 * (1.1f64 - 1.0).abs() + 5.0 * (2.2f64 - 2.0).abs()) + (3.3f64 - 3.0).abs());
    assert_eq!(ev.terms[1][1].to_bits(), axes.to_bits());
    assert_eq!(ev.total[1].to_bits(), (-1.0 + axes).to_bits());
}

#[test]
fn params_change_without_recompiling() {
    let program = axes_priority();
    let kernel = rewardc_jit::compile(&program).unwrap();
    let n = 9;
    let col = |s: f64| Data::Vec(3, (0..3 * n).map(|k| (k as f64 * s).cos()).collect());
    let data = [col(0.3), col(0.5), col(0.7)];
    let batch = batch(n, &data);
    for params in [
        program.default_params(),
        vec![0.7, 1.0, -2.0, f64::NAN],
        vec![f64::INFINITY, -0.0, 0.0, 1e300],
    ] {
        let want = rewardc_interp::evaluate(&program, &params, &batch).unwrap();
        let got = kernel.evaluate(&params, &batch).unwrap();
        assert!(want.bit_eq(&got), "params {params:?}");
    }
}

#[test]
fn min_max_order_zeros_and_propagate_nan() {
    let program = two_scalars(&[
        |b, x, y| b.binary(BinaryOp::Min, x, y),
        |b, x, y| b.binary(BinaryOp::Max, x, y),
    ]);
    let (n, data) = pairs();
    let ev = assert_same(&program, &[], n, &data);
    let (Data::Scalar(a), Data::Scalar(b)) = (&data[0], &data[1]) else {
        unreachable!()
    };
    let min: Vec<f64> = a.iter().zip(b).map(|(&a, &b)| ops::min(a, b)).collect();
    let max: Vec<f64> = a.iter().zip(b).map(|(&a, &b)| ops::max(a, b)).collect();
    assert_eq!(bits(&ev.terms[0]), bits(&min));
    assert_eq!(bits(&ev.terms[1]), bits(&max));
    // The cases that distinguish IEEE minimum/maximum from x86 minpd/maxpd.
    let row = |x: f64, y: f64| {
        a.iter()
            .zip(b)
            .position(|(a, b)| a.to_bits() == x.to_bits() && b.to_bits() == y.to_bits())
            .unwrap()
    };
    assert!(ev.terms[0][row(0.0, -0.0)].is_sign_negative());
    assert!(ev.terms[0][row(-0.0, 0.0)].is_sign_negative());
    assert!(ev.terms[1][row(0.0, -0.0)].is_sign_positive());
    assert!(ev.terms[1][row(-0.0, 0.0)].is_sign_positive());
    assert!(ev.terms[0][row(1.0, f64::NAN)].is_nan() && ev.terms[0][row(f64::NAN, 1.0)].is_nan());
    assert!(ev.terms[1][row(1.0, f64::NAN)].is_nan() && ev.terms[1][row(f64::NAN, 1.0)].is_nan());
}

/// Clamping to constants (the one-instruction path for a bound that is
/// neither NaN nor zero, the IEEE sequence otherwise): every edge value
/// against every edge value as a bound, on both sides, against `ops`. The
/// bounds also come negated up to six times (`clamp(x, -1, 1)` lowers `-1`
/// to `neg 1`).
#[test]
fn min_max_with_constant_bounds() {
    let mut b = Builder::new("constant_bounds");
    let x = b.input("x", Type::Scalar);
    let mut want: Vec<Box<dyn Fn(f64) -> f64>> = Vec::new();
    for (k, &c) in EDGES.iter().enumerate() {
        for negations in 0..=6 {
            let mut bound = b.scalar(c);
            let mut value = c;
            for _ in 0..negations {
                bound = b.unary(UnaryOp::Neg, bound);
                value = -value;
            }
            let lo = b.binary(BinaryOp::Max, x, bound);
            let hi = b.binary(BinaryOp::Min, bound, x);
            b.term(&format!("max{k}_{negations}"), lo);
            b.term(&format!("min{k}_{negations}"), hi);
            want.push(Box::new(move |v| ops::max(v, value)));
            want.push(Box::new(move |v| ops::min(value, v)));
        }
    }
    let program = b.finish();
    let xs: Vec<f64> = EDGES.iter().flat_map(|&e| [e, -e]).collect();
    let ev = assert_same(&program, &[], xs.len(), &[Data::Scalar(xs.clone())]);
    for (t, f) in want.iter().enumerate() {
        let expected: Vec<f64> = xs.iter().map(|&v| f(v)).collect();
        assert_eq!(bits(&ev.terms[t]), bits(&expected), "term {t}");
    }
}

#[test]
fn vec3_min_max_and_broadcasting() {
    // clamp(v, lo, hi) = min(max(v, lo), hi) on stored rows, against
    // loop-invariant vec3 and per-row scalar bounds.
    let mut b = Builder::new("clamp");
    let v = b.input("v", Type::VEC3);
    let s = b.input("s", Type::Scalar);
    let lo = b.param("lo", Value::Vec(vec![-0.0, 0.0, f64::NAN]));
    let hi = b.constant(Value::Vec(vec![0.0, -0.0, 1.0]));
    let clamped = b.binary(BinaryOp::Max, v, lo);
    let clamped = b.binary(BinaryOp::Min, clamped, hi);
    let sum = b.unary(UnaryOp::Sum, clamped);
    b.term("uniform_bounds", sum);
    let c2 = b.binary(BinaryOp::Max, s, v);
    let c2 = b.binary(BinaryOp::Min, c2, s);
    let n1 = b.unary(UnaryOp::Norm1, c2);
    b.term("row_bounds", n1);
    for axis in 0..3 {
        let c = b.component(c2, axis);
        b.term(&format!("axis{axis}"), c);
    }
    let program = b.finish();
    for n in [1usize, 2, 5, 19] {
        let v = Data::Vec(
            3,
            (0..3 * n).map(|k| EDGES[(k * 5) % EDGES.len()]).collect(),
        );
        let s = Data::Scalar((0..n).map(|k| EDGES[(k * 3 + 1) % EDGES.len()]).collect());
        assert_same(&program, &program.default_params(), n, &[v, s]);
    }
}

#[test]
fn step_and_comparisons_with_nan() {
    let program = two_scalars(&[
        |b, x, _| b.unary(UnaryOp::Step, x),
        |b, x, y| {
            let c = b.binary(BinaryOp::Ne, x, y);
            let (one, zero) = (b.scalar(1.0), b.scalar(0.0));
            b.select(c, one, zero)
        },
        |b, x, y| {
            let lt = b.binary(BinaryOp::Lt, x, y);
            let le = b.binary(BinaryOp::Le, x, y);
            let gt = b.binary(BinaryOp::Gt, x, y);
            let ge = b.binary(BinaryOp::Ge, x, y);
            let eq = b.binary(BinaryOp::Eq, x, y);
            // Encode the five outcomes in one number: 1 + 2 + 4 + 8 + 16.
            let mut acc = b.scalar(0.0);
            for (k, c) in [lt, le, gt, ge, eq].into_iter().enumerate() {
                let (w, zero) = (b.scalar((1 << k) as f64), b.scalar(0.0));
                let v = b.select(c, w, zero);
                acc = b.binary(BinaryOp::Add, acc, v);
            }
            acc
        },
    ]);
    let (n, data) = pairs();
    let ev = assert_same(&program, &[], n, &data);
    let (Data::Scalar(a), Data::Scalar(b)) = (&data[0], &data[1]) else {
        unreachable!()
    };
    for (i, (&a, &b)) in a.iter().zip(b).enumerate() {
        assert_eq!(
            ev.terms[0][i].to_bits(),
            ops::step(a).to_bits(),
            "step({a})"
        );
        let ne = ops::compare(BinaryOp::Ne, a, b);
        assert_eq!(ev.terms[1][i], if ne { 1.0 } else { 0.0 }, "{a} != {b}");
        if a.is_nan() || b.is_nan() {
            assert_eq!(ev.terms[1][i], 0.0);
            assert_eq!(ev.terms[2][i], 0.0, "every comparison with NaN is false");
        }
    }
    assert_eq!(ev.terms[0][0].to_bits(), 0.0f64.to_bits(), "step(0) is +0");
}

#[test]
fn pow_and_transcendentals_use_the_shared_libm() {
    let program = two_scalars(&[
        |b, x, y| b.binary(BinaryOp::Pow, x, y),
        |b, x, _| b.unary(UnaryOp::Exp, x),
        |b, x, _| b.unary(UnaryOp::Log, x),
        |b, x, _| b.unary(UnaryOp::Tanh, x),
        |b, x, _| b.unary(UnaryOp::Sqrt, x),
    ]);
    let (n, data) = pairs();
    let ev = assert_same(&program, &[], n, &data);
    let (Data::Scalar(a), Data::Scalar(b)) = (&data[0], &data[1]) else {
        unreachable!()
    };
    for (i, (&a, &b)) in a.iter().zip(b).enumerate() {
        let want = [
            ops::pow(a, b),
            ops::exp(a),
            ops::log(a),
            ops::tanh(a),
            a.sqrt(),
        ];
        for (k, w) in want.iter().enumerate() {
            assert_eq!(
                bits(&[ev.terms[k][i]]),
                bits(&[*w]),
                "term {k} of ({a}, {b})"
            );
        }
    }
    // A few famous ones.
    let pow = |x: f64, y: f64| {
        let i = a
            .iter()
            .zip(b)
            .position(|(a, b)| a.to_bits() == x.to_bits() && b.to_bits() == y.to_bits())
            .unwrap();
        ev.terms[0][i]
    };
    assert_eq!(pow(0.0, -1.0), f64::INFINITY);
    assert_eq!(pow(-0.0, -1.0), f64::NEG_INFINITY);
    assert!(pow(-8.0, 1.0 / 3.0).is_nan());
    assert_eq!(pow(f64::NAN, 0.0), 1.0);
    assert_eq!(pow(1.0, f64::NAN), 1.0);
    assert_eq!(pow(f64::NEG_INFINITY, -1.0).to_bits(), (-0.0f64).to_bits());
}

#[test]
fn transcendentals_on_loop_invariant_and_vec3_values() {
    // exp of a param is computed once, before the loop; log of a vec3 input
    // per lane of the stored rows; tanh of a per-row scalar spread over them.
    let mut b = Builder::new("invariant");
    let v = b.input("v", Type::VEC3);
    let s = b.input("s", Type::Scalar);
    let k = b.param("k", Value::Scalar(0.5));
    let ek = b.unary(UnaryOp::Exp, k);
    let lv = b.unary(UnaryOp::Log, v);
    let ts = b.unary(UnaryOp::Tanh, s);
    let scaled = b.binary(BinaryOp::Mul, lv, ts);
    let scaled = b.binary(BinaryOp::Mul, scaled, ek);
    let d = b.binary(BinaryOp::Dot, scaled, v);
    b.term("dot", d);
    let pk = b.binary(BinaryOp::Pow, ek, k);
    b.term("uniform", pk);
    let program = b.finish();
    for n in [0usize, 1, 4, 7] {
        let v = Data::Vec(
            3,
            (0..3 * n)
                .map(|k| EDGES[(k * 11 + 2) % EDGES.len()])
                .collect(),
        );
        let s = Data::Scalar((0..n).map(|k| k as f64 - 2.5).collect());
        for params in [vec![0.5], vec![f64::NAN], vec![-1e300]] {
            assert_same(&program, &params, n, &[v.clone(), s.clone()]);
        }
    }
}

#[test]
fn the_total_starts_from_the_first_term() {
    // -0 + -0 is -0; a sum starting from +0 would give +0.
    let mut b = Builder::new("zeros");
    let x = b.input("x", Type::Scalar);
    let neg = b.unary(UnaryOp::Neg, x);
    b.term("a", neg);
    b.term("b", neg);
    let program = b.finish();
    let ev = assert_same(&program, &[], 3, &[Data::Scalar(vec![0.0, -0.0, f64::NAN])]);
    assert_eq!(ev.total[0].to_bits(), (-0.0f64).to_bits());
    assert_eq!(ev.total[1].to_bits(), 0.0f64.to_bits());
    assert!(ev.total[2].is_nan());
}

#[test]
fn bool_inputs_and_params() {
    let mut b = Builder::new("bools");
    let flag = b.input("flag", Type::Bool);
    let x = b.input("x", Type::Scalar);
    let on = b.param("on", Value::Bool(true));
    let both = b.binary(BinaryOp::And, flag, on);
    let either = b.binary(BinaryOp::Or, flag, on);
    let not = b.unary(UnaryOp::Not, either);
    let neg = b.unary(UnaryOp::Neg, x);
    let t = b.select(both, x, neg);
    b.term("t", t);
    let zero = b.scalar(0.0);
    let positive = b.binary(BinaryOp::Gt, x, zero);
    let pick = b.select(not, positive, flag);
    b.success(pick);
    let program = b.finish();
    let n = 12;
    let flags = Data::Bool(vec![0, 1, 2, 255, 0, 0, 128, 1, 0, 7, 0, 1]);
    let xs = Data::Scalar((0..n).map(|k| k as f64 - 5.5).collect());
    // A bool param is true when its f64 is != 0.0, NaN included.
    for on in [0.0, 1.0, -0.0, f64::NAN, 0.5, -1e-300] {
        assert_same(&program, &[on], n, &[flags.clone(), xs.clone()]);
    }
}

#[test]
fn constant_programs_and_selects_of_every_type() {
    let mut b = Builder::new("constant");
    let c = b.constant(Value::Bool(false));
    let u = b.constant(Value::Vec(vec![1.0, -0.0, f64::NAN]));
    let w = b.constant(Value::Vec(vec![f64::INFINITY, 2.0, 3.0]));
    let v = b.input("v", Type::VEC3);
    let cond = b.input("c", Type::Bool);
    let picked = b.select(c, u, w); // loop-invariant
    let s = b.unary(UnaryOp::Sum, picked);
    b.term("constant", s);
    let rows = b.select(cond, v, u); // stored rows against an invariant vec3
    let n = b.unary(UnaryOp::Norm, rows);
    b.term("rows", n);
    let mixed = b.make_vec3(n, s, n);
    let per_axis = b.select(cond, mixed, v); // per-axis against stored rows
    let d = b.binary(BinaryOp::Dot, per_axis, rows);
    b.term("mixed", d);
    let inner = b.select(cond, c, cond);
    let nested = b.select(inner, per_axis, rows);
    let e = b.unary(UnaryOp::Norm1, nested);
    b.term("nested", e);
    b.success(inner);
    let program = b.finish();
    for n in [0usize, 1, 2, 3, 6, 11] {
        let v = Data::Vec(
            3,
            (0..3 * n)
                .map(|k| EDGES[(k * 13 + 4) % EDGES.len()])
                .collect(),
        );
        let c = Data::Bool((0..n).map(|k| (k % 3 == 1) as u8).collect());
        assert_same(&program, &[], n, &[v, c]);
    }
}

#[test]
fn a_million_rows() {
    let program = axes_priority();
    let n = 1_000_001; // odd: the last row goes through the tail
    let col = |s: f64| {
        Data::Vec(
            3,
            (0..3 * n).map(|k| ((k as f64) * s).sin() * 0.1).collect(),
        )
    };
    let ev = assert_same(
        &program,
        &program.default_params(),
        n,
        &[col(0.37), col(0.11), col(0.13)],
    );
    assert!(ev.success.unwrap().contains(&1));
}

#[test]
fn one_kernel_from_many_threads() {
    let program = axes_priority();
    let kernel = rewardc_jit::compile(&program).unwrap();
    let params = program.default_params();
    std::thread::scope(|scope| {
        for t in 0..4 {
            let (kernel, program, params) = (&kernel, &program, &params);
            scope.spawn(move || {
                for round in 0..20 {
                    let n = 50 + t * 7 + round;
                    let col = |s: f64| {
                        Data::Vec(
                            3,
                            (0..3 * n)
                                .map(|k| (k as f64 * s + t as f64).sin())
                                .collect(),
                        )
                    };
                    let data = [col(0.3), col(0.2), col(0.1)];
                    let batch = batch(n, &data);
                    let want = rewardc_interp::evaluate(program, params, &batch).unwrap();
                    let got = kernel.evaluate(params, &batch).unwrap();
                    assert!(want.bit_eq(&got));
                }
            });
        }
    });
}

#[test]
fn kernels_outlive_nothing_they_need() {
    // A kernel keeps its own copy of the program and its code; compiling
    // and dropping many must neither leak mappings nor disturb the others.
    let program = axes_priority();
    let keep = rewardc_jit::compile(&program).unwrap();
    for _ in 0..200 {
        drop(rewardc_jit::compile(&program).unwrap());
    }
    assert_eq!(keep.program(), &program);
    let data = [
        Data::Vec(3, vec![0.0; 9]),
        Data::Vec(3, vec![0.0; 9]),
        Data::Vec(3, vec![1.0; 9]),
    ];
    let ev = keep
        .evaluate(&program.default_params(), &batch(3, &data))
        .unwrap();
    assert_eq!(ev.success, Some(vec![0, 0, 0]));
}

/// Reductions over wide vectors (9 and 16 components: two-row blocks that
/// straddle registers, and whole ones): every reduction on stored rows, on
/// a scalar broadcast over them and against a loop-invariant vector, with
/// a negated clamp bound, for 0 to 13 rows and more.
#[test]
fn wide_reductions() {
    let mut b = Builder::new("wide");
    let v = b.input("v", Type::Vec(9));
    let w = b.input("w", Type::Vec(16));
    let s = b.input("s", Type::Scalar);
    let weights = b.param(
        "weights",
        Value::Vec((0..9).map(|k| EDGES[(k * 7) % EDGES.len()]).collect()),
    );
    for (name, op) in [
        ("sum", UnaryOp::Sum),
        ("mean", UnaryOp::Mean),
        ("max", UnaryOp::MaxOf),
        ("min", UnaryOp::MinOf),
        ("norm", UnaryOp::Norm),
        ("norm1", UnaryOp::Norm1),
        ("norm_inf", UnaryOp::NormInf),
    ] {
        let r = b.unary(op, v);
        b.term(name, r);
        // Per-component form: a scalar broadcast over the stored rows.
        let scaled = b.binary(BinaryOp::Mul, w, s);
        let r = b.unary(op, scaled);
        b.term(&format!("{name}_scaled"), r);
    }
    let d = b.binary(BinaryOp::Dot, v, v);
    b.term("dot", d);
    let d = b.binary(BinaryOp::Dot, v, weights);
    b.term("dot_weights", d);
    let one = b.scalar(1.0);
    let minus_one = b.unary(UnaryOp::Neg, one);
    let clamped = b.binary(BinaryOp::Max, w, minus_one);
    let clamped = b.binary(BinaryOp::Min, clamped, one);
    let squares = b.binary(BinaryOp::Mul, clamped, clamped);
    let contact = b.unary(UnaryOp::Sum, squares);
    b.term("contact", contact);
    let first = b.component(v, 0);
    let plain = b.binary(BinaryOp::Add, first, s);
    b.term("plain", plain);
    let zero = b.scalar(0.0);
    let positive = b.binary(BinaryOp::Gt, contact, zero);
    b.success(positive);
    let program = b.finish();
    let params = program.default_params();
    for n in (0..=13).chain([33, 67]) {
        let v = Data::Vec(
            9,
            (0..9 * n)
                .map(|k| EDGES[(k * 5 + 3) % EDGES.len()])
                .collect(),
        );
        let w = Data::Vec(
            16,
            (0..16 * n)
                .map(|k| EDGES[(k * 11 + 1) % EDGES.len()])
                .collect(),
        );
        let s = Data::Scalar((0..n).map(|k| EDGES[(k * 3) % EDGES.len()]).collect());
        assert_same(&program, &params, n, &[v, w, s]);
    }
}
