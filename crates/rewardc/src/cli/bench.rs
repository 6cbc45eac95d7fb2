//! `rewardc bench`: compile time and evaluation speed of each backend,
//! against the time to stream the same input bytes from memory once.
//!
//! Figures are medians over repeated runs in this process; they measure,
//! they do not assert (timed assertions do not belong in tests).

use super::{read, Format, EXIT_ERRORS, EXIT_OK};
use crate::ir::{Batch, Evaluation, Type, ValidProgram};
use crate::{Backend, Reward};
use serde::Serialize;
use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

#[derive(Serialize)]
struct Run {
    n: usize,
    /// `jit`, `interp`, `memory-floor`, or `jit-threads` / `interp-threads`
    /// for the same backend with the default thread count.
    backend: &'static str,
    threads: usize,
    ns_per_transition: f64,
    transitions_per_second: f64,
}

#[derive(Serialize)]
struct Report {
    compile_ms: f64,
    runs: Vec<Run>,
}

/// Deterministic inputs inside each input's declared range ([-1, 1] when unbounded).
fn make_inputs(program: &ValidProgram, n: usize) -> Vec<Vec<f64>> {
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    program
        .program()
        .inputs
        .iter()
        .map(|input| {
            let (lo, hi) = match &input.range {
                Some(r) => (r.lo.lanes(), r.hi.lanes()),
                None => (vec![-1.0; input.ty.width()], vec![1.0; input.ty.width()]),
            };
            let w = input.ty.width();
            (0..n * w)
                .map(|i| {
                    // A vector's range may have scalar bounds, one for every lane.
                    let lane = |v: &[f64]| v[(i % w).min(v.len() - 1)];
                    let (a, b) = (lane(&lo), lane(&hi));
                    let (a, b) = if a.is_finite() && b.is_finite() {
                        (a, b)
                    } else {
                        (-1.0, 1.0)
                    };
                    let u = next();
                    if input.ty == Type::Bool {
                        f64::from(u8::from(u < 0.5))
                    } else {
                        a + (b - a) * u
                    }
                })
                .collect()
        })
        .collect()
}

/// Runs `f` until enough time has passed and returns the median time of
/// one call. Each sample times `reps` calls in a row, so that reading the
/// clock (tens of nanoseconds) does not count against a short call.
fn median_time(reps: usize, mut f: impl FnMut()) -> Duration {
    let mut times = Vec::new();
    let start = Instant::now();
    while times.len() < 5 || (start.elapsed() < Duration::from_millis(300) && times.len() < 10_000)
    {
        let t = Instant::now();
        for _ in 0..reps {
            f();
        }
        times.push(t.elapsed() / reps as u32);
    }
    times.sort();
    times[times.len() / 2]
}

/// [`median_time`] of each of `calls`, sampled in turn (one sample of
/// each, then again), so that a change in the machine's load over the run
/// affects all of them alike and their ratio stays meaningful.
fn median_times(reps: usize, calls: &mut [Box<dyn FnMut() + '_>]) -> Vec<Duration> {
    let mut times = vec![Vec::new(); calls.len()];
    let start = Instant::now();
    let budget = Duration::from_millis(300) * calls.len() as u32;
    while times[0].len() < 5 || (start.elapsed() < budget && times[0].len() < 10_000) {
        for (f, times) in calls.iter_mut().zip(&mut times) {
            let t = Instant::now();
            for _ in 0..reps {
                f();
            }
            times.push(t.elapsed() / reps as u32);
        }
    }
    times
        .into_iter()
        .map(|mut t| {
            t.sort();
            t[t.len() / 2]
        })
        .collect()
}

/// Calls per sample for a batch of `n`: about 10^5 transitions per sample.
fn reps_for(n: usize) -> usize {
    (100_000 / n.max(1)).clamp(1, 10_000)
}

/// A plain streaming read of `data`: the time any evaluator must at least spend.
fn stream(data: &[Vec<f64>]) -> f64 {
    let mut acc = [0.0f64; 4];
    for col in data {
        let chunks = col.chunks_exact(4);
        let rest = chunks.remainder();
        for c in chunks {
            for k in 0..4 {
                acc[k] += c[k];
            }
        }
        for &x in rest {
            acc[0] += x;
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// The report's name for `backend` run with the default thread count.
fn threaded_name(backend: Backend) -> &'static str {
    match backend {
        Backend::Interp => "interp-threads",
        Backend::Jit => "jit-threads",
    }
}

pub fn run(file: &Path, ns: &[usize], format: Format) -> i32 {
    let Ok(bytes) = read(file) else {
        return super::EXIT_USAGE;
    };
    let name = file.display().to_string();
    let text = String::from_utf8_lossy(&bytes).into_owned();
    let compiled = match crate::compile(&name, &text) {
        Ok(c) => c,
        Err(f) => {
            eprint!("{}", f.render());
            return EXIT_ERRORS;
        }
    };
    let fastest = *Backend::ALL.last().expect("a backend");
    let compile = median_time(1, || {
        let c = crate::compile_unlinted(&name, &text).expect("compiled once already");
        black_box(Reward::new(c.checked.program, fastest).expect("backend compiles"));
    });
    let program = compiled.program();
    let mut runs = Vec::new();
    for &n in ns {
        let data = make_inputs(program, n);
        let bools: Vec<Vec<u8>> = data
            .iter()
            .map(|c| c.iter().map(|&x| x as u8).collect())
            .collect();
        let batch = Batch::of_inputs(&program.program().inputs, n, &data, &bools);
        let per = |d: Duration| d.as_secs_f64() * 1e9 / n.max(1) as f64;
        for &backend in Backend::ALL {
            let reward = match Reward::new(program.clone(), backend) {
                Ok(r) => r,
                Err(d) => {
                    eprint!("{}", crate::diagnostics::render_human(&d, &compiled.source));
                    return EXIT_ERRORS;
                }
            };
            // One thread, then (where a batch this large is cut) the
            // default thread count (`REWARDC_THREADS` or the cores).
            let threads = crate::default_threads();
            let mut settings = vec![(backend.name(), 1)];
            if crate::threads::blocks_for(n, threads) > 1 {
                settings.push((threaded_name(backend), threads));
            }
            let rewards: Vec<Reward> = settings
                .iter()
                .map(|&(_, t)| reward.with_threads(t))
                .collect();
            let mut evs: Vec<Evaluation> = settings
                .iter()
                .map(|_| Evaluation::zeros(program, n))
                .collect();
            let batch = &batch;
            let mut calls: Vec<Box<dyn FnMut() + '_>> = rewards
                .iter()
                .zip(&mut evs)
                .map(|(reward, ev)| -> Box<dyn FnMut() + '_> {
                    Box::new(move || {
                        reward
                            .evaluate_into(batch, &mut ev.outputs())
                            .expect("batch fits");
                        black_box(&*ev);
                    })
                })
                .collect();
            let times = median_times(reps_for(n), &mut calls);
            for ((name, threads), t) in settings.into_iter().zip(times) {
                runs.push(Run {
                    n,
                    backend: name,
                    threads,
                    ns_per_transition: per(t),
                    transitions_per_second: 1e9 / per(t),
                });
            }
        }
        let t = median_time(reps_for(n), || {
            black_box(stream(black_box(&data)));
        });
        runs.push(Run {
            n,
            backend: "memory-floor",
            threads: 1,
            ns_per_transition: per(t),
            transitions_per_second: 1e9 / per(t),
        });
    }
    let report = Report {
        compile_ms: compile.as_secs_f64() * 1e3,
        runs,
    };
    match format {
        Format::Json => outln!(
            "{}",
            serde_json::to_string(&report).expect("report serializes")
        ),
        Format::Human => {
            outln!(
                "{}: compile (parse + check + lower + {}) {:.3} ms median",
                name,
                fastest.name(),
                report.compile_ms
            );
            outln!(
                "{:>10}  {:<15} {:>7} {:>14} {:>18} {:>12}",
                "n",
                "backend",
                "threads",
                "ns/transition",
                "transitions/s",
                "x floor"
            );
            for r in &report.runs {
                let floor = report
                    .runs
                    .iter()
                    .find(|f| f.n == r.n && f.backend == "memory-floor")
                    .map_or(f64::NAN, |f| r.ns_per_transition / f.ns_per_transition);
                outln!(
                    "{:>10}  {:<15} {:>7} {:>14.3} {:>18.0} {:>12.2}",
                    r.n,
                    r.backend,
                    r.threads,
                    r.ns_per_transition,
                    r.transitions_per_second,
                    floor
                );
            }
        }
    }
    EXIT_OK
}
