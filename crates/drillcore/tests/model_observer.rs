//! The observer-based controller in the loop (`drillcore::model::observer`), with the observer
//! designed here from the reduced model (Eqs. 18–20 plus the load torque): a steady-state
//! Kalman gain from the filter Riccati equation, integrated to its steady state with the
//! crate's own integrator (the Python design, `drillstring.observer.design_observer`, solves
//! the algebraic equation with scipy; the weights are the same).

mod common;

use common::allocations;
use drillcore::integrate::{self, Options, System};
use drillcore::model::observer::{
    reduced_state, zidx, ObservedState, ObserverVector, N_MEAS, N_OBS,
};
use drillcore::model::{
    simulate, simulate_observed, Model, ModelEvent, ModelOptions, ObservedDrillstring,
    ObserverController, ObserverStart, Params, Simulation, WallModel, TABLE1_GAINS,
};
use nalgebra::{SMatrix, SVector};

type M6 = SMatrix<f64, N_OBS, N_OBS>;
type M46 = SMatrix<f64, N_MEAS, N_OBS>;

/// (A, B, C, w) of the observer model: Eqs. 18–20 in the deviations ẑ plus the load torque τ
/// entering the bit equation as −τ/J (random walk).
fn observer_model(p: &Params) -> (M6, ObserverVector, M46, ObserverVector) {
    let d = p.derived();
    let (jd, j, kt) = (d.j_drive, d.j, d.k_t);
    let mut a = M6::zeros();
    a[(0, 2)] = -1.0;
    a[(0, 3)] = 1.0;
    a[(1, 2)] = 1.0;
    a[(2, 0)] = kt / jd;
    a[(2, 2)] = -p.c_rt / jd;
    a[(2, 4)] = d.n_k_m / jd;
    a[(3, 0)] = -kt / j;
    a[(3, 3)] = -d.c_v / j;
    a[(3, 5)] = -1.0 / j;
    a[(4, 2)] = -d.n_k_m / p.l_m;
    a[(4, 4)] = -p.r_m / p.l_m;
    let mut b = ObserverVector::zeros();
    b[4] = 1.0 / p.l_m;
    let mut c = M46::zeros();
    c[(0, 1)] = 1.0; // table angle
    c[(1, 2)] = 1.0; // table speed
    c[(2, 4)] = 1.0; // current
    c[(3, 0)] = -kt; // top torque k_T (φ_rt − φ)
    let mut w = ObserverVector::zeros();
    w[2] = -p.c_rt * p.omega_d / jd;
    (a, b, c, w)
}

/// The filter Riccati equation Ṗ = A P + P Aᵀ − P Cᵀ V⁻¹ C P + W, P(0) = W, as a system of 36.
struct Riccati {
    a: M6,
    c: M46,
    w: M6,
    v_inv: SMatrix<f64, N_MEAS, N_MEAS>,
}

impl System<36> for Riccati {
    fn rhs(&self, _t: f64, y: &SVector<f64, 36>, dy: &mut SVector<f64, 36>) {
        let p = M6::from_column_slice(y.as_slice());
        let pc = p * self.c.transpose();
        let dp = self.a * p + p * self.a.transpose() - pc * self.v_inv * pc.transpose() + self.w;
        dy.copy_from_slice(dp.as_slice());
    }
}

/// Steady-state Kalman gain with the default noise intensities of
/// `drillstring.observer` (process: 1 on the bit acceleration, 1e6 on the load torque, 1e-6
/// elsewhere; measurement: 1e-6, 1e-4, 1e-2, 1e2).
fn kalman_observer(p: &Params, start: ObserverStart) -> ObserverController {
    let (a, b, c, w) = observer_model(p);
    let wm = M6::from_diagonal(&ObserverVector::new(1e-6, 1e-6, 1e-6, 1.0, 1e-6, 1e6));
    let v_inv =
        SMatrix::<f64, N_MEAS, N_MEAS>::from_diagonal(&SVector::from([1e6, 1e4, 1e2, 1e-2]));
    let mut ric = Riccati { a, c, w: wm, v_inv };
    let y0 = SVector::<f64, 36>::from_column_slice(wm.as_slice());
    let out = integrate::solve(
        &mut ric,
        0.0,
        y0,
        200.0,
        &[],
        &Options::new(1e-10, 1e-12),
        &mut |_, _, _| {},
    )
    .unwrap();
    let pm = M6::from_column_slice(out.y.as_slice());
    let l = pm * c.transpose() * v_inv;
    ObserverController {
        a,
        b,
        c,
        l,
        w,
        k: TABLE1_GAINS,
        start,
        design_period: 0.0,
    }
}

fn opts(t_end: f64) -> ModelOptions {
    ModelOptions {
        t_end,
        ..Default::default()
    }
}

fn after(sim: &Simulation, t0: f64) -> impl Iterator<Item = usize> + '_ {
    (0..sim.t.len()).filter(move |&i| sim.t[i] >= t0)
}

fn lift_offs_after(sim: &Simulation, t0: f64) -> usize {
    sim.events
        .iter()
        .filter(|e| matches!(e, ModelEvent::LiftOff { t } if *t >= t0))
        .count()
}

#[test]
fn the_riccati_gain_makes_the_error_dynamics_stable() {
    let p = Params::table1();
    let obs = kalman_observer(&p, ObserverStart::OffBottom);
    let f = obs.a - obs.l * obs.c;
    let eig = f.complex_eigenvalues();
    let slowest = eig.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
    assert!(slowest < -0.5, "observer poles {eig:?}");
    // Same gain as the scipy design (value printed by drillstring.observer.design_observer):
    // L[5, 3] = 88.609 (load torque from the top-torque innovation).
    assert!((obs.l[(5, 3)] - 88.609).abs() < 0.01, "L = {}", obs.l);
}

/// Off bottom with e_0 = 0 the torsion and drive are exactly the reduced model, so the
/// estimation error obeys ė = (A − L C) e exactly: check against that linear ODE.
#[test]
fn off_bottom_the_error_follows_the_linear_error_dynamics() {
    let p = Params {
        e_0: 0.0,
        ..Params::table1()
    };
    let o = ModelOptions {
        bit_contact: false,
        wall_model: WallModel::None,
        t_end: 5.0,
        rtol: 1e-10,
        atol: 1e-12,
        ..Default::default()
    };
    let obs = kalman_observer(&p, ObserverStart::Zero);
    let model = Model::new(p, o).unwrap();
    let sys = ObservedDrillstring::new(model, obs);
    let y0: ObservedState = sys.initial_state();
    let z_true0 = reduced_state(&model, 0.0, &ObservedDrillstring::model_state(&y0));
    assert!((z_true0[zidx::LOAD_TORQUE] - model.derived.c_v * p.omega_d).abs() < 1e-12);

    let sim = simulate_observed(&p, &o, &obs).unwrap();
    assert!(sim.failure.is_none());

    struct ErrorDynamics(M6);
    impl System<6> for ErrorDynamics {
        fn rhs(&self, _t: f64, e: &ObserverVector, de: &mut ObserverVector) {
            *de = self.0 * e;
        }
    }
    let mut ed = ErrorDynamics(obs.a - obs.l * obs.c);
    let e_end = integrate::solve(
        &mut ed,
        0.0,
        -z_true0,
        5.0,
        &[],
        &Options::new(1e-11, 1e-14),
        &mut |_, _, _| {},
    )
    .unwrap()
    .y;
    let last = sim.t.len() - 1;
    let bit_error = sim.signals().bit_speed_estimate[last] - sim.signals().bit_speed[last];
    let initial = (ObserverVector::zeros() - z_true0)[zidx::BIT_SPEED].abs();
    assert!(
        (bit_error - e_end[zidx::BIT_SPEED]).abs() < 1e-6 * initial.max(1.0),
        "bit-speed error {bit_error} vs linear {}",
        e_end[zidx::BIT_SPEED]
    );
}

/// Metrics of a closed-loop run after the transient.
struct Metrics {
    min_bit_speed_after_5s: f64,
    lift_offs_after_5s: usize,
    max_deviation_last_10s: f64,
    mean_last_10s: f64,
}

fn metrics(sim: &Simulation, w: f64) -> Metrics {
    let t_end = *sim.t.last().unwrap();
    let v = &sim.signals().bit_speed;
    let last: Vec<usize> = after(sim, t_end - 10.0).collect();
    Metrics {
        min_bit_speed_after_5s: after(sim, 5.0).map(|i| v[i]).fold(f64::INFINITY, f64::min),
        lift_offs_after_5s: lift_offs_after(sim, 5.0),
        max_deviation_last_10s: last.iter().map(|&i| (v[i] - w).abs()).fold(0.0, f64::max),
        mean_last_10s: last.iter().map(|&i| v[i]).sum::<f64>() / last.len() as f64,
    }
}

#[test]
fn table1_observer_loop_suppresses_stick_slip_and_tracks_the_bit_speed() {
    let p = Params::table1();
    let w = p.omega_d;
    let t_end = 60.0;
    let o = opts(t_end);
    let open = simulate(&p, &o).unwrap();
    let full = simulate(
        &p,
        &ModelOptions {
            controller: drillcore::model::Controller::table1_state_feedback(),
            ..o
        },
    )
    .unwrap();
    let obs = kalman_observer(&p, ObserverStart::OffBottom);
    let sim = simulate_observed(&p, &o, &obs).unwrap();
    assert!(sim.failure.is_none(), "{:?}", sim.failure);
    let g = &sim.signals();
    let rms_error = |t0: f64, t1: f64| {
        let idx: Vec<usize> = after(&sim, t0).filter(|&i| sim.t[i] <= t1).collect();
        let s: f64 = idx
            .iter()
            .map(|&i| (g.bit_speed_estimate[i] - g.bit_speed[i]).powi(2))
            .sum();
        (s / idx.len() as f64).sqrt()
    };
    for (name, s) in [
        ("open loop", &open),
        ("full-state LQR", &full),
        ("observer LQR", &sim),
    ] {
        let m = metrics(s, w);
        println!(
            "{name}: min bit speed after 5 s {:.3}, lift-offs {} (after 5 s {}), impacts {}, \
             last 10 s: mean {:.4}, max |dev| {:.4} rad/s",
            m.min_bit_speed_after_5s,
            s.summary.n_lift_offs,
            m.lift_offs_after_5s,
            s.summary.n_impacts,
            m.mean_last_10s,
            m.max_deviation_last_10s,
        );
    }
    let peak_error = after(&sim, 5.0)
        .map(|i| (g.bit_speed_estimate[i] - g.bit_speed[i]).abs())
        .fold(0.0, f64::max);
    println!(
        "estimate error: RMS 0-5 s {:.3}, 5-20 s {:.3}, 20-{t_end} s {:.4}, last 10 s {:.4} rad/s; \
         max after 5 s {:.3}; n_rhs {}",
        rms_error(0.0, 5.0),
        rms_error(5.0, 20.0),
        rms_error(20.0, t_end),
        rms_error(t_end - 10.0, t_end),
        peak_error,
        sim.stats.n_rhs
    );
    let (mo, ms) = (metrics(&open, w), metrics(&sim, w));
    // The open loop sticks and bounces under the same conditions.
    assert!(mo.min_bit_speed_after_5s < 0.5);
    assert!(mo.lift_offs_after_5s > 10);
    // With the observer: no stick-slip, no bounce after the transient, the bit speed settles.
    assert!(ms.min_bit_speed_after_5s > 0.3 * w);
    assert_eq!(ms.lift_offs_after_5s, 0);
    assert!(ms.max_deviation_last_10s < 0.03 * w);
    assert!(rms_error(t_end - 10.0, t_end) < 0.01 * w);
}

#[test]
fn observed_rhs_events_and_jumps_do_not_allocate() {
    let p = Params::table1();
    let model = Model::new(p, ModelOptions::default()).unwrap();
    let mut sys = ObservedDrillstring::new(model, kalman_observer(&p, ObserverStart::OffBottom));
    let y = sys.initial_state();
    let mut dy = y;
    let mut g = vec![0.0; sys.n_events()];
    let mut acc = 0.0;
    let before = allocations();
    for k in 0..10_000 {
        let t = k as f64 * 1e-3;
        sys.rhs(t, &y, &mut dy);
        sys.events(t, &y, &mut g);
        acc += dy[5] + dy[11 + zidx::BIT_SPEED] + g[0];
    }
    assert_eq!(allocations(), before, "rhs/events allocated");
    // The bit event's jump only classifies (and logs, into a reserved log).
    sys.inner.log.reserve(10);
    let mut yj = y;
    let before_jump = allocations();
    sys.jump(0, 0.0, &mut yj);
    let after = allocations();
    assert_eq!(before_jump, after, "jump allocated");
    assert_eq!(yj, y);
    assert!(acc.is_finite());
}
