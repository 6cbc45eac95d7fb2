//! Throwaway throughput figures for the axes_priority shape (a measurement,
//! not a timed test): run with
//! `cargo test --release -p rewardc-fuzzgen --test jit_bench -- --ignored --nocapture`.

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

/// An output placed `.2` bytes from an input's page offset: (input, output, bytes).
type Collision = (usize, usize, i64);

/// Where each buffer starts within its 4 KiB page decides whether the
/// kernel's loads wait behind its own stores ("4K aliasing"): this places
/// the three inputs and four outputs of axes_priority at random page
/// offsets (8-byte aligned, as an allocator may) and prints the spread of
/// ns/row at N = 256 over many layouts. Run with
/// `cargo test --release -p rewardc-fuzzgen --test jit_bench -- --ignored --nocapture layouts`.
#[test]
#[ignore = "a measurement, run by hand in release"]
fn layouts() {
    const PAGE: usize = 4096;
    let n = 256;
    let program = axes_priority();
    let params = program.default_params();
    let kernel = rewardc_jit::compile(&program).unwrap();
    // Six f64 buffers, each in its own three pages; the success bytes in a
    // byte arena of their own.
    let mut arena = vec![0.0f64; (3 * 6 + 1) * PAGE / 8];
    let mut bytes = vec![0u8; 2 * PAGE];
    let base = arena.as_ptr().align_offset(PAGE);
    let byte_base = bytes.as_ptr().align_offset(PAGE);
    for (k, x) in arena.iter_mut().enumerate() {
        *x = ((k as f64) * 0.37).sin() + 1.2;
    }
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut offset = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % (PAGE as u64 / 8)) as usize * 8
    };
    // Random layouts, then layouts where one output starts `delta` bytes
    // from one input's page offset.
    let deltas: Vec<i64> = (-12..=12).map(|d| d * 8).collect();
    let mut layouts: Vec<(Option<Collision>, Vec<usize>)> = Vec::new();
    for _ in 0..300 {
        layouts.push((None, (0..7).map(|_| offset()).collect()));
    }
    for &delta in &deltas {
        for input in 0..3 {
            for output in 3..7 {
                let mut o: Vec<usize> = (0..7).map(|_| offset()).collect();
                o[output] = (o[input] as i64 + delta).rem_euclid(PAGE as i64) as usize;
                layouts.push((Some((input, output, delta)), o));
            }
        }
    }
    let trials = 300;
    let mut figures = Vec::new();
    let mut collided = Vec::new();
    for (collision, offsets) in layouts {
        let mut pages = arena[base..].chunks_exact_mut(3 * PAGE / 8);
        let mut buffer = |k: usize, len: usize| {
            let chunk = pages.next().expect("six chunks");
            &mut chunk[offsets[k] / 8..offsets[k] / 8 + len]
        };
        let inputs: Vec<&[f64]> = (0..3).map(|k| &*buffer(k, 3 * n)).collect();
        let total = buffer(3, n);
        let sparse = buffer(4, n);
        let axes = buffer(5, n);
        let success = &mut bytes[byte_base + offsets[6]..byte_base + offsets[6] + n];
        let b = rewardc_ir::Batch {
            n,
            columns: inputs
                .iter()
                .map(|c| rewardc_ir::Column::Vec(3, c))
                .collect(),
        };
        let mut out = rewardc_ir::Outputs {
            total,
            terms: vec![sparse, axes],
            success: Some(success),
            states: vec![],
        };
        let mut t = Timer {
            n,
            reps: 400,
            best: f64::INFINITY,
        };
        for _ in 0..15 {
            t.sample(|| kernel.evaluate_into(&params, &b, &mut out).unwrap());
        }
        match collision {
            None => figures.push((t.best * 1e9, offsets)),
            Some(c) => collided.push((t.best * 1e9, c)),
        }
    }
    for &delta in &deltas {
        let at: Vec<String> = collided
            .iter()
            .filter(|c| c.1 .2 == delta)
            .map(|c| format!("{:.2}", c.0))
            .collect();
        println!("output at input {delta:+4} B: {}", at.join(" "));
    }
    figures.sort_by(|a, b| a.0.total_cmp(&b.0));
    let at = |q: f64| figures[((trials - 1) as f64 * q) as usize].0;
    let slow = figures.iter().filter(|f| f.0 > 2.1).count();
    println!(
        "{trials} layouts: min {:.3}, p10 {:.3}, median {:.3}, p90 {:.3}, max {:.3} ns/row; \
         {slow} above 2.1 ns",
        at(0.0),
        at(0.1),
        at(0.5),
        at(0.9),
        at(1.0)
    );
    println!("slowest (ns/row, page offsets of grip achieved goal total sparse axes success):");
    for f in figures.iter().rev().take(8) {
        println!("  {:.3} {:?}", f.0, f.1);
    }
}
