//! Every recorded signal is what the plant saw: the logged motor voltage V_c is the voltage the
//! right-hand side used at each output time, on every path that sets it — a sampled law of the
//! user's, the built-in laws sampled or continuous, a manual voltage, the batch series on both
//! engines. A property test over random sampled laws and periods, and Eq. 5 as a cross-check:
//! L_m dI/dt = V_c − R_m I − K_m n φ̇_rt with dI/dt from the logged current.

use std::sync::{Arc, Mutex};

use drillcore::batch::{run_batch_engine, Case, Engine, SeriesSpec, Signal};
use drillcore::model::ensemble::Width;
use drillcore::model::{
    simulate, ControlError, Controller, Drive, Formation, Measurement, ModelOptions, Params,
    Recording, SampledLaw, Sensors, Simulator,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A sampled law returning a random voltage at each sample, remembering what it returned.
struct RandomLaw {
    period: f64,
    rng: ChaCha8Rng,
    centre: f64,
    spread: f64,
    applied: Arc<Mutex<Vec<(f64, f64)>>>,
}

impl SampledLaw for RandomLaw {
    fn period(&self) -> f64 {
        self.period
    }

    fn sample(&mut self, m: &Measurement) -> Result<f64, ControlError> {
        let v = self.centre + self.spread * (self.rng.random::<f64>() - 0.5);
        self.applied.lock().unwrap().push((m.t, v));
        Ok(v)
    }
}

/// The voltages that may be logged at `t`: the last applied before it, and at a sample instant
/// also the one applied there (the state is continuous and both act at t: an output on a
/// sample instant is recorded before the new sample is taken, unless round-off puts the grid
/// time an ulp after the sample time).
fn held_at(applied: &[(f64, f64)], t: f64, period: f64) -> Vec<f64> {
    let k = applied.partition_point(|&(ts, _)| ts < t - 1e-9).max(1);
    let on_sample = t > 0.0 && ((t / period).round() * period - t).abs() < 1e-9;
    let mut ok = vec![applied[k - 1].1];
    if on_sample && k < applied.len() {
        ok.push(applied[k].1);
    }
    ok
}

#[test]
fn the_logged_voltage_is_the_held_voltage_of_random_sampled_laws() {
    let p = Params::table1();
    let d = p.derived();
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    let periods = [1e-3, 2e-3, 5e-3, 0.01, 0.013, 0.02, 0.05];
    let grids = [1e-3, 2e-3, 2.5e-3];
    let mut worst_eq5 = 0.0_f64;
    for case in 0..200 {
        let period = periods[rng.random_range(0..periods.len())];
        let dt = grids[rng.random_range(0..grids.len())];
        let opts = ModelOptions {
            t_end: 0.4,
            output_dt: dt,
            ..ModelOptions::default()
        };
        let applied = Arc::new(Mutex::new(Vec::new()));
        let law = RandomLaw {
            period,
            rng: ChaCha8Rng::seed_from_u64(case),
            centre: rng.random_range(300.0..700.0),
            spread: rng.random_range(0.0..400.0),
            applied: Arc::clone(&applied),
        };
        let drive = Drive::Sampled {
            law: Box::new(law),
            sensors: Sensors::default(),
        };
        let mut sim =
            Simulator::new(&p, &opts, &Formation::Homogeneous, drive, Recording::Full).unwrap();
        sim.advance_to(opts.t_end).unwrap();
        let out = sim.finish();
        assert!(out.failure.is_none(), "case {case}: {:?}", out.failure);
        let applied = applied.lock().unwrap().clone();
        let g = out.signals();
        for (i, &t) in out.t.iter().enumerate() {
            let want = held_at(&applied, t, period);
            assert!(
                want.contains(&g.v_c[i]),
                "case {case}: period {period}, dt {dt}, t = {t}: logged V_c {} vs applied {want:?}",
                g.v_c[i]
            );
        }
        // Eq. 5 with dI/dt from central differences of the logged current, away from the
        // sample instants (where dI/dt jumps).
        for i in 1..out.t.len() - 1 {
            let (t0, t1) = (out.t[i - 1], out.t[i + 1]);
            let k0 = (t0 / period + 1e-9).floor();
            let k1 = (t1 / period - 1e-9).floor();
            if k0 != k1 || t1 - t0 > 2.5 * dt {
                continue;
            }
            let di = (g.current[i + 1] - g.current[i - 1]) / (t1 - t0);
            let v = p.l_m * di + p.r_m * g.current[i] + d.n_k_m * g.table_speed[i];
            let rel = (v - g.v_c[i]).abs() / g.v_c[i].abs().max(1.0);
            worst_eq5 = worst_eq5.max(rel);
        }
    }
    // Second-order differences on a 1–2.5 ms grid: well below a volt in hundreds.
    assert!(worst_eq5 < 2e-3, "Eq. 5 residual {worst_eq5}");
}

#[test]
fn continuous_laws_and_a_manual_voltage_log_what_the_right_hand_side_used() {
    let p = Params::table1();
    let d = p.derived();
    let lqr = ModelOptions {
        controller: Controller::table1_state_feedback(),
        t_end: 2.0,
        ..ModelOptions::default()
    };
    let out = simulate(&p, &lqr).unwrap();
    let g = out.signals();
    for (i, y) in out.y.iter().enumerate() {
        let sp = lqr.setpoints.at(&p, out.t[i]);
        assert_eq!(g.v_c[i], lqr.controller.voltage(&d, &sp, y));
    }
    // A manual voltage changed between advances: the log follows it.
    let opts = ModelOptions {
        t_end: 2.0,
        ..ModelOptions::default()
    };
    let mut sim = Simulator::new(
        &p,
        &opts,
        &Formation::Homogeneous,
        Drive::Manual(600.0),
        Recording::Full,
    )
    .unwrap();
    sim.advance_to(1.0).unwrap();
    sim.set_voltage(400.0).unwrap();
    sim.advance_to(2.0).unwrap();
    let out = sim.finish();
    let g = out.signals();
    for (i, &t) in out.t.iter().enumerate() {
        assert_eq!(g.v_c[i], if t <= 1.0 { 600.0 } else { 400.0 }, "t = {t}");
    }
}

#[test]
fn the_batch_series_log_the_applied_voltage_on_both_engines() {
    let p = Params::table1();
    // The built-in LQR sampled at 100 Hz: its held voltage differs from sample to sample.
    let opts = ModelOptions {
        controller: Controller::table1_state_feedback(),
        controller_period: 0.01,
        t_end: 3.0,
        ..ModelOptions::default()
    };
    let full = simulate(&p, &opts).unwrap();
    let logged = full.signals().v_c;
    let distinct = {
        let mut v = logged.clone();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v.len()
    };
    assert!(
        distinct > 250,
        "a sampled LQR holds one voltage per sample: {distinct}"
    );
    let spec = SeriesSpec {
        every: 1,
        signals: vec![Signal::VC, Signal::Current],
    };
    let cases = vec![Case::new(p, opts); 9];
    for engine in [
        Engine::Scalar,
        Engine::Ensemble(Width::Four),
        Engine::Ensemble(Width::Eight),
    ] {
        let rows = run_batch_engine(
            cases.len(),
            1,
            Some(&spec),
            engine,
            |i| Ok(cases[i].clone()),
        )
        .unwrap();
        for r in &rows {
            assert!(r.ok(), "{:?}", r.failure);
            match engine {
                // The scalar engine is the single run.
                Engine::Scalar => assert_eq!(r.series[0], logged),
                // The lanes agree to round-off (vector sin/cos/exp; docs/performance.md).
                Engine::Ensemble(_) => {
                    assert_eq!(r.series[0].len(), logged.len());
                    for (a, b) in r.series[0].iter().zip(&logged) {
                        assert!((a - b).abs() <= 1e-6 * b.abs(), "{engine:?}: {a} vs {b}");
                    }
                }
            }
            let (a, b) = (r.run.summary.peak_v_c, full.summary.peak_v_c);
            assert!((a - b).abs() <= 1e-6 * b, "peak V_c {a} vs {b}");
        }
    }
}
