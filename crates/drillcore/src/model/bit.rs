//! Bit/formation interaction, Eqs. 7–14: formation surface, WOB from the contact stiffness,
//! TOB from friction and cutting.

use super::params::{Derived, Params};

/// How the TOB of Eq. 11 is read (MODEL-NOTES).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TobModel {
    /// T = F [μ f(φ̇) r_h + ζ sqrt(r_h δ_c)]: the friction term scaled by the bit radius so that
    /// both terms are lengths (≈ 7.8 kN m at Table 1). The default.
    #[default]
    RadiusScaled,
    /// T = F [μ f(φ̇) + ζ sqrt(r_h δ_c)], the paper's formula as printed (≈ 35 kN m at Table 1).
    Literal,
}

/// Formation surface elevation s = s_0 sin(n_b φ), Eq. 10, m.
#[inline]
pub fn surface(p: &Params, phi: f64) -> f64 {
    p.s_0 * (p.n_b * phi).sin()
}

/// WOB of Eq. 9: k_c (x − s) when x ≥ s, else 0 (bit off bottom), N.
#[inline]
pub fn wob(p: &Params, x: f64, s: f64) -> f64 {
    let pen = x - s;
    if pen >= 0.0 {
        p.k_c * pen
    } else {
        0.0
    }
}

/// Speed factor f(φ̇) = tanh φ̇ + α_1 φ̇ / (1 + α_2 φ̇²), Eq. 14 (φ̇ in rad/s).
#[inline]
pub fn speed_factor(p: &Params, phi_dot: f64) -> f64 {
    phi_dot.tanh() + p.alpha_1 * phi_dot / (1.0 + p.alpha_2 * phi_dot * phi_dot)
}

/// The friction lever of Eq. 11 under `model`: μ r_h (radius-scaled) or μ (literal).
#[inline]
pub fn friction_lever(p: &Params, d: &Derived, model: TobModel) -> f64 {
    match model {
        TobModel::RadiusScaled => p.mu * d.r_h,
        TobModel::Literal => p.mu,
    }
}

/// TOB of Eq. 11, N m: T = F [lever · f(φ̇) + ζ sqrt(r_h δ_c)], lever per [`TobModel`].
#[inline]
pub fn tob(p: &Params, d: &Derived, model: TobModel, wob: f64, phi_dot: f64) -> f64 {
    wob * (friction_lever(p, d, model) * speed_factor(p, phi_dot) + d.tob_cutting)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tob_at_table1_matches_model_notes() {
        let p = Params::table1();
        let d = p.derived();
        let t = tob(&p, &d, TobModel::RadiusScaled, p.f_0, p.omega_d);
        assert!((t - 7.8e3).abs() < 0.1e3, "{t}");
        let t = tob(&p, &d, TobModel::Literal, p.f_0, p.omega_d);
        assert!((t - 35.4e3).abs() < 0.5e3, "{t}");
    }

    #[test]
    fn wob_is_zero_off_bottom() {
        let p = Params::table1();
        assert_eq!(wob(&p, -1e-3, 0.0), 0.0);
        assert_eq!(wob(&p, 4e-3, 0.0), p.k_c * 4e-3);
        assert!(speed_factor(&p, -3.0) < 0.0);
    }
}
