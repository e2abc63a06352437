//! Bit/formation interaction, Eqs. 7–14: formation surface, WOB from the contact stiffness,
//! TOB from friction and cutting.

use crate::integrate::lane::Lane;

use super::params::{Derived, Params};

/// How the TOB of Eq. 11 is read (docs/model.md): the length, the friction arm, that multiplies
/// μ f(φ̇), which Eq. 11 does not print.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum TobModel {
    /// T = F [μ f(φ̇) r_h + ζ sqrt(r_h δ_c)]: the friction term scaled by the bit radius so that
    /// both terms are lengths (≈ 7.8 kN m at Table 1). The default.
    #[default]
    RadiusScaled,
    /// T = F [μ f(φ̇) + ζ sqrt(r_h δ_c)], the paper's formula as printed (≈ 35 kN m at Table 1).
    Literal,
    /// T = F [μ f(φ̇) 2 r_h / 3 + ζ sqrt(r_h δ_c)]: the friction torque of a flat bit with a
    /// uniform contact pressure, μ F d_h / 3 (≈ 5.2 kN m at Table 1).
    FlatBit,
    /// T = F [μ f(φ̇) a + ζ sqrt(r_h δ_c)] with the friction arm a given in metres (> 0, finite;
    /// checked by [`ModelOptions::validate`](super::ModelOptions::validate) as `friction_arm`).
    Arm(f64),
}

impl TobModel {
    /// The friction arm of Eq. 11, m: r_h, 1 (literal: μ f(φ̇) taken as a length in metres),
    /// 2 r_h / 3 or the given arm.
    pub fn friction_arm(self, d: &Derived) -> f64 {
        match self {
            TobModel::RadiusScaled => d.r_h,
            TobModel::Literal => 1.0,
            TobModel::FlatBit => 2.0 * d.r_h / 3.0,
            TobModel::Arm(a) => a,
        }
    }
}

/// Formation surface elevation s = s_0 sin(n_b φ), Eq. 10, m.
#[inline(always)]
pub fn surface<L: Lane>(s_0: L, n_b: L, phi: L) -> L {
    s_0 * (n_b * phi).map(libm::sin)
}

/// WOB of Eq. 9: k_c (x − s) when x ≥ s, else 0 (bit off bottom), N.
#[inline(always)]
pub fn wob<L: Lane>(k_c: L, x: L, s: L) -> L {
    let pen = x - s;
    L::select(pen.ge(L::splat(0.0)), k_c * pen, L::splat(0.0))
}

/// Speed factor f(φ̇) = tanh φ̇ + α_1 φ̇ / (1 + α_2 φ̇²), Eq. 14 (φ̇ in rad/s).
#[inline(always)]
pub fn speed_factor<L: Lane>(alpha_1: L, alpha_2: L, phi_dot: L) -> L {
    tanh(phi_dot) + alpha_1 * phi_dot / (L::splat(1.0) + alpha_2 * phi_dot * phi_dot)
}

/// tanh x, for |x| ≥ 1 as 1 − 2/(e^{2|x|} + 1) with the sign of x (one `exp`; libm's `tanh`
/// costs an `expm1` and is, at the drilling speeds of Table 1, a fifth of a run), else libm's
/// `tanh`. At `f64` within 2 ulp of libm's `tanh` everywhere (no cancellation for |x| ≥ 1,
/// where the result is ≥ 0.76); ±1 beyond |x| ≈ 19, NaN for NaN. In lanes the exp is the
/// vector one ([`Lane::exp`]).
#[inline(always)]
pub fn tanh<L: Lane>(x: L) -> L {
    let one = L::splat(1.0);
    let a = x.abs();
    let big = a.ge(one);
    let t = if L::any(big) {
        (one - L::splat(2.0) / ((L::splat(2.0) * a).exp() + one)).copysign(x)
    } else {
        x
    };
    if L::all(big) {
        t
    } else {
        x.select_else(big, t, f64::tanh)
    }
}

/// The friction lever of Eq. 11 under `model`: μ times the friction arm
/// ([`TobModel::friction_arm`]); μ r_h (radius-scaled), μ (literal), 2 μ r_h / 3 (flat bit) or
/// μ a (given arm a).
#[inline]
pub fn friction_lever(p: &Params, d: &Derived, model: TobModel) -> f64 {
    p.mu * model.friction_arm(d)
}

/// TOB of Eq. 11, N m: T = F [lever · f(φ̇) + ζ sqrt(r_h δ_c)], lever per [`TobModel`].
#[inline]
pub fn tob(p: &Params, d: &Derived, model: TobModel, wob: f64, phi_dot: f64) -> f64 {
    wob * (friction_lever(p, d, model) * speed_factor(p.alpha_1, p.alpha_2, phi_dot)
        + d.tob_cutting)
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
        let flat = tob(&p, &d, TobModel::FlatBit, p.f_0, p.omega_d);
        let cut = p.f_0 * d.tob_cutting;
        let radius = tob(&p, &d, TobModel::RadiusScaled, p.f_0, p.omega_d);
        // The friction part scales with the arm: 2/3 of the radius-scaled one.
        assert!(
            ((flat - cut) / (radius - cut) - 2.0 / 3.0).abs() < 1e-12,
            "{flat}"
        );
        let arm = tob(&p, &d, TobModel::Arm(2.0 * d.r_h / 3.0), p.f_0, p.omega_d);
        assert!((arm - flat).abs() < 1e-9 * flat, "{arm} {flat}");
    }

    #[test]
    fn tanh_is_within_two_ulp_of_libm() {
        let ulp = |v: f64| f64::from_bits(v.abs().to_bits() + 1) - v.abs();
        let mut worst: f64 = 0.0;
        for k in 0..=200_000 {
            // 0 … 40 in steps of 2e-4, both signs, and the boundary at 1 from both sides.
            let x = f64::from(k) * 2e-4;
            for x in [x, -x, 1.0 - f64::EPSILON, 1.0 + f64::EPSILON] {
                let want = x.tanh();
                let got = tanh(x);
                worst = worst.max((got - want).abs() / ulp(want).max(f64::MIN_POSITIVE));
                assert_eq!(got.signum(), want.signum(), "{x}");
            }
        }
        assert!(worst <= 2.0, "{worst} ulp");
        assert_eq!(tanh(30.0), 1.0);
        assert_eq!(tanh(-800.0), -1.0);
        assert!(tanh(f64::NAN).is_nan());
        assert_eq!(tanh(0.0), 0.0);
    }

    #[test]
    fn wob_is_zero_off_bottom() {
        let p = Params::table1();
        assert_eq!(wob(p.k_c, -1e-3, 0.0), 0.0);
        assert_eq!(wob(p.k_c, 4e-3, 0.0), p.k_c * 4e-3);
        assert!(speed_factor(p.alpha_1, p.alpha_2, -3.0) < 0.0);
    }
}
