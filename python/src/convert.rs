//! Values between Python and Rust: plain Python data (dicts, lists, numbers, strings) read
//! through serde as JSON values, numpy arrays in and out, and cgmres's errors as exceptions.

use std::sync::{Mutex, MutexGuard};

use cgmres::runtime::ModelError as RustModelError;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use pyo3::IntoPyObjectExt;
use serde_json::Value;

use crate::{ModelError, SettingsError, SolverError};

/// Locks `m`, whatever a panic elsewhere left in it (the solvers do not panic on input; a
/// poisoned lock would otherwise make the object unusable).
pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// Plain Python data as a JSON value: None, bools, ints, floats (+∞ as null, which the settings
/// read as +∞ where a threshold may be infinite), strings, dicts with string keys, lists and
/// tuples, and anything with `tolist()` (numpy arrays and scalars).
pub(crate) fn to_json(obj: &Bound<'_, PyAny>) -> PyResult<Value> {
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if obj.is_instance_of::<PyInt>() {
        if let Ok(v) = obj.extract::<i64>() {
            return Ok(Value::from(v));
        }
        return Ok(Value::from(obj.extract::<u64>()?));
    }
    if obj.is_instance_of::<PyFloat>() {
        let v: f64 = obj.extract()?;
        if v == f64::INFINITY {
            return Ok(Value::Null);
        }
        return serde_json::Number::from_f64(v)
            .map(Value::Number)
            .ok_or_else(|| PyValueError::new_err(format!("{v} is not a finite number")));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.to_cow()?.into_owned()));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut map = serde_json::Map::new();
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| PyTypeError::new_err(format!("a key must be a string, not {k}")))?;
            map.insert(key, to_json(&v)?);
        }
        return Ok(Value::Object(map));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let items: PyResult<Vec<Value>> = obj.try_iter()?.map(|v| to_json(&v?)).collect();
        return Ok(Value::Array(items?));
    }
    if obj.hasattr("tolist")? {
        return to_json(&obj.call_method0("tolist")?);
    }
    Err(PyTypeError::new_err(format!(
        "cannot read {} as plain data (a number, string, list or dict)",
        obj.get_type().name()?
    )))
}

/// A JSON value as Python data; a null under the key `threshold` is +∞ (the settings write an
/// infinite threshold so).
pub(crate) fn from_json(py: Python<'_>, v: &Value) -> PyResult<Py<PyAny>> {
    Ok(match v {
        Value::Null => py.None(),
        Value::Bool(b) => b.into_py_any(py)?,
        Value::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) if !n.is_f64() => i.into_py_any(py)?,
            (_, Some(f)) => f.into_py_any(py)?,
            _ => n.to_string().into_py_any(py)?,
        },
        Value::String(s) => s.into_py_any(py)?,
        Value::Array(a) => {
            let items: PyResult<Vec<Py<PyAny>>> = a.iter().map(|v| from_json(py, v)).collect();
            PyList::new(py, items?)?.into_py_any(py)?
        }
        Value::Object(map) => {
            let d = PyDict::new(py);
            for (k, v) in map {
                let value = match (k.as_str(), v) {
                    ("threshold", Value::Null) => f64::INFINITY.into_py_any(py)?,
                    _ => from_json(py, v)?,
                };
                d.set_item(k, value)?;
            }
            d.into_py_any(py)?
        }
    })
}

/// `v` as Python data, through its serde form (see [`from_json`]).
pub(crate) fn to_py<T: serde::Serialize>(py: Python<'_>, v: &T) -> PyResult<Py<PyAny>> {
    let v = serde_json::to_value(v).map_err(|e| PyValueError::new_err(e.to_string()))?;
    from_json(py, &v)
}

/// Reads `obj` (Python data, see [`to_json`]) as a `T`, with serde's message (an unknown key
/// says which keys there are) raised as `SettingsError` under `what`.
pub(crate) fn from_py<T: serde::de::DeserializeOwned>(
    what: &str,
    obj: &Bound<'_, PyAny>,
) -> PyResult<T> {
    from_value(what, to_json(obj)?)
}

/// [`from_py`] from a JSON value.
pub(crate) fn from_value<T: serde::de::DeserializeOwned>(what: &str, v: Value) -> PyResult<T> {
    serde_json::from_value(v).map_err(|e| SettingsError::new_err(format!("{what}: {e}")))
}

/// The values of `obj` (a float64 numpy array, or any sequence of numbers) into `out`.
pub(crate) fn read_into(obj: &Bound<'_, PyAny>, out: &mut Vec<f64>) -> PyResult<()> {
    out.clear();
    if let Ok(a) = obj.extract::<PyReadonlyArray1<'_, f64>>() {
        match a.as_slice() {
            Ok(s) => out.extend_from_slice(s),
            Err(_) => out.extend(a.as_array().iter()),
        }
        return Ok(());
    }
    if let Ok(v) = obj.extract::<f64>() {
        out.push(v);
        return Ok(());
    }
    for v in obj.try_iter()? {
        out.push(v?.extract::<f64>()?);
    }
    Ok(())
}

/// The values of `obj` as a vector (see [`read_into`]).
pub(crate) fn values(obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let mut v = Vec::new();
    read_into(obj, &mut v)?;
    Ok(v)
}

/// A copy of `v` as a 1-D array.
pub(crate) fn array1<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A copy of `v` (`rows` × `columns`, row-major) as a 2-D array.
pub(crate) fn array2<'py>(
    py: Python<'py>,
    v: &[f64],
    columns: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows = v.len().checked_div(columns).unwrap_or(0);
    PyArray1::from_slice(py, &v[..rows * columns]).reshape([rows, columns])
}

/// The error's variant name (`GmresBreakdown` for `Error::GmresBreakdown { .. }`).
pub(crate) fn kind(e: &cgmres::Error) -> String {
    let debug = format!("{e:?}");
    debug
        .chars()
        .take_while(char::is_ascii_alphanumeric)
        .collect()
}

/// A solver's error as an exception: `SettingsError` for settings out of range, `SolverError`
/// with its `kind` otherwise.
pub(crate) fn solver_error(py: Python<'_>, e: cgmres::Error) -> PyErr {
    if let cgmres::Error::Settings(s) = e {
        return SettingsError::new_err(format!("settings: {s}"));
    }
    let message = match &e {
        cgmres::Error::NonFiniteParameter(name) => {
            format!("{e} (set it: model.set(\"{name}\", value))")
        }
        cgmres::Error::NonFiniteSignal { .. } => {
            format!("{e} (a model's signals come from model.set_signals(f), f(t) -> values)")
        }
        _ => e.to_string(),
    };
    let err = SolverError::new_err(message);
    // An exception instance takes attributes; this cannot fail for it.
    let _ = err.value(py).setattr("kind", kind(&e));
    err
}

/// A model's error as `ModelError`: each mistake in the text with its line and a caret under it,
/// and `diagnostics` as (line, column, message) tuples.
pub(crate) fn model_error(py: Python<'_>, e: RustModelError, text: &str) -> PyErr {
    let RustModelError::Invalid(found) = &e else {
        return ModelError::new_err(e.to_string());
    };
    let rendered: Vec<String> = found.iter().map(|d| d.render(text)).collect();
    let err = ModelError::new_err(rendered.join("\n"));
    let items: Vec<(usize, usize, String)> = found
        .iter()
        .map(|d| (d.line, d.column, d.message.clone()))
        .collect();
    let _ = err.value(py).setattr("diagnostics", items);
    err
}

/// A length check with the message a user can act on.
pub(crate) fn expect_len(what: &str, got: usize, expected: usize) -> PyResult<()> {
    match got == expected {
        true => Ok(()),
        false => Err(PyValueError::new_err(format!(
            "{what} has {got} values, the model has {expected}"
        ))),
    }
}
