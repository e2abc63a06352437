//! The drillcore plant as an FMI 2.0 Co-Simulation FMU (docs/fmu.md).
//!
//! The shared library `drillcore_fmu.so` exports the `fmi2*` functions over
//! [`drillcore::model::Simulator`]: `fmi2DoStep` holds the input motor voltage V_c and advances
//! the hybrid system, its events and jumps inside the step, to the next communication point.
//! The parameters are the configuration keys of the schema ([`drillcore::config::FIELDS`]);
//! the packaged configuration (`resources/config.toml`) gives their start values and fixes
//! the choices (wall and TOB models). `drillstring fmu CONFIG.toml --out plant.fmu` packages
//! the library with the `modelDescription.xml` that [`description::model_description`] writes.

pub mod abi;
pub mod description;
// The FMI C ABI hands raw pointers across: this module (and only it) needs unsafe code, each
// block with the contract that makes it sound.
#[allow(unsafe_code)]
pub mod exports;
pub mod instance;
pub mod plant;
pub mod variables;

/// The FMI model identifier: the library's file name (`binaries/linux64/drillcore_fmu.so`)
/// and the `modelIdentifier` of `modelDescription.xml`.
pub const MODEL_IDENTIFIER: &str = "drillcore_fmu";

/// This library's version (part of the GUID).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The packaged configuration, in the FMU's `resources/`.
pub const CONFIG_RESOURCE: &str = "config.toml";
