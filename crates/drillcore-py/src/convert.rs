//! Python objects ↔ configuration values, and core errors → the package's exceptions.

use drillcore::config::{ConfigError, RunConfig, Value};
use drillcore::model::ModelError;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// Deepest nesting converted (deeper is a configuration error, not a recursion).
const MAX_DEPTH: usize = 16;

/// A Python value as a configuration [`Value`]; numpy scalars count as numbers and booleans.
pub fn to_value(obj: &Bound<'_, PyAny>, depth: usize) -> PyResult<Value> {
    if depth > MAX_DEPTH {
        return Ok(Value::Other {
            type_name: "nested value".into(),
            repr: format!("(nested deeper than {MAX_DEPTH})"),
        });
    }
    if obj.is_instance_of::<PyBool>() {
        return Ok(Value::Bool(obj.extract()?));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(Value::Real(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        // Integers beyond i64 are numbers too (and then out of any range, or infinite).
        return Ok(match obj.extract::<i64>() {
            Ok(i) => Value::Int(i),
            Err(_) => Value::Real(obj.extract::<f64>().unwrap_or(f64::INFINITY)),
        });
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::Text(s.to_string_lossy().into_owned()));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let items: PyResult<Vec<Value>> =
            obj.try_iter()?.map(|x| to_value(&x?, depth + 1)).collect();
        return Ok(Value::List(items?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        return Ok(Value::Table(table(d, depth + 1)?));
    }
    let ty = obj.get_type();
    let type_name = ty.name()?.to_string();
    let numpy = ty
        .module()
        .map(|m| m.to_string_lossy() == "numpy")
        .unwrap_or(false);
    if numpy && type_name.starts_with("bool") {
        return Ok(Value::Bool(obj.is_truthy()?));
    }
    if numpy && (type_name.starts_with("float") || type_name.starts_with("int")) {
        return Ok(Value::Real(obj.extract()?));
    }
    if numpy && type_name.starts_with("uint") {
        return Ok(Value::Real(obj.extract()?));
    }
    let repr = obj
        .repr()
        .map(|r| r.to_string_lossy().chars().take(80).collect())
        .unwrap_or_default();
    Ok(Value::Other { type_name, repr })
}

/// A dict as a table of values; keys must be strings.
pub fn table(d: &Bound<'_, PyDict>, depth: usize) -> PyResult<Vec<(String, Value)>> {
    d.iter()
        .map(|(k, v)| {
            let key = k.cast::<PyString>().map_err(|_| {
                let type_name = k
                    .get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_default();
                let e = ConfigError::type_error(
                    "",
                    format!("configuration keys must be strings, got {type_name}"),
                    "str",
                );
                config_err(d.py(), &e)
            })?;
            Ok((key.to_string_lossy().into_owned(), to_value(&v, depth)?))
        })
        .collect()
}

/// A value back as a Python object.
pub fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Int(i) => i.into_pyobject(py)?.into_any(),
        Value::Real(x) => PyFloat::new(py, *x).into_any(),
        Value::Text(s) => PyString::new(py, s).into_any(),
        Value::List(items) => {
            let items: PyResult<Vec<_>> = items.iter().map(|x| to_py(py, x)).collect();
            PyList::new(py, items?)?.into_any()
        }
        Value::Table(entries) => table_to_py(py, entries)?.into_any(),
        Value::Other { repr, .. } => PyString::new(py, repr).into_any(),
    })
}

/// A table back as a dict.
pub fn table_to_py<'py>(py: Python<'py>, t: &[(String, Value)]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in t {
        d.set_item(k, to_py(py, v)?)?;
    }
    Ok(d)
}

/// A configuration from the flat dict `{"params.f_0": 1e5, "controller.kind": "lqr", ...}`
/// (`Config.to_core_dict()`); `formation.*` keys are left for [`crate::batch`].
pub fn run_config(d: &Bound<'_, PyDict>) -> PyResult<RunConfig> {
    let entries: Vec<(String, Value)> = table(d, 0)?
        .into_iter()
        .filter(|(k, _)| !k.starts_with("formation."))
        .collect();
    RunConfig::from_entries(&entries).map_err(|e| config_err(d.py(), &e))
}

/// `drillstring.errors.ConfigError` (or `ConfigTypeError`) for a configuration error.
pub fn config_err(py: Python<'_>, e: &ConfigError) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let class = if e.is_type_error() {
            "ConfigTypeError"
        } else {
            "ConfigError"
        };
        let cls = py.import("drillstring.errors")?.getattr(class)?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("field", (!e.key.is_empty()).then_some(&e.key))?;
        match (e.number, &e.value) {
            (Some(x), _) => kwargs.set_item("value", x)?,
            (None, Some(s)) => kwargs.set_item("value", s)?,
            (None, None) => kwargs.set_item("value", py.None())?,
        }
        kwargs.set_item("allowed", &e.allowed)?;
        Ok(PyErr::from_value(cls.call((&e.message,), Some(&kwargs))?))
    };
    build().unwrap_or_else(|_| PyValueError::new_err(e.message.clone()))
}

/// Maps a core error: configuration errors to `ConfigError` naming the key, a rejected
/// argument to `ValueError` naming it, integration failures to `RuntimeError` with their time.
pub fn model_err(py: Python<'_>, e: &ModelError) -> PyErr {
    match e.config_error() {
        Some(c) => config_err(py, &c),
        None if matches!(e, ModelError::InvalidArgument { .. }) => {
            PyValueError::new_err(e.to_string())
        }
        None => PyRuntimeError::new_err(e.to_string()),
    }
}
