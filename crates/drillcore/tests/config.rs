//! The run configuration: TOML files, the schema's checks, and per-case overrides that get the
//! message a single run gets.

use drillcore::batch::{run_overrides, CaseFormations, Engine, Overrides};
use drillcore::config::{RunConfig, Value, FIELDS};
use drillcore::model::{simulate, ModelOptions, Params};

/// An example configuration of the repository (read with the `toml` feature).
#[cfg(feature = "toml")]
fn example(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name)
}

#[cfg(feature = "toml")]
#[test]
fn the_example_files_are_the_paper_cases() {
    let open = RunConfig::from_toml_file(&example("paper_open_loop.toml")).unwrap();
    assert_eq!(open, RunConfig::default());
    let closed = RunConfig::from_toml_file(&example("paper_closed_loop.toml")).unwrap();
    assert_eq!(
        closed,
        RunConfig::paper(drillcore::config::ControllerKind::Lqr)
    );
}

#[cfg(feature = "toml")]
#[test]
fn toml_errors_name_the_key_and_the_range() {
    let e = RunConfig::from_toml_str("[params]\nf_0 = 100\n").unwrap_err();
    assert_eq!(e.key, "params.f_0");
    assert!(e.message.contains("did you mean 100e3 (100 kN)?"), "{e}");
    let e = RunConfig::from_toml_str("[params]\nf0 = 1e5\n").unwrap_err();
    assert!(e.message.contains("Did you mean 'f_0'?"), "{e}");
    let e = RunConfig::from_toml_str("[controller]\nkind = \"pi\"\ngains = [1, 2, 3, 4, 5]\n")
        .unwrap_err();
    assert_eq!(e.key, "controller.gains");
    assert!(
        e.message.contains("not used by controller kind 'pi'"),
        "{e}"
    );
    let e = RunConfig::from_toml_str("[run]\nt_end = 1e300\n").unwrap_err();
    assert!(e.message.contains("run.max_samples"), "{e}");
    let deep = "a = ".to_string() + &"[".repeat(40) + &"]".repeat(40);
    assert!(RunConfig::from_toml_str(&format!("[params]\n{deep}\n")).is_err());
    assert!(RunConfig::from_toml_str("[params\n")
        .unwrap_err()
        .message
        .contains("TOML"));
}

#[test]
fn the_default_configuration_is_the_default_model() {
    let cfg = RunConfig::default();
    assert_eq!(cfg.params, Params::table1());
    assert_eq!(cfg.model_options(), ModelOptions::default());
    // Every field reads back what it holds, and the defaults pass their own checks.
    let mut copy = cfg;
    for f in FIELDS.iter().filter(|f| f.is_used(&cfg)) {
        f.assign(&mut copy, &f.get(&cfg)).unwrap();
    }
    assert_eq!(copy, cfg);
    assert_eq!(RunConfig::from_table(&cfg.to_table()).unwrap(), cfg);
}

#[test]
fn an_override_gets_the_message_of_a_single_run() {
    let base = RunConfig {
        run: drillcore::config::RunSection {
            t_end: 0.5,
            ..RunConfig::default().run
        },
        ..RunConfig::default()
    };
    for (key, bad) in [
        ("params.omega_d", 110.0),
        ("params.k_c", 25.0),
        ("solver.rtol", 2.0),
    ] {
        let mut single = base;
        let want = single.set(key, &Value::Real(bad)).unwrap_err();
        let good = base.get(key).unwrap().as_f64().unwrap();
        let ov = Overrides::new(&base, vec![(key.to_string(), vec![good, bad])]).unwrap();
        assert_eq!(ov.first_invalid(&base).unwrap(), (1, want.clone()));
        let got = run_overrides(
            &base,
            &ov,
            &CaseFormations::Same(Vec::new()),
            1,
            None,
            None,
            None,
            Engine::Scalar,
        )
        .unwrap();
        assert!(got[0].ok());
        let failure = got[1].failure.as_ref().unwrap();
        assert_eq!(failure.kind(), "invalid_config");
        assert_eq!(failure.to_string(), want.message);
        // The good case is the single run with that value (the scalar engine's arithmetic).
        let sim = simulate(&base.params, &base.model_options()).unwrap();
        assert_eq!(got[0].run.summary, sim.summary);
    }
    // A key the base does not use, or on which it does not depend, is refused up front.
    let e = Overrides::new(&base, vec![("controller.kp".into(), vec![1.0])]).unwrap_err();
    assert!(
        e.message
            .contains("not used by controller kind 'open_loop'"),
        "{e}"
    );
    let e = Overrides::new(&base, vec![("wall.k_w".into(), vec![1e7])]).unwrap_err();
    assert!(e.message.contains("wall model 'impact'"), "{e}");
}

#[test]
fn every_summary_metric_has_its_unit() {
    let s = drillcore::model::Summary::default();
    let names: Vec<&str> = s
        .floats()
        .iter()
        .map(|(n, _)| *n)
        .chain(s.counts().iter().map(|(n, _)| *n))
        .collect();
    let units: Vec<&str> = drillcore::model::Summary::UNITS
        .iter()
        .map(|(n, _)| *n)
        .collect();
    assert_eq!(units, names);
}

#[test]
fn budgets_are_checked_before_a_run_starts() {
    let mut cfg = RunConfig::default();
    cfg.set("run.t_end", &Value::Real(1.0)).unwrap();
    cfg.set("solver.max_step", &Value::Real(1e-8)).unwrap();
    let e = cfg.validate().unwrap_err();
    assert_eq!(e.key, "solver.max_step");
    assert!(e.message.contains("run.t_end"), "{e}");
    let mut cfg = RunConfig::default();
    cfg.set("run.dt", &Value::Real(1e-12)).unwrap();
    let e = cfg.validate().unwrap_err();
    assert!(e.message.contains("run.max_samples"), "{e}");
    let e = cfg
        .set("solver.event_samples", &Value::Int(1_000_000))
        .unwrap_err();
    assert_eq!(e.key, "solver.event_samples");
}
