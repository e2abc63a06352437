//! A configuration value as read from TOML or handed over by a binding, before it is checked
//! against the schema.

use crate::input::text;

/// A value of a configuration table: what TOML (or a Python dict) can hold.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// `true` / `false`.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A float.
    Real(f64),
    /// A string.
    Text(String),
    /// An array.
    List(Vec<Value>),
    /// A table (key order kept, so the first error is the first in the file).
    Table(Vec<(String, Value)>),
    /// Anything else a binding was given, by its type name and its (truncated) text.
    Other {
        /// The type's name (`NoneType`, `complex`).
        type_name: String,
        /// How it prints.
        repr: String,
    },
}

/// Longest value text echoed in a message.
const ECHO: usize = 80;

impl Value {
    /// The type's name as a Python user reads it (`str`, `bool`, `float`, `list`, `dict`).
    pub fn type_name(&self) -> &str {
        match self {
            Value::Bool(_) => "bool",
            Value::Int(_) => "int",
            Value::Real(_) => "float",
            Value::Text(_) => "str",
            Value::List(_) => "list",
            Value::Table(_) => "dict",
            Value::Other { type_name, .. } => type_name,
        }
    }

    /// The value as Python's `repr` writes it, cut to a readable length.
    pub fn repr(&self) -> String {
        let full = match self {
            Value::Bool(b) => if *b { "True" } else { "False" }.to_string(),
            Value::Int(i) => i.to_string(),
            Value::Real(x) => text::repr(*x),
            Value::Text(s) => return text::quote(s, ECHO),
            Value::List(items) => {
                let inner: Vec<String> = items.iter().take(8).map(Value::repr).collect();
                let more = if items.len() > 8 { ", ..." } else { "" };
                format!("[{}{more}]", inner.join(", "))
            }
            Value::Table(entries) => {
                let inner: Vec<String> = entries
                    .iter()
                    .take(8)
                    .map(|(k, v)| format!("{}: {}", text::quote(k, ECHO), v.repr()))
                    .collect();
                let more = if entries.len() > 8 { ", ..." } else { "" };
                format!("{{{}{more}}}", inner.join(", "))
            }
            Value::Other { repr, .. } => repr.clone(),
        };
        if full.chars().count() > ECHO {
            full.chars().take(ECHO).collect::<String>() + "..."
        } else {
            full
        }
    }

    /// The number, if this is a float or an integer (booleans are not numbers).
    pub fn as_f64(&self) -> Option<f64> {
        match *self {
            Value::Real(x) => Some(x),
            Value::Int(i) => Some(i as f64),
            _ => None,
        }
    }
}

impl From<f64> for Value {
    fn from(x: f64) -> Self {
        Value::Real(x)
    }
}

impl From<bool> for Value {
    fn from(b: bool) -> Self {
        Value::Bool(b)
    }
}

impl From<&str> for Value {
    fn from(s: &str) -> Self {
        Value::Text(s.to_string())
    }
}
