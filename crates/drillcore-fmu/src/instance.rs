//! One FMU instance: the FMI 2.0 Co-Simulation state machine over a [`Simulator`], in safe
//! Rust. Every call checks the state it is allowed in; an error is a message naming what was
//! wrong (the parameter's key, the function and the state), which the C entry points log and
//! turn into `fmi2Error` (the instance then accepts only getters, `fmi2Reset` and
//! `fmi2FreeInstance`).

use drillcore::config::{RunConfig, Value};
use drillcore::model::Simulator;

use crate::description::{choice_names, items_text, start_value};
use crate::plant::{simulator, Law};
use crate::variables::{variable, variables, BaseType, Input, Output, Role, Variable};

/// The log categories of `modelDescription.xml` (name, meaning).
pub const LOG_CATEGORIES: [(&str, &str); 2] = [
    (
        "logStatusError",
        "errors: rejected parameters, wrong call order, failed steps",
    ),
    ("logStatusWarning", "warnings"),
];

/// The FMI 2.0 Co-Simulation states (FMI 2.0.4, section 4.2.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// After `fmi2Instantiate` or `fmi2Reset`: parameters and inputs may be set.
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    Initialization,
    /// Initialised: `fmi2DoStep`, inputs and outputs.
    StepComplete,
    /// After `fmi2Terminate`.
    Terminated,
    /// After an error: getters, `fmi2Reset` and `fmi2FreeInstance` only.
    Error,
}

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Mode::Instantiated => "instantiated",
            Mode::Initialization => "initialization mode",
            Mode::StepComplete => "step complete (initialised)",
            Mode::Terminated => "terminated",
            Mode::Error => "error",
        }
    }
}

/// An FMU instance.
pub struct Instance {
    /// The instance name given to `fmi2Instantiate`.
    pub name: String,
    /// Whether `fmi2Instantiate` or `fmi2SetDebugLogging` turned logging on (errors are
    /// always logged).
    pub logging_on: bool,
    mode: Mode,
    /// The packaged configuration (`resources/config.toml`).
    base: RunConfig,
    /// Current value of each parameter and of the input, by value reference (outputs unused).
    values: Vec<Value>,
    start_time: f64,
    stop_time: Option<f64>,
    sim: Option<Simulator>,
    /// The inputs the plant holds, by [`INPUTS`] order: V_c, ω_d, F_0.
    applied: [f64; 3],
}

/// The inputs in the order of [`Instance`]'s held values.
const INPUTS: [Input; 3] = [Input::Voltage, Input::OmegaD, Input::F0];

type Outcome<T = ()> = Result<T, String>;

impl Instance {
    /// A new instance of the configuration `base`, its parameters at their start values.
    pub fn new(name: &str, base: RunConfig, logging_on: bool) -> Self {
        let values = start_values(&base);
        Self {
            name: name.to_string(),
            logging_on,
            mode: Mode::Instantiated,
            base,
            values,
            start_time: 0.0,
            stop_time: None,
            sim: None,
            applied: [f64::NAN; 3],
        }
    }

    /// The current state.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Marks the instance failed (after any error).
    pub fn fail(&mut self) {
        self.mode = Mode::Error;
    }

    fn require(&self, function: &str, allowed: &[Mode]) -> Outcome {
        if allowed.contains(&self.mode) {
            return Ok(());
        }
        let names: Vec<&str> = allowed.iter().map(|m| m.name()).collect();
        Err(format!(
            "{function} is not allowed in the state '{}' (only in: {})",
            self.mode.name(),
            names.join(", ")
        ))
    }

    /// `fmi2SetupExperiment`: the start time, and the stop time as `run.t_end` (relative to
    /// the start) when defined. The tolerance is not used: the plant integrates with the
    /// parameters `solver.rtol` and `solver.atol`.
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Outcome {
        self.require("fmi2SetupExperiment", &[Mode::Instantiated])?;
        if !start.is_finite() {
            return Err(format!(
                "fmi2SetupExperiment: startTime = {start} must be finite"
            ));
        }
        if let Some(s) = stop {
            if !(s.is_finite() && s > start) {
                return Err(format!(
                    "fmi2SetupExperiment: stopTime = {s} must be finite and after startTime = \
                     {start}"
                ));
            }
        }
        self.start_time = start;
        self.stop_time = stop;
        Ok(())
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization(&mut self) -> Outcome {
        self.require("fmi2EnterInitializationMode", &[Mode::Instantiated])?;
        self.mode = Mode::Initialization;
        Ok(())
    }

    /// `fmi2ExitInitializationMode`: the parameters are checked (the error names the first
    /// bad key) and the plant is built at the start time.
    pub fn exit_initialization(&mut self) -> Outcome {
        self.require("fmi2ExitInitializationMode", &[Mode::Initialization])?;
        self.build()?;
        self.mode = Mode::StepComplete;
        Ok(())
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Outcome {
        self.require("fmi2Terminate", &[Mode::StepComplete])?;
        self.mode = Mode::Terminated;
        Ok(())
    }

    /// `fmi2Reset`: back to the state after `fmi2Instantiate`, parameters at their start values.
    pub fn reset(&mut self) {
        *self = Self::new(&self.name, self.base, self.logging_on);
    }

    /// The configuration the parameters describe: the packaged one with every key whose
    /// parameters differ from it set through [`RunConfig::set`] in schema order (so a key the
    /// configuration does not use, or a value out of range, is rejected naming it; a choice's
    /// item becomes its name, the five gains one list), the stop time as `run.t_end`, then
    /// [`RunConfig::validate`].
    pub fn config(&self) -> Outcome<RunConfig> {
        let mut cfg = self.base;
        let vars = variables();
        for (vr, (v, value)) in vars.iter().zip(&self.values).enumerate() {
            let changed = |range: std::ops::RangeInclusive<usize>| {
                range
                    .into_iter()
                    .any(|k| start_value(&vars[k], &self.base).as_ref() != Some(&self.values[k]))
            };
            match v.role {
                Role::Parameter(f) if changed(vr..=vr) => {
                    let value = match (choice_names(f), value) {
                        (Some(names), &Value::Int(k)) => {
                            let name = usize::try_from(k - 1)
                                .ok()
                                .and_then(|i| names.get(i))
                                .ok_or_else(|| {
                                    format!(
                                        "{} = {k} is not an item of its enumeration: allowed \
                                         {}",
                                        v.name,
                                        items_text(names)
                                    )
                                })?;
                            Value::Text(name.to_string())
                        }
                        _ => value.clone(),
                    };
                    cfg.set(v.name, &value).map_err(|e| e.message)?;
                }
                // The last gain sets the list of five when any of them changed.
                Role::Gain(f, 4) if changed(vr - 4..=vr) => {
                    let gains = self.values[vr - 4..=vr].to_vec();
                    cfg.set(&f.key(), &Value::List(gains))
                        .map_err(|e| e.message)?;
                }
                _ => {}
            }
        }
        if let Some(stop) = self.stop_time {
            let t_end = stop - self.start_time;
            cfg.set("run.t_end", &Value::Real(t_end)).map_err(|e| {
                format!(
                    "the stop time {stop} s (startTime {} s): {}",
                    self.start_time, e.message
                )
            })?;
        }
        cfg.validate().map_err(|e| e.message)?;
        Ok(cfg)
    }

    /// The plant of the current parameters, closed by the input V_c (`external_v_c`) or the
    /// built-in law. The setpoints it holds are the configuration's; the inputs ω_d and F_0
    /// count as applied at their start values.
    fn build(&mut self) -> Outcome {
        if self.sim.is_none() {
            let cfg = self.config()?;
            let v_c = self.input(Input::Voltage);
            let law = if self.external_v_c() {
                Law::External(v_c)
            } else {
                Law::BuiltIn
            };
            let sim = simulator(&cfg, law)?;
            let start = |input| {
                let v = input_variable(input);
                match start_value(v, &self.base) {
                    Some(Value::Real(x)) => x,
                    _ => unreachable!("inputs are real"),
                }
            };
            self.applied = [v_c, start(Input::OmegaD), start(Input::F0)];
            self.sim = Some(sim);
        }
        Ok(())
    }

    fn input(&self, input: Input) -> f64 {
        let vr = variables()
            .iter()
            .position(|v| matches!(v.role, Role::Input(i) if i == input))
            .expect("every input is a variable");
        match self.values[vr] {
            Value::Real(v) => v,
            _ => unreachable!("inputs are real"),
        }
    }

    fn external_v_c(&self) -> bool {
        let vr = variables()
            .iter()
            .position(|v| matches!(v.role, Role::ExternalVoltage))
            .expect("external_v_c is a variable");
        matches!(self.values[vr], Value::Bool(true))
    }

    fn lookup(&self, function: &str, vr: u32, base: BaseType) -> Outcome<&'static Variable> {
        let v = variable(vr).ok_or_else(|| {
            format!(
                "{function}: no variable has value reference {vr} (0..{})",
                variables().len()
            )
        })?;
        if !v.base.reached_by(base) {
            return Err(format!(
                "{function}: value reference {vr} is {} of type {:?}, not {base:?}",
                v.name, v.base
            ));
        }
        Ok(v)
    }

    /// The value of variable `vr` (an output is computed at the current time; in
    /// initialization mode from a plant built of the current parameters).
    fn get(&mut self, function: &str, vr: u32, base: BaseType) -> Outcome<Value> {
        self.require(
            function,
            &[
                Mode::Initialization,
                Mode::StepComplete,
                Mode::Terminated,
                Mode::Error,
            ],
        )?;
        let v = self.lookup(function, vr, base)?;
        let Role::Output(out) = v.role else {
            return Ok(self.values[vr as usize].clone());
        };
        if self.sim.is_none() {
            if self.mode != Mode::Initialization {
                return Err(format!(
                    "{function}: {} has no value: the plant was never built",
                    v.name
                ));
            }
            self.build()?;
        }
        Ok(output(self.sim.as_ref().expect("built above"), out))
    }

    /// `fmi2GetReal` of one variable.
    pub fn get_real(&mut self, vr: u32) -> Outcome<f64> {
        match self.get("fmi2GetReal", vr, BaseType::Real)? {
            Value::Real(x) => Ok(x),
            _ => unreachable!("real variables hold reals"),
        }
    }

    /// `fmi2GetInteger` of one variable.
    pub fn get_integer(&mut self, vr: u32) -> Outcome<i32> {
        match self.get("fmi2GetInteger", vr, BaseType::Integer)? {
            Value::Int(n) => i32::try_from(n)
                .map_err(|_| format!("fmi2GetInteger: {n} exceeds a 32-bit fmi2Integer")),
            _ => unreachable!("integer variables hold integers"),
        }
    }

    /// `fmi2GetBoolean` of one variable.
    pub fn get_boolean(&mut self, vr: u32) -> Outcome<bool> {
        match self.get("fmi2GetBoolean", vr, BaseType::Boolean)? {
            Value::Bool(b) => Ok(b),
            _ => unreachable!("boolean variables hold booleans"),
        }
    }

    /// Sets a parameter (before `fmi2ExitInitializationMode`; checked there) or the input
    /// (any time before `fmi2Terminate`; it must be finite).
    fn set(&mut self, function: &str, vr: u32, base: BaseType, value: Value) -> Outcome {
        let v = self.lookup(function, vr, base)?;
        match v.role {
            Role::Parameter(_) | Role::Gain(..) | Role::ExternalVoltage => {
                self.require(function, &[Mode::Instantiated, Mode::Initialization])
                    .map_err(|e| format!("{e}: {} is a fixed parameter", v.name))?;
                self.sim = None;
            }
            Role::Input(_) => {
                self.require(
                    function,
                    &[Mode::Instantiated, Mode::Initialization, Mode::StepComplete],
                )?;
                let Value::Real(x) = value else {
                    unreachable!("inputs are real")
                };
                if !x.is_finite() {
                    return Err(format!(
                        "{function}: {} = {x} is not allowed: the input must be finite ({})",
                        v.name, v.unit
                    ));
                }
            }
            Role::Output(_) => {
                return Err(format!(
                    "{function}: {} is an output and cannot be set",
                    v.name
                ));
            }
        }
        self.values[vr as usize] = value;
        Ok(())
    }

    /// `fmi2SetReal` of one variable.
    pub fn set_real(&mut self, vr: u32, x: f64) -> Outcome {
        self.set("fmi2SetReal", vr, BaseType::Real, Value::Real(x))
    }

    /// `fmi2SetInteger` of one variable.
    pub fn set_integer(&mut self, vr: u32, n: i32) -> Outcome {
        self.set(
            "fmi2SetInteger",
            vr,
            BaseType::Integer,
            Value::Int(n.into()),
        )
    }

    /// `fmi2SetBoolean` of one variable.
    pub fn set_boolean(&mut self, vr: u32, b: bool) -> Outcome {
        self.set("fmi2SetBoolean", vr, BaseType::Boolean, Value::Bool(b))
    }

    /// `fmi2DoStep`: applies each input that changed since it was last applied
    /// ([`Simulator::set_voltage`] when `external_v_c`, else V_c is not used;
    /// [`Simulator::set_omega_d`], [`Simulator::set_f_0`]) and advances the plant, with its
    /// events and jumps, to t + h.
    pub fn do_step(&mut self, t: f64, h: f64) -> Outcome {
        self.require("fmi2DoStep", &[Mode::StepComplete])?;
        let start = self.start_time;
        let inputs = INPUTS.map(|i| self.input(i));
        let external = self.external_v_c();
        let sim = self
            .sim
            .as_mut()
            .expect("built at fmi2ExitInitializationMode");
        let now = start + sim.t();
        if !(h.is_finite() && h > 0.0) {
            return Err(format!(
                "fmi2DoStep: communicationStepSize = {h} must be > 0 and finite"
            ));
        }
        if !(t.is_finite() && (t - now).abs() <= 1e-9 * now.abs().max(1.0)) {
            return Err(format!(
                "fmi2DoStep: currentCommunicationPoint = {t} s is not the FMU's time {now} s"
            ));
        }
        for (k, (&input, x)) in INPUTS.iter().zip(inputs).enumerate() {
            if x.to_bits() == self.applied[k].to_bits() {
                continue;
            }
            match input {
                Input::Voltage if !external => continue,
                Input::Voltage => sim.set_voltage(x),
                Input::OmegaD => sim.set_omega_d(x),
                Input::F0 => sim.set_f_0(x),
            }
            .map_err(|e| {
                let name = input_variable(input).name;
                format!("fmi2DoStep at t = {t} s: the input {name} = {x}: {e}")
            })?;
            self.applied[k] = x;
        }
        sim.advance_to(t + h - start)
            .map_err(|e| format!("fmi2DoStep from t = {t} s: {e}"))
    }

    /// `fmi2GetRealStatus(fmi2LastSuccessfulTime)`: the time the plant has reached.
    pub fn last_successful_time(&self) -> Outcome<f64> {
        match &self.sim {
            Some(sim) => Ok(self.start_time + sim.t()),
            None => Err("fmi2GetRealStatus: the plant was never built".into()),
        }
    }
}

/// The variable of the input `input`.
fn input_variable(input: Input) -> &'static Variable {
    variables()
        .iter()
        .find(|v| matches!(v.role, Role::Input(i) if i == input))
        .expect("every input is a variable")
}

/// The start value of every parameter and input in `cfg`, by value reference.
fn start_values(cfg: &RunConfig) -> Vec<Value> {
    variables()
        .iter()
        .map(|v| start_value(v, cfg).unwrap_or(Value::Real(f64::NAN)))
        .collect()
}

/// The output `out` of the plant now.
fn output(sim: &Simulator, out: Output) -> Value {
    let m = sim.measurement();
    let counts = sim.system().counts;
    let count = |n: usize| Value::Int(n as i64);
    match out {
        Output::TableAngle => Value::Real(m.table_angle),
        Output::TableSpeed => Value::Real(m.table_speed),
        Output::Current => Value::Real(m.current),
        Output::TopTorque => Value::Real(m.top_torque),
        Output::BitSpeed => Value::Real(m.bit_speed),
        Output::Wob => Value::Real(m.wob),
        Output::R => Value::Real(sim.state()[0]),
        Output::Impacts => count(counts.impacts),
        Output::LiftOffs => count(counts.lift_offs),
        Output::TouchDowns => count(counts.touch_downs),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vr(name: &str) -> u32 {
        variables().iter().position(|v| v.name == name).unwrap() as u32
    }

    fn short() -> Instance {
        let mut cfg = RunConfig::default();
        cfg.run.t_end = 0.05;
        Instance::new("plant", cfg, false)
    }

    #[test]
    fn steps_match_the_simulator_with_the_same_voltage() {
        let mut inst = short();
        inst.setup_experiment(0.0, None).unwrap();
        inst.enter_initialization().unwrap();
        inst.exit_initialization().unwrap();
        let cfg = inst.config().unwrap();
        let v = crate::description::open_loop_voltage(&cfg);
        let mut sim = simulator(&cfg, Law::External(v)).unwrap();
        for k in 0..10 {
            let t = k as f64 * 1e-3;
            inst.do_step(t, 1e-3).unwrap();
            sim.advance_to(t + 1e-3).unwrap();
        }
        let bit = inst.get_real(vr("bit_speed")).unwrap();
        assert_eq!(bit.to_bits(), sim.measurement().bit_speed.to_bits());
        assert!(bit > 0.0);
    }

    #[test]
    fn bad_parameters_are_rejected_at_exit_initialization_naming_the_key() {
        for (key, x, words) in [
            ("params.k_c", f64::NAN, "params.k_c"),
            ("params.omega_d", 110.0, "rpm"),
            ("params.f_0", 100.0, "kN"),
        ] {
            let mut inst = short();
            inst.set_real(vr(key), x).unwrap();
            inst.enter_initialization().unwrap();
            let err = inst.exit_initialization().unwrap_err();
            assert!(err.contains(key) && err.contains(words), "{err}");
        }
        // A key the configuration does not use.
        let mut inst = short();
        inst.set_real(vr("model.friction_arm"), 0.1).unwrap();
        inst.enter_initialization().unwrap();
        let err = inst.exit_initialization().unwrap_err();
        assert!(
            err.contains("friction_arm") && err.contains("'arm'"),
            "{err}"
        );
    }

    #[test]
    fn built_in_law_with_an_omega_d_step_matches_the_simulator() {
        let mut inst = short();
        inst.set_boolean(vr("external_v_c"), false).unwrap();
        inst.set_integer(vr("controller.kind"), 2).unwrap(); // 'lqr'
        inst.set_real(vr("v_c"), 0.0).unwrap(); // not used by the built-in law
        inst.enter_initialization().unwrap();
        inst.exit_initialization().unwrap();
        let cfg = inst.config().unwrap();
        assert_eq!(cfg.controller.kind, drillcore::config::ControllerKind::Lqr);
        let mut sim = simulator(&cfg, Law::BuiltIn).unwrap();
        for k in 0..10 {
            let t = k as f64 * 1e-3;
            if k == 5 {
                inst.set_real(vr("omega_d"), 9.0).unwrap();
                sim.set_omega_d(9.0).unwrap();
            }
            inst.do_step(t, 1e-3).unwrap();
            sim.advance_to(t + 1e-3).unwrap();
        }
        let bit = inst.get_real(vr("table_speed")).unwrap();
        assert_eq!(bit.to_bits(), sim.measurement().table_speed.to_bits());
        // Not the run without the step.
        let mut plain = simulator(&cfg, Law::BuiltIn).unwrap();
        plain.advance_to(0.01).unwrap();
        assert_ne!(bit, plain.measurement().table_speed);
    }

    #[test]
    fn f_0_input_acts_with_the_external_voltage() {
        let mut inst = short();
        inst.enter_initialization().unwrap();
        inst.exit_initialization().unwrap();
        let cfg = inst.config().unwrap();
        let v = crate::description::open_loop_voltage(&cfg);
        let mut sim = simulator(&cfg, Law::External(v)).unwrap();
        for k in 0..10 {
            let t = k as f64 * 1e-3;
            if k == 5 {
                inst.set_real(vr("f_0"), 1.2e5).unwrap();
                sim.set_f_0(1.2e5).unwrap();
            }
            inst.do_step(t, 1e-3).unwrap();
            sim.advance_to(t + 1e-3).unwrap();
        }
        let wob = inst.get_real(vr("wob")).unwrap();
        assert_eq!(wob.to_bits(), sim.measurement().wob.to_bits());
        let mut plain = simulator(&cfg, Law::External(v)).unwrap();
        plain.advance_to(0.01).unwrap();
        assert_ne!(wob, plain.measurement().wob);
    }

    #[test]
    fn choices_and_gains_are_checked_at_exit_initialization() {
        let mut inst = short();
        inst.set_integer(vr("wall.model"), 4).unwrap();
        inst.enter_initialization().unwrap();
        let err = inst.exit_initialization().unwrap_err();
        assert!(
            err.contains("wall.model = 4") && err.contains("3 = 'none'"),
            "{err}"
        );
        let mut inst = short();
        inst.set_real(vr("controller.gains[2]"), 1.0).unwrap();
        inst.enter_initialization().unwrap();
        let err = inst.exit_initialization().unwrap_err();
        assert!(err.contains("gains") && err.contains("open_loop"), "{err}");
        let mut inst = short();
        inst.set_boolean(vr("external_v_c"), false).unwrap();
        inst.set_integer(vr("controller.kind"), 3).unwrap(); // 'lqr_observer'
        inst.enter_initialization().unwrap();
        let err = inst.exit_initialization().unwrap_err();
        assert!(err.contains("controller.kind = 'lqr_observer'"), "{err}");
    }

    #[test]
    fn wrong_call_order_is_an_error() {
        let mut inst = short();
        let err = inst.do_step(0.0, 1e-3).unwrap_err();
        assert!(
            err.contains("fmi2DoStep") && err.contains("instantiated"),
            "{err}"
        );
        assert!(inst.exit_initialization().is_err());
        assert!(inst.get_real(vr("wob")).is_err());
        inst.enter_initialization().unwrap();
        // Outputs in initialization mode come from the current parameters.
        assert!(inst.get_real(vr("wob")).unwrap() > 0.0);
        inst.exit_initialization().unwrap();
        let err = inst.set_real(vr("params.f_0"), 1.2e5).unwrap_err();
        assert!(err.contains("params.f_0") && err.contains("fixed"), "{err}");
        assert!(inst
            .set_real(vr("wob"), 1.0)
            .unwrap_err()
            .contains("output"));
        assert!(inst
            .set_real(vr("v_c"), f64::INFINITY)
            .unwrap_err()
            .contains("finite"));
        assert!(inst.get_real(9999).unwrap_err().contains("9999"));
        assert!(inst.get_integer(vr("wob")).unwrap_err().contains("Real"));
        let err = inst.do_step(0.5, 1e-3).unwrap_err();
        assert!(err.contains("currentCommunicationPoint"), "{err}");
        assert!(inst.do_step(0.0, 1.0).unwrap_err().contains("t_end"));
    }

    #[test]
    fn stop_time_is_the_end_of_the_run() {
        let mut inst = short();
        inst.setup_experiment(1.0, Some(1.2)).unwrap();
        let cfg = inst.config().unwrap();
        assert!((cfg.run.t_end - 0.2).abs() < 1e-12);
        inst.enter_initialization().unwrap();
        inst.exit_initialization().unwrap();
        inst.do_step(1.0, 0.1).unwrap();
        assert!((inst.last_successful_time().unwrap() - 1.1).abs() < 1e-12);
    }
}
