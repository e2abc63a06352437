//! Adaptive explicit Runge–Kutta integration of hybrid systems.
//!
//! The pieces, one concept per module:
//! * [`cancel`]: a flag that stops an integration from another thread;
//! * [`system`]: the [`System`] trait a user implements (right-hand side, events, jump map);
//! * [`tableau`]: the Dormand–Prince 5(4) coefficients and their self-checks;
//! * [`dense`]: the 4th-order continuous extension used for output and event location;
//! * [`controller`]: PI step-size control and Hairer's initial step;
//! * [`dopri5`]: one adaptive step (FSAL, error estimate, stiffness detection);
//! * [`events`]: sign-change detection with interior sampling and root refinement;
//! * [`solve`](mod@solve): the driver loop (outputs, events, jumps, restarts) and its [`Options`].
//!
//! Limits, stated plainly: events are detected by sign changes at the step ends and at
//! `Options::event_samples` interior points of each step; an even number of crossings between
//! two consecutive samples is not seen. Explicit DP5 is not meant for stiff problems; stiffness
//! is detected (Hairer's test) and reported in [`Stats::stiff`], not cured.

pub mod cancel;
pub mod controller;
pub mod dense;
pub mod dopri5;
pub mod error;
pub mod events;
pub mod solve;
pub mod system;
pub mod tableau;

pub use cancel::Cancel;
pub use error::SolveError;
pub use solve::{solve, solve_dense, EventHit, Options, Outcome, Solution, Stats, Termination};
pub use system::{Direction, Jump, System};
