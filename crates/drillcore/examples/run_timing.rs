//! Wall time of whole runs of the 30 s Table 1 case, for profiling the integrator and the
//! output path without Python: `simulate` (stored outputs) and `simulate_summary` (summary
//! only), open and closed loop, median and minimum over repeated runs.
//!
//! `cargo run --release -p drillcore --example run_timing -- [runs] [output_dt] [which]`
//! (`which`: `all` (default), `open`, `closed`, `open-summary`, `closed-summary`; use one
//! case under `perf record`.)

use std::time::Instant;

use drillcore::model::formation::Formation;
use drillcore::model::{simulate, simulate_summary, Controller, ModelOptions, Params};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let runs: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(100);
    let dt: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1e-3);
    let which = args.get(3).map_or("all", String::as_str);
    let p = Params::table1();
    for (name, controller) in [
        ("open", Controller::OpenLoop),
        ("closed", Controller::table1_state_feedback()),
    ] {
        let o = ModelOptions {
            t_end: 30.0,
            output_dt: dt,
            controller,
            ..Default::default()
        };
        for summary in [false, true] {
            let case = if summary {
                format!("{name}-summary")
            } else {
                name.to_string()
            };
            if which != "all" && which != case {
                continue;
            }
            let mut ms = Vec::with_capacity(runs);
            let mut n_rhs = 0;
            for _ in 0..runs {
                let start = Instant::now();
                n_rhs = if summary {
                    let s = simulate_summary(&p, &o, &Formation::Homogeneous).unwrap();
                    std::hint::black_box(&s);
                    s.stats.n_rhs
                } else {
                    let s = simulate(&p, &o).unwrap();
                    std::hint::black_box(&s);
                    s.stats.n_rhs
                };
                ms.push(start.elapsed().as_secs_f64() * 1e3);
            }
            ms.sort_by(f64::total_cmp);
            println!(
                "{case:15} dt {dt:6}: median {:.3} ms, min {:.3} ms ({runs} runs, {n_rhs} RHS)",
                ms[runs / 2],
                ms[0]
            );
        }
    }
}
