//! The ensemble engine (cases side by side in SIMD lanes): a case's result does not depend on
//! its neighbours, the lane width, the thread count or the block it is in (bitwise), and agrees
//! with the scalar engine to the round-off of the vector sin/cos/exp; impacts, sustained wall
//! contact, layer changes, sampled laws, a compliant wall, other switches and failing cases
//! included.

use drillcore::batch::{run_batch_engine, Case, CaseResult, Engine};
use drillcore::model::ensemble::Width;
use drillcore::model::{Controller, Formation, Layer, ModelError, ModelOptions, Params, WallModel};

/// A mixed set of `n` cases: open and closed loop, sampled at 100 Hz, random-ish μ, k_c, s_0,
/// ω_d; every 7th layered, every 11th on a compliant wall, every 13th without the elastic
/// moment, every 17th with n_b = 2, every 19th with a step budget it cannot meet.
fn mixed(n: usize) -> Vec<Case> {
    let p = Params::table1();
    (0..n)
        .map(|i| {
            let u = |k: usize| ((i * 7919 + k * 104_729) % 1000) as f64 / 1000.0;
            let mut q = Params {
                mu: 0.15 + 0.3 * u(1),
                k_c: p.k_c * (0.3 + 2.0 * u(2)),
                s_0: 0.0005 + 0.0015 * u(3),
                omega_d: 6.0 + 10.0 * u(4),
                ..p
            };
            let mut o = ModelOptions {
                t_end: 12.0,
                output_dt: 0.01,
                rtol: 1e-5,
                controller: match i % 3 {
                    0 => Controller::OpenLoop,
                    _ => Controller::table1_state_feedback(),
                },
                controller_period: if i % 3 == 2 { 0.01 } else { 0.0 },
                ..ModelOptions::default()
            };
            if i % 11 == 5 {
                o.wall_model = WallModel::Compliant {
                    k_w: 1e7,
                    c_w: 1e3,
                    v_eps: 1e-3,
                };
            }
            if i % 13 == 6 {
                o.elastic_moment = false;
            }
            if i % 17 == 8 {
                q.n_b = 2.0;
            }
            if i % 19 == 9 {
                o.max_steps = 50;
            }
            let formation = if i % 7 == 3 {
                Formation::Layered {
                    layers: vec![
                        Layer::from_params(&q, 3.0 * q.rop()),
                        Layer {
                            k_c: q.k_c / 5.0,
                            ..Layer::from_params(&q, f64::INFINITY)
                        },
                    ],
                }
            } else {
                Formation::Homogeneous
            };
            Case {
                params: q,
                options: o,
                formation,
                observer: None,
            }
        })
        .collect()
}

fn run(cases: &[Case], threads: usize, engine: Engine) -> Vec<CaseResult> {
    run_batch_engine(cases.len(), threads, None, engine, |i| Ok(cases[i].clone())).unwrap()
}

/// Equal to the bit: `PartialEq` on the floats and the debug text (which shows −0.0 and NaN).
fn assert_same(a: &[CaseResult], b: &[CaseResult]) {
    assert_eq!(a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert_eq!(format!("{x:?}"), format!("{y:?}"), "case {i}");
    }
}

#[test]
fn the_ensemble_does_not_depend_on_the_width_or_the_thread_count() {
    let cases = mixed(60);
    let reference = run(&cases, 1, Engine::Ensemble(Width::Four));
    // The mix exercises what it claims.
    assert!(reference.iter().any(|r| r.run.counts.impacts > 0));
    assert!(reference.iter().any(|r| r.run.counts.contact_modes > 0));
    assert!(reference.iter().any(|r| r.run.final_layer == 1));
    assert!(reference.iter().any(|r| r.failure.is_some()));
    assert!(reference.iter().filter(|r| r.ok()).count() > 40);
    assert_same(&reference, &run(&cases, 2, Engine::Ensemble(Width::Four)));
    for threads in [1, 2] {
        assert_same(
            &reference,
            &run(&cases, threads, Engine::Ensemble(Width::Eight)),
        );
    }
}

#[test]
fn the_ensemble_agrees_with_the_scalar_engine_to_round_off() {
    let cases = mixed(60);
    let scalar = run(&cases, 1, Engine::Scalar);
    let lanes = run(&cases, 2, Engine::Ensemble(Width::Eight));
    let mut rel = Vec::new();
    for (i, (a, b)) in scalar.iter().zip(&lanes).enumerate() {
        let kind = |r: &CaseResult| r.failure.as_ref().map(|f| f.kind());
        assert_eq!(kind(a), kind(b), "case {i}");
        if a.ok() {
            let (u, v) = (
                a.run.summary.mean_bit_speed_last_half,
                b.run.summary.mean_bit_speed_last_half,
            );
            let d = (u - v).abs() / u.abs();
            // Chaotic cases (stick–slip, impacts) grow the round-off; none beyond 1e-4 (7.8e-6
            // at most here, in the debug and the release profile alike: their bits agree since
            // issue 21 — a 1-ulp change of k_0 had moved case 15 to 1.0e-4).
            assert!(d < 1e-4, "case {i}: {u} vs {v}");
            rel.push(d);
        }
    }
    // Most cases agree to round-off, and not all bits are the scalar engine's (the vector
    // functions are in use).
    rel.sort_by(f64::total_cmp);
    assert!(rel[rel.len() / 2] < 1e-12, "median {}", rel[rel.len() / 2]);
    assert!(rel.iter().any(|&d| d > 0.0));
}

#[test]
fn a_case_does_not_depend_on_its_neighbours() {
    let cases = mixed(40);
    let reference = run(&cases, 1, Engine::Ensemble(Width::Four));
    // Reversed and interleaved orders put every case beside other cases and in other blocks.
    let order: Vec<usize> = (0..40).rev().chain((0..40).step_by(3)).collect();
    let shuffled: Vec<Case> = order.iter().map(|&i| cases[i].clone()).collect();
    let got = run(&shuffled, 2, Engine::Ensemble(Width::Eight));
    for (k, &i) in order.iter().enumerate() {
        assert_eq!(
            format!("{:?}", got[k]),
            format!("{:?}", reference[i]),
            "case {i}"
        );
    }
}

#[test]
fn invalid_and_panicking_cases_are_recorded_in_place() {
    let cases = mixed(9);
    let got = run_batch_engine(9, 1, None, Engine::Ensemble(Width::Four), |i| match i {
        2 => Err(ModelError::InvalidState("not this one".into())),
        5 => panic!("case 5 panics"),
        _ => Ok(cases[i].clone()),
    })
    .unwrap();
    let reference = run(&cases, 1, Engine::Ensemble(Width::Four));
    assert_eq!(got[2].failure.as_ref().unwrap().kind(), "invalid_state");
    assert_eq!(got[5].failure.as_ref().unwrap().kind(), "panic");
    for i in [0, 1, 3, 4, 6, 7, 8] {
        assert_eq!(
            format!("{:?}", got[i]),
            format!("{:?}", reference[i]),
            "case {i}"
        );
    }
}

#[test]
fn the_ensemble_keeps_the_decimated_series() {
    use drillcore::batch::{SeriesSpec, Signal};
    let cases: Vec<Case> = mixed(12);
    let spec = SeriesSpec {
        every: 25,
        signals: vec![Signal::BitSpeed, Signal::Wob],
    };
    let case = |i: usize| Ok(cases[i].clone());
    let lanes = run_batch_engine(12, 2, Some(&spec), Engine::Ensemble(Width::Four), case).unwrap();
    let scalar = run_batch_engine(12, 1, Some(&spec), Engine::Scalar, case).unwrap();
    for (i, (a, b)) in lanes.iter().zip(&scalar).enumerate() {
        // Up to the last sample reached (a failing case stops early, in both the same way).
        assert_eq!(a.series[0].len(), b.series[0].len(), "case {i}");
        assert_eq!(a.series[1].len(), b.series[1].len(), "case {i}");
        if b.ok() && i % 3 == 1 {
            // The continuous LQR cases: round-off apart.
            for (x, y) in a.series[0].iter().zip(&b.series[0]) {
                assert!(
                    (x - y).abs() <= 1e-6 * y.abs().max(1.0),
                    "case {i}: {x} vs {y}"
                );
            }
        }
    }
    // Keeping series does not change the summaries.
    let plain = run(&cases, 1, Engine::Ensemble(Width::Eight));
    for (a, b) in lanes.iter().zip(&plain) {
        assert_eq!(format!("{:?}", a.run), format!("{:?}", b.run));
    }
}
