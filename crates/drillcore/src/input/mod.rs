//! What every checked input shares: the error that names a rejected value's key, its value and
//! what is allowed ([`ConfigError`]), and how numbers and names are written in such messages
//! ([`text`]). It depends on nothing else in the crate, so the model and the configuration
//! schema above it both use it.

mod error;
pub mod text;

pub use error::{ConfigError, ErrorKind};
