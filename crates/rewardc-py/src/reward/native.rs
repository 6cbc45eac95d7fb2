//! `NativeReward`, the reward the Python class `rewardc.Reward` wraps: the
//! fast path that takes a batch straight from the keyword arguments (or
//! hands it to Python to convert), the run of the kernel over a batch into
//! a result, and the methods and properties Python reads.

use super::evaluation::{as_result, checked_len, Evaluation, SPARE_MIN_BYTES};
use super::input::{releases_gil, typed, Held, Scratch, Typed, KEEP_SCRATCH_BYTES};
use super::{Names, OUT};
use crate::convert::{value_from_py, value_to_py};
use crate::errors::{json_to_py, param_error, value_error};
use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::PyMemoryError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple};
use rewardc::ir::{Batch, Outputs, StateColumn, Type, Value};
use serde_json::Value as Json;
use std::cell::Cell;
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

thread_local! {
    /// The kernel's success bytes before they become bools (a thread keeps its buffer).
    static SUCCESS_BYTES: Cell<Vec<u8>> = const { Cell::new(Vec::new()) };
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
            None if len.saturating_mul(8) < SPARE_MIN_BYTES => Target::Owned(vec![0.0; len]),
            None => Target::Numpy(Bound::new(py, Evaluation::fresh(py, &self.names, n)?)?),
        };
        // A result the caller holds is reachable from other threads: it is
        // written with the GIL held, whatever its size.
        let release = releases_gil(self.inner.backend(), n) && !caller_owned;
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
        // The states' new values, in Rust memory (numpy takes them over after the run).
        let mut states: Vec<StateColumn> = program
            .states
            .iter()
            .map(|s| StateColumn::zeros(s.ty, n))
            .collect();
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
            let mut outputs = self.outputs(n, lanes, &mut bytes, &mut states);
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
        result.get().set_state(self.state_dict(py, states, n)?);
        Ok(result)
    }
}

impl NativeReward {
    /// `columns`, one per input in declaration order, checked as the
    /// columns of `n` rows of each input's type.
    fn typed_columns<'py>(
        &self,
        columns: &[Bound<'py, PyAny>],
        n: usize,
    ) -> PyResult<Vec<Typed<'py>>> {
        let program = self.program();
        if columns.len() != program.inputs.len() {
            return Err(value_error(format!(
                "reward `{}` has {} inputs, got {} columns",
                program.name,
                program.inputs.len(),
                columns.len()
            )));
        }
        program
            .inputs
            .iter()
            .zip(columns)
            .map(|(i, c)| {
                let t = typed(i, c)?;
                t.check_layout(i, n)?;
                Ok(t)
            })
            .collect()
    }

    /// The output buffers of `n` rows in `lanes` (the total, then each
    /// term), `bytes` (success, when the reward declares it) and `states`.
    fn outputs<'a>(
        &self,
        n: usize,
        lanes: &'a mut [f64],
        bytes: &'a mut [u8],
        states: &'a mut [StateColumn],
    ) -> Outputs<'a> {
        let (total, rest) = lanes.split_at_mut(n);
        // `chunks_mut(0)` panics; with no rows every term buffer is empty.
        let terms: Vec<&mut [f64]> = if n == 0 {
            (0..self.program().terms.len())
                .map(|_| <&mut [f64]>::default())
                .collect()
        } else {
            rest.chunks_mut(n).collect()
        };
        Outputs {
            total,
            terms,
            success: self.names.has_success.then_some(bytes),
            states: states.iter_mut().map(StateColumn::as_mut).collect(),
        }
    }

    /// The states' new values as numpy arrays by name (None without state).
    fn state_dict(
        &self,
        py: Python<'_>,
        states: Vec<StateColumn>,
        n: usize,
    ) -> PyResult<Option<Py<PyDict>>> {
        if states.is_empty() {
            return Ok(None);
        }
        let dict = PyDict::new(py);
        for (s, column) in self.program().states.iter().zip(states) {
            let array = match (column, s.ty) {
                (StateColumn::Bool(bytes), _) => {
                    let flags: Vec<bool> = bytes.iter().map(|&b| b != 0).collect();
                    numpy::PyArray1::from_vec(py, flags).into_any()
                }
                (StateColumn::Lanes(lanes), Type::Vec(w)) => {
                    let a = numpy::ndarray::Array2::from_shape_vec((n, w as usize), lanes)
                        .map_err(|e| {
                            value_error(format!("internal error: state `{}`: {e}", s.name))
                        })?;
                    numpy::PyArray2::from_owned_array(py, a).into_any()
                }
                (StateColumn::Lanes(lanes), _) => numpy::PyArray1::from_vec(py, lanes).into_any(),
            };
            dict.set_item(&s.name, array)?;
        }
        Ok(Some(dict.unbind()))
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

    /// The states whose value depends on the desired goal (the analysis
    /// crate's `goal_dependent_states`), in declaration order.
    #[getter]
    fn goal_dependent_states(&self) -> Vec<String> {
        let program = self.program();
        rewardc::goal_dependent_states(program)
            .iter()
            .map(|d| program.states[d.state as usize].name.clone())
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

    /// What a host sets at an episode's start, with the current param
    /// values: `(input name, value)` for each state's old-value input (its
    /// `init`) and each `prev.action` input (its `init`, or zeros), in input
    /// order.
    #[getter]
    fn initial_values<'py>(&self, py: Python<'py>) -> PyResult<Vec<(String, Bound<'py, PyAny>)>> {
        let inputs = &self.program().inputs;
        rewardc::ir::eval::initial_values(self.inner.program(), self.inner.param_values())
            .iter()
            .map(|(i, v)| Ok((inputs[*i].name.clone(), value_to_py(py, v)?)))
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
        let typed = self.typed_columns(&columns, n)?;
        self.run(py, &typed, n, out)
    }

    /// Evaluates `len(lengths)` sequences of transitions, each from its
    /// first step (`rewardc::Reward::evaluate_sequences`), one call of the
    /// backend per step: `columns` holds one array per input as
    /// [`NativeReward::evaluate`] takes them, of `T * B` rows in time-major
    /// order (row `t * B + b` is step `t` of sequence `b`, `T = lengths[0]`);
    /// `lengths` must not increase; the states named in `carried` are read
    /// from the columns before step 0 only, and then carried from each
    /// step's new value. Returns a fresh result of `B` rows: each
    /// sequence's last step, its states after it.
    fn evaluate_sequences<'py>(
        &self,
        py: Python<'py>,
        columns: Vec<Bound<'py, PyAny>>,
        lengths: Vec<usize>,
        carried: Vec<String>,
    ) -> PyResult<Bound<'py, Evaluation>> {
        let program = self.program();
        let b = lengths.len();
        let n = lengths
            .first()
            .map_or(Some(0), |&steps| steps.checked_mul(b))
            .ok_or_else(|| value_error("the sequences' rows overflow"))?;
        let carried = carried
            .iter()
            .map(|name| {
                program.state_index(name).ok_or_else(|| {
                    value_error(format!("reward `{}` has no state `{name}`", program.name))
                })
            })
            .collect::<PyResult<Vec<_>>>()?;
        let typed = self.typed_columns(&columns, n)?;
        let len = checked_len(program.terms.len() + 1, b)?;
        // Every allocation is made before the inputs are borrowed.
        let mut block = vec![0.0; len];
        let mut bytes = vec![0u8; if self.names.has_success { b } else { 0 }];
        let mut states: Vec<StateColumn> = program
            .states
            .iter()
            .map(|s| StateColumn::zeros(s.ty, b))
            .collect();
        let held = program
            .inputs
            .iter()
            .zip(&typed)
            .map(|(i, t)| Held::read(i, t, n, false))
            .collect::<PyResult<Vec<_>>>()?;
        let batch = Batch {
            n,
            columns: held
                .iter()
                .zip(&program.inputs)
                .map(|(h, i)| {
                    h.column(i.ty)
                        .map_err(|e| value_error(format!("input `{}`: {e}", i.name)))
                })
                .collect::<PyResult<Vec<_>>>()?,
        };
        {
            let mut outputs = self.outputs(b, &mut block, &mut bytes, &mut states);
            self.inner
                .evaluate_sequences(&batch, &lengths, &carried, &mut outputs)
                .map_err(|e| value_error(e.to_string()))?;
        }
        drop(batch);
        drop(held);
        let flags = self
            .names
            .has_success
            .then(|| bytes.iter().map(|&f| f != 0).collect());
        let result = Bound::new(py, Evaluation::owned(py, &self.names, b, block, flags)?)?;
        result.get().set_state(self.state_dict(py, states, b)?);
        Ok(result)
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
