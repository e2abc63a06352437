//! PyO3 bindings of `drillcore`: conversions, error mapping and GIL release only.
//!
//! Python hands over a flat configuration dict (`drillstring.config.Config.to_core_dict`), never
//! callbacks; the integration runs with the GIL released. Bad configurations raise
//! `drillstring.errors.ConfigError` (a `ValueError`) or `ConfigTypeError` (also a `TypeError`)
//! naming the key; an integration failure is returned as data (`failure`) with its time and
//! cause, together with the outputs computed up to it.

mod batch;
mod config;

use drillcore::model::{self, ContactMode, ModelEvent, Simulation};
use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use config::{
    config_error, core_config, core_config_observed, formation_config, observer_config, to_py_err,
};

fn mode_name(m: ContactMode) -> &'static str {
    match m {
        ContactMode::Free => "free",
        ContactMode::Rolling => "rolling",
        ContactMode::Sliding => "sliding",
        ContactMode::Compliant => "compliant",
    }
}

/// Runs one simulation; returns a dict of numpy arrays and plain values (see `_drillcore.pyi`).
/// `observer` (the matrices of `Config.observer_arrays()`) is required for
/// `controller.kind = "lqr_observer"` and rejected for the other kinds (an empty dict counts as
/// none); with it `signals["bit_speed_estimate"]` holds the estimated bit speed.
#[pyfunction]
#[pyo3(signature = (config, observer=None))]
fn simulate<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyDict>,
    observer: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (params, opts, observer_gains) = core_config_observed(config)?;
    let formation = formation_config(config, &params)?;
    let observer = observer.filter(|o| !o.is_empty());
    let sim = match (observer_gains, observer) {
        (None, None) => py.detach(|| model::simulate_formation(&params, &opts, &formation)),
        (Some(k), Some(obs)) => {
            let obs = observer_config(obs, k)?;
            py.detach(|| model::simulate_observed_formation(&params, &opts, &formation, &obs))
        }
        (Some(_), None) => {
            return Err(config_error(
                py,
                "ConfigError",
                "controller.kind = \"lqr_observer\" needs the observer matrices: \
                 simulate(config, observer) with observer = Config.observer_arrays() \
                 (keys A, B, C, L, w)"
                    .into(),
                "controller.kind",
                None,
                "an observer dict",
            ))
        }
        (None, Some(_)) => {
            let kind = config
                .get_item("controller.kind")?
                .map(|v| v.str().map(|s| s.to_string()))
                .transpose()?
                .unwrap_or_else(|| "open_loop".into());
            return Err(config_error(
                py,
                "ConfigError",
                format!(
                    "observer matrices were given but controller.kind = {kind:?} does not use \
                     them; set controller.kind = \"lqr_observer\" or pass observer=None"
                ),
                "controller.kind",
                None,
                "lqr_observer",
            ));
        }
    }
    .map_err(|e| to_py_err(py, &e))?;
    simulation_to_dict(py, sim)
}

/// The stored outputs of one run (`simulate(...)["outputs"]`): the public states and the
/// derived signals are computed from the stored internal states when asked for, so a caller
/// that reads only the summary or the events does not pay for them.
#[pyclass(frozen, module = "drillstring._drillcore")]
struct Outputs {
    sim: Simulation,
}

#[pymethods]
impl Outputs {
    /// The states `(n, 11)` in `state_names` order.
    fn states<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.sim.t.len();
        let flat = py.detach(|| self.sim.states().into_flattened());
        PyArray1::from_vec(py, flat).reshape([n, 11])
    }

    /// The derived signals: a dict of `(n,)` arrays (`contact_mode` as uint8).
    fn signals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let g = py.detach(|| self.sim.signals());
        let signals = PyDict::new(py);
        for (name, v) in [
            ("wob", g.wob),
            ("tob", g.tob),
            ("top_torque", g.top_torque),
            ("v_c", g.v_c),
            ("current", g.current),
            ("bit_speed", g.bit_speed),
            ("table_speed", g.table_speed),
            ("lateral_r", g.lateral_r),
            ("wall_force", g.wall_force),
        ] {
            signals.set_item(name, PyArray1::from_vec(py, v))?;
        }
        signals.set_item("contact_mode", PyArray1::from_vec(py, g.contact_mode))?;
        // Only the observer loop has an estimate; other runs keep equal-length signal columns.
        if !g.bit_speed_estimate.is_empty() {
            signals.set_item(
                "bit_speed_estimate",
                PyArray1::from_vec(py, g.bit_speed_estimate),
            )?;
        }
        Ok(signals)
    }

    /// Number of output samples.
    fn __len__(&self) -> usize {
        self.sim.t.len()
    }
}

/// Converts a finished run: the output times, events, statistics and summary at once, the
/// states and signals behind an [`Outputs`] handle.
fn simulation_to_dict(py: Python<'_>, sim: Simulation) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("t", PyArray1::from_slice(py, &sim.t))?;
    out.set_item("state_names", PyList::new(py, model::PUBLIC_NAMES)?)?;
    out.set_item("events", events_to_dict(py, &sim.events)?)?;

    let s = &sim.stats;
    let stats = PyDict::new(py);
    stats.set_item("n_rhs", s.n_rhs)?;
    stats.set_item("n_accepted", s.n_accepted)?;
    stats.set_item("n_rejected", s.n_rejected)?;
    stats.set_item("n_events", s.n_events)?;
    stats.set_item("stiff", s.stiff)?;
    stats.set_item("frictionless_fallbacks", sim.frictionless_fallbacks)?;
    out.set_item("stats", stats)?;

    let m = &sim.summary;
    let summary = PyDict::new(py);
    for (name, v) in [
        ("peak_bit_speed", m.peak_bit_speed),
        ("min_bit_speed", m.min_bit_speed),
        ("stick_fraction", m.stick_fraction),
        ("off_bottom_fraction", m.off_bottom_fraction),
        ("peak_lateral", m.peak_lateral),
        ("rms_top_torque", m.rms_top_torque),
        ("peak_top_torque", m.peak_top_torque),
        ("mean_wob_last_half", m.mean_wob_last_half),
        ("mean_bit_speed_last_half", m.mean_bit_speed_last_half),
        ("max_table_speed_deviation", m.max_table_speed_deviation),
        ("wall_contact_fraction", m.wall_contact_fraction),
    ] {
        summary.set_item(name, v)?;
    }
    summary.set_item("n_impacts", m.n_impacts)?;
    summary.set_item("n_lift_offs", m.n_lift_offs)?;
    out.set_item("summary", summary)?;
    out.set_item("f_bar", sim.f_bar)?;

    match &sim.failure {
        None => out.set_item("failure", py.None())?,
        Some(e) => {
            let f = PyDict::new(py);
            f.set_item("kind", config::failure_kind(e))?;
            f.set_item("t", e.time())?;
            f.set_item("message", e.to_string())?;
            out.set_item("failure", f)?;
        }
    }
    out.set_item("outputs", Outputs { sim })?;
    Ok(out)
}

fn events_to_dict<'py>(py: Python<'py>, events: &[ModelEvent]) -> PyResult<Bound<'py, PyDict>> {
    let n = events.len();
    let mut kind = Vec::with_capacity(n);
    let mut t = Vec::with_capacity(n);
    let mut approach = vec![f64::NAN; n];
    let mut p_r = vec![f64::NAN; n];
    let mut p_theta = vec![f64::NAN; n];
    let mut rolling: Vec<Option<bool>> = vec![None; n];
    let mut from: Vec<Option<&str>> = vec![None; n];
    let mut to: Vec<Option<&str>> = vec![None; n];
    let mut layer: Vec<Option<usize>> = vec![None; n];
    for (i, e) in events.iter().enumerate() {
        t.push(e.t());
        kind.push(match *e {
            ModelEvent::Impact {
                approach_velocity,
                p_r: pr,
                p_theta: pt,
                rolling: rl,
                ..
            } => {
                approach[i] = approach_velocity;
                p_r[i] = pr;
                p_theta[i] = pt;
                rolling[i] = Some(rl);
                "impact"
            }
            ModelEvent::LiftOff { .. } => "lift_off",
            ModelEvent::TouchDown { .. } => "touch_down",
            ModelEvent::ContactMode { from: a, to: b, .. } => {
                from[i] = Some(mode_name(a));
                to[i] = Some(mode_name(b));
                "contact_mode"
            }
            ModelEvent::LayerChange { layer: k, .. } => {
                layer[i] = Some(k);
                "layer_change"
            }
        });
    }
    let d = PyDict::new(py);
    d.set_item("kind", PyList::new(py, kind)?)?;
    d.set_item("t", PyArray1::from_vec(py, t))?;
    d.set_item("approach_velocity", PyArray1::from_vec(py, approach))?;
    d.set_item("p_r", PyArray1::from_vec(py, p_r))?;
    d.set_item("p_theta", PyArray1::from_vec(py, p_theta))?;
    d.set_item("rolling", PyList::new(py, rolling)?)?;
    d.set_item("from", PyList::new(py, from)?)?;
    d.set_item("to", PyList::new(py, to)?)?;
    d.set_item("layer", PyList::new(py, layer)?)?;
    Ok(d)
}

/// The model's derivative at one `(t, state)` (public order, free flight).
#[pyfunction]
fn derivative<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyDict>,
    t: f64,
    state: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (params, opts) = core_config(config)?;
    let model = model::Model::new(params, opts).map_err(|e| to_py_err(py, &e))?;
    let s: [f64; 11] = state.as_slice()?.try_into().map_err(|_| {
        PyValueError::new_err(format!(
            "state: expected (11,) but found ({},)",
            state.len()
        ))
    })?;
    Ok(PyArray1::from_slice(
        py,
        &model::simulate::derivative_with(&model, t, &s),
    ))
}

/// The model's derivative at many `(t_i, state_i)`: `t` of shape `(n,)`, `states` `(n, 11)`.
#[pyfunction]
fn derivatives<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyDict>,
    t: PyReadonlyArray1<'py, f64>,
    states: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (params, opts) = core_config(config)?;
    let model = model::Model::new(params, opts).map_err(|e| to_py_err(py, &e))?;
    let t = t.as_array();
    let states = states.as_array();
    if states.ncols() != 11 || states.nrows() != t.len() {
        return Err(PyValueError::new_err(format!(
            "states: expected ({}, 11) but found {:?}",
            t.len(),
            states.shape()
        )));
    }
    let mut out = Vec::with_capacity(11 * t.len());
    for (ti, row) in t.iter().zip(states.rows()) {
        let s: [f64; 11] = std::array::from_fn(|j| row[j]);
        out.extend_from_slice(&model::simulate::derivative_with(&model, *ti, &s));
    }
    PyArray1::from_vec(py, out).reshape([t.len(), 11])
}

/// The initial state (public order) and F̄ of Eq. 8 for a configuration.
#[pyfunction]
fn initial_state<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyDict>,
) -> PyResult<(Bound<'py, PyArray1<f64>>, f64)> {
    let (params, opts) = core_config(config)?;
    let model = model::Model::new(params, opts).map_err(|e| to_py_err(py, &e))?;
    let y = model::to_public(&model.initial_state());
    Ok((PyArray1::from_slice(py, &y), model.f_bar))
}

/// Appendix A quantities and the critical frequencies of Section 4, SI units.
#[pyfunction]
fn derived<'py>(py: Python<'py>, config: &Bound<'py, PyDict>) -> PyResult<Bound<'py, PyDict>> {
    let (params, _) = core_config(config)?;
    let d = params.derived();
    let c = d.critical_frequencies(&params);
    let out = PyDict::new(py);
    for (name, v) in [
        ("I_A", d.i_a),
        ("I_p", d.i_p),
        ("G", d.shear_modulus),
        ("J", d.j),
        ("m", d.m),
        ("m_f", d.m_f),
        ("k_0", d.k_0),
        ("k_T", d.k_t),
        ("c_h", d.c_h),
        ("c_v", d.c_v),
        ("m_a", d.m_a),
        ("k_a", d.k_a),
        ("clearance", d.clearance),
        ("R", d.r_collar),
        ("r_h", d.r_h),
        ("rop", d.rop),
        ("delta_c", d.delta_c),
        ("omega_axial", c.axial),
        ("omega_torsional", c.torsional),
        ("omega_whirl", c.whirl),
        ("omega_axial_in_contact", c.axial_in_contact),
    ] {
        out.set_item(name, v)?;
    }
    Ok(out)
}

/// The `drillstring._drillcore` extension module.
#[pymodule]
fn _drillcore(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(derivative, m)?)?;
    m.add_function(wrap_pyfunction!(derivatives, m)?)?;
    m.add_function(wrap_pyfunction!(initial_state, m)?)?;
    m.add_function(wrap_pyfunction!(derived, m)?)?;
    m.add_function(wrap_pyfunction!(batch::simulate_batch, m)?)?;
    m.add_class::<Outputs>()?;
    Ok(())
}
