//! The fully coupled axial–lateral–torsional drillstring model of the paper
//! ("Fully coupled vibrations of actively controlled drillstrings"), Eqs. 1–21, Appendix A,
//! Table 1, on the crate's integrator.
//!
//! One concept per module:
//! * [`params`]: Table 1 ([`Params`]), validation, Appendix A ([`Derived`]), critical
//!   frequencies;
//! * [`state`]: the public (polar) and internal (Cartesian) state orders and conversions;
//! * [`bit`]: formation surface, WOB and TOB (Eqs. 7–14);
//! * [`formation`]: homogeneous and layered formations (interfaces along depth);
//! * [`drive`]: motor voltage laws ([`Controller`], Eq. 21) and the interfaces of a user's law
//!   ([`ContinuousLaw`], [`SampledLaw`]);
//! * [`setpoint`]: setpoint schedules ω_d(t), F_0(t); [`sensor`]: measurements and sensors;
//! * [`observer`]: Eq. 21 on the estimate of a surface-measurement observer, in the loop;
//! * [`contact`]: the collar/wall contact modes and the matrices shared by rhs and wall;
//! * [`rhs`]: the equations of motion (Eqs. 1–6) as a pure function [`accelerations`];
//! * [`wall`]: the impact map (Eqs. 15–17) and sustained-contact mode selection;
//! * [`hybrid`]: the hybrid system (modes, event functions, jump maps);
//! * [`log`]: the event log; [`grid`]: the output grid, computed on the fly; [`outputs`]:
//!   stored outputs and derived signals;
//!   [`summary`]: the run summary;
//! * [`simulator`]: the steppable [`Simulator`] (advance, inputs, state, events, summary);
//! * [`simulate`](mod@simulate): whole runs, summary-only runs, the public-order derivative.
//!
//! Every modelling decision and reading of the paper is recorded in `docs/model.md`.

pub mod bit;
pub mod contact;
pub mod drive;
pub mod ensemble;
pub mod formation;
pub mod grid;
pub mod hybrid;
pub mod log;
pub mod observer;
pub mod outputs;
pub mod params;
pub mod rhs;
pub mod sensor;
pub mod setpoint;
pub mod simulate;
pub mod simulator;
pub mod state;
pub mod summary;
pub mod wall;

use thiserror::Error;

use crate::config::budget::{self, Keys};
use crate::input::text::repr;
use crate::input::ConfigError;
use crate::integrate::{Cancel, Options, SolveError};

pub use bit::TobModel;
pub use contact::WallContact;
pub use drive::{
    ContinuousLaw, ControlError, Controller, CustomLaw, SampledController, SampledLaw, TABLE1_GAINS,
};
pub use formation::{Formation, Interface, Layer};
pub use hybrid::Drillstring;
pub use log::{ContactMode, EventCounts, ModelEvent};
pub use observer::{
    sampled_observer_drive, simulate_observed, simulate_observed_formation,
    simulate_observed_summary, ObservedDrillstring, ObserverController, ObserverError,
    ObserverStart, SampledObserver,
};
pub use outputs::{output_times, Signals, Simulation};
pub use params::{CriticalFrequencies, Derived, DragLength, Params};
pub use rhs::{
    accelerations, accelerations_into, collar_kinetic_energy, free_flight_into, total_energy,
    Coefficients, Forces, Rates, Switches,
};
pub use sensor::{Measurement, Sensor, SensorBank, Sensors};
pub use setpoint::{Interpolation, Schedule, Setpoint, Setpoints};
pub use simulate::{
    derivative, derivative_with, simulate, simulate_formation, simulate_summary,
    simulate_summary_with,
};
pub use simulator::{Drive, Recording, Simulator};
pub use state::{to_internal, to_public, State, PUBLIC_NAMES};
pub use summary::{Envelope, RunSummary, Sample, Summary, SummaryAccumulator, STICK_SPEED};

/// Errors of the drillstring model.
#[derive(Clone, Debug, Error, PartialEq)]
#[non_exhaustive]
pub enum ModelError {
    /// A [`Params`] field is outside its allowed range, or the parameters are inconsistent
    /// (the checks of the configuration schema, `crate::config::check_params`).
    #[error(transparent)]
    InvalidConfig(#[from] ConfigError),
    /// A [`ModelOptions`] field is outside its allowed range.
    #[error("invalid option `{field}` = {}: must be {allowed}", repr(*.value))]
    InvalidOption {
        /// Field name, as spelled in [`ModelOptions`].
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// A field of a formation layer ([`Layer`]) is outside its allowed range.
    #[error("invalid formation layer {layer} `{field}` = {}: must be {allowed}", repr(*.value))]
    InvalidLayer {
        /// Layer index (0 = top).
        layer: usize,
        /// Field name, as spelled in [`Layer`].
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// The allowed range, in words.
        allowed: String,
    },
    /// An observer matrix or gain of [`ObserverController`] is rejected.
    #[error(transparent)]
    InvalidObserver(#[from] ObserverError),
    /// A sampled controller failed (e.g. a Python callback raised or returned a non-number).
    #[error(transparent)]
    Control(#[from] ControlError),
    /// A state the integration cannot go on from.
    #[error("invalid state: {0}")]
    InvalidState(String),
    /// An argument of a [`Simulator`] method (`t` of [`Simulator::advance_to`], `omega_d`,
    /// `f_0`, `voltage`, a component of [`Simulator::set_state`]) is outside its allowed range;
    /// the run is unchanged.
    #[error("{}", argument_text(name, *.value, allowed))]
    InvalidArgument {
        /// The argument's name (a state component by its name in [`PUBLIC_NAMES`]).
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// The allowed range, in words, with its unit.
        allowed: String,
    },
    /// The integration failed; [`SolveError::time`] gives the time of the failure.
    #[error("integration failed: {0}")]
    Solve(#[from] SolveError),
}

/// `r = NaN is not finite: allowed …` or `omega_d = 1e+06 is out of range: allowed …`.
fn argument_text(name: &str, value: f64, allowed: &str) -> String {
    if value.is_finite() {
        format!(
            "{name} = {} is out of range: allowed {allowed}",
            repr(value)
        )
    } else {
        format!("{name} = {value} is not finite: allowed {allowed}")
    }
}

impl ModelError {
    /// Time of an integration failure, if this is one.
    pub fn time(&self) -> Option<f64> {
        match self {
            ModelError::Solve(e) => e.time(),
            ModelError::Control(e) => Some(e.t),
            _ => None,
        }
    }

    /// This error as a configuration error naming the key as the configuration spells it
    /// (`params.k_c`, `formation.k_c[1]`, `observer.A`); `None` for an integration failure.
    pub fn config_error(&self) -> Option<ConfigError> {
        Some(match self {
            ModelError::InvalidConfig(c) => c.clone(),
            ModelError::InvalidOption {
                field,
                value,
                allowed,
            } => ConfigError::out_of_range(field, *value, allowed.to_string(), None),
            ModelError::InvalidLayer {
                layer,
                field,
                value,
                allowed,
            } => {
                let key = format!("formation.{field}[{layer}]");
                let mut c = ConfigError::out_of_range(&key, *value, allowed.clone(), None);
                c.message = c.message.replacen(
                    " is out of range",
                    &format!(" is out of range (formation layer {layer})"),
                    1,
                );
                c
            }
            ModelError::InvalidObserver(o @ ObserverError::Design { .. }) => {
                ConfigError::value("controller.kind", o.to_string(), "a designable observer")
            }
            ModelError::InvalidObserver(o) => {
                let key = format!("observer.{}", o.name());
                let mut c = ConfigError::value(&key, o.to_string(), "see the message");
                if let ObserverError::NonFinite { value, .. } = *o {
                    c.number = Some(value);
                }
                c
            }
            ModelError::Solve(_)
            | ModelError::Control(_)
            | ModelError::InvalidState(_)
            | ModelError::InvalidArgument { .. } => return None,
        })
    }

    /// A short machine-readable name: `invalid_config` for parameters, options and layers;
    /// for integration failures `step_size_too_small`, `too_many_steps`,
    /// `event_accumulation`, `non_finite`, `interrupted` or `invalid_input`;
    /// `controller_error` for a failed sampled controller, `invalid_state` for a state the run
    /// cannot go on from, `invalid_argument` for a rejected argument of a [`Simulator`] method.
    pub fn kind(&self) -> &'static str {
        use crate::integrate::SolveError as S;
        match self {
            ModelError::InvalidConfig(_)
            | ModelError::InvalidOption { .. }
            | ModelError::InvalidLayer { .. }
            | ModelError::InvalidObserver(_) => "invalid_config",
            ModelError::Solve(S::StepSizeTooSmall { .. }) => "step_size_too_small",
            ModelError::Solve(S::TooManySteps { .. }) => "too_many_steps",
            ModelError::Solve(S::EventAccumulation { .. }) => "event_accumulation",
            ModelError::Solve(S::NonFinite { .. }) => "non_finite",
            ModelError::Solve(S::Interrupted { .. }) => "interrupted",
            ModelError::Control(_) => "controller_error",
            ModelError::InvalidState(_) => "invalid_state",
            ModelError::InvalidArgument { .. } => "invalid_argument",
            ModelError::Solve(_) => "invalid_input",
        }
    }
}

/// How collar/borehole-wall contact is modelled.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum WallModel {
    /// Rigid wall: instantaneous impacts (Eqs. 15–17) and, when impacts chatter or arrive
    /// slower than [`ContactOptions::sticking_velocity`], sustained rolling/sliding contact with
    /// constraint forces. The default.
    #[default]
    Impact,
    /// Compliant wall: spring–dashpot normal force k_w (r − c) + c_w ṙ (never tensile) for
    /// r > c and regularised Coulomb friction −μ_w F_r tanh(v_s / v_eps).
    Compliant {
        /// Wall stiffness, N/m (> 0).
        k_w: f64,
        /// Wall damping, N s/m (≥ 0).
        c_w: f64,
        /// Friction regularisation velocity, m/s (> 0).
        v_eps: f64,
    },
    /// No borehole wall (verification only: lets the collar pass r = clearance).
    None,
}

/// Settings of the rigid-wall contact logic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactOptions {
    /// Impacts approaching slower than this (m/s) end in sustained contact. Default 1e-3.
    pub sticking_velocity: f64,
    /// This many impacts within [`ContactOptions::chatter_window`] count as chatter and the
    /// next impact ends in sustained contact. Default 8.
    pub chatter_impacts: usize,
    /// Chatter window, s. Default 0.05.
    pub chatter_window: f64,
    /// Baumgarte rate β (1/s) holding r = c (r̈ = −2βṙ − β²(r − c)) and, in rolling,
    /// v̇_s = −β v_s. Default 20.
    pub baumgarte: f64,
    /// Slip speed (m/s) at which sliding is taken to have stopped (then rolling is tried).
    /// Default 1e-6.
    pub stick_velocity: f64,
}

impl Default for ContactOptions {
    fn default() -> Self {
        Self {
            sticking_velocity: 1e-3,
            chatter_impacts: 8,
            chatter_window: 0.05,
            baumgarte: 20.0,
            stick_velocity: 1e-6,
        }
    }
}

/// Initial state (docs/model.md): rotating at ω_d in steady state off bottom, bit placed on
/// bottom with WOB = F_0 at t = 0, a small lateral offset at rest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InitialConditions {
    /// Initial lateral displacement r(0), m (≥ 0, < clearance). Default 1e-3.
    pub r: f64,
    /// Initial whirl angle θ(0), rad. Default 0.
    pub theta: f64,
    /// Initial bit angle φ(0), rad. Default 0.
    pub phi: f64,
}

impl Default for InitialConditions {
    fn default() -> Self {
        Self {
            r: 1e-3,
            theta: 0.0,
            phi: 0.0,
        }
    }
}

/// Everything about a run that is not a physical parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelOptions {
    /// Motor voltage law. Default [`Controller::OpenLoop`].
    pub controller: Controller,
    /// Sample period of the controller, s: 0 (the default) evaluates the law inside every
    /// right-hand side; T > 0 runs it as a sampled-data law with a zero-order hold on what
    /// `sensors` report ([`Simulator`]).
    pub controller_period: f64,
    /// What a sampled controller measures (ideal by default; only with `controller_period > 0`).
    pub sensors: Sensors,
    /// Setpoint schedules ω_d(t), F_0(t). Default constant (the parameters' ω_d and F_0).
    pub setpoints: Setpoints,
    /// Reading of Eq. 11 (the friction arm). Default [`TobModel::RadiusScaled`].
    pub tob_model: TobModel,
    /// Reading of (A.6): the collar length of the drag c_h. Default [`DragLength::Diameter`].
    pub drag_length: DragLength,
    /// Wall model. Default [`WallModel::Impact`].
    pub wall_model: WallModel,
    /// Include the moment of the elastic bending force about the mass centre,
    /// k e_0 (X sin φ − Y cos φ), on the left of Eq. 3 (default true; false = the paper as
    /// printed, which is not energy-conserving).
    pub elastic_moment: bool,
    /// Bit/formation contact (Eq. 9). Default true; false keeps the bit off bottom (WOB = TOB
    /// = 0), for verification.
    pub bit_contact: bool,
    /// Rigid-wall contact settings.
    pub contact: ContactOptions,
    /// Initial state settings.
    pub initial: InitialConditions,
    /// End time, s (> 0). Default 30.
    pub t_end: f64,
    /// Output grid spacing, s (> 0). Default 1e-3.
    pub output_dt: f64,
    /// Relative tolerance. Default 1e-6.
    pub rtol: f64,
    /// Absolute tolerance. Default 1e-9.
    pub atol: f64,
    /// Largest step, s. Default 0.05.
    pub max_step: f64,
    /// Interior event-sampling points per step. Default 4.
    pub event_samples: usize,
    /// Step budget. Default 10 000 000.
    pub max_steps: usize,
    /// Budget of output samples ⌊t_end / output_dt⌋ + 1 (`run.max_samples`): stored with
    /// [`Recording::Full`], evaluated for the summary otherwise. Default 5 000 000.
    pub max_samples: usize,
    /// A flag that stops the run at its next step (the outputs so far are kept and the
    /// failure is `interrupted`). Default none.
    pub cancel: Option<Cancel>,
}

impl ModelOptions {
    /// The integrator options of a run with these options, for the drillstring or a system
    /// that wraps it with more states (the observer loop).
    pub fn integrator_options<const N: usize>(&self) -> Options<N> {
        let mut iopts = Options::<N>::new(self.rtol, self.atol);
        iopts.max_step = self.max_step;
        iopts.event_samples = self.event_samples;
        iopts.max_steps = self.max_steps;
        iopts.cancel = self.cancel;
        // Ordinary event bursts (wall hit + mode change at one instant) are not accumulation;
        // a genuine Zeno sequence is caught by the chatter logic long before this.
        iopts.zeno_events = 1000;
        iopts.zeno_window = 1e-6;
        iopts
    }

    /// Checks the options (the controller gains, tolerances, times and contact settings) and
    /// the budgets of the configuration schema (`config::budget`, the sentences of
    /// `RunConfig::validate` naming these fields): the output samples within `max_samples`,
    /// 0 < `output_dt` ≤ `t_end`, t_end / max_step within the step floor, a sampled law's
    /// period and its sensors (their histories) within theirs.
    pub fn validate(&self, p: &Params) -> Result<(), ModelError> {
        fn bad(field: &'static str, value: f64, allowed: &'static str) -> ModelError {
            ModelError::InvalidOption {
                field,
                value,
                allowed,
            }
        }
        self.controller.validate()?;
        let d = Derived::new(p);
        let checks: [(&'static str, f64, bool, &'static str); 10] = [
            ("t_end", self.t_end, self.t_end > 0.0, "> 0"),
            (
                "controller_period",
                self.controller_period,
                self.controller_period >= 0.0,
                ">= 0",
            ),
            ("output_dt", self.output_dt, self.output_dt > 0.0, "> 0"),
            ("rtol", self.rtol, self.rtol > 0.0, "> 0"),
            ("atol", self.atol, self.atol > 0.0, "> 0"),
            ("max_step", self.max_step, self.max_step > 0.0, "> 0"),
            (
                "initial.r",
                self.initial.r,
                self.initial.r >= 0.0 && self.initial.r < d.clearance,
                "in [0, clearance)",
            ),
            ("initial.theta", self.initial.theta, true, "finite"),
            ("initial.phi", self.initial.phi, true, "finite"),
            (
                "contact.baumgarte",
                self.contact.baumgarte,
                self.contact.baumgarte > 0.0,
                "> 0",
            ),
        ];
        for (field, value, ok, allowed) in checks {
            if !value.is_finite() || !ok {
                return Err(bad(field, value, allowed));
            }
        }
        // The bounds of the schema beyond the signs above: rtol < 1, and the counts.
        schema_field("solver.rtol")
            .check_real("rtol", self.rtol)
            .map_err(ModelError::InvalidConfig)?;
        let counts = [
            ("event_samples", "solver.event_samples", self.event_samples),
            ("max_steps", "solver.max_steps", self.max_steps),
            ("max_samples", "run.max_samples", self.max_samples),
        ];
        for (field, key, v) in counts {
            schema_field(key)
                .check_count(field, v)
                .map_err(ModelError::InvalidConfig)?;
        }
        let config = |e: ConfigError| ModelError::InvalidConfig(e);
        let keys = &Keys::OPTIONS;
        budget::check_output(self.t_end, self.output_dt, self.max_samples, keys).map_err(config)?;
        budget::check_max_step(self.t_end, self.max_step, keys).map_err(config)?;
        let period = self.controller_period;
        budget::check_period(period, self.t_end, self.max_steps, keys).map_err(config)?;
        if period > 0.0 {
            budget::check_sensors(&self.sensors, period, self.t_end).map_err(config)?;
        }
        if let TobModel::Arm(a) = self.tob_model {
            if !(a > 0.0 && a.is_finite()) {
                return Err(bad("friction_arm", a, "> 0 (m)"));
            }
        }
        let c = &self.contact;
        if !(c.sticking_velocity >= 0.0 && c.sticking_velocity.is_finite()) {
            return Err(bad(
                "contact.sticking_velocity",
                c.sticking_velocity,
                ">= 0",
            ));
        }
        if !(c.stick_velocity > 0.0 && c.stick_velocity.is_finite()) {
            return Err(bad("contact.stick_velocity", c.stick_velocity, "> 0"));
        }
        if !(c.chatter_window >= 0.0 && c.chatter_window.is_finite()) {
            return Err(bad("contact.chatter_window", c.chatter_window, ">= 0"));
        }
        if c.chatter_impacts < 2 {
            return Err(bad(
                "contact.chatter_impacts",
                c.chatter_impacts as f64,
                ">= 2",
            ));
        }
        if let WallModel::Compliant { k_w, c_w, v_eps } = self.wall_model {
            if !(k_w > 0.0 && k_w.is_finite()) {
                return Err(bad("wall_model.k_w", k_w, "> 0"));
            }
            if !(c_w >= 0.0 && c_w.is_finite()) {
                return Err(bad("wall_model.c_w", c_w, ">= 0"));
            }
            if !(v_eps > 0.0 && v_eps.is_finite()) {
                return Err(bad("wall_model.v_eps", v_eps, "> 0"));
            }
        }
        Ok(())
    }
}

/// The schema's field of `key` (a key of the schema, by construction).
fn schema_field(key: &str) -> &'static crate::config::Field {
    crate::config::schema::field_of_key(key).expect("a key of the schema")
}

/// A validated model: parameters, options and the constants precomputed from them once.
/// [`accelerations`] takes this, so a wrapper with more states (e.g. an observer) can reuse the
/// equations of motion unchanged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Model {
    /// Physical parameters (Table 1).
    pub params: Params,
    /// Appendix A quantities.
    pub derived: Derived,
    /// Run options.
    pub options: ModelOptions,
    /// F̄ = k_a x(0) + F_0 (Eq. 8), N.
    pub f_bar: f64,
    /// Friction lever of Eq. 11 under the chosen [`TobModel`] (μ times the friction arm).
    pub friction_lever: f64,
    /// Whether n_b = 1 (sin(n_b φ) = sin φ is shared).
    pub n_b_is_one: bool,
    /// Reciprocals of the inertias and of L_m, so the right-hand side multiplies.
    pub inv: Reciprocals,
    /// The constants the right-hand side reads (from the fields above).
    pub coef: Coefficients<f64>,
    /// The switches of the right-hand side (from the options and n_b).
    pub switches: Switches,
}

/// Reciprocals of the masses, inertias and inductance the right-hand side divides by.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reciprocals {
    /// 1 / J (Eq. 3), 1/(kg m²).
    pub j: f64,
    /// 1 / (m + m_f) (Eqs. 1–2), 1/kg.
    pub m_lat: f64,
    /// 1 / (J_rt + n² J_m) (Eq. 4), 1/(kg m²).
    pub j_drive: f64,
    /// 1 / L_m (Eq. 5), 1/H.
    pub l_m: f64,
    /// 1 / m_a (Eq. 6), 1/kg.
    pub m_a: f64,
}

impl Reciprocals {
    /// The reciprocals for `p` and its Appendix A quantities `d`.
    pub fn new(p: &Params, d: &Derived) -> Self {
        Self {
            j: 1.0 / d.j,
            m_lat: 1.0 / d.m_lat,
            j_drive: 1.0 / d.j_drive,
            l_m: 1.0 / p.l_m,
            m_a: 1.0 / d.m_a,
        }
    }
}

impl Model {
    /// Validates `params` and `options` and precomputes the constants.
    pub fn new(params: Params, options: ModelOptions) -> Result<Self, ModelError> {
        params.validate()?;
        options.validate(&params)?;
        let derived = Derived::new(&params);
        // The hook load balances the WOB the run starts with (docs/model.md, "Setpoint
        // schedules").
        let f_00 = options.setpoints.initial(&params).f_0;
        let x0 = bit::surface(params.s_0, params.n_b, options.initial.phi) + f_00 / params.k_c;
        let f_bar = derived.k_a * x0 + f_00;
        Ok(Self::with_derived(params, derived, options, f_bar))
    }

    /// The model of `params` with its Appendix A quantities `derived`, `options` and F̄; the
    /// constants the right-hand side reads are computed here (also after a layer change),
    /// c_h with the [`ModelOptions::drag_length`] reading of (A.6).
    pub(crate) fn with_derived(
        params: Params,
        mut derived: Derived,
        options: ModelOptions,
        f_bar: f64,
    ) -> Self {
        derived.c_h = Derived::hydrodynamic_damping(&params, options.drag_length);
        let friction_lever = bit::friction_lever(&params, &derived, options.tob_model);
        let inv = Reciprocals::new(&params, &derived);
        Self {
            coef: Coefficients::of(&params, &derived, &inv, f_bar, friction_lever),
            switches: Switches {
                bit_contact: options.bit_contact,
                n_b_is_one: params.n_b == 1.0,
                elastic_moment: options.elastic_moment,
            },
            params,
            derived,
            options,
            f_bar,
            friction_lever,
            n_b_is_one: params.n_b == 1.0,
            inv,
        }
    }

    /// The initial internal state (docs/model.md): φ̇ = φ̇_rt = ω_d, φ − φ_rt = −c_v ω_d / k_T,
    /// I = (c_v + c_rt) ω_d / (n K_m), the lateral offset at rest, x(0) = s(φ(0)) + F_0 / k_c,
    /// ẋ(0) = 0.
    pub fn initial_state(&self) -> State {
        let p = &self.params;
        let d = &self.derived;
        let ic = &self.options.initial;
        // Steady rotation on bottom at the setpoints of t = 0 (docs/model.md, "Setpoint
        // schedules"); the parameters' ω_d and F_0 without a schedule.
        let start = self.options.setpoints.initial(p);
        let (omega_d, f_0) = (start.omega_d, start.f_0);
        let mut y = State::zeros();
        let (s, c) = ic.theta.sin_cos();
        y[state::idx::X] = ic.r * c;
        y[state::idx::Y] = ic.r * s;
        y[state::idx::PHI] = ic.phi;
        y[state::idx::PHI_DOT] = omega_d;
        y[state::idx::PHI_RT] = ic.phi + d.c_v * omega_d / d.k_t;
        y[state::idx::PHI_RT_DOT] = omega_d;
        y[state::idx::CURRENT] = (d.c_v + p.c_rt) * omega_d / d.n_k_m;
        y[state::idx::AX] = bit::surface(p.s_0, p.n_b, ic.phi) + f_0 / p.k_c;
        y
    }
}
