//! The observer dict of `simulate(config, observer)` → the core's [`ObserverController`], and
//! back: the core's design of a configuration as that dict (`observer_design`).

use drillcore::config::ConfigError;
use drillcore::model::observer::{matrix_from_row_major, N_MEAS, N_OBS};
use drillcore::model::{ModelError, ObserverController, ObserverError, ObserverStart};
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::convert::{config_err, model_err, run_config};

/// The core's observer of an `lqr_observer` configuration (`RunConfig::observer`) as the dict
/// `Config.observer_arrays()` returns: `A (6, 6)`, `B (6, 1)`, `C (4, 6)`, `L (6, 4)`, `w (6,)`
/// and, for a sample period T > 0, `period` (T); empty for the other kinds.
#[pyfunction]
pub fn observer_design<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = run_config(config)?;
    let out = PyDict::new(py);
    let Some(o) = cfg.observer().map_err(|e| model_err(py, &e))? else {
        return Ok(out);
    };
    let matrix = |rows: usize, cols: usize, column_major: &[f64]| {
        let row_major: Vec<f64> = (0..rows * cols)
            .map(|i| column_major[(i % cols) * rows + i / cols])
            .collect();
        PyArray1::from_vec(py, row_major).reshape([rows, cols])
    };
    out.set_item("A", matrix(N_OBS, N_OBS, o.a.as_slice())?)?;
    out.set_item("B", matrix(N_OBS, 1, o.b.as_slice())?)?;
    out.set_item("C", matrix(N_MEAS, N_OBS, o.c.as_slice())?)?;
    out.set_item("L", matrix(N_OBS, N_MEAS, o.l.as_slice())?)?;
    out.set_item("w", PyArray1::from_slice(py, o.w.as_slice()))?;
    if o.design_period > 0.0 {
        out.set_item("period", o.design_period)?;
    }
    Ok(out)
}

/// Keys of the observer dict.
const KEYS: [&str; 7] = ["A", "B", "C", "L", "w", "z0", "period"];

/// `{A (6, 6), B (6,), C (4, 6), L (6, 4), w (6,), z0 (6,) optional, period () optional}`
/// (arrays or nested sequences) with the gains `k` acting on the estimate. Without `z0` the
/// observer starts from the off-bottom steady state; `period` is the sample period a discrete
/// L was designed for (default 0: a continuous gain). Errors name `observer.<key>`.
pub fn observer_config(obs: &Bound<'_, PyDict>, k: [f64; 5]) -> PyResult<ObserverController> {
    let py = obs.py();
    let bad = |key: &str, message: String| {
        config_err(py, &ConfigError::value(key, message, KEYS.join(", ")))
    };
    for key in obs.keys() {
        let name = key.str()?.to_string();
        if !key.is_instance_of::<PyString>() || !KEYS.contains(&name.as_str()) {
            let allowed = KEYS.join(", ");
            return Err(bad(
                &format!("observer.{name}"),
                format!("unknown observer key {name:?}; allowed: {allowed}"),
            ));
        }
    }
    let numpy = py.import("numpy")?;
    let array = |name: &'static str| -> PyResult<Option<(Vec<usize>, Vec<f64>)>> {
        let Some(v) = obs.get_item(name)? else {
            return Ok(None);
        };
        let key = format!("observer.{name}");
        let type_error = || {
            let e = ConfigError::type_error(
                &key,
                format!("{key} must be an array of real numbers"),
                "an array of real numbers",
            );
            config_err(py, &e)
        };
        let arr = numpy
            .call_method1("asarray", (v, "float64"))
            .map_err(|_| type_error())?
            .cast_into::<PyArrayDyn<f64>>()
            .map_err(|_| type_error())?;
        let ro = arr.readonly();
        let view = ro.as_array();
        Ok(Some((
            view.shape().to_vec(),
            view.iter().copied().collect(),
        )))
    };
    let required = |name: &'static str| {
        array(name)?.ok_or_else(|| {
            bad(
                &format!("observer.{name}"),
                format!(
                    "observer.{name} is missing; the observer dict needs A (6, 6), B (6,), \
                     C (4, 6), L (6, 4) and w (6,) (Config.observer_arrays())"
                ),
            )
        })
    };
    let err = |e: ObserverError| model_err(py, &ModelError::from(e));
    let (s, v) = required("A")?;
    let a = matrix_from_row_major::<N_OBS, N_OBS>("A", &s, &v).map_err(err)?;
    let (s, v) = required("B")?;
    let b = matrix_from_row_major::<N_OBS, 1>("B", &s, &v).map_err(err)?;
    let (s, v) = required("C")?;
    let c = matrix_from_row_major::<N_MEAS, N_OBS>("C", &s, &v).map_err(err)?;
    let (s, v) = required("L")?;
    let l = matrix_from_row_major::<N_OBS, N_MEAS>("L", &s, &v).map_err(err)?;
    let (s, v) = required("w")?;
    let w = matrix_from_row_major::<N_OBS, 1>("w", &s, &v).map_err(err)?;
    let start = match array("z0")? {
        None => ObserverStart::OffBottom,
        Some((s, v)) => {
            ObserverStart::Given(matrix_from_row_major::<N_OBS, 1>("z0", &s, &v).map_err(err)?)
        }
    };
    let design_period = match array("period")? {
        None => 0.0,
        Some((_, v)) if v.len() == 1 => v[0],
        Some((s, _)) => {
            return Err(bad(
                "observer.period",
                format!("observer.period must be a number (s), got an array of shape {s:?}"),
            ))
        }
    };
    Ok(ObserverController {
        a,
        b,
        c,
        l,
        w,
        k,
        start,
        design_period,
    })
}
