//! Round trips of the `serde` and `toml` features: every example configuration through JSON and
//! through the Rust TOML writer comes back identical; a summary and an event log survive JSON.
#![cfg(all(feature = "serde", feature = "toml"))]

use std::path::Path;

use drillcore::config::{ControllerKind, RunConfig};
use drillcore::model::{simulate, ModelEvent, ModelOptions, Params, Summary};

/// The run configurations of `examples/` (the study and map specs have their own sections).
fn examples() -> Vec<(String, RunConfig)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        if path.extension().is_some_and(|e| e == "toml")
            && !text.contains("[study]")
            && !text.contains("[map]")
        {
            let cfg = RunConfig::from_toml_str(&text).unwrap();
            out.push((path.display().to_string(), cfg));
        }
    }
    assert!(out.len() >= 6, "{} example configurations", out.len());
    out
}

#[test]
fn configurations_round_trip_through_json_and_toml() {
    let mut cases = examples();
    for kind in ControllerKind::ALL {
        cases.push((kind.name().into(), RunConfig::paper(kind)));
    }
    for (name, cfg) in cases {
        let json = serde_json::to_string(&cfg).unwrap();
        let back: RunConfig = serde_json::from_str(&json).unwrap();
        assert_eq!(back, cfg, "{name}: JSON");
        let toml = cfg.to_toml_string();
        assert_eq!(
            RunConfig::from_toml_str(&toml).unwrap(),
            cfg,
            "{name}: TOML\n{toml}"
        );
    }
}

#[test]
fn a_deserialized_configuration_is_checked_by_the_schema() {
    let e = serde_json::from_str::<RunConfig>(r#"{"params": {"omega_d": 110.0}}"#).unwrap_err();
    assert!(e.to_string().contains("not rpm"), "{e}");
    let e = serde_json::from_str::<RunConfig>(r#"{"parms": {}}"#).unwrap_err();
    assert!(e.to_string().contains("Did you mean"), "{e}");
    let e = serde_json::from_str::<RunConfig>("[1, 2]").unwrap_err();
    assert!(e.to_string().contains("table of sections"), "{e}");
}

#[test]
fn summaries_and_events_round_trip_through_json() {
    let opts = ModelOptions {
        t_end: 8.0,
        ..ModelOptions::default()
    };
    let sim = simulate(&Params::table1(), &opts).unwrap();
    assert!(sim.events.len() > 5, "the open loop bounces within 8 s");
    let json = serde_json::to_string(&sim.summary).unwrap();
    assert_eq!(serde_json::from_str::<Summary>(&json).unwrap(), sim.summary);
    let json = serde_json::to_string(&sim.events).unwrap();
    assert!(json.contains(r#""kind":"lift_off""#), "{json}");
    assert_eq!(
        serde_json::from_str::<Vec<ModelEvent>>(&json).unwrap(),
        sim.events
    );
}
