//! Typed integration errors. Every failure during integration carries the time at which it
//! happened. Numbers are written short (`1e-300`, not 300 digits): values as Python's `repr`,
//! times as `%.12g`.

use thiserror::Error;

use crate::input::text::{repr, time};

/// Why an integration could not start or could not finish.
#[derive(Clone, Debug, Error, PartialEq)]
#[non_exhaustive]
pub enum SolveError {
    /// An option is outside its allowed range.
    #[error("invalid option `{name}` = {}: must be {allowed}", repr(*.value))]
    InvalidOption {
        /// Option name, as spelled in [`crate::integrate::Options`].
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// `t_end` is not after `t0`, or either is not finite.
    #[error(
        "invalid time span [{}, {}]: t0 and t_end must be finite with t_end > t0",
        repr(*.t0),
        repr(*.t_end)
    )]
    InvalidTimeSpan {
        /// Start time.
        t0: f64,
        /// End time.
        t_end: f64,
    },
    /// Output times must be finite, non-decreasing and inside `[t0, t_end]`.
    #[error("invalid output time {} at position {index}: output times must be non-decreasing and inside [t0, t_end]", repr(*.t))]
    InvalidOutputTime {
        /// Position in the output-time slice.
        index: usize,
        /// The offending time.
        t: f64,
    },
    /// A component of the initial state is NaN or infinite.
    #[error("initial state component {index} is not finite ({})", repr(*.value))]
    NonFiniteInitialState {
        /// Component index.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The right-hand side (or the state after a jump) became NaN or infinite.
    #[error("the right-hand side or state became non-finite at t = {}", time(*.t))]
    NonFinite {
        /// Time of the last finite state.
        t: f64,
    },
    /// A stop was requested through [`Options::cancel`](crate::integrate::Options::cancel).
    #[error("interrupted at t = {}", time(*.t))]
    Interrupted {
        /// Time reached.
        t: f64,
    },
    /// The step size fell below the floor (`Options::min_step`, or 10 ulp of `t`).
    #[error("step size {h:e} too small at t = {}", time(*.t))]
    StepSizeTooSmall {
        /// Time of the failure.
        t: f64,
        /// The step size that was too small.
        h: f64,
    },
    /// The step budget `Options::max_steps` was used up.
    #[error("step budget of {max_steps} steps used up at t = {}", time(*.t))]
    TooManySteps {
        /// Time of the failure.
        t: f64,
        /// The budget.
        max_steps: usize,
    },
    /// More than `Options::zeno_events` events inside a time window of `Options::zeno_window`:
    /// the events accumulate (Zeno behaviour).
    #[error("events accumulate at t = {}: {events} events within {window:e} s", time(*.t))]
    EventAccumulation {
        /// Time of the last event.
        t: f64,
        /// Number of events in the window.
        events: usize,
        /// Length of the window.
        window: f64,
    },
}

impl SolveError {
    /// The time at which the integration failed, for errors raised during integration.
    pub fn time(&self) -> Option<f64> {
        match *self {
            SolveError::NonFinite { t }
            | SolveError::Interrupted { t }
            | SolveError::StepSizeTooSmall { t, .. }
            | SolveError::TooManySteps { t, .. }
            | SolveError::EventAccumulation { t, .. } => Some(t),
            _ => None,
        }
    }
}
