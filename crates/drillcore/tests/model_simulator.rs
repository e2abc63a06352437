//! The steppable simulator (issue 12): stepping costs no restarts, a sampled-data Eq. 21 LQR
//! behaves as the continuous one, schedules stop the integration at their kinks, and bad
//! inputs are clear errors.

use drillcore::model::{
    simulate, ControlError, Controller, Drive, Formation, Interpolation, Measurement, ModelError,
    ModelEvent, ModelOptions, Params, Recording, SampledLaw, Schedule, Sensors, Setpoints,
    Simulator, STICK_SPEED,
};

fn lqr(t_end: f64) -> ModelOptions {
    ModelOptions {
        controller: Controller::table1_state_feedback(),
        t_end,
        output_dt: 0.01,
        ..ModelOptions::default()
    }
}

/// Mean of the bit speed over [t0, t1] on the output grid.
fn mean_bit_speed(sim: &drillcore::model::Simulation, t0: f64, t1: f64) -> f64 {
    let v: Vec<f64> = sim
        .t
        .iter()
        .zip(&sim.y)
        .filter(|(t, _)| **t >= t0 && **t <= t1)
        .map(|(_, y)| y[5])
        .collect();
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn stepping_a_continuous_law_costs_no_restarts() {
    let p = Params::table1();
    let opts = lqr(10.0);
    let whole = simulate(&p, &opts).unwrap();
    let mut sim = Simulator::new(
        &p,
        &opts,
        &Formation::Homogeneous,
        Drive::Options,
        Recording::Full,
    )
    .unwrap();
    let n = 1000;
    for k in 1..=n {
        sim.advance_to(k as f64 * 0.01).unwrap();
    }
    let stepped = sim.finish();
    // Each stop truncates at most one step (6 new evaluations); nothing starts afresh.
    assert!(
        stepped.stats.n_rhs <= whole.stats.n_rhs + 6 * n,
        "{} vs {}",
        stepped.stats.n_rhs,
        whole.stats.n_rhs
    );
    assert_eq!(stepped.t.len(), whole.t.len());
    let (a, b) = (&stepped.summary, &whole.summary);
    assert!((a.mean_bit_speed_last_half - b.mean_bit_speed_last_half).abs() < 1e-4);
    assert_eq!(a.n_lift_offs, b.n_lift_offs);
}

#[test]
fn a_sampled_eq21_lqr_at_100_hz_behaves_as_the_continuous_one() {
    let p = Params::table1();
    let opts = lqr(30.0);
    let drive = Drive::sampled(opts.controller, 0.01, &p, Sensors::default());
    let mut sim =
        Simulator::new(&p, &opts, &Formation::Homogeneous, drive, Recording::Full).unwrap();
    sim.advance_to(30.0).unwrap();
    let out = sim.finish();
    assert!(out.failure.is_none());
    assert_eq!(out.summary.n_lift_offs, 0);
    assert_eq!(out.summary.stick_fraction, 0.0);
    let mean = mean_bit_speed(&out, 25.0, 30.0);
    assert!(
        (mean / p.omega_d - 1.0).abs() < 0.01,
        "mean bit speed {mean}"
    );
    // A sample costs at most the step it truncates and one fresh derivative: no restarts.
    let continuous = simulate(&p, &opts).unwrap();
    let bound = continuous.stats.n_rhs as f64 + 6.5 * 3001.0;
    assert!((out.stats.n_rhs as f64) <= bound, "{}", out.stats.n_rhs);
}

/// A law that fails at its `fail_at`-th sample with a non-finite voltage.
struct Failing {
    samples: usize,
    fail_at: usize,
}

impl SampledLaw for Failing {
    fn period(&self) -> f64 {
        0.01
    }

    fn sample(&mut self, _m: &Measurement) -> Result<f64, ControlError> {
        self.samples += 1;
        Ok(if self.samples > self.fail_at {
            f64::NAN
        } else {
            500.0
        })
    }
}

#[test]
fn a_non_finite_voltage_ends_the_run_with_its_time() {
    let p = Params::table1();
    let drive = Drive::Sampled {
        law: Box::new(Failing {
            samples: 0,
            fail_at: 50,
        }),
        sensors: Sensors::default(),
    };
    let mut sim = Simulator::new(
        &p,
        &lqr(2.0),
        &Formation::Homogeneous,
        drive,
        Recording::Full,
    )
    .unwrap();
    let err = sim.advance_to(2.0).unwrap_err();
    let ModelError::Control(c) = &err else {
        panic!("{err}")
    };
    assert!((c.t - 0.5).abs() < 1e-12, "{c}");
    assert!(err.to_string().contains("finite"), "{err}");
    // The run cannot go on, and keeps its outputs up to the failure.
    assert_eq!(sim.advance_to(2.0).unwrap_err(), err);
    let out = sim.finish();
    assert_eq!(out.failure, Some(err));
    assert!((out.t.last().unwrap() - 0.5).abs() < 1e-12);
}

#[test]
fn states_outside_the_borehole_and_bad_times_are_refused() {
    let p = Params::table1();
    let mut sim = Simulator::new(
        &p,
        &lqr(1.0),
        &Formation::Homogeneous,
        Drive::Options,
        Recording::Summary,
    )
    .unwrap();
    let c = p.derived().clearance;
    let mut y = sim.state();
    y[0] = 1.5 * c;
    let e = sim.set_state(y).unwrap_err().to_string();
    assert!(e.contains("r = ") && e.contains("clearance"), "{e}");
    y[0] = 0.5 * c;
    y[5] = f64::NAN;
    let e = sim.set_state(y).unwrap_err().to_string();
    assert!(e.contains("phi_dot = NaN"), "{e}");
    y[5] = 3.0;
    sim.set_state(y).unwrap();
    assert_eq!(sim.state()[5], 3.0);
    let e = sim.advance_to(2.0).unwrap_err().to_string();
    assert!(e.contains("t_end"), "{e}");
    sim.advance_to(0.5).unwrap();
    assert!(sim.advance_to(0.25).is_err());
    assert!(sim.set_voltage(f64::INFINITY).is_err());
}

#[test]
fn schedule_kinks_are_stops_and_the_lqr_tracks_a_ramp() {
    let p = Params::table1();
    let ramp = Schedule::new(
        "setpoint.omega_d",
        &[(0.0, 2.0), (10.0, 11.6)],
        Interpolation::Linear,
        |v| v > 0.0,
        "> 0",
    )
    .unwrap();
    let opts = ModelOptions {
        setpoints: Setpoints {
            omega_d: ramp,
            ..Setpoints::CONSTANT
        },
        ..lqr(30.0)
    };
    let out = simulate(&p, &opts).unwrap();
    assert!(out.failure.is_none());
    let kinks: Vec<f64> = out
        .events
        .iter()
        .filter_map(|e| match e {
            ModelEvent::Setpoint { t } => Some(*t),
            _ => None,
        })
        .collect();
    assert_eq!(kinks, [10.0]);
    // The LQR ends the stick-slip of the start-up: none in the last 10 s, and the bit turns at
    // the final setpoint; the open loop keeps sticking.
    let min_after = |sim: &drillcore::model::Simulation, t0: f64| {
        sim.t
            .iter()
            .zip(&sim.y)
            .filter(|(t, _)| **t >= t0)
            .map(|(_, y)| y[5])
            .fold(f64::INFINITY, f64::min)
    };
    assert!(
        min_after(&out, 20.0) > STICK_SPEED,
        "{}",
        min_after(&out, 20.0)
    );
    let mean = mean_bit_speed(&out, 25.0, 30.0);
    assert!((mean / 11.6 - 1.0).abs() < 0.01, "{mean}");
    let open = simulate(
        &p,
        &ModelOptions {
            controller: Controller::OpenLoop,
            ..opts
        },
    )
    .unwrap();
    assert!(min_after(&open, 20.0) < STICK_SPEED);
    // Both start in steady rotation at ω_d(0) = 2 rad/s.
    assert_eq!(out.y[0][5], 2.0);
}

#[test]
fn a_speed_set_while_running_keeps_the_reference_angle_continuous() {
    let p = Params::table1();
    let mut sim = Simulator::new(
        &p,
        &lqr(4.0),
        &Formation::Homogeneous,
        Drive::Options,
        Recording::Events,
    )
    .unwrap();
    sim.advance_to(2.0).unwrap();
    let before = sim.measurement().setpoint.angle;
    sim.set_omega_d(8.0).unwrap();
    let after = sim.measurement().setpoint;
    assert!((after.angle - before).abs() < 1e-12 && after.omega_d == 8.0);
    assert!(sim.set_omega_d(-1.0).is_err());
    sim.advance_to(4.0).unwrap();
    let a = sim.measurement().setpoint.angle;
    assert!((a - (before + 8.0 * 2.0)).abs() < 1e-9, "{a}");
    let events = sim.take_events().to_vec();
    assert!(events.contains(&ModelEvent::Setpoint { t: 2.0 }));
    assert!(sim.take_events().is_empty());
}

/// A P law on the table speed, sampled at 100 Hz.
struct SpeedLoop;

impl SampledLaw for SpeedLoop {
    fn period(&self) -> f64 {
        0.01
    }

    fn sample(&mut self, m: &Measurement) -> Result<f64, ControlError> {
        Ok(501.12 - 50.0 * (m.table_speed - m.setpoint.omega_d))
    }
}

#[test]
fn a_law_taking_over_at_a_sample_instant_sees_the_sensors_go_on() {
    let p = Params::table1();
    let opts = lqr(2.0);
    let mut sensors = Sensors::default();
    sensors.signals[1].noise = 0.05;
    sensors.signals[1].delay = 0.02;
    sensors.seed = 9;
    let run = |handover: Option<f64>| {
        let drive = Drive::Sampled {
            law: Box::new(SpeedLoop),
            sensors,
        };
        let mut sim = Simulator::new(
            &p,
            &opts,
            &Formation::Homogeneous,
            drive,
            Recording::Summary,
        )
        .unwrap();
        if let Some(t) = handover {
            sim.advance_to(t).unwrap();
            sim.set_sampled(Box::new(SpeedLoop), sensors).unwrap();
        }
        sim.advance_to(2.0).unwrap();
        sim.state()
    };
    let whole = run(None);
    assert_eq!(run(Some(1.0)), whole);
    // Off the sample grid the sensors start afresh: another run.
    assert_ne!(run(Some(1.005)), whole);
}
