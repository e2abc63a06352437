//! Batch throughput (cases/s) of the 30 s Table 1 case at 1 and 2 threads:
//! `cargo run --release --example batch_throughput [n_cases] [open|closed] [output_dt]`.
//! Best of 3. The summary is sampled every `output_dt` (default 0.01 s; the Python `Config`
//! default is 0.001 s).

use std::time::Instant;

use drillcore::batch::{run_batch, Case};
use drillcore::model::{Controller, ModelOptions, Params};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map_or(64, |a| a.parse().unwrap());
    let closed = args.get(2).is_some_and(|a| a == "closed");
    let dt: f64 = args.get(3).map_or(0.01, |a| a.parse().unwrap());
    let p = Params::table1();
    let o = ModelOptions {
        controller: if closed {
            Controller::table1_state_feedback()
        } else {
            Controller::OpenLoop
        },
        output_dt: dt,
        ..ModelOptions::default()
    };
    let cases = vec![Case::new(p, o); n];
    for threads in [1, 2] {
        let best = (0..3)
            .map(|_| {
                let t0 = Instant::now();
                let r = run_batch(&cases, threads).unwrap();
                assert!(r.iter().all(|c| c.ok()));
                t0.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min);
        println!(
            "{} loop, {n} cases of 30 s, dt {dt}, {threads} thread(s): {:.0} cases/s ({:.2} ms/case)",
            if closed { "closed" } else { "open" },
            n as f64 / best,
            1e3 * best / n as f64
        );
    }
}
