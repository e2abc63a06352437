//! Rough timing of one right-hand-side evaluation (free flight, bit on bottom).
//!
//! `cargo run --release -p drillcore --example model_rhs_timing`

use drillcore::integrate::System;
use drillcore::model::Drillstring;
use drillcore::model::{Model, ModelOptions, Params};

fn main() {
    let model = Model::new(Params::table1(), ModelOptions::default()).unwrap();
    let sys = Drillstring::new(model);
    let mut y = model.initial_state();
    let mut dy = y;
    let n = 10_000_000;
    let start = std::time::Instant::now();
    let mut acc = 0.0;
    for k in 0..n {
        y[5] = 11.6 + 1e-9 * (k % 100) as f64;
        sys.rhs(0.0, std::hint::black_box(&y), &mut dy);
        acc += dy[5];
    }
    let ns = start.elapsed().as_nanos() as f64 / n as f64;
    println!("{ns:.1} ns per rhs (checksum {acc:e})");
}
