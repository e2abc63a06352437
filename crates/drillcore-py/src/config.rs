//! The flat configuration dict of `Config.to_core_dict()` → `(Params, ModelOptions)`, and the
//! mapping of core errors to the package's Python exceptions.

use drillcore::model::formation::LAYER_FIELDS;
use drillcore::model::observer::{matrix_from_row_major, N_MEAS, N_OBS};
use drillcore::model::{
    Controller, DragLength, Formation, Layer, ModelError, ModelOptions, ObserverController,
    ObserverError, ObserverStart, Params, TobModel, WallModel,
};
use numpy::{PyArrayDyn, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

/// Keys other than `params.*` that the core reads, with the name of the Python config field.
const KEYS: &[&str] = &[
    "controller.kind",
    "controller.k1",
    "controller.k2",
    "controller.k3",
    "controller.k4",
    "controller.k5",
    "controller.kp",
    "controller.ki",
    "controller.kt",
    "wall.model",
    "wall.k_w",
    "wall.c_w",
    "wall.v_eps",
    "wall.rest_threshold",
    "solver.rtol",
    "solver.atol",
    "solver.max_step",
    "solver.event_samples",
    "solver.max_steps",
    "run.t_end",
    "run.dt",
    "run.r0",
    "run.theta0",
    "run.phi0",
    "model.tob_model",
    "model.friction_arm",
    "model.drag_length",
    "model.elastic_moment",
    "model.bit_contact",
];

/// Builds a `drillstring.errors` exception (`ConfigError` or `ConfigTypeError`).
pub(crate) fn config_error(
    py: Python<'_>,
    class: &str,
    message: String,
    field: &str,
    value: Option<f64>,
    allowed: &str,
) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let cls = py.import("drillstring.errors")?.getattr(class)?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("field", field)?;
        kwargs.set_item("value", value)?;
        kwargs.set_item("allowed", allowed)?;
        Ok(PyErr::from_value(
            cls.call((message.clone(),), Some(&kwargs))?,
        ))
    };
    build().unwrap_or_else(|_| PyValueError::new_err(message))
}

/// The Python configuration name of a core option field.
fn option_key(field: &str) -> String {
    match field {
        "t_end" => "run.t_end".into(),
        "output_dt" => "run.dt".into(),
        "initial.r" => "run.r0".into(),
        "initial.theta" => "run.theta0".into(),
        "initial.phi" => "run.phi0".into(),
        "rtol" | "atol" | "max_step" | "event_samples" | "max_steps" => format!("solver.{field}"),
        "contact.sticking_velocity" => "wall.rest_threshold".into(),
        f if f.starts_with("wall_model.") => f.replacen("wall_model.", "wall.", 1),
        f if f.starts_with("controller.") => f.into(),
        f => format!("model.{f}"),
    }
}

/// Maps a core error to the package's exception: bad parameters and options are
/// `ConfigError` (a `ValueError`) naming the configuration key; integration failures are
/// `RuntimeError`s carrying the time.
pub fn to_py_err(py: Python<'_>, e: &ModelError) -> PyErr {
    let out_of_range = |key: String, value: f64, allowed: &str, context: &str| {
        let message = format!("{key} = {value} is out of range{context}: must be {allowed}");
        config_error(py, "ConfigError", message, &key, Some(value), allowed)
    };
    match *e {
        ModelError::InvalidParameter {
            field,
            value,
            allowed,
        } => out_of_range(format!("params.{field}"), value, allowed, ""),
        ModelError::InvalidOption {
            field,
            value,
            allowed,
        } => out_of_range(option_key(field), value, allowed, ""),
        ModelError::InvalidLayer {
            layer,
            field,
            value,
            allowed,
        } => out_of_range(
            format!("formation.{field}[{layer}]"),
            value,
            allowed,
            &format!(" (formation layer {layer})"),
        ),
        ModelError::InvalidObserver(ref o) => {
            let key = format!("observer.{}", o.name());
            let value = match *o {
                ObserverError::NonFinite { value, .. } => Some(value),
                ObserverError::Shape { .. } => None,
            };
            config_error(
                py,
                "ConfigError",
                o.to_string(),
                &key,
                value,
                "see the message",
            )
        }
        ModelError::Solve(ref s) => pyo3::exceptions::PyRuntimeError::new_err(s.to_string()),
    }
}

/// A short machine-readable name of a failure ([`ModelError::kind`]).
pub fn failure_kind(e: &ModelError) -> &'static str {
    e.kind()
}

/// Reads the configuration dict. Missing keys take their defaults (Table 1, `ModelOptions`).
/// `controller.kind = "lqr_observer"` is rejected (naming `controller.kind`): it needs the
/// observer matrices, which only `simulate(config, observer)` takes ([`core_config_observed`]).
pub fn core_config(d: &Bound<'_, PyDict>) -> PyResult<(Params, ModelOptions)> {
    let (p, o, observer_gains) = core_config_observed(d)?;
    if observer_gains.is_some() {
        return Err(config_error(
            d.py(),
            "ConfigError",
            "controller.kind = \"lqr_observer\" needs the observer matrices: it runs only in \
             simulate(config, observer)"
                .into(),
            "controller.kind",
            None,
            "open_loop, lqr, pi, torque_feedback",
        ));
    }
    Ok((p, o))
}

/// [`core_config`] that also accepts `controller.kind = "lqr_observer"`: then the third value
/// holds the Eq. 21 gains K_1..K_5 acting on the observer's estimate, and `controller` of the
/// options is left at `OpenLoop` (unused by the observer loop).
pub fn core_config_observed(
    d: &Bound<'_, PyDict>,
) -> PyResult<(Params, ModelOptions, Option<[f64; 5]>)> {
    let py = d.py();
    let mut observer_gains = None;
    let mut p = Params::table1();
    let mut o = ModelOptions::default();
    let names: Vec<&str> = p.fields().iter().map(|(n, _)| *n).collect();
    for key in d.keys() {
        let key: String = key.extract().map_err(|_| {
            config_error(
                py,
                "ConfigTypeError",
                "configuration keys must be strings".into(),
                "",
                None,
                "str",
            )
        })?;
        let known = KEYS.contains(&key.as_str())
            || key
                .strip_prefix("params.")
                .is_some_and(|n| names.contains(&n))
            || key
                .strip_prefix("formation.")
                .is_some_and(|n| LAYER_FIELDS.contains(&n));
        if !known {
            let allowed = "params.<Table 1 field> or one of ".to_string() + &KEYS.join(", ");
            return Err(config_error(
                py,
                "ConfigError",
                format!("unknown configuration key {key:?}; allowed: {allowed}"),
                &key,
                None,
                &allowed,
            ));
        }
    }
    let num = |key: &str| -> PyResult<Option<f64>> {
        match d.get_item(key)? {
            None => Ok(None),
            Some(v) => v.extract::<f64>().map(Some).map_err(|_| {
                config_error(
                    py,
                    "ConfigTypeError",
                    format!(
                        "{key} must be a number, found {}",
                        v.get_type()
                            .name()
                            .map(|n| n.to_string())
                            .unwrap_or_default()
                    ),
                    key,
                    None,
                    "a real number",
                )
            }),
        }
    };
    let text = |key: &str| -> PyResult<Option<String>> {
        match d.get_item(key)? {
            None => Ok(None),
            Some(v) => match v.cast::<PyString>() {
                Ok(s) => Ok(Some(s.to_string())),
                Err(_) => Err(config_error(
                    py,
                    "ConfigTypeError",
                    format!("{key} must be a string"),
                    key,
                    None,
                    "a string",
                )),
            },
        }
    };
    let count = |key: &str, v: f64| -> PyResult<usize> {
        if v.is_finite() && v >= 0.0 && v.fract() == 0.0 && v <= 1e15 {
            Ok(v as usize)
        } else {
            Err(config_error(
                py,
                "ConfigError",
                format!("{key} = {v} must be a non-negative integer"),
                key,
                Some(v),
                "integer >= 0",
            ))
        }
    };

    for (name, slot) in p.fields_mut() {
        if let Some(v) = num(&format!("params.{name}"))? {
            *slot = v;
        }
    }

    let gain = |k: &str| -> PyResult<f64> { Ok(num(&format!("controller.{k}"))?.unwrap_or(0.0)) };
    if let Some(kind) = text("controller.kind")? {
        o.controller = match kind.as_str() {
            "open_loop" => Controller::OpenLoop,
            "lqr_observer" => {
                observer_gains = Some([
                    gain("k1")?,
                    gain("k2")?,
                    gain("k3")?,
                    gain("k4")?,
                    gain("k5")?,
                ]);
                Controller::OpenLoop
            }
            "lqr" => Controller::StateFeedback {
                k: [
                    gain("k1")?,
                    gain("k2")?,
                    gain("k3")?,
                    gain("k4")?,
                    gain("k5")?,
                ],
            },
            "pi" => Controller::Pi {
                kp: gain("kp")?,
                ki: gain("ki")?,
            },
            "torque_feedback" => Controller::TorqueFeedback {
                kp: gain("kp")?,
                ki: gain("ki")?,
                kt: gain("kt")?,
            },
            other => {
                let allowed = "open_loop, lqr, lqr_observer, pi, torque_feedback";
                return Err(config_error(py, "ConfigError", format!("controller.kind = {other:?} is not supported by the core; allowed: {allowed}"), "controller.kind", None, allowed));
            }
        };
    }

    if let Some(model) = text("wall.model")? {
        o.wall_model = match model.as_str() {
            "impact" => WallModel::Impact,
            "compliant" => WallModel::Compliant {
                k_w: num("wall.k_w")?.unwrap_or(1e8),
                c_w: num("wall.c_w")?.unwrap_or(0.0),
                v_eps: num("wall.v_eps")?.unwrap_or(1e-3),
            },
            "none" => WallModel::None,
            other => {
                let allowed = "impact, compliant, none";
                return Err(config_error(
                    py,
                    "ConfigError",
                    format!("wall.model = {other:?}; allowed: {allowed}"),
                    "wall.model",
                    None,
                    allowed,
                ));
            }
        };
    }
    if let Some(v) = num("wall.rest_threshold")? {
        o.contact.sticking_velocity = v;
    }
    if let Some(v) = num("solver.rtol")? {
        o.rtol = v;
    }
    if let Some(v) = num("solver.atol")? {
        o.atol = v;
    }
    if let Some(v) = num("solver.max_step")? {
        o.max_step = v;
    }
    if let Some(v) = num("solver.event_samples")? {
        o.event_samples = count("solver.event_samples", v)?;
    }
    if let Some(v) = num("solver.max_steps")? {
        o.max_steps = count("solver.max_steps", v)?.max(1);
    }
    if let Some(v) = num("run.t_end")? {
        o.t_end = v;
    }
    if let Some(v) = num("run.dt")? {
        o.output_dt = v;
    }
    if let Some(v) = num("run.r0")? {
        o.initial.r = v;
    }
    if let Some(v) = num("run.theta0")? {
        o.initial.theta = v;
    }
    if let Some(v) = num("run.phi0")? {
        o.initial.phi = v;
    }
    if let Some(tob) = text("model.tob_model")? {
        o.tob_model = match tob.as_str() {
            "radius_scaled" => TobModel::RadiusScaled,
            "literal" => TobModel::Literal,
            "flat_bit" => TobModel::FlatBit,
            "arm" => TobModel::Arm(num("model.friction_arm")?.unwrap_or(f64::NAN)),
            other => {
                let allowed = "radius_scaled, literal, flat_bit, arm";
                return Err(config_error(
                    py,
                    "ConfigError",
                    format!("model.tob_model = {other:?}; allowed: {allowed}"),
                    "model.tob_model",
                    None,
                    allowed,
                ));
            }
        };
    }
    if d.contains("model.friction_arm")? && !matches!(o.tob_model, TobModel::Arm(_)) {
        return Err(config_error(
            py,
            "ConfigError",
            "model.friction_arm is used only with model.tob_model = \"arm\"".into(),
            "model.friction_arm",
            None,
            "absent unless model.tob_model = \"arm\"",
        ));
    }
    if let Some(drag) = text("model.drag_length")? {
        o.drag_length = match drag.as_str() {
            "diameter" => DragLength::Diameter,
            "radius" => DragLength::Radius,
            other => {
                let allowed = "diameter, radius";
                return Err(config_error(
                    py,
                    "ConfigError",
                    format!("model.drag_length = {other:?}; allowed: {allowed}"),
                    "model.drag_length",
                    None,
                    allowed,
                ));
            }
        };
    }
    if let Some(v) = num("model.elastic_moment")? {
        o.elastic_moment = v != 0.0;
    }
    if let Some(v) = num("model.bit_contact")? {
        o.bit_contact = v != 0.0;
    }
    Ok((p, o, observer_gains))
}

/// Keys of the observer dict of `simulate(config, observer)`.
const OBSERVER_KEYS: [&str; 6] = ["A", "B", "C", "L", "w", "z0"];

/// The observer dict `{A (6, 6), B (6,) or (6, 1), C (4, 6), L (6, 4), w (6,), z0 (6,)
/// optional}` (numpy arrays or nested sequences of numbers) and the gains → the core's
/// [`ObserverController`]. Without `z0` the observer starts from the off-bottom steady state
/// ([`ObserverStart::OffBottom`]). Bad keys, shapes or entries raise `ConfigError` (a
/// `ValueError`) naming `observer.<key>`, e.g. "observer.A: expected (6, 6) but found (5, 5)".
pub fn observer_config(obs: &Bound<'_, PyDict>, k: [f64; 5]) -> PyResult<ObserverController> {
    let py = obs.py();
    for key in obs.keys() {
        let name = key.str()?.to_string();
        if !key.is_instance_of::<PyString>() || !OBSERVER_KEYS.contains(&name.as_str()) {
            let allowed = OBSERVER_KEYS.join(", ");
            return Err(config_error(
                py,
                "ConfigError",
                format!("unknown observer key {name:?}; allowed: {allowed}"),
                &format!("observer.{name}"),
                None,
                &allowed,
            ));
        }
    }
    let numpy = py.import("numpy")?;
    // (shape, row-major data) of observer[name], or None if absent.
    let array = |name: &'static str| -> PyResult<Option<(Vec<usize>, Vec<f64>)>> {
        let Some(v) = obs.get_item(name)? else {
            return Ok(None);
        };
        let key = format!("observer.{name}");
        let type_error = || {
            config_error(
                py,
                "ConfigTypeError",
                format!("{key} must be an array of real numbers"),
                &key,
                None,
                "an array of real numbers",
            )
        };
        let arr = numpy
            .call_method1("asarray", (v, "float64"))
            .map_err(|_| type_error())?;
        let arr = arr
            .cast_into::<PyArrayDyn<f64>>()
            .map_err(|_| type_error())?;
        let ro = arr.readonly();
        let view = ro.as_array();
        Ok(Some((
            view.shape().to_vec(),
            view.iter().copied().collect(),
        )))
    };
    let required = |name: &'static str| -> PyResult<(Vec<usize>, Vec<f64>)> {
        array(name)?.ok_or_else(|| {
            config_error(
                py,
                "ConfigError",
                format!(
                    "observer.{name} is missing; the observer dict needs A (6, 6), B (6,), \
                     C (4, 6), L (6, 4) and w (6,) (Config.observer_arrays())"
                ),
                &format!("observer.{name}"),
                None,
                "A, B, C, L, w",
            )
        })
    };
    let err = |e: ObserverError| to_py_err(py, &ModelError::from(e));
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
    Ok(ObserverController {
        a,
        b,
        c,
        l,
        w,
        k,
        start,
    })
}

/// One layer of a formation template: the [`LAYER_FIELDS`] values, NaN meaning "the value
/// of the case's `params`" (`params.k_c`, …).
pub type LayerTemplate = [f64; 8];

/// Resolves a template against a case's parameters: no layers is the homogeneous formation.
pub fn resolve_formation(template: &[LayerTemplate], params: &Params) -> Formation {
    if template.is_empty() {
        return Formation::Homogeneous;
    }
    let layers = template
        .iter()
        .map(|t| {
            let mut layer = Layer::from_params(params, t[0]);
            for (k, (_, slot)) in layer.fields_mut().into_iter().enumerate() {
                if !t[k].is_nan() {
                    *slot = t[k];
                }
            }
            layer
        })
        .collect();
    Formation::Layered { layers }
}

/// Reads the layered formation of a flat configuration dict as a template: `formation.<field>`
/// for the fields of [`LAYER_FIELDS`] (`thickness`, `k_c`, `s_0`, `mu`, `zeta`, `n_b`, `c_1`,
/// `c_2`), each a sequence of floats, one per layer (top first). `formation.thickness` defines
/// the layers (its length is the number of layers); a missing key or a NaN entry takes the
/// value of `params`. Without `formation.thickness` the formation is homogeneous (an empty
/// template; other `formation.*` keys are then an error).
pub fn formation_template(d: &Bound<'_, PyDict>) -> PyResult<Vec<LayerTemplate>> {
    let py = d.py();
    let seq = |key: &str| -> PyResult<Option<Vec<f64>>> {
        match d.get_item(key)? {
            None => Ok(None),
            Some(v) => v.extract::<Vec<f64>>().map(Some).map_err(|_| {
                config_error(
                    py,
                    "ConfigTypeError",
                    format!("{key} must be a sequence of numbers (one per layer)"),
                    key,
                    None,
                    "a sequence of real numbers",
                )
            }),
        }
    };
    let Some(thickness) = seq("formation.thickness")? else {
        for name in LAYER_FIELDS {
            let key = format!("formation.{name}");
            if d.contains(&key)? {
                return Err(config_error(
                    py,
                    "ConfigError",
                    format!("{key} given without formation.thickness (which defines the layers)"),
                    &key,
                    None,
                    "formation.thickness with one entry per layer",
                ));
            }
        }
        return Ok(Vec::new());
    };
    let mut template: Vec<LayerTemplate> = thickness
        .iter()
        .map(|&h| {
            let mut t = [f64::NAN; 8];
            t[0] = h;
            t
        })
        .collect();
    for (k, name) in LAYER_FIELDS.iter().enumerate().skip(1) {
        let key = format!("formation.{name}");
        let Some(values) = seq(&key)? else { continue };
        if values.len() != template.len() {
            return Err(config_error(
                py,
                "ConfigError",
                format!(
                    "{key}: expected ({},) (one per layer, as formation.thickness) but found ({},)",
                    template.len(),
                    values.len()
                ),
                &key,
                None,
                "one value per layer",
            ));
        }
        for (t, v) in template.iter_mut().zip(values) {
            t[k] = v;
        }
    }
    Ok(template)
}

/// The formation of a flat configuration dict ([`formation_template`] resolved against
/// `params`).
pub fn formation_config(d: &Bound<'_, PyDict>, params: &Params) -> PyResult<Formation> {
    Ok(resolve_formation(&formation_template(d)?, params))
}
