//! The batch engine: results independent of the thread count (bitwise), per-case failures
//! recorded without affecting the other cases, and (scalar engine) the same summaries as single
//! runs; the ensemble engine's agreement with it is tests/ensemble.rs.

use drillcore::batch::{run_batch, run_batch_engine, run_batch_with, Case, CaseFailure, Engine};
use drillcore::model::{simulate, Controller, Formation, Layer, ModelError, ModelOptions, Params};

fn cases() -> Vec<Case> {
    let p = Params::table1();
    let open = ModelOptions {
        t_end: 6.0,
        ..ModelOptions::default()
    };
    let closed = ModelOptions {
        controller: Controller::table1_state_feedback(),
        ..open
    };
    let mut out = Vec::new();
    for (i, w) in [8.0, 10.0, 11.6, 13.0].into_iter().enumerate() {
        let q = Params {
            omega_d: w,
            mu: 0.2 + 0.05 * i as f64,
            ..p
        };
        out.push(Case::new(q, if i % 2 == 0 { open } else { closed }));
    }
    // A layered case.
    out.push(Case {
        params: p,
        options: open,
        formation: Formation::Layered {
            layers: vec![
                Layer::from_params(&p, 2.0 * p.rop()),
                Layer {
                    k_c: p.k_c / 10.0,
                    ..Layer::from_params(&p, f64::INFINITY)
                },
            ],
        },
        observer: None,
    });
    out
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let cases = cases();
    let one = run_batch(&cases, 1).unwrap();
    let two = run_batch(&cases, 2).unwrap();
    let default = run_batch(&cases, 0).unwrap();
    assert_eq!(one.len(), cases.len());
    // Bitwise: PartialEq on f64 fields, and the debug text (which would show -0.0 vs 0.0).
    assert_eq!(one, two);
    assert_eq!(one, default);
    assert_eq!(format!("{one:?}"), format!("{two:?}"));
    assert!(one.iter().all(|r| r.ok()));
    assert_eq!(one[4].run.final_layer, 1);
    // The same summaries as full single runs, in input order (on the scalar engine, whose
    // arithmetic is theirs).
    let scalar = run_batch_engine(cases.len(), 2, None, Engine::Scalar, |i| {
        Ok(cases[i].clone())
    });
    for (case, r) in cases.iter().zip(&scalar.unwrap()).take(4) {
        let sim = simulate(&case.params, &case.options).unwrap();
        assert_eq!(sim.summary, r.run.summary);
        assert_eq!(sim.stats, r.run.stats);
    }
}

#[test]
fn a_failing_case_is_recorded_and_the_others_are_unaffected() {
    let mut cases = cases();
    let reference = run_batch(&cases, 2).unwrap();
    // Invalid parameter, a step budget that runs out, an invalid layer.
    cases[1].params.k_c = -1.0;
    cases[2].options.max_steps = 50;
    if let Formation::Layered { layers } = &mut cases[4].formation {
        layers[1].s_0 = f64::NAN;
    }
    let got = run_batch(&cases, 2).unwrap();
    for i in [0, 3] {
        assert_eq!(got[i], reference[i]);
    }
    let f1 = got[1].failure.as_ref().unwrap();
    assert_eq!(f1.kind(), "invalid_config");
    assert!(
        f1.to_string().contains("params.k_c = -1.0 is out of range"),
        "{f1}: the message names the field"
    );
    assert_eq!(got[1].run.t_reached, 0.0);
    let f2 = got[2].failure.as_ref().unwrap();
    assert_eq!(f2.kind(), "too_many_steps");
    let t2 = f2.time().unwrap();
    assert!(t2 > 0.0 && t2 < 6.0, "{t2}");
    assert!(got[2].run.t_reached > 0.0 && got[2].run.t_reached <= t2);
    assert!(matches!(
        got[4].failure,
        Some(CaseFailure::Model(ModelError::InvalidLayer {
            layer: 1,
            field: "s_0",
            ..
        }))
    ));
}

#[test]
fn a_builder_error_or_panic_is_a_failure_of_that_case_only() {
    let p = Params::table1();
    let o = ModelOptions {
        t_end: 1.0,
        ..ModelOptions::default()
    };
    // Silence the panic message of the deliberate panic.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let got = run_batch_with(3, 2, |i| match i {
        0 => Ok(Case::new(p, o)),
        1 => Err(ModelError::InvalidOption {
            field: "t_end",
            value: -1.0,
            allowed: "> 0",
        }),
        _ => panic!("deliberate"),
    })
    .unwrap();
    std::panic::set_hook(hook);
    assert!(got[0].ok());
    assert_eq!(got[1].failure.as_ref().unwrap().kind(), "invalid_config");
    assert_eq!(
        got[2].failure,
        Some(CaseFailure::Panic("deliberate".into()))
    );
}

#[test]
fn decimated_series_are_the_full_run_samples() {
    use drillcore::batch::{run_batch_series, SeriesSpec, Signal};
    let cases = cases();
    let spec = SeriesSpec {
        every: 10,
        signals: vec![Signal::BitSpeed, Signal::Wob, Signal::Axial],
    };
    let got = run_batch_series(cases.len(), 2, Some(&spec), |i| Ok(cases[i].clone())).unwrap();
    let plain = run_batch(&cases, 1).unwrap();
    // The series does not change the summary (the default engine).
    for (r, q) in got.iter().zip(&plain) {
        assert_eq!(r.run, q.run);
    }
    let case = |i: usize| Ok(cases[i].clone());
    let got = run_batch_engine(cases.len(), 2, Some(&spec), Engine::Scalar, case).unwrap();
    for (case, r) in cases.iter().zip(&got).take(4) {
        let sim = simulate(&case.params, &case.options).unwrap();
        let (states, signals) = (sim.states(), sim.signals());
        let every: Vec<usize> = (0..sim.t.len()).step_by(10).collect();
        assert_eq!(r.series.len(), 3);
        assert_eq!(r.series[0].len(), every.len());
        for (k, &i) in every.iter().enumerate() {
            assert_eq!(r.series[0][k], signals.bit_speed[i]);
            assert_eq!(r.series[1][k], signals.wob[i]);
            assert_eq!(r.series[2][k], states[i][9]);
        }
    }
}
