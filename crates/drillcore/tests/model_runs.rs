//! Section 4 of the paper at Table 1: open loop (stick–slip and bit bounce) and closed loop
//! with the Table 1 gains (both suppressed).

use drillcore::model::{simulate, Controller, ModelEvent, ModelOptions, Params, Simulation};

fn run(controller: Controller, t_end: f64) -> (Params, Simulation) {
    let p = Params::table1();
    let o = ModelOptions {
        controller,
        t_end,
        ..Default::default()
    };
    let sim = simulate(&p, &o).unwrap();
    assert!(sim.failure.is_none(), "{:?}", sim.failure);
    assert_eq!(*sim.t.last().unwrap(), t_end);
    (p, sim)
}

fn sample_at(sim: &Simulation, t: f64) -> usize {
    sim.t.iter().position(|&ti| ti >= t).unwrap()
}

#[test]
fn open_loop_table1_shows_stick_slip_and_bit_bounce() {
    let (p, sim) = run(Controller::OpenLoop, 30.0);
    let s = &sim.summary;
    let w = p.omega_d;
    let axial_contact = p.derived().critical_frequencies(&p).axial_in_contact;
    let lift_offs: Vec<f64> = sim
        .events
        .iter()
        .filter_map(|e| match e {
            ModelEvent::LiftOff { t } => Some(*t),
            _ => None,
        })
        .collect();
    let first = lift_offs[0];
    // Bit speed reached before the first bounce.
    let i = sample_at(&sim, first);
    let peak_before = sim.signals().bit_speed[..=i]
        .iter()
        .copied()
        .fold(0.0, f64::max);
    eprintln!(
        "open loop: {s:?}\n first lift-off at t = {first:.3} s, peak bit speed before it {peak_before:.2} rad/s, {} lift-offs, stats {:?}",
        lift_offs.len(),
        sim.stats
    );
    // The table speed stays within a few percent of ω_d …
    assert!(
        s.max_table_speed_deviation < 0.03 * w,
        "table {}",
        s.max_table_speed_deviation
    );
    // … while the bit sticks and slips.
    assert!(
        s.min_bit_speed < 0.05 * w,
        "min bit speed {}",
        s.min_bit_speed
    );
    assert!(
        s.peak_bit_speed > 2.0 * w,
        "peak bit speed {}",
        s.peak_bit_speed
    );
    assert!(
        s.stick_fraction > 0.01,
        "stick fraction {}",
        s.stick_fraction
    );
    // Bit bounce: intervals of zero WOB, starting only once the bit speed passes the
    // in-contact axial frequency (26.3 rad/s).
    assert!(lift_offs.len() >= 5, "bit bounce");
    assert!(
        s.off_bottom_fraction > 0.02,
        "time off bottom {}",
        s.off_bottom_fraction
    );
    assert!(
        peak_before > 0.9 * axial_contact,
        "bounce before resonance: {peak_before}"
    );
    let before_first_slip = sample_at(&sim, 3.0);
    assert!(
        sim.signals().wob[..before_first_slip]
            .iter()
            .all(|&f| f > 0.0),
        "on bottom while sticking"
    );
}

#[test]
fn closed_loop_table1_suppresses_stick_slip_and_bit_bounce() {
    let (p, sim) = run(Controller::table1_state_feedback(), 80.0);
    let s = &sim.summary;
    let w = p.omega_d;
    let lift_offs = s.n_lift_offs;
    let after = sample_at(&sim, 5.0);
    let min_after = sim.signals().bit_speed[after..]
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let last = sample_at(&sim, 60.0);
    let dev_last = sim.signals().bit_speed[last..]
        .iter()
        .map(|v| (v - w).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "closed loop: {s:?}\n min bit speed after 5 s {min_after:.3}, max |bit speed - w_d| over 60-80 s {dev_last:.4}, stats {:?}",
        sim.stats
    );
    assert_eq!(lift_offs, 0, "no bit bounce");
    assert!(
        sim.signals().wob.iter().all(|&f| f > 0.0),
        "always on bottom"
    );
    assert!(
        min_after > 0.3 * w,
        "no stick-slip after the transient: {min_after}"
    );
    assert!(dev_last < 0.03 * w, "bit speed settles to w_d: {dev_last}");
    assert!((s.mean_bit_speed_last_half - w).abs() < 0.01 * w);
    assert!(
        (s.mean_wob_last_half - p.f_0).abs() < 0.01 * p.f_0,
        "mean WOB {}",
        s.mean_wob_last_half
    );
}

#[test]
fn outputs_are_on_the_requested_grid_and_consistent() {
    let p = Params::table1();
    let o = ModelOptions {
        t_end: 2.0,
        output_dt: 0.1,
        ..Default::default()
    };
    let sim = simulate(&p, &o).unwrap();
    assert_eq!(sim.t.len(), 21);
    for (k, t) in sim.t.iter().enumerate() {
        assert!((t - 0.1 * k as f64).abs() < 1e-12);
    }
    let d = p.derived();
    let g = sim.signals();
    for (i, s) in sim.states().iter().enumerate() {
        assert_eq!(g.bit_speed[i], s[5]);
        assert_eq!(g.table_speed[i], s[7]);
        assert_eq!(g.current[i], s[8]);
        assert_eq!(g.lateral_r[i], s[0]);
        assert!((g.top_torque[i] - d.k_t * (s[6] - s[4])).abs() < 1e-9);
        let surf = p.s_0 * (p.n_b * s[4]).sin();
        let wob = if s[9] >= surf {
            p.k_c * (s[9] - surf)
        } else {
            0.0
        };
        assert!((g.wob[i] - wob).abs() < 1e-6);
    }
    // Initial state of docs/model.md: WOB = F_0, steady rotation at ω_d.
    assert!((sim.signals().wob[0] - p.f_0).abs() < 1e-6);
    assert!((sim.states()[0][5] - p.omega_d).abs() < 1e-12);
    assert!((sim.signals().top_torque[0] - d.c_v * p.omega_d).abs() < 1e-9);
}

#[test]
fn integration_failure_keeps_outputs_and_reports_the_time() {
    let p = Params::table1();
    let o = ModelOptions {
        t_end: 10.0,
        max_steps: 300,
        ..Default::default()
    };
    let sim = simulate(&p, &o).unwrap();
    let err = sim.failure.as_ref().expect("step budget exhausted");
    let t_fail = err.time().expect("failure time");
    eprintln!("failure: {err} (t = {t_fail})");
    assert!(t_fail > 0.0 && t_fail < 10.0);
    assert!(err.to_string().contains("step budget"));
    // Outputs up to the failure are kept.
    assert!(!sim.t.is_empty() && *sim.t.last().unwrap() <= t_fail);
    assert_eq!(sim.t.len(), sim.signals().wob.len());
}

#[test]
fn literal_tob_reading_defeats_the_table1_gains() {
    // The evidence (docs/model.md) for the radius-scaled TOB: with Eq. 11 as printed (≈ 35 kN m) the
    // Table 1 controller does not stop stick–slip and bit bounce, contradicting Section 4.
    let p = Params::table1();
    let o = ModelOptions {
        controller: Controller::table1_state_feedback(),
        tob_model: drillcore::model::TobModel::Literal,
        t_end: 30.0,
        ..Default::default()
    };
    let sim = simulate(&p, &o).unwrap();
    assert!(sim.failure.is_none(), "{:?}", sim.failure);
    let late = sample_at(&sim, 15.0);
    let min_late = sim.signals().bit_speed[late..]
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    eprintln!(
        "literal TOB, closed loop: {:?}, min bit speed after 15 s {min_late}",
        sim.summary
    );
    assert!(sim.summary.n_lift_offs > 0);
    assert!(min_late < 0.1 * p.omega_d);
}
