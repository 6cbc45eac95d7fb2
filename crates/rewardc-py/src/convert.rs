//! Param values between Rust and Python: a scalar is a `float`, a bool a
//! `bool`, a `vecN` a `tuple` of N floats.

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyInt, PyTuple};
use rewardc::ir::Value;
use rewardc::{Code, Diagnostic};

pub fn value_to_py<'py>(py: Python<'py>, value: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::Scalar(x) => PyFloat::new(py, *x).into_any(),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Vec(v) => PyTuple::new(py, v)?.into_any(),
    })
}

/// Reads a param value: `bool` is a bool, a real number a scalar, a
/// sequence of N real numbers (a tuple, a list, an array) a `vecN`. Whether it fits the param's
/// declared type is for `rewardc::check_override` to say.
pub fn value_from_py(name: &str, obj: &Bound<'_, PyAny>) -> Result<Value, Diagnostic> {
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() {
        // A Python int too large for an f64 is the one number that fails here.
        return obj
            .extract::<f64>()
            .map(Value::Scalar)
            .map_err(|_| not_a_value(name, "an integer out of range"));
    }
    if !obj.is_instance_of::<pyo3::types::PyString>() {
        if let Ok(v) = obj.extract::<Vec<f64>>() {
            if !v.is_empty() {
                return Ok(Value::Vec(v));
            }
        }
    }
    let ty = obj
        .get_type()
        .name()
        .map(|n| format!("`{n}`"))
        .unwrap_or_else(|_| "something else".into());
    Err(not_a_value(name, &ty))
}

fn not_a_value(name: &str, got: &str) -> Diagnostic {
    Diagnostic::new(
        Code::InvalidParamOverride,
        format!("invalid value for param `{name}`: got {got}"),
    )
    .help("give a number, `True` or `False`, or N numbers for a vecN")
}
