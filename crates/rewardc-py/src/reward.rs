//! `NativeReward`: a newtype over [`rewardc::Reward`]. The Python class
//! `rewardc.Reward` wraps it and does the array-like conversion; this side
//! re-checks every array it is handed, so no call can reach a kernel with
//! buffers that do not fit, and copies the inputs before it releases the
//! GIL, so no other thread can free them under the kernel.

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
use pyo3::types::PyTuple;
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
}

impl NativeReward {
    pub fn new(inner: rewardc::Reward, warnings: Vec<Json>) -> NativeReward {
        NativeReward {
            inner,
            warnings: Arc::new(warnings),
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

/// The caller's arrays, borrowed until the kernel returns (the GIL held throughout).
enum Held<'py> {
    F64(PyReadonlyArrayDyn<'py, f64>),
    U8(PyReadonlyArrayDyn<'py, u8>),
}

impl Held<'_> {
    fn column(&self, ty: Type) -> Result<Column<'_>, numpy::AsSliceError> {
        Ok(match (self, ty) {
            (Held::F64(a), Type::Vec(w)) => Column::Vec(w, a.as_slice()?),
            (Held::F64(a), _) => Column::Scalar(a.as_slice()?),
            (Held::U8(a), _) => Column::Bool(a.as_slice()?),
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
fn shape_of(input: &rewardc::ir::Input, n: usize) -> Vec<usize> {
    if let Type::Vec(w) = input.ty {
        vec![n, w as usize]
    } else {
        vec![n]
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
    if a.shape() != want.as_slice() {
        return Err(value_error(format!(
            "input `{name}` ({}) must have shape {want:?}, got {:?}",
            input.ty,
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
        })
    }

    /// Evaluates `n` transitions. `columns` holds one array per input in
    /// declaration order, C-contiguous and aligned: float64 `(n,)` for a
    /// scalar, float64 `(n, 3)` for a vec3, uint8 `(n,)` for a bool. Returns a float64
    /// `(1 + terms, n)` array — the total, then each term — and the success
    /// flags as a uint8 `(n,)` array, or None.
    #[allow(clippy::type_complexity)]
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        columns: Vec<Bound<'py, PyAny>>,
        n: usize,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Option<Bound<'py, PyArray1<u8>>>)> {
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
        let rows = program.terms.len() + 1;
        if rows
            .checked_mul(n)
            .and_then(|len| len.checked_mul(8))
            .is_none_or(|bytes| bytes > isize::MAX as usize)
        {
            return Err(value_error(format!("{n} rows is too many to evaluate")));
        }
        let release = n >= RELEASE_GIL_ROWS;
        // Every allocation calls Python, which may run any code (a finalizer
        // that resizes an input, say): all of them come before the inputs'
        // layout is read, and none after.
        let block = zeros::<f64, _>(py, (rows, n))?;
        let success = program
            .success
            .map(|_| zeros::<u8, _>(py, (n,)))
            .transpose()?;
        let mut scratch = Scratch::new();
        let held: Vec<Held<'py>>;
        let batch_columns = if release {
            scratch = Scratch::take();
            let ranges = scratch.copy(&program.inputs, &typed, n)?;
            held = Vec::new();
            scratch.columns(&program.inputs, &typed, ranges)
        } else {
            held = program
                .inputs
                .iter()
                .zip(&typed)
                .map(|(i, t)| match t {
                    Typed::F64(a) => borrow(i, a, n).map(Held::F64),
                    Typed::U8(a) => borrow(i, a, n).map(Held::U8),
                })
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
        {
            let mut block_rw = block.readwrite();
            let mut success_rw = success.as_ref().map(|s| s.readwrite());
            let lanes = block_rw.as_slice_mut()?;
            let (total, rest) = lanes.split_at_mut(n);
            // `chunks_mut(0)` panics; with no rows every term buffer is empty.
            let terms: Vec<&mut [f64]> = if n == 0 {
                (0..rows - 1).map(|_| <&mut [f64]>::default()).collect()
            } else {
                rest.chunks_mut(n).collect()
            };
            let success_lanes = match success_rw.as_mut() {
                Some(s) => Some(s.as_slice_mut()?),
                None => None,
            };
            let mut out = Outputs {
                total,
                terms,
                success: success_lanes,
            };
            let result = if release {
                // Without the GIL the kernel reads only the private copies and
                // writes only the fresh outputs, which no Python code can reach.
                py.detach(|| self.inner.evaluate_into(&batch, &mut out))
            } else {
                self.inner.evaluate_into(&batch, &mut out)
            };
            result.map_err(|e| value_error(e.to_string()))?;
        }
        drop(batch);
        drop(held);
        scratch.keep();
        Ok((block, success))
    }

    fn __repr__(&self) -> String {
        format!(
            "<NativeReward {} ({})>",
            self.program().name,
            self.inner.backend()
        )
    }
}
