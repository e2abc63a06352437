//! The outputs of one run as Python objects: times, events, statistics and summary at once,
//! states and signals behind the [`Outputs`] handle.

use drillcore::integrate::Stats;
use drillcore::model::summary::Summary;
use drillcore::model::{self, ContactMode, ModelEvent, Simulation};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

fn mode_name(m: ContactMode) -> &'static str {
    match m {
        ContactMode::Free => "free",
        ContactMode::Rolling => "rolling",
        ContactMode::Sliding => "sliding",
        ContactMode::Compliant => "compliant",
    }
}

/// The stored outputs of one run (`simulate(...)["outputs"]`): the public states and the
/// derived signals are computed from the stored internal states when asked for, so a caller
/// that reads only the summary or the events does not pay for them.
#[pyclass(frozen, module = "drillstring._drillcore")]
pub struct Outputs {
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
            ("omega_d", g.omega_d),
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

/// The integrator counters (`n_rhs`, `n_accepted`, `n_rejected`, `n_events`, `stiff`).
pub fn stats_to_dict<'py>(py: Python<'py>, s: &Stats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("n_rhs", s.n_rhs)?;
    d.set_item("n_accepted", s.n_accepted)?;
    d.set_item("n_rejected", s.n_rejected)?;
    d.set_item("n_events", s.n_events)?;
    d.set_item("stiff", s.stiff)?;
    Ok(d)
}

/// The run summary: its float and count metrics by name.
pub fn summary_to_dict<'py>(py: Python<'py>, summary: &Summary) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, v) in summary.floats() {
        d.set_item(name, v)?;
    }
    for (name, v) in summary.counts() {
        d.set_item(name, v)?;
    }
    Ok(d)
}

/// Converts a finished run: the output times, events, statistics and summary at once, the
/// states and signals behind an [`Outputs`] handle.
pub fn simulation_to_dict(py: Python<'_>, sim: Simulation) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("t", PyArray1::from_slice(py, &sim.t))?;
    out.set_item("state_names", PyList::new(py, model::PUBLIC_NAMES)?)?;
    out.set_item("events", events_to_dict(py, &sim.events)?)?;

    let stats = stats_to_dict(py, &sim.stats)?;
    stats.set_item("frictionless_fallbacks", sim.frictionless_fallbacks)?;
    out.set_item("stats", stats)?;
    out.set_item("summary", summary_to_dict(py, &sim.summary)?)?;
    out.set_item("f_bar", sim.f_bar)?;

    match &sim.failure {
        None => out.set_item("failure", py.None())?,
        Some(e) => {
            let f = PyDict::new(py);
            f.set_item("kind", e.kind())?;
            f.set_item("t", e.time())?;
            f.set_item("message", e.to_string())?;
            out.set_item("failure", f)?;
        }
    }
    out.set_item("outputs", Outputs { sim })?;
    Ok(out)
}

/// The event log as columns (`kind`, `t`, and the fields of each kind, NaN/None elsewhere).
pub fn events_to_dict<'py>(py: Python<'py>, events: &[ModelEvent]) -> PyResult<Bound<'py, PyDict>> {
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
            ModelEvent::Setpoint { .. } => "setpoint",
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
