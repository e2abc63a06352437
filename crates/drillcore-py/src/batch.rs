//! `simulate_batch`: many summary-only runs in parallel (`drillcore::batch`), GIL released,
//! columnar results. Only conversions: the per-case values are copied out of the numpy arrays
//! first, then the cases are built and run on the worker threads.
//! The API is documented in `python/drillstring/_drillcore.pyi`.

use drillcore::batch::{run_batch_series, Case, CaseFailure, CaseResult, SeriesSpec, Signal};
use drillcore::model::formation::LAYER_FIELDS;
use drillcore::model::simulate::output_times;
use drillcore::model::{Controller, ModelError, ModelOptions, Params, WallModel};
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::config::{
    config_error, core_config, formation_template, resolve_formation, LayerTemplate,
};

/// What an override key sets.
#[derive(Clone, Copy, Debug)]
enum Target {
    /// `params.<name>`: index into `Params::fields_mut`.
    Param(usize),
    /// `controller.k1` … `k5` of `lqr` (`StateFeedback`).
    Gain(usize),
    Kp,
    Ki,
    Kt,
    TEnd,
    Dt,
    R0,
    Rtol,
    Atol,
    MaxStep,
    RestThreshold,
    Kw,
    Cw,
    Veps,
}

/// Override keys other than `params.*`.
const OPTION_KEYS: &[&str] = &[
    "controller.k1",
    "controller.k2",
    "controller.k3",
    "controller.k4",
    "controller.k5",
    "controller.kp",
    "controller.ki",
    "controller.kt",
    "run.t_end",
    "run.dt",
    "run.r0",
    "solver.rtol",
    "solver.atol",
    "solver.max_step",
    "wall.rest_threshold",
    "wall.k_w",
    "wall.c_w",
    "wall.v_eps",
];

fn target(key: &str, params: &Params, opts: &ModelOptions) -> Result<Target, String> {
    if let Some(name) = key.strip_prefix("params.") {
        return params
            .fields()
            .iter()
            .position(|(n, _)| *n == name)
            .map(Target::Param)
            .ok_or_else(|| format!("unknown parameter {key:?}"));
    }
    let c = opts.controller;
    let needs = |ok: bool, what: &str| -> Result<(), String> {
        if ok {
            Ok(())
        } else {
            Err(format!(
                "override {key:?} needs controller.kind = {what} in the base configuration"
            ))
        }
    };
    let compliant = matches!(opts.wall_model, WallModel::Compliant { .. });
    let t = match key {
        "controller.k1" | "controller.k2" | "controller.k3" | "controller.k4" | "controller.k5" => {
            needs(matches!(c, Controller::StateFeedback { .. }), "\"lqr\"")?;
            Target::Gain(key.as_bytes()[12] as usize - b'1' as usize)
        }
        "controller.kp" | "controller.ki" => {
            needs(
                matches!(c, Controller::Pi { .. } | Controller::TorqueFeedback { .. }),
                "\"pi\" or \"torque_feedback\"",
            )?;
            if key.ends_with("kp") {
                Target::Kp
            } else {
                Target::Ki
            }
        }
        "controller.kt" => {
            needs(
                matches!(c, Controller::TorqueFeedback { .. }),
                "\"torque_feedback\"",
            )?;
            Target::Kt
        }
        "run.t_end" => Target::TEnd,
        "run.dt" => Target::Dt,
        "run.r0" => Target::R0,
        "solver.rtol" => Target::Rtol,
        "solver.atol" => Target::Atol,
        "solver.max_step" => Target::MaxStep,
        "wall.rest_threshold" => Target::RestThreshold,
        "wall.k_w" | "wall.c_w" | "wall.v_eps" => {
            if !compliant {
                return Err(format!(
                    "override {key:?} needs wall.model = \"compliant\" in the base configuration"
                ));
            }
            match key {
                "wall.k_w" => Target::Kw,
                "wall.c_w" => Target::Cw,
                _ => Target::Veps,
            }
        }
        _ => {
            return Err(format!(
                "unknown override key {key:?}; allowed: params.<Table 1 field>, {}",
                OPTION_KEYS.join(", ")
            ))
        }
    };
    Ok(t)
}

fn apply(target: Target, v: f64, p: &mut Params, o: &mut ModelOptions) {
    match target {
        Target::Param(i) => *p.fields_mut()[i].1 = v,
        Target::Gain(i) => {
            if let Controller::StateFeedback { k } = &mut o.controller {
                k[i] = v;
            }
        }
        Target::Kp | Target::Ki | Target::Kt => match &mut o.controller {
            Controller::Pi { kp, ki } => match target {
                Target::Kp => *kp = v,
                _ => *ki = v,
            },
            Controller::TorqueFeedback { kp, ki, kt } => match target {
                Target::Kp => *kp = v,
                Target::Ki => *ki = v,
                _ => *kt = v,
            },
            _ => {}
        },
        Target::TEnd => o.t_end = v,
        Target::Dt => o.output_dt = v,
        Target::R0 => o.initial.r = v,
        Target::Rtol => o.rtol = v,
        Target::Atol => o.atol = v,
        Target::MaxStep => o.max_step = v,
        Target::RestThreshold => o.contact.sticking_velocity = v,
        Target::Kw | Target::Cw | Target::Veps => {
            if let WallModel::Compliant { k_w, c_w, v_eps } = &mut o.wall_model {
                match target {
                    Target::Kw => *k_w = v,
                    Target::Cw => *c_w = v,
                    _ => *v_eps = v,
                }
            }
        }
    }
}

/// A float64 array of any shape (copied, C order) and its shape.
fn float_array(value: &Bound<'_, PyAny>, key: &str) -> PyResult<(Vec<f64>, Vec<usize>)> {
    let py = value.py();
    let np = py.import("numpy")?;
    let arr = np
        .call_method1("ascontiguousarray", (value, "float64"))
        .map_err(|e| {
            config_error(
                py,
                "ConfigTypeError",
                format!("{key} must be an array of real numbers ({e})"),
                key,
                None,
                "an array of real numbers",
            )
        })?;
    let arr = arr.cast_into::<PyArrayDyn<f64>>()?;
    let ro = arr.readonly();
    Ok((ro.as_slice()?.to_vec(), ro.shape().to_vec()))
}

fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|n| n.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Per-case formations: either one template for all cases or one per case.
enum Formations {
    Same(Vec<LayerTemplate>),
    PerCase(Vec<Vec<LayerTemplate>>),
}

/// Reads the `formation` argument. A list of per-layer dicts: the same layers for every case.
/// A dict of arrays: `thickness` of shape `(n_cases, n_layers)` (or `(n_layers,)`, the same for
/// all cases), other fields the same shape; returns the per-case templates and `n_cases`.
fn read_formation(arg: &Bound<'_, PyAny>) -> PyResult<(Formations, Option<usize>)> {
    let py = arg.py();
    let bad_key = |key: &str| {
        let allowed = LAYER_FIELDS.join(", ");
        config_error(
            py,
            "ConfigError",
            format!("unknown formation field {key:?}; allowed: {allowed}"),
            &format!("formation.{key}"),
            None,
            &allowed,
        )
    };
    if let Ok(list) = arg.cast::<PyList>() {
        let mut template = Vec::with_capacity(list.len());
        for (k, layer) in list.iter().enumerate() {
            let d = layer.cast::<PyDict>().map_err(|_| {
                config_error(
                    py,
                    "ConfigTypeError",
                    format!("formation[{k}] must be a dict of layer fields"),
                    "formation",
                    None,
                    "a list of dicts",
                )
            })?;
            let mut t = [f64::NAN; 8];
            for (key, v) in d.iter() {
                let key: String = key.extract()?;
                let i = LAYER_FIELDS
                    .iter()
                    .position(|n| *n == key)
                    .ok_or_else(|| bad_key(&key))?;
                t[i] = v.extract::<f64>().map_err(|_| {
                    config_error(
                        py,
                        "ConfigTypeError",
                        format!("formation[{k}].{key} must be a number"),
                        &format!("formation.{key}"),
                        None,
                        "a real number",
                    )
                })?;
            }
            if t[0].is_nan() {
                return Err(config_error(
                    py,
                    "ConfigError",
                    format!("formation[{k}] has no thickness"),
                    "formation.thickness",
                    None,
                    "a thickness for every layer",
                ));
            }
            template.push(t);
        }
        return Ok((Formations::Same(template), None));
    }
    let d = arg.cast::<PyDict>().map_err(|_| {
        config_error(
            py,
            "ConfigTypeError",
            "formation must be None, a list of layer dicts or a dict of arrays".into(),
            "formation",
            None,
            "None, list[dict] or dict[str, ndarray]",
        )
    })?;
    let mut columns: Vec<Option<(Vec<f64>, Vec<usize>)>> = vec![None; 8];
    for (key, v) in d.iter() {
        let key: String = key.extract()?;
        let i = LAYER_FIELDS
            .iter()
            .position(|n| *n == key)
            .ok_or_else(|| bad_key(&key))?;
        columns[i] = Some(float_array(&v, &format!("formation.{key}"))?);
    }
    let Some((_, shape)) = columns[0].clone() else {
        return Err(config_error(
            py,
            "ConfigError",
            "formation: \"thickness\" is required (it defines the layers)".into(),
            "formation.thickness",
            None,
            "an array of shape (n_cases, n_layers) or (n_layers,)",
        ));
    };
    let (n_cases, n_layers) = match shape.as_slice() {
        [l] => (None, *l),
        [n, l] => (Some(*n), *l),
        _ => {
            return Err(PyValueError::new_err(format!(
                "formation.thickness: expected (n_cases, n_layers) or (n_layers,) but found {}",
                shape_str(&shape)
            )))
        }
    };
    for (i, c) in columns.iter().enumerate() {
        if let Some((_, s)) = c {
            if *s != shape {
                return Err(PyValueError::new_err(format!(
                    "formation.{}: expected {} (as formation.thickness) but found {}",
                    LAYER_FIELDS[i],
                    shape_str(&shape),
                    shape_str(s)
                )));
            }
        }
    }
    let rows = n_cases.unwrap_or(1);
    let per_case: Vec<Vec<LayerTemplate>> = (0..rows)
        .map(|r| {
            let mut layers = Vec::with_capacity(n_layers);
            for l in 0..n_layers {
                let at = r * n_layers + l;
                let h = columns[0].as_ref().map_or(f64::NAN, |c| c.0[at]);
                // Trailing NaN thickness is padding: the case's layers end there.
                if h.is_nan() {
                    break;
                }
                let mut t = [f64::NAN; 8];
                for (i, c) in columns.iter().enumerate() {
                    if let Some((v, _)) = c {
                        t[i] = v[at];
                    }
                }
                layers.push(t);
            }
            layers
        })
        .collect();
    Ok(match n_cases {
        None => (
            Formations::Same(per_case.into_iter().next().unwrap_or_default()),
            None,
        ),
        Some(n) => (Formations::PerCase(per_case), Some(n)),
    })
}

/// Runs many summary-only cases in parallel: the flat config `base`, per-case `overrides`
/// (flat key → float array of length n_cases) and an optional per-case layered `formation`.
/// Returns columnar arrays (see `_drillcore.pyi`). Per-case configuration errors and
/// integration failures are data (`ok`, `failure_*`), not exceptions.
#[pyfunction]
#[pyo3(signature = (base, overrides, threads = 0, formation = None, series = None))]
pub fn simulate_batch<'py>(
    py: Python<'py>,
    base: &Bound<'py, PyDict>,
    overrides: &Bound<'py, PyDict>,
    threads: usize,
    formation: Option<&Bound<'py, PyAny>>,
    series: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (p0, o0) = core_config(base)?;
    let base_template = formation_template(base)?;

    let mut targets = Vec::with_capacity(overrides.len());
    let mut values: Vec<Vec<f64>> = Vec::with_capacity(overrides.len());
    let mut n_cases: Option<(usize, String)> = None;
    let mut check_n = |n: usize, what: String| -> PyResult<()> {
        match &n_cases {
            None => {
                n_cases = Some((n, what));
                Ok(())
            }
            Some((m, first)) if *m != n => Err(PyValueError::new_err(format!(
                "{what}: expected {m} cases (as {first}) but found {n}"
            ))),
            _ => Ok(()),
        }
    };
    for (key, v) in overrides.iter() {
        let key: String = key.extract().map_err(|_| {
            config_error(
                py,
                "ConfigTypeError",
                "override keys must be strings".into(),
                "",
                None,
                "str",
            )
        })?;
        let t = target(&key, &p0, &o0).map_err(|m| {
            config_error(
                py,
                "ConfigError",
                m,
                &key,
                None,
                "params.<field> or a numeric option key",
            )
        })?;
        let (data, shape) = float_array(&v, &key)?;
        if shape.len() != 1 {
            return Err(PyValueError::new_err(format!(
                "overrides[{key:?}]: expected (n_cases,) but found {}",
                shape_str(&shape)
            )));
        }
        check_n(data.len(), format!("overrides[{key:?}]"))?;
        targets.push(t);
        values.push(data);
    }
    let formations = match formation {
        None => Formations::Same(base_template),
        Some(f) if f.is_none() => Formations::Same(base_template),
        Some(f) => {
            let (fm, n) = read_formation(f)?;
            if let Some(n) = n {
                check_n(n, "formation.thickness".into())?;
            }
            fm
        }
    };
    let n = n_cases.map_or(1, |(n, _)| n);
    let spec = match series {
        Some(d) => Some(read_series(d, &targets)?),
        None => None,
    };

    let build = |i: usize| {
        let (mut p, mut o) = (p0, o0);
        for (t, v) in targets.iter().zip(&values) {
            apply(*t, v[i], &mut p, &mut o);
        }
        let template = match &formations {
            Formations::Same(t) => t.as_slice(),
            Formations::PerCase(ts) => ts[i].as_slice(),
        };
        Ok(Case {
            formation: resolve_formation(template, &p),
            params: p,
            options: o,
        })
    };
    let results = py
        .detach(|| run_batch_series(n, threads, spec.as_ref(), build))
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let out = columns(py, &results)?;
    if let Some(spec) = &spec {
        let t: Vec<f64> = output_times(o0.t_end, o0.output_dt)
            .into_iter()
            .step_by(spec.every)
            .collect();
        let m = t.len();
        out.set_item("series.t", PyArray1::from_vec(py, t))?;
        for (k, sig) in spec.signals.iter().enumerate() {
            let mut flat = vec![f64::NAN; n * m];
            for (row, r) in flat.chunks_mut(m.max(1)).zip(&results) {
                if let Some(v) = r.series.get(k) {
                    row[..v.len().min(m)].copy_from_slice(&v[..v.len().min(m)]);
                }
            }
            let arr = PyArray1::from_vec(py, flat).reshape([n, m])?;
            out.set_item(format!("series.{}", sig.name()), arr)?;
        }
    }
    Ok(out)
}

/// Reads the `series` argument: `{"signals": [names], "every": k}`.
fn read_series(d: &Bound<'_, PyDict>, targets: &[Target]) -> PyResult<SeriesSpec> {
    let py = d.py();
    let allowed = Signal::ALL.map(Signal::name).join(", ");
    for key in d.keys() {
        let key: String = key.extract()?;
        if key != "signals" && key != "every" {
            return Err(config_error(
                py,
                "ConfigError",
                format!("unknown series key {key:?}; allowed: signals, every"),
                &format!("series.{key}"),
                None,
                "signals, every",
            ));
        }
    }
    let every = match d.get_item("every")? {
        None => 1,
        Some(v) => match v.extract::<usize>() {
            Ok(k) if k >= 1 => k,
            _ => {
                return Err(config_error(
                    py,
                    "ConfigError",
                    format!("series.every = {v} must be an integer >= 1"),
                    "series.every",
                    None,
                    "integer >= 1",
                ))
            }
        },
    };
    let names: Vec<String> = match d.get_item("signals")? {
        None => Vec::new(),
        Some(v) => v.extract().map_err(|_| {
            config_error(
                py,
                "ConfigTypeError",
                "series.signals must be a list of signal names".into(),
                "series.signals",
                None,
                &allowed,
            )
        })?,
    };
    let mut signals = Vec::with_capacity(names.len());
    for name in names {
        signals.push(Signal::from_name(&name).ok_or_else(|| {
            config_error(
                py,
                "ConfigError",
                format!("unknown series signal {name:?}; allowed: {allowed}"),
                "series.signals",
                None,
                &allowed,
            )
        })?);
    }
    if targets
        .iter()
        .any(|t| matches!(t, Target::TEnd | Target::Dt))
    {
        return Err(config_error(
            py,
            "ConfigError",
            "series needs one time grid: run.t_end and run.dt cannot be overridden per case".into(),
            "series",
            None,
            "no run.t_end / run.dt overrides",
        ));
    }
    Ok(SeriesSpec { every, signals })
}

/// A named per-case metric.
type Metric<T> = (&'static str, fn(&CaseResult) -> T);

fn columns<'py>(py: Python<'py>, results: &[CaseResult]) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    // A case that never ran (invalid configuration, panic) has NaN metrics.
    let ran = |r: &CaseResult| {
        matches!(
            r.failure,
            None | Some(CaseFailure::Model(ModelError::Solve(_)))
        )
    };
    let float = |f: fn(&CaseResult) -> f64| -> Vec<f64> {
        results
            .iter()
            .map(|r| if ran(r) { f(r) } else { f64::NAN })
            .collect()
    };
    let floats: [Metric<f64>; 13] = [
        ("peak_bit_speed", |r| r.run.summary.peak_bit_speed),
        ("min_bit_speed", |r| r.run.summary.min_bit_speed),
        ("stick_fraction", |r| r.run.summary.stick_fraction),
        ("off_bottom_fraction", |r| r.run.summary.off_bottom_fraction),
        ("peak_lateral", |r| r.run.summary.peak_lateral),
        ("rms_top_torque", |r| r.run.summary.rms_top_torque),
        ("peak_top_torque", |r| r.run.summary.peak_top_torque),
        ("mean_wob_last_half", |r| r.run.summary.mean_wob_last_half),
        ("mean_bit_speed_last_half", |r| {
            r.run.summary.mean_bit_speed_last_half
        }),
        ("max_table_speed_deviation", |r| {
            r.run.summary.max_table_speed_deviation
        }),
        ("wall_contact_fraction", |r| {
            r.run.summary.wall_contact_fraction
        }),
        ("f_bar", |r| r.run.f_bar),
        ("t_reached", |r| r.run.t_reached),
    ];
    for (name, f) in floats {
        out.set_item(name, PyArray1::from_vec(py, float(f)))?;
    }
    let ints: [Metric<usize>; 10] = [
        ("n_impacts", |r| r.run.summary.n_impacts),
        ("n_lift_offs", |r| r.run.summary.n_lift_offs),
        ("n_touch_downs", |r| r.run.counts.touch_downs),
        ("n_contact_mode_changes", |r| r.run.counts.contact_modes),
        ("final_layer", |r| r.run.final_layer),
        ("n_rhs", |r| r.run.stats.n_rhs),
        ("n_accepted", |r| r.run.stats.n_accepted),
        ("n_rejected", |r| r.run.stats.n_rejected),
        ("n_events", |r| r.run.stats.n_events),
        ("frictionless_fallbacks", |r| r.run.frictionless_fallbacks),
    ];
    for (name, f) in ints {
        let v: Vec<i64> = results.iter().map(|r| f(r) as i64).collect();
        out.set_item(name, PyArray1::from_vec(py, v))?;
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
