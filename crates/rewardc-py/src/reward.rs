//! `NativeReward`: a newtype over [`rewardc::Reward`]. The Python class
//! `rewardc.Reward` wraps it and does the array-like conversion; this side
//! re-checks every array it is handed, so no call can reach a kernel with
//! buffers that do not fit.

use crate::convert::{value_from_py, value_to_py};
use crate::errors::{json_to_py, param_error, value_error};
use numpy::ndarray::Dimension;
use numpy::{
    Element, PyArray, PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyTuple;
use rewardc::ir::{Batch, Column, Outputs, Type, Value};
use serde_json::Value as Json;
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

/// A borrowed input array; the borrow is held while the kernel runs.
enum Held<'py> {
    F64(PyReadonlyArrayDyn<'py, f64>),
    U8(PyReadonlyArrayDyn<'py, u8>),
}

impl Held<'_> {
    fn column(&self, ty: Type) -> Result<Column<'_>, numpy::AsSliceError> {
        Ok(match (self, ty) {
            (Held::F64(a), Type::Vec3) => Column::Vec3(a.as_slice()?),
            (Held::F64(a), _) => Column::Scalar(a.as_slice()?),
            (Held::U8(a), _) => Column::Bool(a.as_slice()?),
        })
    }
}

/// Borrows `obj` as the column of `input` with `n` rows: float64 `(n,)` for
/// a scalar, float64 `(n, 3)` for a vec3, uint8 `(n,)` for a bool, C-contiguous.
fn hold<'py>(input: &rewardc::ir::Input, obj: &Bound<'py, PyAny>, n: usize) -> PyResult<Held<'py>> {
    let name = &input.name;
    let (held, shape, c_order) = match input.ty {
        Type::Scalar | Type::Vec3 => {
            let a = obj.cast::<PyArrayDyn<f64>>().map_err(|_| {
                value_error(format!(
                    "input `{name}` ({}) must be given as a float64 numpy array",
                    input.ty
                ))
            })?;
            (
                Held::F64(
                    a.try_readonly()
                        .map_err(|e| value_error(format!("input `{name}`: {e}")))?,
                ),
                a.shape().to_vec(),
                a.is_c_contiguous(),
            )
        }
        Type::Bool => {
            let a = obj.cast::<PyArrayDyn<u8>>().map_err(|_| {
                value_error(format!(
                    "input `{name}` (bool) must be given as a uint8 numpy array"
                ))
            })?;
            (
                Held::U8(
                    a.try_readonly()
                        .map_err(|e| value_error(format!("input `{name}`: {e}")))?,
                ),
                a.shape().to_vec(),
                a.is_c_contiguous(),
            )
        }
    };
    let want: &[usize] = if input.ty == Type::Vec3 {
        &[n, 3]
    } else {
        &[n]
    };
    if shape != want {
        return Err(value_error(format!(
            "input `{name}` ({}) must have shape {want:?}, got {shape:?}",
            input.ty
        )));
    }
    // `as_slice` accepts Fortran order too, which would read a vec3 column by column.
    if !c_order {
        return Err(value_error(format!("input `{name}` must be C-contiguous")));
    }
    Ok(held)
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
    fn params<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<Vec<(String, &'static str, Bound<'py, PyAny>)>> {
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
    /// declaration order (see `hold` for the layout). Returns a float64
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
        let held = program
            .inputs
            .iter()
            .zip(&columns)
            .map(|(i, c)| hold(i, c, n))
            .collect::<PyResult<Vec<_>>>()?;
        let batch_columns = held
            .iter()
            .zip(&program.inputs)
            .map(|(h, i)| {
                h.column(i.ty)
                    .map_err(|e| value_error(format!("input `{}`: {e}", i.name)))
            })
            .collect::<PyResult<Vec<_>>>()?;
        let batch = Batch {
            n,
            columns: batch_columns,
        };

        let rows = program.terms.len() + 1;
        if rows
            .checked_mul(n)
            .and_then(|len| len.checked_mul(8))
            .is_none_or(|bytes| bytes > isize::MAX as usize)
        {
            return Err(value_error(format!("{n} rows is too many to evaluate")));
        }
        let block = zeros::<f64, _>(py, (rows, n))?;
        let success = program
            .success
            .map(|_| zeros::<u8, _>(py, (n,)))
            .transpose()?;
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
            // Python may run while the kernel does: it reads only borrowed
            // inputs and writes only the fresh output arrays.
            py.detach(|| self.inner.evaluate_into(&batch, &mut out))
                .map_err(|e| value_error(e.to_string()))?;
        }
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
