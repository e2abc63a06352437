//! `simulate_batch`: many summary-only runs in parallel (`drillcore::batch`), GIL released,
//! columnar results; and the formation arguments. Only conversions: the cases, their
//! validation and the formation rules are the core's.

use drillcore::batch::{
    run_overrides, series_times, CaseFailure, CaseFormations, CaseResult, Engine, Overrides,
    SeriesSpec,
};
use drillcore::config::ConfigError;
use drillcore::model::formation::{LayerTemplate, LAYER_FIELDS};
use drillcore::model::ModelError;
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{config_err, run_config, table};

/// A float64 array of any shape (copied, C order) and its shape.
fn float_array(value: &Bound<'_, PyAny>, key: &str) -> PyResult<(Vec<f64>, Vec<usize>)> {
    let py = value.py();
    let type_error = |detail: String| {
        let e = ConfigError::type_error(
            key,
            format!("{key} must be an array of real numbers ({detail})"),
            "an array of real numbers",
        );
        config_err(py, &e)
    };
    let arr = py
        .import("numpy")?
        .call_method1("ascontiguousarray", (value, "float64"))
        .map_err(|e| type_error(e.to_string()))?
        .cast_into::<PyArrayDyn<f64>>()
        .map_err(|e| type_error(e.to_string()))?;
    let ro = arr.readonly();
    Ok((ro.as_slice()?.to_vec(), ro.shape().to_vec()))
}

fn shape_error(py: Python<'_>, key: &str, expected: &str, shape: &[usize]) -> PyErr {
    let found: Vec<String> = shape.iter().map(usize::to_string).collect();
    let e = ConfigError::value(
        key,
        format!(
            "{key}: expected {expected} but found ({})",
            found.join(", ")
        ),
        expected,
    );
    config_err(py, &e)
}

/// The layered formation of columns `formation.<field>` (`prefix` "formation.") or
/// `<field>` of a dict: each `(n_cases, n_layers)` or `(n_layers,)`.
fn formation_columns(
    d: &Bound<'_, PyDict>,
    prefix: &str,
) -> PyResult<Option<(CaseFormations, Option<usize>)>> {
    let py = d.py();
    let mut columns: [Option<Vec<f64>>; 8] = Default::default();
    let mut shape = None;
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        let Some(name) = key.strip_prefix(prefix) else {
            continue;
        };
        let Some(i) = LAYER_FIELDS.iter().position(|n| *n == name) else {
            let allowed = LAYER_FIELDS.join(", ");
            let e = ConfigError::value(
                &format!("formation.{name}"),
                format!("unknown formation field {name:?}; allowed: {allowed}"),
                allowed,
            );
            return Err(config_err(py, &e));
        };
        let (data, s) = float_array(&v, &format!("formation.{name}"))?;
        if s.len() > 2 || shape.as_ref().is_some_and(|first| *first != s) {
            let expected = "(n_cases, n_layers) or (n_layers,), as formation.thickness";
            return Err(shape_error(py, &format!("formation.{name}"), expected, &s));
        }
        shape = Some(s);
        columns[i] = Some(data);
    }
    let Some(shape) = shape else { return Ok(None) };
    let (n_cases, n_layers) = match shape.as_slice() {
        [l] => (None, *l),
        [n, l] => (Some(*n), *l),
        _ => unreachable!("checked above"),
    };
    let f = CaseFormations::from_columns(&columns, n_cases.unwrap_or(1), n_layers)
        .map_err(|e| config_err(py, &e))?;
    Ok(Some(match n_cases {
        Some(_) => (f, n_cases),
        None => (CaseFormations::Same(f.template(0).to_vec()), None),
    }))
}

/// The formation template of a flat configuration dict (`formation.*` sequences; none:
/// homogeneous).
pub fn config_formation(d: &Bound<'_, PyDict>) -> PyResult<Vec<LayerTemplate>> {
    Ok(formation_columns(d, "formation.")?
        .map(|(f, _)| f.template(0).to_vec())
        .unwrap_or_default())
}

/// The `formation` argument: a dict of arrays, `(n_cases, n_layers)` or `(n_layers,)` (the
/// same layers for every case).
fn formation_arg(arg: &Bound<'_, PyAny>) -> PyResult<(CaseFormations, Option<usize>)> {
    let py = arg.py();
    let d = arg.cast::<PyDict>().map_err(|_| {
        let e = ConfigError::type_error(
            "formation",
            "formation must be None or a dict of arrays".into(),
            "None or dict[str, ndarray]",
        );
        config_err(py, &e)
    })?;
    let formations = formation_columns(d, "")?;
    formations.ok_or_else(|| {
        let e = ConfigError::value(
            "formation.thickness",
            "formation: \"thickness\" is required (it defines the layers)".into(),
            "an array of shape (n_cases, n_layers) or (n_layers,)",
        );
        config_err(py, &e)
    })
}

/// Runs many summary-only cases in parallel: the flat config `base`, per-case `overrides`
/// (key → float array of length n_cases, validated per case as a single run would be) and an
/// optional per-case layered `formation`; `observer` (`Config.observer_arrays()` of the base)
/// for `lqr_observer`. Returns columnar arrays (see `_drillcore.pyi`).
#[pyfunction]
#[pyo3(signature = (base, overrides, threads = 0, formation = None, series = None, observer = None, engine = "auto"))]
#[allow(clippy::too_many_arguments)]
pub fn simulate_batch<'py>(
    py: Python<'py>,
    base: &Bound<'py, PyDict>,
    overrides: &Bound<'py, PyDict>,
    threads: usize,
    formation: Option<&Bound<'py, PyAny>>,
    series: Option<&Bound<'py, PyDict>>,
    observer: Option<&Bound<'py, PyDict>>,
    engine: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let engine = Engine::from_name(engine).ok_or_else(|| {
        PyValueError::new_err(format!(
            "engine = {engine:?}: allowed are {}",
            Engine::NAMES
        ))
    })?;
    let cfg = run_config(base)?;
    let observer = match (observer.filter(|o| !o.is_empty()), cfg.observer_gains()) {
        (Some(obs), Some(k)) => Some(crate::observer::observer_config(obs, k)?),
        (Some(_), None) => {
            let e = ConfigError::value(
                "controller.kind",
                format!(
                    "observer matrices were given but controller.kind = '{}' does not use them",
                    cfg.controller.kind.name()
                ),
                "lqr_observer",
            );
            return Err(config_err(py, &e));
        }
        (None, _) => None,
    };
    let mut columns = Vec::with_capacity(overrides.len());
    for (key, v) in overrides.iter() {
        let key: String = key.extract()?;
        let (data, shape) = float_array(&v, &key)?;
        if shape.len() != 1 {
            return Err(shape_error(py, &key, "(n_cases,)", &shape));
        }
        columns.push((key, data));
    }
    let ov = Overrides::new(&cfg, columns).map_err(|e| config_err(py, &e))?;
    let (formations, n_formations) = match formation.filter(|f| !f.is_none()) {
        None => (CaseFormations::Same(config_formation(base)?), None),
        Some(f) => formation_arg(f)?,
    };
    if let Some(n) = n_formations {
        if !ov.keys().is_empty() && n != ov.n_cases() {
            let e = ConfigError::value(
                "formation.thickness",
                format!(
                    "formation.thickness: expected {} cases (as the overrides) but found {n}",
                    ov.n_cases()
                ),
                "one row per case",
            );
            return Err(config_err(py, &e));
        }
    }
    let ov = match n_formations {
        Some(n) if ov.keys().is_empty() => Overrides::repeat(n),
        _ => ov,
    };
    let spec = series.map(|d| read_series(d, &ov)).transpose()?;
    let results = crate::interrupt::detached(py, |cancel| {
        run_overrides(
            &cfg,
            &ov,
            &formations,
            threads,
            spec.as_ref(),
            observer.as_ref(),
            cancel,
            engine,
        )
    })?
    .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let out = columns_of(py, &results)?;
    if let Some(spec) = &spec {
        let t = series_times(&cfg, spec.every);
        let (n, m) = (results.len(), t.len());
        out.set_item("series.t", PyArray1::from_vec(py, t))?;
        for (k, sig) in spec.signals.iter().enumerate() {
            let mut flat = vec![f64::NAN; n * m];
            for (row, r) in flat.chunks_mut(m.max(1)).zip(&results) {
                let v = &r.series[k];
                let len = v.len().min(m);
                row[..len].copy_from_slice(&v[..len]);
            }
            let arr = PyArray1::from_vec(py, flat).reshape([n, m])?;
            out.set_item(format!("series.{}", sig.name()), arr)?;
        }
    }
    Ok(out)
}

/// The `series` argument: `{"signals": [names], "every": k}` ([`SeriesSpec::from_table`]).
fn read_series(d: &Bound<'_, PyDict>, ov: &Overrides) -> PyResult<SeriesSpec> {
    SeriesSpec::from_table(&table(d, 1)?, ov).map_err(|e| config_err(d.py(), &e))
}

fn columns_of<'py>(py: Python<'py>, results: &[CaseResult]) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    // A case that never ran (invalid configuration, panic) has NaN metrics.
    let ran = |r: &CaseResult| {
        matches!(
            r.failure,
            None | Some(CaseFailure::Model(ModelError::Solve(_)))
        )
    };
    let reference = CaseResult::default();
    for (j, (name, _)) in reference.run.float_columns().iter().enumerate() {
        let v: Vec<f64> = results
            .iter()
            .map(|r| {
                if ran(r) {
                    r.run.float_columns()[j].1
                } else {
                    f64::NAN
                }
            })
            .collect();
        out.set_item(*name, PyArray1::from_vec(py, v))?;
    }
    for (j, (name, _)) in reference.run.count_columns().iter().enumerate() {
        let v: Vec<i64> = results
            .iter()
            .map(|r| r.run.count_columns()[j].1 as i64)
            .collect();
        out.set_item(*name, PyArray1::from_vec(py, v))?;
    }
    let ok: Vec<bool> = results.iter().map(CaseResult::ok).collect();
    out.set_item("ok", PyArray1::from_vec(py, ok))?;
    let stiff: Vec<bool> = results.iter().map(|r| r.run.stats.stiff).collect();
    out.set_item("stiff", PyArray1::from_vec(py, stiff))?;
    let kind: Vec<&str> = results
        .iter()
        .map(|r| r.failure.as_ref().map_or("", CaseFailure::kind))
        .collect();
    out.set_item("failure_kind", PyList::new(py, kind)?)?;
    let t: Vec<f64> = results
        .iter()
        .map(|r| {
            r.failure
                .as_ref()
                .and_then(CaseFailure::time)
                .unwrap_or(f64::NAN)
        })
        .collect();
    out.set_item("failure_t", PyArray1::from_vec(py, t))?;
    let message: Vec<String> = results
        .iter()
        .map(|r| r.failure.as_ref().map_or(String::new(), |f| f.to_string()))
        .collect();
    out.set_item("failure_message", PyList::new(py, message)?)?;
    Ok(out)
}
