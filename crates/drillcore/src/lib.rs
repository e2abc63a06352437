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
//!
//! ## Example
//!
//! The paper's Table 1 case for 30 s, open loop (constant drive voltage) and with the LQR
//! state feedback of Eq. 21 and the Table 1 gains:
//!
//! ```
//! use drillcore::model::{simulate, Controller, ModelOptions, Params};
//!
//! let params = Params::table1();
//! let open = simulate(&params, &ModelOptions::default())?;
//! let lqr = ModelOptions { controller: Controller::table1_state_feedback(), ..Default::default() };
//! let closed = simulate(&params, &lqr)?;
//!
//! // Open loop: stick-slip (the bit stops) and bit bounce (the bit lifts off).
//! assert!(open.summary.min_bit_speed < 0.1 && open.summary.n_lift_offs > 0);
//! // The LQR removes both; the bit keeps turning.
//! assert!(closed.summary.min_bit_speed > 0.1 && closed.summary.n_lift_offs == 0);
//! # Ok::<(), drillcore::model::ModelError>(())
//! ```

pub mod batch;
pub mod config;
pub mod input;
pub mod integrate;
pub mod model;

/// The examples of the crate's `README.md`, compiled and run as doctests so that it cannot
/// drift from the code.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
