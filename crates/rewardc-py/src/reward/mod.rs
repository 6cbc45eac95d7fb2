//! `NativeReward`: a newtype over [`rewardc::Reward`], and `Evaluation`, its
//! result. The Python class `rewardc.Reward` wraps the first: a batch of
//! float64 C-order arrays is read here straight from the keyword arguments
//! (`evaluate_kwargs`), anything else is converted in Python first and comes
//! back through `evaluate`. Either way this side checks every array it reads,
//! so no call can reach a kernel with buffers that do not fit, and copies the
//! inputs before it releases the GIL (the interpreter's large batches only:
//! the JIT reads in place with the GIL held), so no other thread can free
//! them under the kernel.
//!
//! The parts:
//!
//! - [`input`]: reading the inputs: each array's element type and layout
//!   checked, then borrowed or copied (the GIL's release and the
//!   per-thread scratch memory for the copies);
//! - [`evaluation`]: `Evaluation`, the result, and the output arrays it is
//!   made of (a large fresh result's, kept for the next one: `Spares`);
//! - [`native`]: `NativeReward`: the fast path that reads the keyword
//!   arguments, the run of the kernel over a batch, and the methods the
//!   Python class calls.

mod evaluation;
mod input;
mod native;

pub use evaluation::Evaluation;
pub use input::RELEASE_GIL_ROWS;
pub use native::NativeReward;

use pyo3::prelude::*;
use pyo3::types::PyString;

/// The names a program reads and writes, as Python strings made once (the
/// keyword arguments are looked up by them), and what its results hold.
struct Names {
    /// The reward's name.
    reward: String,
    /// One per input, in declaration order (interned).
    inputs: Vec<Py<PyString>>,
    /// One per term, in declaration order.
    terms: Vec<Py<PyString>>,
    /// The same, to compare a result with a reward.
    term_strings: Vec<String>,
    has_success: bool,
    /// `"out"`, the keyword of the result to write into, unless an input has that name.
    out: Option<Py<PyString>>,
    /// The arrays of large fresh results, for the next ones (shared by the
    /// reward's `with_params` copies, which make results of the same shape).
    spares: evaluation::Spares,
}

impl Names {
    fn of(py: Python<'_>, program: &rewardc::Program) -> Names {
        let declares_out = program.inputs.iter().any(|i| i.name == OUT);
        Names {
            reward: program.name.clone(),
            inputs: program
                .inputs
                .iter()
                .map(|i| PyString::intern(py, &i.name).unbind())
                .collect(),
            terms: program
                .terms
                .iter()
                .map(|t| PyString::new(py, &t.name).unbind())
                .collect(),
            term_strings: program.terms.iter().map(|t| t.name.clone()).collect(),
            has_success: program.success.is_some(),
            out: (!declares_out).then(|| PyString::intern(py, OUT).unbind()),
            spares: evaluation::Spares::new(),
        }
    }

    /// Whether a result made for `other` fits a reward with these names.
    fn same_outputs(&self, other: &Names) -> bool {
        self.term_strings == other.term_strings && self.has_success == other.has_success
    }
}

/// The keyword of `Reward.evaluate` that names a result to write into.
const OUT: &str = "out";
