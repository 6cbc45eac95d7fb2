//! Every reward we have, through both backends: the files in `rewards/`
//! and the valid programs of the UI corpus (`tests/ui/valid/`), compiled by
//! the real front end, on batches mixing in-range values and IEEE edge cases.

mod common;

use common::*;
use rewardc_diagnostics::SourceFile;
use rewardc_ir::{Type, ValidProgram};
use std::path::{Path, PathBuf};

const EDGES: &[f64] = &[
    0.0,
    -0.0,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NAN,
    f64::MAX,
    f64::MIN_POSITIVE,
    5e-324,
    1e300,
    -1e-300,
    1.0,
    -1.0,
];

fn reward_files() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut files = vec![];
    let mut dirs = vec![root.join("rewards"), root.join("tests/ui/valid")];
    while let Some(dir) = dirs.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().is_some_and(|e| e == "reward") {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

/// Parses and checks `text` on a large stack (the front end recurses on
/// nesting, as the facade allows for).
fn front_end(name: String, text: String) -> Result<ValidProgram, String> {
    std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(move || {
            let file = rewardc_syntax::parse(&text).map_err(|d| d.message)?;
            let source = SourceFile::new(name, text);
            rewardc_check::check(&file, &source)
                .map(|c| c.program)
                .map_err(|ds| {
                    ds.into_iter()
                        .map(|d| d.message)
                        .collect::<Vec<_>>()
                        .join("; ")
                })
        })
        .expect("a thread")
        .join()
        .expect("the front end does not panic")
}

/// Deterministic columns for `n` rows: mostly inside each input's declared
/// range (or [-2, 2]), every fourth value an edge case.
fn columns(program: &ValidProgram, n: usize, seed: u64) -> Vec<Data> {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    program
        .program()
        .inputs
        .iter()
        .map(|input| {
            let w = input.ty.width();
            let (lo, hi) = match &input.range {
                Some(r) => (r.lo.lanes(), r.hi.lanes()),
                None => (vec![-2.0; w], vec![2.0; w]),
            };
            let mut value = |lane: usize| {
                let r = next();
                if r % 4 == 0 {
                    EDGES[(r >> 8) as usize % EDGES.len()]
                } else {
                    let u = (r >> 11) as f64 / (1u64 << 53) as f64;
                    // A vector's range may have scalar bounds, one for every lane.
                    let (a, b) = (lo[lane.min(lo.len() - 1)], hi[lane.min(hi.len() - 1)]);
                    if a.is_finite() && b.is_finite() {
                        a + (b - a) * u
                    } else {
                        4.0 * u - 2.0
                    }
                }
            };
            match input.ty {
                Type::Scalar => Data::Scalar((0..n).map(|_| value(0)).collect()),
                Type::Vec(w) => {
                    let w = w as usize;
                    Data::Vec(w as u16, (0..w * n).map(|k| value(k % w)).collect())
                }
                Type::Bool => {
                    Data::Bool((0..n).map(|_| [0, 1, 255][next() as usize % 3]).collect())
                }
            }
        })
        .collect()
}

#[test]
fn every_reward_file_matches_the_interpreter() {
    let mut compared = 0;
    for path in reward_files() {
        let text = std::fs::read_to_string(&path).expect("readable");
        let name = path.display().to_string();
        // A file the front end rejects is the front end's test to fail.
        let Ok(program) = front_end(name.clone(), text) else {
            eprintln!("skipped (does not check): {name}");
            continue;
        };
        for (seed, n) in [0usize, 1, 2, 7, 33, 100].into_iter().enumerate() {
            let data = columns(&program, n, seed as u64 + 1);
            assert_same(&program, &program.default_params(), n, &data);
        }
        compared += 1;
    }
    assert!(
        compared >= 5,
        "the paper rewards at least ({compared} compared)"
    );
}
