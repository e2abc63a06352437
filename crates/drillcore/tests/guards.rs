//! The budgets and ranges of the configuration schema guard every Rust entry point (issue 21,
//! items 5, 6, 11, 12, 13): `ModelOptions::validate`, the `Simulator` setters and
//! `advance_to`, the sensors of a sampled law and `run_batch`. A run too long for the output
//! budget, a sensor delay of 1e8 s or a period of 1e-300 s is a typed error naming the key or
//! argument with its range, never an allocation failure, an overflow or a panic.

use drillcore::batch::{run_batch, Case};
use drillcore::config::RunConfig;
use drillcore::model::{
    simulate, simulate_summary, Controller, Drive, Formation, ModelError, ModelOptions, Params,
    Recording, Sensor, Sensors, Simulator,
};

/// The key a configuration-type error names (`None` for other errors).
fn key(e: &ModelError) -> Option<String> {
    e.config_error().map(|c| c.key)
}

fn summary_sim(opts: &ModelOptions, drive: Drive) -> Simulator {
    Simulator::new(
        &Params::table1(),
        opts,
        &Formation::Homogeneous,
        drive,
        Recording::Summary,
    )
    .unwrap()
}

/// An argument error of a `Simulator` method: typed, naming `name`, with its range.
fn assert_argument(e: &ModelError, name: &str, range: &str) {
    assert_eq!(e.kind(), "invalid_argument", "{e}");
    let text = e.to_string();
    assert!(text.starts_with(&format!("{name} = ")), "{text}");
    assert!(text.contains(range), "{text}");
}

// Item 5: a long run is an error naming the budget, not an abort.

#[test]
fn a_run_beyond_the_output_budget_is_an_error_naming_output_dt() {
    let p = Params::table1();
    for (t_end, output_dt) in [(1e7, 1e-3), (30.0, 1e-15), (1e300, 1e-3)] {
        let opts = ModelOptions {
            t_end,
            output_dt,
            ..ModelOptions::default()
        };
        let e = simulate(&p, &opts).unwrap_err();
        assert_eq!(key(&e).as_deref(), Some("output_dt"), "{e}");
        assert!(e.to_string().contains("max_samples"), "{e}");
        let e = simulate_summary(&p, &opts, &Formation::Homogeneous).unwrap_err();
        assert_eq!(key(&e).as_deref(), Some("output_dt"), "{e}");
    }
    // The step floor of the schema: t_end / max_step at most 1e7 steps.
    let opts = ModelOptions {
        t_end: 1e6,
        output_dt: 1.0,
        max_step: 1e-3,
        ..ModelOptions::default()
    };
    let e = simulate(&p, &opts).unwrap_err();
    assert_eq!(key(&e).as_deref(), Some("max_step"), "{e}");
}

#[test]
fn an_output_interval_longer_than_the_run_is_refused_as_by_the_configuration() {
    let opts = ModelOptions {
        t_end: 1.0,
        output_dt: 10.0,
        ..ModelOptions::default()
    };
    let e = simulate(&Params::table1(), &opts).unwrap_err();
    assert_eq!(key(&e).as_deref(), Some("output_dt"), "{e}");
    assert!(e.to_string().contains("(0, 1] s"), "{e}");
}

#[test]
fn one_case_beyond_the_budgets_does_not_kill_the_batch() {
    let p = Params::table1();
    let good = ModelOptions {
        t_end: 1.0,
        output_dt: 0.01,
        ..ModelOptions::default()
    };
    let mut sensed = Sensors::default();
    sensed.signals[1].delay = 1e8;
    let bad = [
        ModelOptions { t_end: 1e7, ..good },
        ModelOptions {
            output_dt: 1e-15,
            ..good
        },
        ModelOptions {
            t_end: 1e300,
            ..good
        },
        ModelOptions {
            controller: Controller::table1_state_feedback(),
            controller_period: 0.01,
            sensors: sensed,
            ..good
        },
        ModelOptions {
            controller: Controller::table1_state_feedback(),
            controller_period: 1e-300,
            ..good
        },
    ];
    let mut cases = vec![Case::new(p, good)];
    cases.extend(bad.iter().map(|o| Case::new(p, *o)));
    cases.push(Case::new(p, good));
    let got = run_batch(&cases, 2).unwrap();
    assert!(got[0].ok() && got[got.len() - 1].ok());
    assert_eq!(
        format!("{:?}", got[0].run),
        format!("{:?}", got[got.len() - 1].run)
    );
    for r in &got[1..got.len() - 1] {
        let f = r.failure.as_ref().expect("refused");
        assert_eq!(f.kind(), "invalid_config", "{f}");
    }
}

// Item 6: the setters refuse what the configuration refuses, naming the argument.

#[test]
fn the_setters_refuse_what_the_schema_refuses_naming_the_argument() {
    let opts = ModelOptions {
        t_end: 1.0,
        output_dt: 0.01,
        ..ModelOptions::default()
    };
    let mut sim = summary_sim(&opts, Drive::Options);
    for w in [1e6, 0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = sim.set_omega_d(w).unwrap_err();
        assert_argument(&e, "omega_d", "(0, 100] rad/s");
    }
    for f in [-1.0, f64::NAN, f64::NEG_INFINITY] {
        let e = sim.set_f_0(f).unwrap_err();
        assert_argument(&e, "f_0", ">= 0 N");
        assert!(!e.to_string().contains("f_0[1]"), "{e}");
    }
    for v in [1e12, -1e12, f64::NAN] {
        let e = sim.set_voltage(v).unwrap_err();
        assert_argument(&e, "voltage", "V");
    }
    let mut state = sim.state();
    state[0] = -1e-3;
    let e = sim.set_state(state).unwrap_err();
    assert_argument(&e, "r", "[0, ");
    state[0] = 1e-3;
    state[8] = f64::NAN;
    let e = sim.set_state(state).unwrap_err();
    assert_argument(&e, "current", "finite");
    // Nothing refused has changed the run: it goes on to t_end.
    sim.set_omega_d(12.0).unwrap();
    sim.set_f_0(1.2e5).unwrap();
    sim.set_voltage(450.0).unwrap();
    sim.advance_to(1.0).unwrap();
}

#[test]
fn advancing_to_a_bad_time_is_an_argument_error_naming_t() {
    let opts = ModelOptions {
        t_end: 1.0,
        output_dt: 0.01,
        ..ModelOptions::default()
    };
    let mut sim = summary_sim(&opts, Drive::Options);
    for t in [0.0, -1.0, 2.0, f64::NAN] {
        let e = sim.advance_to(t).unwrap_err();
        assert_argument(&e, "t", "(0, 1] s");
    }
    // An argument error is not a failure of the run.
    assert!(sim.failure().is_none());
    sim.advance_to(0.5).unwrap();
    let e = sim.advance_to(0.5).unwrap_err();
    assert_argument(&e, "t", "(0.5, 1] s");
}

// Items 11 and 12: sensor histories and sample rates are budgeted before allocation.

fn sampled(period: f64) -> RunConfig {
    let mut cfg = RunConfig::paper(drillcore::config::ControllerKind::Lqr);
    cfg.controller.period = period;
    cfg
}

#[test]
fn a_huge_sensor_delay_or_period_is_a_field_error_naming_the_key() {
    for (setting, v) in [("delay", 1e8), ("delay", 1e6), ("period", 1e6)] {
        let mut cfg = sampled(0.01);
        let s = &mut cfg.sensors.signals[1];
        match setting {
            "delay" => s.delay = v,
            _ => s.period = v,
        }
        let e = cfg.validate().unwrap_err();
        assert_eq!(e.key, format!("sensors.table_speed_{setting}"), "{e}");
        assert_eq!(e.allowed, "[0, 30] s", "{e}");
        // The core refuses the same settings before sizing anything.
        let err = simulate(&cfg.params, &cfg.model_options()).unwrap_err();
        assert_eq!(key(&err), Some(e.key.clone()), "{err}");
    }
}

#[test]
fn a_study_case_with_a_huge_delay_or_tiny_period_fails_alone_on_both_engines() {
    use drillcore::batch::{run_overrides, CaseFormations, Engine, Overrides};
    use drillcore::model::ensemble::Width;
    let mut base = sampled(0.01);
    base.run.t_end = 1.0;
    base.run.dt = 0.01;
    let columns = vec![
        (
            "sensors.table_speed_delay".to_string(),
            vec![0.0, 1e8, 1e6, 0.0, 0.0],
        ),
        (
            "sensors.table_speed_period".to_string(),
            vec![0.0, 0.0, 0.0, 1e6, 0.0],
        ),
        (
            "controller.period".to_string(),
            vec![0.01, 0.01, 0.01, 0.01, 1e-300],
        ),
    ];
    let ov = Overrides::new(&base, columns).unwrap();
    for engine in [Engine::Scalar, Engine::Ensemble(Width::Four)] {
        let got = run_overrides(
            &base,
            &ov,
            &CaseFormations::Same(Vec::new()),
            2,
            None,
            None,
            None,
            engine,
        )
        .unwrap();
        assert!(got[0].ok(), "{:?}", got[0].failure);
        let keys = [
            "sensors.table_speed_delay",
            "sensors.table_speed_delay",
            "sensors.table_speed_period",
            "controller.period",
        ];
        for (r, key) in got[1..].iter().zip(keys) {
            let f = r.failure.as_ref().expect("refused");
            assert_eq!(f.kind(), "invalid_config", "{f}");
            assert!(f.to_string().starts_with(key), "{f}");
        }
    }
}

#[test]
fn a_sensor_history_beyond_its_budget_is_refused() {
    // Within t_end, but 1.5e7 controller samples of delay: beyond the history budget.
    let mut cfg = sampled(1e-3);
    cfg.run.t_end = 2e4;
    cfg.run.dt = 1.0;
    cfg.solver.max_steps = 100_000_000;
    cfg.sensors.signals[4].delay = 1.5e4;
    let e = cfg.validate().unwrap_err();
    assert_eq!(e.key, "sensors.bit_speed_delay", "{e}");
    assert!(e.message.contains("history"), "{e}");
    let err = simulate(&cfg.params, &cfg.model_options()).unwrap_err();
    assert_eq!(
        key(&err).as_deref(),
        Some("sensors.bit_speed_delay"),
        "{err}"
    );
}

#[test]
fn a_controller_period_of_1e_300_is_a_field_error() {
    let mut cfg = sampled(1e-300);
    let e = cfg.validate().unwrap_err();
    assert_eq!(e.key, "controller.period", "{e}");
    assert_eq!(e.allowed, "0 (continuous) or >= 3e-06 s", "{e}");
    assert!(e.message.contains("at least 1e-06 s"), "{e}");
    assert!(e.message.len() < 400 && e.message.contains("1e-300"), "{e}");
    // The combination of the audit (a panic "capacity overflow" on main).
    cfg.sensors.signals[0].delay = 8.28e-6;
    cfg.sensors.signals[0].period = 0.0151;
    let e = cfg.validate().unwrap_err();
    assert!(e.key.starts_with("controller.period"), "{e}");
    let err = simulate(&cfg.params, &cfg.model_options()).unwrap_err();
    assert_eq!(key(&err).as_deref(), Some("controller_period"), "{err}");
}

#[test]
fn the_sample_count_of_a_sampled_law_is_within_the_step_budget() {
    // 30 s at 1 µs is 3e7 samples, each a stop of the integration: beyond 1e7 steps.
    let cfg = sampled(1e-6);
    let e = cfg.validate().unwrap_err();
    assert_eq!(e.key, "controller.period", "{e}");
    assert!(
        e.message.contains("solver.max_steps = 10000000 samples"),
        "{e}"
    );
    let err = simulate(&cfg.params, &cfg.model_options()).unwrap_err();
    assert_eq!(key(&err).as_deref(), Some("controller_period"), "{err}");
    // A sampled law installed in a running simulator meets the same floor.
    let opts = ModelOptions {
        t_end: 1.0,
        output_dt: 0.01,
        ..ModelOptions::default()
    };
    let mut sim = summary_sim(&opts, Drive::Options);
    let law = Drive::sampled(
        Controller::table1_state_feedback(),
        1e-300,
        &cfg.params,
        Sensors::default(),
    );
    let Drive::Sampled { law, sensors } = law else {
        unreachable!()
    };
    let e = sim.set_sampled(law, sensors).unwrap_err();
    assert_eq!(key(&e).as_deref(), Some("controller.period"), "{e}");
}

#[test]
fn a_sampled_observer_sizes_nothing_before_its_sensors_are_checked() {
    use drillcore::model::{Model, ObserverController, ObserverStart, SampledObserver};
    use nalgebra::SMatrix;
    // Any finite observer: only the buffers sized from the sensors matter here.
    let obs = ObserverController {
        a: SMatrix::zeros(),
        b: SMatrix::zeros(),
        c: SMatrix::zeros(),
        l: SMatrix::zeros(),
        w: SMatrix::zeros(),
        k: drillcore::model::TABLE1_GAINS,
        start: ObserverStart::Zero,
        design_period: 0.0,
    };
    let model = Model::new(Params::table1(), ModelOptions::default()).unwrap();
    let mut sensors = Sensors::default();
    sensors.signals[0].delay = 1e8;
    let e = SampledObserver::new(obs, 0.01, &model, &sensors).unwrap_err();
    assert_eq!(key(&e).as_deref(), Some("sensors.table_angle_delay"), "{e}");
    let e = SampledObserver::new(obs, 1e-300, &model, &Sensors::default()).unwrap_err();
    assert_eq!(key(&e).as_deref(), Some("controller.period"), "{e}");
}

// Item 13: small and huge numbers in messages are short.

#[test]
fn messages_print_numbers_in_their_shortest_form() {
    let p = Params::table1();
    let opts = ModelOptions {
        t_end: 1e-300,
        output_dt: -1e-300,
        ..ModelOptions::default()
    };
    let e = simulate(&p, &opts).unwrap_err();
    let text = e.to_string();
    assert!(text.contains("-1e-300") && text.len() < 200, "{text}");
    let mut sim = summary_sim(
        &ModelOptions {
            t_end: 1.0,
            output_dt: 0.01,
            ..ModelOptions::default()
        },
        Drive::Options,
    );
    let text = sim.advance_to(-1e-300).unwrap_err().to_string();
    assert!(text.contains("-1e-300") && text.len() < 200, "{text}");
    let mut sensors = Sensors::default();
    sensors.signals[2] = Sensor {
        noise: -1e-300,
        ..Sensor::default()
    };
    let cfg = ModelOptions {
        controller: Controller::table1_state_feedback(),
        controller_period: 0.01,
        sensors,
        t_end: 1.0,
        output_dt: 0.01,
        ..ModelOptions::default()
    };
    let text = simulate(&p, &cfg).unwrap_err().to_string();
    assert!(text.contains("-1e-300") && text.len() < 200, "{text}");
}

/// `10^k` for a power of ten `x`, as docs/limits.md writes it.
fn power_of_ten(x: f64) -> String {
    let text = format!("{x:e}");
    let k = text.strip_prefix("1e").expect("a power of ten");
    format!("10^{k}")
}

#[test]
fn the_budgets_in_the_docs_are_the_code_s() {
    use drillcore::config::schema::{SAMPLED_PERIOD, VOLTAGE};
    use drillcore::config::MAX_SENSOR_HISTORY;
    let docs = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/limits.md"),
    )
    .unwrap();
    let floor = SAMPLED_PERIOD.lo.unwrap();
    let (lo, hi) = (VOLTAGE.lo.unwrap(), VOLTAGE.hi.unwrap());
    assert_eq!(lo, -hi);
    for quoted in [
        format!(
            "at least {} s (`schema::SAMPLED_PERIOD`)",
            power_of_ten(floor)
        ),
        format!(
            "together at most {} controller samples",
            power_of_ten(MAX_SENSOR_HISTORY)
        ),
        format!(
            "`set_voltage` [−{}, {}] V",
            power_of_ten(hi),
            power_of_ten(hi)
        ),
    ] {
        assert!(docs.contains(&quoted), "docs/limits.md lacks {quoted:?}");
    }
}
