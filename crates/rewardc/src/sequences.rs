//! Evaluation along sequences of transitions: what a HER buffer runs to
//! recompute, for a relabeled goal, the states that depend on the goal
//! from an episode's start up to a sampled transition.

use crate::reward::Reward;
use rewardc_ir::{Batch, BatchError, Column, ColumnMut, Outputs, StateColumn};

/// Why [`Reward::evaluate_sequences`] cannot run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SequenceError {
    /// The lengths, the carried states or the batch's rows do not fit.
    Shape(String),
    /// A step's batch or outputs do not fit the program.
    Batch(BatchError),
}

impl std::fmt::Display for SequenceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SequenceError::Shape(what) => f.write_str(what),
            SequenceError::Batch(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for SequenceError {}

impl From<BatchError> for SequenceError {
    fn from(e: BatchError) -> SequenceError {
        SequenceError::Batch(e)
    }
}

/// The same buffers, borrowed again for one step.
fn reborrow<'b>(out: &'b mut Outputs<'_>) -> Outputs<'b> {
    Outputs {
        total: &mut *out.total,
        terms: out.terms.iter_mut().map(|t| &mut **t).collect(),
        success: out.success.as_deref_mut(),
        states: out.states.iter_mut().map(ColumnMut::reborrow).collect(),
    }
}

/// The first `rows` rows of `column`, owned.
fn head(column: &Column<'_>, rows: usize) -> StateColumn {
    match *column {
        Column::Scalar(s) => StateColumn::Lanes(s[..rows].to_vec()),
        Column::Bool(s) => StateColumn::Bool(s[..rows].to_vec()),
        Column::Vec(w, s) => StateColumn::Lanes(s[..rows * usize::from(w)].to_vec()),
    }
}

/// The first `rows` rows of `column`.
fn prefix(column: Column<'_>, rows: usize) -> Column<'_> {
    match column {
        Column::Scalar(s) => Column::Scalar(&s[..rows]),
        Column::Bool(s) => Column::Bool(&s[..rows]),
        Column::Vec(w, s) => Column::Vec(w, &s[..rows * usize::from(w)]),
    }
}

/// Copies the first rows of a step's new value into the carried column.
fn carry(from: &ColumnMut<'_>, into: &mut StateColumn, rows: usize, width: usize) {
    match (from, into) {
        (ColumnMut::Lanes(src), StateColumn::Lanes(dst)) => {
            dst[..rows * width].copy_from_slice(&src[..rows * width]);
        }
        (ColumnMut::Bool(src), StateColumn::Bool(dst)) => {
            dst[..rows].copy_from_slice(&src[..rows]);
        }
        _ => unreachable!("a state's output has its input's kind (checked by check_call)"),
    }
}

impl Reward {
    /// Evaluates `lengths.len()` sequences of transitions, each from its
    /// first step to its last, and writes the last step's outputs of each
    /// sequence into row `b` of `out` (`lengths.len()` rows).
    ///
    /// `batch` is time-major: with `B = lengths.len()` and `T = lengths[0]`,
    /// it has `T * B` rows and row `t * B + b` is step `t` of sequence `b`
    /// (rows past a sequence's length are never read). `lengths` must not
    /// increase and be at least 1, so the sequences still running at step `t`
    /// are rows `0 ..` of that step: each step is one call of the backend on
    /// them, with no copy of the inputs. The states `carried` (indices into
    /// `Program::states`) take their value before step 0 from the batch and
    /// before every later step from the step before (the kernel's new
    /// value); every other input, other states included, is read from the
    /// batch at each step.
    pub fn evaluate_sequences(
        &self,
        batch: &Batch<'_>,
        lengths: &[usize],
        carried: &[usize],
        out: &mut Outputs<'_>,
    ) -> Result<(), SequenceError> {
        let p = self.program().program();
        let shape = |what: String| Err(SequenceError::Shape(what));
        let b = lengths.len();
        let steps = lengths.first().copied().unwrap_or(0);
        if let Some(w) = lengths.windows(2).find(|w| w[0] < w[1]) {
            return shape(format!(
                "sequence lengths must not increase, got {} before {}",
                w[0], w[1]
            ));
        }
        if lengths.last() == Some(&0) {
            return shape("every sequence needs at least one step".into());
        }
        if steps.checked_mul(b) != Some(batch.n) {
            return shape(format!(
                "the batch has {} rows, but {b} sequences of up to {steps} steps need {}",
                batch.n,
                steps.saturating_mul(b)
            ));
        }
        if out.total.len() != b {
            return shape(format!(
                "the outputs have {} rows, expected one per sequence ({b})",
                out.total.len()
            ));
        }
        if batch.columns.len() != p.inputs.len() {
            return Err(BatchError::InputCount {
                expected: p.inputs.len(),
                got: batch.columns.len(),
            }
            .into());
        }
        for (input, column) in p.inputs.iter().zip(&batch.columns) {
            let lanes = match column {
                Column::Scalar(s) => s.len(),
                Column::Bool(s) => s.len(),
                Column::Vec(_, s) => s.len(),
            };
            if column.ty() != input.ty || lanes != batch.n * input.ty.width() {
                return Err(BatchError::InputLength {
                    input: input.name.clone(),
                    expected: batch.n * input.ty.width(),
                    got: lanes,
                }
                .into());
            }
        }
        for (j, &k) in carried.iter().enumerate() {
            if k >= p.states.len() || carried[..j].contains(&k) {
                return shape(format!("carried state {k} is not a state, or given twice"));
            }
        }
        let slots: Vec<usize> = carried.iter().map(|&k| p.states[k].slot as usize).collect();
        let mut values: Vec<StateColumn> =
            slots.iter().map(|&i| head(&batch.columns[i], b)).collect();
        for t in 0..steps {
            let running = lengths.partition_point(|&l| l > t);
            let mut step = batch.rows(t * b, running);
            for (j, &i) in slots.iter().enumerate() {
                step.columns[i] = prefix(values[j].as_column(p.inputs[i].ty), running);
            }
            let (mut now, _) = reborrow(out).split_at(running);
            self.evaluate_into(&step, &mut now)?;
            for (j, &k) in carried.iter().enumerate() {
                carry(
                    &now.states[k],
                    &mut values[j],
                    running,
                    p.states[k].ty.width(),
                );
            }
        }
        Ok(())
    }
}
