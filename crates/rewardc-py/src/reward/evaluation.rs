//! `Evaluation`, the result of evaluating a reward on a batch: its output
//! arrays (made zero-filled, taken over from Rust memory, or a large
//! result's arrays that nothing reaches any more, kept in [`Spares`]), the
//! views Python reads, its pickling, and the checks that a result passed
//! back to be written into fits the reward and the batch.

use super::{Names, OUT};
use crate::errors::value_error;
use numpy::ndarray::Dimension;
use numpy::{Element, PyArray, PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyString};
use std::sync::{Arc, Mutex, MutexGuard};

/// `numpy.zeros(shape, dtype)`, called through Python so that an
/// allocation that fails raises `MemoryError` (`PyArray::zeros` panics).
fn zeros<'py, T: Element, D: Dimension>(
    py: Python<'py>,
    shape: impl IntoPyObject<'py>,
) -> PyResult<Bound<'py, PyArray<T, D>>> {
    static ZEROS: PyOnceLock<Py<PyAny>> = PyOnceLock::new();
    let zeros = ZEROS.import(py, "numpy", "zeros")?;
    Ok(zeros
        .call1((shape, numpy::dtype::<T>(py)))?
        .cast_into::<PyArray<T, D>>()?)
}

/// Fresh output arrays of more bytes than this are made by `numpy.zeros`
/// through Python, which raises `MemoryError` when it cannot allocate
/// (`PyArray::zeros`, the faster call used below it, would panic).
const DIRECT_ZEROS_BYTES: usize = 16 << 20;

/// Zero-filled float64 or bool outputs, the fast way when they are small.
pub(super) fn output<'py, T: Element, D: Dimension>(
    py: Python<'py>,
    dims: D::Pattern,
    len: usize,
) -> PyResult<Bound<'py, PyArray<T, D>>>
where
    D::Pattern: numpy::ndarray::IntoDimension<Dim = D> + for<'a> IntoPyObject<'a>,
{
    if len.saturating_mul(std::mem::size_of::<T>()) <= DIRECT_ZEROS_BYTES {
        Ok(PyArray::zeros(py, dims, false))
    } else {
        zeros::<T, D>(py, dims)
    }
}

/// Fresh results of at least this many output bytes are made of a reward's
/// [`Spares`]. Below it the block is a Rust `Vec` that numpy takes over,
/// which the allocator serves from memory it already has.
pub(super) const SPARE_MIN_BYTES: usize = 256 << 10;

/// How many arrays of each kind a reward keeps: two, so that
/// `ev = reward.evaluate(...)` in a loop, which holds the last result
/// while the next is made, finds the one before it free.
const SPARES: usize = 2;

/// The largest array a reward keeps (a bigger one is made for each call).
const KEEP_SPARE_BYTES: usize = 128 << 20;

/// The output arrays of a reward's large fresh results, kept so that the
/// next result of the same shape is written into memory that is already
/// there. A fresh numpy array of that size is memory the kernel faults in
/// page by page as it writes (`numpy.zeros` maps it from the system): at
/// N = 10^6 that cost more than the kernel (docs/performance.md), and
/// numba's `numpy.empty` outputs are served from the allocator's free
/// memory instead.
///
/// An array is written again only when nothing but this list reaches it:
/// a reference count of one (every view of a result's block, its `total`
/// and `terms` rows, a `memoryview` or a pickle's tuple holds a reference
/// to the block; numpy arrays are not tracked by the cycle collector, so no
/// `gc` call finds one), no weak reference to it, and writable again
/// (`flags.writeable` may have been cleared through a view's `base`). So
/// results that are alive never share memory, as before; what a caller
/// can no longer reach is reused. The kernel writes every lane of every
/// output, so a kept array needs no zeroing.
pub(super) struct Spares {
    blocks: Mutex<Vec<Py<PyArray2<f64>>>>,
    flags: Mutex<Vec<Py<PyArray1<bool>>>>,
}

impl Spares {
    pub(super) fn new() -> Spares {
        Spares {
            blocks: Mutex::new(Vec::new()),
            flags: Mutex::new(Vec::new()),
        }
    }
}

/// The list, even if a thread panicked while holding it (it holds only arrays).
fn lock<T>(kept: &Mutex<T>) -> MutexGuard<'_, T> {
    kept.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// An array of `shape` from `kept` that nothing else reaches, or a new one
/// from `make`, which `kept` then keeps (the newest [`SPARES`]).
///
/// The lock is never held while Python runs (the weak reference count and
/// `make` call it): another thread could take the GIL there and wait on
/// the lock while holding it. A thread that finds the list taken meanwhile
/// makes a new array.
fn spare<'py, T: Element, D: Dimension>(
    py: Python<'py>,
    kept: &Mutex<Vec<Py<PyArray<T, D>>>>,
    shape: &[usize],
    make: impl FnOnce() -> PyResult<Bound<'py, PyArray<T, D>>>,
) -> PyResult<Bound<'py, PyArray<T, D>>> {
    static WEAKREFS: PyOnceLock<Py<PyAny>> = PyOnceLock::new();
    let mut mine = std::mem::take(&mut *lock(kept));
    let mut found = None;
    for (i, a) in mine.iter().enumerate() {
        let bound = a.bind(py);
        // Deprecated for `ffi::Py_REFCNT`, which is `unsafe`, and the
        // workspace forbids `unsafe` outside the JIT; this is the same read.
        #[allow(deprecated)]
        let only_here = a.get_refcnt(py) == 1;
        if only_here
            && bound.shape() == shape
            && bound.is_c_contiguous()
            && WEAKREFS
                .import(py, "weakref", "getweakrefcount")?
                .call1((bound,))?
                .extract::<usize>()?
                == 0
            && bound.try_readwrite().is_ok()
        {
            found = Some(i);
            break;
        }
    }
    let array = match found {
        Some(i) => {
            let a = mine.remove(i);
            let bound = a.bind(py).clone();
            mine.push(a);
            bound
        }
        None => {
            let a = make()?;
            if a.len().saturating_mul(std::mem::size_of::<T>()) <= KEEP_SPARE_BYTES {
                mine.push(a.clone().unbind());
            }
            a
        }
    };
    // Dropped after the lock is released: freeing an array runs no Python
    // code, but nothing needs the lock for it either.
    let evicted: Vec<_> = {
        let mut list = lock(kept);
        list.append(&mut mine);
        let extra = list.len().saturating_sub(SPARES);
        list.drain(..extra).collect()
    };
    drop(evicted);
    Ok(array)
}

/// The result of evaluating a reward on `n` transitions: the total and the
/// terms are the rows of one float64 `(1 + terms, n)` block, made in one
/// allocation, and `success` is a bool `(n,)` array (or None). The row
/// views and the `terms` dict are made the first time they are asked for.
/// `Reward.evaluate_into` (`evaluate(out=...)`) writes a new batch into it
/// in place.
#[pyclass(frozen, module = "rewardc._native", name = "Evaluation")]
pub struct Evaluation {
    names: Arc<Names>,
    n: usize,
    pub(super) block: Py<PyArray2<f64>>,
    /// The success flags as a numpy array: made with the result, or, for a
    /// result the kernel wrote in Rust memory, the first time it is read
    /// (from `flags`). Unset when the reward declares no success.
    success: PyOnceLock<Py<PyArray1<bool>>>,
    /// A Rust-written result's success flags, for `success` to be made from.
    flags: Option<Box<[bool]>>,
    total: PyOnceLock<Py<PyArray1<f64>>>,
    terms: PyOnceLock<Py<PyDict>>,
    /// Each state's value after the step, by name (set by each run; None
    /// for a reward without state).
    state: Mutex<Option<Py<PyDict>>>,
}

/// A `PyOnceLock` holding `value`, if any.
fn once<T>(py: Python<'_>, value: Option<Py<T>>) -> PyOnceLock<Py<T>> {
    let lock = PyOnceLock::new();
    if let Some(v) = value {
        // A fresh lock: `set` cannot find it set.
        let _ = lock.set(py, v);
    }
    lock
}

impl Evaluation {
    /// A zero-filled result of `n` rows for a reward with `names`.
    pub(super) fn zeros(py: Python<'_>, names: &Arc<Names>, n: usize) -> PyResult<Evaluation> {
        let rows = names.terms.len() + 1;
        let len = checked_len(rows, n)?;
        let block = output::<f64, _>(py, (rows, n), len)?;
        let success = names
            .has_success
            .then(|| output::<bool, _>(py, n, n))
            .transpose()?;
        Ok(Evaluation::of_arrays(py, names, n, block, success))
    }

    /// A result of `n` rows for the kernel to write every lane of: arrays
    /// of the reward's [`Spares`] that nothing else reaches, or new
    /// zero-filled ones.
    pub(super) fn fresh(py: Python<'_>, names: &Arc<Names>, n: usize) -> PyResult<Evaluation> {
        let rows = names.terms.len() + 1;
        let len = checked_len(rows, n)?;
        let block = spare(py, &names.spares.blocks, &[rows, n], || {
            output::<f64, _>(py, (rows, n), len)
        })?;
        let success = names
            .has_success
            .then(|| {
                spare(py, &names.spares.flags, &[n], || {
                    output::<bool, _>(py, n, n)
                })
            })
            .transpose()?;
        Ok(Evaluation::of_arrays(py, names, n, block, success))
    }

    fn of_arrays(
        py: Python<'_>,
        names: &Arc<Names>,
        n: usize,
        block: Bound<'_, PyArray2<f64>>,
        success: Option<Bound<'_, PyArray1<bool>>>,
    ) -> Evaluation {
        Evaluation {
            names: Arc::clone(names),
            n,
            block: block.unbind(),
            success: once(py, success.map(Bound::unbind)),
            flags: None,
            total: PyOnceLock::new(),
            terms: PyOnceLock::new(),
            state: Mutex::new(None),
        }
    }

    /// A result made of `block` (the `(1 + terms, n)` outputs, row-major),
    /// which numpy takes over without a copy, and the success `flags`,
    /// which become a numpy array when first read.
    pub(super) fn owned(
        py: Python<'_>,
        names: &Arc<Names>,
        n: usize,
        block: Vec<f64>,
        flags: Option<Box<[bool]>>,
    ) -> PyResult<Evaluation> {
        let rows = names.terms.len() + 1;
        let block = numpy::ndarray::Array2::from_shape_vec((rows, n), block)
            .map_err(|e| value_error(format!("internal error: result block: {e}")))?;
        Ok(Evaluation {
            names: Arc::clone(names),
            n,
            block: PyArray2::from_owned_array(py, block).unbind(),
            success: PyOnceLock::new(),
            flags,
            total: PyOnceLock::new(),
            terms: PyOnceLock::new(),
            state: Mutex::new(None),
        })
    }

    /// Sets the states' values after the step (a dict of arrays by name).
    pub(super) fn set_state(&self, state: Option<Py<PyDict>>) {
        *lock(&self.state) = state;
    }

    /// Row `k` of the block (0 is the total, `1 + i` term `i`), as a view.
    fn row<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Py<PyArray1<f64>>> {
        Ok(self
            .block
            .bind(py)
            .get_item(k)?
            .cast_into::<PyArray1<f64>>()?
            .unbind())
    }

    /// The success flags as a numpy array (made now if this result has
    /// them only in Rust memory), or None when the reward declares none.
    pub(super) fn success_array<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<bool>>> {
        if !self.names.has_success {
            return None;
        }
        let flags = self.flags.as_deref().unwrap_or(&[]);
        let array = self
            .success
            .get_or_init(py, || PyArray1::from_slice(py, flags).unbind());
        Some(array.bind(py).clone())
    }

    /// Checks that this result can take the outputs of `n` rows of a reward
    /// with `names`. Makes its success array if it has none yet, so that no
    /// allocation comes after the inputs are read.
    pub(super) fn check_fits(&self, py: Python<'_>, names: &Names, n: usize) -> PyResult<()> {
        if !std::ptr::eq(&*self.names, names) && !self.names.same_outputs(names) {
            return Err(value_error(format!(
                "`{OUT}` is a result of reward `{}`, whose terms differ from those of reward `{}`",
                self.names.reward, names.reward
            )));
        }
        if self.n != n {
            return Err(value_error(format!(
                "`{OUT}` holds {} rows but the inputs have {n}: make it with `new_result({n})`",
                self.n
            )));
        }
        let rows = names.terms.len() + 1;
        let block = self.block.bind(py);
        let success_fits = self
            .success_array(py)
            .is_none_or(|s| s.shape() == [n] && s.is_c_contiguous() && s.is_aligned());
        if block.shape() != [rows, n] || !block.is_c_contiguous() || !success_fits {
            return Err(value_error(format!(
                "the arrays of `{OUT}` were resized or replaced: make a new result"
            )));
        }
        Ok(())
    }
}

#[pymethods]
impl Evaluation {
    /// float64 `(N,)`: the reward of each transition, the sum of the terms.
    #[getter]
    fn total<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(self
            .total
            .get_or_try_init(py, || self.row(py, 0))?
            .bind(py)
            .clone())
    }

    /// Each term's float64 `(N,)` values by name, in declaration order.
    #[getter]
    fn terms<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let terms = self.terms.get_or_try_init(py, || {
            let dict = PyDict::new(py);
            for (k, name) in self.names.terms.iter().enumerate() {
                dict.set_item(name.bind(py), self.row(py, k + 1)?)?;
            }
            Ok::<_, PyErr>(dict.unbind())
        })?;
        Ok(terms.bind(py).clone())
    }

    /// bool `(N,)`: whether each transition succeeded; None when the reward declares no success.
    #[getter]
    fn success<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<bool>>> {
        self.success_array(py)
    }

    /// Each state's value after the step by name: float64 `(N,)` or `(N, K)`,
    /// bool `(N,)`; empty for a reward without state.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyDict> {
        match &*lock(&self.state) {
            Some(d) => d.bind(py).clone(),
            None => PyDict::new(py),
        }
    }

    /// Pickles as the reward's name, the term names, the block, the success flags and the state.
    #[allow(clippy::type_complexity)]
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(
        Bound<'py, PyAny>,
        (String, Vec<String>, Py<PyAny>, Py<PyAny>, Py<PyAny>),
    )> {
        let py = slf.py();
        let ev = slf.get();
        let success = match ev.success_array(py) {
            Some(s) => s.into_any().unbind(),
            None => py.None(),
        };
        Ok((
            slf.get_type().getattr("_rebuild")?,
            (
                ev.names.reward.clone(),
                ev.names.term_strings.clone(),
                ev.block.clone_ref(py).into_any(),
                success,
                match &*lock(&ev.state) {
                    Some(d) => d.clone_ref(py).into_any(),
                    None => py.None(),
                },
            ),
        ))
    }

    /// Unpickles a result (see `__reduce__`), checking that its arrays fit
    /// each other (a result pickled before states existed has none).
    #[staticmethod]
    #[pyo3(signature = (reward, terms, block, success, state=None))]
    fn _rebuild(
        py: Python<'_>,
        reward: String,
        terms: Vec<String>,
        block: Bound<'_, PyAny>,
        success: Option<Bound<'_, PyAny>>,
        state: Option<Bound<'_, PyDict>>,
    ) -> PyResult<Evaluation> {
        let bad = || value_error("not a pickled result: its arrays do not fit its terms");
        let block = block.cast_into::<PyArray2<f64>>().map_err(|_| bad())?;
        let [rows, n] = block.shape() else {
            return Err(bad());
        };
        let (rows, n) = (*rows, *n);
        let success = success
            .map(|s| s.cast_into::<PyArray1<bool>>().map_err(|_| bad()))
            .transpose()?;
        if rows != terms.len() + 1
            || !block.is_c_contiguous()
            || success
                .as_ref()
                .is_some_and(|s| s.shape() != [n] || !s.is_c_contiguous())
        {
            return Err(bad());
        }
        let names = Names {
            reward,
            inputs: Vec::new(),
            terms: terms
                .iter()
                .map(|t| PyString::new(py, t).unbind())
                .collect(),
            term_strings: terms,
            has_success: success.is_some(),
            out: None,
            spares: Spares::new(),
        };
        Ok(Evaluation {
            names: Arc::new(names),
            n,
            block: block.unbind(),
            success: once(py, success.map(Bound::unbind)),
            flags: None,
            total: PyOnceLock::new(),
            terms: PyOnceLock::new(),
            state: Mutex::new(state.map(Bound::unbind)),
        })
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let terms: Vec<String> = self
            .names
            .terms
            .iter()
            .map(|t| t.bind(py).to_string())
            .collect();
        let success = if self.names.has_success {
            ", success"
        } else {
            ""
        };
        format!(
            "<Evaluation of reward {}: {} rows; terms ({}){success}>",
            self.names.reward,
            self.n,
            terms.join(", ")
        )
    }
}

/// `rows * n` float64 lanes, or an error if that many bytes cannot exist.
pub(super) fn checked_len(rows: usize, n: usize) -> PyResult<usize> {
    rows.checked_mul(n)
        .filter(|len| len.checked_mul(8).is_some_and(|b| b <= isize::MAX as usize))
        .ok_or_else(|| value_error(format!("{n} rows is too many to evaluate")))
}

/// Reads the value of a keyword that names the result to write into.
pub(super) fn as_result<'py>(out: &Bound<'py, PyAny>) -> PyResult<Bound<'py, Evaluation>> {
    out.cast::<Evaluation>().cloned().map_err(|_| {
        let ty = out
            .get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_default();
        value_error(format!(
            "`{OUT}` must be a result of `evaluate` or `new_result`, got `{ty}`"
        ))
    })
}
