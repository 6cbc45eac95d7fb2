//! `rewardc._native`: the thin PyO3 layer over the `rewardc` facade.
//!
//! Each function here is a few lines calling the facade; errors are mapped
//! to Python exceptions in [`errors`] only. Array-like conversion, shapes
//! and broadcasting live in Python (`python/rewardc/reward.py`); this side
//! checks again what it is handed before any kernel runs. The type stubs
//! are `python/rewardc/_native.pyi`. The command line is not here: the
//! `rewardc` binary is built beside the package (`build.rs`) and the
//! Python `rewardc` command runs it.

mod convert;
mod errors;
mod reward;

use errors::{compile_error, diagnostics_json, ir_error, unknown_backend, CompileError};
use pyo3::prelude::*;
use reward::{Evaluation, NativeReward};
use rewardc::{Backend, Compiled, Failed};

fn backend(name: Option<&str>) -> PyResult<Backend> {
    match name {
        None => Ok(Backend::default()),
        Some(name) => Backend::parse(name).ok_or_else(|| unknown_backend(name)),
    }
}

fn finish(
    py: Python<'_>,
    result: Result<Compiled, Failed>,
    backend: Backend,
) -> PyResult<NativeReward> {
    match result {
        Ok(compiled) => {
            let warnings = diagnostics_json(&compiled.warnings, &compiled.source);
            match rewardc::Reward::new(compiled.checked.program, backend) {
                Ok(reward) => Ok(NativeReward::new(reward, warnings)),
                Err(d) => Err(compile_error(
                    py,
                    &Failed {
                        source: compiled.source,
                        diagnostics: vec![d],
                    },
                )),
            }
        }
        Err(failed) => Err(compile_error(py, &failed)),
    }
}

/// Compiles reward source `text`, called `name` in diagnostics.
#[pyfunction]
#[pyo3(signature = (name, text, backend=None))]
fn compile(
    py: Python<'_>,
    name: &str,
    text: &str,
    backend: Option<&str>,
) -> PyResult<NativeReward> {
    let backend = self::backend(backend)?;
    let result = py.detach(|| rewardc::compile(name, text));
    finish(py, result, backend)
}

/// Compiles the bytes of a reward file; invalid UTF-8 is a diagnostic.
#[pyfunction]
#[pyo3(signature = (name, data, backend=None))]
fn compile_bytes(
    py: Python<'_>,
    name: &str,
    data: &[u8],
    backend: Option<&str>,
) -> PyResult<NativeReward> {
    let backend = self::backend(backend)?;
    let result = py.detach(|| rewardc::compile_bytes(name, data));
    finish(py, result, backend)
}

/// Rebuilds a reward from its IR JSON, validating it first.
#[pyfunction]
#[pyo3(signature = (ir, backend=None))]
fn from_ir(py: Python<'_>, ir: &str, backend: Option<&str>) -> PyResult<NativeReward> {
    let backend = self::backend(backend)?;
    let program = rewardc::Program::from_json(ir)
        .map_err(|e| ir_error(py, format!("the IR is not a reward program: {e}")))?;
    let valid = rewardc::ir::validate(program)
        .map_err(|e| ir_error(py, format!("the IR does not validate: {e}")))?;
    let reward = rewardc::Reward::new(valid, backend)
        .map_err(|d| ir_error(py, format!("the IR does not compile: {}", d.message)))?;
    Ok(NativeReward::new(reward, Vec::new()))
}

/// The candidate closest to `name` if it is a likely typo: the
/// "did you mean" rule the compiler's diagnostics use.
#[pyfunction]
fn suggest(name: &str, candidates: Vec<String>) -> Option<String> {
    rewardc::diagnostics::suggest(name, candidates.iter().map(String::as_str)).map(str::to_owned)
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add(
        "BACKENDS",
        Backend::ALL.iter().map(|b| b.name()).collect::<Vec<_>>(),
    )?;
    m.add("DEFAULT_BACKEND", Backend::default().name())?;
    m.add("RELEASE_GIL_ROWS", reward::RELEASE_GIL_ROWS)?;
    m.add("CompileError", m.py().get_type::<CompileError>())?;
    m.add_class::<NativeReward>()?;
    m.add_class::<Evaluation>()?;
    m.add_function(wrap_pyfunction!(compile, m)?)?;
    m.add_function(wrap_pyfunction!(compile_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(from_ir, m)?)?;
    m.add_function(wrap_pyfunction!(suggest, m)?)?;
    Ok(())
}
