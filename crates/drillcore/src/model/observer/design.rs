//! The observer's design in the core: the matrices A, B, C, w of the observer model and the
//! steady-state Kalman gain L, continuous or for a sample period — the port of
//! `drillstring.observer.design_observer` for the configuration the core runs (the load-torque
//! state, the four surface measurements of [`meas`](super::meas), the default noise
//! intensities). Python keeps its scipy design as the independent check
//! (`tests/test_observer_design.py`).
//!
//! Model (docs/model.md, "observer"): the reduced model of Eqs. 18–20 with J_d = J_rt + n² J_m,
//! augmented with the load torque τ entering the bit equation as −τ/J:
//!
//! ```text
//! ż₁ = z₄ − z₃
//! ż₂ = z₃
//! ż₃ = (k_T z₁ − c_rt z₃ + n K_m z₅) / J_d − c_rt ω_d / J_d
//! ż₄ = (−k_T z₁ − c_v z₄ − τ) / J
//! ż₅ = (u − n K_m z₃ − R_m z₅) / L
//! τ̇  = 0 (a random walk)
//! ```
//!
//! so w = (0, 0, −c_rt ω_d / J_d, 0, 0, 0) (the viscous torque c_v ω_d is part of τ). The
//! gain minimises the steady-state error covariance for white process noise of intensity
//! W = diag(10⁻⁶, 10⁻⁶, 10⁻⁶, 1, 10⁻⁶, 10⁶) and measurement noise V = diag(10⁻⁶, 10⁻⁴, 10⁻²,
//! 10²):
//!
//! * continuous: L = P Cᵀ V⁻¹ with P the stabilising solution of A P + P Aᵀ − P Cᵀ V⁻¹ C P +
//!   W = 0 (the CARE of (Aᵀ, Cᵀ, W, V));
//! * sampled at T > 0: the discrete prediction estimator of the zero-order-hold model,
//!   L = Φ P Cᵀ (C P Cᵀ + V_d)⁻¹ with Φ = e^{A T}, W_d = ∫₀ᵀ e^{A s} W e^{Aᵀ s} ds (Van Loan,
//!   "Computing integrals involving the matrix exponential", IEEE TAC 23 (1978) 395–404),
//!   V_d = V / T and P from the DARE P = Φ P Φᵀ − Φ P Cᵀ (C P Cᵀ + V_d)⁻¹ C P Φᵀ + W_d.
//!
//! The Riccati equations are solved by the crate-private `riccati` module (structure-preserving
//! doubling); a design that fails (no stabilising solution, not finite) is an
//! [`ObserverError::Design`] naming `controller.kind`.

use nalgebra::{DMatrix, SMatrix};

use super::riccati::{solve_care, solve_dare, RiccatiError};
use super::{
    zidx, ObserverController, ObserverError, ObserverStart, ObserverVector, N_MEAS, N_OBS,
};
use crate::model::{Derived, ModelError, Params};

/// Process-noise intensities W (diagonal) on ẑ: on the bit acceleration (the unknown bit
/// torque makes it the least certain), on the load-torque random walk (N² m² / s) and a small
/// one on the other states. Python: `drillstring.observer._PROCESS_NOISE`.
pub const PROCESS_NOISE: [f64; N_OBS] = [1e-6, 1e-6, 1e-6, 1.0, 1e-6, 1e6];

/// Measurement-noise intensities V (diagonal) of the rows of [`meas`](super::meas), in the
/// units of each measurement squared times s. Python: `drillstring.observer._MEASUREMENT_NOISE`.
pub const MEASUREMENT_NOISE: [f64; N_MEAS] = [1e-6, 1e-4, 1e-2, 1e2];

type ObsMatrix = SMatrix<f64, N_OBS, N_OBS>;
type OutMatrix = SMatrix<f64, N_MEAS, N_OBS>;

/// A Riccati solver of [`riccati`](super::riccati) on dynamic matrices: X from (A, G, H).
type Solver = fn(&DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>) -> Result<DMatrix<f64>, RiccatiError>;

/// X of a Riccati equation of the n × n (A, G, H), solved on dynamic matrices.
fn riccati(
    solve: Solver,
    a: &ObsMatrix,
    g: &ObsMatrix,
    h: &ObsMatrix,
) -> Result<ObsMatrix, RiccatiError> {
    let dynamic = |m: &ObsMatrix| DMatrix::from_column_slice(N_OBS, N_OBS, m.as_slice());
    let x = solve(&dynamic(a), &dynamic(g), &dynamic(h))?;
    Ok(ObsMatrix::from_column_slice(x.as_slice()))
}

/// (A, B) of the observer model (module documentation), as
/// `drillstring.observer.observer_model(params)` builds them.
pub fn observer_model(params: &Params) -> (ObsMatrix, ObserverVector) {
    let d = Derived::new(params);
    let p = params;
    let (jd, j, kt) = (d.j_drive, d.j, d.k_t);
    let nkm = p.n * p.k_m;
    let mut a = ObsMatrix::zeros();
    a[(0, 2)] = -1.0;
    a[(0, 3)] = 1.0;
    a[(1, 2)] = 1.0;
    a[(2, 0)] = kt / jd;
    a[(2, 2)] = -p.c_rt / jd;
    a[(2, 4)] = nkm / jd;
    a[(3, 0)] = -kt / j;
    a[(3, 3)] = -d.c_v / j;
    a[(3, 5)] = -1.0 / j;
    a[(4, 2)] = -nkm / p.l_m;
    a[(4, 4)] = -p.r_m / p.l_m;
    let mut b = ObserverVector::zeros();
    b[zidx::CURRENT] = 1.0 / p.l_m;
    (a, b)
}

/// C of the four measurements (table angle, table speed, current, top torque = −k_T z₁), as
/// `drillstring.observer.measurement_matrix(params)`.
pub fn measurement_matrix(params: &Params) -> OutMatrix {
    let mut c = OutMatrix::zeros();
    c[(0, zidx::TABLE_ANGLE)] = 1.0;
    c[(1, zidx::TABLE_SPEED)] = 1.0;
    c[(2, zidx::CURRENT)] = 1.0;
    c[(3, zidx::TWIST)] = -Derived::new(params).k_t;
    c
}

/// w of the observer model at the desired speed `omega_d`: only the rotary-table damping
/// −c_rt ω_d / J_d remains (`drillstring.observer.observer_drift(params)` at
/// `omega_d = params.omega_d`).
pub fn observer_drift(params: &Params, omega_d: f64) -> ObserverVector {
    let mut w = ObserverVector::zeros();
    w[zidx::TABLE_SPEED] = -params.c_rt * omega_d / Derived::new(params).j_drive;
    w
}

/// (e^{A T}, ∫₀ᵀ e^{A s} W e^{Aᵀ s} ds) from one exponential of [[−A, W], [0, Aᵀ]] T
/// (Van Loan 1978): with E its exponential, Φ = E₂₂ᵀ and W_d = Φ E₁₂.
fn van_loan(a: &ObsMatrix, w: &ObsMatrix, period: f64) -> (ObsMatrix, ObsMatrix) {
    let mut block = SMatrix::<f64, { 2 * N_OBS }, { 2 * N_OBS }>::zeros();
    block
        .fixed_view_mut::<N_OBS, N_OBS>(0, 0)
        .copy_from(&(-a * period));
    block
        .fixed_view_mut::<N_OBS, N_OBS>(0, N_OBS)
        .copy_from(&(w * period));
    block
        .fixed_view_mut::<N_OBS, N_OBS>(N_OBS, N_OBS)
        .copy_from(&(a.transpose() * period));
    let e = block.exp();
    let phi = e.fixed_view::<N_OBS, N_OBS>(N_OBS, N_OBS).transpose();
    let w_d = phi * e.fixed_view::<N_OBS, N_OBS>(0, N_OBS);
    (phi, 0.5 * (w_d + w_d.transpose()))
}

impl ObserverController {
    /// The observer-based LQR of `controller.kind = "lqr_observer"` designed in the core: the
    /// model, measurement matrix and drift of the module documentation at `params.omega_d`,
    /// the steady-state Kalman gain for `period` (0: the continuous observer; T > 0: the
    /// discrete prediction estimator of the zero-order-hold model at T) and the Eq. 21 gains
    /// `k` on the estimate. The observer starts from the off-bottom steady state
    /// ([`ObserverStart::OffBottom`]).
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] for parameters outside the schema's ranges,
    /// [`ModelError::InvalidOption`] for a negative or non-finite `period` or gain, and
    /// [`ObserverError::Design`] when the Riccati equation has no stabilising solution.
    pub fn design(params: &Params, period: f64, k: [f64; 5]) -> Result<Self, ModelError> {
        params.validate()?;
        if !(period.is_finite() && period >= 0.0) {
            return Err(ModelError::InvalidOption {
                field: "controller.period",
                value: period,
                allowed: ">= 0 and finite (s; 0 = the continuous observer)",
            });
        }
        let (a, b) = observer_model(params);
        let c = measurement_matrix(params);
        let w = ObsMatrix::from_diagonal(&ObserverVector::from(PROCESS_NOISE));
        let v = SMatrix::<f64, N_MEAS, N_MEAS>::from_diagonal(&MEASUREMENT_NOISE.into());
        let fail = |reason: String| ObserverError::Design { period, reason };
        let l = if period == 0.0 {
            let v_inv = v.map_diagonal(|x| 1.0 / x);
            let v_inv = SMatrix::<f64, N_MEAS, N_MEAS>::from_diagonal(&v_inv);
            let p = riccati(solve_care, &a.transpose(), &(c.transpose() * v_inv * c), &w)
                .map_err(|e| fail(e.to_string()))?;
            p * c.transpose() * v_inv
        } else {
            let (phi, w_d) = van_loan(&a, &w, period);
            let v_d = v / period;
            let v_d_inv =
                SMatrix::<f64, N_MEAS, N_MEAS>::from_diagonal(&v_d.map_diagonal(|x| 1.0 / x));
            let p = riccati(
                solve_dare,
                &phi.transpose(),
                &(c.transpose() * v_d_inv * c),
                &w_d,
            )
            .map_err(|e| fail(e.to_string()))?;
            let s = (c * p * c.transpose() + v_d)
                .lu()
                .try_inverse()
                .ok_or_else(|| fail("C P Cᵀ + V_d is singular".into()))?;
            phi * p * c.transpose() * s
        };
        if !l.iter().all(|x| x.is_finite()) {
            return Err(fail("the gain is not finite".into()).into());
        }
        let observer = ObserverController {
            a,
            b,
            c,
            l,
            w: observer_drift(params, params.omega_d),
            k,
            start: ObserverStart::OffBottom,
            design_period: period,
        };
        observer.validate()?;
        Ok(observer)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table1() -> Params {
        crate::config::RunConfig::default().params
    }

    /// Observer poles: A − L C in the left half-plane (continuous), Φ − L C inside the unit
    /// circle (sampled); the Riccati solutions behind them are checked in `riccati`.
    #[test]
    fn the_designed_observers_are_stable() {
        let p = table1();
        let o = ObserverController::design(&p, 0.0, [0.0; 5]).unwrap();
        let re = (o.a - o.l * o.c)
            .complex_eigenvalues()
            .iter()
            .map(|z| z.re)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(re < 0.0, "largest real part {re}");
        for period in [0.002, 0.01, 0.05] {
            let o = ObserverController::design(&p, period, [0.0; 5]).unwrap();
            let phi = (o.a * period).exp();
            let rho = (phi - o.l * o.c)
                .complex_eigenvalues()
                .iter()
                .map(|z| z.norm())
                .fold(0.0, f64::max);
            assert!(rho < 1.0, "T = {period}: spectral radius {rho}");
        }
    }

    /// Van Loan's Φ is e^{A T} and W_d solves the discrete Lyapunov relation
    /// W_d = ∫₀ᵀ …: d/dT W_d = A W_d + W_d Aᵀ + W, checked by a central difference.
    #[test]
    fn van_loan_gives_the_exponential_and_the_noise_integral() {
        let (a, _) = observer_model(&table1());
        let w = ObsMatrix::from_diagonal(&ObserverVector::from(PROCESS_NOISE));
        let t = 0.01;
        let (phi, w_d) = van_loan(&a, &w, t);
        assert!((phi - (a * t).exp()).norm() <= 1e-12 * phi.norm());
        let h = 1e-5;
        let (_, up) = van_loan(&a, &w, t + h);
        let (_, down) = van_loan(&a, &w, t - h);
        let rate = (up - down) / (2.0 * h);
        let want = a * w_d + w_d * a.transpose() + w;
        assert!((rate - want).norm() <= 1e-6 * want.norm());
    }

    #[test]
    fn a_bad_period_names_the_key() {
        let e = ObserverController::design(&table1(), -1.0, [0.0; 5]).unwrap_err();
        assert!(e.to_string().contains("controller.period"), "{e}");
        let e = ObserverController::design(&table1(), f64::NAN, [0.0; 5]).unwrap_err();
        assert!(e.to_string().contains("controller.period"), "{e}");
    }
}
