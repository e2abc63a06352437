//! One adaptive Dormand–Prince 5(4) step: seven stages with FSAL, the embedded error
//! estimate, PI step-size control and Hairer's stiffness test, following `dopri5.f`.

use nalgebra::SVector;

use super::controller::{self, PiController};
use super::dense::Dense;
use super::error::SolveError;
use super::lane::Lane;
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
    /// A non-finite trial since the last accepted step (names the failure at the step floor).
    non_finite: bool,
    /// Who evaluates the stages of an attempt.
    source: Source,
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
            non_finite: false,
            source: Source::Own,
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

    /// The six new stages of a step of size `h` ([`stages`]); leaves the 5th-order solution in
    /// `y1`, the stage-6 argument in `y_stage6` and returns the scaled error norm.
    fn attempt<S: System<N>>(&mut self, sys: &S, h: f64, opts: &Options<N>) -> f64 {
        self.stats.n_rhs += 6;
        stages(
            self.t,
            h,
            &self.y,
            &mut self.k,
            &mut self.y_stage6,
            &mut self.y1,
            &opts.rtol,
            &opts.atol,
            &mut |t, y: &SVector<f64, N>, dy: &mut SVector<f64, N>| sys.rhs(t, y, dy),
        )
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
    /// interpolant in `self.dense`, advances `(t, y)` and returns `true`. With the stages
    /// evaluated outside (`Dopri5::await_stages`, the ensemble engine) it returns `false` instead when it needs an
    /// attempt that has not been evaluated: the attempt is posted (`Dopri5::posted`), and the
    /// call is repeated after `Dopri5::fulfil`. A step cut short to land on `t_end`
    /// does not shrink the next proposed step below the one it was cut from (`t_end` may be an
    /// intermediate stop, such as a controller's sample instant).
    pub fn step<S: System<N>>(
        &mut self,
        sys: &S,
        t_end: f64,
        opts: &Options<N>,
    ) -> Result<bool, SolveError> {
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
                return Err(if self.non_finite {
                    SolveError::NonFinite { t: self.t }
                } else {
                    SolveError::StepSizeTooSmall { t: self.t, h }
                });
            }
            let last = self.t + LAST_STEP_STRETCH * h - t_end > 0.0;
            if last {
                h = t_end - self.t;
            }
            let mut powers = None;
            let err = match self.source {
                Source::Own => self.attempt(sys, h, opts),
                Source::Await { .. } => {
                    self.source = Source::Await { h: Some(h) };
                    return Ok(false);
                }
                Source::Ready {
                    h: posted,
                    err,
                    powers: p,
                } => {
                    debug_assert_eq!(posted.to_bits(), h.to_bits(), "the posted step changed");
                    self.source = Source::Await { h: None };
                    powers = p;
                    err
                }
            };
            self.attempts += 1;
            if !err.is_finite() {
                // An overflow or a NaN inside the step: retry smaller; if it persists down to
                // the step floor the right-hand side itself is at fault.
                self.non_finite = true;
                self.stats.n_rejected += 1;
                self.rejected_last = true;
                self.h = h * MIN_FACTOR_ON_NAN;
                continue;
            }
            if err <= 1.0 {
                let mut h_new = match powers {
                    Some((fac11, err_beta)) => self.controller.accept_with(h, fac11, err_beta),
                    None => self.controller.accept(h, err),
                };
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
                self.non_finite = false;
                self.h = h_new;
                return Ok(true);
            }
            self.h = match powers {
                Some((fac11, _)) => self.controller.reject_with(h, fac11),
                None => self.controller.reject(h, err),
            };
            self.rejected_last = true;
            if self.stats.n_accepted >= 1 {
                self.stats.n_rejected += 1;
            }
        }
    }
}

/// Who evaluates the stages of an attempt.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Source {
    /// The stepper, through its system's right-hand side.
    Own,
    /// The caller (an ensemble): `h` is the posted attempt's step size, if one is posted.
    Await { h: Option<f64> },
    /// The caller has evaluated the posted attempt of size `h`: its scaled error norm and,
    /// if computed there, `(err^EXPO1, max(err, MIN_ERR_OLD)^BETA)` for the controller.
    Ready {
        h: f64,
        err: f64,
        powers: Option<(f64, f64)>,
    },
}

impl<const N: usize> Dopri5<N> {
    /// From now on the stages of every attempt are evaluated by the caller (the ensemble
    /// engine, several cases at a time): [`Dopri5::step`] posts them instead.
    pub(crate) fn await_stages(&mut self) {
        self.source = Source::Await { h: None };
    }

    /// The posted attempt: time, step size, state and FSAL derivative `k[0] = f(t, y)`.
    pub(crate) fn posted(&self) -> Option<(f64, f64, &SVector<f64, N>, &SVector<f64, N>)> {
        match self.source {
            Source::Await { h: Some(h) } => Some((self.t, h, &self.y, &self.k[0])),
            _ => None,
        }
    }

    /// Hands in the evaluated posted attempt: `write` fills the stages `k[1..7]`, the stage-6
    /// argument and the 5th-order solution, and returns the scaled error norm ([`stages`])
    /// and, optionally, the controller's powers of it (`controller::expo1_power`,
    /// `controller::beta_power`).
    pub(crate) fn fulfil(
        &mut self,
        write: impl FnOnce(&mut Stages<N>) -> (f64, Option<(f64, f64)>),
    ) {
        let Source::Await { h: Some(h) } = self.source else {
            panic!("no attempt is posted");
        };
        let (err, powers) = write(&mut Stages {
            k: &mut self.k,
            y_stage6: &mut self.y_stage6,
            y1: &mut self.y1,
        });
        self.stats.n_rhs += 6;
        self.source = Source::Ready { h, err, powers };
    }
}

/// The buffers an evaluated attempt is written into (see `Dopri5::fulfil`).
pub(crate) struct Stages<'a, const N: usize> {
    /// The stages; `k[0]` is the derivative at the start, `k[1..7]` are written.
    pub k: &'a mut [SVector<f64, N>; 7],
    /// The argument of stage 6.
    pub y_stage6: &'a mut SVector<f64, N>,
    /// The 5th-order solution.
    pub y1: &'a mut SVector<f64, N>,
}

/// The right-hand side of [`stages`]: a closure, or a type whose `eval` is inlined into the
/// caller (the ensemble's kernel, compiled for the vector instructions it runs with).
pub(crate) trait StageRhs<L, const N: usize> {
    /// Writes f(t, y) into `dy`.
    fn eval(&mut self, t: L, y: &SVector<L, N>, dy: &mut SVector<L, N>);
}

impl<L, const N: usize, F: FnMut(L, &SVector<L, N>, &mut SVector<L, N>)> StageRhs<L, N> for F {
    #[inline(always)]
    fn eval(&mut self, t: L, y: &SVector<L, N>, dy: &mut SVector<L, N>) {
        self(t, y, dy)
    }
}

/// The six new stages of a Dormand–Prince attempt of size `h` from `(t, y)` with
/// `k[0] = f(t, y)`, in any [`Lane`] type (one case at `f64`, several side by side): writes
/// `k[1..7]`, the stage-6 argument `y_stage6` and the 5th-order solution `y1`, and returns the
/// RMS error norm of the embedded estimate, `sk_i = atol_i + rtol_i max(|y_i|, |y1_i|)`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn stages<L: Lane, const N: usize>(
    t: L,
    h: L,
    y: &SVector<L, N>,
    k: &mut [SVector<L, N>; 7],
    y_stage6: &mut SVector<L, N>,
    y1: &mut SVector<L, N>,
    rtol: &SVector<L, N>,
    atol: &SVector<L, N>,
    rhs: &mut impl StageRhs<L, N>,
) -> L {
    // Each stage argument is summed in place, component by component (no copies of the lane
    // vectors; the order of the additions is that of the tableau row).
    let mut arg = *y;
    for s in 1..7 {
        let row: [L; 7] = std::array::from_fn(|j| h * L::splat(A[s][j]));
        let (done, next) = k.split_at_mut(s);
        let target = match s {
            5 => &mut *y_stage6,
            6 => &mut *y1,
            _ => &mut arg,
        };
        for i in 0..N {
            let mut a = y[i];
            for (j, kj) in done.iter().enumerate() {
                if A[s][j] != 0.0 {
                    a += kj[i] * row[j];
                }
            }
            target[i] = a;
        }
        rhs.eval(t + L::splat(C[s]) * h, target, &mut next[0]);
    }
    let he: [L; 7] = std::array::from_fn(|j| h * L::splat(E[j]));
    let mut sum = L::splat(0.0);
    for i in 0..N {
        let mut err = L::splat(0.0);
        for (j, kj) in k.iter().enumerate() {
            if E[j] != 0.0 {
                err += kj[i] * he[j];
            }
        }
        let sk = atol[i] + rtol[i] * y[i].abs().max(y1[i].abs());
        let q = err / sk;
        sum += q * q;
    }
    (sum / L::splat(N as f64)).sqrt()
}

/// Step reduction after a non-finite trial step.
const MIN_FACTOR_ON_NAN: f64 = controller::MIN_FACTOR;
