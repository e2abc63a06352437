//! The readings of the friction arm of Eq. 11 and of the drag of (A.6) at Table 1: the default
//! (arm r_h, c_h with d_o) has no open-loop wall impact in 30 s; the Fig. 6 reading (flat-bit
//! arm 2 r_h/3, c_h with d_o/2) hits the wall repeatedly, as the paper's Fig. 6. Both keep the
//! critical frequencies of Section 4, the bit bounce in the first slip as the bit speed nears
//! the in-contact axial frequency (past it only in the default), and the closed-loop settling
//! to ω_d.

use drillcore::model::{
    simulate, Controller, DragLength, Model, ModelError, ModelEvent, ModelOptions, Params,
    Simulation, TobModel,
};

const DEFAULT: (TobModel, DragLength) = (TobModel::RadiusScaled, DragLength::Diameter);
const FIG6: (TobModel, DragLength) = (TobModel::FlatBit, DragLength::Radius);

fn options(
    (tob_model, drag_length): (TobModel, DragLength),
    controller: Controller,
) -> ModelOptions {
    ModelOptions {
        tob_model,
        drag_length,
        controller,
        output_dt: 1e-3,
        ..Default::default()
    }
}

fn run(reading: (TobModel, DragLength), controller: Controller) -> Simulation {
    let sim = simulate(&Params::table1(), &options(reading, controller)).unwrap();
    assert!(sim.failure.is_none(), "{:?}", sim.failure);
    assert_eq!(*sim.t.last().unwrap(), 30.0);
    sim
}

fn impact_times(sim: &Simulation) -> Vec<f64> {
    sim.events
        .iter()
        .filter_map(|e| match e {
            ModelEvent::Impact { t, .. } => Some(*t),
            _ => None,
        })
        .collect()
}

fn first_lift_off(sim: &Simulation) -> f64 {
    sim.events
        .iter()
        .find_map(|e| match e {
            ModelEvent::LiftOff { t } => Some(*t),
            _ => None,
        })
        .expect("the open loop bounces")
}

#[test]
fn default_reading_has_no_open_loop_wall_impact_in_30_s() {
    let sim = run(DEFAULT, Controller::OpenLoop);
    let c = Params::table1().derived().clearance;
    eprintln!("default: peak r = {} m", sim.summary.peak_lateral);
    assert!(impact_times(&sim).is_empty());
    assert_eq!(sim.summary.n_impacts, 0);
    assert!(
        sim.summary.peak_lateral < 0.7 * c,
        "{}",
        sim.summary.peak_lateral
    );
}

#[test]
fn fig6_reading_hits_the_wall_repeatedly_in_open_loop_after_the_bounce() {
    let sim = run(FIG6, Controller::OpenLoop);
    let c = Params::table1().derived().clearance;
    let impacts = impact_times(&sim);
    eprintln!(
        "Fig. 6 reading: {} impacts, first at {:?} s, first lift-off {} s",
        impacts.len(),
        impacts.first(),
        first_lift_off(&sim)
    );
    assert!(impacts.len() >= 5, "{impacts:?}");
    assert!(sim.summary.peak_lateral >= c * (1.0 - 1e-6));
    // The paper's sequence: stick–slip, then bit bounce, then the lateral growth to the wall.
    assert!(impacts[0] > first_lift_off(&sim), "{impacts:?}");
}

#[test]
fn flat_bit_alone_whirls_wider_than_the_default_without_impact() {
    let sim = run(
        (TobModel::FlatBit, DragLength::Diameter),
        Controller::OpenLoop,
    );
    let default = run(DEFAULT, Controller::OpenLoop);
    let c = Params::table1().derived().clearance;
    eprintln!(
        "flat-bit arm, drag with d_o: peak r = {} m",
        sim.summary.peak_lateral
    );
    assert!(sim.summary.peak_lateral > 1.5 * default.summary.peak_lateral);
    assert!(sim.summary.peak_lateral < c);
}

#[test]
fn both_readings_keep_the_critical_frequencies_of_section_4() {
    let p = Params::table1();
    for reading in [DEFAULT, FIG6] {
        let model = Model::new(p, options(reading, Controller::OpenLoop)).unwrap();
        let f = model.derived.critical_frequencies(&p);
        for (got, paper) in [
            (f.axial, 3.97),
            (f.torsional, 1.3),
            (f.whirl, 6.65),
            (f.axial_in_contact, 26.3),
        ] {
            assert!(
                (got / paper - 1.0).abs() < 0.015,
                "{reading:?}: {got} vs {paper}"
            );
        }
    }
}

#[test]
fn drag_reading_halves_c_h_only() {
    let p = Params::table1();
    let diameter = Model::new(p, options(DEFAULT, Controller::OpenLoop)).unwrap();
    let radius = Model::new(p, options(FIG6, Controller::OpenLoop)).unwrap();
    assert_eq!(diameter.derived.c_h.to_bits(), p.derived().c_h.to_bits());
    assert_eq!(radius.derived.c_h, 0.5 * diameter.derived.c_h);
    let (mut a, mut b) = (diameter.derived, radius.derived);
    (a.c_h, b.c_h) = (0.0, 0.0);
    assert_eq!(a, b);
}

/// The first lift-off time and the largest bit speed on the outputs up to it.
fn bounce_onset(sim: &Simulation) -> (f64, f64) {
    let first = first_lift_off(sim);
    let i = sim.t.iter().position(|&t| t >= first).unwrap();
    let peak = sim.signals().bit_speed[..=i]
        .iter()
        .fold(f64::NEG_INFINITY, |a, &b| a.max(b));
    (first, peak)
}

#[test]
fn default_bit_bounce_starts_after_the_bit_passes_the_in_contact_axial_frequency() {
    // Section 4: "Once the bit speed reaches a certain value (26.3 rad/s), very large axial
    // vibrations are initiated ... this resonance causes the bit to lose contact".
    let p = Params::table1();
    let axial_in_contact = p.critical_frequencies().axial_in_contact;
    let (first, peak) = bounce_onset(&run(DEFAULT, Controller::OpenLoop));
    eprintln!("default: first lift-off {first} s, bit speed before it up to {peak}");
    assert!(first < 5.0, "{first}");
    assert!(peak > axial_in_contact, "{peak}");
}

#[test]
fn fig6_bit_bounce_starts_in_the_first_slip_just_below_the_in_contact_axial_frequency() {
    // With the flat-bit arm the bit lifts off slightly before it reaches 26.3 rad/s (25.6,
    // docs/model.md): in the first slip, within 5 % of the resonance, not past it.
    let p = Params::table1();
    let axial_in_contact = p.critical_frequencies().axial_in_contact;
    let (first, peak) = bounce_onset(&run(FIG6, Controller::OpenLoop));
    eprintln!("Fig. 6 reading: first lift-off {first} s, bit speed before it up to {peak}");
    assert!(first < 5.0, "{first}");
    assert!(
        peak > 0.95 * axial_in_contact && peak < axial_in_contact,
        "{peak}"
    );
}

#[test]
fn closed_loop_settles_to_omega_d_under_both_readings() {
    let p = Params::table1();
    for reading in [DEFAULT, FIG6] {
        let sim = run(reading, Controller::table1_state_feedback());
        let speed = sim.signals().bit_speed;
        let late: Vec<f64> = sim
            .t
            .iter()
            .zip(&speed)
            .filter(|(t, _)| **t >= 25.0)
            .map(|(_, w)| *w)
            .collect();
        let mean = late.iter().sum::<f64>() / late.len() as f64;
        eprintln!("{reading:?}: closed-loop mean bit speed over 25–30 s {mean}");
        assert!((mean / p.omega_d - 1.0).abs() < 0.01, "{reading:?}: {mean}");
        assert_eq!(sim.summary.n_lift_offs, 0, "{reading:?}");
    }
}

#[test]
fn a_given_arm_equal_to_the_named_ones_gives_the_same_run() {
    let p = Params::table1();
    let r_h = p.derived().r_h;
    for (arm, named) in [
        (r_h, TobModel::RadiusScaled),
        (2.0 * r_h / 3.0, TobModel::FlatBit),
    ] {
        let mut o = options((named, DragLength::Radius), Controller::OpenLoop);
        o.output_dt = 1e-2;
        let want = simulate(&p, &o).unwrap();
        o.tob_model = TobModel::Arm(arm);
        let got = simulate(&p, &o).unwrap();
        assert_eq!(got.summary, want.summary, "{named:?}");
    }
}

#[test]
fn the_friction_arm_must_be_positive_and_finite() {
    let p = Params::table1();
    for a in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        let o = options(
            (TobModel::Arm(a), DragLength::Diameter),
            Controller::OpenLoop,
        );
        match simulate(&p, &o) {
            Err(ModelError::InvalidOption { field, .. }) => assert_eq!(field, "friction_arm"),
            other => panic!("{a}: {:?}", other.map(|s| s.summary)),
        }
    }
}
