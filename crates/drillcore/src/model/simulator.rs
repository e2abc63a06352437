//! A steppable simulation: the hybrid system and its integrator kept between calls, so a caller
//! advances the run to a time, changes an input (the motor voltage, a setpoint, the state) and
//! goes on. An input change costs one fresh derivative; the step size and the error history are
//! kept. The whole-run [`simulate`](super::simulate()) is one [`Simulator::advance_to`] to
//! `t_end`, so both use one mechanism.
//!
//! The loop is closed by a [`Drive`]:
//! * [`Drive::Continuous`]: a law evaluated inside every right-hand side (the run options'
//!   [`Controller`], or a user's [`ContinuousLaw`]);
//! * [`Drive::Sampled`]: a [`SampledLaw`] called at t = 0, T, 2T, … with what the
//!   [`Sensors`] report, its voltage held until the next sample (zero-order hold);
//! * [`Drive::Manual`]: the voltage of [`Simulator::set_voltage`], held.
//!
//! The integration stops at every sample instant and every kink of a setpoint schedule (logged
//! as [`ModelEvent::Setpoint`]), so no step straddles a change of its right-hand side.

use std::sync::Arc;

use crate::config::budget::{self, Keys};
use crate::config::schema::{self, Range, VOLTAGE};
use crate::input::text::{g, time};
use crate::integrate::{Cancel, Integrator, Options, Stats, Termination};

use super::drive::{ContinuousLaw, ControlError, CustomLaw, SampledController, SampledLaw};
use super::formation::Formation;
use super::grid::OutputGrid;
use super::hybrid::{lateral_r, Drillstring};
use super::log::ModelEvent;
use super::outputs::Simulation;
use super::sensor::{is_whole_samples, Measurement, SensorBank, Sensors, SIGNALS};
use super::setpoint::{Interpolation, Schedule};
use super::state::{to_internal, to_public, State};
use super::summary::{sample, Envelope, RunSummary, Sample, Summary, SummaryAccumulator};
use super::{Controller, ModelError, ModelOptions, Params};

/// What sets the motor voltage V_c of a [`Simulator`].
pub enum Drive {
    /// The run options' law: `ModelOptions::controller`, continuous, or sampled on
    /// `ModelOptions::sensors` if `ModelOptions::controller_period > 0`.
    Options,
    /// A user's law inside every right-hand side.
    Continuous(Arc<dyn ContinuousLaw>),
    /// A sampled-data law with a zero-order hold, fed by `sensors` at its sample period.
    Sampled {
        /// The law.
        law: Box<dyn SampledLaw>,
        /// What it sees.
        sensors: Sensors,
    },
    /// A voltage held until the next [`Simulator::set_voltage`], V.
    Manual(f64),
}

impl Drive {
    /// The built-in law `law` run as a sampled-data controller with period `period` on the
    /// measurements of `sensors` (`controller.period > 0` in a configuration).
    pub fn sampled(law: Controller, period: f64, params: &Params, sensors: Sensors) -> Self {
        Drive::Sampled {
            law: Box::new(SampledController {
                law,
                period,
                derived: params.derived(),
            }),
            sensors,
        }
    }
}

impl std::fmt::Debug for Drive {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Drive::Options => f.write_str("Options"),
            Drive::Continuous(_) => f.write_str("Continuous(..)"),
            Drive::Sampled { law, .. } => write!(f, "Sampled(period = {})", law.period()),
            Drive::Manual(v) => write!(f, "Manual({v})"),
        }
    }
}

/// What a [`Simulator`] keeps besides the summary.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Recording {
    /// The outputs on the run's grid and the event log ([`Simulation`]).
    Full,
    /// The event log only.
    Events,
    /// Nothing but the summary and the event counts (O(1) memory: the batch engine).
    Summary,
}

/// The sampled law and its sensors at run time.
struct Sampler {
    law: Box<dyn SampledLaw>,
    bank: SensorBank,
    period: f64,
    /// Time of sample 0, s.
    t0: f64,
    /// Index of the next sample.
    k: u64,
    /// What the law saw at the last sample.
    last: Option<Measurement>,
}

impl Sampler {
    /// The law `law` on `sensors` sampled from `t0` on in a run of `opts`: its period and the
    /// sensors are checked against their budgets before the sensor history is sized.
    fn new(
        law: Box<dyn SampledLaw>,
        sensors: Sensors,
        t0: f64,
        opts: &ModelOptions,
    ) -> Result<Self, ModelError> {
        let period = law.period();
        check_sensors(&sensors, period)?;
        let keys = Keys {
            period: "controller.period",
            ..Keys::OPTIONS
        };
        let span = opts.t_end - t0;
        budget::check_period(period, span, opts.max_steps, &keys)?;
        budget::check_sensors(&sensors, period, opts.t_end)?;
        Ok(Self {
            law,
            bank: SensorBank::new(sensors, period)?,
            period,
            t0,
            k: 0,
            last: None,
        })
    }

    fn next_time(&self) -> f64 {
        self.t0 + self.k as f64 * self.period
    }
}

/// A drillstring run in progress (see the module documentation).
///
/// ```
/// use drillcore::model::{Drive, ModelOptions, Params, Recording, Simulator, Formation};
///
/// let p = Params::table1();
/// let opts = ModelOptions { t_end: 2.0, ..ModelOptions::default() };
/// let mut sim = Simulator::new(&p, &opts, &Formation::Homogeneous, Drive::Manual(500.0),
///                              Recording::Summary)?;
/// for k in 1..=200 {
///     // A hand-written proportional law on the table speed, at 100 Hz.
///     let m = sim.measurement();
///     sim.set_voltage(500.0 - 20.0 * (m.table_speed - p.omega_d))?;
///     sim.advance_to(k as f64 * 0.01)?;
/// }
/// assert!((sim.t() - 2.0).abs() < 1e-12);
/// # Ok::<(), drillcore::model::ModelError>(())
/// ```
pub struct Simulator {
    sys: Drillstring,
    run: Integrator<11>,
    sampler: Option<Sampler>,
    recording: Recording,
    /// The output grid, computed on the fly (a summary-only run stores no output times).
    times: OutputGrid,
    next_out: usize,
    sim: Simulation,
    acc: SummaryAccumulator,
    failure: Option<ModelError>,
    /// Log entries already handed out by [`Simulator::take_events`].
    taken: usize,
    /// Whether the outputs include the law's voltage and bit-speed estimate (an observer).
    observed: bool,
    /// The stop and the end of the output range of a segment left at a posted attempt.
    segment: Option<(f64, usize)>,
}

/// Relative distance within which a sample instant and a schedule kink count as one stop.
const SAME_INSTANT: f64 = 1e-12;

impl Simulator {
    /// A run of `params` and `opts` drilling `formation` from
    /// [`Model::initial_state`](super::Model::initial_state) at t = 0, closed by `drive`.
    /// Validates everything (an invalid configuration is an `Err`); a sampled drive takes its
    /// first sample at once.
    pub fn new(
        params: &Params,
        opts: &ModelOptions,
        formation: &Formation,
        drive: Drive,
        recording: Recording,
    ) -> Result<Self, ModelError> {
        let mut sys = Drillstring::with_formation(params, opts, formation)?;
        sys.keep_log = recording != Recording::Summary;
        let drive = match drive {
            Drive::Options if opts.controller_period > 0.0 => Drive::sampled(
                opts.controller,
                opts.controller_period,
                params,
                opts.sensors,
            ),
            other => other,
        };
        let sampler = match drive {
            Drive::Options => None,
            Drive::Continuous(law) => {
                sys.custom_law = Some(CustomLaw(law));
                None
            }
            Drive::Manual(v) => {
                sys.model.options.controller = manual(v)?;
                None
            }
            Drive::Sampled { law, sensors } => Some(Sampler::new(law, sensors, 0.0, opts)?),
        };
        let y0 = sys.model.initial_state();
        let run = Integrator::new(&sys, 0.0, y0, opts.integrator_options::<11>())?;
        let times = OutputGrid::new(opts.t_end, opts.output_dt);
        let n_full = if recording == Recording::Full {
            times.len()
        } else {
            0
        };
        let mut out = Self {
            sim: Simulation::with_capacity(n_full, sys.model.f_bar),
            acc: SummaryAccumulator::new(times.len(), Envelope::of(&sys.model)),
            sys,
            run,
            sampler,
            recording,
            times,
            next_out: 0,
            failure: None,
            taken: 0,
            observed: false,
            segment: None,
        };
        if out.sampler.is_some() {
            out.take_sample()?;
        }
        out.observed = recording == Recording::Full
            && out
                .sampler
                .as_ref()
                .is_some_and(|s| s.law.bit_speed_estimate().is_some());
        Ok(out)
    }

    /// Current time, s.
    pub fn t(&self) -> f64 {
        self.run.t()
    }

    /// End of the run (`ModelOptions::t_end`), s: the simulator advances up to it.
    pub fn t_end(&self) -> f64 {
        self.sys.model.options.t_end
    }

    /// The current state in public order ([`PUBLIC_NAMES`](super::PUBLIC_NAMES)).
    pub fn state(&self) -> [f64; 11] {
        to_public(self.run.y())
    }

    /// The system (model, wall mode, event counts).
    pub fn system(&self) -> &Drillstring {
        &self.sys
    }

    /// The integrator's counters since the start.
    pub fn stats(&self) -> Stats {
        self.run.stats()
    }

    /// Sets the flag that interrupts an advance at its next step (the failure is then
    /// `interrupted`, with its time).
    pub fn set_cancel(&mut self, cancel: Option<Cancel>) {
        self.run.set_cancel(cancel);
    }

    /// Why the run stopped early, if it did (every later advance returns this error).
    pub fn failure(&self) -> Option<&ModelError> {
        self.failure.as_ref()
    }

    /// The exact measurements at the current time.
    pub fn measurement(&self) -> Measurement {
        let (t, y) = (self.run.t(), self.run.y());
        let m = &self.sys.model;
        Measurement::exact(m, t, y, m.options.setpoints.at(&m.params, t))
    }

    /// What the sampled law saw at its last sample (`None` for other drives).
    pub fn sensed(&self) -> Option<&Measurement> {
        self.sampler.as_ref().and_then(|s| s.last.as_ref())
    }

    /// The summary sample (bit speed, WOB, contact, …) at the current time.
    pub fn sample(&self) -> Sample {
        let (t, y) = (self.run.t(), self.run.y());
        sample(&self.sys, t, y, self.sys.voltage(t, y))
    }

    /// The summary of the outputs so far.
    pub fn summary(&self) -> Summary {
        self.acc.finish(&self.sys.counts)
    }

    /// The events logged since the last call (none with [`Recording::Summary`]).
    pub fn take_events(&mut self) -> &[ModelEvent] {
        let from = self.taken;
        self.taken = self.sys.log.len();
        &self.sys.log[from..]
    }

    /// Holds the motor voltage `v` (V) from now on: the drive becomes [`Drive::Manual`] (a
    /// sampled or continuous law no longer acts). One fresh derivative.
    pub fn set_voltage(&mut self, v: f64) -> Result<(), ModelError> {
        self.sys.model.options.controller = manual(v)?;
        self.sys.custom_law = None;
        self.sampler = None;
        self.refresh()
    }

    /// Closes the loop with the sampled law `law` from now on: samples at t(), t() + T, … on
    /// the measurements of `sensors`. If a sampled law with the same period and sensors was in
    /// the loop and now is one of its sample instants, the sensors go on (their noise streams
    /// and delays continue, as in one long run) and `law` gets the reading of this instant;
    /// otherwise their history starts afresh and the first sample is taken at once.
    pub fn set_sampled(
        &mut self,
        law: Box<dyn SampledLaw>,
        sensors: Sensors,
    ) -> Result<(), ModelError> {
        let now = self.run.t();
        let eps = SAME_INSTANT * self.t_end().abs().max(1.0);
        let mut next = Sampler::new(law, sensors, now, &self.sys.model.options)?;
        self.sys.custom_law = None;
        let going_on = self.sampler.take().filter(|old| {
            old.period == next.period
                && old.bank.sensors() == &sensors
                && old.last.is_some_and(|m| (m.t - now).abs() <= eps)
        });
        match going_on {
            Some(old) => {
                let reading = old.last.expect("checked above");
                next.bank = old.bank;
                next.t0 = old.t0;
                next.k = old.k;
                self.sampler = Some(next);
                self.apply(reading)?;
            }
            None => {
                self.sampler = Some(next);
                self.take_sample()?;
            }
        }
        self.refresh()
    }

    /// Sets the desired rotary speed to `omega_d` (rad/s, in the range of `params.omega_d`,
    /// (0, 100]) from now on, replacing any schedule; Eq. 21's reference angle ∫ω_d dt stays
    /// continuous.
    pub fn set_omega_d(&mut self, omega_d: f64) -> Result<(), ModelError> {
        check_argument("omega_d", omega_d, setpoint_range("omega_d"), "rad/s")?;
        let t = self.run.t();
        let sp = &mut self.sys.model.options.setpoints;
        let angle = sp.at(&self.sys.model.params, t).angle;
        let constant = |x: f64| x > 0.0;
        sp.omega_d = Schedule::new(
            "omega_d",
            &[(t, omega_d)],
            Interpolation::Step,
            constant,
            "> 0",
        )?;
        sp.angle_offset = angle - omega_d * t;
        self.sys.note_setpoint(t);
        self.refresh()
    }

    /// Sets the applied WOB F_0 to `f_0` (N, in the range of the points of `setpoint.f_0`,
    /// ≥ 0) from now on, replacing any schedule (the hook load F̄ changes by as much;
    /// docs/model.md, "Setpoint schedules").
    pub fn set_f_0(&mut self, f_0: f64) -> Result<(), ModelError> {
        check_argument("f_0", f_0, setpoint_range("f_0"), "N")?;
        let t = self.run.t();
        let sp = &mut self.sys.model.options.setpoints;
        // F_0(0) stays the start value that F̄ balances; the step comes right after it if the
        // run has not started.
        let start = sp.initial(&self.sys.model.params).f_0;
        let points = [(0.0, start), (t.max(f64::MIN_POSITIVE), f_0)];
        sp.f_0 = Schedule::new("f_0", &points, Interpolation::Step, |x| x >= 0.0, ">= 0")?;
        self.sys.note_setpoint(t);
        self.refresh()
    }

    /// Replaces the state (public order, SI units) at the current time. Every component must be
    /// finite and the collar inside the borehole, 0 ≤ r < c (the range of `run.r0`); the wall
    /// mode becomes free flight and the step size is chosen anew. A rejected component is
    /// [`ModelError::InvalidArgument`] naming it.
    pub fn set_state(&mut self, state: [f64; 11]) -> Result<(), ModelError> {
        let names = super::PUBLIC_NAMES;
        if let Some(i) = state.iter().position(|v| !v.is_finite()) {
            return Err(ModelError::InvalidArgument {
                name: names[i],
                value: state[i],
                allowed: "any finite value".into(),
            });
        }
        let c = self.sys.model.derived.clearance;
        let (r, y) = (state[0], to_internal(&state));
        if !(0.0..c).contains(&r) || lateral_r(&y) >= c {
            return Err(ModelError::InvalidArgument {
                name: names[0],
                value: r,
                allowed: format!(
                    "in [0, {}) m: inside the borehole, below the clearance c",
                    g(c)
                ),
            });
        }
        self.sys.set_free(self.run.t());
        self.run.set_state(&self.sys, y)?;
        Ok(())
    }

    /// Advances the run to `t` (`t() < t <= t_end()`), stopping at the sample instants and the
    /// schedule kinks on the way. A failed integration is an `Err` with its time and cause; the
    /// outputs, events and summary up to it are kept, and every later call returns it again.
    pub fn advance_to(&mut self, t: f64) -> Result<(), ModelError> {
        self.advance_with(t, &mut |_, _| {})
    }

    /// [`Simulator::advance_to`] handing every summary sample on the output grid, with its
    /// index, to `on_sample` (the batch engine keeps decimated series this way).
    pub fn advance_with(
        &mut self,
        t: f64,
        on_sample: &mut dyn FnMut(usize, &Sample),
    ) -> Result<(), ModelError> {
        let reached = self.advance_or_post(t, on_sample)?;
        debug_assert!(reached, "only the ensemble engine evaluates stages outside");
        Ok(())
    }

    /// [`Simulator::advance_with`] that, once the stages are evaluated outside
    /// ([`Simulator::await_stages`]), returns `Ok(false)` when the next attempt is posted; the
    /// same call again (after the attempt is fulfilled) goes on. `Ok(true)`: `t` is reached.
    pub(crate) fn advance_or_post(
        &mut self,
        t: f64,
        on_sample: &mut dyn FnMut(usize, &Sample),
    ) -> Result<bool, ModelError> {
        if let Some(e) = &self.failure {
            return Err(e.clone());
        }
        let (now, t_end) = (self.run.t(), self.t_end());
        let eps = SAME_INSTANT * t_end.abs().max(1.0);
        if !(t.is_finite() && t > now && t <= t_end + eps) {
            return Err(ModelError::InvalidArgument {
                name: "t",
                value: t,
                allowed: format!(
                    "in ({}, {}] s: after the current time and at most t_end",
                    time(now),
                    time(t_end)
                ),
            });
        }
        let t = t.min(t_end);
        while self.run.t() < t {
            let now = self.run.t();
            let mut stop = t;
            let kink = self.sys.model.options.setpoints.next_kink(now + eps);
            if let Some(k) = kink {
                stop = stop.min(k);
            }
            if let Some(s) = &self.sampler {
                stop = stop.min(s.next_time());
            }
            match self.integrate_to(stop, on_sample) {
                Ok(true) => {}
                Ok(false) => return Ok(false),
                Err(e) => return Err(self.fail(e)),
            }
            let mut changed = false;
            if kink.is_some_and(|k| k <= stop + eps) {
                self.sys.note_setpoint(stop);
                changed = true;
            }
            if self
                .sampler
                .as_ref()
                .is_some_and(|s| s.next_time() <= stop + eps)
            {
                if let Err(e) = self.take_sample() {
                    return Err(self.fail(e));
                }
                changed = true;
            }
            if changed {
                if let Err(e) = self.refresh() {
                    return Err(self.fail(e));
                }
            }
        }
        Ok(true)
    }

    /// From now on the stages of the integrator's attempts are evaluated outside, by the
    /// ensemble engine (`crate::model::ensemble`), several cases side by side.
    pub(crate) fn await_stages(&mut self) {
        self.run.await_stages();
    }

    /// The posted attempt (time, step size, state, derivative), once stages are awaited.
    pub(crate) fn posted(&self) -> Option<(f64, f64, &State, &State)> {
        self.run.posted()
    }

    /// The integrator's options (tolerances).
    pub(crate) fn integrator_options(&self) -> &Options<11> {
        self.run.options()
    }

    /// The system and the integrator (the ensemble engine reads the posted attempt and the
    /// right-hand side's inputs, and fulfils the attempt).
    pub(crate) fn parts(&mut self) -> (&Drillstring, &mut Integrator<11>) {
        (&self.sys, &mut self.run)
    }

    /// Ends the run: the outputs (empty unless [`Recording::Full`]), events, statistics,
    /// summary and failure.
    pub fn finish(self) -> Simulation {
        let mut sim = self.sim;
        sim.summary = self.acc.finish(&self.sys.counts);
        sim.failure = self
            .failure
            .or_else(|| sim.summary.non_finite_failure(self.acc.t_last()));
        if sim.failure.is_none() {
            sim.stats = self.run.stats();
        }
        sim.events = self.sys.log;
        sim.frictionless_fallbacks = self.sys.frictionless_fallbacks;
        sim
    }

    /// Ends the run keeping only the summary ([`RunSummary`]).
    pub fn finish_summary(self) -> RunSummary {
        let summary = self.acc.finish(&self.sys.counts);
        let failure = self
            .failure
            .or_else(|| summary.non_finite_failure(self.acc.t_last()));
        RunSummary {
            stats: if failure.is_none() {
                self.run.stats()
            } else {
                Stats::default()
            },
            summary,
            f_bar: self.sys.model.f_bar,
            frictionless_fallbacks: self.sys.frictionless_fallbacks,
            counts: self.sys.counts,
            final_layer: self.sys.layer,
            t_reached: self.acc.t_last(),
            failure,
        }
    }

    /// One integration to `stop` with the outputs of the grid up to it; `Ok(false)` if it
    /// stopped at a posted attempt (the ensemble engine).
    fn integrate_to(
        &mut self,
        stop: f64,
        on_sample: &mut dyn FnMut(usize, &Sample),
    ) -> Result<bool, ModelError> {
        let first = self.next_out;
        // Going on after a posted attempt, the segment and its last output are the same.
        let end = match self.segment {
            Some((t, end)) if t == stop => end,
            _ => self.times.after(first, stop),
        };
        let full = self.recording == Recording::Full;
        // A sampled law's estimate is constant between the samples, which are stops.
        let estimate = self.observed.then(|| {
            let law = self.sampler.as_ref().map(|s| &s.law);
            law.and_then(|l| l.bit_speed_estimate()).unwrap_or(f64::NAN)
        });
        let (sim, acc) = (&mut self.sim, &mut self.acc);
        let mut index = first;
        let result = self.run.advance_or_post(
            &mut self.sys,
            stop,
            &self.times.slice(first, end),
            &mut |s: &Drillstring, t, y| {
                // The voltage the right-hand side uses at (t, y): what the plant saw.
                let x = sample(s, t, y, s.voltage(t, y));
                match estimate {
                    Some(e) => sim.record_estimated(s, y, &x, e),
                    None if full => sim.record(s, y, &x),
                    None => {}
                }
                acc.push(&x);
                on_sample(index, &x);
                index += 1;
            },
        );
        self.next_out = index;
        self.segment = matches!(result, Ok(None)).then_some((stop, end));
        match result? {
            None => Ok(false),
            Some(Termination::Completed) => Ok(true),
            // The drillstring's jumps never stop the integration.
            Some(Termination::Stopped { t, .. }) => Err(ModelError::InvalidState(format!(
                "the integration stopped at t = {t} s"
            ))),
        }
    }

    /// The sampled law's sample at the current time: what the sensors report, the law's
    /// voltage (refused unless finite), held from now on.
    fn take_sample(&mut self) -> Result<(), ModelError> {
        let exact = self.measurement();
        let Some(s) = self.sampler.as_mut() else {
            return Ok(());
        };
        let m = s.bank.read(&exact);
        s.k += 1;
        self.apply(m)
    }

    /// The sampled law's voltage for the reading `m`, held from now on.
    fn apply(&mut self, m: Measurement) -> Result<(), ModelError> {
        let Some(s) = self.sampler.as_mut() else {
            return Ok(());
        };
        let v = s.law.sample(&m)?;
        if !v.is_finite() {
            return Err(ControlError {
                t: m.t,
                message: format!("the controller returned V_c = {v}: a voltage must be finite"),
            }
            .into());
        }
        s.last = Some(m);
        self.sys.model.options.controller = Controller::Voltage(v);
        Ok(())
    }

    fn refresh(&mut self) -> Result<(), ModelError> {
        Ok(self.run.refresh(&self.sys)?)
    }

    fn fail(&mut self, e: ModelError) -> ModelError {
        self.failure = Some(e.clone());
        e
    }
}

/// A held motor voltage `v` (V), in [`VOLTAGE`].
fn manual(v: f64) -> Result<Controller, ModelError> {
    check_argument("voltage", v, VOLTAGE, "V")?;
    Ok(Controller::Voltage(v))
}

/// The range of the points of the schedule `setpoint.<name>` in the configuration schema.
fn setpoint_range(name: &str) -> Range {
    schema::field("setpoint", name)
        .and_then(|f| f.range())
        .expect("a schedule of the schema")
}

/// `value` of the argument `name` (in `unit`): finite and in `range`.
fn check_argument(
    name: &'static str,
    value: f64,
    range: Range,
    unit: &str,
) -> Result<(), ModelError> {
    if value.is_finite() && range.contains(value) {
        return Ok(());
    }
    Err(ModelError::InvalidArgument {
        name,
        value,
        allowed: range.text(unit),
    })
}

/// Field names of the sensor settings, `sensors.<signal>_<setting>`.
const SENSOR_FIELDS: [[&str; 4]; 6] = [
    [
        "sensors.table_angle_period",
        "sensors.table_angle_delay",
        "sensors.table_angle_noise",
        "sensors.table_angle_quantum",
    ],
    [
        "sensors.table_speed_period",
        "sensors.table_speed_delay",
        "sensors.table_speed_noise",
        "sensors.table_speed_quantum",
    ],
    [
        "sensors.current_period",
        "sensors.current_delay",
        "sensors.current_noise",
        "sensors.current_quantum",
    ],
    [
        "sensors.top_torque_period",
        "sensors.top_torque_delay",
        "sensors.top_torque_noise",
        "sensors.top_torque_quantum",
    ],
    [
        "sensors.bit_speed_period",
        "sensors.bit_speed_delay",
        "sensors.bit_speed_noise",
        "sensors.bit_speed_quantum",
    ],
    [
        "sensors.wob_period",
        "sensors.wob_delay",
        "sensors.wob_noise",
        "sensors.wob_quantum",
    ],
];

/// Checks a sampled drive: a finite period > 0; per sensor settings ≥ 0 and finite, the period
/// and delay whole multiples of the controller period.
fn check_sensors(sensors: &Sensors, period: f64) -> Result<(), ModelError> {
    if !(period.is_finite() && period > 0.0) {
        return Err(ModelError::InvalidOption {
            field: "controller.period",
            value: period,
            allowed: "> 0 and finite for a sampled law",
        });
    }
    debug_assert_eq!(SIGNALS.len(), SENSOR_FIELDS.len());
    for (s, names) in sensors.signals.iter().zip(SENSOR_FIELDS) {
        let values = [s.period, s.delay, s.noise, s.quantum];
        for (k, (v, field)) in values.into_iter().zip(names).enumerate() {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ModelError::InvalidOption {
                    field,
                    value: v,
                    allowed: ">= 0 and finite",
                });
            }
            if k < 2 && !is_whole_samples(v, period) {
                return Err(ModelError::InvalidOption {
                    field,
                    value: v,
                    allowed: "a whole multiple of controller.period",
                });
            }
        }
    }
    Ok(())
}
