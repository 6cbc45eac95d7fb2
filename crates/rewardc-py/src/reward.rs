//! `NativeReward`: a newtype over [`rewardc::Reward`], and `Evaluation`, its
//! result. The Python class `rewardc.Reward` wraps the first: a batch of
//! float64 C-order arrays is read here straight from the keyword arguments
//! (`evaluate_inputs`), anything else is converted in Python first and comes
//! back through `evaluate`. Either way this side checks every array it reads,
//! so no call can reach a kernel with buffers that do not fit, and copies the
//! inputs before it releases the GIL, so no other thread can free them under
//! the kernel.

use crate::convert::{value_from_py, value_to_py};
use crate::errors::{json_to_py, param_error, value_error};
use numpy::ndarray::Dimension;
use numpy::{
    Element, PyArray, PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyMemoryError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyString, PyTuple};
use rewardc::ir::{Batch, Column, Outputs, Type, Value};
use serde_json::Value as Json;
use std::cell::Cell;
use std::ops::Range;
use std::sync::Arc;

/// A compiled reward with its param values bound, and the backend that runs it. Immutable.
#[pyclass(frozen, module = "rewardc._native")]
pub struct NativeReward {
    inner: rewardc::Reward,
    /// The lints of the source it was compiled from, as diagnostic JSON
    /// (none when rebuilt from IR); shared by its `with_params` copies.
    warnings: Arc<Vec<Json>>,
    /// The names it reads and writes, shared by its copies and its results.
    names: Arc<Names>,
    /// What the Python layer knows of it (`rewardc.reward._Spec`), for the
    /// conversion of inputs the fast path does not take.
    spec: PyOnceLock<Py<PyAny>>,
}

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
        }
    }

    /// Whether a result made for `other` fits a reward with these names.
    fn same_outputs(&self, other: &Names) -> bool {
        self.term_strings == other.term_strings && self.has_success == other.has_success
    }
}

/// The keyword of `Reward.evaluate` that names a result to write into.
const OUT: &str = "out";

impl NativeReward {
    pub fn new(inner: rewardc::Reward, warnings: Vec<Json>) -> NativeReward {
        let names = Python::attach(|py| Names::of(py, inner.program().program()));
        NativeReward {
            inner,
            warnings: Arc::new(warnings),
            names: Arc::new(names),
            spec: PyOnceLock::new(),
        }
    }

    fn program(&self) -> &rewardc::Program {
        self.inner.program().program()
    }
}

/// Batches of at least this many rows run without the GIL, so that other
/// Python threads run meanwhile; smaller ones keep it, and then no Python
/// code runs between reading the inputs' layout and the kernel's last read.
///
/// Without the GIL the kernel reads private copies of the inputs, because
/// any other thread may then resize, refill or free the caller's arrays
/// (`ndarray.resize(refcheck=False)`, `ndarray.__setstate__`) however many
/// references this call holds. A numpy borrow held across that window is no
/// guard either: its release looks the array up by a data pointer that may
/// have changed, and panics.
///
/// The value is a round number, not a measured crossover. Above it a call
/// took 2.2-2.3x as long as reading in place (docs/reliability.md), and
/// other threads run only while the kernel does, not during the copy.
pub const RELEASE_GIL_ROWS: usize = 1 << 15;

/// An array of the kernel's element type for an input (its layout not yet checked).
enum Typed<'py> {
    F64(Bound<'py, PyArrayDyn<f64>>),
    U8(Bound<'py, PyArrayDyn<u8>>),
}

/// The caller's arrays, borrowed until the kernel returns (the GIL held
/// throughout), or, when small, copied.
enum Held<'py> {
    F64(PyReadonlyArrayDyn<'py, f64>),
    U8(PyReadonlyArrayDyn<'py, u8>),
    CopiedF64(Vec<f64>),
    CopiedU8(Vec<u8>),
}

/// Inputs of at most this many bytes are copied rather than borrowed when
/// the result is a fresh one: a numpy borrow registers the array in a table
/// shared by every extension and takes it out again, about 1,100
/// instructions an input (callgrind, docs/performance.md), more than a copy
/// of this many bytes costs. A result the caller passed is written with
/// every input borrowed: the copies would allocate, and the borrows are
/// what refuses an input that is a view of that result.
const COPY_INPUT_BYTES: usize = 2048;

impl<'py> Held<'py> {
    /// Reads `t` as the column of `input` with `n` rows, checking its layout
    /// again; a small one is copied if `copy_small`.
    fn read(
        input: &rewardc::ir::Input,
        t: &Typed<'py>,
        n: usize,
        copy_small: bool,
    ) -> PyResult<Held<'py>> {
        let copy_error =
            |e: numpy::AsSliceError| value_error(format!("input `{}`: {e}", input.name));
        Ok(match t {
            Typed::F64(a) if copy_small && a.len() * 8 <= COPY_INPUT_BYTES => {
                check_layout(input, a, n)?;
                Held::CopiedF64(a.to_vec().map_err(copy_error)?)
            }
            Typed::U8(a) if copy_small && a.len() <= COPY_INPUT_BYTES => {
                check_layout(input, a, n)?;
                Held::CopiedU8(a.to_vec().map_err(copy_error)?)
            }
            Typed::F64(a) => Held::F64(borrow(input, a, n)?),
            Typed::U8(a) => Held::U8(borrow(input, a, n)?),
        })
    }

    fn column(&self, ty: Type) -> Result<Column<'_>, numpy::AsSliceError> {
        Ok(match (self, ty) {
            (Held::F64(a), Type::Vec(w)) => Column::Vec(w, a.as_slice()?),
            (Held::F64(a), _) => Column::Scalar(a.as_slice()?),
            (Held::U8(a), _) => Column::Bool(a.as_slice()?),
            (Held::CopiedF64(v), Type::Vec(w)) => Column::Vec(w, v),
            (Held::CopiedF64(v), _) => Column::Scalar(v),
            (Held::CopiedU8(v), _) => Column::Bool(v),
        })
    }
}

/// `obj` as an array of the element type of `input`: float64 for a scalar
/// or a vector, uint8 for a bool (native byte order; numpy's dtype check).
fn typed<'py>(input: &rewardc::ir::Input, obj: &Bound<'py, PyAny>) -> PyResult<Typed<'py>> {
    let name = &input.name;
    match input.ty {
        Type::Bool => obj
            .cast::<PyArrayDyn<u8>>()
            .map(|a| Typed::U8(a.clone()))
            .map_err(|_| {
                value_error(format!(
                    "input `{name}` (bool) must be given as a uint8 numpy array"
                ))
            }),
        _ => obj
            .cast::<PyArrayDyn<f64>>()
            .map(|a| Typed::F64(a.clone()))
            .map_err(|_| {
                value_error(format!(
                    "input `{name}` ({}) must be given as a float64 numpy array",
                    input.ty
                ))
            }),
    }
}

/// The shape of the column of `input` with `n` rows: `[n, N]` for a `vecN`, else `[n]`.
/// (An array, not a `Vec`: it is made for every input of every call.)
fn shape_of(input: &rewardc::ir::Input, n: usize) -> Shape {
    match input.ty {
        Type::Vec(w) => Shape([n, w as usize], 2),
        _ => Shape([n, 0], 1),
    }
}

/// A column's shape: `[n]` or `[n, K]`.
struct Shape([usize; 2], usize);

impl std::ops::Deref for Shape {
    type Target = [usize];

    fn deref(&self) -> &[usize] {
        &self.0[..self.1]
    }
}

/// Checks that `a` fits as the column of `input` with `n` rows: its shape, C-contiguous, aligned.
fn check_layout<T: Element>(
    input: &rewardc::ir::Input,
    a: &Bound<'_, PyArrayDyn<T>>,
    n: usize,
) -> PyResult<()> {
    let name = &input.name;
    let want = shape_of(input, n);
    // One row may come without its row axis: `(K,)` for a vecK, `()` for a scalar.
    if a.shape() != &*want && !(n == 1 && a.shape() == &want[1..]) {
        return Err(value_error(format!(
            "input `{name}` ({}) must have shape {:?}, got {:?}",
            input.ty,
            &*want,
            a.shape()
        )));
    }
    // Checked apart: `as_slice` also takes Fortran order, which would read a vec3 column by column.
    if !a.is_c_contiguous() {
        return Err(value_error(format!("input `{name}` must be C-contiguous")));
    }
    if !a.is_aligned() {
        return Err(value_error(format!(
            "input `{name}` must be aligned to its element size"
        )));
    }
    Ok(())
}

impl Typed<'_> {
    fn check_layout(&self, input: &rewardc::ir::Input, n: usize) -> PyResult<()> {
        match self {
            Typed::F64(a) => check_layout(input, a, n),
            Typed::U8(a) => check_layout(input, a, n),
        }
    }
}

/// Borrows `a` as the column of `input` with `n` rows, checking its layout again.
fn borrow<'py, T: Element>(
    input: &rewardc::ir::Input,
    a: &Bound<'py, PyArrayDyn<T>>,
    n: usize,
) -> PyResult<PyReadonlyArrayDyn<'py, T>> {
    check_layout(input, a, n)?;
    a.try_readonly()
        .map_err(|e| value_error(format!("input `{}`: {e}", input.name)))
}

/// Memory for the inputs' private copies. Each thread keeps the last it used,
/// up to [`KEEP_SCRATCH_BYTES`], so that a large batch evaluated again and
/// again does not fault fresh pages in on every call (which costs more than
/// the copy itself).
struct Scratch {
    f64s: Vec<f64>,
    bytes: Vec<u8>,
}

/// The most scratch memory a thread keeps between calls.
const KEEP_SCRATCH_BYTES: usize = 128 << 20;

thread_local! {
    static SCRATCH: Cell<Scratch> = const { Cell::new(Scratch::new()) };
}

impl Scratch {
    const fn new() -> Scratch {
        Scratch {
            f64s: Vec::new(),
            bytes: Vec::new(),
        }
    }

    /// This thread's scratch, if it kept one.
    fn take() -> Scratch {
        SCRATCH.with(|s| s.replace(Scratch::new()))
    }

    /// Hands the memory back to this thread, unless it is too big to keep.
    fn keep(self) {
        if self.f64s.capacity() * 8 + self.bytes.capacity() <= KEEP_SCRATCH_BYTES {
            SCRATCH.with(|s| s.set(self));
        }
    }

    /// Copies each input (checking its layout again) and returns where its copy is.
    fn copy(
        &mut self,
        inputs: &[rewardc::ir::Input],
        typed: &[Typed<'_>],
        n: usize,
    ) -> PyResult<Vec<Range<usize>>> {
        let no_memory =
            |_| PyMemoryError::new_err(format!("no memory for a copy of {n} rows of inputs"));
        let (mut f64s, mut bytes) = (0, 0);
        for (i, t) in inputs.iter().zip(typed) {
            match t {
                Typed::F64(_) => f64s += shape_of(i, n).iter().product::<usize>(),
                Typed::U8(_) => bytes += n,
            }
        }
        self.f64s.clear();
        self.bytes.clear();
        self.f64s.try_reserve_exact(f64s).map_err(no_memory)?;
        self.bytes.try_reserve_exact(bytes).map_err(no_memory)?;
        inputs
            .iter()
            .zip(typed)
            .map(|(i, t)| {
                let slice_error =
                    |e: numpy::AsSliceError| value_error(format!("input `{}`: {e}", i.name));
                Ok(match t {
                    Typed::F64(a) => {
                        let start = self.f64s.len();
                        self.f64s
                            .extend_from_slice(borrow(i, a, n)?.as_slice().map_err(slice_error)?);
                        start..self.f64s.len()
                    }
                    Typed::U8(a) => {
                        let start = self.bytes.len();
                        self.bytes
                            .extend_from_slice(borrow(i, a, n)?.as_slice().map_err(slice_error)?);
                        start..self.bytes.len()
                    }
                })
            })
            .collect()
    }

    /// The columns of the copies made by [`Scratch::copy`].
    fn columns<'a>(
        &'a self,
        inputs: &[rewardc::ir::Input],
        typed: &[Typed<'_>],
        ranges: Vec<Range<usize>>,
    ) -> Vec<Column<'a>> {
        inputs
            .iter()
            .zip(typed)
            .zip(ranges)
            .map(|((i, t), r)| match (t, i.ty) {
                (Typed::F64(_), Type::Vec(w)) => Column::Vec(w, &self.f64s[r]),
                (Typed::F64(_), _) => Column::Scalar(&self.f64s[r]),
                (Typed::U8(_), _) => Column::Bool(&self.bytes[r]),
            })
            .collect()
    }
}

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
fn output<'py, T: Element, D: Dimension>(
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
    block: Py<PyArray2<f64>>,
    /// The success flags as a numpy array: made with the result, or, for a
    /// result the kernel wrote in Rust memory, the first time it is read
    /// (from `flags`). Unset when the reward declares no success.
    success: PyOnceLock<Py<PyArray1<bool>>>,
    /// A Rust-written result's success flags, for `success` to be made from.
    flags: Option<Box<[bool]>>,
    total: PyOnceLock<Py<PyArray1<f64>>>,
    terms: PyOnceLock<Py<PyDict>>,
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
    fn zeros(py: Python<'_>, names: &Arc<Names>, n: usize) -> PyResult<Evaluation> {
        let rows = names.terms.len() + 1;
        let len = checked_len(rows, n)?;
        let block = output::<f64, _>(py, (rows, n), len)?;
        let success = names
            .has_success
            .then(|| output::<bool, _>(py, n, n))
            .transpose()?;
        Ok(Evaluation {
            names: Arc::clone(names),
            n,
            block: block.unbind(),
            success: once(py, success.map(Bound::unbind)),
            flags: None,
            total: PyOnceLock::new(),
            terms: PyOnceLock::new(),
        })
    }

    /// A result made of `block` (the `(1 + terms, n)` outputs, row-major),
    /// which numpy takes over without a copy, and the success `flags`,
    /// which become a numpy array when first read.
    fn owned(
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
        })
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
    fn success_array<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<bool>>> {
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
    fn check_fits(&self, py: Python<'_>, names: &Names, n: usize) -> PyResult<()> {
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

    /// Pickles as the reward's name, the term names, the block and the success flags.
    #[allow(clippy::type_complexity)]
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(
        Bound<'py, PyAny>,
        (String, Vec<String>, Py<PyAny>, Py<PyAny>),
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
            ),
        ))
    }

    /// Unpickles a result (see `__reduce__`), checking that its arrays fit each other.
    #[staticmethod]
    fn _rebuild(
        py: Python<'_>,
        reward: String,
        terms: Vec<String>,
        block: Bound<'_, PyAny>,
        success: Option<Bound<'_, PyAny>>,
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
        };
        Ok(Evaluation {
            names: Arc::new(names),
            n,
            block: block.unbind(),
            success: once(py, success.map(Bound::unbind)),
            flags: None,
            total: PyOnceLock::new(),
            terms: PyOnceLock::new(),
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
fn checked_len(rows: usize, n: usize) -> PyResult<usize> {
    rows.checked_mul(n)
        .filter(|len| len.checked_mul(8).is_some_and(|b| b <= isize::MAX as usize))
        .ok_or_else(|| value_error(format!("{n} rows is too many to evaluate")))
}

thread_local! {
    /// The kernel's success bytes before they become bools (a thread keeps its buffer).
    static SUCCESS_BYTES: Cell<Vec<u8>> = const { Cell::new(Vec::new()) };
}

/// Reads the value of a keyword that names the result to write into.
fn as_result<'py>(out: &Bound<'py, PyAny>) -> PyResult<Bound<'py, Evaluation>> {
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

impl NativeReward {
    /// The inputs of `kwargs` if every one is a float64 C-order aligned
    /// array (exactly `numpy.ndarray`) of the shape its type asks for, with
    /// N rows or, when N is 1, a single row; and the result to write into,
    /// if `kwargs` names one (`into`, when given, is the result, even None).
    /// None when anything else is there: the caller
    /// converts and explains, and calls [`NativeReward::evaluate`].
    #[allow(clippy::type_complexity)]
    fn fast_inputs<'py>(
        &self,
        kwargs: &Bound<'py, PyDict>,
        into: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Option<(Vec<Typed<'py>>, usize, Option<Bound<'py, PyAny>>)>> {
        let py = kwargs.py();
        let inputs = &self.program().inputs;
        let mut expected = inputs.len();
        let mut out = into.cloned();
        if into.is_none() {
            if let Some(key) = &self.names.out {
                if let Some(o) = kwargs.get_item(key.bind(py))? {
                    expected += 1;
                    out = (!o.is_none()).then_some(o);
                }
            }
        }
        if kwargs.len() != expected {
            return Ok(None);
        }
        let mut typed = Vec::with_capacity(inputs.len());
        let (mut n, mut single) = (None, false);
        for (input, name) in inputs.iter().zip(&self.names.inputs) {
            let Some(value) = kwargs.get_item(name.bind(py))? else {
                return Ok(None);
            };
            if input.ty == Type::Bool {
                return Ok(None);
            }
            let Ok(a) = value.cast_exact::<PyArrayDyn<f64>>() else {
                return Ok(None);
            };
            if !a.is_c_contiguous() || !a.is_aligned() {
                return Ok(None);
            }
            let rows = match (input.ty, a.shape()) {
                (Type::Vec(w), &[rows, k]) if k == w as usize => Some(rows),
                (Type::Vec(w), &[k]) if k == w as usize => None,
                (Type::Vec(_), _) => return Ok(None),
                (_, &[rows]) => Some(rows),
                (_, &[]) => None,
                _ => return Ok(None),
            };
            match (rows, n) {
                (None, _) => single = true,
                (Some(r), None) => n = Some(r),
                (Some(r), Some(m)) if r == m => {}
                _ => return Ok(None),
            }
            typed.push(Typed::F64(a.clone()));
        }
        let n = n.unwrap_or(1);
        if single && n != 1 {
            return Ok(None);
        }
        Ok(Some((typed, n, out)))
    }

    /// The fast path, or the Python conversion when it does not apply.
    fn dispatch<'py>(
        &self,
        slf: &Bound<'py, NativeReward>,
        kwargs: Option<Bound<'py, PyDict>>,
        into: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        static CONVERTED: PyOnceLock<Py<PyAny>> = PyOnceLock::new();
        let py = slf.py();
        let kwargs = kwargs.unwrap_or_else(|| PyDict::new(py));
        match self.fast_inputs(&kwargs, into.as_ref())? {
            Some((typed, n, out)) => Ok(self.run(py, &typed, n, out)?.into_any()),
            None => {
                let explicit = into.is_some();
                let into = into.unwrap_or_else(|| py.None().into_bound(py));
                CONVERTED
                    .import(py, "rewardc.reward", "_evaluate_converted")?
                    .call1((slf, kwargs, into, explicit))
            }
        }
    }

    /// Evaluates `n` rows of `typed` (one checked array per input) into
    /// `out`, or into a fresh result.
    fn run<'py>(
        &self,
        py: Python<'py>,
        typed: &[Typed<'py>],
        n: usize,
        out: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, Evaluation>> {
        let program = self.program();
        let len = checked_len(program.terms.len() + 1, n)?;
        // Every allocation calls Python, which may run any code (a finalizer
        // that resizes an input, say): all of them come before the inputs'
        // layout is read or after the kernel's last read, and none between.
        let caller_owned = out.is_some();
        let mut target = match out {
            Some(out) => {
                let out = as_result(&out)?;
                out.get().check_fits(py, &self.names, n)?;
                Target::Numpy(out)
            }
            // A small fresh result is written in Rust-owned memory that numpy
            // takes over afterwards: no numpy borrow, no zero-filled arrays.
            None if len.saturating_mul(8) <= DIRECT_ZEROS_BYTES => Target::Owned(vec![0.0; len]),
            None => Target::Numpy(Bound::new(py, Evaluation::zeros(py, &self.names, n)?)?),
        };
        // A result the caller holds is reachable from other threads: it is
        // written with the GIL held, whatever its size.
        let release = n >= RELEASE_GIL_ROWS && !caller_owned;
        let mut scratch = Scratch::new();
        let held: Vec<Held<'py>>;
        let batch_columns = if release {
            scratch = Scratch::take();
            let ranges = scratch.copy(&program.inputs, typed, n)?;
            held = Vec::new();
            scratch.columns(&program.inputs, typed, ranges)
        } else {
            let copy_small = matches!(target, Target::Owned(_));
            held = program
                .inputs
                .iter()
                .zip(typed)
                .map(|(i, t)| Held::read(i, t, n, copy_small))
                .collect::<PyResult<Vec<_>>>()?;
            held.iter()
                .zip(&program.inputs)
                .map(|(h, i)| {
                    h.column(i.ty)
                        .map_err(|e| value_error(format!("input `{}`: {e}", i.name)))
                })
                .collect::<PyResult<Vec<_>>>()?
        };
        let batch = Batch {
            n,
            columns: batch_columns,
        };
        let overlap = |_| value_error(format!("`{OUT}` is also read as an input"));
        let mut block_rw = None;
        let mut success_rw = None;
        if let Target::Numpy(result) = &target {
            let ev = result.get();
            block_rw = Some(ev.block.bind(py).try_readwrite().map_err(overlap)?);
            // Made by `check_fits` or with the result: no allocation here.
            if let Some(s) = ev.success_array(py) {
                success_rw = Some(s.try_readwrite().map_err(overlap)?);
            }
        }
        let mut bytes = SUCCESS_BYTES.with(Cell::take);
        if self.names.has_success {
            bytes.clear();
            bytes
                .try_reserve(n)
                .map_err(|_| PyMemoryError::new_err(format!("no memory for {n} success flags")))?;
            bytes.resize(n, 0);
        }
        {
            let lanes: &mut [f64] = match (&mut target, &mut block_rw) {
                (Target::Owned(block), _) => block,
                (_, Some(rw)) => rw.as_slice_mut()?,
                (Target::Numpy(_), None) => unreachable!("a numpy result is borrowed above"),
            };
            let (total, rest) = lanes.split_at_mut(n);
            // `chunks_mut(0)` panics; with no rows every term buffer is empty.
            let terms: Vec<&mut [f64]> = if n == 0 {
                (0..program.terms.len())
                    .map(|_| <&mut [f64]>::default())
                    .collect()
            } else {
                rest.chunks_mut(n).collect()
            };
            let mut outputs = Outputs {
                total,
                terms,
                success: self.names.has_success.then_some(&mut bytes[..]),
            };
            let evaluated = if release {
                // Without the GIL the kernel reads only the private copies and
                // writes only the fresh outputs, which no Python code can reach.
                py.detach(|| self.inner.evaluate_into(&batch, &mut outputs))
            } else {
                self.inner.evaluate_into(&batch, &mut outputs)
            };
            evaluated.map_err(|e| value_error(e.to_string()))?;
        }
        if let Some(s) = success_rw.as_mut() {
            for (flag, &byte) in s.as_slice_mut()?.iter_mut().zip(&bytes) {
                *flag = byte != 0;
            }
        }
        // The kernel has made its last read: Python may run again from here.
        drop(batch);
        drop(held);
        drop(block_rw);
        drop(success_rw);
        scratch.keep();
        let result = match target {
            Target::Numpy(result) => result,
            Target::Owned(block) => {
                let flags = self
                    .names
                    .has_success
                    .then(|| bytes.iter().map(|&b| b != 0).collect());
                Bound::new(py, Evaluation::owned(py, &self.names, n, block, flags)?)?
            }
        };
        if bytes.capacity() <= KEEP_SCRATCH_BYTES {
            SUCCESS_BYTES.with(|b| b.set(bytes));
        }
        Ok(result)
    }
}

/// Where `run` writes: a result of numpy arrays (the caller's, or a large
/// fresh one), or the Rust-owned block of a small fresh one.
enum Target<'py> {
    Numpy(Bound<'py, Evaluation>),
    Owned(Vec<f64>),
}

#[pymethods]
impl NativeReward {
    /// The name after `reward`.
    #[getter]
    fn name(&self) -> &str {
        &self.program().name
    }

    /// The backend's name, e.g. `"interp"`.
    #[getter]
    fn backend(&self) -> &'static str {
        self.inner.backend().name()
    }

    #[getter]
    fn has_success(&self) -> bool {
        self.program().success.is_some()
    }

    #[getter]
    fn term_names(&self) -> Vec<String> {
        self.program()
            .terms
            .iter()
            .map(|t| t.name.clone())
            .collect()
    }

    /// `(name, type, range, source)` per input, in declaration order:
    /// `range` is `(lo, hi)` or None, `source` the IR's source object as a
    /// dict (`{"kind": "observation", "start": 0, "end": 3}`) or None.
    #[getter]
    fn inputs<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyTuple>>> {
        self.program()
            .inputs
            .iter()
            .map(|i| {
                let range = match &i.range {
                    Some(r) => {
                        PyTuple::new(py, [value_to_py(py, &r.lo)?, value_to_py(py, &r.hi)?])?
                            .into_any()
                    }
                    None => py.None().into_bound(py),
                };
                let source = match &i.source {
                    Some(s) => {
                        json_to_py(py, &serde_json::to_value(s).expect("sources serialize"))?
                    }
                    None => py.None().into_bound(py),
                };
                PyTuple::new(
                    py,
                    [
                        i.name.as_str().into_pyobject(py)?.into_any(),
                        i.ty.name().into_pyobject(py)?.into_any(),
                        range,
                        source,
                    ],
                )
            })
            .collect()
    }

    /// `(name, type, value)` per param, in declaration order, with the current values.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Vec<(String, String, Bound<'py, PyAny>)>> {
        self.program()
            .params
            .iter()
            .zip(self.inner.param_values())
            .map(|(p, v)| Ok((p.name.clone(), p.ty.name(), value_to_py(py, v)?)))
            .collect()
    }

    /// The overrides applied so far as `(name, value)`, oldest first.
    #[getter]
    fn overrides<'py>(&self, py: Python<'py>) -> PyResult<Vec<(String, Bound<'py, PyAny>)>> {
        let params = &self.program().params;
        self.inner
            .overrides()
            .iter()
            .map(|(i, v)| Ok((params[*i].name.clone(), value_to_py(py, v)?)))
            .collect()
    }

    /// The compiler's warnings and notes (lints), as diagnostic dicts.
    #[getter]
    fn warnings<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyAny>>> {
        self.warnings.iter().map(|d| json_to_py(py, d)).collect()
    }

    /// The checked IR as JSON (what `rewardc ir FILE` prints).
    #[getter]
    fn ir(&self) -> String {
        self.program().to_json_pretty()
    }

    /// The reward as a standalone Python module for `target` (`"jax"`,
    /// `"torch"` or `"numpy"`): what `rewardc emit --target TARGET` writes.
    fn emit(&self, target: &str) -> PyResult<String> {
        let target = rewardc::emit::Target::from_name(target).ok_or_else(|| {
            pyo3::exceptions::PyValueError::new_err(format!(
                "unknown emit target {target:?} (expected \"jax\", \"torch\" or \"numpy\")"
            ))
        })?;
        Ok(rewardc::emit::emit(self.inner.program(), target))
    }

    /// A copy with `overrides` (`(name, value)` pairs) applied on top of
    /// the current ones: same compiled code, no recompilation.
    fn with_params(
        &self,
        py: Python<'_>,
        overrides: Vec<(String, Bound<'_, PyAny>)>,
    ) -> PyResult<NativeReward> {
        let mut values: Vec<(String, Value)> = Vec::with_capacity(overrides.len());
        for (name, obj) in overrides {
            let value = value_from_py(&name, &obj).map_err(|d| param_error(py, &d))?;
            values.push((name, value));
        }
        let inner = self
            .inner
            .with_params(&values)
            .map_err(|d| param_error(py, &d))?;
        Ok(NativeReward {
            inner,
            warnings: Arc::clone(&self.warnings),
            names: Arc::clone(&self.names),
            spec: PyOnceLock::new(),
        })
    }

    /// `Reward.evaluate(**kwargs)`: evaluates the inputs given by name, into
    /// the result named `out` (unless an input has that name) or a fresh
    /// one. A batch of float64 C-order arrays of the right shapes is read
    /// here; anything else goes to `rewardc.reward._evaluate_converted`,
    /// which converts it (or names what does not fit) and comes back
    /// through `evaluate`.
    #[pyo3(signature = (**kwargs))]
    fn evaluate_kwargs<'py>(
        slf: &Bound<'py, Self>,
        kwargs: Option<Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        slf.get().dispatch(slf, kwargs, None)
    }

    /// `Reward.evaluate_into(result, **kwargs)`: `evaluate_kwargs` writing
    /// into `result`; every keyword is an input, `out` too.
    #[pyo3(signature = (result, /, **kwargs))]
    fn evaluate_kwargs_into<'py>(
        slf: &Bound<'py, Self>,
        result: Bound<'py, PyAny>,
        kwargs: Option<Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        slf.get().dispatch(slf, kwargs, Some(result))
    }

    /// The Python layer's description of this reward, if it set one.
    #[getter]
    fn spec(&self, py: Python<'_>) -> Option<Py<PyAny>> {
        self.spec.get(py).map(|s| s.clone_ref(py))
    }

    /// Sets the Python layer's description (the first one set stays).
    fn set_spec(&self, py: Python<'_>, spec: Py<PyAny>) {
        let _ = self.spec.set(py, spec);
    }

    /// Evaluates `n` transitions. `columns` holds one array per input in
    /// declaration order, C-contiguous and aligned: float64 `(n,)` for a
    /// scalar, float64 `(n, K)` for a vecK, uint8 `(n,)` for a bool (a single
    /// row may drop its row axis when `n` is 1). Writes into `out` (a result
    /// of this reward's `new_result(n)` or `evaluate`) if given, else into a
    /// fresh result, and returns it.
    #[pyo3(signature = (columns, n, out=None))]
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        columns: Vec<Bound<'py, PyAny>>,
        n: usize,
        out: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, Evaluation>> {
        let program = self.program();
        if columns.len() != program.inputs.len() {
            return Err(value_error(format!(
                "reward `{}` has {} inputs, got {} columns",
                program.name,
                program.inputs.len(),
                columns.len()
            )));
        }
        let typed = program
            .inputs
            .iter()
            .zip(&columns)
            .map(|(i, c)| {
                let t = typed(i, c)?;
                t.check_layout(i, n)?;
                Ok(t)
            })
            .collect::<PyResult<Vec<_>>>()?;
        self.run(py, &typed, n, out)
    }

    /// A zero-filled result of `n` rows, for `evaluate(..., out=)` to write into.
    fn new_result<'py>(&self, py: Python<'py>, n: usize) -> PyResult<Bound<'py, Evaluation>> {
        Bound::new(py, Evaluation::zeros(py, &self.names, n)?)
    }

    fn __repr__(&self) -> String {
        format!(
            "<NativeReward {} ({})>",
            self.program().name,
            self.inner.backend()
        )
    }
}
