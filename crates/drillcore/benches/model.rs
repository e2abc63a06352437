//! Criterion benchmarks of the drillstring model: one right-hand-side evaluation, one
//! integration step, the 30 s Table 1 runs open and closed loop, an impact-heavy run
//! (ω_d = 6.5 rad/s, e_0 = 0.03 m, docs/model.md), a summary-only run and a small batch at
//! 1 and 2 threads.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use drillcore::batch::{run_batch, Case};
use drillcore::integrate::dopri5::Dopri5;
use drillcore::integrate::{Options, System};
use drillcore::model::Drillstring;
use drillcore::model::{
    simulate, simulate_summary, Controller, Formation, Model, ModelOptions, Params,
};
use nalgebra::SVector;

fn impact_case() -> Params {
    Params {
        omega_d: 6.5,
        e_0: 0.03,
        ..Params::table1()
    }
}

fn bench(c: &mut Criterion) {
    let p = Params::table1();
    let open = ModelOptions::default();
    let closed = ModelOptions {
        controller: Controller::table1_state_feedback(),
        ..ModelOptions::default()
    };

    let model = Model::new(p, open).unwrap();
    let sys = Drillstring::new(model);
    let y0 = model.initial_state();
    c.bench_function("model/rhs", |b| {
        let mut dy = SVector::<f64, 11>::zeros();
        b.iter(|| {
            sys.rhs(black_box(0.1), black_box(&y0), &mut dy);
            black_box(dy[5])
        })
    });

    let iopts = Options::<11>::new(open.rtol, open.atol);
    c.bench_function("model/one step", |b| {
        let mut s = Dopri5::new(&sys, 0.0, y0, f64::INFINITY, &iopts).unwrap();
        b.iter(|| {
            s.step(&sys, f64::INFINITY, &iopts).unwrap();
            if s.t > 1.0 {
                s = Dopri5::new(&sys, 0.0, y0, f64::INFINITY, &iopts).unwrap();
            }
            black_box(s.t)
        })
    });

    let mut g = c.benchmark_group("model/run 30 s");
    g.sample_size(20);
    g.bench_function("open loop", |b| {
        b.iter(|| simulate(black_box(&p), &open).unwrap())
    });
    g.bench_function("closed loop", |b| {
        b.iter(|| simulate(black_box(&p), &closed).unwrap())
    });
    let pi = impact_case();
    g.bench_function("impact-heavy (omega_d 6.5, e_0 0.03)", |b| {
        b.iter(|| simulate(black_box(&pi), &open).unwrap())
    });
    g.bench_function("open loop, summary only", |b| {
        b.iter(|| simulate_summary(black_box(&p), &open, &Formation::Homogeneous).unwrap())
    });
    g.finish();

    let cases: Vec<Case> = (0..8)
        .map(|i| {
            Case::new(
                Params {
                    omega_d: 9.0 + 0.5 * i as f64,
                    ..p
                },
                open,
            )
        })
        .collect();
    let mut g = c.benchmark_group("batch/8 cases of 30 s");
    g.sample_size(10);
    for threads in [1, 2] {
        g.bench_function(format!("{threads} threads"), |b| {
            b.iter(|| run_batch(black_box(&cases), threads).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
