//! Where the time of a batch cut across two threads goes.
//!
//! ```text
//! cargo run --release -p rewardc --example thread_blocks -- rewards/paper/axes_priority.reward 1000000
//! ```
//!
//! For one reward and one batch size it times, interleaved in every round
//! so that a change of load falls on all alike:
//!
//! - `one thread`: the whole batch in one call with threads off;
//! - `two threads`: the whole batch through `Reward::evaluate_into` with 2 threads;
//! - `halves in turn`: the two halves of the batch one after the other, on
//!   the calling thread (what each half costs when it has the machine alone);
//! - `halves at once`: the same halves, the second on a scoped thread started
//!   for the call, each half timed from inside its own thread (what each
//!   half costs when the other runs beside it), with the started thread's
//!   start-up latency and the caller's wait at the join.
//!
//! It prints the median of each figure over the rounds, in ns per
//! transition of the whole batch (the halves' figures too, so that they add
//! up). `fresh` as a third argument cycles through enough copies of the
//! inputs that no call finds them in the caches.

use rewardc::ir::{Batch, Type};
use rewardc::{Backend, Evaluation, Reward};
use std::time::{Duration, Instant};

/// Copy `copy` of the inputs: deterministic values in [1, 1.6] (bools 0 or 1).
fn inputs(program: &rewardc::ValidProgram, n: usize, copy: usize) -> Vec<Vec<f64>> {
    let inputs = &program.program().inputs;
    inputs
        .iter()
        .enumerate()
        .map(|(i, input)| {
            (0..n * input.ty.width())
                .map(|k| {
                    // A multiplicative hash of the lane's position, in [0, 1).
                    let u = ((k + 7919 * (i + 31 * copy)) as u64)
                        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                        >> 11;
                    let u = u as f64 / (1u64 << 53) as f64;
                    if input.ty == Type::Bool {
                        f64::from(u8::from(u < 0.5))
                    } else {
                        1.0 + 0.6 * u
                    }
                })
                .collect()
        })
        .collect()
}

fn median(v: &mut [Duration]) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .map_or("rewards/paper/axes_priority.reward", String::as_str);
    let n: usize = args
        .get(2)
        .map_or(1_000_000, |s| s.parse().expect("a batch size"));
    let fresh = args.get(3).is_some_and(|s| s == "fresh");
    let text = std::fs::read_to_string(path).expect("a reward file");
    let compiled = rewardc::compile(path, &text).unwrap_or_else(|f| panic!("{}", f.render()));
    let program = compiled.program().clone();
    let reward = Reward::new(program.clone(), Backend::Jit).expect("the JIT compiles it");
    let (one, two) = (reward.with_threads(1), reward.with_threads(2));
    // Enough copies that cycling through them streams 512 MiB between
    // two uses of one copy (one copy if not `fresh`).
    let bytes_per_row: usize = program
        .program()
        .inputs
        .iter()
        .map(|i| i.ty.width() * 8)
        .sum();
    let copies = if fresh {
        (512 << 20) / (bytes_per_row * n).max(1) + 1
    } else {
        1
    };
    let sets: Vec<Vec<Vec<f64>>> = (0..copies).map(|c| inputs(&program, n, c)).collect();
    let bools: Vec<Vec<Vec<u8>>> = sets
        .iter()
        .map(|d| {
            d.iter()
                .map(|c| c.iter().map(|&x| x as u8).collect())
                .collect()
        })
        .collect();
    let inputs = &program.program().inputs;
    let mut ev = Evaluation::zeros(&program, n);
    // The second half starts on a whole cache line of every output.
    let split = (n / 2).div_ceil(64) * 64;
    let rounds = 31;
    let reps = (20_000_000 / n.max(1)).clamp(1, 1000);
    let mut figures: Vec<(&str, Vec<Duration>)> = [
        "one thread",
        "two threads",
        "halves in turn: first",
        "halves in turn: second",
        "halves at once: total",
        "halves at once: first (caller)",
        "halves at once: second (started)",
        "halves at once: start-up latency",
        "halves at once: wait at join",
    ]
    .into_iter()
    .map(|name| (name, Vec::new()))
    .collect();
    let mut k = 0;
    let mut next_set = || {
        k = (k + 1) % copies;
        k
    };
    for _ in 0..rounds {
        let mut sums = [Duration::ZERO; 9];
        for _ in 0..reps {
            let s = next_set();
            let whole = Batch::of_inputs(inputs, n, &sets[s], &bools[s]);
            let t = Instant::now();
            one.evaluate_into(&whole, &mut ev.outputs()).expect("fits");
            sums[0] += t.elapsed();

            let s = next_set();
            let whole = Batch::of_inputs(inputs, n, &sets[s], &bools[s]);
            let t = Instant::now();
            two.evaluate_into(&whole, &mut ev.outputs()).expect("fits");
            sums[1] += t.elapsed();

            let s = next_set();
            let whole = Batch::of_inputs(inputs, n, &sets[s], &bools[s]);
            let (b0, b1) = (whole.rows(0, split), whole.rows(split, n - split));
            let (mut o0, mut o1) = ev.outputs().split_at(split);
            let t = Instant::now();
            one.evaluate_into(&b0, &mut o0).expect("fits");
            let mid = Instant::now();
            one.evaluate_into(&b1, &mut o1).expect("fits");
            sums[2] += mid - t;
            sums[3] += mid.elapsed();

            let s = next_set();
            let whole = Batch::of_inputs(inputs, n, &sets[s], &bools[s]);
            let (b0, b1) = (whole.rows(0, split), whole.rows(split, n - split));
            let (mut o0, mut o1) = ev.outputs().split_at(split);
            let one = &one;
            let t = Instant::now();
            let (first, started, begun, ended, joined) = std::thread::scope(|scope| {
                let h = scope.spawn(move || {
                    let begun = Instant::now();
                    one.evaluate_into(&b1, &mut o1).expect("fits");
                    (begun, Instant::now())
                });
                let c = Instant::now();
                one.evaluate_into(&b0, &mut o0).expect("fits");
                let first = c.elapsed();
                let ended = Instant::now();
                let (begun, done) = h.join().expect("no panic");
                (first, done - begun, begun, ended, Instant::now())
            });
            sums[4] += joined - t;
            sums[5] += first;
            sums[6] += started;
            sums[7] += begun.saturating_duration_since(t);
            sums[8] += joined - ended;
        }
        for (f, s) in figures.iter_mut().zip(sums) {
            f.1.push(s / reps as u32);
        }
    }
    println!(
        "{path}, N = {n}, {} input copies, {rounds} rounds of {reps} calls each, medians",
        copies
    );
    for (name, mut v) in figures {
        let m = median(&mut v);
        println!(
            "{name:>36}  {:9.3} ns/transition  {:10.1} µs",
            m.as_secs_f64() * 1e9 / n as f64,
            m.as_secs_f64() * 1e6
        );
    }
}
