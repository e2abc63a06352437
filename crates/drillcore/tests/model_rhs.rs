//! The right-hand side against an independent implementation of Eqs. 1–6 in polar
//! coordinates, written from the paper with the readings of docs/model.md, and the sustained-contact
//! constraint forces against the same equations with F_r, F_θ.

use drillcore::model::{
    accelerations, derivative, to_internal, Controller, DragLength, Model, ModelOptions, Params,
    TobModel, WallContact,
};

/// Small deterministic generator (xorshift64*), uniform in [0, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

/// Eqs. 1–6 in polar form with given wall forces; returns the public derivative.
#[allow(clippy::too_many_arguments)]
fn polar_reference(
    p: &Params,
    elastic_moment: bool,
    tob_model: TobModel,
    drag: DragLength,
    f_bar: f64,
    v_c: f64,
    s: &[f64; 11],
    f_r: f64,
    f_th: f64,
) -> [f64; 11] {
    use std::f64::consts::PI;
    let [r, rd, th, thd, phi, phid, phirt, phirtd, cur, x, xd] = *s;
    // Appendix A, recomputed here.
    let i_a = PI * (p.d_o.powi(4) - p.d_i.powi(4)) / 64.0;
    let i_p = PI * (p.dbar_o.powi(4) - p.dbar_i.powi(4)) / 32.0;
    let g_mod = p.young_modulus / (2.0 * (1.0 + p.poisson_ratio));
    let j = 2.0 * p.rho * i_a * p.l_2 + p.rho * i_p * p.l_3 / 3.0;
    let m = p.rho * PI * (p.d_o.powi(2) - p.d_i.powi(2)) * p.l_1 / 8.0;
    let m_f =
        PI * p.rho_f * (p.d_i.powi(2) + p.added_mass_coefficient * p.d_o.powi(2)) * p.l_1 / 8.0;
    let k_t = g_mod * i_p / p.l_3;
    let drag_length = match drag {
        DragLength::Diameter => p.d_o,
        DragLength::Radius => p.d_o / 2.0,
    };
    let c_h = 2.0 / (3.0 * PI) * p.rho_f * p.drag_coefficient * drag_length * p.l_1;
    let c_v = PI * p.mu_f * p.d_o.powi(3) * p.l_2 / (2.0 * (p.d_h - p.d_o));
    let area = PI * (p.dbar_o.powi(2) - p.dbar_i.powi(2));
    let m_a = 2.0 * (m + m_f) + p.rho * area * p.l_3 / 12.0;
    let k_a = p.young_modulus * area / (4.0 * p.l_3);
    let big_r = p.d_o / 2.0;
    let r_h = p.d_h / 2.0;
    // Eqs. 9–14.
    let surf = p.s_0 * (p.n_b * phi).sin();
    let wob = if x >= surf { p.k_c * (x - surf) } else { 0.0 };
    let rop = p.c_1 * p.f_0 * p.omega_d.sqrt() + p.c_2;
    let delta_c = 2.0 * PI * rop / p.omega_d;
    let f = phid.tanh() + p.alpha_1 * phid / (1.0 + p.alpha_2 * phid * phid);
    let lever = match tob_model {
        TobModel::RadiusScaled => p.mu * r_h,
        TobModel::Literal => p.mu,
        TobModel::FlatBit => p.mu * 2.0 * r_h / 3.0,
        TobModel::Arm(a) => p.mu * a,
    };
    let tob = wob * (lever * f + p.zeta * (r_h * delta_c).sqrt());
    let k = p.young_modulus * i_a * PI.powi(4) / (2.0 * p.l_1.powi(3))
        - tob * PI.powi(3) / (2.0 * p.l_1.powi(2))
        - wob * PI.powi(2) / (2.0 * p.l_1);
    let mm = m + m_f;
    let v = (rd * rd + r * r * thd * thd).sqrt();
    let (sn, co) = (phi - th).sin_cos();
    // Eq. 3 (the drag-moment reading of docs/model.md) solved for φ̈.
    let mut lhs_rest = k_t * (phi - phirt) + c_v * phid + c_h * v * rd * p.e_0 * sn
        - c_h * v * r * thd * p.e_0 * co;
    if elastic_moment {
        lhs_rest += k * r * p.e_0 * sn;
    }
    let phidd = (-tob + f_th * (big_r - p.e_0 * co) - f_r * p.e_0 * sn - lhs_rest) / j;
    // Eqs. 1–2.
    let rdd = r * thd * thd
        + (-k * r - c_h * v * rd + mm * p.e_0 * (phid * phid * co + phidd * sn) - f_r) / mm;
    let thdd = (-2.0 * mm * rd * thd - c_h * v * r * thd
        + mm * p.e_0 * (phid * phid * sn - phidd * co)
        + f_th)
        / (mm * r);
    // Eqs. 4–6, 8.
    let j_d = p.j_rt + p.n * p.n * p.j_m;
    let phirtdd = (-k_t * (phirt - phi) - p.c_rt * phirtd + p.n * p.k_m * cur) / j_d;
    let curd = (v_c - p.r_m * cur - p.k_m * p.n * phirtd) / p.l_m;
    let xdd = (-p.c_a * xd - k_a * x - wob + f_bar) / m_a;
    [
        rd, rdd, thd, thdd, phid, phidd, phirtd, phirtdd, curd, xd, xdd,
    ]
}

fn random_state(rng: &mut Rng, p: &Params) -> [f64; 11] {
    let x0 = p.f_0 / p.k_c;
    [
        rng.uniform(1e-3, 0.1),
        rng.uniform(-1.0, 1.0),
        rng.uniform(-3.2, 3.2),
        rng.uniform(-30.0, 30.0),
        rng.uniform(-50.0, 50.0),
        rng.uniform(-5.0, 30.0),
        rng.uniform(-50.0, 50.0),
        rng.uniform(0.0, 15.0),
        rng.uniform(-100.0, 400.0),
        x0 + rng.uniform(-1.5 * x0, x0),
        rng.uniform(-0.1, 0.1),
    ]
}

fn assert_close(a: &[f64; 11], b: &[f64; 11], rel: f64, what: &str) {
    for i in 0..11 {
        let scale = a[i].abs().max(b[i].abs()).max(1e-300);
        assert!(
            (a[i] - b[i]).abs() <= rel * scale + 1e-12,
            "{what}: component {i}: {} vs {}",
            a[i],
            b[i]
        );
    }
}

#[test]
fn derivative_matches_polar_reference_at_random_states() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let p = Params::table1();
    for (elastic, tob_model, drag, controller) in [
        (
            true,
            TobModel::RadiusScaled,
            DragLength::Diameter,
            Controller::OpenLoop,
        ),
        (
            false,
            TobModel::Literal,
            DragLength::Diameter,
            Controller::table1_state_feedback(),
        ),
        (
            true,
            TobModel::FlatBit,
            DragLength::Radius,
            Controller::OpenLoop,
        ),
        (
            true,
            TobModel::Arm(0.0762),
            DragLength::Radius,
            Controller::table1_state_feedback(),
        ),
    ] {
        let opts = ModelOptions {
            elastic_moment: elastic,
            tob_model,
            drag_length: drag,
            controller,
            ..Default::default()
        };
        let model = Model::new(p, opts).unwrap();
        let mut on = 0;
        for _ in 0..3000 {
            let s = random_state(&mut rng, &p);
            let t = rng.uniform(0.0, 30.0);
            let y = to_internal(&s);
            let sp = opts.setpoints.at(&p, t);
            let v_c = controller.voltage(&model.derived, &sp, &y);
            let got = derivative(&p, &opts, t, &s).unwrap();
            let want =
                polar_reference(&p, elastic, tob_model, drag, model.f_bar, v_c, &s, 0.0, 0.0);
            assert_close(&got, &want, 1e-10, "free flight");
            if s[9] >= p.s_0 * s[4].sin() {
                on += 1;
            }
        }
        assert!(
            on > 500 && on < 2900,
            "both bit contact states sampled: {on}"
        );
    }
}

#[test]
fn elastic_moment_is_the_only_difference_from_the_literal_form() {
    let p = Params::table1();
    let s = [0.05, 0.1, 0.3, 2.0, 1.2, 11.0, 1.3, 11.6, 150.0, 0.004, 0.0];
    let a = derivative(&p, &ModelOptions::default(), 0.0, &s).unwrap();
    let lit = ModelOptions {
        elastic_moment: false,
        ..Default::default()
    };
    let b = derivative(&p, &lit, 0.0, &s).unwrap();
    let model = Model::new(p, ModelOptions::default()).unwrap();
    let y = to_internal(&s);
    let k = accelerations(&model, 0.0, &y, 0.0, WallContact::Free)
        .forces
        .k;
    let moment = k * s[0] * p.e_0 * (s[4] - s[2]).sin();
    assert!(((b[5] - a[5]) * model.derived.j - moment).abs() < 1e-9 * moment.abs());
    assert!(moment.abs() > 1.0);
}

#[test]
fn contact_forces_satisfy_eqs_1_to_3_and_the_constraints() {
    let mut rng = Rng(12345);
    let p = Params::table1();
    let model = Model::new(p, ModelOptions::default()).unwrap();
    let c = model.derived.clearance;
    let beta = model.options.contact.baumgarte;
    for n in 0..2000 {
        let mut s = random_state(&mut rng, &p);
        s[0] = c * (1.0 + rng.uniform(-1e-6, 1e-6));
        s[1] = rng.uniform(-1e-3, 1e-3);
        let rolling = n % 2 == 0;
        if rolling {
            // Nearly rolling: v_s small.
            s[3] = (-model.derived.r_collar * s[5] + rng.uniform(-1e-3, 1e-3)) / s[0];
        }
        let y = to_internal(&s);
        let wall = if rolling {
            WallContact::Rolling
        } else {
            WallContact::Sliding {
                direction: if rng.next() < 0.5 { -1.0 } else { 1.0 },
            }
        };
        let v_c = 500.0;
        let f = accelerations(&model, 0.0, &y, v_c, wall);
        // Polar accelerations from the Cartesian ones.
        let (sn, cs) = s[2].sin_cos();
        let (xdd, ydd) = (f.dy[1], f.dy[3]);
        let a_r = xdd * cs + ydd * sn;
        let a_t = -xdd * sn + ydd * cs;
        let rdd = a_r + s[0] * s[3] * s[3];
        let thdd = (a_t - 2.0 * s[1] * s[3]) / s[0];
        let want = polar_reference(
            &p,
            true,
            TobModel::RadiusScaled,
            DragLength::Diameter,
            model.f_bar,
            v_c,
            &s,
            f.forces.f_r,
            f.forces.f_theta,
        );
        let got = [
            s[1], rdd, s[3], thdd, s[5], f.dy[5], s[7], f.dy[7], f.dy[8], s[10], f.dy[10],
        ];
        assert_close(&got, &want, 1e-8, "contact");
        // Radial constraint with Baumgarte stabilisation.
        let rdd_target = -2.0 * beta * s[1] - beta * beta * (s[0] - c);
        assert!(
            (rdd - rdd_target).abs() < 1e-8 * (1.0 + rdd.abs()),
            "{rdd} vs {rdd_target}"
        );
        if rolling {
            let vs = s[0] * s[3] + model.derived.r_collar * s[5];
            let vs_dot = s[1] * s[3] + s[0] * thdd + model.derived.r_collar * f.dy[5];
            assert!(
                (vs_dot + beta * vs).abs() < 1e-7 * (1.0 + vs_dot.abs()),
                "{vs_dot} vs {}",
                -beta * vs
            );
        } else if let WallContact::Sliding { direction } = wall {
            assert!(
                (f.forces.f_theta + p.mu_w * direction * f.forces.f_r).abs()
                    < 1e-9 * (1.0 + f.forces.f_r.abs())
            );
        }
    }
}
