//! Step-size selection: Hairer's initial step (`HINIT` of `dopri5.f`) and the PI
//! ("Lund-stabilised") controller, with the constants of `dopri5.f`.

use nalgebra::SVector;

use super::lane::Lane;

/// Safety factor on the optimal step.
pub const SAFETY: f64 = 0.9;
/// Smallest allowed ratio `h_new / h` (Hairer's `FAC1`).
pub const MIN_FACTOR: f64 = 0.2;
/// Largest allowed ratio `h_new / h` (Hairer's `FAC2`).
pub const MAX_FACTOR: f64 = 10.0;
/// Weight of the previous error in the PI controller (Hairer's `BETA`, "Lund stabilisation").
pub const BETA: f64 = 0.04;
/// Exponent of the current error: `1/5 − 0.75 β` (Hairer's `EXPO1`).
pub const EXPO1: f64 = 0.2 - BETA * 0.75;
/// Floor of the remembered error, so a tiny error does not blow up the next step.
pub const MIN_ERR_OLD: f64 = 1e-4;

/// PI step-size controller state.
///
/// `dopri5.f` computes `err^EXPO1 / err_old^BETA` with two `pow` calls per step; here
/// `err_old^BETA` is kept from the previous step and `err^EXPO1`, `err^BETA` come from one
/// logarithm and two exponentials (equal to the `pow` forms to a few ulp).
#[derive(Clone, Copy, Debug)]
pub struct PiController {
    /// `max(err_old, MIN_ERR_OLD)^BETA`.
    err_old_beta: f64,
}

impl Default for PiController {
    fn default() -> Self {
        Self {
            err_old_beta: (BETA * MIN_ERR_OLD.ln()).exp(),
        }
    }
}

impl PiController {
    /// Forgets the error history (after a jump the old error says nothing about the new state).
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// New step size after an accepted step with scaled error `err ≤ 1`.
    pub fn accept(&mut self, h: f64, err: f64) -> f64 {
        let ln_err = err.ln();
        self.accept_with(h, expo1_power(ln_err), beta_power(ln_err))
    }

    /// [`PiController::accept`] given `err^EXPO1` and `max(err, MIN_ERR_OLD)^BETA`
    /// ([`expo1_power`], [`beta_power`]; the ensemble computes them in lanes).
    pub fn accept_with(&mut self, h: f64, fac11: f64, err_beta: f64) -> f64 {
        let fac = fac11 / self.err_old_beta;
        let fac = (fac / SAFETY).clamp(1.0 / MAX_FACTOR, 1.0 / MIN_FACTOR);
        self.err_old_beta = err_beta;
        h / fac
    }

    /// New step size after a rejected step with scaled error `err > 1`.
    pub fn reject(&self, h: f64, err: f64) -> f64 {
        self.reject_with(h, expo1_power(err.ln()))
    }

    /// [`PiController::reject`] given `err^EXPO1`.
    pub fn reject_with(&self, h: f64, fac11: f64) -> f64 {
        h / (fac11 / SAFETY).min(1.0 / MIN_FACTOR)
    }
}

/// `err^EXPO1` from `ln err`, in any lane type.
#[inline(always)]
pub fn expo1_power<L: Lane>(ln_err: L) -> L {
    (L::splat(EXPO1) * ln_err).exp()
}

/// `max(err, MIN_ERR_OLD)^BETA` from `ln err`, in any lane type.
#[inline(always)]
pub fn beta_power<L: Lane>(ln_err: L) -> L {
    (L::splat(BETA) * ln_err.max(L::splat(MIN_ERR_OLD.ln()))).exp()
}

/// Hairer's initial step guess for a method of order `order` (one extra `f` evaluation,
/// done by the caller: `f1 = f(t0 + h0, y0 + h0 f0)` for the returned trial `h0`).
///
/// Returns `(h0, y_trial)`; call [`initial_step_finish`] with `f1`.
pub fn initial_step_trial<const N: usize>(
    y0: &SVector<f64, N>,
    f0: &SVector<f64, N>,
    rtol: &SVector<f64, N>,
    atol: &SVector<f64, N>,
    max_step: f64,
) -> (f64, SVector<f64, N>, f64) {
    let mut dnf = 0.0;
    let mut dny = 0.0;
    for i in 0..N {
        let sk = atol[i] + rtol[i] * y0[i].abs();
        dnf += (f0[i] / sk).powi(2);
        dny += (y0[i] / sk).powi(2);
    }
    let h = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        (dny / dnf).sqrt() * 0.01
    };
    let h = h.min(max_step);
    (h, y0 + f0 * h, dnf)
}

/// Second half of Hairer's initial step: uses `f1 = f(t0 + h, y0 + h f0)`.
#[allow(clippy::too_many_arguments)]
pub fn initial_step_finish<const N: usize>(
    h: f64,
    dnf: f64,
    y0: &SVector<f64, N>,
    f0: &SVector<f64, N>,
    f1: &SVector<f64, N>,
    rtol: &SVector<f64, N>,
    atol: &SVector<f64, N>,
    max_step: f64,
    order: u32,
) -> f64 {
    let mut der2 = 0.0;
    for i in 0..N {
        let sk = atol[i] + rtol[i] * y0[i].abs();
        der2 += ((f1[i] - f0[i]) / sk).powi(2);
    }
    let der2 = der2.sqrt() / h;
    let der12 = der2.abs().max(dnf.sqrt());
    let h1 = if der12 <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(1.0 / f64::from(order))
    };
    (100.0 * h).min(h1).min(max_step)
}
