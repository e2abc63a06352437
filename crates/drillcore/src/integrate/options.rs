//! What an integration is asked to do ([`Options`]) and what it counts ([`Stats`]): the inputs
//! and counters shared by the stepper ([`super::dopri5`]) and the driver ([`super::solve()`]).

use nalgebra::SVector;

use super::cancel::Cancel;
use super::error::SolveError;

/// Integration options. Every field states its valid range; [`Options::validate`] checks them.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct Options<const N: usize> {
    /// Relative tolerance per component, `> 0` and finite.
    pub rtol: SVector<f64, N>,
    /// Absolute tolerance per component, `> 0` and finite.
    pub atol: SVector<f64, N>,
    /// Largest step, `> 0` (may be infinite: then bounded by the time span).
    pub max_step: f64,
    /// First step; `None` chooses it by Hairer's algorithm. If given, `> 0` and finite.
    pub first_step: Option<f64>,
    /// Budget of step attempts (accepted and rejected), `≥ 1`.
    pub max_steps: usize,
    /// Absolute floor of the step size, `≥ 0`; below it (or below 10 ulp of `t`) the
    /// integration fails with [`SolveError::StepSizeTooSmall`].
    pub min_step: f64,
    /// Interior points per step at which the event functions are sampled in addition to the
    /// step ends, `≥ 0`; two crossings between consecutive samples are not seen.
    pub event_samples: usize,
    /// Absolute time tolerance of event location, `> 0` (the refinement stops at
    /// `event_tol + 4 ε |t|`).
    pub event_tol: f64,
    /// Number of events that, occurring within `zeno_window`, count as accumulating, `≥ 2`.
    pub zeno_events: usize,
    /// Time window of the accumulation test, `≥ 0` (0 disables it).
    pub zeno_window: f64,
    /// Run Hairer's stiffness test every this many accepted steps, `0` = never.
    pub stiffness_check: usize,
    /// A flag that stops the integration at its next step ([`SolveError::Interrupted`]).
    pub cancel: Option<Cancel>,
}

impl<const N: usize> Options<N> {
    /// Scalar tolerances and defaults for the rest.
    pub fn new(rtol: f64, atol: f64) -> Self {
        Self {
            rtol: SVector::repeat(rtol),
            atol: SVector::repeat(atol),
            max_step: f64::INFINITY,
            first_step: None,
            max_steps: 10_000_000,
            min_step: 0.0,
            event_samples: 2,
            event_tol: 1e-12,
            zeno_events: 100,
            zeno_window: 1e-6,
            stiffness_check: 1000,
            cancel: None,
        }
    }

    /// Checks every field against its documented range.
    ///
    /// ```
    /// use drillcore::integrate::{Options, SolveError};
    ///
    /// let mut opts = Options::<2>::new(1e-8, 1e-10);
    /// assert!(opts.validate().is_ok());
    /// opts.max_steps = 0;
    /// assert!(matches!(opts.validate(), Err(SolveError::InvalidOption { name: "max_steps", .. })));
    /// ```
    pub fn validate(&self) -> Result<(), SolveError> {
        let bad = |name, value, allowed| {
            Err(SolveError::InvalidOption {
                name,
                value,
                allowed,
            })
        };
        for (name, v) in [("rtol", &self.rtol), ("atol", &self.atol)] {
            if let Some(&x) = v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
                return bad(name, x, "finite and > 0");
            }
        }
        if self.max_step.is_nan() || self.max_step <= 0.0 {
            return bad("max_step", self.max_step, "> 0");
        }
        if let Some(h) = self.first_step {
            if !(h.is_finite() && h > 0.0) {
                return bad("first_step", h, "finite and > 0");
            }
        }
        if self.max_steps == 0 {
            return bad("max_steps", 0.0, ">= 1");
        }
        if !(self.min_step.is_finite() && self.min_step >= 0.0) {
            return bad("min_step", self.min_step, "finite and >= 0");
        }
        if !(self.event_tol.is_finite() && self.event_tol > 0.0) {
            return bad("event_tol", self.event_tol, "finite and > 0");
        }
        if self.zeno_events < 2 {
            return bad("zeno_events", self.zeno_events as f64, ">= 2");
        }
        if !(self.zeno_window.is_finite() && self.zeno_window >= 0.0) {
            return bad("zeno_window", self.zeno_window, "finite and >= 0");
        }
        Ok(())
    }
}

/// Integration counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub struct Stats {
    /// Evaluations of the right-hand side.
    pub n_rhs: usize,
    /// Accepted steps.
    pub n_accepted: usize,
    /// Rejected steps (after the first accepted one, as counted by `dopri5.f`).
    pub n_rejected: usize,
    /// Events handled.
    pub n_events: usize,
    /// Hairer's stiffness test found the problem stiff (15 consecutive stiff verdicts).
    pub stiff: bool,
}
