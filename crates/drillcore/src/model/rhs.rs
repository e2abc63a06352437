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

use nalgebra::{SVector, Vector3};

use crate::integrate::lane::{Lane, Lanes};

use super::bit;
use super::contact::{self, WallContact};
use super::params::Derived;
use super::state::{idx, State};
use super::{Model, Params, Reciprocals};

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

/// The constants the right-hand side reads, in a lane type `L`: one case (`f64`, kept in
/// [`Model::coef`]) or one case per lane (the ensemble engine gathers them from its cases).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coefficients<L> {
    /// Mass eccentricity e_0, m.
    pub e_0: L,
    /// Formation amplitude s_0 (Eq. 10), m.
    pub s_0: L,
    /// Bit factor n_b (Eq. 10).
    pub n_b: L,
    /// Contact stiffness k_c (Eq. 9), N/m.
    pub k_c: L,
    /// α_1, α_2 of Eq. 14.
    pub alpha_1: L,
    /// α_2 of Eq. 14, s²/rad².
    pub alpha_2: L,
    /// Friction lever of Eq. 11 ([`Model::friction_lever`]), m.
    pub friction_lever: L,
    /// Cutting arm ζ sqrt(r_h δ_c) of Eq. 11, m.
    pub tob_cutting: L,
    /// k_0, k_T-coefficient and k_F-coefficient of the bending stiffness (A.4).
    pub k_0: L,
    /// dk/dT of (A.4), 1/m².
    pub k_tob: L,
    /// dk/dF of (A.4), 1/m.
    pub k_wob: L,
    /// Hydrodynamic damping c_h (A.6), kg/m.
    pub c_h: L,
    /// m + m_f times e_0, kg m.
    pub me0: L,
    /// Torsional stiffness k_T (A.5), N m/rad.
    pub k_t: L,
    /// Viscous torsional damping c_v, N m s/rad.
    pub c_v: L,
    /// Rotary-table damping c_rt, N m s/rad.
    pub c_rt: L,
    /// n K_m, N m/A (V s/rad).
    pub n_k_m: L,
    /// Armature resistance R_m, Ω.
    pub r_m: L,
    /// Axial damping c_a, N s/m.
    pub c_a: L,
    /// Axial stiffness k_a, N/m.
    pub k_a: L,
    /// Hook load F̄ (Eq. 8), N.
    pub f_bar: L,
    /// The reciprocals of [`Model::inv`]: 1/J, 1/(m + m_f), 1/(J_rt + n² J_m), 1/L_m, 1/m_a.
    pub inv_j: L,
    /// 1/(m + m_f), 1/kg.
    pub inv_m_lat: L,
    /// 1/(J_rt + n² J_m), 1/(kg m²).
    pub inv_j_drive: L,
    /// 1/L_m, 1/H.
    pub inv_l_m: L,
    /// 1/m_a, 1/kg.
    pub inv_m_a: L,
}

impl Coefficients<f64> {
    /// The coefficients of `model`'s parameters, Appendix A quantities and F̄.
    pub(crate) fn of(
        p: &Params,
        d: &Derived,
        inv: &Reciprocals,
        f_bar: f64,
        friction_lever: f64,
    ) -> Self {
        Self {
            e_0: p.e_0,
            s_0: p.s_0,
            n_b: p.n_b,
            k_c: p.k_c,
            alpha_1: p.alpha_1,
            alpha_2: p.alpha_2,
            friction_lever,
            tob_cutting: d.tob_cutting,
            k_0: d.k_0,
            k_tob: d.k_tob,
            k_wob: d.k_wob,
            c_h: d.c_h,
            me0: d.m_lat * p.e_0,
            k_t: d.k_t,
            c_v: d.c_v,
            c_rt: p.c_rt,
            n_k_m: d.n_k_m,
            r_m: p.r_m,
            c_a: p.c_a,
            k_a: d.k_a,
            f_bar,
            inv_j: inv.j,
            inv_m_lat: inv.m_lat,
            inv_j_drive: inv.j_drive,
            inv_l_m: inv.l_m,
            inv_m_a: inv.m_a,
        }
    }
}

/// Writes `$f` of every coefficient field: the one list of the fields for the lane methods.
macro_rules! each_coefficient {
    ($f:ident) => {
        $f!(
            e_0,
            s_0,
            n_b,
            k_c,
            alpha_1,
            alpha_2,
            friction_lever,
            tob_cutting,
            k_0,
            k_tob,
            k_wob,
            c_h,
            me0,
            k_t,
            c_v,
            c_rt,
            n_k_m,
            r_m,
            c_a,
            k_a,
            f_bar,
            inv_j,
            inv_m_lat,
            inv_j_drive,
            inv_l_m,
            inv_m_a
        )
    };
}

impl<const W: usize> Coefficients<Lanes<W>> {
    /// `c` in every lane.
    pub fn splat(c: &Coefficients<f64>) -> Self {
        macro_rules! build {
            ($($name:ident),*) => { Self { $($name: Lanes::splat(c.$name)),* } };
        }
        each_coefficient!(build)
    }

    /// Lane `i` takes the coefficients `c`.
    pub fn set_lane(&mut self, i: usize, c: &Coefficients<f64>) {
        macro_rules! assign {
            ($($name:ident),*) => {{ $(self.$name.set(i, c.$name);)* }};
        }
        each_coefficient!(assign);
    }
}

/// The switches of the right-hand side: `bool` for one case, one per lane (`[bool; W]`) in the
/// ensemble, so every lane computes its own model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Switches<M = bool> {
    /// `ModelOptions::bit_contact`.
    pub bit_contact: M,
    /// n_b = 1: sin(n_b φ) = sin φ is shared with the lateral equations.
    pub n_b_is_one: M,
    /// `ModelOptions::elastic_moment`.
    pub elastic_moment: M,
}

impl<const W: usize> Switches<[bool; W]> {
    /// Lane `i` takes the switches `sw`.
    pub fn set_lane(&mut self, i: usize, sw: Switches) {
        self.bit_contact[i] = sw.bit_contact;
        self.n_b_is_one[i] = sw.n_b_is_one;
        self.elastic_moment[i] = sw.elastic_moment;
    }
}

/// WOB F (Eq. 9) at bit angle `phi`, axial displacement `ax`; `sin_phi` gives sin φ, asked for
/// only when n_b = 1 (then s = s_0 sin φ). Zero off bottom or with `bit_contact` off.
#[inline(always)]
fn wob_of<L: Lane>(
    c: &Coefficients<L>,
    sw: Switches<L::Mask>,
    phi: L,
    ax: L,
    sin_phi: impl FnOnce() -> L,
) -> L {
    let zero = L::splat(0.0);
    if !L::any(sw.bit_contact) {
        return zero;
    }
    let s = if L::all(sw.n_b_is_one) {
        c.s_0 * sin_phi()
    } else {
        // s_0 sin(n_b φ) (Eq. 10, as bit::surface) where n_b ≠ 1.
        let shared = if L::any(sw.n_b_is_one) {
            sin_phi()
        } else {
            zero
        };
        c.s_0 * (c.n_b * phi).select_else(sw.n_b_is_one, shared, libm::sin)
    };
    let f = L::select(sw.bit_contact, bit::wob(c.k_c, ax, s), zero);
    L::select(f.gt(zero), f, zero)
}

/// WOB F (Eq. 9) and TOB T (Eq. 11) at the internal state `y`, given sin φ.
#[inline(always)]
fn bit_forces_of<L: Lane>(
    c: &Coefficients<L>,
    sw: Switches<L::Mask>,
    y: &SVector<L, 11>,
    sin_phi: L,
) -> (L, L) {
    let zero = L::splat(0.0);
    let f = wob_of(c, sw, y[idx::PHI], y[idx::AX], || sin_phi);
    let on = f.gt(zero);
    if !L::any(on) {
        return (zero, zero);
    }
    let speed = bit::speed_factor(c.alpha_1, c.alpha_2, y[idx::PHI_DOT]);
    (
        f,
        L::select(on, f * (c.friction_lever * speed + c.tob_cutting), zero),
    )
}

/// WOB F (Eq. 9) at the internal state `y`; `sin_phi` gives sin φ, asked for only when
/// n_b = 1 (then s = s_0 sin φ, shared with the caller's `sin_cos`). Zero off bottom or with
/// `bit_contact` off. The right-hand side, the run summary and the derived signals all take
/// the WOB from here, so they agree bitwise.
#[inline]
pub fn wob_at(model: &Model, y: &State, sin_phi: impl FnOnce() -> f64) -> f64 {
    wob_of(
        &model.coef,
        model.switches,
        y[idx::PHI],
        y[idx::AX],
        sin_phi,
    )
}

/// WOB F (Eq. 9, [`wob_at`]) and TOB T (Eq. 11) at the internal state `y`, given `sin φ`.
#[inline]
pub fn bit_forces(model: &Model, y: &State, sin_phi: f64) -> (f64, f64) {
    bit_forces_of(&model.coef, model.switches, y, sin_phi)
}

/// The right-hand side of Eqs. 1–6 at time `t`, internal state `y`, motor voltage `v_c` and
/// wall contact `wall`, and the forces on the way. See [`accelerations_into`].
#[inline]
pub fn accelerations(model: &Model, t: f64, y: &State, v_c: f64, wall: WallContact) -> Rates {
    let mut dy = State::zeros();
    let forces = accelerations_into(model, t, y, v_c, wall, &mut dy);
    Rates { dy, forces }
}

/// What Eqs. 1–3 know before the wall: sin/cos φ, WOB, TOB, the bending stiffness k(F, T)
/// (A.4), the drag c_h|v| and the non-constraint generalised forces of Eqs. 1–3.
struct Known<L> {
    sphi: L,
    cphi: L,
    wob: L,
    tob: L,
    k: L,
    a_x: L,
    a_y: L,
    a_phi: L,
}

#[inline(always)]
fn known<L: Lane>(c: &Coefficients<L>, sw: Switches<L::Mask>, y: &SVector<L, 11>) -> Known<L> {
    let (x, xd, yy, yd) = (y[idx::X], y[idx::X_DOT], y[idx::Y], y[idx::Y_DOT]);
    let (phi, phid) = (y[idx::PHI], y[idx::PHI_DOT]);
    let (sphi, cphi) = phi.sin_cos();
    let (wob, tob) = bit_forces_of(c, sw, y, sphi);
    let k = c.k_0 - tob * c.k_tob - wob * c.k_wob;
    let vabs = (xd * xd + yd * yd).sqrt();
    let chv = c.c_h * vabs;
    let w2 = phid * phid;
    let a_x = -k * x - chv * xd + c.me0 * w2 * cphi;
    let a_y = -k * yy - chv * yd + c.me0 * w2 * sphi;
    let mut a_phi = -c.k_t * (phi - y[idx::PHI_RT])
        - c.c_v * phid
        - chv * c.e_0 * (xd * sphi - yd * cphi)
        - tob;
    if L::any(sw.elastic_moment) {
        let elastic = a_phi - k * c.e_0 * (x * sphi - yy * cphi);
        a_phi = L::select(sw.elastic_moment, elastic, a_phi);
    }
    Known {
        sphi,
        cphi,
        wob,
        tob,
        k,
        a_x,
        a_y,
        a_phi,
    }
}

/// Eqs. 1–3 without constraint forces, triangular: φ̈ first, then Ẍ, Ÿ.
#[inline(always)]
fn triangular<L: Lane>(c: &Coefficients<L>, kn: &Known<L>) -> (L, L, L) {
    let phidd = kn.a_phi * c.inv_j;
    let xdd = (kn.a_x + c.me0 * kn.sphi * phidd) * c.inv_m_lat;
    let ydd = (kn.a_y - c.me0 * kn.cphi * phidd) * c.inv_m_lat;
    (xdd, ydd, phidd)
}

/// Writes the derivative: the kinematic rows, the lateral accelerations `(xdd, ydd, phidd)`,
/// Eq. 4 (table), Eq. 5 (motor) and Eq. 6 with F̄ of Eq. 8 (axial).
#[inline(always)]
fn write_rates<L: Lane>(
    c: &Coefficients<L>,
    y: &SVector<L, 11>,
    v_c: L,
    wob: L,
    (xdd, ydd, phidd): (L, L, L),
    dy: &mut SVector<L, 11>,
) {
    let (phi, phirt, phirtd) = (y[idx::PHI], y[idx::PHI_RT], y[idx::PHI_RT_DOT]);
    let (cur, ax, axd) = (y[idx::CURRENT], y[idx::AX], y[idx::AX_DOT]);
    dy[idx::X] = y[idx::X_DOT];
    dy[idx::X_DOT] = xdd;
    dy[idx::Y] = y[idx::Y_DOT];
    dy[idx::Y_DOT] = ydd;
    dy[idx::PHI] = y[idx::PHI_DOT];
    dy[idx::PHI_DOT] = phidd;
    // Eq. 4.
    dy[idx::PHI_RT] = phirtd;
    dy[idx::PHI_RT_DOT] =
        (-c.k_t * (phirt - phi) - c.c_rt * phirtd + c.n_k_m * cur) * c.inv_j_drive;
    // Eq. 5.
    dy[idx::CURRENT] = (v_c - c.r_m * cur - c.n_k_m * phirtd) * c.inv_l_m;
    // Eq. 6 with F̄ of Eq. 8.
    dy[idx::AX] = axd;
    dy[idx::AX_DOT] = (-c.c_a * axd - c.k_a * ax - wob + c.f_bar) * c.inv_m_a;
}

/// The right-hand side of Eqs. 1–6 in free flight (no wall force) in any lane type: one case
/// at `f64` (what [`accelerations_into`] computes with [`WallContact::Free`]) or one case per
/// lane, bit for bit the same (the ensemble engine).
#[inline(always)]
pub fn free_flight_into<L: Lane>(
    c: &Coefficients<L>,
    sw: Switches<L::Mask>,
    y: &SVector<L, 11>,
    v_c: L,
    dy: &mut SVector<L, 11>,
) {
    let kn = known(c, sw, y);
    let acc = triangular(c, &kn);
    write_rates(c, y, v_c, kn.wob, acc, dy);
}

/// The right-hand side of Eqs. 1–6 at time `t`, internal state `y`, motor voltage `v_c` and
/// wall contact `wall`, written into `dy` (every component); returns the forces. Pure,
/// allocation-free; transcendentals: sin/cos φ (sin(n_b φ) shared when n_b = 1), tanh φ̇
/// (only on bottom), and square roots. Free flight is [`free_flight_into`].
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
    let c = &model.coef;
    let mut kn = known(c, model.switches, y);
    let (x, xd, yy, yd) = (y[idx::X], y[idx::X_DOT], y[idx::Y], y[idx::Y_DOT]);
    let (sphi, cphi) = (kn.sphi, kn.cphi);
    let phid = y[idx::PHI_DOT];
    let m = d.m_lat;
    let (mut f_r, mut f_theta) = (0.0, 0.0);
    let acc = match wall {
        WallContact::Free => triangular(c, &kn),
        WallContact::Compliant { k_w, c_w, v_eps } => {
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
                kn.a_x += -f_r * ct - f_theta * st;
                kn.a_y += -f_r * st + f_theta * ct;
                kn.a_phi += f_theta * (d.r_collar - p.e_0 * co) - f_r * p.e_0 * sn;
            }
            triangular(c, &kn)
        }
        WallContact::Rolling | WallContact::Sliding { .. } => {
            let r = x.hypot(yy);
            let (ct, st) = (x / r, yy / r);
            let rd = xd * ct + yd * st;
            let vt = -xd * st + yd * ct; // r θ̇
            let vs = vt + d.r_collar * phid;
            let sn = sphi * ct - cphi * st; // sin(φ − θ)
            let co = cphi * ct + sphi * st; // cos(φ − θ)
            let a_r_known = kn.a_x * ct + kn.a_y * st;
            let a_t_known = -kn.a_x * st + kn.a_y * ct;
            let beta = o.contact.baumgarte;
            // Radial acceleration of O held so that r → c, ṙ → 0 (Baumgarte).
            let rdd = -2.0 * beta * rd - beta * beta * (r - d.clearance);
            let acc_r = rdd - vt * vt / r; // r̈ − r θ̇²
            let rd_thd = rd * vt / r; // ṙ θ̇
            let lever = d.r_collar - p.e_0 * co;
            let (phidd, acc_t);
            if let WallContact::Sliding { direction } = wall {
                let mus = p.mu_w * direction;
                // Unknowns (φ̈, a_θ, F_r); F_θ = −μ_w σ F_r.
                let a = contact::sliding_matrix(model, sn, co, lever, mus);
                let b = Vector3::new(a_r_known - m * acc_r, a_t_known, kn.a_phi);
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
                    kn.a_phi,
                );
                let z = a.lu().solve(&b).unwrap_or(Vector3::repeat(f64::NAN));
                phidd = z[0];
                f_r = z[1];
                f_theta = z[2];
                acc_t = rd_thd - d.r_collar * phidd - gamma * vs;
            }
            (acc_r * ct - acc_t * st, acc_r * st + acc_t * ct, phidd)
        }
    };
    write_rates(c, y, v_c, kn.wob, acc, dy);
    Forces {
        wob: kn.wob,
        tob: kn.tob,
        f_r,
        f_theta,
        k: kn.k,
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
