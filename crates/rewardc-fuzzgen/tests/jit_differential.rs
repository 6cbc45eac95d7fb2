//! The JIT against the interpreter, bit for bit, on generated programs.
//!
//! `rewardc_fuzzgen::ir::program` draws a well-typed program (every op
//! kind, every unary and binary op, scalar/vec3 broadcasting, nested
//! selects, bool inputs and params, several terms, with or without
//! success); the batches draw from a pool of IEEE edge cases. Each program
//! is compiled once and evaluated on several prefixes of its batch, so odd
//! tails and empty batches are covered too. The `jit_vs_interp` fuzz target
//! runs the same generators under libFuzzer.

use std::sync::atomic::{AtomicUsize, Ordering};

use rewardc_fuzzgen::{ir, seeded, values, Unstructured};

/// How many cases of each test reached both backends (a case whose bytes
/// draw no program or no batch is skipped): a test that compared nothing
/// must fail, not pass.
static SHORT: AtomicUsize = AtomicUsize::new(0);
static LONG: AtomicUsize = AtomicUsize::new(0);

fn check(data: &[u8], max_steps: usize, ran: &AtomicUsize) {
    let mut u = Unstructured::new(data);
    let Ok(program) = ir::program(&mut u, max_steps) else {
        return;
    };
    let Ok((n, data, params)) = values::case(&mut u, &program) else {
        return;
    };
    values::assert_backends_agree(&program, &params, n, &data);
    ran.fetch_add(1, Ordering::Relaxed);
}

/// At least half of the seeded cases must have been compared.
fn assert_ran(ran: &AtomicUsize, cases: usize) {
    let ran = ran.load(Ordering::Relaxed);
    assert!(
        ran * 2 >= cases,
        "only {ran} of {cases} cases drew a program and a batch: the generators changed"
    );
}

#[test]
fn jit_matches_interpreter() {
    seeded("differential", |d| check(d, 40, &SHORT), 0xd1ff, 4000, 1500);
    assert_ran(&SHORT, 4000);
}

/// Long programs: deep nesting and more live values than registers.
#[test]
fn jit_matches_interpreter_on_long_programs() {
    seeded(
        "differential-long",
        |d| check(d, 250, &LONG),
        0x1049,
        300,
        6000,
    );
    assert_ran(&LONG, 300);
}
