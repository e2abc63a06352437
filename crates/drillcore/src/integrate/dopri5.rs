//! One adaptive Dormand–Prince 5(4) step: seven stages with FSAL, the embedded error
//! estimate, PI step-size control and Hairer's stiffness test, following `dopri5.f`.

use nalgebra::SVector;

use super::controller::{self, PiController};
use super::dense::Dense;
use super::error::SolveError;
use super::options::{Options, Stats};
use super::system::System;
use super::tableau::{A, C, E, ORDER};

/// Unit round-off used for the step-size floor (as in `dopri5.f`).
const UROUND: f64 = 2.3e-16;
/// Hairer's stiffness threshold on `h |λ|` (the DP5 stability boundary on the negative axis).
const STIFF_HLAMBDA: f64 = 3.25;
/// Consecutive stiff verdicts after which the problem is declared stiff.
const STIFF_COUNT: u32 = 15;
/// Consecutive non-stiff verdicts that clear the stiffness counter.
const NONSTIFF_COUNT: u32 = 6;
/// Steps shorter than 1.01 h before the end are stretched to land on it.
const LAST_STEP_STRETCH: f64 = 1.01;

/// The integrator state between steps.
#[derive(Clone, Debug)]
pub struct Dopri5<const N: usize> {
    /// Current time.
    pub t: f64,
    /// Current state.
    pub y: SVector<f64, N>,
    /// Proposed size of the next step.
    pub h: f64,
    k: [SVector<f64, N>; 7],
    y1: SVector<f64, N>,
    y_stage6: SVector<f64, N>,
    controller: PiController,
    rejected_last: bool,
    attempts: usize,
    stiff_hits: u32,
    nonstiff_hits: u32,
    /// Dense output of the last accepted step.
    pub dense: Dense<N>,
    /// Counters.
    pub stats: Stats,
}

impl<const N: usize> Dopri5<N> {
    /// Starts at `(t0, y0)`: evaluates `f(t0, y0)` and chooses the first step (`first_step`
    /// if given, else Hairer's initial step). `t_end` bounds the step.
    pub fn new<S: System<N>>(
        sys: &S,
        t0: f64,
        y0: SVector<f64, N>,
        t_end: f64,
        opts: &Options<N>,
    ) -> Result<Self, SolveError> {
        let mut s = Self::at(t0, y0);
        s.start(sys, t_end, opts)?;
        Ok(s)
    }

    /// A stepper at `(t0, y0)` that has evaluated nothing yet; [`Dopri5::start`] must be called
    /// before the first [`Dopri5::step`].
    pub fn at(t0: f64, y0: SVector<f64, N>) -> Self {
        let z = SVector::zeros();
        Self {
            t: t0,
            y: y0,
            h: 0.0,
            k: [z; 7],
            y1: z,
            y_stage6: z,
            controller: PiController::default(),
            rejected_last: false,
            attempts: 0,
            stiff_hits: 0,
            nonstiff_hits: 0,
            dense: Dense::new(t0, &y0),
            stats: Stats::default(),
        }
    }

    /// Evaluates `f` at the current point and chooses the first step (`first_step` if given,
    /// else Hairer's initial step), bounded by `t_end`.
    pub fn start<S: System<N>>(
        &mut self,
        sys: &S,
        t_end: f64,
        opts: &Options<N>,
    ) -> Result<(), SolveError> {
        let (t, y) = (self.t, self.y);
        match opts.first_step {
            Some(h) => {
                self.restart(sys, t, y, t_end, opts, false)?;
                self.h = h.min(self.max_step(t_end, opts));
            }
            None => self.restart(sys, t, y, t_end, opts, true)?,
        }
        Ok(())
    }

    fn max_step(&self, t_end: f64, opts: &Options<N>) -> f64 {
        opts.max_step.min(t_end - self.t)
    }

    /// Restarts at `(t, y)` after an event or an input change: re-evaluates the FSAL derivative
    /// and, if `rechoose` (the state jumped), re-chooses the step size (bounded by `t_end`) and
    /// forgets the error history; otherwise the proposed step size is kept (a step is cut to
    /// land on its end time only when it is taken, in [`Dopri5::step`]).
    pub fn restart<S: System<N>>(
        &mut self,
        sys: &S,
        t: f64,
        y: SVector<f64, N>,
        t_end: f64,
        opts: &Options<N>,
        rechoose: bool,
    ) -> Result<(), SolveError> {
        self.t = t;
        self.y = y;
        sys.rhs(t, &self.y, &mut self.k[0]);
        self.stats.n_rhs += 1;
        if !self.k[0].iter().all(|v| v.is_finite()) {
            return Err(SolveError::NonFinite { t });
        }
        self.rejected_last = false;
        if rechoose {
            self.controller.reset();
            let h_max = self.max_step(t_end, opts);
            self.h = self.initial_step(sys, h_max, opts);
        }
        Ok(())
    }

    /// Hairer's `HINIT` (one extra evaluation of `f`).
    fn initial_step<S: System<N>>(&mut self, sys: &S, h_max: f64, opts: &Options<N>) -> f64 {
        let (h, y_trial, dnf) =
            controller::initial_step_trial(&self.y, &self.k[0], &opts.rtol, &opts.atol, h_max);
        let mut f1 = SVector::zeros();
        sys.rhs(self.t + h, &y_trial, &mut f1);
        self.stats.n_rhs += 1;
        let h0 = controller::initial_step_finish(
            h, dnf, &self.y, &self.k[0], &f1, &opts.rtol, &opts.atol, h_max, ORDER,
        );
        if h0.is_finite() && h0 > 0.0 {
            h0
        } else {
            h
        }
    }

    /// The six new stages of a step of size `h`; leaves the 5th-order solution in `y1`, the
    /// stage-6 argument in `y_stage6` and returns the scaled error norm.
    fn attempt<S: System<N>>(&mut self, sys: &S, h: f64, opts: &Options<N>) -> f64 {
        for s in 1..7 {
            let mut arg = self.y;
            for (j, a) in A[s].iter().enumerate().take(s) {
                if *a != 0.0 {
                    arg += self.k[j] * (h * a);
                }
            }
            sys.rhs(self.t + C[s] * h, &arg, &mut self.k[s]);
            match s {
                5 => self.y_stage6 = arg,
                6 => self.y1 = arg,
                _ => {}
            }
        }
        self.stats.n_rhs += 6;
        let mut err = SVector::<f64, N>::zeros();
        for (j, e) in E.iter().enumerate() {
            if *e != 0.0 {
                err += self.k[j] * (h * e);
            }
        }
        controller::error_norm(&err, &self.y, &self.y1, &opts.rtol, &opts.atol)
    }

    /// Hairer's stiffness test on an accepted step: `h |f(y1) − f(y_stage6)| / |y1 − y_stage6|`
    /// estimates `h |λ|` of the dominant eigenvalue.
    fn stiffness_test(&mut self, h: f64) {
        let num = (self.k[6] - self.k[5]).norm_squared();
        let den = (self.y1 - self.y_stage6).norm_squared();
        if den <= 0.0 {
            return;
        }
        if h * (num / den).sqrt() > STIFF_HLAMBDA {
            self.nonstiff_hits = 0;
            self.stiff_hits += 1;
            if self.stiff_hits >= STIFF_COUNT {
                self.stats.stiff = true;
            }
        } else {
            self.nonstiff_hits += 1;
            if self.nonstiff_hits == NONSTIFF_COUNT {
                self.stiff_hits = 0;
            }
        }
    }

    /// Takes one accepted step towards `t_end` (rejecting and retrying as needed), leaves its
    /// interpolant in `self.dense` and advances `(t, y)`. A step cut short to land on `t_end`
    /// does not shrink the next proposed step below the one it was cut from (`t_end` may be an
    /// intermediate stop, such as a controller's sample instant).
    pub fn step<S: System<N>>(
        &mut self,
        sys: &S,
        t_end: f64,
        opts: &Options<N>,
    ) -> Result<(), SolveError> {
        let mut non_finite = false;
        loop {
            let proposed = self.h;
            let mut h = proposed;
            if self.attempts >= opts.max_steps {
                return Err(SolveError::TooManySteps {
                    t: self.t,
                    max_steps: opts.max_steps,
                });
            }
            if 0.1 * h.abs() <= self.t.abs() * UROUND || h < opts.min_step {
                return Err(if non_finite {
                    SolveError::NonFinite { t: self.t }
                } else {
                    SolveError::StepSizeTooSmall { t: self.t, h }
                });
            }
            let last = self.t + LAST_STEP_STRETCH * h - t_end > 0.0;
            if last {
                h = t_end - self.t;
            }
            self.attempts += 1;
            let err = self.attempt(sys, h, opts);
            if !err.is_finite() {
                // An overflow or a NaN inside the step: retry smaller; if it persists down to
                // the step floor the right-hand side itself is at fault.
                non_finite = true;
                self.stats.n_rejected += 1;
                self.rejected_last = true;
                self.h = h * MIN_FACTOR_ON_NAN;
                continue;
            }
            if err <= 1.0 {
                let mut h_new = self.controller.accept(h, err);
                self.stats.n_accepted += 1;
                if opts.stiffness_check > 0
                    && (self.stats.n_accepted.is_multiple_of(opts.stiffness_check)
                        || self.stiff_hits > 0)
                {
                    self.stiffness_test(h);
                }
                self.dense.build(self.t, h, &self.y, &self.y1, &self.k);
                self.k[0] = self.k[6];
                self.y = self.y1;
                self.t = if last { t_end } else { self.t + h };
                if last {
                    h_new = h_new.max(proposed);
                }
                h_new = h_new.min(opts.max_step);
                if self.rejected_last {
                    h_new = h_new.min(h);
                }
                self.rejected_last = false;
                self.h = h_new;
                return Ok(());
            }
            self.h = self.controller.reject(h, err);
            self.rejected_last = true;
            if self.stats.n_accepted >= 1 {
                self.stats.n_rejected += 1;
            }
        }
    }
}

/// Step reduction after a non-finite trial step.
const MIN_FACTOR_ON_NAN: f64 = controller::MIN_FACTOR;
