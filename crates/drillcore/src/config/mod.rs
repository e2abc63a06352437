//! The run configuration: one schema for every parameter and option, validated once.
//!
//! A [`RunConfig`] is what a user configures — the Table 1 parameters and the `controller`,
//! `sensors`, `setpoint`, `wall`, `solver`, `run` and `model` sections of a TOML file — in SI
//! units. Every key is a
//! [`Field`] of [`schema::FIELDS`]: its symbol, unit, allowed range, unit-slip hint and doc are
//! written there once, and its default is the value in [`RunConfig::default`] (the paper's
//! Table 1, open loop, 30 s, outputs every millisecond). A value enters a configuration only
//! through [`Field::assign`], so a TOML file, a Python dict and a per-case override of a study
//! ([`crate::batch::Overrides`]) are checked by the same code and get the same message.
//!
//! ```
//! use drillcore::config::{RunConfig, Value};
//!
//! let mut cfg = RunConfig::default();
//! cfg.set("params.f_0", &Value::Real(120e3)).unwrap();
//! let err = cfg.set("params.omega_d", &Value::Real(110.0)).unwrap_err();
//! assert_eq!(err.key, "params.omega_d");
//! assert!(err.message.contains("rad/s, not rpm"));
//! ```
//!
//! [`RunConfig::model_options`] turns a configuration into the model's [`ModelOptions`];
//! [`RunConfig::simulate`] runs it with the controller it names (`lqr_observer` with the
//! observer designed in the core, [`RunConfig::observer`]).
//! How to add a parameter or an option: `docs/configuration.md`.

pub mod budget;
mod run;
pub mod schema;
#[cfg(feature = "serde")]
mod serde_impl;
#[cfg(feature = "toml")]
mod toml_file;
mod value;

pub use crate::input::{text, ConfigError, ErrorKind};
pub use budget::{Keys, BYTES_PER_SAMPLE, MAX_SENSOR_HISTORY, MAX_STEPS_AT_MAX_STEP};
pub use schema::{Field, Hint, Kind, Range, FIELDS, SECTIONS};
pub use value::Value;

pub use crate::model::sensor::SAMPLE_MULTIPLE_RTOL;
use crate::model::sensor::{is_whole_samples, SIGNALS};
use crate::model::{
    ContactOptions, Controller, Derived, DragLength, InitialConditions, Interpolation, ModelError,
    ModelOptions, Params, Schedule, Sensors, Setpoints, TobModel, WallModel, TABLE1_GAINS,
};

/// The control law of the motor voltage (the `controller.kind` key).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ControllerKind {
    /// V_c = K_m n ω_d.
    #[default]
    OpenLoop,
    /// Eq. 21 on the full state, gains `controller.gains`.
    Lqr,
    /// Eq. 21 on the estimate of a surface-measurement observer (its matrices are designed
    /// from the parameters by the caller; [`crate::model::ObserverController`]).
    LqrObserver,
    /// PI on the table speed, `controller.kp`, `controller.ki`.
    Pi,
    /// PI plus top-torque feedback, `controller.kp`, `controller.ki`, `controller.kt`.
    TorqueFeedback,
}

impl ControllerKind {
    /// Every kind, in the order of [`ControllerKind::NAMES`].
    pub const ALL: [ControllerKind; 5] = [
        ControllerKind::OpenLoop,
        ControllerKind::Lqr,
        ControllerKind::LqrObserver,
        ControllerKind::Pi,
        ControllerKind::TorqueFeedback,
    ];
    /// The configuration names.
    pub const NAMES: [&'static str; 5] =
        ["open_loop", "lqr", "lqr_observer", "pi", "torque_feedback"];

    /// The configuration name.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

/// The collar/borehole-wall model (the `wall.model` key).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum WallKind {
    /// Rigid wall, impacts (Eqs. 15–17) and sustained contact.
    #[default]
    Impact,
    /// Spring–dashpot wall `wall.k_w`, `wall.c_w`, regularised friction `wall.v_eps`.
    Compliant,
    /// No wall (verification only).
    None,
}

impl WallKind {
    /// Every kind, in the order of [`WallKind::NAMES`].
    pub const ALL: [WallKind; 3] = [WallKind::Impact, WallKind::Compliant, WallKind::None];
    /// The configuration names.
    pub const NAMES: [&'static str; 3] = ["impact", "compliant", "none"];
}

/// The friction arm of Eq. 11, which the paper does not print (the `model.tob_model` key;
/// docs/model.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TobReading {
    /// Arm r_h ([`TobModel::RadiusScaled`]).
    #[default]
    RadiusScaled,
    /// No arm, Eq. 11 as printed ([`TobModel::Literal`]).
    Literal,
    /// Arm 2 r_h / 3, the flat bit ([`TobModel::FlatBit`]).
    FlatBit,
    /// The arm `model.friction_arm` ([`TobModel::Arm`]).
    Arm,
}

impl TobReading {
    /// Every reading, in the order of [`TobReading::NAMES`].
    pub const ALL: [TobReading; 4] = [
        TobReading::RadiusScaled,
        TobReading::Literal,
        TobReading::FlatBit,
        TobReading::Arm,
    ];
    /// The configuration names.
    pub const NAMES: [&'static str; 4] = ["radius_scaled", "literal", "flat_bit", "arm"];
}

/// The collar length of the drag (A.6) (the `model.drag_length` key).
pub type DragReading = DragLength;

/// How the setpoint schedules go from one point to the next (the `setpoint.interpolation` key).
pub type InterpolationReading = Interpolation;

/// The configuration names of [`Interpolation`], in the order of [`INTERPOLATIONS`].
pub const INTERPOLATION_NAMES: [&str; 2] = ["linear", "step"];

/// Every [`Interpolation`], in the order of [`INTERPOLATION_NAMES`].
pub const INTERPOLATIONS: [Interpolation; 2] = [Interpolation::Linear, Interpolation::Step];

/// The `[controller]` section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerSection {
    /// The law.
    pub kind: ControllerKind,
    /// K_1..K_5 of Eq. 21 (`lqr`, `lqr_observer`).
    pub gains: [f64; 5],
    /// Proportional gain on the table speed, V s/rad (`pi`, `torque_feedback`).
    pub kp: f64,
    /// Integral gain on the table angle, V/rad (`pi`, `torque_feedback`).
    pub ki: f64,
    /// Gain on the top torque, V/(N m) (`torque_feedback`).
    pub kt: f64,
    /// Sample period of a sampled-data law with zero-order hold, s; 0: continuous (the law
    /// inside every right-hand side).
    pub period: f64,
}

/// The `[setpoint]` section: schedules of ω_d and F_0 (empty: the constants of `params`).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SetpointSection {
    /// ω_d(t), rad/s (empty: `params.omega_d`).
    pub omega_d: Schedule,
    /// F_0(t), N (empty: `params.f_0`).
    pub f_0: Schedule,
    /// Between the points, for both schedules.
    pub interpolation: Interpolation,
}

impl SetpointSection {
    /// Sets the interpolation of the section and of both schedules.
    pub fn set_interpolation(&mut self, interpolation: Interpolation) {
        self.interpolation = interpolation;
        self.omega_d.interpolation = interpolation;
        self.f_0.interpolation = interpolation;
    }
}

/// The `[wall]` section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallSection {
    /// The wall model.
    pub model: WallKind,
    /// Compliant wall stiffness, N/m.
    pub k_w: f64,
    /// Compliant wall damping, N s/m.
    pub c_w: f64,
    /// Compliant wall friction regularisation speed, m/s.
    pub v_eps: f64,
    /// Impact wall: approach speed below which contact is sustained, m/s.
    pub rest_threshold: f64,
}

/// The `[solver]` section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverSection {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Largest step, s.
    pub max_step: f64,
    /// Interior event-sampling points per step.
    pub event_samples: usize,
    /// Step budget.
    pub max_steps: usize,
}

/// The `[run]` section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunSection {
    /// Simulated time, s.
    pub t_end: f64,
    /// Output interval, s.
    pub dt: f64,
    /// Initial lateral offset, m.
    pub r0: f64,
    /// Initial direction θ(0) of the offset, rad.
    pub theta0: f64,
    /// Initial bit angle φ(0), rad.
    pub phi0: f64,
    /// Budget of output samples.
    pub max_samples: usize,
}

/// The `[model]` section: the readings of the paper that are options (docs/model.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelSection {
    /// Reading of Eq. 11: the friction arm.
    pub tob_model: TobReading,
    /// The arm of [`TobReading::Arm`], m.
    pub friction_arm: f64,
    /// Reading of (A.6): the collar length of the drag.
    pub drag_length: DragLength,
    /// Elastic moment about the mass centre in Eq. 3.
    pub elastic_moment: bool,
    /// Bit/formation contact.
    pub bit_contact: bool,
}

/// A whole run configuration (Python's `drillstring.Config`), SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunConfig {
    /// Table 1 parameters.
    pub params: Params,
    /// The control law.
    pub controller: ControllerSection,
    /// What a sampled controller measures (used with `controller.period > 0` only).
    pub sensors: Sensors,
    /// Setpoint schedules.
    pub setpoint: SetpointSection,
    /// The wall model.
    pub wall: WallSection,
    /// Integrator settings.
    pub solver: SolverSection,
    /// Run length, output grid and initial offset.
    pub run: RunSection,
    /// Readings of the paper.
    pub model: ModelSection,
}

impl Default for RunConfig {
    /// The paper's Table 1 case, open loop, 30 s, outputs every millisecond.
    fn default() -> Self {
        Self {
            params: Params::table1(),
            controller: ControllerSection {
                kind: ControllerKind::OpenLoop,
                gains: TABLE1_GAINS,
                kp: 50.0,
                ki: 20.0,
                kt: 0.05,
                period: 0.0,
            },
            sensors: Sensors::default(),
            setpoint: SetpointSection::default(),
            wall: WallSection {
                model: WallKind::Impact,
                k_w: 1e8,
                c_w: 2.7e5,
                v_eps: 1e-3,
                rest_threshold: 1e-3,
            },
            solver: SolverSection {
                rtol: 1e-6,
                atol: 1e-9,
                max_step: 0.05,
                event_samples: 4,
                max_steps: 10_000_000,
            },
            run: RunSection {
                t_end: 30.0,
                dt: 1e-3,
                r0: 1e-3,
                theta0: 0.0,
                phi0: 0.0,
                max_samples: 5_000_000,
            },
            model: ModelSection {
                tob_model: TobReading::RadiusScaled,
                friction_arm: 0.2143,
                drag_length: DragLength::Diameter,
                elastic_moment: true,
                bit_contact: true,
            },
        }
    }
}

impl RunConfig {
    /// The paper's Table 1 case with the controller `kind` at its default gains (`lqr`: the
    /// Table 1 gains).
    pub fn paper(kind: ControllerKind) -> Self {
        let mut cfg = Self::default();
        cfg.controller.kind = kind;
        cfg
    }

    /// Sets one key (`params.f_0`, `controller.gains`) after checking the value against its
    /// field. Cross-field relations are checked by [`RunConfig::validate`].
    pub fn set(&mut self, key: &str, value: &Value) -> Result<(), ConfigError> {
        let field = schema::field_of_key(key).ok_or_else(|| unknown_key(key))?;
        field
            .assign(self, value)
            .map_err(|e| e.with_prefix(field.section))
    }

    /// The value of one key.
    pub fn get(&self, key: &str) -> Result<Value, ConfigError> {
        schema::field_of_key(key)
            .map(|f| f.get(self))
            .ok_or_else(|| unknown_key(key))
    }

    /// A configuration from flat dotted keys (`params.f_0`, `controller.kind`) in any order
    /// (`controller.kind` is applied first, so the gains it uses are known); validated.
    pub fn from_entries(entries: &[(String, Value)]) -> Result<Self, ConfigError> {
        let mut cfg = Self::default();
        let kind_first = entries
            .iter()
            .filter(|(k, _)| k == "controller.kind")
            .chain(entries.iter().filter(|(k, _)| k != "controller.kind"));
        for (key, value) in kind_first {
            cfg.set(key, value)?;
        }
        cfg.validate()?;
        Ok(cfg)
    }

    /// A configuration from a table laid out as the TOML file (sections of keys); missing
    /// keys take their defaults. Validated: fields, then relations.
    pub fn from_table(table: &[(String, Value)]) -> Result<Self, ConfigError> {
        for (key, _) in table {
            if !SECTIONS.contains(&key.as_str()) {
                return Err(unknown(key, "", &SECTIONS));
            }
        }
        let mut cfg = Self::default();
        for section in SECTIONS {
            let Some((_, value)) = table.iter().find(|(k, _)| k == section) else {
                continue;
            };
            let Value::Table(entries) = value else {
                return Err(ConfigError::type_error(
                    section,
                    format!(
                        "[{section}] must be a table, got {} {}",
                        value.type_name(),
                        value.repr()
                    ),
                    "a table",
                ));
            };
            cfg.assign_section(section, entries)?;
        }
        cfg.validate()?;
        Ok(cfg)
    }

    /// Assigns the entries of one section (errors name the key with its section; unused
    /// controller gains are errors) and checks the section's own relations.
    pub fn assign_section(
        &mut self,
        section: &str,
        entries: &[(String, Value)],
    ) -> Result<(), ConfigError> {
        check_keys(section, entries)?;
        self.assign_entries(section, entries)
            .map_err(|e| e.with_prefix(section))
    }

    /// [`RunConfig::assign_section`] for entries whose keys are known ([`check_keys`]), in
    /// schema order, then the section's relations; errors name the key relative to the
    /// section (`f_0`), as a section built on its own reports them.
    pub fn assign_entries(
        &mut self,
        section: &str,
        entries: &[(String, Value)],
    ) -> Result<(), ConfigError> {
        for field in schema::section_fields(section) {
            if let Some((_, v)) = entries.iter().find(|(k, _)| k == field.name) {
                field.assign(self, v)?;
            }
        }
        self.check_section(section)
    }

    /// The relations within one section (keys relative to it).
    pub fn check_section(&self, section: &str) -> Result<(), ConfigError> {
        match section {
            "params" => check_params(&self.params),
            "run" => {
                let r = &self.run;
                if r.dt > r.t_end {
                    let allowed = format!("(0, {}] s", text::g(r.t_end));
                    return Err(ConfigError::out_of_range("dt", r.dt, allowed, None));
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }

    /// The section as a table of its keys, those the configuration uses (a saved and
    /// reloaded configuration is identical).
    pub fn section_table(&self, section: &str) -> Vec<(String, Value)> {
        schema::section_fields(section)
            .filter(|f| f.is_used(self))
            .map(|f| (f.name.to_string(), f.get(self)))
            .collect()
    }

    /// The whole configuration as a table laid out as the TOML file.
    pub fn to_table(&self) -> Vec<(String, Value)> {
        SECTIONS
            .iter()
            .map(|s| (s.to_string(), Value::Table(self.section_table(s))))
            .collect()
    }

    /// Checks the relations between fields: those of each section, the controller's sample
    /// period and the sensors against it ([`RunConfig::check_sensors`]) within their budgets,
    /// the initial offset inside the clearance, the output grid within its budget and a largest
    /// step that does not force more than [`MAX_STEPS_AT_MAX_STEP`] steps ([`budget`]).
    pub fn validate(&self) -> Result<(), ConfigError> {
        for section in SECTIONS {
            self.check_section(section)
                .map_err(|e| e.with_prefix(section))?;
        }
        self.check_sensors()?;
        let clearance = 0.5 * (self.params.d_h - self.params.d_o);
        let r = &self.run;
        if r.r0 >= clearance {
            let allowed = format!("[0, {}) m", text::g(clearance));
            let mut e = ConfigError::out_of_range("run.r0", r.r0, allowed.clone(), None);
            e.message = format!(
                "run.r0 = {} is out of range: allowed {allowed}, below the radial clearance \
                 (d_h - d_o) / 2",
                text::repr(r.r0)
            );
            return Err(e);
        }
        budget::check_output(r.t_end, r.dt, r.max_samples, &Keys::CONFIG)?;
        budget::check_max_step(r.t_end, self.solver.max_step, &Keys::CONFIG)?;
        let period = self.controller.period;
        budget::check_period(period, r.t_end, self.solver.max_steps, &Keys::CONFIG)?;
        if period > 0.0 {
            budget::check_sensors(&self.sensors, period, r.t_end)?;
        }
        Ok(())
    }

    /// The sensors against `controller.period`: with 0 (a continuous law, which sees the exact
    /// state) every sensor must be ideal; with a period T > 0 every sensor period and delay must
    /// be a whole multiple of T (relative tolerance [`SAMPLE_MULTIPLE_RTOL`]). Errors name the
    /// first offending `sensors.*` key.
    pub fn check_sensors(&self) -> Result<(), ConfigError> {
        let period = self.controller.period;
        for (signal, s) in SIGNALS.iter().zip(&self.sensors.signals) {
            let settings = [
                ("period", s.period),
                ("delay", s.delay),
                ("noise", s.noise),
                ("quantum", s.quantum),
            ];
            for (what, v) in settings {
                let key = format!("sensors.{signal}_{what}");
                if period == 0.0 {
                    if v != 0.0 {
                        let mut e = ConfigError::value(
                            &key,
                            format!(
                                "{key} = {} needs a sampled-data controller: sensors are \
                                 modelled only with controller.period > 0 (controller.period \
                                 = 0 is the continuous law, which sees the exact state); set \
                                 controller.period or leave {key} at 0",
                                text::repr(v)
                            ),
                            "0 with controller.period = 0",
                        );
                        e.number = Some(v);
                        e.value = Some(text::repr(v));
                        return Err(e);
                    }
                } else if (what == "period" || what == "delay") && !is_whole_samples(v, period) {
                    let below = (v / period).floor().max(1.0);
                    let mut e = ConfigError::value(
                        &key,
                        format!(
                            "{key} = {} s is not a whole multiple of controller.period = {} \
                             s: sensors sample and delay in whole controller samples \
                             (allowed k * {} s, e.g. {} s or {} s)",
                            text::repr(v),
                            text::g(period),
                            text::g(period),
                            text::g(below * period),
                            text::g((below + 1.0) * period)
                        ),
                        format!(
                            "a whole multiple of controller.period = {} s",
                            text::g(period)
                        ),
                    );
                    e.number = Some(v);
                    e.value = Some(text::repr(v));
                    return Err(e);
                }
            }
        }
        Ok(())
    }

    /// The setpoint schedules of the `[setpoint]` section (both constant by default).
    pub fn setpoints(&self) -> Setpoints {
        let s = &self.setpoint;
        let (mut omega_d, mut f_0) = (s.omega_d, s.f_0);
        omega_d.interpolation = s.interpolation;
        f_0.interpolation = s.interpolation;
        Setpoints {
            omega_d,
            f_0,
            angle_offset: 0.0,
        }
    }

    /// The motor voltage law of the options; for `lqr_observer` the law is applied to the
    /// observer's estimate, which the options cannot hold, so this is the open loop and
    /// [`RunConfig::observer`] holds the observer: run such a configuration with
    /// [`RunConfig::simulate`], never with the options alone.
    pub fn controller_law(&self) -> Controller {
        let c = &self.controller;
        match c.kind {
            ControllerKind::OpenLoop | ControllerKind::LqrObserver => Controller::OpenLoop,
            ControllerKind::Lqr => Controller::StateFeedback { k: c.gains },
            ControllerKind::Pi => Controller::Pi { kp: c.kp, ki: c.ki },
            ControllerKind::TorqueFeedback => Controller::TorqueFeedback {
                kp: c.kp,
                ki: c.ki,
                kt: c.kt,
            },
        }
    }

    /// The Eq. 21 gains acting on the observer's estimate (`lqr_observer` only).
    pub fn observer_gains(&self) -> Option<[f64; 5]> {
        (self.controller.kind == ControllerKind::LqrObserver).then_some(self.controller.gains)
    }

    /// The gains K_1..K_5 for which Eq. 21 is this controller's law: the gains for `lqr` and
    /// `lqr_observer`, zero for `open_loop`, (0, k_i, k_p, 0, 0) for `pi` and
    /// (−k_t k_T, k_i, k_p, 0, 0) for `torque_feedback` (k_T (φ_rt − φ) = −k_T z_1).
    pub fn equivalent_gains(&self) -> [f64; 5] {
        let c = &self.controller;
        match c.kind {
            ControllerKind::Lqr | ControllerKind::LqrObserver => c.gains,
            ControllerKind::OpenLoop => [0.0; 5],
            ControllerKind::Pi => [0.0, c.ki, c.kp, 0.0, 0.0],
            ControllerKind::TorqueFeedback => {
                [-c.kt * Derived::new(&self.params).k_t, c.ki, c.kp, 0.0, 0.0]
            }
        }
    }

    /// The Appendix A quantities under this configuration's readings (c_h with
    /// `model.drag_length`).
    pub fn derived(&self) -> Derived {
        let mut d = Derived::new(&self.params);
        d.c_h = Derived::hydrodynamic_damping(&self.params, self.model.drag_length);
        d
    }

    /// The model's run options for this configuration. For `lqr_observer` they hold the open
    /// loop ([`RunConfig::controller_law`]): the observer-based run is [`RunConfig::simulate`].
    pub fn model_options(&self) -> ModelOptions {
        let w = &self.wall;
        let s = &self.solver;
        ModelOptions {
            controller: self.controller_law(),
            controller_period: self.controller.period,
            sensors: self.sensors,
            setpoints: self.setpoints(),
            tob_model: match self.model.tob_model {
                TobReading::RadiusScaled => TobModel::RadiusScaled,
                TobReading::Literal => TobModel::Literal,
                TobReading::FlatBit => TobModel::FlatBit,
                TobReading::Arm => TobModel::Arm(self.model.friction_arm),
            },
            drag_length: self.model.drag_length,
            wall_model: match w.model {
                WallKind::Impact => WallModel::Impact,
                WallKind::Compliant => WallModel::Compliant {
                    k_w: w.k_w,
                    c_w: w.c_w,
                    v_eps: w.v_eps,
                },
                WallKind::None => WallModel::None,
            },
            elastic_moment: self.model.elastic_moment,
            bit_contact: self.model.bit_contact,
            contact: ContactOptions {
                sticking_velocity: w.rest_threshold,
                ..ContactOptions::default()
            },
            initial: InitialConditions {
                r: self.run.r0,
                theta: self.run.theta0,
                phi: self.run.phi0,
            },
            t_end: self.run.t_end,
            output_dt: self.run.dt,
            rtol: s.rtol,
            atol: s.atol,
            max_step: s.max_step,
            event_samples: s.event_samples,
            max_steps: s.max_steps,
            max_samples: self.run.max_samples,
            cancel: None,
        }
    }
}

impl Default for ModelOptions {
    /// The options of [`RunConfig::default`] (the one place defaults are written).
    fn default() -> Self {
        RunConfig::default().model_options()
    }
}

impl Params {
    /// Checks every field against its range in the configuration schema and the relations
    /// between them ([`check_params`]); the error names the first offending field, its value
    /// and the allowed range.
    pub fn validate(&self) -> Result<(), ModelError> {
        check_params(self).map_err(|e| ModelError::InvalidConfig(e.with_prefix("params")))
    }
}

/// Checks the Table 1 parameters: every field against its range in the schema, then the
/// relations d_i < d_o < d_h, d̄_i < d̄_o, e_0 < d_o / 2, ROP > 0 (Eq. 13) and finite
/// Appendix A quantities. Keys are relative (`f_0`).
pub fn check_params(p: &Params) -> Result<(), ConfigError> {
    let mut copy = RunConfig {
        params: *p,
        ..RunConfig::default()
    };
    for field in schema::section_fields("params") {
        let v = field.get(&copy);
        field.assign(&mut copy, &v)?;
    }
    let rel =
        |name: &str, v: f64, allowed: String| ConfigError::out_of_range(name, v, allowed, None);
    if p.d_i >= p.d_o {
        return Err(rel("d_i", p.d_i, format!("< d_o = {} m", text::g(p.d_o))));
    }
    if p.d_o >= p.d_h {
        return Err(rel("d_h", p.d_h, format!("> d_o = {} m", text::g(p.d_o))));
    }
    if p.dbar_i >= p.dbar_o {
        return Err(rel(
            "dbar_i",
            p.dbar_i,
            format!("< dbar_o = {} m", text::g(p.dbar_o)),
        ));
    }
    if p.e_0 >= 0.5 * p.d_o {
        let allowed = format!(
            "< d_o / 2 = {} m (mass centre inside the collar)",
            text::g(0.5 * p.d_o)
        );
        return Err(rel("e_0", p.e_0, allowed));
    }
    let rop = p.rop();
    if !(rop > 0.0 && rop.is_finite()) {
        let mut e = ConfigError::value(
            "c_2",
            format!(
                "ROP = c_1 F_0 sqrt(omega_d) + c_2 = {} m/s (Eq. 13) with c_1 = {}, f_0 = {} N, \
                 omega_d = {} rad/s, c_2 = {}: allowed 0 < ROP < inf m/s",
                text::g_prec(rop, 4),
                text::g(p.c_1),
                text::g(p.f_0),
                text::g(p.omega_d),
                text::g(p.c_2)
            ),
            "ROP > 0 m/s",
        );
        e.number = Some(rop);
        e.value = Some(text::repr(rop));
        return Err(e);
    }
    let d = Derived::new(p);
    let c = d.critical_frequencies(p);
    for (name, v) in d.named().into_iter().chain(c.named()) {
        if !v.is_finite() {
            let mut e = ConfigError::value(
                name,
                format!(
                    "the derived quantity {name} = {} (Appendix A) is not finite: some \
                     parameters are far outside any real drillstring",
                    text::repr(v)
                ),
                "finite derived quantities",
            );
            e.number = Some(v);
            return Err(e);
        }
    }
    Ok(())
}

/// Checks that `section` exists and that every entry names one of its keys; the error names
/// the unknown key with its section and the closest allowed key.
pub fn check_keys(section: &str, entries: &[(String, Value)]) -> Result<(), ConfigError> {
    let names: Vec<&str> = schema::section_fields(section).map(|f| f.name).collect();
    if names.is_empty() {
        return Err(unknown(section, "", &SECTIONS));
    }
    match entries
        .iter()
        .find(|(key, _)| !names.contains(&key.as_str()))
    {
        Some((key, _)) => Err(unknown(key, section, &names)),
        None => Ok(()),
    }
}

/// The error for a key the schema does not have, with the closest key of its section.
pub(crate) fn unknown_key(key: &str) -> ConfigError {
    match key.split_once('.') {
        Some((section, name)) if SECTIONS.contains(&section) => {
            let names: Vec<&str> = schema::section_fields(section).map(|f| f.name).collect();
            unknown(name, section, &names)
        }
        _ => {
            let keys: Vec<String> = FIELDS.iter().map(Field::key).collect();
            let keys: Vec<&str> = keys.iter().map(String::as_str).collect();
            unknown(key, "", &keys)
        }
    }
}

/// `unknown key 'params.f0'. Did you mean 'f_0'? Allowed keys in [params]: …`.
fn unknown(key: &str, section: &str, allowed: &[&str]) -> ConfigError {
    let full = if section.is_empty() {
        key.to_string()
    } else {
        format!("{section}.{key}")
    };
    let hint = text::closest(key, allowed)
        .map(|c| format!(" Did you mean {}?", text::quote(c, 80)))
        .unwrap_or_default();
    let place = if section.is_empty() {
        String::new()
    } else {
        format!(" in [{section}]")
    };
    let list = allowed.join(", ");
    ConfigError::value(
        &full,
        format!(
            "unknown key {}.{hint} Allowed keys{place}: {list}",
            text::quote(&full, 80)
        ),
        list,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::sensor::SIGNAL_UNITS;

    fn pairs(points: &[(f64, f64)]) -> Value {
        Value::List(
            points
                .iter()
                .map(|&(t, v)| Value::List(vec![Value::Real(t), Value::Real(v)]))
                .collect(),
        )
    }

    fn sampled(period: f64) -> RunConfig {
        let mut cfg = RunConfig::paper(ControllerKind::Pi);
        cfg.controller.period = period;
        cfg
    }

    #[test]
    fn a_schedule_round_trips_and_reaches_the_model_options() {
        let ramp = [(0.0, 5.0), (10.0, 11.6), (20.0, 11.6)];
        let mut cfg = RunConfig::default();
        cfg.set("setpoint.omega_d", &pairs(&ramp)).unwrap();
        cfg.set("setpoint.f_0", &pairs(&[(5.0, 120e3)])).unwrap();
        cfg.set("setpoint.interpolation", &Value::from("step"))
            .unwrap();
        cfg.validate().unwrap();
        assert_eq!(cfg.get("setpoint.omega_d").unwrap(), pairs(&ramp));
        assert_eq!(RunConfig::from_table(&cfg.to_table()).unwrap(), cfg);
        let entries: Vec<(String, Value)> = FIELDS
            .iter()
            .filter(|f| f.is_used(&cfg))
            .map(|f| (f.key(), f.get(&cfg)))
            .collect();
        assert_eq!(RunConfig::from_entries(&entries).unwrap(), cfg);
        let sp = cfg.model_options().setpoints;
        assert_eq!(sp.omega_d.points().collect::<Vec<_>>(), ramp);
        assert_eq!(sp.omega_d.interpolation, Interpolation::Step);
        assert_eq!(sp.f_0.interpolation, Interpolation::Step);
        assert_eq!(sp.angle_offset, 0.0);
        // The interpolation applies whichever key is set first.
        let mut late = RunConfig::default();
        late.set("setpoint.interpolation", &Value::from("step"))
            .unwrap();
        late.set("setpoint.omega_d", &pairs(&ramp)).unwrap();
        late.set("setpoint.f_0", &pairs(&[(5.0, 120e3)])).unwrap();
        assert_eq!(late, cfg);
        // Empty schedules are the constants of the parameters, as before.
        let default = RunConfig::default();
        assert_eq!(default.model_options().setpoints, Setpoints::CONSTANT);
        assert_eq!(
            default.get("setpoint.omega_d").unwrap(),
            Value::List(vec![])
        );
    }

    #[cfg(feature = "toml")]
    #[test]
    fn a_toml_ramp_is_read_through_the_schema() {
        let cfg = RunConfig::from_toml_str(
            "[setpoint]\nomega_d = [[0, 2.0], [5.0, 11.6]]\ninterpolation = \"linear\"\n",
        )
        .unwrap();
        let sp = cfg.setpoints();
        assert_eq!(sp.omega_d.value(2.5, 0.0), 6.8);
        let e = RunConfig::from_toml_str("[setpoint]\nomega_d = [[0, 2.0, 1.0]]\n").unwrap_err();
        assert_eq!(e.key, "setpoint.omega_d");
    }

    #[test]
    fn bad_schedules_name_the_key() {
        let mut cfg = RunConfig::default();
        let e = cfg
            .set(
                "setpoint.omega_d",
                &pairs(&[(0.0, 5.0), (2.0, 6.0), (2.0, 7.0)]),
            )
            .unwrap_err();
        assert_eq!(e.key, "setpoint.omega_d");
        assert!(e.message.starts_with("setpoint.omega_d"), "{e}");
        assert!(e.message.contains("increase strictly"), "{e}");
        // A value outside the range of params.omega_d, with the unit-slip hint.
        let e = cfg
            .set("setpoint.omega_d", &pairs(&[(0.0, 110.0)]))
            .unwrap_err();
        assert_eq!(e.key, "setpoint.omega_d");
        assert!(e.message.contains("setpoint.omega_d[0] value"), "{e}");
        assert!(e.message.contains("(0, 100] rad/s"), "{e}");
        assert!(e.message.contains("not rpm"), "{e}");
        let e = cfg.set("setpoint.f_0", &pairs(&[(-1.0, 1e5)])).unwrap_err();
        assert!(e.message.contains("setpoint.f_0[0] time"), "{e}");
        let e = cfg.set("setpoint.f_0", &pairs(&[(0.0, -1.0)])).unwrap_err();
        assert!(e.message.contains(">= 0 N"), "{e}");
        // Shapes.
        let three = Value::List(vec![Value::List(vec![
            Value::Real(0.0),
            Value::Real(1.0),
            Value::Real(2.0),
        ])]);
        let e = cfg.set("setpoint.omega_d", &three).unwrap_err();
        assert_eq!(e.key, "setpoint.omega_d");
        assert!(
            e.message.contains("setpoint.omega_d[0] must be a pair"),
            "{e}"
        );
        assert!(e.message.contains("got 3 entries"), "{e}");
        let e = cfg.set("setpoint.omega_d", &Value::Real(5.0)).unwrap_err();
        assert!(
            e.is_type_error() && e.message.contains("list of pairs"),
            "{e}"
        );
        let text = Value::List(vec![Value::List(vec![Value::from("a"), Value::Real(1.0)])]);
        let e = cfg.set("setpoint.omega_d", &text).unwrap_err();
        assert!(
            e.is_type_error() && e.message.contains("[0] time must be a real"),
            "{e}"
        );
        let many: Vec<(f64, f64)> = (0..17).map(|i| (i as f64, 5.0)).collect();
        let e = cfg.set("setpoint.omega_d", &pairs(&many)).unwrap_err();
        assert_eq!(e.key, "setpoint.omega_d");
        assert!(e.message.contains("17 points: at most 16"), "{e}");
        // Nothing was written by a rejected value.
        assert_eq!(cfg, RunConfig::default());
    }

    #[test]
    fn sensors_need_a_sampled_controller() {
        let mut cfg = RunConfig::default();
        cfg.set("sensors.bit_speed_noise", &Value::Real(0.1))
            .unwrap();
        let e = cfg.validate().unwrap_err();
        assert_eq!(e.key, "sensors.bit_speed_noise");
        assert!(e.message.contains("controller.period > 0"), "{e}");
        cfg.controller.period = 0.01;
        cfg.validate().unwrap();
        assert_eq!(cfg.sensors.signals[4].noise, 0.1);
        // The seed alone is no sensor.
        let mut seeded = RunConfig::default();
        seeded.set("sensors.seed", &Value::Int(7)).unwrap();
        seeded.validate().unwrap();
        assert_eq!(seeded.sensors.seed, 7);
        let e = seeded
            .set("sensors.seed", &Value::Int(1 << 40))
            .unwrap_err();
        assert_eq!(e.key, "sensors.seed");
    }

    #[test]
    fn sensor_periods_and_delays_are_whole_controller_samples() {
        let mut cfg = sampled(0.01);
        cfg.set("sensors.wob_delay", &Value::Real(0.03)).unwrap();
        cfg.set("sensors.wob_period", &Value::Real(0.07)).unwrap();
        cfg.set("sensors.top_torque_quantum", &Value::Real(7.3))
            .unwrap();
        cfg.validate().unwrap();
        cfg.set("sensors.wob_delay", &Value::Real(0.015)).unwrap();
        let e = cfg.validate().unwrap_err();
        assert_eq!(e.key, "sensors.wob_delay");
        assert!(
            e.message
                .contains("whole multiple of controller.period = 0.01"),
            "{e}"
        );
        assert_eq!(e.number, Some(0.015));
        let mut cfg = sampled(0.01);
        cfg.set("sensors.table_speed_period", &Value::Real(0.025))
            .unwrap();
        assert_eq!(
            cfg.validate().unwrap_err().key,
            "sensors.table_speed_period"
        );
    }

    #[test]
    fn the_controller_period_reaches_the_model_options() {
        let mut cfg = RunConfig::paper(ControllerKind::LqrObserver);
        assert_eq!(cfg.model_options().controller_period, 0.0);
        cfg.set("controller.period", &Value::Real(0.005)).unwrap();
        cfg.validate().unwrap();
        assert_eq!(cfg.model_options().controller_period, 0.005);
        let e = cfg
            .set("controller.period", &Value::Real(-1.0))
            .unwrap_err();
        assert_eq!(e.key, "controller.period");
    }

    #[test]
    fn the_sensor_keys_are_the_signals_in_their_units() {
        let fields: Vec<&Field> = schema::section_fields("sensors").collect();
        assert_eq!(fields.len(), 4 * SIGNALS.len() + 1);
        for (i, (signal, unit)) in SIGNALS.iter().zip(SIGNAL_UNITS).enumerate() {
            let group = &fields[4 * i..4 * i + 4];
            let names: Vec<&str> = group.iter().map(|f| f.name).collect();
            let want: Vec<String> = ["period", "delay", "noise", "quantum"]
                .iter()
                .map(|q| format!("{signal}_{q}"))
                .collect();
            assert_eq!(names, want);
            let units: Vec<&str> = group.iter().map(|f| f.unit).collect();
            assert_eq!(units, ["s", "s", unit, unit], "{signal}");
            // Each writes its own slot.
            for (q, f) in group.iter().enumerate() {
                let mut cfg = RunConfig::default();
                f.assign(&mut cfg, &Value::Real(0.5)).unwrap();
                let s = cfg.sensors.signals[i];
                assert_eq!(
                    [s.period, s.delay, s.noise, s.quantum][q],
                    0.5,
                    "{}",
                    f.name
                );
                assert_eq!(
                    cfg.sensors.signals.iter().filter(|s| !s.is_ideal()).count(),
                    1
                );
            }
        }
        assert_eq!(fields[4 * SIGNALS.len()].name, "seed");
    }

    #[test]
    fn a_schedule_is_not_a_per_case_override() {
        use crate::batch::Overrides;
        let base = RunConfig::default();
        let e = Overrides::new(&base, vec![("setpoint.omega_d".into(), vec![5.0])]).unwrap_err();
        assert_eq!(e.key, "setpoint.omega_d");
        // A sample period and a sensor setting are numbers and can be swept.
        let sampled = sampled(0.01);
        Overrides::new(
            &sampled,
            vec![
                ("controller.period".into(), vec![0.01, 0.02]),
                ("sensors.wob_noise".into(), vec![0.0, 1e3]),
            ],
        )
        .unwrap();
    }
}
