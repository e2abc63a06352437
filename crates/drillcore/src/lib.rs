//! # drillcore
//!
//! A pure-Rust core for simulating coupled drillstring vibrations:
//!
//! * [`integrate`] — a generic adaptive Dormand–Prince 5(4) integrator with dense output,
//!   zero-crossing event location and state jumps. It knows nothing about drillstrings.
//! * [`model`] — the fully coupled axial–lateral–torsional drillstring model of the paper
//!   (Eqs. 1–21, Appendix A, Table 1) built on that integrator.
//! * [`config`] — the run configuration: one schema for every parameter and option, with
//!   units, ranges and docs, validated once (TOML files behind the `toml` feature).
//! * [`batch`] — many summary-only runs in parallel (rayon), failures recorded per case.
//!
//! All quantities are SI (m, kg, s, N, rad, V, A).

pub mod batch;
pub mod config;
pub mod integrate;
pub mod model;
