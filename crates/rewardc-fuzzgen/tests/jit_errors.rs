//! Calls that do not fit the program are `Err(BatchError)`, like the
//! interpreter's, and touch no buffer.

mod common;

use common::*;
use rewardc_ir::{BatchError, Column, Evaluation, Outputs, Type};

/// Runs `f` on fresh output buffers for `n` rows, and checks that both
/// backends give the same error and leave the buffers untouched.
fn both_reject(
    params: &[f64],
    batch: &rewardc_ir::Batch<'_>,
    n: usize,
    shape: impl Fn(&mut Evaluation) -> Outputs<'_>,
) -> BatchError {
    let program = axes_priority();
    let kernel = rewardc_jit::compile(&program).unwrap();
    let mut a = Evaluation::zeros(&program, n);
    a.total.fill(7.0);
    let mut b = a.clone();
    let jit = kernel
        .evaluate_into(params, batch, &mut shape(&mut a))
        .unwrap_err();
    let interp =
        rewardc_interp::evaluate_into(&program, params, batch, &mut shape(&mut b)).unwrap_err();
    assert_eq!(jit, interp);
    assert!(a.total.iter().all(|&t| t == 7.0), "no output written");
    jit
}

fn vec3s(n: usize) -> Vec<Data> {
    (0..3).map(|_| Data::Vec(3, vec![0.5; 3 * n])).collect()
}

#[test]
fn wrong_params() {
    let data = vec3s(4);
    for params in [vec![], vec![0.05, 10.0, 5.0], vec![0.0; 5]] {
        let e = both_reject(&params, &batch(4, &data), 4, Evaluation::outputs);
        assert!(
            matches!(e, BatchError::ParamLength { expected: 4, .. }),
            "{e}"
        );
    }
}

#[test]
fn wrong_inputs() {
    let params = [0.05, 10.0, 5.0, 1.0];
    let data = vec3s(4);

    let two = batch(4, &data[..2]);
    let e = both_reject(&params, &two, 4, Evaluation::outputs);
    assert!(
        matches!(
            e,
            BatchError::InputCount {
                expected: 3,
                got: 2
            }
        ),
        "{e}"
    );

    let mut typed = batch(4, &data);
    let scalars = vec![0.0; 12];
    typed.columns[1] = Column::Scalar(&scalars);
    let e = both_reject(&params, &typed, 4, Evaluation::outputs);
    assert!(
        matches!(
            e,
            BatchError::InputType {
                expected: Type::VEC3,
                got: Type::Scalar,
                ..
            }
        ),
        "{e}"
    );

    let mut short = batch(4, &data);
    let few = vec![0.0; 11];
    short.columns[2] = Column::Vec(3, &few);
    let e = both_reject(&params, &short, 4, Evaluation::outputs);
    assert!(
        matches!(
            e,
            BatchError::InputLength {
                expected: 12,
                got: 11,
                ..
            }
        ),
        "{e}"
    );

    // More rows claimed than the columns hold: never read past them.
    let e = both_reject(&params, &batch(5, &data), 5, Evaluation::outputs);
    assert!(
        matches!(
            e,
            BatchError::InputLength {
                expected: 15,
                got: 12,
                ..
            }
        ),
        "{e}"
    );

    let huge = batch(usize::MAX / 2, &data);
    let e = both_reject(&params, &huge, 0, Evaluation::outputs);
    assert!(
        matches!(
            e,
            BatchError::OutputShape(_) | BatchError::InputLength { .. }
        ),
        "{e}"
    );
}

#[test]
fn wrong_outputs() {
    let params = [0.05, 10.0, 5.0, 1.0];
    let data = vec3s(4);
    let b = batch(4, &data);

    // Buffers for 3 rows where the batch has 4.
    let e = both_reject(&params, &b, 3, Evaluation::outputs);
    assert!(matches!(e, BatchError::OutputShape(_)), "{e}");

    let e = both_reject(&params, &b, 4, |ev| {
        let mut out = ev.outputs();
        out.terms.pop();
        out
    });
    assert!(matches!(e, BatchError::OutputShape(_)), "{e}");

    let e = both_reject(&params, &b, 4, |ev| {
        let mut out = ev.outputs();
        out.success = None;
        out
    });
    assert!(matches!(e, BatchError::OutputShape(_)), "{e}");

    let e = both_reject(&params, &b, 4, |ev| {
        let mut out = ev.outputs();
        let success = out.success.take().unwrap();
        out.success = Some(&mut success[..3]);
        out
    });
    assert!(matches!(e, BatchError::OutputShape(_)), "{e}");

    let e = both_reject(&params, &b, 4, |ev| {
        let mut out = ev.outputs();
        let term = out.terms.pop().unwrap();
        out.terms.push(&mut term[..2]);
        out
    });
    assert!(matches!(e, BatchError::OutputShape(_)), "{e}");
}

#[test]
fn success_buffer_for_a_program_without_success() {
    let mut b = Builder::new("no_success");
    let x = b.input("x", Type::Scalar);
    b.term("x", x);
    let program = b.finish();
    let kernel = rewardc_jit::compile(&program).unwrap();
    let xs = [1.0, 2.0];
    let batch = rewardc_ir::Batch {
        n: 2,
        columns: vec![Column::Scalar(&xs)],
    };
    let (mut total, mut term, mut success) = ([0.0; 2], [0.0; 2], [0u8; 2]);
    let mut out = Outputs {
        total: &mut total,
        terms: vec![&mut term],
        success: Some(&mut success),
        states: vec![],
    };
    let e = kernel.evaluate_into(&[], &batch, &mut out).unwrap_err();
    assert!(matches!(e, BatchError::OutputShape(_)), "{e}");
    out.success = None;
    kernel.evaluate_into(&[], &batch, &mut out).unwrap();
    assert_eq!((total, term), ([1.0, 2.0], [1.0, 2.0]));
}
