//! Collar/borehole-wall contact as both the equations of motion ([`super::rhs`]) and the impact
//! map ([`super::wall`]) see it: the contact modes and the coefficient matrices of the rolling
//! and sliding problems, shared because the impact equations (15)–(17) are the time integrals
//! of the sustained-contact equations.

use nalgebra::Matrix3;

use super::Model;

/// Contact between collar and borehole wall, as seen by the right-hand side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WallContact {
    /// No wall force (free flight between impacts, or no wall at all).
    Free,
    /// Sustained contact, rolling without slip: r = clearance and r θ̇ + R φ̇ = 0 are held by the
    /// constraint forces F_r, F_θ (with Baumgarte stabilisation of the drift).
    Rolling,
    /// Sustained contact, sliding: r = clearance held by F_r, F_θ = −μ_w F_r `direction`, where
    /// `direction` (±1) is the sign of the slip velocity r θ̇ + R φ̇.
    Sliding {
        /// Sign of the slip velocity, ±1.
        direction: f64,
    },
    /// Compliant wall: F_r = max(k_w (r − c) + c_w ṙ, 0) when r > c, regularised Coulomb
    /// friction F_θ = −μ_w F_r tanh(v_s / v_eps).
    Compliant {
        /// Wall stiffness, N/m.
        k_w: f64,
        /// Wall damping, N s/m.
        c_w: f64,
        /// Slip-velocity scale of the friction regularisation, m/s.
        v_eps: f64,
    },
}

/// Coefficients of the rolling problem, unknowns (Δφ̇, P_r, P_θ) of an impact or (φ̈, F_r, F_θ)
/// of sustained contact: the impact equations (15)–(17) are the time integrals of the contact
/// equations, so both linear systems share this matrix and differ in their right-hand sides.
/// `sn` = sin(φ − θ), `lever` = R − e_0 cos(φ − θ).
pub(crate) fn rolling_matrix(model: &Model, sn: f64, lever: f64) -> Matrix3<f64> {
    let m = model.derived.m_lat;
    let e0 = model.params.e_0;
    Matrix3::new(
        -m * e0 * sn,
        1.0,
        0.0,
        -m * lever,
        0.0,
        -1.0,
        model.derived.j,
        e0 * sn,
        -lever,
    )
}

/// Coefficients of the sliding problem with F_θ = −μσ F_r, unknowns (Δφ̇, r Δθ̇, P_r) of an
/// impact or (φ̈, a_θ, F_r) of sustained contact (see [`rolling_matrix`]); `co` = cos(φ − θ).
pub(crate) fn sliding_matrix(
    model: &Model,
    sn: f64,
    co: f64,
    lever: f64,
    mu_sigma: f64,
) -> Matrix3<f64> {
    let m = model.derived.m_lat;
    let e0 = model.params.e_0;
    Matrix3::new(
        -m * e0 * sn,
        0.0,
        1.0,
        m * e0 * co,
        m,
        mu_sigma,
        model.derived.j,
        0.0,
        e0 * sn + mu_sigma * lever,
    )
}
