//! The configuration error: which key, what was given, what is allowed.

use thiserror::Error;

/// Why a configuration value was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The value has the wrong type (a string where a number belongs, …).
    Type,
    /// The value has the right type but is out of range, inconsistent with another value, an
    /// unknown key or choice, or not used by the configuration.
    Value,
}

/// A rejected configuration value. The message is a full sentence that starts with the
/// dotted key where there is one (`params.f_0 = 100.0 is out of range: allowed >= 1000 N;
/// f_0 is in newtons; did you mean 100e3 (100 kN)?`).
#[derive(Clone, Debug, PartialEq, Error)]
#[error("{message}")]
pub struct ConfigError {
    /// Type or value error.
    pub kind: ErrorKind,
    /// The dotted key (`params.f_0`, `controller.gains[4]`), relative to the section when the
    /// section was validated alone; empty when the error is about the whole configuration.
    pub key: String,
    /// The rejected value as written in the message (`100.0`, `'lqr'`), if there is one.
    pub value: Option<String>,
    /// The rejected number, if the value was one.
    pub number: Option<f64>,
    /// What is allowed, as a phrase (`>= 1000 N`, `one of ('impact', 'compliant')`).
    pub allowed: String,
    /// The whole sentence.
    pub message: String,
}

impl ConfigError {
    /// A value error.
    pub fn value(key: &str, message: String, allowed: impl Into<String>) -> Self {
        Self {
            kind: ErrorKind::Value,
            key: key.to_string(),
            value: None,
            number: None,
            allowed: allowed.into(),
            message,
        }
    }

    /// A type error.
    pub fn type_error(key: &str, message: String, allowed: impl Into<String>) -> Self {
        Self {
            kind: ErrorKind::Type,
            ..Self::value(key, message, allowed)
        }
    }

    /// `key = value is out of range: allowed …[; hint]`.
    pub fn out_of_range(key: &str, number: f64, allowed: String, hint: Option<String>) -> Self {
        let value = super::text::repr(number);
        let mut message = format!("{key} = {value} is out of range: allowed {allowed}");
        if let Some(h) = hint {
            message.push_str("; ");
            message.push_str(&h);
        }
        Self {
            value: Some(value),
            number: Some(number),
            ..Self::value(key, message, allowed)
        }
    }

    /// The same error with its key qualified by the section `prefix` (`f_0` → `params.f_0`);
    /// a message that starts with the key is qualified too, any other is prefixed `[section]`.
    pub fn with_prefix(mut self, prefix: &str) -> Self {
        if self.key.is_empty() {
            self.key = prefix.to_string();
            self.message = format!("[{prefix}] {}", self.message);
        } else {
            if self.message.starts_with(&self.key) {
                self.message = format!("{prefix}.{}", self.message);
            } else {
                self.message = format!("[{prefix}] {}", self.message);
            }
            self.key = format!("{prefix}.{}", self.key);
        }
        self
    }

    /// Whether this is a type error.
    pub fn is_type_error(&self) -> bool {
        self.kind == ErrorKind::Type
    }
}
