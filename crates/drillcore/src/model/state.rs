//! State layouts and the conversions between them.
//!
//! * Public order (every API and output): `[r, ṙ, θ, θ̇, φ, φ̇, φ_rt, φ̇_rt, I, x, ẋ]`.
//! * Internal order (what is integrated): `[X, Ẋ, Y, Ẏ, φ, φ̇, φ_rt, φ̇_rt, I, x, ẋ]` with
//!   X = r cos θ, Y = r sin θ, which is not singular on the borehole axis r = 0.
//!
//! Components 4..11 are the same in both orders.

use nalgebra::SVector;

/// The integrated (internal, Cartesian) state.
pub type State = SVector<f64, 11>;

/// Indices into the internal state.
pub mod idx {
    /// X = r cos θ, m.
    pub const X: usize = 0;
    /// Ẋ, m/s.
    pub const X_DOT: usize = 1;
    /// Y = r sin θ, m.
    pub const Y: usize = 2;
    /// Ẏ, m/s.
    pub const Y_DOT: usize = 3;
    /// Collar (bit) angle φ, rad.
    pub const PHI: usize = 4;
    /// Bit speed φ̇, rad/s.
    pub const PHI_DOT: usize = 5;
    /// Rotary table angle φ_rt, rad.
    pub const PHI_RT: usize = 6;
    /// Table speed φ̇_rt, rad/s.
    pub const PHI_RT_DOT: usize = 7;
    /// Motor current I, A.
    pub const CURRENT: usize = 8;
    /// Axial bit displacement x (positive into the formation), m.
    pub const AX: usize = 9;
    /// Axial velocity ẋ, m/s.
    pub const AX_DOT: usize = 10;
}

/// Indices into the public state.
pub mod pub_idx {
    /// Lateral displacement r of the collar geometric centre, m.
    pub const R: usize = 0;
    /// ṙ, m/s.
    pub const R_DOT: usize = 1;
    /// Whirl angle θ, rad, in (−π, π].
    pub const THETA: usize = 2;
    /// θ̇, rad/s.
    pub const THETA_DOT: usize = 3;
}

/// Names of the public state components, in order.
pub const PUBLIC_NAMES: [&str; 11] = [
    "r",
    "r_dot",
    "theta",
    "theta_dot",
    "phi",
    "phi_dot",
    "phi_rt",
    "phi_rt_dot",
    "current",
    "x",
    "x_dot",
];

/// Public (polar) state → internal (Cartesian) state.
pub fn to_internal(s: &[f64; 11]) -> State {
    let (r, rd, th, thd) = (s[0], s[1], s[2], s[3]);
    let (sn, cs) = th.sin_cos();
    let mut y = State::zeros();
    y[idx::X] = r * cs;
    y[idx::Y] = r * sn;
    y[idx::X_DOT] = rd * cs - r * thd * sn;
    y[idx::Y_DOT] = rd * sn + r * thd * cs;
    y.as_mut_slice()[4..].copy_from_slice(&s[4..]);
    y
}

/// Internal (Cartesian) state → public (polar) state. On the axis (r = 0) θ and θ̇ are
/// undefined and reported as 0; θ is `atan2(Y, X)` in (−π, π].
pub fn to_public(y: &State) -> [f64; 11] {
    let (x, xd, yy, yd) = (y[idx::X], y[idx::X_DOT], y[idx::Y], y[idx::Y_DOT]);
    let r = (x * x + yy * yy).sqrt();
    let mut s = [0.0; 11];
    s[0] = r;
    if r > 0.0 {
        s[1] = (x * xd + yy * yd) / r;
        s[2] = yy.atan2(x);
        s[3] = (x * yd - yy * xd) / (r * r);
    } else {
        s[1] = xd.hypot(yd);
    }
    s[4..].copy_from_slice(&y.as_slice()[4..]);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let s = [
            0.05, -0.3, 2.0, 4.5, 1.0, 11.0, 1.1, 11.6, 180.0, 0.004, 0.01,
        ];
        let back = to_public(&to_internal(&s));
        for i in 0..11 {
            assert!(
                (back[i] - s[i]).abs() < 1e-12,
                "{i}: {} vs {}",
                back[i],
                s[i]
            );
        }
    }
}
