//! The FMU's variables: the parameters are the schema's keys ([`FIELDS`]), the input is the
//! motor voltage, the outputs are the measurements, r and the event counters. The value
//! reference of a variable is its index in [`variables`]; `modelDescription.xml` and the
//! getters and setters read this one list.

use std::sync::OnceLock;

use drillcore::config::{Field, Kind, Range, FIELDS};

/// Sections whose keys are not parameters of the plant: with V_c an input, the importer is
/// the controller, so the built-in law (`[controller]`) and what it measures (`[sensors]`)
/// have no effect.
pub const CONTROLLER_SECTIONS: [&str; 2] = ["controller", "sensors"];

/// FMI 2.0 base type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaseType {
    /// `<Real>`.
    Real,
    /// `<Integer>`.
    Integer,
    /// `<Boolean>`.
    Boolean,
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
    /// A configuration key (causality `parameter`, variability `fixed`).
    Parameter(&'static Field),
    /// The motor voltage V_c (causality `input`).
    Voltage,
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

/// The motor voltage input, V.
pub const VOLTAGE: &str = "v_c";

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

/// Whether the schema field `f` is a parameter of the FMU: a real, integer or boolean key
/// outside [`CONTROLLER_SECTIONS`] (choices, gain lists and schedules are fixed by the
/// packaged configuration).
pub fn is_parameter(f: &Field) -> bool {
    !CONTROLLER_SECTIONS.contains(&f.section)
        && matches!(
            f.kind,
            Kind::Real { .. } | Kind::Count { .. } | Kind::Flag { .. }
        )
}

/// Every variable in value-reference order: the parameters in schema order, `v_c`, the
/// outputs.
pub fn variables() -> &'static [Variable] {
    static ALL: OnceLock<Vec<Variable>> = OnceLock::new();
    ALL.get_or_init(|| {
        let mut all: Vec<Variable> = FIELDS
            .iter()
            .filter(|f| is_parameter(f))
            .map(|f| Variable {
                // Leaked once per process: the names live as long as the library.
                name: Box::leak(f.key().into_boxed_str()),
                role: Role::Parameter(f),
                base: match f.kind {
                    Kind::Real { .. } => BaseType::Real,
                    Kind::Count { .. } => BaseType::Integer,
                    _ => BaseType::Boolean,
                },
                unit: f.unit,
                description: f.doc,
            })
            .collect();
        all.push(Variable {
            name: VOLTAGE,
            role: Role::Voltage,
            base: BaseType::Real,
            unit: "V",
            description: "motor voltage V_c (start: the open-loop voltage K_m n omega_d)",
        });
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
    fn parameters_are_the_plant_keys_of_the_schema() {
        let params: Vec<&str> = variables()
            .iter()
            .filter(|v| matches!(v.role, Role::Parameter(_)))
            .map(|v| v.name)
            .collect();
        assert!(params.contains(&"params.f_0"));
        assert!(params.contains(&"solver.max_steps"));
        assert!(params.contains(&"model.bit_contact"));
        assert!(!params.iter().any(|k| k.starts_with("controller.")));
        assert!(
            !params.contains(&"wall.model"),
            "a choice is not a parameter"
        );
        let n = FIELDS.iter().filter(|f| is_parameter(f)).count();
        assert_eq!(params.len(), n);
        let mut names: Vec<&str> = variables().iter().map(|v| v.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), variables().len(), "names are unique");
    }
}
