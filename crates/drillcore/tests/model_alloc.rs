//! The model's right-hand side and event functions allocate nothing, in every contact mode.

mod common;

use common::allocations;
use drillcore::integrate::System;
use drillcore::model::Drillstring;
use drillcore::model::{to_internal, Model, ModelOptions, Params, WallContact};

#[test]
fn rhs_and_events_do_not_allocate() {
    let opts = ModelOptions {
        controller: drillcore::model::Controller::table1_state_feedback(),
        ..Default::default()
    };
    let model = Model::new(Params::table1(), opts).unwrap();
    let mut sys = Drillstring::new(model);
    let c = model.derived.clearance;
    let s = [c, 0.0, 0.4, -5.0, 1.0, 8.0, 1.1, 11.6, 150.0, 0.004, 0.0];
    let y = to_internal(&s);
    let mut dy = y;
    let mut g = vec![0.0; sys.n_events()];
    let mut acc = 0.0;
    for wall in [
        WallContact::Free,
        WallContact::Rolling,
        WallContact::Sliding { direction: 1.0 },
    ] {
        sys.wall = wall;
        let before = allocations();
        for k in 0..10_000 {
            let t = k as f64 * 1e-3;
            sys.rhs(t, &y, &mut dy);
            sys.events(t, &y, &mut g);
            acc += dy[5] + g[2];
        }
        let after = allocations();
        assert_eq!(after, before, "{wall:?} allocated");
    }
    assert!(acc.is_finite());
}

/// The steppable simulator advances, changes its inputs and samples its law without
/// allocating (summary recording, a sampled Eq. 21 on noisy sensors, a ramp of ω_d): after
/// the first advance, 300 more calls allocate nothing.
#[test]
fn stepping_the_simulator_does_not_allocate() {
    use drillcore::model::{
        Drive, Formation, Interpolation, Recording, Schedule, Sensors, Setpoints, Simulator,
    };
    let p = Params::table1();
    let ramp = Schedule::new(
        "omega_d",
        &[(0.0, 5.0), (2.0, 11.6)],
        Interpolation::Linear,
        |v| v > 0.0,
        "> 0 rad/s",
    )
    .unwrap();
    let opts = ModelOptions {
        controller: drillcore::model::Controller::table1_state_feedback(),
        t_end: 4.0,
        output_dt: 0.01,
        setpoints: Setpoints {
            omega_d: ramp,
            ..Setpoints::CONSTANT
        },
        ..Default::default()
    };
    let mut sensors = Sensors::default();
    sensors.signals[3].noise = 50.0;
    sensors.seed = 3;
    let drive = Drive::sampled(opts.controller, 0.01, &p, sensors);
    let mut sim = Simulator::new(
        &p,
        &opts,
        &Formation::Homogeneous,
        drive,
        Recording::Summary,
    )
    .unwrap();
    sim.advance_to(0.5).unwrap();
    let before = allocations();
    for k in 1..=300 {
        let t = 0.5 + k as f64 * 0.01;
        sim.advance_to(t).unwrap();
        if k == 100 {
            sim.set_f_0(1.1e5).unwrap();
        }
        if k == 200 {
            sim.set_voltage(500.0).unwrap();
        }
    }
    assert_eq!(allocations(), before, "stepping allocated");
    assert!(sim.summary().stick_fraction.is_finite());
}
