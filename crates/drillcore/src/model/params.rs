//! Table 1 parameters, their validation, the Appendix A lumped parameters and the linear
//! uncoupled critical frequencies of Section 4.
//!
//! All fields are SI: m, kg, s, N, rad, V, A, Ω, H.

use std::f64::consts::PI;

/// Every quantity of the paper's Table 1 (plus Poisson's ratio, the wall restitution and the
/// wall friction, which the paper does not give), in SI units, named after the nomenclature.
///
/// [`Params::table1`] is the paper's Table 1; [`Params::validate`] states the allowed ranges.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Young's modulus E of the drillstring steel, Pa (> 0).
    pub young_modulus: f64,
    /// Poisson's ratio ν, used for G = E / (2(1 + ν)) in k_T (A.5); in (−1, 0.5).
    pub poisson_ratio: f64,
    /// Drillstring material density ρ, kg/m³ (> 0).
    pub rho: f64,
    /// Outside collar diameter d_o, m (0 < d_i < d_o < d_h).
    pub d_o: f64,
    /// Inside collar diameter d_i, m (0 ≤ d_i < d_o).
    pub d_i: f64,
    /// Eccentricity of the collars e_0, m (≥ 0, < (d_h − d_o)/2 + d_o/2).
    pub e_0: f64,
    /// Length of the stabilised collar section (lateral beam span) l_1, m (> 0).
    pub l_1: f64,
    /// Length of the drill collars l_2, m (> 0).
    pub l_2: f64,
    /// Length of the drill pipe l_3, m (> 0).
    pub l_3: f64,
    /// Outside drill pipe diameter d̄_o, m (> d̄_i).
    pub dbar_o: f64,
    /// Inside drill pipe diameter d̄_i, m (0 ≤ d̄_i < d̄_o).
    pub dbar_i: f64,
    /// Effective axial damping c_a, N s/m (≥ 0).
    pub c_a: f64,
    /// Density of the drilling mud ρ_f, kg/m³ (≥ 0).
    pub rho_f: f64,
    /// Drag coefficient C_D (≥ 0).
    pub drag_coefficient: f64,
    /// Added mass coefficient C_A (≥ 0).
    pub added_mass_coefficient: f64,
    /// Viscosity of the drilling mud μ_f, N s/m² (≥ 0).
    pub mu_f: f64,
    /// Borehole diameter d_h, m (> d_o).
    pub d_h: f64,
    /// Inertia of the rotary table J_rt, kg m² (≥ 0, J_rt + n² J_m > 0).
    pub j_rt: f64,
    /// Inertia of the drive motor J_m, kg m² (≥ 0).
    pub j_m: f64,
    /// Equivalent viscous damping of the rotary table c_rt, N m s (≥ 0).
    pub c_rt: f64,
    /// Gear ratio n between motor and rotary table (> 0).
    pub n: f64,
    /// Armature resistance R_m, Ω (≥ 0).
    pub r_m: f64,
    /// Motor inductance L, H (> 0).
    pub l_m: f64,
    /// Motor constant K_m, V s (> 0).
    pub k_m: f64,
    /// Applied WOB F_0, N (> 0).
    pub f_0: f64,
    /// Bit/formation contact stiffness k_c, N/m (> 0).
    pub k_c: f64,
    /// Formation surface amplitude s_0, m (≥ 0).
    pub s_0: f64,
    /// Bit friction factor μ (≥ 0).
    pub mu: f64,
    /// Bit cutting factor ζ (≥ 0).
    pub zeta: f64,
    /// Speed-factor coefficient α_1 of f(φ̇) (Eq. 14), s (≥ 0).
    pub alpha_1: f64,
    /// Speed-factor coefficient α_2 of f(φ̇) (Eq. 14), s² (≥ 0).
    pub alpha_2: f64,
    /// Penetration model constant c_1 of Eq. 13, m/(N s^{1/2}) (ROP must come out > 0).
    pub c_1: f64,
    /// Penetration model constant c_2 of Eq. 13, m/s (ROP must come out > 0).
    pub c_2: f64,
    /// Bit factor n_b of the formation surface s = s_0 sin(n_b φ) (Eq. 10) (> 0).
    pub n_b: f64,
    /// Desired rotary table speed ω_d, rad/s (> 0).
    pub omega_d: f64,
    /// Coefficient of restitution e of collar/wall impacts (Eqs. 15–17), in [0, 1].
    pub restitution: f64,
    /// Coulomb friction coefficient μ_w between collar and borehole wall (≥ 0).
    pub mu_w: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self::table1()
    }
}

impl Params {
    /// The paper's Table 1 (k_c = 25 000 kN/m, F_0 = 100 kN, ω_d = 11.6 rad/s), with ν = 0.3,
    /// e = 0.5 and μ_w = 0.3 (docs/model.md).
    pub fn table1() -> Self {
        Self {
            young_modulus: 210e9,
            poisson_ratio: 0.3,
            rho: 7850.0,
            d_o: 0.2286,
            d_i: 0.0762,
            e_0: 0.0127,
            l_1: 19.81,
            l_2: 200.0,
            l_3: 2000.0,
            dbar_o: 0.127,
            dbar_i: 0.095,
            c_a: 4000.0,
            rho_f: 1500.0,
            drag_coefficient: 1.0,
            added_mass_coefficient: 1.7,
            mu_f: 0.2,
            d_h: 0.4286,
            j_rt: 930.0,
            j_m: 23.0,
            c_rt: 0.0,
            n: 7.2,
            r_m: 0.01,
            l_m: 0.005,
            k_m: 6.0,
            f_0: 100e3,
            k_c: 25_000e3,
            s_0: 0.001,
            mu: 0.3,
            zeta: 0.1,
            alpha_1: 2.0,
            alpha_2: 1.0,
            c_1: 1.35e-8,
            c_2: -1.9e-4,
            n_b: 1.0,
            omega_d: 11.6,
            restitution: 0.5,
            mu_w: 0.3,
        }
    }

    /// Rate of penetration, Eq. 13: ROP = c_1 F_0 sqrt(ω_d) + c_2, m/s (F_0 in N).
    pub fn rop(&self) -> f64 {
        self.c_1 * self.f_0 * self.omega_d.sqrt() + self.c_2
    }

    /// Depth of cut per revolution, Eq. 12: δ_c = 2π ROP / ω_d, m.
    pub fn depth_of_cut(&self) -> f64 {
        2.0 * PI * self.rop() / self.omega_d
    }

    /// The lumped parameters of Appendix A and the constants the right-hand side needs.
    pub fn derived(&self) -> Derived {
        Derived::new(self)
    }

    /// The linear uncoupled critical frequencies of Section 4 (rad/s).
    pub fn critical_frequencies(&self) -> CriticalFrequencies {
        Derived::new(self).critical_frequencies(self)
    }
}

/// Which collar length the drag of (A.6), c_h = 2/(3π) ρ_f C_D d_o l_1, is taken with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DragLength {
    /// The collar diameter d_o, as printed (the width a cylinder shows a cross flow). The
    /// default.
    #[default]
    Diameter,
    /// The collar radius d_o / 2 (c_h halved): the reading with which the open loop shows the
    /// wall impacts of Fig. 6 together with [`TobModel::FlatBit`](super::TobModel::FlatBit).
    Radius,
}

impl DragLength {
    /// Every reading, in the order of [`DragLength::NAMES`].
    pub const ALL: [DragLength; 2] = [DragLength::Diameter, DragLength::Radius];
    /// The configuration names.
    pub const NAMES: [&'static str; 2] = ["diameter", "radius"];
}

/// Appendix A lumped parameters and other constants derived once from [`Params`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Derived {
    /// Area moment of inertia of the collars I_A = π(d_o⁴ − d_i⁴)/64, m⁴.
    pub i_a: f64,
    /// Polar area moment of inertia of the drill pipe I_p = π(d̄_o⁴ − d̄_i⁴)/32, m⁴.
    pub i_p: f64,
    /// Shear modulus G = E / (2(1 + ν)), Pa.
    pub shear_modulus: f64,
    /// Drillstring mass moment of inertia J = 2ρ I_A l_2 + ρ I_p l_3 / 3 (A.1), kg m².
    pub j: f64,
    /// Effective collar mass m = ρπ(d_o² − d_i²) l_1 / 8 (A.2), kg.
    pub m: f64,
    /// Added fluid mass m_f = πρ_f(d_i² + C_A d_o²) l_1 / 8 (A.3), kg.
    pub m_f: f64,
    /// Lateral mass M = m + m_f, kg.
    pub m_lat: f64,
    /// Bending stiffness without WOB and TOB, k(0, 0) = E I_A π⁴ / (2 l_1³) (A.4), N/m.
    pub k_0: f64,
    /// Coefficient of the TOB in k (A.4): π³ / (2 l_1²), 1/m².
    pub k_tob: f64,
    /// Coefficient of the WOB in k (A.4): π² / (2 l_1), 1/m.
    pub k_wob: f64,
    /// Torsional stiffness k_T = G I_p / l_3 (A.5), N m/rad.
    pub k_t: f64,
    /// Hydrodynamic damping c_h = 2/(3π) ρ_f C_D d_o l_1 (A.6), N s²/m²; in a
    /// [`Model`](super::Model), with the length of its [`DragLength`] reading.
    pub c_h: f64,
    /// Viscous damping c_v = π μ_f d_o³ l_2 / (2(d_h − d_o)) (A.7), N m s.
    pub c_v: f64,
    /// Effective axial mass m_a = 2(m + m_f) + ρπ(d̄_o² − d̄_i²) l_3 / 12 (A.8), kg.
    pub m_a: f64,
    /// Effective axial stiffness k_a = Eπ(d̄_o² − d̄_i²) / (4 l_3) (A.9), N/m.
    pub k_a: f64,
    /// Radial clearance (d_h − d_o)/2 between collar and wall, m.
    pub clearance: f64,
    /// Collar radius R = d_o/2 (the R of Eqs. 3 and 17), m.
    pub r_collar: f64,
    /// Bit radius r_h = d_h/2 (Eq. 11), m.
    pub r_h: f64,
    /// Rate of penetration (Eq. 13), m/s.
    pub rop: f64,
    /// Depth of cut per revolution δ_c (Eq. 12), m.
    pub delta_c: f64,
    /// Cutting term ζ sqrt(r_h δ_c) of the TOB (Eq. 11), m.
    pub tob_cutting: f64,
    /// Drive inertia at the table J_rt + n² J_m (Eq. 4), kg m².
    pub j_drive: f64,
    /// Motor torque constant at the table n K_m, N m/A (= V s).
    pub n_k_m: f64,
}

/// x⁴ as (x²)², the rounding of `f64::powi(x, 4)` at run time. Powers are written out because
/// `powi` of a value known at compile time is folded with other roundings (`PI.powi(4)` is 1 ulp
/// apart in a debug and a release build), which made every chaotic run depend on the build
/// profile (issue 21, item 14).
fn pow4(x: f64) -> f64 {
    let x2 = x * x;
    x2 * x2
}

/// x³ as x · x², the rounding of `f64::powi(x, 3)` at run time (see [`pow4`]).
fn pow3(x: f64) -> f64 {
    x * (x * x)
}

/// π⁴ as the release builds have always used it (`PI.powi(4)` folded at compile time, 1 ulp
/// below the correctly rounded 97.40909103400243): a literal, so every build profile computes
/// k_0 (A.2) alike and the results computed so far are kept bit for bit.
const PI_4: f64 = 97.409_091_034_002_42;

impl Derived {
    /// Computes the Appendix A quantities from `p` (no validation).
    pub fn new(p: &Params) -> Self {
        let i_a = PI * (pow4(p.d_o) - pow4(p.d_i)) / 64.0;
        let i_p = PI * (pow4(p.dbar_o) - pow4(p.dbar_i)) / 32.0;
        let shear_modulus = p.young_modulus / (2.0 * (1.0 + p.poisson_ratio));
        let j = 2.0 * p.rho * i_a * p.l_2 + p.rho * i_p * p.l_3 / 3.0;
        let m = p.rho * PI * (p.d_o * p.d_o - p.d_i * p.d_i) * p.l_1 / 8.0;
        let m_f =
            PI * p.rho_f * (p.d_i * p.d_i + p.added_mass_coefficient * p.d_o * p.d_o) * p.l_1 / 8.0;
        let k_0 = p.young_modulus * i_a * PI_4 / (2.0 * pow3(p.l_1));
        let k_tob = pow3(PI) / (2.0 * p.l_1 * p.l_1);
        let k_wob = PI * PI / (2.0 * p.l_1);
        let k_t = shear_modulus * i_p / p.l_3;
        let c_h = Self::hydrodynamic_damping(p, DragLength::Diameter);
        let c_v = PI * p.mu_f * pow3(p.d_o) * p.l_2 / (2.0 * (p.d_h - p.d_o));
        let pipe_area = PI * (p.dbar_o * p.dbar_o - p.dbar_i * p.dbar_i);
        let m_a = 2.0 * (m + m_f) + p.rho * pipe_area * p.l_3 / 12.0;
        let k_a = p.young_modulus * pipe_area / (4.0 * p.l_3);
        let r_h = 0.5 * p.d_h;
        let rop = p.rop();
        let delta_c = p.depth_of_cut();
        Self {
            i_a,
            i_p,
            shear_modulus,
            j,
            m,
            m_f,
            m_lat: m + m_f,
            k_0,
            k_tob,
            k_wob,
            k_t,
            c_h,
            c_v,
            m_a,
            k_a,
            clearance: 0.5 * (p.d_h - p.d_o),
            r_collar: 0.5 * p.d_o,
            r_h,
            rop,
            delta_c,
            tob_cutting: p.zeta * (r_h * delta_c).max(0.0).sqrt(),
            j_drive: p.j_rt + p.n * p.n * p.j_m,
            n_k_m: p.n * p.k_m,
        }
    }

    /// Every quantity by its name (the field name), in declaration order: the one spelling
    /// the bindings export.
    pub fn named(&self) -> [(&'static str, f64); 23] {
        [
            ("i_a", self.i_a),
            ("i_p", self.i_p),
            ("shear_modulus", self.shear_modulus),
            ("j", self.j),
            ("m", self.m),
            ("m_f", self.m_f),
            ("m_lat", self.m_lat),
            ("k_0", self.k_0),
            ("k_tob", self.k_tob),
            ("k_wob", self.k_wob),
            ("k_t", self.k_t),
            ("c_h", self.c_h),
            ("c_v", self.c_v),
            ("m_a", self.m_a),
            ("k_a", self.k_a),
            ("clearance", self.clearance),
            ("r_collar", self.r_collar),
            ("r_h", self.r_h),
            ("rop", self.rop),
            ("delta_c", self.delta_c),
            ("tob_cutting", self.tob_cutting),
            ("j_drive", self.j_drive),
            ("n_k_m", self.n_k_m),
        ]
    }

    /// Hydrodynamic damping c_h = 2/(3π) ρ_f C_D L l_1 of (A.6), N s²/m², with the collar
    /// length L of `drag`: d_o (the default) or d_o / 2.
    pub fn hydrodynamic_damping(p: &Params, drag: DragLength) -> f64 {
        let l = match drag {
            DragLength::Diameter => p.d_o,
            DragLength::Radius => 0.5 * p.d_o,
        };
        2.0 / (3.0 * PI) * p.rho_f * p.drag_coefficient * l * p.l_1
    }

    /// Bending stiffness k(F, T) of (A.4) at WOB `wob` (N) and TOB `tob` (N m), N/m.
    #[inline]
    pub fn bending_stiffness(&self, wob: f64, tob: f64) -> f64 {
        self.k_0 - tob * self.k_tob - wob * self.k_wob
    }

    /// The linear uncoupled critical frequencies of Section 4.
    pub fn critical_frequencies(&self, p: &Params) -> CriticalFrequencies {
        CriticalFrequencies {
            axial: (self.k_a / self.m_a).sqrt(),
            torsional: (self.k_t * (1.0 / self.j + 1.0 / self.j_drive)).sqrt(),
            whirl: (self.k_0 / self.m_lat).sqrt(),
            axial_in_contact: ((self.k_a + p.k_c) / self.m_a).sqrt(),
        }
    }
}

/// Linear uncoupled critical frequencies (rad/s), Section 4.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CriticalFrequencies {
    /// Axial, bit off bottom: sqrt(k_a / m_a) (paper: 3.97).
    pub axial: f64,
    /// Torsional, two inertias J and J_rt + n² J_m on k_T (paper: 1.3).
    pub torsional: f64,
    /// Whirl (bending) at zero WOB and TOB: sqrt(k(0,0) / (m + m_f)) (paper: 6.65).
    pub whirl: f64,
    /// Axial with the bit in contact: sqrt((k_a + k_c) / m_a) (paper: 26.3).
    pub axial_in_contact: f64,
}

impl CriticalFrequencies {
    /// The frequencies by their exported names (`omega_axial`, …, `omega_axial_contact`).
    pub fn named(&self) -> [(&'static str, f64); 4] {
        [
            ("omega_axial", self.axial),
            ("omega_torsional", self.torsional),
            ("omega_whirl", self.whirl),
            ("omega_axial_contact", self.axial_in_contact),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ModelError;

    #[test]
    fn powers_are_written_out_as_powi_rounds_at_run_time() {
        use std::hint::black_box;
        // π⁴ = 97.4090910340024372…, to which (π²)² rounds; the literal is the next double
        // below, as `PI.powi(4)` is folded at compile time.
        assert_eq!(PI_4.to_bits() + 1, (PI * PI * (PI * PI)).to_bits());
        assert_eq!(pow3(PI), black_box(PI).powi(3));
        for x in [0.1651, 0.0572, 0.127, 0.0953, 3.3e-3, 7.0] {
            let x = black_box(x);
            assert_eq!(pow4(x), x.powi(4), "{x}");
            assert_eq!(pow3(x), x.powi(3), "{x}");
        }
    }

    #[test]
    fn table1_is_valid_and_rop_positive() {
        let p = Params::table1();
        p.validate().unwrap();
        let d = p.derived();
        assert!((d.rop - 4.408e-3).abs() < 1e-5, "rop {}", d.rop);
        assert!((d.delta_c - 2.388e-3).abs() < 1e-5, "delta_c {}", d.delta_c);
        assert!((d.k_t - 708.4).abs() < 1.0, "k_t {}", d.k_t);
        assert!((d.j - 507.5).abs() < 1.0, "j {}", d.j);
    }

    #[test]
    fn each_nonfinite_field_is_named() {
        use crate::config::{schema, Kind, RunConfig};
        for field in schema::section_fields("params") {
            let Kind::Real { set, .. } = field.kind else {
                panic!("{} is not real", field.name)
            };
            let mut cfg = RunConfig::default();
            set(&mut cfg, f64::NAN);
            match cfg.params.validate() {
                Err(ModelError::InvalidConfig(e)) => assert_eq!(e.key, field.key()),
                other => panic!("{}: {other:?}", field.name),
            }
        }
    }

    #[test]
    fn derived_names_are_unique() {
        let p = Params::table1();
        let d = p.derived();
        let mut names: Vec<&str> = d.named().iter().map(|(n, _)| *n).collect();
        names.extend(d.critical_frequencies(&p).named().iter().map(|(n, _)| *n));
        let n = names.len();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), n);
    }
}
