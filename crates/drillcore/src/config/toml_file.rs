//! Reading a configuration from TOML text (cargo feature `toml`), through the same checks as
//! every other way in ([`RunConfig::from_table`]), and writing one ([`RunConfig::to_toml_string`]).

use super::{ConfigError, RunConfig, Value};

/// Deepest nesting of tables and arrays accepted in a configuration file.
const MAX_DEPTH: usize = 16;

impl RunConfig {
    /// Parses and validates a configuration file's text (the layout of `examples/*.toml`).
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            let detail = e.message().to_string();
            ConfigError::value("", format!("not valid TOML: {detail}"), "a TOML document")
        })?;
        let entries = table
            .into_iter()
            .map(|(k, v)| Ok((k, convert(v, 1)?)))
            .collect::<Result<Vec<_>, ConfigError>>()?;
        Self::from_table(&entries)
    }

    /// Reads and validates a configuration file.
    pub fn from_toml_file(path: &std::path::Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            ConfigError::value(
                "",
                format!("cannot read configuration {}: {e}", path.display()),
                "a readable UTF-8 file",
            )
        })?;
        Self::from_toml_str(&text).map_err(|mut e| {
            e.message = format!("{}: {}", path.display(), e.message);
            e
        })
    }

    /// The configuration as TOML text: one table per section with the keys the configuration
    /// uses ([`RunConfig::to_table`]), so [`RunConfig::from_toml_str`] reads back an identical
    /// configuration.
    ///
    /// ```
    /// use drillcore::config::{ControllerKind, RunConfig, Value};
    ///
    /// let mut cfg = RunConfig::paper(ControllerKind::Pi);
    /// cfg.set("setpoint.omega_d", &Value::List(vec![
    ///     Value::List(vec![Value::Real(0.0), Value::Real(2.0)]),
    ///     Value::List(vec![Value::Real(10.0), Value::Real(11.6)]),
    /// ])).unwrap();
    /// let text = cfg.to_toml_string();
    /// assert!(text.contains("[controller]") && text.contains("kind = \"pi\""));
    /// assert_eq!(RunConfig::from_toml_str(&text).unwrap(), cfg);
    /// ```
    pub fn to_toml_string(&self) -> String {
        let mut doc = toml::Table::new();
        for (section, value) in self.to_table() {
            doc.insert(section, to_toml(value));
        }
        doc.to_string()
    }
}

/// A checked configuration value as TOML (the values of [`RunConfig::to_table`] are all
/// representable: TOML has inf and nan too).
fn to_toml(v: Value) -> toml::Value {
    match v {
        Value::Bool(b) => toml::Value::Boolean(b),
        Value::Int(i) => toml::Value::Integer(i),
        Value::Real(x) => toml::Value::Float(x),
        Value::Text(s) => toml::Value::String(s),
        Value::List(items) => toml::Value::Array(items.into_iter().map(to_toml).collect()),
        Value::Table(entries) => {
            toml::Value::Table(entries.into_iter().map(|(k, x)| (k, to_toml(x))).collect())
        }
        Value::Other { repr, .. } => toml::Value::String(repr),
    }
}

fn convert(v: toml::Value, depth: usize) -> Result<Value, ConfigError> {
    if depth > MAX_DEPTH {
        return Err(ConfigError::value(
            "",
            format!("tables or arrays nested deeper than {MAX_DEPTH}"),
            "a configuration file",
        ));
    }
    Ok(match v {
        toml::Value::String(s) => Value::Text(s),
        toml::Value::Integer(i) => Value::Int(i),
        toml::Value::Float(x) => Value::Real(x),
        toml::Value::Boolean(b) => Value::Bool(b),
        toml::Value::Datetime(d) => Value::Other {
            type_name: "datetime".into(),
            repr: d.to_string(),
        },
        toml::Value::Array(items) => Value::List(
            items
                .into_iter()
                .map(|x| convert(x, depth + 1))
                .collect::<Result<_, _>>()?,
        ),
        toml::Value::Table(t) => Value::Table(
            t.into_iter()
                .map(|(k, x)| Ok((k, convert(x, depth + 1)?)))
                .collect::<Result<_, ConfigError>>()?,
        ),
    })
}
