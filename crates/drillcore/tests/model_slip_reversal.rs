//! Regression: sliding wall contact whose slip turns back before it has built up.
//!
//! Case 1297 of `examples/study_layered.toml` (closed loop, four random layers) failed with
//! `step_size_too_small` at t = 15.62 s. Sliding starts with the slip inside the stick band
//! |v_s| ≤ v_stick (after a stick event whose rolling forces just left the friction cone, or
//! after a rolling → sliding transition), with the direction σ in which the slip is about to
//! grow. When the forces came back into the cone before σ v_s had exceeded v_stick, the slip
//! turned back, and nothing noticed: the stick event g = σ v_s − v_stick was already negative.
//! Friction then pushed along the slip, pumped energy into whirl and rotation, and the collar
//! velocities and F_r grew without bound until the step size underflowed. The reversal event
//! (g = σ v_s + 4 v_stick, falling) now re-chooses the contact mode.

use drillcore::integrate;
use drillcore::model::Drillstring;
use drillcore::model::WallContact;
use drillcore::model::{
    simulate_formation, wall, Controller, Formation, Layer, ModelOptions, Params,
};

/// Case 1297 of `examples/study_layered.toml` (seed 7): the Table 1 drillstring under the
/// Table 1 LQR gains, 30 s, four layers with drawn thickness, k_c and μ.
fn case_1297() -> (Params, ModelOptions, Formation) {
    let p = Params::table1();
    let o = ModelOptions {
        controller: Controller::table1_state_feedback(),
        t_end: 30.0,
        output_dt: 0.01,
        ..ModelOptions::default()
    };
    let thickness = [
        0.03015499925563294,
        0.01045667666701239,
        0.0531782624112854,
        f64::INFINITY,
    ];
    let k_c = [
        7576021.11773213,
        31345391.186860017,
        29176492.259945903,
        44894291.32012335,
    ];
    let mu = [
        0.23252855357099805,
        0.2213871187420987,
        0.37006234407761496,
        0.32855002577801573,
    ];
    let layers = (0..4)
        .map(|j| Layer {
            k_c: k_c[j],
            mu: mu[j],
            ..Layer::from_params(&p, thickness[j])
        })
        .collect();
    (p, o, Formation::Layered { layers })
}

#[test]
fn sliding_slip_that_turns_back_is_caught_and_the_layered_case_completes() {
    let (p, o, formation) = case_1297();
    let sim = simulate_formation(&p, &o, &formation).unwrap();
    assert!(sim.failure.is_none(), "failed: {:?}", sim.failure);
    assert_eq!(*sim.t.last().unwrap(), 30.0);
    // Physically bounded: the collar stays inside the hole, and the speeds stay of the
    // order of ω_d (the runaway reached |φ̇| ~ 1e9 rad/s before the step size underflowed).
    let c = p.derived().clearance;
    assert!(sim.summary.peak_lateral <= c * (1.0 + 1e-6));
    assert!(sim.summary.peak_bit_speed < 3.0 * p.omega_d);
    assert!(sim.summary.min_bit_speed > -p.omega_d);
    assert!(sim.signals().wall_force.iter().all(|f| f.abs() < 1e7));
    // The case does exercise sustained contact with lift-offs.
    assert!(sim.summary.wall_contact_fraction > 0.1);
    assert!(sim.summary.n_lift_offs > 0);
}

#[test]
fn friction_never_pushes_along_the_slip_in_sliding_contact() {
    // The invariant the bug broke, on every output sample: in sliding contact with
    // direction σ the slip has the sign of σ, up to the reversal threshold 4 v_stick.
    let (p, o, formation) = case_1297();
    let mut sys = Drillstring::with_formation(&p, &o, &formation).unwrap();
    let y0 = sys.model.initial_state();
    let mut iopts = integrate::Options::<11>::new(o.rtol, o.atol);
    iopts.max_step = o.max_step;
    iopts.event_samples = o.event_samples;
    iopts.zeno_events = 1000;
    iopts.zeno_window = 1e-6;
    let times: Vec<f64> = (0..=30_000).map(|k| k as f64 * 1e-3).collect();
    let bound = 4.0 * o.contact.stick_velocity * (1.0 + 1e-3);
    let mut worst = f64::INFINITY;
    let mut n_sliding = 0;
    let out = integrate::solve(
        &mut sys,
        0.0,
        y0,
        o.t_end,
        &times,
        &iopts,
        &mut |s, _t, y| {
            if let WallContact::Sliding { direction } = s.wall {
                n_sliding += 1;
                worst = worst.min(direction * wall::slip_velocity(&s.model, y));
            }
        },
    );
    assert!(out.is_ok(), "{:?}", out.err());
    assert!(n_sliding > 100, "{n_sliding} sliding samples");
    assert!(worst >= -bound, "σ v_s = {worst:e} in sliding contact");
}
