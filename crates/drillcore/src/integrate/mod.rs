//! Adaptive explicit Runge–Kutta integration of hybrid systems.
//!
//! The pieces, one concept per module:
//! * [`cancel`]: a flag that stops an integration from another thread;
//! * [`system`]: the [`System`] trait a user implements (right-hand side, events, jump map);
//! * `tableau` (internal): the Dormand–Prince 5(4) coefficients and their self-checks;
//! * [`dense`]: the 4th-order continuous extension used for output and event location;
//! * `controller` (internal): PI step-size control and Hairer's initial step;
//! * [`lane`]: the number types of lane-generic code (`f64`, [`lane::Lanes`] of several cases);
//! * [`dopri5`]: one adaptive step (FSAL, error estimate, stiffness detection);
//! * `events` (internal): sign-change detection with interior sampling and root refinement;
//! * [`options`]: the [`Options`] of an integration and its [`Stats`];
//! * [`integrator`]: the driver loop (outputs, events, jumps, restarts) as a persistent
//!   [`Integrator`] that advances to a time and keeps its step size across calls;
//! * [`solve`](mod@solve): a whole integration in one call.
//!
//! Limits, stated plainly: events are detected by sign changes at the step ends and at
//! `Options::event_samples` interior points of each step; an even number of crossings between
//! two consecutive samples is not seen. Explicit DP5 is not meant for stiff problems; stiffness
//! is detected (Hairer's test) and reported in [`Stats::stiff`], not cured.
//!
//! ## Example: a bouncing ball
//!
//! Height and velocity `y = (h, v)` with `h' = v`, `v' = −g`; the event `h = 0` (falling)
//! reverses the velocity with restitution `e`, a state jump:
//!
//! ```
//! use drillcore::integrate::{solve, Direction, Jump, Options, System};
//! use nalgebra::SVector;
//!
//! struct Ball { g: f64, e: f64 }
//!
//! impl System<2> for Ball {
//!     fn rhs(&self, _t: f64, y: &SVector<f64, 2>, dy: &mut SVector<f64, 2>) {
//!         dy[0] = y[1];
//!         dy[1] = -self.g;
//!     }
//!     fn n_events(&self) -> usize { 1 }
//!     fn events(&self, _t: f64, y: &SVector<f64, 2>, g: &mut [f64]) { g[0] = y[0]; }
//!     fn direction(&self, _i: usize) -> Direction { Direction::Falling }
//!     fn jump(&mut self, _i: usize, _t: f64, y: &mut SVector<f64, 2>) -> Jump {
//!         y[1] = -self.e * y[1];
//!         Jump::Reset
//!     }
//! }
//!
//! let mut ball = Ball { g: 9.81, e: 0.5 };
//! let opts = Options::new(1e-10, 1e-12);
//! // Dropped from 1 m at rest; no output times, only the final outcome.
//! let outcome = solve(&mut ball, 0.0, SVector::from([1.0, 0.0]), 1.0, &[], &opts, &mut |_, _, _| {})?;
//! // First impact at t = sqrt(2 h / g) = 0.4515 s, the second 2 e sqrt(2 h / g) later.
//! let t1 = (2.0f64 / 9.81).sqrt();
//! assert_eq!(outcome.events.len(), 2);
//! assert!((outcome.events[0].t - t1).abs() < 1e-9);
//! assert!((outcome.events[1].t - 2.0 * t1).abs() < 1e-9);
//! # Ok::<(), drillcore::integrate::SolveError>(())
//! ```

pub mod cancel;
pub(crate) mod controller;
pub mod dense;
pub mod dopri5;
pub mod error;
mod events;
pub mod integrator;
pub mod lane;
pub mod options;
pub mod solve;
pub mod system;
mod tableau;

pub use cancel::Cancel;
pub use error::SolveError;
pub use integrator::{EventHit, Integrator, OutputTimes, Termination};
pub use options::{Options, Stats};
pub use solve::{solve, solve_dense, Outcome, Solution};
pub use system::{Direction, Jump, System};
