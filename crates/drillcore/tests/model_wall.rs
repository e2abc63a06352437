//! Collar/wall impacts (Eqs. 15–17) and sustained contact.

use drillcore::model::wall::{impact, slip_velocity};
use drillcore::model::{
    collar_kinetic_energy, simulate, to_internal, ContactMode, Model, ModelEvent, ModelOptions,
    Params, WallModel,
};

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

/// A pre-impact public state on the wall, approaching it.
fn on_wall(rng: &mut Rng, c: f64) -> [f64; 11] {
    let mut s = [0.0; 11];
    s[0] = c;
    s[1] = rng.uniform(1e-4, 2.0);
    s[2] = rng.uniform(-3.2, 3.2);
    s[3] = rng.uniform(-40.0, 40.0);
    s[4] = rng.uniform(-10.0, 10.0);
    s[5] = rng.uniform(-30.0, 30.0);
    s
}

fn radial_and_tangential(y: &drillcore::model::State) -> (f64, f64) {
    let (x, yy, xd, yd) = (y[0], y[2], y[1], y[3]);
    let r = x.hypot(yy);
    ((x * xd + yy * yd) / r, (x * yd - yy * xd) / r)
}

/// Checks the impact-map invariants at `n` random pre-impact states with restitution, wall
/// friction and eccentricity drawn from the given ranges; returns (rolling, sliding, capped,
/// fallback) counts.
fn check_impacts(
    seed: u64,
    n: usize,
    e: (f64, f64),
    mu: (f64, f64),
    e0: (f64, f64),
) -> (usize, usize, usize, usize) {
    let mut rng = Rng(seed);
    let base = Params::table1();
    let (mut n_roll, mut n_slide, mut n_capped, mut n_fallback) = (0, 0, 0, 0);
    for _ in 0..n {
        let p = Params {
            restitution: rng.uniform(e.0, e.1),
            mu_w: rng.uniform(mu.0, mu.1),
            e_0: rng.uniform(e0.0, e0.1),
            ..base
        };
        let model = Model::new(p, ModelOptions::default()).unwrap();
        let c = model.derived.clearance;
        let s = on_wall(&mut rng, c);
        let mut y = to_internal(&s);
        let before = y;
        let ke0 = collar_kinetic_energy(&model, &y);
        let vs0 = slip_velocity(&model, &y);
        let out = impact(&model, &mut y, p.restitution);
        let ke1 = collar_kinetic_energy(&model, &y);
        // Energy never increases.
        assert!(
            ke1 <= ke0 * (1.0 + 1e-11),
            "energy {ke0} -> {ke1} ({out:?})"
        );
        // Positions unchanged; only the lateral velocities and φ̇ jump.
        for i in [0, 2, 4, 6, 7, 8, 9, 10] {
            assert_eq!(y[i], before[i], "component {i} changed");
        }
        // Restitution: ṙ⁺ = −e ṙ⁻ with e the applied restitution (≤ the parameter).
        let (rd1, _) = radial_and_tangential(&y);
        assert!(out.restitution <= p.restitution + 1e-15);
        assert!(
            (rd1 + out.restitution * s[1]).abs() < 1e-9 * (1.0 + s[1]),
            "{rd1} vs {}",
            -out.restitution * s[1]
        );
        // Friction cone and a compressive normal impulse.
        assert!(out.p_r >= 0.0, "{out:?}");
        assert!(
            out.p_theta.abs() <= p.mu_w * out.p_r * (1.0 + 1e-9) + 1e-12,
            "{out:?}"
        );
        if out.rolling {
            n_roll += 1;
            let vs1 = slip_velocity(&model, &y);
            assert!(
                vs1.abs() < 1e-9 * (1.0 + vs0.abs()),
                "rolling leaves slip {vs1}"
            );
            if out.restitution < p.restitution {
                n_capped += 1;
            }
        } else {
            n_slide += 1;
            if out.frictionless_fallback {
                n_fallback += 1;
                assert_eq!(out.p_theta, 0.0);
            } else if p.mu_w > 0.0 && vs0 != 0.0 {
                // Friction opposes the slip.
                assert!(out.p_theta * vs0 <= 0.0, "{out:?} vs {vs0}");
            }
        }
    }
    (n_roll, n_slide, n_capped, n_fallback)
}

#[test]
fn impact_map_invariants_over_random_states() {
    // Table 1-like: any e, μ_w ∈ [0, 1], e_0 up to 0.1 m.
    let (roll, slide, capped, fallback) = check_impacts(
        0xDEAD_BEEF_1234_5678,
        20_000,
        (0.0, 1.0),
        (0.0, 1.0),
        (0.0, 0.1),
    );
    eprintln!("typical: rolling {roll}, sliding {slide}, restitution capped {capped}, frictionless fallback {fallback}");
    assert!(roll > 1000 && slide > 1000, "both branches exercised");
    // Strong coupling (mass centre near the collar surface), nearly elastic, high friction:
    // where Newton restitution with rolling could create energy.
    let (roll, slide, capped, fallback) =
        check_impacts(7, 20_000, (0.9, 1.0), (0.5, 5.0), (0.08, 0.114));
    eprintln!("strong coupling: rolling {roll}, sliding {slide}, restitution capped {capped}, frictionless fallback {fallback}");
    assert!(roll > 1000 && slide > 100, "both branches exercised");
    assert!(capped > 0, "the energy cap on the restitution is exercised");
}

#[test]
fn elastic_frictionless_impact_conserves_kinetic_energy() {
    let mut rng = Rng(42);
    let p = Params {
        restitution: 1.0,
        mu_w: 0.0,
        ..Params::table1()
    };
    let model = Model::new(p, ModelOptions::default()).unwrap();
    for _ in 0..5000 {
        let s = on_wall(&mut rng, model.derived.clearance);
        let mut y = to_internal(&s);
        let ke0 = collar_kinetic_energy(&model, &y);
        let out = impact(&model, &mut y, 1.0);
        let ke1 = collar_kinetic_energy(&model, &y);
        assert!(((ke1 - ke0) / ke0).abs() < 1e-12, "{ke0} -> {ke1}");
        assert_eq!(out.p_theta, 0.0);
        let (rd1, _) = radial_and_tangential(&y);
        assert!((rd1 + s[1]).abs() < 1e-12 * (1.0 + s[1]));
    }
}

/// Near the whirl resonance (ω_d = 6.5 rad/s) with a larger eccentricity the collar hits the
/// wall repeatedly and the impacts chatter into sustained (sliding) contact.
fn impact_case() -> (Params, ModelOptions) {
    let p = Params {
        omega_d: 6.5,
        e_0: 0.03,
        ..Params::table1()
    };
    (
        p,
        ModelOptions {
            t_end: 30.0,
            // The grid these bounds were set on (the default output grid is 1 ms).
            output_dt: 1e-2,
            ..Default::default()
        },
    )
}

#[test]
fn impacts_and_sustained_contact_run_to_the_end_without_tunnelling() {
    let (p, o) = impact_case();
    let sim = simulate(&p, &o).unwrap();
    assert!(sim.failure.is_none(), "{:?}", sim.failure);
    assert_eq!(*sim.t.last().unwrap(), o.t_end);
    let c = p.derived().clearance;
    let impacts: Vec<_> = sim
        .events
        .iter()
        .filter_map(|e| match *e {
            ModelEvent::Impact {
                approach_velocity,
                p_r,
                p_theta,
                ..
            } => Some((approach_velocity, p_r, p_theta)),
            _ => None,
        })
        .collect();
    let entries = sim
        .events
        .iter()
        .filter(|e| {
            matches!(
                e,
                ModelEvent::ContactMode {
                    to: ContactMode::Sliding | ContactMode::Rolling,
                    ..
                }
            )
        })
        .count();
    let departures = sim
        .events
        .iter()
        .filter(|e| {
            matches!(
                e,
                ModelEvent::ContactMode {
                    from: ContactMode::Sliding | ContactMode::Rolling,
                    to: ContactMode::Free,
                    ..
                }
            )
        })
        .count();
    let over = sim
        .signals()
        .lateral_r
        .iter()
        .map(|r| r - c)
        .fold(f64::NEG_INFINITY, f64::max);
    eprintln!(
        "impacts {}, contact entries {entries}, departures {departures}, wall contact fraction {:.3}, max r - c {over:e}, stats {:?}",
        impacts.len(),
        sim.summary.wall_contact_fraction,
        sim.stats
    );
    assert!(impacts.len() >= 10, "impacts happen: {}", impacts.len());
    assert!(entries >= 1, "sustained contact happens");
    assert!(departures >= 1, "and ends when F_r would turn tensile");
    assert!(sim.summary.wall_contact_fraction > 0.005);
    // No tunnelling: r never exceeds the clearance by more than 1 µm.
    assert!(over < 1e-6, "tunnelling: r - c = {over}");
    for (v, pr, pt) in impacts {
        assert!(v > 0.0 && pr >= 0.0 && pt.abs() <= p.mu_w * pr * (1.0 + 1e-9));
    }
    // In sustained contact the wall pushes (F_r ≥ 0).
    for (m, f) in sim
        .signals()
        .contact_mode
        .iter()
        .zip(&sim.signals().wall_force)
    {
        if *m == 1 || *m == 2 {
            assert!(*f >= -1e-6, "tensile contact force {f}");
        }
    }
}

#[test]
fn compliant_wall_is_selectable_and_runs() {
    let (p, mut o) = impact_case();
    o.wall_model = WallModel::Compliant {
        k_w: 1e8,
        c_w: 2e4,
        v_eps: 1e-3,
    };
    let sim = simulate(&p, &o).unwrap();
    assert!(sim.failure.is_none(), "{:?}", sim.failure);
    let c = p.derived().clearance;
    let over = sim
        .signals()
        .lateral_r
        .iter()
        .map(|r| r - c)
        .fold(f64::NEG_INFINITY, f64::max);
    let pressing = sim
        .signals()
        .contact_mode
        .iter()
        .filter(|m| **m == 3)
        .count();
    eprintln!(
        "compliant: max penetration {over:e}, samples in contact {pressing}, stats {:?}",
        sim.stats
    );
    // Bounded by the approach energy: ½ k_w δ² ≈ ½ M v², v < 1 m/s → δ < 7 mm.
    assert!(over > 0.0 && over < 1e-2, "penetration {over}");
    assert!(pressing > 0);
    assert_eq!(sim.summary.n_impacts, 0);
}

#[test]
fn perfectly_plastic_chattering_ends_in_contact() {
    // e = 0: every impact kills the approach velocity, so contact starts at the first one
    // where the wall has to push.
    let (mut p, o) = impact_case();
    p.restitution = 0.0;
    let sim = simulate(&p, &o).unwrap();
    assert!(sim.failure.is_none(), "{:?}", sim.failure);
    assert!(sim.summary.wall_contact_fraction > 0.0);
    let c = p.derived().clearance;
    let over = sim
        .signals()
        .lateral_r
        .iter()
        .map(|r| r - c)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(over < 1e-6, "{over}");
}

#[test]
fn high_wall_friction_gives_rolling_contact_with_the_constraint_held() {
    // μ_w = 1.5: after the impacts the collar rolls along the wall (backward whirl) until the
    // friction needed leaves the cone, then slides.
    let (mut p, o) = impact_case();
    p.mu_w = 1.5;
    p.restitution = 0.2;
    let sim = simulate(&p, &o).unwrap();
    assert!(sim.failure.is_none(), "{:?}", sim.failure);
    let d = p.derived();
    let (mut n_roll, mut max_slip, mut max_gap) = (0, 0.0f64, 0.0f64);
    for (s, m) in sim.states().iter().zip(&sim.signals().contact_mode) {
        if *m == 1 {
            n_roll += 1;
            let vs = s[0] * s[3] + d.r_collar * s[5];
            max_slip = max_slip.max(vs.abs());
            max_gap = max_gap.max((s[0] - d.clearance).abs());
            // Backward whirl: θ̇ has the opposite sign of φ̇.
            assert!(s[3] * s[5] < 0.0);
        }
    }
    let roll_to_slide = sim
        .events
        .iter()
        .filter(|e| {
            matches!(
                e,
                ModelEvent::ContactMode {
                    from: ContactMode::Rolling,
                    to: ContactMode::Sliding,
                    ..
                }
            )
        })
        .count();
    eprintln!("rolling samples {n_roll}, max |v_s| {max_slip:e}, max |r - c| {max_gap:e}, roll->slide {roll_to_slide}");
    assert!(n_roll > 100, "rolling happens: {n_roll}");
    assert!(roll_to_slide >= 1);
    assert!(max_slip < 1e-5, "rolling without slip: {max_slip}");
    assert!(max_gap < 1e-6, "on the wall: {max_gap}");
}
