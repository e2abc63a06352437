//! The FMU's variables: the parameters are the schema's keys ([`FIELDS`]) and the drive
//! switch [`EXTERNAL_V_C`], the inputs are the motor voltage and the setpoints, the outputs
//! are the measurements, r and the event counters. The value reference of a variable is its
//! index in [`variables`]; `modelDescription.xml` and the getters and setters read this one
//! list.

use std::sync::OnceLock;

use drillcore::config::{Field, Kind, Range, FIELDS};

/// FMI 2.0 base type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaseType {
    /// `<Real>`.
    Real,
    /// `<Integer>`.
    Integer,
    /// `<Boolean>`.
    Boolean,
    /// `<Enumeration>` of a choice key: item k (1-based) is the k-th allowed name; read and
    /// written with `fmi2GetInteger` / `fmi2SetInteger`.
    Enumeration,
}

impl BaseType {
    /// Whether a getter or setter of type `api` (`Real`, `Integer`, `Boolean`) reaches a
    /// variable of this type (an enumeration goes through the Integer functions).
    pub fn reached_by(self, api: BaseType) -> bool {
        self == api || (self == BaseType::Enumeration && api == BaseType::Integer)
    }
}

/// An input of the plant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Input {
    /// Motor voltage V_c, V (the drive when [`EXTERNAL_V_C`] is true).
    Voltage,
    /// Desired rotary table speed ω_d, rad/s (the built-in laws' setpoint).
    OmegaD,
    /// Applied weight on bit F_0, N (the hook load).
    F0,
}

/// An output of the plant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Output {
    /// Table angle φ_rt, rad.
    TableAngle,
    /// Table speed φ̇_rt, rad/s.
    TableSpeed,
    /// Motor current I, A.
    Current,
    /// Top torque k_T (φ_rt − φ), N m.
    TopTorque,
    /// Bit speed φ̇, rad/s.
    BitSpeed,
    /// WOB F (Eq. 9), N.
    Wob,
    /// Lateral displacement r of the collar centre, m.
    R,
    /// Collar/wall impacts since t = 0.
    Impacts,
    /// Lift-offs of the bit since t = 0.
    LiftOffs,
    /// Touchdowns of the bit since t = 0.
    TouchDowns,
}

/// What a variable is.
#[derive(Clone, Copy)]
pub enum Role {
    /// A scalar configuration key: real, integer, boolean or choice (causality `parameter`,
    /// variability `fixed`).
    Parameter(&'static Field),
    /// Gain K_(i+1) of a gains key (`controller.gains[1]` is K_1).
    Gain(&'static Field, usize),
    /// [`EXTERNAL_V_C`]: which drive sets V_c (a parameter, not a schema key).
    ExternalVoltage,
    /// An input (causality `input`).
    Input(Input),
    /// An output.
    Output(Output),
}

/// One scalar variable.
#[derive(Clone, Copy)]
pub struct Variable {
    /// Its name (a parameter's dotted key, `params.f_0`).
    pub name: &'static str,
    /// Its role.
    pub role: Role,
    /// Its base type.
    pub base: BaseType,
    /// SI unit (empty: dimensionless or a count).
    pub unit: &'static str,
    /// One-line meaning.
    pub description: &'static str,
}

impl Variable {
    /// The allowed interval of a real parameter (FMI's min/max are inclusive; an open bound
    /// is given as its limit and the description says it is open).
    pub fn range(&self) -> Option<Range> {
        match self.role {
            Role::Parameter(Field {
                kind: Kind::Real { range, .. },
                ..
            }) => Some(*range),
            _ => None,
        }
    }
}

/// The parameter choosing the drive: true, V_c is the input [`VOLTAGE`] ([`Drive::Manual`]);
/// false, the configuration's built-in law `controller.kind` ([`Drive::Options`]).
///
/// [`Drive::Manual`]: drillcore::model::Drive::Manual
/// [`Drive::Options`]: drillcore::model::Drive::Options
pub const EXTERNAL_V_C: &str = "external_v_c";

/// The motor voltage input, V.
pub const VOLTAGE: &str = "v_c";

const INPUTS: [(&str, Input, &str, &str); 3] = [
    (
        VOLTAGE,
        Input::Voltage,
        "V",
        "motor voltage V_c, used when external_v_c = true (start: the open-loop voltage K_m n \
         omega_d)",
    ),
    (
        "omega_d",
        Input::OmegaD,
        "rad/s",
        "desired rotary table speed omega_d of the built-in laws (Simulator::set_omega_d when \
         it changes; start: params.omega_d)",
    ),
    (
        "f_0",
        Input::F0,
        "N",
        "applied weight on bit F_0 (Simulator::set_f_0 when it changes; start: params.f_0)",
    ),
];

const OUTPUTS: [(&str, Output, BaseType, &str, &str); 10] = [
    (
        "table_angle",
        Output::TableAngle,
        BaseType::Real,
        "rad",
        "table angle phi_rt",
    ),
    (
        "table_speed",
        Output::TableSpeed,
        BaseType::Real,
        "rad/s",
        "table speed dphi_rt",
    ),
    (
        "current",
        Output::Current,
        BaseType::Real,
        "A",
        "motor current I",
    ),
    (
        "top_torque",
        Output::TopTorque,
        BaseType::Real,
        "N m",
        "top torque k_T (phi_rt - phi)",
    ),
    (
        "bit_speed",
        Output::BitSpeed,
        BaseType::Real,
        "rad/s",
        "bit speed dphi (downhole)",
    ),
    (
        "wob",
        Output::Wob,
        BaseType::Real,
        "N",
        "weight on bit F (Eq. 9, downhole)",
    ),
    (
        "r",
        Output::R,
        BaseType::Real,
        "m",
        "lateral displacement r of the collar centre",
    ),
    (
        "impacts",
        Output::Impacts,
        BaseType::Integer,
        "",
        "collar/wall impacts since the start",
    ),
    (
        "lift_offs",
        Output::LiftOffs,
        BaseType::Integer,
        "",
        "lift-offs of the bit since the start",
    ),
    (
        "touch_downs",
        Output::TouchDowns,
        BaseType::Integer,
        "",
        "touchdowns of the bit since the start",
    ),
];

/// Whether the schema field `f` gives FMU parameters: every key but the setpoint schedules
/// (a list of `[t, value]` pairs is no FMI scalar; the inputs `omega_d` and `f_0` set the
/// setpoints during the run instead).
pub fn is_parameter(f: &Field) -> bool {
    !matches!(f.kind, Kind::Points { .. })
}

/// The FMU parameters of the schema field `f`: one for a scalar key, five for the gains
/// K_1..K_5 (`controller.gains[1]`..`[5]`, FMI's structured names, 1-based as the paper's
/// subscripts and Modelica arrays).
fn parameters_of(f: &'static Field) -> Vec<Variable> {
    // Leaked once per process: the names live as long as the library.
    let leak = |s: String| -> &'static str { Box::leak(s.into_boxed_str()) };
    let scalar = |base| Variable {
        name: leak(f.key()),
        role: Role::Parameter(f),
        base,
        unit: f.unit,
        description: f.doc,
    };
    match f.kind {
        Kind::Real { .. } => vec![scalar(BaseType::Real)],
        Kind::Count { .. } => vec![scalar(BaseType::Integer)],
        Kind::Flag { .. } => vec![scalar(BaseType::Boolean)],
        Kind::Choice { .. } => vec![scalar(BaseType::Enumeration)],
        Kind::Gains { units, .. } => (0..5)
            .map(|i| Variable {
                name: leak(format!("{}[{}]", f.key(), i + 1)),
                role: Role::Gain(f, i),
                base: BaseType::Real,
                unit: units[i],
                description: f.doc,
            })
            .collect(),
        Kind::Points { .. } => Vec::new(),
    }
}

/// Every variable in value-reference order: the schema's parameters in schema order,
/// [`EXTERNAL_V_C`], the inputs `v_c`, `omega_d`, `f_0`, the outputs.
pub fn variables() -> &'static [Variable] {
    static ALL: OnceLock<Vec<Variable>> = OnceLock::new();
    ALL.get_or_init(|| {
        let mut all: Vec<Variable> = FIELDS
            .iter()
            .filter(|f| is_parameter(f))
            .flat_map(parameters_of)
            .collect();
        all.push(Variable {
            name: EXTERNAL_V_C,
            role: Role::ExternalVoltage,
            base: BaseType::Boolean,
            unit: "",
            description: "drive: true = the input v_c is the motor voltage; false = the built-in \
                          law controller.kind (continuous, or sampled per controller.period on \
                          the [sensors]) with the setpoints omega_d and f_0 as inputs",
        });
        all.extend(
            INPUTS
                .iter()
                .map(|&(name, input, unit, description)| Variable {
                    name,
                    role: Role::Input(input),
                    base: BaseType::Real,
                    unit,
                    description,
                }),
        );
        all.extend(
            OUTPUTS
                .iter()
                .map(|&(name, out, base, unit, description)| Variable {
                    name,
                    role: Role::Output(out),
                    base,
                    unit,
                    description,
                }),
        );
        all
    })
}

/// The variable of value reference `vr`, if there is one.
pub fn variable(vr: u32) -> Option<&'static Variable> {
    variables().get(vr as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_are_the_keys_of_the_schema_but_the_schedules() {
        let params: Vec<&str> = variables()
            .iter()
            .filter(|v| matches!(v.role, Role::Parameter(_) | Role::Gain(..)))
            .map(|v| v.name)
            .collect();
        for key in [
            "params.f_0",
            "solver.max_steps",
            "model.bit_contact",
            "controller.kind",
            "controller.gains[1]",
            "controller.gains[5]",
            "sensors.wob_noise",
            "wall.model",
        ] {
            assert!(params.contains(&key), "{key}");
        }
        assert!(!params.contains(&"setpoint.omega_d"));
        assert!(!params.contains(&"controller.gains"));
        let schedules = FIELDS
            .iter()
            .filter(|f| matches!(f.kind, Kind::Points { .. }))
            .count();
        assert_eq!(schedules, 2);
        // Every key but the schedules, the gains as five.
        assert_eq!(params.len(), FIELDS.len() - schedules + 4);
        let mut names: Vec<&str> = variables().iter().map(|v| v.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), variables().len(), "names are unique");
    }
}
