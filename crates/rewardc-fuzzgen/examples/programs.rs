//! Writes generated programs and input batches to a directory, for the
//! differential tests of the emitted JAX, PyTorch and NumPy modules, which
//! run in Python (`python/tests/runtime/test_backends_generated.py`,
//! `scripts/fuzz_backends.py`):
//!
//! ```text
//! cargo run --release -p rewardc-fuzzgen --example programs -- \
//!     --seed S --count N --out DIR [--rows R] [--first I]
//! ```
//!
//! Case `I` (from `--first`, default 0) is drawn from its own seed, `S + I`,
//! as a SplitMix64 byte string: even cases are `.reward` sources
//! (`source::program`, checked by the front end), odd ones IR built node by
//! node (`ir::program`, which reaches every op of the table), written as
//! `DIR/I.reward` or `DIR/I.ir.json`. Beside each, `DIR/I.inputs.json`
//! holds `R` rows (default 32) for every input, drawn by `values::number`
//! and `values::byte` from the same bytes (edge values, denormals, any bit
//! pattern): `{"rows": R, "inputs": {NAME: [LANE, ...]}}`, a float lane as
//! the 16 hex digits of its bits (NaN payloads and the sign of zero
//! survive), a bool lane as its byte (true where non-zero), a vector's
//! lanes row by row. Every program is run on its batch by the JIT and the
//! interpreter first, which must agree bit for bit.

use rewardc_fuzzgen::values::{self, Data};
use rewardc_fuzzgen::{ir, source, SplitMix64, Unstructured};
use rewardc_ir::{Type, ValidProgram};
use std::path::{Path, PathBuf};

/// Bytes per case: enough for the largest programs and their batches.
const CASE_BYTES: usize = 16_384;

struct Args {
    seed: u64,
    count: usize,
    first: usize,
    rows: usize,
    out: PathBuf,
}

fn usage() -> ! {
    eprintln!("usage: programs --seed S --count N --out DIR [--rows R] [--first I]");
    std::process::exit(2);
}

fn args() -> Args {
    let mut seed = None;
    let mut count = None;
    let mut out = None;
    let mut first = 0;
    let mut rows = 32;
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let value = it.next().unwrap_or_else(|| usage());
        let number = || value.parse::<u64>().unwrap_or_else(|_| usage());
        match flag.as_str() {
            "--seed" => seed = Some(number()),
            "--count" => count = Some(number() as usize),
            "--first" => first = number() as usize,
            "--rows" => rows = number() as usize,
            "--out" => out = Some(PathBuf::from(&value)),
            _ => usage(),
        }
    }
    let (Some(seed), Some(count), Some(out)) = (seed, count, out) else {
        usage()
    };
    Args {
        seed,
        count,
        first,
        rows,
        out,
    }
}

/// A well-formed generated source, checked, and its program.
fn source_program(u: &mut Unstructured<'_>) -> Option<(String, ValidProgram)> {
    let generated = source::program(u, false).ok()?;
    let compiled =
        rewardc::compile_unlinted("generated.reward", &generated.text).unwrap_or_else(|f| {
            panic!(
                "a well-formed program was rejected\n{}\n{}",
                generated.text,
                f.render()
            )
        });
    Some((generated.text, compiled.checked.program))
}

/// `rows` rows of every input of `program`.
fn batch(u: &mut Unstructured<'_>, program: &ValidProgram, rows: usize) -> Option<Vec<Data>> {
    let numbers = |u: &mut Unstructured<'_>, n: usize| {
        (0..n)
            .map(|_| values::number(u))
            .collect::<arbitrary::Result<Vec<f64>>>()
    };
    let mut data = Vec::new();
    for input in &program.program().inputs {
        data.push(match input.ty {
            Type::Scalar => Data::Scalar(numbers(u, rows).ok()?),
            Type::Bool => Data::Bool(
                (0..rows)
                    .map(|_| values::byte(u))
                    .collect::<arbitrary::Result<_>>()
                    .ok()?,
            ),
            Type::Vec(w) => Data::Vec(w, numbers(u, w as usize * rows).ok()?),
        });
    }
    Some(data)
}

fn inputs_json(program: &ValidProgram, rows: usize, data: &[Data]) -> serde_json::Value {
    let bits = |v: &[f64]| -> Vec<serde_json::Value> {
        v.iter()
            .map(|x| format!("{:016x}", x.to_bits()).into())
            .collect()
    };
    let mut inputs = serde_json::Map::new();
    for (input, column) in program.program().inputs.iter().zip(data) {
        let lanes = match column {
            Data::Scalar(v) | Data::Vec(_, v) => bits(v),
            Data::Bool(v) => v.iter().map(|&b| b.into()).collect(),
        };
        inputs.insert(input.name.clone(), lanes.into());
    }
    serde_json::json!({ "rows": rows, "inputs": inputs })
}

fn write(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
}

fn main() {
    let args = args();
    std::fs::create_dir_all(&args.out).unwrap_or_else(|e| panic!("{}: {e}", args.out.display()));
    let (mut sources, mut irs) = (0, 0);
    for case in args.first..args.first + args.count {
        let bytes = SplitMix64::new(args.seed.wrapping_add(case as u64)).bytes(CASE_BYTES);
        let mut u = Unstructured::new(&bytes);
        let (file, text, program) = if case % 2 == 0 {
            let Some((text, program)) = source_program(&mut u) else {
                continue;
            };
            sources += 1;
            (format!("{case:05}.reward"), text, program)
        } else {
            let Ok(program) = ir::program(&mut u, 40) else {
                continue;
            };
            irs += 1;
            let text = program.program().to_json_pretty();
            (format!("{case:05}.ir.json"), text, program)
        };
        let Some(data) = batch(&mut u, &program, args.rows) else {
            continue;
        };
        values::assert_backends_agree(&program, &program.default_params(), args.rows, &data);
        write(&args.out.join(file), &text);
        let inputs = inputs_json(&program, args.rows, &data);
        write(
            &args.out.join(format!("{case:05}.inputs.json")),
            &format!("{inputs}\n"),
        );
    }
    eprintln!(
        "wrote {sources} sources and {irs} IR programs ({} rows each) to {}",
        args.rows,
        args.out.display()
    );
}
