//! `modelDescription.xml` (FMI 2.0, Co-Simulation) of a configuration: the [`variables`]
//! with the configuration's values as the parameters' start values, and its GUID.

use std::collections::BTreeSet;
use std::fmt::Write as _;

use drillcore::config::{Field, Kind, RunConfig, Value, FIELDS};

use crate::variables::{variables, BaseType, Input, Role, Variable};
use crate::{MODEL_IDENTIFIER, VERSION};

/// The GUID of the FMU packaging the configuration file text `config_toml`: a 128-bit
/// FNV-1a hash of this library's version and the text, so `fmi2Instantiate` refuses a
/// `modelDescription.xml` written for another configuration or another build.
pub fn guid(config_toml: &str) -> String {
    let fnv = |basis: u64| {
        VERSION
            .bytes()
            .chain([0])
            .chain(config_toml.bytes())
            .fold(basis, |h, b| {
                (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
            })
    };
    let (a, b) = (fnv(0xcbf2_9ce4_8422_2325), fnv(0x8422_2325_cbf2_9ce4));
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

/// The start value of a variable in `cfg` (`None` for the outputs, which are calculated):
/// a parameter's value in the configuration (a choice as its 1-based item, a gain as its
/// element), `external_v_c` true, for V_c the open-loop voltage K_m n ω_d, for the setpoint
/// inputs `params.omega_d` and `params.f_0`.
pub fn start_value(v: &Variable, cfg: &RunConfig) -> Option<Value> {
    let p = &cfg.params;
    match v.role {
        Role::Parameter(f) => Some(match f.kind {
            Kind::Choice { get, .. } => Value::Int(get(cfg) as i64 + 1),
            _ => f.get(cfg),
        }),
        Role::Gain(
            Field {
                kind: Kind::Gains { get, .. },
                ..
            },
            i,
        ) => Some(Value::Real(get(cfg)[i])),
        Role::Gain(..) => None,
        Role::ExternalVoltage => Some(Value::Bool(true)),
        Role::Input(Input::Voltage) => Some(Value::Real(open_loop_voltage(cfg))),
        Role::Input(Input::OmegaD) => Some(Value::Real(p.omega_d)),
        Role::Input(Input::F0) => Some(Value::Real(p.f_0)),
        Role::Output(_) => None,
    }
}

/// The allowed names of a choice key (the items of its enumeration type), if it is one.
pub fn choice_names(f: &Field) -> Option<&'static [&'static str]> {
    match f.kind {
        Kind::Choice { names, .. } => Some(names),
        _ => None,
    }
}

/// `1 = 'impact', 2 = 'compliant', 3 = 'none'`: the items of a choice key.
pub fn items_text(names: &[&str]) -> String {
    let items: Vec<String> = names
        .iter()
        .enumerate()
        .map(|(k, n)| format!("{} = '{n}'", k + 1))
        .collect();
    items.join(", ")
}

/// V_c = K_m n ω_d, the open-loop law of the configuration.
pub fn open_loop_voltage(cfg: &RunConfig) -> f64 {
    cfg.params.k_m * cfg.params.n * cfg.params.omega_d
}

/// `modelDescription.xml` for the configuration `cfg` read from the text `config_toml`. An
/// integer parameter beyond the 32-bit `fmi2Integer` is an error naming the key.
pub fn model_description(cfg: &RunConfig, config_toml: &str) -> Result<String, String> {
    let vars = variables();
    let mut x = String::with_capacity(64 * 1024);
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        x,
        "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"drillstring\" guid=\"{}\" \
         description=\"{}\" generationTool=\"drillcore-fmu {VERSION}\" \
         variableNamingConvention=\"structured\" numberOfEventIndicators=\"0\">",
        guid(config_toml),
        escape(
            "Coupled axial-lateral-torsional drillstring vibrations with bit/formation and \
             collar/wall impacts (drillcore); input: the motor voltage v_c"
        ),
    );
    let _ = writeln!(
        x,
        "  <CoSimulation modelIdentifier=\"{MODEL_IDENTIFIER}\" \
         canHandleVariableCommunicationStepSize=\"true\" canInterpolateInputs=\"false\" \
         maxOutputDerivativeOrder=\"0\" canRunAsynchronuously=\"false\" \
         canBeInstantiatedOnlyOncePerProcess=\"false\" \
         canNotUseMemoryManagementFunctions=\"true\" canGetAndSetFMUstate=\"false\" \
         canSerializeFMUstate=\"false\" providesDirectionalDerivative=\"false\"/>"
    );
    let units: BTreeSet<&str> = vars
        .iter()
        .map(|v| v.unit)
        .filter(|u| !u.is_empty())
        .collect();
    x.push_str("  <UnitDefinitions>\n");
    for u in units {
        let _ = writeln!(x, "    <Unit name=\"{}\"/>", escape(u));
    }
    x.push_str("  </UnitDefinitions>\n");
    // One enumeration type per choice key, named by the key, its items the allowed names.
    x.push_str("  <TypeDefinitions>\n");
    for f in FIELDS.iter() {
        if let Some(names) = choice_names(f) {
            let _ = writeln!(x, "    <SimpleType name=\"{}\">", escape(&f.key()));
            x.push_str("      <Enumeration>\n");
            for (k, n) in names.iter().enumerate() {
                let _ = writeln!(
                    x,
                    "        <Item name=\"{}\" value=\"{}\"/>",
                    escape(n),
                    k + 1
                );
            }
            x.push_str("      </Enumeration>\n");
            x.push_str("    </SimpleType>\n");
        }
    }
    x.push_str("  </TypeDefinitions>\n");
    x.push_str("  <LogCategories>\n");
    for (name, doc) in crate::instance::LOG_CATEGORIES {
        let _ = writeln!(
            x,
            "    <Category name=\"{name}\" description=\"{}\"/>",
            escape(doc)
        );
    }
    x.push_str("  </LogCategories>\n");
    let _ = writeln!(
        x,
        "  <DefaultExperiment startTime=\"0.0\" stopTime=\"{:?}\" tolerance=\"{:?}\" \
         stepSize=\"{:?}\"/>",
        cfg.run.t_end, cfg.solver.rtol, cfg.run.dt
    );
    x.push_str("  <ModelVariables>\n");
    for (vr, v) in vars.iter().enumerate() {
        scalar_variable(&mut x, vr, v, cfg)?;
    }
    x.push_str("  </ModelVariables>\n");
    x.push_str("  <ModelStructure>\n");
    let outputs: Vec<usize> = (0..vars.len())
        .filter(|&i| matches!(vars[i].role, Role::Output(_)))
        .collect();
    for section in ["Outputs", "InitialUnknowns"] {
        let _ = writeln!(x, "    <{section}>");
        for i in &outputs {
            let _ = writeln!(x, "      <Unknown index=\"{}\"/>", i + 1);
        }
        let _ = writeln!(x, "    </{section}>");
    }
    x.push_str("  </ModelStructure>\n");
    x.push_str("</fmiModelDescription>\n");
    Ok(x)
}

fn scalar_variable(x: &mut String, vr: usize, v: &Variable, cfg: &RunConfig) -> Result<(), String> {
    const PARAMETER: &str = "causality=\"parameter\" variability=\"fixed\" initial=\"exact\"";
    let (causality, variability, description) = match v.role {
        Role::Parameter(f) => (
            PARAMETER,
            "",
            match choice_names(f) {
                Some(names) => format!(
                    "{}: {}; allowed {} (enumeration items {})",
                    f.symbol,
                    f.doc,
                    f.allowed(),
                    items_text(names)
                ),
                None => format!("{}: {}; allowed {}", f.symbol, f.doc, f.allowed()),
            },
        ),
        Role::Gain(_, i) => (
            PARAMETER,
            "",
            format!(
                "K_{}: {}; allowed any finite value (in {})",
                i + 1,
                v.description,
                v.unit
            ),
        ),
        Role::ExternalVoltage => (PARAMETER, "", v.description.to_string()),
        Role::Input(_) => (
            "causality=\"input\"",
            " variability=\"continuous\"",
            v.description.to_string(),
        ),
        Role::Output(_) => (
            "causality=\"output\"",
            match v.base {
                BaseType::Real => " variability=\"continuous\"",
                _ => " variability=\"discrete\"",
            },
            v.description.to_string(),
        ),
    };
    let _ = writeln!(
        x,
        "    <ScalarVariable name=\"{}\" valueReference=\"{vr}\" {causality}{variability} \
         description=\"{}\">",
        escape(v.name),
        escape(&description)
    );
    let mut attrs = String::new();
    if !v.unit.is_empty() {
        let _ = write!(attrs, " unit=\"{}\"", escape(v.unit));
    }
    if let Some(r) = v.range() {
        if let Some(lo) = r.lo {
            let _ = write!(attrs, " min=\"{lo:?}\"");
        }
        if let Some(hi) = r.hi {
            let _ = write!(attrs, " max=\"{hi:?}\"");
        }
    }
    if let Role::Parameter(f) = v.role {
        if let Kind::Count { lo, hi, .. } = f.kind {
            let _ = write!(
                attrs,
                " min=\"{}\" max=\"{}\"",
                lo,
                hi.min(i32::MAX as usize)
            );
        }
    }
    match start_value(v, cfg) {
        Some(Value::Real(s)) => {
            let _ = write!(attrs, " start=\"{s:?}\"");
        }
        Some(Value::Int(n)) => {
            if i32::try_from(n).is_err() {
                return Err(format!(
                    "{} = {n} does not fit a 32-bit FMI Integer parameter",
                    v.name
                ));
            }
            let _ = write!(attrs, " start=\"{n}\"");
        }
        Some(Value::Bool(b)) => {
            let _ = write!(attrs, " start=\"{b}\"");
        }
        Some(other) => {
            return Err(format!("{} has no scalar value: {}", v.name, other.repr()));
        }
        None => {}
    }
    let tag = match v.base {
        BaseType::Real => "Real",
        BaseType::Integer => "Integer",
        BaseType::Boolean => "Boolean",
        BaseType::Enumeration => {
            attrs.insert_str(0, &format!(" declaredType=\"{}\"", escape(v.name)));
            "Enumeration"
        }
    };
    let _ = writeln!(x, "      <{tag}{attrs}/>");
    x.push_str("    </ScalarVariable>\n");
    Ok(())
}

/// `text` as an XML attribute value.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            _ => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guid_depends_on_the_configuration() {
        let a = guid("[params]\nf_0 = 100e3\n");
        assert_eq!(a, guid("[params]\nf_0 = 100e3\n"));
        assert_ne!(a, guid("[params]\nf_0 = 120e3\n"));
        assert_eq!(a.len(), 38);
    }

    #[test]
    fn start_values_are_the_configuration() {
        let mut cfg = RunConfig::default();
        cfg.params.f_0 = 123e3;
        let xml = model_description(&cfg, "").unwrap();
        let line = xml
            .lines()
            .skip_while(|l| !l.contains("name=\"params.f_0\""))
            .nth(1)
            .unwrap();
        assert!(line.contains("start=\"123000.0\""), "{line}");
        assert!(
            line.contains("unit=\"N\"") && line.contains("min=\"1000.0\""),
            "{line}"
        );
        assert!(xml.contains("name=\"v_c\""));
        // K_m n omega_d of Table 1: 6 * 7.2 * 11.6 V.
        assert!(xml.contains(&format!("start=\"{:?}\"", 6.0 * 7.2 * 11.6)));
    }

    #[test]
    fn choices_are_enumerations_and_gains_five_reals() {
        let xml = model_description(&RunConfig::default(), "").unwrap();
        let after = |name: &str| {
            xml.lines()
                .skip_while(|l| !l.contains(&format!("<ScalarVariable name=\"{name}\"")))
                .take(2)
                .collect::<String>()
        };
        let kind = after("controller.kind");
        assert!(
            kind.contains("<Enumeration declaredType=\"controller.kind\" start=\"1\"/>")
                && kind.contains("2 = &apos;lqr&apos;"),
            "{kind}"
        );
        assert!(xml.contains("<Item name=\"torque_feedback\" value=\"5\"/>"));
        let k5 = after("controller.gains[5]");
        assert!(
            k5.contains("K_5") && k5.contains("unit=\"V/A\"") && k5.contains("start=\"0.013\""),
            "{k5}"
        );
        assert!(!xml.contains("name=\"setpoint.omega_d\""));
    }

    #[test]
    fn escapes_attributes() {
        assert_eq!(
            escape("d_i (< d_o) & 'x'"),
            "d_i (&lt; d_o) &amp; &apos;x&apos;"
        );
    }
}
