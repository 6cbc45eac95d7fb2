//! The language's semantics end to end (source to values), on every backend,
//! with expected values worked out by hand from the spec.

use proptest::prelude::*;
use rewardc::ir::{Batch, Column};
use rewardc::{Backend, Reward};

/// Evaluates the single term `t` of a program with one scalar input `x`.
fn eval_scalar(expr: &str, xs: &[f64]) -> Vec<Vec<f64>> {
    let src = format!("reward r\ninput x: scalar\nparam p = 2\nterm t = {expr}\n");
    let compiled = rewardc::compile("t.reward", &src).unwrap_or_else(|f| panic!("{}", f.render()));
    Backend::ALL
        .iter()
        .map(|b| {
            let reward = Reward::new(compiled.program().clone(), *b).unwrap();
            let batch = Batch {
                n: xs.len(),
                columns: vec![Column::Scalar(xs)],
            };
            reward.evaluate(&batch).unwrap().terms.remove(0)
        })
        .collect()
}

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

#[track_caller]
fn check(expr: &str, x: f64, want: f64) {
    for got in eval_scalar(expr, &[x]) {
        assert!(
            same(got[0], want),
            "{expr} at x = {x}: got {}, want {want}",
            got[0]
        );
    }
}

#[test]
fn precedence() {
    check("-x ^ 2", 3.0, -9.0);
    check("x ^ -2", 2.0, 0.25);
    check("2 ^ 3 ^ 2", 0.0, 512.0);
    check("x - 1 - 1", 5.0, 3.0);
    check("x / 2 * 4", 8.0, 16.0);
    check("1 + x * 3", 2.0, 7.0);
}

#[test]
fn nan_and_signed_zero() {
    check("min(x, 1)", f64::NAN, f64::NAN);
    check("max(1, x)", f64::NAN, f64::NAN);
    check("min(x, 0)", -0.0, -0.0);
    check("min(0, x)", -0.0, -0.0);
    check("max(x, 0)", -0.0, 0.0);
    check("step(x)", f64::NAN, 0.0);
    check("step(x)", 0.0, 0.0);
    check("step(x)", 5e-324, 1.0);
    check("if x < 1 then 1 else 0", f64::NAN, 0.0);
    check("if x != 1 then 1 else 0", f64::NAN, 0.0);
    check("if x == x then 1 else 0", f64::NAN, 0.0);
    check("1 / x", 0.0, f64::INFINITY);
    check("1 / x", -0.0, f64::NEG_INFINITY);
    check("x / x", 0.0, f64::NAN);
    check("sqrt(x)", -1.0, f64::NAN);
    check("log(x)", 0.0, f64::NEG_INFINITY);
    check("clamp(x, -1, 1)", f64::NAN, f64::NAN);
    check("clamp(x, -1, 1)", 7.0, 1.0);
    check("abs(x)", -0.0, 0.0);
}

#[test]
fn total_sums_terms_from_the_first() {
    let src = "reward r\ninput x: scalar\nterm a = x\nterm b = x * 2\nterm c = -x\n";
    let compiled = rewardc::compile("t.reward", src).unwrap();
    for b in Backend::ALL {
        let reward = Reward::new(compiled.program().clone(), *b).unwrap();
        let xs = [-0.0, 1.0, f64::INFINITY];
        let ev = reward
            .evaluate(&Batch {
                n: 3,
                columns: vec![Column::Scalar(&xs)],
            })
            .unwrap();
        // -0 + -0 + 0 = 0 ... starting from the first term keeps -0 + -0 = -0, then + 0.0 → 0.
        assert!(same(ev.total[0], ((-0.0f64) + (-0.0)) + 0.0));
        assert_eq!(ev.total[1], 2.0);
        assert!(ev.total[2].is_nan()); // inf + inf - inf
    }
}

#[test]
fn params_follow_overrides_of_the_params_they_use() {
    let src = "reward r\ninput x: scalar\nparam a = 2\nparam b = a * 3\nterm t = x * b\n";
    let compiled = rewardc::compile("t.reward", src).unwrap();
    let reward = Reward::new(compiled.program().clone(), Backend::Interp).unwrap();
    let xs = [1.0];
    let batch = Batch {
        n: 1,
        columns: vec![Column::Scalar(&xs)],
    };
    assert_eq!(reward.evaluate(&batch).unwrap().total, vec![6.0]);
    let r2 = reward
        .with_params(&[("a".into(), rewardc::ir::Value::Scalar(5.0))])
        .unwrap();
    assert_eq!(r2.evaluate(&batch).unwrap().total, vec![15.0]);
    let r3 = r2
        .with_params(&[("b".into(), rewardc::ir::Value::Scalar(1.0))])
        .unwrap();
    assert_eq!(r3.evaluate(&batch).unwrap().total, vec![1.0]);
    assert!(reward
        .with_params(&[("c".into(), rewardc::ir::Value::Scalar(1.0))])
        .is_err());
    assert!(reward
        .with_params(&[("a".into(), rewardc::ir::Value::Bool(true))])
        .is_err());
}

#[test]
fn wrong_batches_are_errors() {
    let compiled =
        rewardc::compile("t.reward", "reward r\ninput v: vec3\nterm t = sum(v)\n").unwrap();
    let reward = Reward::new(compiled.program().clone(), Backend::Interp).unwrap();
    let lanes = [1.0, 2.0];
    assert!(reward
        .evaluate(&Batch {
            n: 1,
            columns: vec![Column::Vec(3, &lanes)]
        })
        .is_err());
    assert!(reward
        .evaluate(&Batch {
            n: 1,
            columns: vec![Column::Scalar(&lanes[..1])]
        })
        .is_err());
    assert!(reward
        .evaluate(&Batch {
            n: 0,
            columns: vec![]
        })
        .is_err());
    assert_eq!(
        reward
            .evaluate(&Batch {
                n: 0,
                columns: vec![Column::Vec(3, &[])]
            })
            .unwrap()
            .total
            .len(),
        0
    );
}

const TOKENS: &[&str] = &[
    "input ",
    "param ",
    "let ",
    "success ",
    "term ",
    "x",
    "y",
    "v",
    ": ",
    "vec3",
    "scalar",
    "bool",
    " in ",
    " .. ",
    " from ",
    "observation[0:3]",
    "desired_goal",
    "=",
    " = ",
    "(",
    ")",
    ",",
    "+",
    "-",
    "*",
    "/",
    "^",
    "<",
    "==",
    " and ",
    " not ",
    "if ",
    " then ",
    " else ",
    ".x",
    "1",
    "0.5",
    "true",
    "abs(",
    "dist(",
    "clamp(",
    "min(",
    "norm(",
    "vec3(",
    "step(",
    "\n",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 1500, ..ProptestConfig::default() })]

    /// Parse and check never panic, and whatever compiles evaluates.
    #[test]
    fn the_front_end_never_panics(body in prop::collection::vec(prop::sample::select(TOKENS), 0..50)) {
        let src = format!("reward r\ninput v: vec3\ninput x: scalar\n{}", body.concat());
        if let Ok(c) = rewardc::compile("p.reward", &src) {
            let reward = Reward::new(c.program().clone(), Backend::Jit).unwrap();
            let p = reward.program().program();
            let (v, x) = ([0.5, -1.0, f64::NAN], [2.0]);
            let columns = p.inputs.iter().map(|i| match i.ty {
                rewardc::ir::Type::Vec(w) => Column::Vec(w, &v),
                rewardc::ir::Type::Scalar => Column::Scalar(&x),
                rewardc::ir::Type::Bool => Column::Bool(&[1]),
            }).collect();
            let batch = Batch { n: 1, columns };
            prop_assert!(reward.evaluate(&batch).is_ok());
        }
    }
}

/// An override must keep `tolerance` in dm_control's domain, as the
/// checker requires of the declared values.
#[test]
fn an_override_that_breaks_a_tolerance_is_rejected() {
    let src = "reward t\ninput x: scalar\nparam margin = 0.5\nparam vam = 0.1\n\
               term t = tolerance(x, 0, 1, margin, gaussian, vam)\n";
    let compiled = rewardc::compile("t.reward", src).unwrap_or_else(|f| panic!("{}", f.render()));
    let reward = Reward::new(compiled.program().clone(), Backend::Interp).unwrap();
    let scalar = rewardc::ir::Value::Scalar;
    let err = reward
        .with_params(&[("margin".into(), scalar(-1.0))])
        .unwrap_err();
    assert_eq!(err.code, rewardc::Code::InvalidParamOverride);
    assert!(err.message.contains("non-negative"), "{}", err.message);
    let err = reward
        .with_params(&[("vam".into(), scalar(1.0))])
        .unwrap_err();
    assert!(err.message.contains("value_at_margin"), "{}", err.message);
    assert!(reward
        .with_params(&[("margin".into(), scalar(2.0))])
        .is_ok());
    // With margin 0 the value_at_margin is not used, as in dm_control.
    let reward = reward
        .with_params(&[("margin".into(), scalar(0.0))])
        .unwrap();
    assert!(reward.with_params(&[("vam".into(), scalar(1.0))]).is_ok());
}
