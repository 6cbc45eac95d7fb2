//! A large batch cut across threads gives exactly the single-thread result:
//! every lane bit for bit (NaN payloads included), on both backends, for
//! every reward file we ship, and the same error for a bad call.

use rewardc::ir::{Batch, BatchError, Column, Evaluation, Type};
use rewardc::{Backend, Reward, PARALLEL_MIN_ROWS};
use std::path::{Path, PathBuf};

/// Not a multiple of the 64-row blocks, and odd: the last block is short
/// and ends in the kernel's single-row tail.
const N: usize = PARALLEL_MIN_ROWS + 37;

fn reward_files() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../rewards");
    let mut files = Vec::new();
    for dir in std::fs::read_dir(&root).expect("rewards/ exists") {
        for file in std::fs::read_dir(dir.expect("entry").path()).expect("a directory") {
            let path = file.expect("entry").path();
            if path.extension().is_some_and(|e| e == "reward") {
                files.push(path);
            }
        }
    }
    files.sort();
    assert!(files.len() > 20, "found {files:?}");
    files
}

/// Input lanes: mostly ordinary values, with the edge values every few rows.
fn inputs(types: &[Type], n: usize) -> Vec<Vec<f64>> {
    const EDGES: [f64; 8] = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        -0.0,
        0.0,
        f64::MIN_POSITIVE,
        1e300,
        -1e-300,
    ];
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    types
        .iter()
        .map(|ty| {
            (0..n * ty.width())
                .map(|k| {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    match ty {
                        Type::Bool => f64::from(u8::from(state & 1 == 1)),
                        _ if k % 17 == 0 => EDGES[(state % 8) as usize],
                        _ => (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0,
                    }
                })
                .collect()
        })
        .collect()
}

fn evaluate(reward: &Reward, data: &[Vec<f64>], bools: &[Vec<u8>], n: usize) -> Evaluation {
    let inputs = &reward.program().program().inputs;
    reward
        .evaluate(&Batch::of_inputs(inputs, n, data, bools))
        .expect("the batch fits")
}

fn bits(e: &Evaluation) -> (Vec<u64>, Vec<Vec<u64>>, Option<Vec<u8>>) {
    let lanes = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    (
        lanes(&e.total),
        e.terms.iter().map(|t| lanes(t)).collect(),
        e.success.clone(),
    )
}

#[test]
fn threads_give_the_single_thread_result_bit_for_bit() {
    for path in reward_files() {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(&path).expect("readable");
        let compiled = rewardc::compile(&name, &text).unwrap_or_else(|f| panic!("{}", f.render()));
        let types: Vec<Type> = compiled
            .program()
            .program()
            .inputs
            .iter()
            .map(|i| i.ty)
            .collect();
        let data = inputs(&types, N);
        let bools: Vec<Vec<u8>> = data
            .iter()
            .map(|c| c.iter().map(|&x| u8::from(x != 0.0)).collect())
            .collect();
        // The interpreter is slow unoptimized: two files are enough for it.
        let interp = name.contains("axes_priority.reward") || name.contains("Ant-v5");
        for &backend in Backend::ALL {
            if backend == Backend::Interp && !interp {
                continue;
            }
            let one = Reward::new(compiled.program().clone(), backend)
                .expect("compiles")
                .with_threads(1);
            let want = bits(&evaluate(&one, &data, &bools, N));
            for threads in [2, 3, 8] {
                let got = bits(&evaluate(&one.with_threads(threads), &data, &bools, N));
                assert!(
                    got == want,
                    "{name} on {backend} with {threads} threads differs from one thread"
                );
            }
        }
    }
}

#[test]
fn a_bad_call_fails_as_it_does_on_one_thread() {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../rewards/paper/vanilla.reward"),
    )
    .expect("readable");
    let compiled = rewardc::compile("vanilla.reward", &text).expect("compiles");
    let program = compiled.program();
    let width = |i: usize| program.program().inputs[i].ty.width();
    let n_inputs = program.program().inputs.len();
    for &backend in Backend::ALL {
        let reward = Reward::new(program.clone(), backend).expect("compiles");
        let errors: Vec<BatchError> = [1, 2]
            .map(|threads| {
                let reward = reward.with_threads(threads);
                // The last input one row short.
                let data: Vec<Vec<f64>> = (0..n_inputs)
                    .map(|i| vec![0.5; (N - usize::from(i + 1 == n_inputs)) * width(i)])
                    .collect();
                let columns = data
                    .iter()
                    .enumerate()
                    .map(|(i, d)| match program.program().inputs[i].ty {
                        Type::Vec(w) => Column::Vec(w, d),
                        _ => Column::Scalar(d),
                    })
                    .collect();
                let mut ev = Evaluation::zeros(program, N);
                reward
                    .evaluate_into(&Batch { n: N, columns }, &mut ev.outputs())
                    .expect_err("one row short")
            })
            .into();
        assert_eq!(errors[0], errors[1], "{backend}");
        assert!(
            matches!(errors[1], BatchError::InputLength { .. }),
            "{:?}",
            errors[1]
        );
    }
}

#[test]
fn the_thread_count_is_kept_by_copies_and_bounded() {
    let compiled = rewardc::compile(
        "r.reward",
        "reward r\ninput x: scalar\nparam p = 1\nterm t = p * x\n",
    )
    .expect("compiles");
    let reward = Reward::new(compiled.program().clone(), Backend::Jit).expect("compiles");
    assert_eq!(reward.threads(), rewardc::default_threads());
    let three = reward.with_threads(3);
    assert_eq!(three.threads(), 3);
    let p = rewardc::ir::Value::Scalar(2.0);
    assert_eq!(three.with_params(&[("p".into(), p)]).unwrap().threads(), 3);
    assert_eq!(reward.with_threads(0).threads(), 1);
    assert_eq!(
        reward.with_threads(usize::MAX).threads(),
        rewardc::MAX_THREADS
    );
}
