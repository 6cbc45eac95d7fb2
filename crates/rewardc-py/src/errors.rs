//! Every Rust error the binding can meet, mapped to a Python exception here
//! and nowhere else.
//!
//! | Rust                                   | Python                                  |
//! | -------------------------------------- | --------------------------------------- |
//! | [`rewardc::Failed`] (source errors)    | `rewardc.CompileError` (a `ValueError`) |
//! | a bad param override (E0017)           | `rewardc.CompileError`, file `<params>` |
//! | IR JSON that does not parse or validate (E0018) | `rewardc.CompileError`, file `<ir>` |
//! | [`rewardc::ir::BatchError`], bad arrays | `ValueError`                           |
//! | an unknown backend name                | `ValueError`                            |

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rewardc::diagnostics::to_json;
use rewardc::{Backend, Code, Diagnostic, Failed, SourceFile};
use serde_json::Value as Json;

pyo3::create_exception!(
    rewardc,
    CompileError,
    PyValueError,
    "A reward that does not compile.\n\n`str(e)` is the rendered diagnostics; `e.diagnostics` holds them as a list of \
     dicts (code, name, severity, message, file, line, column, end_line, end_column, labels, notes, help)."
);

/// The diagnostics of a source that did not compile.
pub fn compile_error(py: Python<'_>, failed: &Failed) -> PyErr {
    let data = diagnostics_json(&failed.diagnostics, &failed.source);
    raise_compile_error(py, failed.render(), &data)
}

/// A param override that does not fit the program (unknown name, wrong
/// type, not a value at all).
pub fn param_error(py: Python<'_>, d: &Diagnostic) -> PyErr {
    located_nowhere(py, "<params>", d)
}

/// IR JSON (e.g. from a pickle) that does not parse or does not validate.
pub fn ir_error(py: Python<'_>, message: String) -> PyErr {
    let d = Diagnostic::new(Code::InvalidIr, message)
        .help("pass the output of `Reward.ir` or `rewardc ir FILE`");
    located_nowhere(py, "<ir>", &d)
}

fn located_nowhere(py: Python<'_>, file: &str, d: &Diagnostic) -> PyErr {
    let source = SourceFile::new(file, "");
    raise_compile_error(
        py,
        rewardc::diagnostics::render_plain(d),
        &[diagnostic_json(d, &source)],
    )
}

/// Anything wrong with the arrays handed to `evaluate`.
pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

pub fn unknown_backend(name: &str) -> PyErr {
    let names: Vec<String> = Backend::ALL.iter().map(|b| format!("`{b}`")).collect();
    value_error(format!(
        "unknown backend `{name}`; the backends are {}",
        names.join(", ")
    ))
}

/// Diagnostics as the JSON objects `rewardc check --format json` prints.
pub fn diagnostics_json(diagnostics: &[Diagnostic], source: &SourceFile) -> Vec<Json> {
    diagnostics
        .iter()
        .map(|d| diagnostic_json(d, source))
        .collect()
}

fn diagnostic_json(d: &Diagnostic, source: &SourceFile) -> Json {
    serde_json::to_value(to_json(d, source)).expect("diagnostics serialize")
}

fn raise_compile_error(py: Python<'_>, message: String, diagnostics: &[Json]) -> PyErr {
    let err = CompileError::new_err(message.trim_end().to_string());
    let list = diagnostics
        .iter()
        .map(|d| json_to_py(py, d))
        .collect::<PyResult<Vec<_>>>();
    // Attaching the data cannot fail short of memory exhaustion; the message alone still informs.
    if let Ok(list) = list.and_then(|items| PyList::new(py, items)) {
        let _ = err.value(py).setattr("diagnostics", list);
    }
    err
}

/// Plain JSON data as the Python objects `json.loads` would give.
pub fn json_to_py<'py>(py: Python<'py>, value: &Json) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Json::Null => py.None().into_bound(py),
        Json::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Json::Number(n) => match n.as_i64() {
            Some(i) => i.into_pyobject(py)?.into_any(),
            None => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Json::String(s) => s.into_pyobject(py)?.into_any(),
        Json::Array(items) => PyList::new(
            py,
            items
                .iter()
                .map(|v| json_to_py(py, v))
                .collect::<PyResult<Vec<_>>>()?,
        )?
        .into_any(),
        Json::Object(map) => {
            let dict = PyDict::new(py);
            for (k, v) in map {
                dict.set_item(k, json_to_py(py, v)?)?;
            }
            dict.into_any()
        }
    })
}
