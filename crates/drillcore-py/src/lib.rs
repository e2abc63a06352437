//! PyO3 bindings of `drillcore`: conversions, error mapping and GIL release only.
//!
//! Python hands over a flat configuration dict of schema keys (`Config.to_core_dict()`:
//! `params.f_0`, `controller.kind`, …), never callbacks; the core checks it
//! (`drillcore::config`) and the integration runs with the GIL released. Bad configurations
//! raise `drillstring.errors.ConfigError` (a `ValueError`) or `ConfigTypeError` (also a
//! `TypeError`) naming the key; an integration failure is returned as data (`failure`) with
//! its time and cause, together with the outputs computed up to it.

mod batch;
mod convert;
mod interrupt;
mod observer;
mod outputs;
mod simulator;

use drillcore::config::{self, schema, RunConfig};
use drillcore::model::formation::resolve;
use drillcore::model::{self, Model};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use convert::{config_err, model_err, run_config, table, table_to_py};

/// Runs one simulation; returns a dict of numpy arrays and plain values (see `_drillcore.pyi`).
/// For `controller.kind = "lqr_observer"`, `observer` holds the observer's matrices (those of
/// `Config.observer_arrays()`, or any others); without it the core designs the observer
/// (`RunConfig::simulate`). Other kinds reject `observer` (an empty dict counts as none).
#[pyfunction]
#[pyo3(signature = (config, observer=None))]
fn simulate<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyDict>,
    observer: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = run_config(config)?;
    let formation = resolve(&batch::config_formation(config)?, &cfg.params);
    let observer = observer.filter(|o| !o.is_empty());
    let sim = match (cfg.observer_gains(), observer) {
        (_, None) => interrupt::detached(py, |cancel| cfg.simulate(&formation, cancel))?,
        (Some(k), Some(obs)) => {
            let obs = observer::observer_config(obs, k)?;
            let (params, mut opts) = (cfg.params, cfg.model_options());
            interrupt::detached(py, |cancel| {
                opts.cancel = cancel;
                model::simulate_observed_formation(&params, &opts, &formation, &obs)
            })?
        }
        (None, Some(_)) => {
            let message = format!(
                "observer matrices were given but controller.kind = '{}' does not use \
                 them; set controller.kind = 'lqr_observer' or pass observer=None",
                cfg.controller.kind.name()
            );
            let e =
                drillcore::config::ConfigError::value("controller.kind", message, "lqr_observer");
            return Err(config_err(py, &e));
        }
    }
    .map_err(|e| model_err(py, &e))?;
    outputs::simulation_to_dict(py, sim)
}

/// A validated model of a flat configuration.
fn model_of(config: &Bound<'_, PyDict>) -> PyResult<Model> {
    let cfg = run_config(config)?;
    if cfg.observer_gains().is_some() {
        let message = "controller.kind = 'lqr_observer' runs only in simulate(config, observer)";
        let allowed = "open_loop, lqr, pi, torque_feedback";
        let e = drillcore::config::ConfigError::value("controller.kind", message.into(), allowed);
        return Err(config_err(config.py(), &e));
    }
    Model::new(cfg.params, cfg.model_options()).map_err(|e| model_err(config.py(), &e))
}

fn state_of(row: &[f64]) -> PyResult<[f64; 11]> {
    row.try_into().map_err(|_| {
        PyValueError::new_err(format!("state: expected (11,) but found ({},)", row.len()))
    })
}

/// The model's derivative at one `(t, state)` (public order, free flight).
#[pyfunction]
fn derivative<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyDict>,
    t: f64,
    state: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let model = model_of(config)?;
    let s = state_of(state.as_slice()?)?;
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
    let model = model_of(config)?;
    let (t, states) = (t.as_array(), states.as_array());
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
    let model = model_of(config)?;
    let y = model::to_public(&model.initial_state());
    Ok((PyArray1::from_slice(py, &y), model.f_bar))
}

/// Appendix A quantities and the critical frequencies of Section 4, SI units, by the names
/// of `drillcore::model::Derived` (`k_t`, `r_collar`, `omega_axial_contact`).
#[pyfunction]
fn derived<'py>(py: Python<'py>, config: &Bound<'py, PyDict>) -> PyResult<Bound<'py, PyDict>> {
    let cfg = run_config(config)?;
    let (p, d) = (cfg.params, cfg.derived());
    let out = PyDict::new(py);
    for (name, v) in d
        .named()
        .into_iter()
        .chain(d.critical_frequencies(&p).named())
    {
        out.set_item(name, v)?;
    }
    Ok(out)
}

/// The schema: one dict per key (`section`, `name`, `symbol`, `unit`, `doc`, `kind`,
/// `default`, `allowed`, `range` `(lo, hi, lo_inclusive, hi_inclusive)` for reals and for the
/// values of schedules, `max_points` for schedules (`points`: lists of `[t, value]`), `choices`
/// for choices, `bounds` for integers, `hint`, `used_by`).
#[pyfunction]
fn config_schema(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let rows = PyList::empty(py);
    for f in schema::FIELDS {
        let d = PyDict::new(py);
        d.set_item("section", f.section)?;
        d.set_item("name", f.name)?;
        d.set_item("symbol", f.symbol)?;
        d.set_item("unit", f.unit)?;
        d.set_item("doc", f.doc)?;
        d.set_item("hint", f.hint.name())?;
        d.set_item("allowed", f.allowed())?;
        d.set_item("used_by", f.used_by.map(|u| u.text))?;
        d.set_item("default", convert::to_py(py, &f.default_value())?)?;
        let kind = match f.kind {
            schema::Kind::Real { range, .. } => {
                d.set_item(
                    "range",
                    (range.lo, range.hi, range.lo_inclusive, range.hi_inclusive),
                )?;
                "real"
            }
            schema::Kind::Count { lo, hi, .. } => {
                d.set_item("bounds", (lo, hi))?;
                "integer"
            }
            schema::Kind::Flag { .. } => "bool",
            schema::Kind::Choice { names, .. } => {
                d.set_item("choices", names.to_vec())?;
                "choice"
            }
            schema::Kind::Gains { .. } => "gains",
            schema::Kind::Points { range, .. } => {
                d.set_item(
                    "range",
                    (range.lo, range.hi, range.lo_inclusive, range.hi_inclusive),
                )?;
                d.set_item("max_points", drillcore::model::setpoint::MAX_POINTS)?;
                "points"
            }
        };
        d.set_item("kind", kind)?;
        rows.append(d)?;
    }
    Ok(rows)
}

/// Checks one section's entries (`{"f_0": 1e5}` for `"params"`) and returns the section's
/// values as the configuration uses them (defaults filled in, unused gains left out). Errors
/// name the key relative to the section (`f_0`).
#[pyfunction]
fn check_section<'py>(
    py: Python<'py>,
    section: &str,
    entries: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyDict>> {
    let entries = table(entries, 1)?;
    let mut cfg = RunConfig::default();
    config::check_keys(section, &entries)
        .and_then(|()| cfg.assign_entries(section, &entries))
        .map_err(|e| config_err(py, &e))?;
    table_to_py(py, &cfg.section_table(section))
}

/// Checks a whole configuration laid out as the TOML file (`{"params": {...}, ...}`) and
/// returns every section's values as the configuration uses them.
#[pyfunction]
fn check_table<'py>(py: Python<'py>, data: &Bound<'py, PyDict>) -> PyResult<Bound<'py, PyDict>> {
    let cfg = RunConfig::from_table(&table(data, 0)?).map_err(|e| config_err(py, &e))?;
    let out = PyDict::new(py);
    for section in schema::SECTIONS {
        out.set_item(section, table_to_py(py, &cfg.section_table(section))?)?;
    }
    Ok(out)
}

/// The gains K_1..K_5 for which Eq. 21 is the configured controller's law.
#[pyfunction]
fn equivalent_gains(config: &Bound<'_, PyDict>) -> PyResult<[f64; 5]> {
    Ok(run_config(config)?.equivalent_gains())
}

/// Checks a whole flat configuration (the relations between sections).
#[pyfunction]
fn check_config(config: &Bound<'_, PyDict>) -> PyResult<()> {
    run_config(config).map(|_| ())
}

/// The names of the summary metrics of a run (floats, then counts), as `simulate` returns
/// them, and the unit of each.
#[pyfunction]
fn summary_names() -> (
    Vec<&'static str>,
    Vec<&'static str>,
    Vec<(&'static str, &'static str)>,
) {
    let s = model::Summary::default();
    (
        s.floats().map(|(n, _)| n).to_vec(),
        s.counts().map(|(n, _)| n).to_vec(),
        model::Summary::UNITS.to_vec(),
    )
}

/// The columns of a batch result (floats, counts) and the signals a batch series can keep.
#[pyfunction]
fn batch_names() -> (Vec<&'static str>, Vec<&'static str>, Vec<&'static str>) {
    let r = model::RunSummary::default();
    (
        r.float_columns().map(|(n, _)| n).to_vec(),
        r.count_columns().map(|(n, _)| n).to_vec(),
        drillcore::batch::Signal::ALL.map(|s| s.name()).to_vec(),
    )
}

/// The `drillstring._drillcore` extension module.
#[pymodule]
fn _drillcore(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("STICK_SPEED", model::STICK_SPEED)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(derivative, m)?)?;
    m.add_function(wrap_pyfunction!(derivatives, m)?)?;
    m.add_function(wrap_pyfunction!(initial_state, m)?)?;
    m.add_function(wrap_pyfunction!(derived, m)?)?;
    m.add_function(wrap_pyfunction!(config_schema, m)?)?;
    m.add_function(wrap_pyfunction!(check_section, m)?)?;
    m.add_function(wrap_pyfunction!(check_config, m)?)?;
    m.add_function(wrap_pyfunction!(check_table, m)?)?;
    m.add_function(wrap_pyfunction!(equivalent_gains, m)?)?;
    m.add_function(wrap_pyfunction!(summary_names, m)?)?;
    m.add_function(wrap_pyfunction!(batch_names, m)?)?;
    m.add_function(wrap_pyfunction!(batch::simulate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(observer::observer_design, m)?)?;
    m.add_class::<outputs::Outputs>()?;
    m.add_class::<simulator::PySimulator>()?;
    m.add_class::<simulator::PyMeasurement>()?;
    Ok(())
}
