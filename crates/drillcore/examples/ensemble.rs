//! A Monte Carlo batch on both engines: 200 cases of the 30 s Table 1 closed loop (Eq. 21)
//! with k_c, s_0 and μ varied, summary only, on one thread; prints the best of six rounds in
//! cases per second and how far the ensemble's population means are from the scalar engine's.
//!
//! ```sh
//! cargo run --release -p drillcore --example ensemble            # every engine
//! cargo run --release -p drillcore --example ensemble -- lanes8  # one engine (for `perf`)
//! ```

use std::time::Instant;

use drillcore::batch::{run_batch_engine, Case, CaseResult, Engine};
use drillcore::model::{Controller, ModelOptions, Params};

fn cases(n: usize) -> Vec<Case> {
    let p = Params::table1();
    let opts = ModelOptions {
        t_end: 30.0,
        output_dt: 0.01,
        rtol: 1e-5,
        controller: Controller::table1_state_feedback(),
        ..ModelOptions::default()
    };
    (0..n)
        .map(|i| {
            // A low-discrepancy sweep of the formation: k_c 0.3–2.3 × Table 1, s_0 0.5–2 mm,
            // μ 0.15–0.45.
            let u = |k: usize| ((i * 7919 + k * 104_729) % 1000) as f64 / 1000.0;
            let q = Params {
                mu: 0.15 + 0.3 * u(1),
                k_c: p.k_c * (0.3 + 2.0 * u(2)),
                s_0: 0.0005 + 0.0015 * u(3),
                ..p
            };
            Case::new(q, opts)
        })
        .collect()
}

fn mean(results: &[CaseResult]) -> f64 {
    let ok: Vec<f64> = results
        .iter()
        .filter(|r| r.ok())
        .map(|r| r.run.summary.mean_bit_speed_last_half)
        .collect();
    ok.iter().sum::<f64>() / ok.len() as f64
}

fn main() {
    let only = std::env::args().nth(1);
    let cases = cases(200);
    let mut scalar_mean = None;
    for name in ["scalar", "lanes4", "lanes8"] {
        if only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        let engine = Engine::from_name(name).expect("a known engine");
        let mut best = 0.0f64;
        let mut results = Vec::new();
        for _ in 0..6 {
            let t0 = Instant::now();
            results = run_batch_engine(cases.len(), 1, None, engine, |i| Ok(cases[i].clone()))
                .expect("one thread needs no pool");
            best = best.max(cases.len() as f64 / t0.elapsed().as_secs_f64());
        }
        let m = mean(&results);
        let shift = scalar_mean.map_or(0.0, |s: f64| (m - s) / s);
        scalar_mean.get_or_insert(m);
        println!("{name:7} {best:6.0} cases/s  mean bit speed 25-30 s {m:.6} rad/s ({shift:+.1e} vs scalar)");
    }
}
