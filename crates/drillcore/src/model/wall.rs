//! Collar/borehole-wall interaction, Eqs. 15–17: the impulse–momentum impact map with
//! restitution and Coulomb friction, and the choice of a sustained-contact mode.
//!
//! Conventions: e_r points from the borehole axis to the collar geometric centre O, e_θ is e_r
//! turned by +90°. The wall force on the collar is −F_r e_r + F_θ e_θ, applied at the contact
//! point O + R e_r; its impulse is −P_r e_r + P_θ e_θ (P_r ≥ 0). The slip velocity of the
//! collar surface at the contact point is v_s = r θ̇ + R φ̇ (docs/model.md).

use nalgebra::Vector3;

use super::contact::{rolling_matrix, sliding_matrix, WallContact};
use super::rhs::{accelerations, collar_kinetic_energy};
use super::state::{idx, State};
use super::Model;

/// Relative energy tolerance of the impact map (round-off).
const ENERGY_RTOL: f64 = 1e-12;
/// Relative tolerance of the friction-cone test.
const CONE_RTOL: f64 = 1e-12;

/// Polar kinematics of the collar at the wall.
#[derive(Clone, Copy, Debug)]
struct Polar {
    ct: f64,
    st: f64,
    /// ṙ
    rd: f64,
    /// r θ̇
    vt: f64,
    /// sin(φ − θ)
    sn: f64,
    /// cos(φ − θ)
    co: f64,
}

fn polar(y: &State) -> Polar {
    let (x, yy) = (y[idx::X], y[idx::Y]);
    let r = x.hypot(yy);
    let (ct, st) = if r > 0.0 { (x / r, yy / r) } else { (1.0, 0.0) };
    let (xd, yd) = (y[idx::X_DOT], y[idx::Y_DOT]);
    let (sphi, cphi) = libm::sincos(y[idx::PHI]);
    Polar {
        ct,
        st,
        rd: xd * ct + yd * st,
        vt: -xd * st + yd * ct,
        sn: sphi * ct - cphi * st,
        co: cphi * ct + sphi * st,
    }
}

fn set_velocity(y: &mut State, q: &Polar, rd: f64, vt: f64) {
    y[idx::X_DOT] = rd * q.ct - vt * q.st;
    y[idx::Y_DOT] = rd * q.st + vt * q.ct;
}

/// The outcome of one impact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpactOutcome {
    /// Approach velocity ṙ⁻ (positive towards the wall), m/s.
    pub approach_velocity: f64,
    /// Normal impulse P_r (≥ 0), N s.
    pub p_r: f64,
    /// Tangential impulse P_θ, N s.
    pub p_theta: f64,
    /// True if the collar leaves the impact rolling (v_s⁺ = 0), false if sliding.
    pub rolling: bool,
    /// Restitution actually applied: `e`, or less when a rolling impact with the full `e` would
    /// have increased the kinetic energy (only possible for e close to 1).
    pub restitution: f64,
    /// True when sliding with full friction would have reversed the slip and gained energy,
    /// and the frictionless impact was used instead (a rare, logged fallback).
    pub frictionless_fallback: bool,
    /// Collar kinetic energy before and after, J.
    pub energy_before: f64,
    /// See `energy_before`.
    pub energy_after: f64,
}

/// Velocity jumps of one impact for the rolling ansatz (v_s⁺ = 0): returns (Δφ̇, P_r, P_θ).
fn rolling_jumps(model: &Model, q: &Polar, vs: f64, e: f64) -> Option<Vector3<f64>> {
    let d = &model.derived;
    let e0 = model.params.e_0;
    let m = d.m_lat;
    let lever = d.r_collar - e0 * q.co;
    let drd = -(1.0 + e) * q.rd;
    // (15) −M e0 sin Δφ̇ + P_r = −M Δṙ
    // (16) with r Δθ̇ = −v_s⁻ − R Δφ̇: −M (R − e0 cos) Δφ̇ − P_θ = M v_s⁻
    // (17) J Δφ̇ + e0 sin P_r − (R − e0 cos) P_θ = 0
    rolling_matrix(model, q.sn, lever)
        .lu()
        .solve(&Vector3::new(-m * drd, m * vs, 0.0))
}

/// Velocity jumps for sliding with P_θ = −μ σ P_r: returns (Δφ̇, r Δθ̇, P_r).
fn sliding_jumps(model: &Model, q: &Polar, e: f64, mu_sigma: f64) -> Option<Vector3<f64>> {
    let d = &model.derived;
    let e0 = model.params.e_0;
    let m = d.m_lat;
    let lever = d.r_collar - e0 * q.co;
    let drd = -(1.0 + e) * q.rd;
    // (15) −M e0 sin Δφ̇ + P_r = −M Δṙ
    // (16) M e0 cos Δφ̇ + M r Δθ̇ + μσ P_r = 0
    // (17) J Δφ̇ + (e0 sin + μσ (R − e0 cos)) P_r = 0
    sliding_matrix(model, q.sn, q.co, lever, mu_sigma)
        .lu()
        .solve(&Vector3::new(-m * drd, 0.0, 0.0))
}

/// Applies the impact map of Eqs. 15–17 to `y` (on the wall, approaching it) with restitution
/// `e` and wall friction `model.params.mu_w`:
///
/// 1. rolling ansatz ṙ⁺ = −e ṙ⁻, v_s⁺ = 0; accepted if |P_θ| ≤ μ_w P_r. If it would increase the
///    kinetic energy (possible only for e near 1 because of the coupling through e_0), the
///    restitution is lowered to the value that conserves it;
/// 2. otherwise sliding, P_θ = −μ_w P_r sign(v_s⁻), ṙ⁺ = −e ṙ⁻. This never increases the
///    energy unless the slip reverses; in that rare case the frictionless impact is used.
///
/// Only Ẋ, Ẏ and φ̇ change; positions are continuous.
pub fn impact(model: &Model, y: &mut State, e: f64) -> ImpactOutcome {
    let p = &model.params;
    let d = &model.derived;
    let q = polar(y);
    let phid = y[idx::PHI_DOT];
    let vs = q.vt + d.r_collar * phid;
    let ke0 = collar_kinetic_energy(model, y);
    let tol = ENERGY_RTOL * ke0.max(f64::MIN_POSITIVE);

    let y0 = *y;
    let apply = |e: f64, dphi: f64, dvt: f64| {
        let mut z = y0;
        set_velocity(&mut z, &q, -e * q.rd, q.vt + dvt);
        z[idx::PHI_DOT] = phid + dphi;
        z
    };

    // 1. Rolling.
    let mut rolling_ptheta = 0.0;
    if let Some(z) = rolling_jumps(model, &q, vs, e) {
        let (dphi, pr, pt) = (z[0], z[1], z[2]);
        let dvt = -vs - d.r_collar * dphi;
        let mut cand = apply(e, dphi, dvt);
        let mut e_used = e;
        let mut pr_used = pr;
        let mut pt_used = pt;
        let mut ke1 = collar_kinetic_energy(model, &cand);
        if ke1 > ke0 + tol {
            // KE⁺(e) = KE⁺(0) + e² (KE⁺(1) − KE⁺(0)) for the rolling ansatz.
            let at = |ee: f64| {
                rolling_jumps(model, &q, vs, ee).map(|z| {
                    let c = apply(ee, z[0], -vs - d.r_collar * z[0]);
                    (collar_kinetic_energy(model, &c), z, c)
                })
            };
            if let (Some((k0, _, _)), Some((k1, _, _))) = (at(0.0), at(1.0)) {
                let ratio = if k1 > k0 {
                    ((ke0 - k0) / (k1 - k0)).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                e_used = ratio.sqrt().min(e) * (1.0 - 1e-12);
                if let Some((k, z, c)) = at(e_used) {
                    ke1 = k;
                    cand = c;
                    pr_used = z[1];
                    pt_used = z[2];
                }
            }
        }
        rolling_ptheta = pt_used;
        if pr_used >= 0.0
            && pt_used.abs() <= p.mu_w * pr_used * (1.0 + CONE_RTOL)
            && ke1 <= ke0 + tol
        {
            *y = cand;
            return ImpactOutcome {
                approach_velocity: q.rd,
                p_r: pr_used,
                p_theta: pt_used,
                rolling: true,
                restitution: e_used,
                frictionless_fallback: false,
                energy_before: ke0,
                energy_after: ke1,
            };
        }
    }

    // 2. Sliding against the slip (or against the impulse rolling would have needed).
    let sigma = if vs != 0.0 {
        vs.signum()
    } else {
        -rolling_ptheta.signum()
    };
    let mut fallback = false;
    let mut mu_sigma = p.mu_w * sigma;
    let mut out = None;
    for _ in 0..2 {
        if let Some(z) = sliding_jumps(model, &q, e, mu_sigma) {
            let (dphi, dvt, pr) = (z[0], z[1], z[2]);
            let cand = apply(e, dphi, dvt);
            let ke1 = collar_kinetic_energy(model, &cand);
            if ke1 <= ke0 + tol || mu_sigma == 0.0 {
                out = Some((cand, pr, -mu_sigma * pr, ke1));
                break;
            }
        }
        fallback = true;
        mu_sigma = 0.0;
    }
    let (cand, pr, pt, ke1) = out.unwrap_or_else(|| {
        // Singular system (cannot happen for J, M > 0): a frictionless bounce of O.
        let c = apply(e, 0.0, 0.0);
        (
            c,
            d.m_lat * (1.0 + e) * q.rd,
            0.0,
            collar_kinetic_energy(model, &c),
        )
    });
    *y = cand;
    ImpactOutcome {
        approach_velocity: q.rd,
        p_r: pr,
        p_theta: pt,
        rolling: false,
        restitution: e,
        frictionless_fallback: fallback,
        energy_before: ke0,
        energy_after: ke1,
    }
}

/// Moves the collar centre radially onto the wall (r = clearance · `factor`) without changing
/// the velocities.
pub fn project_to_radius(y: &mut State, radius: f64) {
    let (x, yy) = (y[idx::X], y[idx::Y]);
    let r = x.hypot(yy);
    if r > 0.0 {
        y[idx::X] = x * radius / r;
        y[idx::Y] = yy * radius / r;
    } else {
        y[idx::X] = radius;
    }
}

/// Removes the radial velocity component (ṙ = 0), keeping r θ̇.
pub fn remove_radial_velocity(y: &mut State) {
    let q = polar(y);
    set_velocity(y, &q, 0.0, q.vt);
}

/// The slip velocity v_s = r θ̇ + R φ̇ of the collar surface at the contact point, m/s.
pub fn slip_velocity(model: &Model, y: &State) -> f64 {
    let q = polar(y);
    q.vt + model.derived.r_collar * y[idx::PHI_DOT]
}

/// Radial velocity ṙ, m/s.
pub fn radial_velocity(y: &State) -> f64 {
    polar(y).rd
}

/// Chooses the sustained-contact mode for a collar on the wall with ṙ ≈ 0: rolling when
/// |v_s| ≤ `v_stick` and the rolling constraint forces lie in the friction cone with F_r > 0;
/// otherwise sliding (direction of the slip, or for |v_s| ≤ `v_stick` the direction that is
/// consistent with the forces). `None` when the wall would have to pull (F_r ≤ 0): the collar
/// leaves the wall.
pub fn choose_contact(
    model: &Model,
    t: f64,
    y: &State,
    v_c: f64,
    v_stick: f64,
) -> Option<WallContact> {
    let mu = model.params.mu_w;
    let vs = slip_velocity(model, y);
    if vs.abs() > v_stick {
        let w = WallContact::Sliding {
            direction: vs.signum(),
        };
        let f = accelerations(model, t, y, v_c, w);
        return (f.forces.f_r > 0.0).then_some(w);
    }
    let roll = accelerations(model, t, y, v_c, WallContact::Rolling);
    if roll.forces.f_r > 0.0 && roll.forces.f_theta.abs() < mu * roll.forces.f_r {
        return Some(WallContact::Rolling);
    }
    // The rolling friction would be exceeded: slip starts opposite to the needed F_θ.
    let dir = if roll.forces.f_theta != 0.0 {
        -roll.forces.f_theta.signum()
    } else if vs != 0.0 {
        vs.signum()
    } else {
        1.0
    };
    for direction in [dir, -dir] {
        let w = WallContact::Sliding { direction };
        let f = accelerations(model, t, y, v_c, w);
        if f.forces.f_r > 0.0 {
            return Some(w);
        }
    }
    None
}
