//! Large batches across threads: rows are independent, so a batch of at
//! least [`PARALLEL_MIN_ROWS`] rows is cut into one contiguous block of
//! rows per thread and each block is evaluated by the same backend as the
//! whole would be. Every output lane is computed by exactly the operations
//! it would be computed by in one call, so the result is bit for bit the
//! single-thread one.
//!
//! The knob is one number, the threads a [`crate::Reward`] may use: the
//! `REWARDC_THREADS` environment variable (read once per process) or, for
//! one reward, [`crate::Reward::with_threads`]. Unset, it is the number of
//! cores. `1` never starts a thread. Scoped threads are started per call
//! (about 100 µs before a started thread runs, on the machine measured;
//! small next to the ≥ 400 µs a batch this large costs on the JIT) rather
//! than kept in a pool, so nothing survives a call: a process that forks
//! (Python's multiprocessing) inherits no pool it cannot use.

use rewardc_ir::{Batch, BatchError, ColumnMut, Outputs};
use std::sync::OnceLock;

/// Batches with fewer rows are evaluated on the calling thread. Measured
/// on the 2-core machine of docs/performance.md with
/// `examples/thread_blocks.rs` (JIT, `axes_priority`, idle machine): a
/// started thread begins its block about 100 µs after the call, so 2^16
/// rows (about 210 µs on one thread) took 1.29x as long on two, and 2^17
/// rows (about 430 µs) 0.87x.
pub const PARALLEL_MIN_ROWS: usize = 1 << 17;

/// The environment variable that sets the default thread count.
pub const THREADS_VAR: &str = "REWARDC_THREADS";

/// The most threads a batch is cut for (more is a typo, not a machine).
pub const MAX_THREADS: usize = 1024;

/// Blocks start at a multiple of this many rows, so that two threads never
/// write the same cache line of an output (64 rows of bytes, 8 of f64).
const BLOCK_ROWS: usize = 64;

/// Parses a `REWARDC_THREADS` value: a whole number from 1 to [`MAX_THREADS`].
pub fn parse_threads(text: &str) -> Result<usize, String> {
    match text.trim().parse::<usize>() {
        Ok(t) if (1..=MAX_THREADS).contains(&t) => Ok(t),
        _ => Err(format!(
            "`{THREADS_VAR}` is `{text}`: expected a whole number from 1 to {MAX_THREADS}"
        )),
    }
}

/// The threads a reward uses unless told otherwise: `REWARDC_THREADS` if
/// set, else the cores this process may run on. Read once per process; an
/// invalid value is reported once on stderr and ignored.
pub fn default_threads() -> usize {
    static DEFAULT: OnceLock<usize> = OnceLock::new();
    *DEFAULT.get_or_init(|| {
        let cores = || std::thread::available_parallelism().map_or(1, |n| n.get());
        match std::env::var(THREADS_VAR) {
            Ok(text) => parse_threads(&text).unwrap_or_else(|e| {
                eprintln!("warning: {e}; using {} (the cores)", cores());
                cores()
            }),
            Err(_) => cores(),
        }
    })
}

/// How many blocks a batch of `n` rows is cut into with `threads` threads.
pub(crate) fn blocks_for(n: usize, threads: usize) -> usize {
    if threads <= 1 || n < PARALLEL_MIN_ROWS {
        1
    } else {
        threads.min(n / BLOCK_ROWS).max(1)
    }
}

/// Runs `eval` on `blocks` contiguous row blocks of `batch` and `out`, the
/// first on the calling thread, the others on scoped threads. The caller
/// has checked that `batch` and `out` fit the program.
pub(crate) fn evaluate_blocks<F>(
    batch: &Batch<'_>,
    out: &mut Outputs<'_>,
    blocks: usize,
    eval: F,
) -> Result<(), BatchError>
where
    F: Fn(&Batch<'_>, &mut Outputs<'_>) -> Result<(), BatchError> + Sync,
{
    let n = batch.n;
    // Rows per block, rounded up to whole cache lines; the last is shorter.
    let per = n.div_ceil(blocks).div_ceil(BLOCK_ROWS) * BLOCK_ROWS;
    let mut parts = Vec::with_capacity(blocks);
    let mut rest = Outputs {
        total: &mut *out.total,
        terms: out.terms.iter_mut().map(|t| &mut **t).collect(),
        success: out.success.as_deref_mut(),
        states: out.states.iter_mut().map(ColumnMut::reborrow).collect(),
    };
    let mut start = 0;
    while start < n {
        let len = per.min(n - start);
        let (head, tail) = rest.split_at(len);
        parts.push((batch.rows(start, len), head));
        rest = tail;
        start += len;
    }
    let eval = &eval;
    std::thread::scope(|s| {
        let mut parts = parts.into_iter();
        let (first_batch, mut first_out) = parts.next().expect("n > 0 rows");
        let others: Vec<_> = parts
            .map(|(b, mut o)| s.spawn(move || eval(&b, &mut o)))
            .collect();
        let first = eval(&first_batch, &mut first_out);
        // Join every thread before answering, and re-raise a panic as is.
        let results: Vec<_> = others
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect();
        std::iter::once(first).chain(results).collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rewardc_ir::Column;

    #[test]
    fn small_batches_and_one_thread_stay_on_the_caller() {
        assert_eq!(blocks_for(PARALLEL_MIN_ROWS - 1, 8), 1);
        assert_eq!(blocks_for(1 << 20, 1), 1);
        assert_eq!(blocks_for(1 << 20, 0), 1);
        assert_eq!(blocks_for(PARALLEL_MIN_ROWS, 2), 2);
        assert_eq!(blocks_for(PARALLEL_MIN_ROWS, MAX_THREADS), MAX_THREADS);
    }

    #[test]
    fn blocks_run_on_their_own_threads_and_cover_every_row_once() {
        let n = PARALLEL_MIN_ROWS + 37;
        let xs: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let vs: Vec<f64> = (0..2 * n).map(|i| i as f64).collect();
        let batch = Batch {
            n,
            columns: vec![Column::Scalar(&xs), Column::Vec(2, &vs)],
        };
        let (mut total, mut term) = (vec![-1.0; n], vec![-1.0; n]);
        let mut success = vec![9u8; n];
        let mut out = Outputs {
            total: &mut total,
            terms: vec![&mut term],
            success: Some(&mut success),
            states: vec![],
        };
        let seen = std::sync::Mutex::new(Vec::new());
        evaluate_blocks(&batch, &mut out, 3, |b, o| {
            let Column::Scalar(x) = b.columns[0] else {
                unreachable!("as built")
            };
            let Column::Vec(2, v) = b.columns[1] else {
                unreachable!("as built")
            };
            seen.lock()
                .expect("no panic")
                .push((std::thread::current().id(), x[0] as usize, b.n));
            for r in 0..b.n {
                o.total[r] = x[r];
                o.terms[0][r] = v[2 * r + 1];
                o.success.as_deref_mut().expect("declared")[r] = (x[r] as usize % 2) as u8;
            }
            Ok(())
        })
        .expect("no error");
        let mut seen = seen.into_inner().expect("no panic");
        seen.sort_by_key(|s| s.1);
        let threads: std::collections::HashSet<_> = seen.iter().map(|s| s.0).collect();
        assert_eq!(threads.len(), 3, "{seen:?}");
        assert!(threads.contains(&std::thread::current().id()));
        // Contiguous blocks of whole cache lines, the last one shorter.
        let per = n.div_ceil(3).div_ceil(BLOCK_ROWS) * BLOCK_ROWS;
        let starts: Vec<(usize, usize)> = seen.iter().map(|s| (s.1, s.2)).collect();
        assert_eq!(starts, [(0, per), (per, per), (2 * per, n - 2 * per)]);
        for i in 0..n {
            assert_eq!(total[i], i as f64);
            assert_eq!(term[i], (2 * i + 1) as f64);
            assert_eq!(success[i], (i % 2) as u8);
        }
    }

    #[test]
    fn thread_counts_parse_or_say_why_not() {
        assert_eq!(parse_threads("2"), Ok(2));
        assert_eq!(parse_threads(" 16\n"), Ok(16));
        for bad in ["0", "-1", "two", "", "1025", "1.5"] {
            let e = parse_threads(bad).unwrap_err();
            assert!(e.contains(&format!("`{bad}`")), "{e}");
            assert!(e.contains("from 1 to 1024"), "{e}");
        }
    }
}
