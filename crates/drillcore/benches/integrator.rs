//! Criterion benchmarks of the integrator alone: one step and a whole run on the Arenstorf
//! orbit (Hairer's classic non-stiff test).

use criterion::{criterion_group, criterion_main, Criterion};
use drillcore::integrate::dopri5::Dopri5;
use drillcore::integrate::{solve, Options, System};
use nalgebra::Vector4;
use std::hint::black_box;

struct Arenstorf;
const MU: f64 = 0.012277471;
impl System<4> for Arenstorf {
    fn rhs(&self, _t: f64, y: &Vector4<f64>, dy: &mut Vector4<f64>) {
        let mu1 = 1.0 - MU;
        let d1 = ((y[0] + MU).powi(2) + y[1].powi(2)).powf(1.5);
        let d2 = ((y[0] - mu1).powi(2) + y[1].powi(2)).powf(1.5);
        dy[0] = y[2];
        dy[1] = y[3];
        dy[2] = y[0] + 2.0 * y[3] - mu1 * (y[0] + MU) / d1 - MU * (y[0] - mu1) / d2;
        dy[3] = y[1] - 2.0 * y[2] - mu1 * y[1] / d1 - MU * y[1] / d2;
    }
}
const Y0: [f64; 4] = [0.994, 0.0, 0.0, -2.001_585_106_379_082_5];
const T_END: f64 = 17.065_216_560_157_96;

fn bench(c: &mut Criterion) {
    let opts = Options::new(1e-7, 1e-7);
    c.bench_function("arenstorf/solve rtol=1e-7", |b| {
        b.iter(|| {
            solve(
                &mut Arenstorf,
                0.0,
                black_box(Vector4::from(Y0)),
                T_END,
                &[],
                &opts,
                &mut |_, _, _| {},
            )
            .unwrap()
        })
    });
    c.bench_function("arenstorf/one step", |b| {
        let mut s = Dopri5::new(&Arenstorf, 0.0, Vector4::from(Y0), f64::INFINITY, &opts).unwrap();
        b.iter(|| {
            let h = s.h;
            s.step(&Arenstorf, f64::INFINITY, &opts).unwrap();
            if s.t > T_END {
                s = Dopri5::new(&Arenstorf, 0.0, Vector4::from(Y0), f64::INFINITY, &opts).unwrap();
            }
            black_box(h)
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
