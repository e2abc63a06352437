//! `serde` for configurations (cargo feature `serde`): a [`RunConfig`] is written as the table
//! of the TOML file ([`RunConfig::to_table`]: sections of the keys the configuration uses) and
//! read back through [`RunConfig::from_table`], so a deserialized configuration passes the same
//! schema checks and gets the same error messages as a TOML file or a Python dict. There is no
//! second description of the fields: the schema is the format.
//!
//! ```
//! use drillcore::config::{ControllerKind, RunConfig};
//!
//! let cfg = RunConfig::paper(ControllerKind::Lqr);
//! let json = serde_json::to_string(&cfg).unwrap();
//! assert_eq!(serde_json::from_str::<RunConfig>(&json).unwrap(), cfg);
//! // A value outside its range is the schema's error.
//! let bad = json.replace("\"f_0\":100000.0", "\"f_0\":-1.0");
//! let e = serde_json::from_str::<RunConfig>(&bad).unwrap_err();
//! assert!(e.to_string().starts_with("params.f_0 = -1"), "{e}");
//! ```

use std::fmt;

use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::ser::{Error as _, Serialize, SerializeMap, SerializeSeq, Serializer};

use super::{RunConfig, Value};

impl Serialize for Value {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Value::Bool(b) => s.serialize_bool(*b),
            Value::Int(i) => s.serialize_i64(*i),
            Value::Real(x) => s.serialize_f64(*x),
            Value::Text(t) => s.serialize_str(t),
            Value::List(items) => {
                let mut seq = s.serialize_seq(Some(items.len()))?;
                for item in items {
                    seq.serialize_element(item)?;
                }
                seq.end()
            }
            Value::Table(entries) => {
                let mut map = s.serialize_map(Some(entries.len()))?;
                for (k, v) in entries {
                    map.serialize_entry(k, v)?;
                }
                map.end()
            }
            Value::Other { type_name, .. } => Err(S::Error::custom(format!(
                "a {type_name} is not a configuration value"
            ))),
        }
    }
}

impl<'de> Deserialize<'de> for Value {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(ValueVisitor)
    }
}

struct ValueVisitor;

impl<'de> Visitor<'de> for ValueVisitor {
    type Value = Value;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a configuration value (bool, number, string, array or table)")
    }

    fn visit_bool<E: de::Error>(self, b: bool) -> Result<Value, E> {
        Ok(Value::Bool(b))
    }

    fn visit_i64<E: de::Error>(self, i: i64) -> Result<Value, E> {
        Ok(Value::Int(i))
    }

    fn visit_u64<E: de::Error>(self, u: u64) -> Result<Value, E> {
        i64::try_from(u)
            .map(Value::Int)
            .map_err(|_| E::custom(format!("the integer {u} is too large")))
    }

    fn visit_f64<E: de::Error>(self, x: f64) -> Result<Value, E> {
        Ok(Value::Real(x))
    }

    fn visit_str<E: de::Error>(self, t: &str) -> Result<Value, E> {
        Ok(Value::Text(t.to_string()))
    }

    fn visit_unit<E: de::Error>(self) -> Result<Value, E> {
        Ok(Value::Other {
            type_name: "null".into(),
            repr: "null".into(),
        })
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
        let mut items = Vec::new();
        while let Some(item) = seq.next_element()? {
            items.push(item);
        }
        Ok(Value::List(items))
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
        let mut entries = Vec::new();
        while let Some((k, v)) = map.next_entry::<String, Value>()? {
            entries.push((k, v));
        }
        Ok(Value::Table(entries))
    }
}

impl Serialize for RunConfig {
    /// The table of the TOML file: one map per section, the keys the configuration uses.
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        Value::Table(self.to_table()).serialize(s)
    }
}

impl<'de> Deserialize<'de> for RunConfig {
    /// Through [`RunConfig::from_table`]: missing keys take their defaults, every value is
    /// checked against the schema, the error names the key.
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        match Value::deserialize(d)? {
            Value::Table(entries) => RunConfig::from_table(&entries).map_err(de::Error::custom),
            other => Err(de::Error::custom(format!(
                "a configuration must be a table of sections, got {} {}",
                other.type_name(),
                other.repr()
            ))),
        }
    }
}
