//! The equations of motion, Eqs. 1–6, as a pure function of (t, state, V_c, wall contact).
//!
//! Lateral motion is integrated in Cartesian coordinates (X, Y) of the collar geometric centre
//! O. Eqs. 1–2 are Newton's law for the mass centre G = O + e_0 (cos φ, sin φ) with mass
//! M = m + m_f:
//!
//! ```text
//! M Ẍ + k X + c_h|v| Ẋ = M e_0 (φ̇² cos φ + φ̈ sin φ) + F_X
//! M Ÿ + k Y + c_h|v| Ẏ = M e_0 (φ̇² sin φ − φ̈ cos φ) + F_Y
//! ```
//!
//! and Eq. 3 is the moment balance about G,
//!
//! ```text
//! J φ̈ + k_T(φ − φ_rt) + c_v φ̇ + c_h|v| e_0 (Ẋ sin φ − Ẏ cos φ) [+ k e_0 (X sin φ − Y cos φ)]
//!     = −T + F_θ [R − e_0 cos(φ − θ)] − F_r e_0 sin(φ − θ)
//! ```
//!
//! where the bracketed elastic moment is on by default (`ModelOptions::elastic_moment`). With
//! known contact forces the system is triangular: φ̈ from Eq. 3, then Ẍ, Ÿ. In sustained wall
//! contact the constraint forces are unknowns and a 3×3 linear system is solved.

use nalgebra::Vector3;

use super::bit;
use super::contact::{self, WallContact};
use super::state::{idx, State};
use super::Model;

/// The forces computed on the way to the time derivative.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Forces {
    /// WOB F (Eq. 9), N.
    pub wob: f64,
    /// TOB T (Eq. 11), N m.
    pub tob: f64,
    /// Radial wall force F_r (positive pushing the collar towards the axis), N.
    pub f_r: f64,
    /// Tangential wall force F_θ (along e_θ on the collar), N.
    pub f_theta: f64,
    /// Bending stiffness k(F, T) (A.4) in force, N/m.
    pub k: f64,
}

/// The time derivative of the internal state and the forces ([`accelerations`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rates {
    /// d/dt of the internal state.
    pub dy: State,
    /// The forces.
    pub forces: Forces,
}

/// WOB F (Eq. 9) at the internal state `y`; `sin_phi` gives sin φ, asked for only when
/// n_b = 1 (then s = s_0 sin φ, shared with the caller's `sin_cos`). Zero off bottom or with
/// `bit_contact` off. The right-hand side, the run summary and the derived signals all take
/// the WOB from here, so they agree bitwise.
#[inline]
pub fn wob_at(model: &Model, y: &State, sin_phi: impl FnOnce() -> f64) -> f64 {
    let p = &model.params;
    if !model.options.bit_contact {
        return 0.0;
    }
    let s = if model.n_b_is_one {
        p.s_0 * sin_phi()
    } else {
        bit::surface(p, y[idx::PHI])
    };
    let f = bit::wob(p, y[idx::AX], s);
    if f > 0.0 {
        f
    } else {
        0.0
    }
}

/// WOB F (Eq. 9, [`wob_at`]) and TOB T (Eq. 11) at the internal state `y`, given `sin φ`.
#[inline]
pub fn bit_forces(model: &Model, y: &State, sin_phi: f64) -> (f64, f64) {
    let f = wob_at(model, y, || sin_phi);
    if f > 0.0 {
        let speed = bit::speed_factor(&model.params, y[idx::PHI_DOT]);
        (
            f,
            f * (model.friction_lever * speed + model.derived.tob_cutting),
        )
    } else {
        (0.0, 0.0)
    }
}

/// The right-hand side of Eqs. 1–6 at time `t`, internal state `y`, motor voltage `v_c` and
/// wall contact `wall`, and the forces on the way. See [`accelerations_into`].
#[inline]
pub fn accelerations(model: &Model, t: f64, y: &State, v_c: f64, wall: WallContact) -> Rates {
    let mut dy = State::zeros();
    let forces = accelerations_into(model, t, y, v_c, wall, &mut dy);
    Rates { dy, forces }
}

/// The right-hand side of Eqs. 1–6 at time `t`, internal state `y`, motor voltage `v_c` and
/// wall contact `wall`, written into `dy` (every component); returns the forces. Pure,
/// allocation-free; transcendentals: sin/cos φ (sin(n_b φ) shared when n_b = 1), tanh φ̇
/// (only on bottom), and square roots. (Writing into the caller's buffer instead of returning
/// the state saves the integrator a copy whose wide loads would stall on the scalar stores.)
#[inline]
pub fn accelerations_into(
    model: &Model,
    _t: f64,
    y: &State,
    v_c: f64,
    wall: WallContact,
    dy: &mut State,
) -> Forces {
    let p = &model.params;
    let d = &model.derived;
    let o = &model.options;
    let inv = &model.inv;

    let (x, xd, yy, yd) = (y[idx::X], y[idx::X_DOT], y[idx::Y], y[idx::Y_DOT]);
    let phi = y[idx::PHI];
    let phid = y[idx::PHI_DOT];
    let phirt = y[idx::PHI_RT];
    let phirtd = y[idx::PHI_RT_DOT];
    let cur = y[idx::CURRENT];
    let ax = y[idx::AX];
    let axd = y[idx::AX_DOT];

    let (sphi, cphi) = libm::sincos(phi);

    let (wob, tob) = bit_forces(model, y, sphi);
    let k = d.bending_stiffness(wob, tob);

    // Known (non-constraint) generalised forces of Eqs. 1–3.
    let vabs = (xd * xd + yd * yd).sqrt();
    let chv = d.c_h * vabs;
    let m = d.m_lat;
    let me0 = m * p.e_0;
    let w2 = phid * phid;
    let mut a_x = -k * x - chv * xd + me0 * w2 * cphi;
    let mut a_y = -k * yy - chv * yd + me0 * w2 * sphi;
    let mut a_phi =
        -d.k_t * (phi - phirt) - d.c_v * phid - chv * p.e_0 * (xd * sphi - yd * cphi) - tob;
    if o.elastic_moment {
        a_phi -= k * p.e_0 * (x * sphi - yy * cphi);
    }

    let (mut f_r, mut f_theta) = (0.0, 0.0);
    let (xdd, ydd, phidd);
    match wall {
        WallContact::Free | WallContact::Compliant { .. } => {
            if let WallContact::Compliant { k_w, c_w, v_eps } = wall {
                let r = x.hypot(yy);
                let pen = r - d.clearance;
                if pen > 0.0 {
                    let (ct, st) = (x / r, yy / r);
                    let rd = xd * ct + yd * st;
                    let vt = -xd * st + yd * ct;
                    let vs = vt + d.r_collar * phid;
                    f_r = (k_w * pen + c_w * rd).max(0.0);
                    f_theta = -p.mu_w * f_r * (vs / v_eps).tanh();
                    let sn = sphi * ct - cphi * st;
                    let co = cphi * ct + sphi * st;
                    a_x += -f_r * ct - f_theta * st;
                    a_y += -f_r * st + f_theta * ct;
                    a_phi += f_theta * (d.r_collar - p.e_0 * co) - f_r * p.e_0 * sn;
                }
            }
            // Triangular: φ̈ first, then Ẍ, Ÿ.
            phidd = a_phi * inv.j;
            xdd = (a_x + me0 * sphi * phidd) * inv.m_lat;
            ydd = (a_y - me0 * cphi * phidd) * inv.m_lat;
        }
        WallContact::Rolling | WallContact::Sliding { .. } => {
            let r = x.hypot(yy);
            let (ct, st) = (x / r, yy / r);
            let rd = xd * ct + yd * st;
            let vt = -xd * st + yd * ct; // r θ̇
            let vs = vt + d.r_collar * phid;
            let sn = sphi * ct - cphi * st; // sin(φ − θ)
            let co = cphi * ct + sphi * st; // cos(φ − θ)
            let a_r_known = a_x * ct + a_y * st;
            let a_t_known = -a_x * st + a_y * ct;
            let beta = o.contact.baumgarte;
            // Radial acceleration of O held so that r → c, ṙ → 0 (Baumgarte).
            let rdd = -2.0 * beta * rd - beta * beta * (r - d.clearance);
            let acc_r = rdd - vt * vt / r; // r̈ − r θ̇²
            let rd_thd = rd * vt / r; // ṙ θ̇
            let lever = d.r_collar - p.e_0 * co;
            let acc_t;
            if let WallContact::Sliding { direction } = wall {
                let mus = p.mu_w * direction;
                // Unknowns (φ̈, a_θ, F_r); F_θ = −μ_w σ F_r.
                let a = contact::sliding_matrix(model, sn, co, lever, mus);
                let b = Vector3::new(a_r_known - m * acc_r, a_t_known, a_phi);
                let z = a.lu().solve(&b).unwrap_or(Vector3::repeat(f64::NAN));
                phidd = z[0];
                acc_t = z[1];
                f_r = z[2];
                f_theta = -mus * f_r;
            } else {
                let gamma = beta;
                // Unknowns (φ̈, F_r, F_θ); a_θ = ṙθ̇ − R φ̈ − γ v_s keeps v_s → 0.
                let a = contact::rolling_matrix(model, sn, lever);
                let b = Vector3::new(
                    a_r_known - m * acc_r,
                    a_t_known - m * (rd_thd - gamma * vs),
                    a_phi,
                );
                let z = a.lu().solve(&b).unwrap_or(Vector3::repeat(f64::NAN));
                phidd = z[0];
                f_r = z[1];
                f_theta = z[2];
                acc_t = rd_thd - d.r_collar * phidd - gamma * vs;
            }
            xdd = acc_r * ct - acc_t * st;
            ydd = acc_r * st + acc_t * ct;
        }
    }

    dy[idx::X] = xd;
    dy[idx::X_DOT] = xdd;
    dy[idx::Y] = yd;
    dy[idx::Y_DOT] = ydd;
    dy[idx::PHI] = phid;
    dy[idx::PHI_DOT] = phidd;
    // Eq. 4.
    dy[idx::PHI_RT] = phirtd;
    dy[idx::PHI_RT_DOT] = (-d.k_t * (phirt - phi) - p.c_rt * phirtd + d.n_k_m * cur) * inv.j_drive;
    // Eq. 5.
    dy[idx::CURRENT] = (v_c - p.r_m * cur - d.n_k_m * phirtd) * inv.l_m;
    // Eq. 6 with F̄ of Eq. 8.
    dy[idx::AX] = axd;
    dy[idx::AX_DOT] = (-p.c_a * axd - d.k_a * ax - wob + model.f_bar) * inv.m_a;

    Forces {
        wob,
        tob,
        f_r,
        f_theta,
        k,
    }
}

/// Kinetic energy of the collar (translation of the mass centre and rotation about it), J.
/// This is the energy the wall impact map must not increase.
pub fn collar_kinetic_energy(model: &Model, y: &State) -> f64 {
    let e0 = model.params.e_0;
    let (s, c) = libm::sincos(y[idx::PHI]);
    let w = y[idx::PHI_DOT];
    let gx = y[idx::X_DOT] - e0 * w * s;
    let gy = y[idx::Y_DOT] + e0 * w * c;
    0.5 * model.derived.m_lat * (gx * gx + gy * gy) + 0.5 * model.derived.j * w * w
}

/// Total energy of the system with the bit off bottom, J: collar kinetic energy, bending
/// k(0,0) r²/2, torsion, table and motor kinetic energy, magnetic L I²/2, axial kinetic and
/// elastic energy and the potential −F̄ x of the constant F̄. Conserved when damping (c_h, c_v,
/// c_a, c_rt, R_m), drive voltage and bit contact are off and `elastic_moment` is on.
pub fn total_energy(model: &Model, y: &State) -> f64 {
    let d = &model.derived;
    let p = &model.params;
    let r2 = y[idx::X] * y[idx::X] + y[idx::Y] * y[idx::Y];
    let tw = y[idx::PHI] - y[idx::PHI_RT];
    collar_kinetic_energy(model, y)
        + 0.5 * d.k_0 * r2
        + 0.5 * d.k_t * tw * tw
        + 0.5 * d.j_drive * y[idx::PHI_RT_DOT] * y[idx::PHI_RT_DOT]
        + 0.5 * p.l_m * y[idx::CURRENT] * y[idx::CURRENT]
        + 0.5 * d.m_a * y[idx::AX_DOT] * y[idx::AX_DOT]
        + 0.5 * d.k_a * y[idx::AX] * y[idx::AX]
        - model.f_bar * y[idx::AX]
}
