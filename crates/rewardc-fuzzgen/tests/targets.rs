//! The fuzz targets as bounded, seeded property tests on stable, every
//! input a campaign found a failure with (`regressions/TARGET/`), and the
//! minimized corpus a campaign grew (`corpus/TARGET/`), replayed.
//!
//! `REWARDC_FUZZ_CASES` scales the case counts (e.g. `=10` for a longer run
//! on stable); a failure prints the input as hex to save as a regression.

use rewardc_fuzzgen::{seeded, targets};
use rewardc_ir::Op;

const SEED: u64 = 0x0072_6577_6172_6463;

fn cases(base: usize) -> usize {
    let scale = std::env::var("REWARDC_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse::<usize>().ok())
        .unwrap_or(1);
    base * scale
}

#[test]
fn parse_bytes() {
    seeded("parse_bytes", targets::parse_bytes, SEED, cases(3000), 300);
}

#[test]
fn check_generated() {
    seeded(
        "check_generated",
        targets::check_generated,
        SEED,
        cases(1500),
        2000,
    );
}

#[test]
fn jit_vs_interp() {
    seeded(
        "jit_vs_interp",
        targets::jit_vs_interp,
        SEED,
        cases(600),
        4000,
    );
}

#[test]
fn validate_ir() {
    seeded("validate_ir", targets::validate_ir, SEED, cases(1500), 2000);
}

/// The inputs in `DIR/TARGET/` (dot files aside), in name order.
fn inputs(dir: &str, target: &str) -> Vec<std::path::PathBuf> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(dir)
        .join(target);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| {
            !p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with('.'))
        })
        .collect();
    files.sort();
    files
}

#[test]
fn regressions() {
    let mut replayed = 0;
    for (name, target) in targets::ALL {
        for path in inputs("regressions", name) {
            let data = std::fs::read(&path).expect("a regression input");
            eprintln!("{name}: {}", path.display());
            target(&data);
            replayed += 1;
        }
    }
    eprintln!("{replayed} regression inputs replayed");
}

/// Every input of the committed corpora (what a libFuzzer campaign grew,
/// minimized to the inputs that keep its coverage: docs/reliability.md)
/// holds on stable too, and each target's corpus is there.
#[test]
fn corpus() {
    for (name, target) in targets::ALL {
        let files = inputs("corpus", name);
        assert!(files.len() >= 100, "{name}: {} corpus inputs", files.len());
        for path in &files {
            let data = std::fs::read(path).expect("a corpus input");
            let outcome = std::panic::catch_unwind(|| target(&data));
            assert!(outcome.is_ok(), "{name}: {} fails", path.display());
        }
        eprintln!("{name}: {} corpus inputs replayed", files.len());
    }
}

/// The generators reach what they are for: most well-formed sources
/// check, and most IR programs compile (a generator that only ever made
/// trivial programs would pass every target vacuously).
#[test]
fn generators_make_real_programs() {
    let mut rng = rewardc_fuzzgen::SplitMix64::new(SEED);
    let (mut shaped, mut with_success, mut long) = (0, 0, 0);
    for _ in 0..200 {
        let data = rng.bytes(2000);
        let mut u = rewardc_fuzzgen::Unstructured::new(&data);
        let g = rewardc_fuzzgen::source::program(&mut u, false).expect("enough bytes");
        let compiled = rewardc::compile("g.reward", &g.text)
            .unwrap_or_else(|f| panic!("{}\n{}", g.text, f.render()));
        let ir = compiled.program().program();
        shaped += usize::from(ir.terms.iter().any(|t| t.potential.is_some()));
        with_success += usize::from(ir.success.is_some());
        long += usize::from(ir.nodes.len() >= 20);
    }
    assert!(
        shaped >= 20 && with_success >= 40 && long >= 40,
        "{shaped} {with_success} {long}"
    );
}

/// Found by `check_generated` (`regressions/check_generated/ir-json-float-round-trip`):
/// reading IR JSON back moved constants by one ulp (`3.3197e-33` came back
/// as `3.3197000000000004e-33`), so a reward rebuilt from a pickle or
/// `from_ir` was not the reward that was saved. serde_json now parses
/// floats correctly rounded (`float_roundtrip`).
#[test]
fn ir_json_reads_back_every_float_exactly() {
    let mut rng = rewardc_fuzzgen::SplitMix64::new(SEED);
    let mut b = rewardc_fuzzgen::ir::Builder::new("floats");
    let mut values = vec![3.3197e-33, 6.4417e186, 5e-324, f64::MAX, -0.0, 0.1];
    values.extend((0..5000).map(|_| f64::from_bits(rng.next_u64())));
    for (k, x) in values.into_iter().filter(|x| x.is_finite()).enumerate() {
        let id = b.scalar(x);
        b.term(&format!("t{k}"), id);
    }
    let program = b.finish();
    let json = program.program().to_json_pretty();
    let back = rewardc_ir::Program::from_json(&json).expect("IR parses back");
    let mut differ = Vec::new();
    for (a, b) in program.program().nodes.iter().zip(&back.nodes) {
        if let (Op::Const { value: a }, Op::Const { value: b }) = (&a.op, &b.op) {
            if !a.bit_eq(b) {
                differ.push(format!("{a:?} read back as {b:?}"));
            }
        }
    }
    assert!(
        differ.is_empty(),
        "{} constants changed: {:?}",
        differ.len(),
        &differ[..differ.len().min(5)]
    );
}
