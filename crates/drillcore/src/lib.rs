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
//!
//! ## Your own controller
//!
//! A drive law is a trait: a [`model::ContinuousLaw`] is evaluated inside every right-hand
//! side, a [`model::SampledLaw`] every sample period on what the sensors report, its voltage
//! held in between. The steppable [`model::Simulator`] runs either (and takes input changes
//! between calls; `docs/controllers.md`). Eq. 21 written by hand as a continuous law, 8 s of
//! the Table 1 case:
//!
//! ```
//! use std::sync::Arc;
//! use drillcore::model::state::{idx, State};
//! use drillcore::model::{simulate, ContinuousLaw, Drive, Formation, Model, ModelOptions, Params,
//!                        Recording, Setpoint, Simulator, TABLE1_GAINS};
//!
//! struct Eq21;
//! impl ContinuousLaw for Eq21 {
//!     fn voltage(&self, m: &Model, _t: f64, y: &State, sp: &Setpoint) -> f64 {
//!         let [k1, k2, k3, k4, k5] = TABLE1_GAINS;
//!         m.derived.n_k_m * sp.omega_d
//!             - k1 * (y[idx::PHI] - y[idx::PHI_RT])
//!             - k2 * (y[idx::PHI_RT] - sp.angle)
//!             - k3 * (y[idx::PHI_RT_DOT] - sp.omega_d)
//!             - k4 * (y[idx::PHI_DOT] - sp.omega_d)
//!             - k5 * y[idx::CURRENT]
//!     }
//! }
//!
//! let (p, opts) = (Params::table1(), ModelOptions { t_end: 8.0, ..Default::default() });
//! let mut sim = Simulator::new(&p, &opts, &Formation::Homogeneous,
//!                              Drive::Continuous(Arc::new(Eq21)), Recording::Summary)?;
//! sim.advance_to(8.0)?;
//! let law = sim.summary();
//! // The open loop sticks and bounces within these 8 s; the law does neither.
//! let open = simulate(&p, &opts)?.summary;
//! assert!(open.stick_fraction > 0.0 && open.n_lift_offs > 0);
//! assert!(law.stick_fraction == 0.0 && law.n_lift_offs == 0);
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
