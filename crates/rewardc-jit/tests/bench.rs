//! Throwaway throughput figures for the axes_priority shape (a measurement,
//! not a timed test): run with
//! `cargo test --release -p rewardc-jit --test bench -- --ignored --nocapture`.

mod common;

use common::*;
use std::hint::black_box;
use std::time::Instant;

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// Seconds per row of `f`, which evaluates `n` rows: the fastest of many
/// short samples, since the other work on a shared machine only ever slows
/// a sample down.
struct Timer {
    n: usize,
    reps: usize,
    best: f64,
}

impl Timer {
    fn sample(&mut self, mut f: impl FnMut()) {
        let t = Instant::now();
        for _ in 0..self.reps {
            f();
        }
        let per_row = t.elapsed().as_secs_f64() / (self.reps * self.n) as f64;
        self.best = self.best.min(per_row);
    }
}

#[test]
#[ignore = "a measurement, run by hand in release"]
fn axes_priority_throughput() {
    let program = axes_priority();
    let params = program.default_params();

    let compile: Vec<f64> = (0..200)
        .map(|_| {
            let t = Instant::now();
            let k = rewardc_jit::compile(&program).unwrap();
            let dt = t.elapsed().as_secs_f64();
            drop(k);
            dt
        })
        .collect();
    println!(
        "compile: median {:.0} us, fastest {:.0} us (the first, in a fresh process, {:.0} us)",
        median(compile.clone()) * 1e6,
        compile.iter().copied().fold(f64::INFINITY, f64::min) * 1e6,
        compile[0] * 1e6
    );

    let kernel = rewardc_jit::compile(&program).unwrap();
    for n in [2usize, 256, 1_000_000] {
        let col = |seed: f64| {
            let v = (0..3 * n)
                .map(|k| ((k as f64 + seed) * 0.37).sin())
                .collect();
            Data::Vec(3, v)
        };
        let data = [col(0.0), col(1.0), col(2.0)];
        let columns: Vec<&[f64]> = data
            .iter()
            .map(|d| match d {
                Data::Vec(_, v) => v.as_slice(),
                _ => unreachable!(),
            })
            .collect();
        let b = batch(n, &data);
        let mut ev = rewardc_ir::Evaluation::zeros(&program, n);
        // Outside the timing: `Evaluation::outputs` allocates.
        let mut out = ev.outputs();
        let reps = (2_000_000 / n).max(2);
        let timer = || Timer {
            n,
            reps,
            best: f64::INFINITY,
        };
        let (mut jit, mut read, mut read_write) = (timer(), timer(), timer());
        let mut sink = vec![0.0f64; 3 * n];
        // Interleaved, so that all three see the same load.
        for _ in 0..41 {
            jit.sample(|| kernel.evaluate_into(&params, &b, &mut out).unwrap());
            // Reading the inputs once and nothing else (the floor of `rewardc bench`).
            read.sample(|| {
                let mut acc = [0.0f64; 4];
                for v in &columns {
                    for c in v.chunks_exact(4) {
                        for k in 0..4 {
                            acc[k] += c[k];
                        }
                    }
                }
                black_box(acc);
            });
            // Reading the 9 input f64 and writing 3 f64 per row.
            read_write.sample(|| {
                let [a, g, d] = [columns[0], columns[1], columns[2]];
                for i in 0..n {
                    let s = (a[3 * i] + g[3 * i + 1]) + d[3 * i + 2];
                    let t = (a[3 * i + 1] + g[3 * i + 2]) + d[3 * i];
                    let u = (a[3 * i + 2] + g[3 * i]) + d[3 * i + 1];
                    sink[i] = s;
                    sink[n + i] = t;
                    sink[2 * n + i] = u;
                }
                black_box(&mut sink);
            });
        }
        drop(out);
        let mut interp = Timer {
            n,
            reps: (reps / 50).max(1),
            best: f64::INFINITY,
        };
        for _ in 0..3 {
            interp.sample(|| {
                rewardc_interp::evaluate_into(&program, &params, &b, &mut ev.outputs()).unwrap()
            });
        }
        let ns = |t: &Timer| t.best * 1e9;
        println!(
            "n = {n}: jit {:.2} ns/row; reading the inputs {:.2} ns/row (jit {:.2}x), \
             reading and writing {:.2} ns/row (jit {:.2}x); interpreter {:.1} ns/row",
            ns(&jit),
            ns(&read),
            jit.best / read.best,
            ns(&read_write),
            jit.best / read_write.best,
            ns(&interp),
        );
    }
}
