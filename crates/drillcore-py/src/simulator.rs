//! `Simulator`: the core's steppable simulation ([`drillcore::model::Simulator`]) on numpy
//! arrays, and a Python callable run as the core's sampled law. Between samples the core
//! integrates with the GIL released; the callable is called with the GIL held.

use std::sync::{Arc, Mutex, MutexGuard, TryLockError};

use drillcore::config::text::{repr, time};
use drillcore::model::formation::resolve;
use drillcore::model::{
    self, ControlError, Drive, Measurement, ModelError, Recording, SampledLaw, Sensors,
};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{config_err, model_err, run_config};
use crate::observer::observer_config;
use crate::{batch, interrupt, outputs};

/// What a controller sees at a sample (`drillstring.Measurement`): SI units; `bit_speed` and
/// `wob` are downhole signals (`Measurement.DOWNHOLE`).
#[pyclass(frozen, module = "drillstring._drillcore", name = "Measurement")]
#[derive(Clone)]
pub struct PyMeasurement {
    /// Simulated time, s.
    #[pyo3(get)]
    t: f64,
    /// Rotary table angle φ_rt, rad.
    #[pyo3(get)]
    table_angle: f64,
    /// Rotary table speed φ̇_rt, rad/s.
    #[pyo3(get)]
    table_speed: f64,
    /// Motor current I, A.
    #[pyo3(get)]
    current: f64,
    /// Top torque k_T (φ_rt − φ), N m.
    #[pyo3(get)]
    top_torque: f64,
    /// Bit speed φ̇, rad/s (downhole).
    #[pyo3(get)]
    bit_speed: f64,
    /// Weight on bit, N (downhole).
    #[pyo3(get)]
    wob: f64,
    /// Desired rotary speed ω_d(t), rad/s.
    #[pyo3(get)]
    omega_d: f64,
    /// Reference angle ∫ω_d dt of Eq. 21, rad.
    #[pyo3(get)]
    angle: f64,
}

impl From<&Measurement> for PyMeasurement {
    fn from(m: &Measurement) -> Self {
        Self {
            t: m.t,
            table_angle: m.table_angle,
            table_speed: m.table_speed,
            current: m.current,
            top_torque: m.top_torque,
            bit_speed: m.bit_speed,
            wob: m.wob,
            omega_d: m.setpoint.omega_d,
            angle: m.setpoint.angle,
        }
    }
}

#[pymethods]
impl PyMeasurement {
    /// The downhole signals (slow telemetry on a real rig).
    #[classattr]
    const DOWNHOLE: (&'static str, &'static str) = ("bit_speed", "wob");

    /// The fields as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, v) in self.fields() {
            d.set_item(name, v)?;
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let fields: Vec<String> = self
            .fields()
            .iter()
            .map(|(name, v)| format!("{name}={}", repr(*v)))
            .collect();
        format!("Measurement({})", fields.join(", "))
    }
}

impl PyMeasurement {
    /// The fields by name, in declaration order.
    fn fields(&self) -> [(&'static str, f64); 9] {
        [
            ("t", self.t),
            ("table_angle", self.table_angle),
            ("table_speed", self.table_speed),
            ("current", self.current),
            ("top_torque", self.top_torque),
            ("bit_speed", self.bit_speed),
            ("wob", self.wob),
            ("omega_d", self.omega_d),
            ("angle", self.angle),
        ]
    }
}

/// A Python callable `controller(m: Measurement) -> float` as the core's sampled law. A raised
/// exception (or a return that is not a number) is kept, to be raised again by `run` with the
/// simulated time, and ends the run as a [`ControlError`].
struct PyLaw {
    controller: Py<PyAny>,
    period: f64,
    error: Arc<Mutex<Option<PyErr>>>,
}

impl SampledLaw for PyLaw {
    fn period(&self) -> f64 {
        self.period
    }

    fn sample(&mut self, m: &Measurement) -> Result<f64, ControlError> {
        Python::attach(|py| {
            let fail = |err: PyErr, message: String| {
                *lock(&self.error) = Some(err);
                Err(ControlError { t: m.t, message })
            };
            if let Err(e) = py.check_signals() {
                return fail(e, "interrupted".into());
            }
            let arg = match Bound::new(py, PyMeasurement::from(m)) {
                Ok(a) => a,
                Err(e) => return fail(e, "could not build the measurement".into()),
            };
            let out = match self.controller.bind(py).call1((arg,)) {
                Ok(out) => out,
                Err(e) => {
                    let message = format!("the controller raised {e}");
                    return fail(e, message);
                }
            };
            match out.extract::<f64>() {
                Ok(v) if !out.is_instance_of::<pyo3::types::PyBool>() => Ok(v),
                _ => {
                    let ty = out.get_type().name().map(|n| n.to_string());
                    let message = format!(
                        "the controller must return the motor voltage V_c as a number (V), \
                         but returned {} {} at t = {} s",
                        ty.unwrap_or_default(),
                        out.repr().map(|r| r.to_string()).unwrap_or_default(),
                        time(m.t)
                    );
                    fail(PyTypeError::new_err(message.clone()), message)
                }
            }
        })
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// A drillstring run in progress (`drillstring.Simulator` wraps it; see `_drillcore.pyi`).
#[pyclass(module = "drillstring._drillcore", name = "Simulator")]
pub struct PySimulator {
    inner: Mutex<Option<model::Simulator>>,
    sensors: Sensors,
    error: Arc<Mutex<Option<PyErr>>>,
    /// The Python controller in the loop and its period (None: another drive).
    installed: Mutex<Option<(Py<PyAny>, f64)>>,
}

impl PySimulator {
    /// The simulator, or a `RuntimeError` if it is in use: advancing, or running a controller
    /// that calls back into it (waiting would deadlock on the GIL).
    fn guard(&self) -> PyResult<MutexGuard<'_, Option<model::Simulator>>> {
        match self.inner.try_lock() {
            Ok(g) => Ok(g),
            Err(TryLockError::Poisoned(p)) => Ok(p.into_inner()),
            Err(TryLockError::WouldBlock) => Err(PyRuntimeError::new_err(
                "the simulator is busy: it is advancing (called from its own controller or \
                 from another thread); a controller sees its Measurement argument only",
            )),
        }
    }

    fn with<T>(&self, f: impl FnOnce(&mut model::Simulator) -> T) -> PyResult<T> {
        self.guard()?.as_mut().map(f).ok_or_else(finished)
    }
}

/// The error of a call after `finish`.
fn finished() -> PyErr {
    PyRuntimeError::new_err("the simulator has finished: finish() was called")
}

/// Maps a stepping error: a bad argument (time, setpoint, voltage, state component; the error
/// names it) or state is a `ValueError`, a configuration error a
/// `ConfigError`, a failed controller the exception it raised (with the simulated time added as
/// a note) or a `ValueError`, an integration failure a `RuntimeError` with its time.
fn step_err(py: Python<'_>, e: &ModelError, stored: Option<PyErr>) -> PyErr {
    match (e, stored) {
        (ModelError::Control(c), Some(err)) => {
            let note = format!("raised by the controller at simulated t = {} s", time(c.t));
            let _ = err.value(py).call_method1("add_note", (note,));
            err
        }
        (ModelError::Control(_), None)
        | (ModelError::InvalidState(_), _)
        | (ModelError::InvalidArgument { .. }, _) => PyValueError::new_err(e.to_string()),
        _ => model_err(py, e),
    }
}

fn recording_of(name: &str) -> PyResult<Recording> {
    Ok(match name {
        "full" => Recording::Full,
        "events" => Recording::Events,
        "summary" => Recording::Summary,
        _ => {
            return Err(PyValueError::new_err(format!(
                "recording = {name:?}: allowed 'full', 'events' or 'summary'"
            )))
        }
    })
}

#[pymethods]
impl PySimulator {
    #[new]
    #[pyo3(signature = (config, recording = "events", observer = None))]
    fn new(
        py: Python<'_>,
        config: &Bound<'_, PyDict>,
        recording: &str,
        observer: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let recording = recording_of(recording)?;
        let cfg = run_config(config)?;
        let formation = resolve(&batch::config_formation(config)?, &cfg.params);
        let opts = cfg.model_options();
        let observer = observer.filter(|o| !o.is_empty());
        let (opts, drive) = match (cfg.observer_gains(), observer) {
            (None, None) => (opts, Drive::Options),
            (Some(k), Some(obs)) => {
                let obs = observer_config(obs, k)?;
                model::sampled_observer_drive(&cfg.params, &opts, &formation, &obs)
                    .map_err(|e| model_err(py, &e))?
            }
            (Some(_), None) => {
                let e = drillcore::config::ConfigError::value(
                    "controller.kind",
                    "controller.kind = 'lqr_observer' needs the observer matrices: \
                     Simulator(config, recording, observer) with observer = \
                     Config.observer_arrays()"
                        .into(),
                    "lqr_observer with observer matrices",
                );
                return Err(config_err(py, &e));
            }
            (None, Some(_)) => {
                return Err(PyValueError::new_err(format!(
                    "observer matrices were given but controller.kind = '{}' does not use them",
                    cfg.controller.kind.name()
                )))
            }
        };
        let sim = model::Simulator::new(&cfg.params, &opts, &formation, drive, recording)
            .map_err(|e| model_err(py, &e))?;
        Ok(Self {
            inner: Mutex::new(Some(sim)),
            sensors: cfg.sensors,
            error: Arc::new(Mutex::new(None)),
            installed: Mutex::new(None),
        })
    }

    /// Current time, s.
    #[getter]
    fn t(&self) -> PyResult<f64> {
        self.with(|s| s.t())
    }

    /// End of the run, s.
    #[getter]
    fn t_end(&self) -> PyResult<f64> {
        self.with(|s| s.t_end())
    }

    /// The state (public order), shape (11,).
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let y = self.with(|s| s.state())?;
        Ok(PyArray1::from_slice(py, &y))
    }

    fn set_state(&self, py: Python<'_>, state: PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        let row = state.as_slice()?;
        let y: [f64; 11] = row.try_into().map_err(|_| {
            PyValueError::new_err(format!("state: expected (11,) but found ({},)", row.len()))
        })?;
        self.with(|s| s.set_state(y))?
            .map_err(|e| step_err(py, &e, None))
    }

    fn set_voltage(&self, py: Python<'_>, v: f64) -> PyResult<()> {
        // The busy check comes first: a controller calling this while its run advances must
        // get the busy error, not wait on a lock its own run holds.
        self.with(|s| s.set_voltage(v))?
            .map_err(|e| step_err(py, &e, None))?;
        *lock(&self.installed) = None;
        Ok(())
    }

    fn set_omega_d(&self, py: Python<'_>, omega_d: f64) -> PyResult<()> {
        self.with(|s| s.set_omega_d(omega_d))?
            .map_err(|e| model_err(py, &e))
    }

    fn set_f_0(&self, py: Python<'_>, f_0: f64) -> PyResult<()> {
        self.with(|s| s.set_f_0(f_0))?
            .map_err(|e| model_err(py, &e))
    }

    /// The exact measurements now.
    fn measurement(&self) -> PyResult<PyMeasurement> {
        self.with(|s| PyMeasurement::from(&s.measurement()))
    }

    /// What the sampled controller saw at its last sample, or None.
    fn sensed(&self) -> PyResult<Option<PyMeasurement>> {
        self.with(|s| s.sensed().map(PyMeasurement::from))
    }

    /// The events since the last call, as columns.
    fn take_events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let mut guard = self.guard()?;
        let sim = guard.as_mut().ok_or_else(finished)?;
        outputs::events_to_dict(py, sim.take_events())
    }

    /// The summary of the outputs so far.
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        outputs::summary_to_dict(py, &self.with(|s| s.summary())?)
    }

    /// Integrator counters since the start.
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        outputs::stats_to_dict(py, &self.with(|s| s.stats())?)
    }

    /// Advances to `t` with the GIL released (Ctrl-C interrupts it).
    fn advance_to(&self, py: Python<'_>, t: f64) -> PyResult<()> {
        let mut guard = self.guard()?;
        let sim = guard.as_mut().ok_or_else(finished)?;
        if lock(&self.installed).is_some() {
            // A Python controller in the loop: integrate on this thread (the callable needs it).
            let result = py.detach(|| sim.advance_to(t));
            return result.map_err(|e| step_err(py, &e, lock(&self.error).take()));
        }
        let result = interrupt::detached(py, |cancel| {
            sim.set_cancel(cancel);
            let r = sim.advance_to(t);
            sim.set_cancel(None);
            r
        })?;
        result.map_err(|e| step_err(py, &e, None))
    }

    /// Closes the loop with `controller(m) -> V_c`, called at t, t + period, … with what the
    /// configuration's sensors report, and advances to `until` (default `t_end`).
    #[pyo3(signature = (controller, period, until = None))]
    fn run(
        &self,
        py: Python<'_>,
        controller: Py<PyAny>,
        period: f64,
        until: Option<f64>,
    ) -> PyResult<()> {
        if !controller.bind(py).is_callable() {
            return Err(PyTypeError::new_err(
                "controller must be callable: controller(m: Measurement) -> float",
            ));
        }
        if !(period.is_finite() && period > 0.0) {
            return Err(PyValueError::new_err(format!(
                "period = {}: the sample period must be > 0 and finite (s)",
                repr(period)
            )));
        }
        let mut guard = self.guard()?;
        let sim = guard.as_mut().ok_or_else(finished)?;
        *lock(&self.error) = None;
        let until = until.unwrap_or_else(|| sim.t_end());
        // The controller already in the loop, called again: the run goes on as one long run
        // (it took the sample of this instant at the end of the last call). No lock is held
        // while the controller runs (its first sample is taken by `set_sampled`): a
        // controller that calls back into the simulator gets the busy error, never a wait.
        let same = lock(&self.installed)
            .as_ref()
            .is_some_and(|(c, p)| c.is(&controller) && *p == period);
        let start = if same {
            Ok(())
        } else {
            let installed = (controller.clone_ref(py), period);
            let law = PyLaw {
                controller,
                period,
                error: Arc::clone(&self.error),
            };
            let started = sim.set_sampled(Box::new(law), self.sensors);
            *lock(&self.installed) = Some(installed);
            started
        };
        let result = start.and_then(|()| {
            if until > sim.t() {
                py.detach(|| sim.advance_to(until))
            } else {
                Ok(())
            }
        });
        result.map_err(|e| step_err(py, &e, lock(&self.error).take()))
    }

    /// Ends the run: the dict of `_drillcore.simulate`.
    fn finish<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let sim = self.guard()?.take().ok_or_else(finished)?;
        outputs::simulation_to_dict(py, sim.finish())
    }
}
