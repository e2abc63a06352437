//! Every run configuration in `examples/`, loaded in Rust (`RunConfig::from_toml_file`), runs
//! with the controller it names through `RunConfig::simulate`: an `lqr_observer` example gets
//! the observer designed in the core, never the open loop (issue 21, item 4). The bitwise
//! comparison with Python's run is `tests/test_examples_rust_python.py`.

#![cfg(feature = "toml")]

use drillcore::config::{ControllerKind, RunConfig, Value};
use drillcore::model::{Formation, ModelError, ObserverError};

fn examples() -> Vec<std::path::PathBuf> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    paths.sort();
    paths
}

/// Study and map specifications have a `[study]` or `[map]` table: not run configurations.
fn is_spec(path: &std::path::Path) -> bool {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .any(|l| matches!(l.trim(), "[study]" | "[map]"))
}

fn short(mut cfg: RunConfig) -> RunConfig {
    cfg.set("run.t_end", &Value::Real(2.0)).unwrap();
    cfg
}

#[test]
fn every_example_runs_with_the_controller_it_names() {
    let mut observers = 0;
    for path in examples().iter().filter(|p| !is_spec(p)) {
        let cfg = short(RunConfig::from_toml_file(path).unwrap());
        let sim = cfg.simulate(&Formation::Homogeneous, None).unwrap();
        assert!(
            sim.failure.is_none(),
            "{}: {:?}",
            path.display(),
            sim.failure
        );
        let signals = sim.signals();
        let observer = cfg.controller.kind == ControllerKind::LqrObserver;
        assert_eq!(cfg.observer().unwrap().is_some(), observer);
        assert_eq!(!signals.bit_speed_estimate.is_empty(), observer);
        if observer {
            observers += 1;
            // Not the open loop: the voltage moves, and the run differs from the open loop's.
            let open = cfg.derived().n_k_m * cfg.params.omega_d;
            assert!(signals.v_c.iter().any(|&v| (v - open).abs() > 1.0));
            let mut open_cfg = cfg;
            open_cfg.controller.kind = ControllerKind::OpenLoop;
            let open_loop = open_cfg.simulate(&Formation::Homogeneous, None).unwrap();
            assert_ne!(sim.summary, open_loop.summary, "{}", path.display());
        }
    }
    assert!(observers >= 1, "no lqr_observer example");
}

#[test]
fn the_continuous_and_sampled_observers_run_from_a_config() {
    for period in [0.0, 0.002, 0.01] {
        let mut cfg = short(RunConfig::paper(ControllerKind::LqrObserver));
        cfg.set("controller.period", &Value::Real(period)).unwrap();
        let observer = cfg.observer().unwrap().unwrap();
        assert_eq!(observer.design_period, period);
        let sim = cfg.simulate(&Formation::Homogeneous, None).unwrap();
        assert!(sim.failure.is_none());
        // The estimate starts at the true bit speed and stays close to it.
        let signals = sim.signals();
        let (bit, est) = (&signals.bit_speed, &signals.bit_speed_estimate);
        assert!((est[0] - bit[0]).abs() < 1e-9);
        let worst = bit
            .iter()
            .zip(est)
            .map(|(b, e)| (b - e).abs())
            .fold(0.0, f64::max);
        assert!(worst < 5.0, "T = {period}: {worst}");
    }
}

#[test]
fn a_failed_design_is_an_error_naming_controller_kind() {
    let e = ModelError::from(ObserverError::Design {
        period: 0.01,
        reason: "the closed loop is not stable".into(),
    });
    let c = e.config_error().unwrap();
    assert_eq!(c.key, "controller.kind");
    assert!(c.message.contains("lqr_observer"), "{}", c.message);
    assert_eq!(e.kind(), "invalid_config");
}
