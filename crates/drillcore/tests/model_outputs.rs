//! The stored outputs: a run keeps the internal states and the wall mode per sample and
//! derives the public states and the signals on request (`Simulation::states`,
//! `Simulation::signals`). What is derived afterwards must be exactly what the run saw while
//! it streamed its summary, including the wall mode (sustained contact) and the layer in
//! force at each sample.

use drillcore::model::{
    bit, simulate, simulate_formation, to_public, Controller, Formation, Layer, ModelOptions,
    Params, Simulation, Summary,
};
use drillcore::model::{Envelope, EventCounts, Model, Sample, SummaryAccumulator};

/// The summary of `sim` recomputed from its derived signals and states.
fn summary_from_signals(p: &Params, sim: &Simulation) -> Summary {
    let g = sim.signals();
    let states = sim.states();
    // These runs have no setpoint schedule: the envelope is that of the parameters.
    let model = Model::new(*p, ModelOptions::default()).unwrap();
    let mut acc = SummaryAccumulator::new(sim.t.len(), Envelope::of(&model));
    for (i, &t) in sim.t.iter().enumerate() {
        acc.push(&Sample {
            t,
            wob: g.wob[i],
            bit_speed: g.bit_speed[i],
            table_speed: g.table_speed[i],
            top_torque: g.top_torque[i],
            lateral_r: g.lateral_r[i],
            axial: states[i][9],
            contact_mode: g.contact_mode[i],
            omega_d: g.omega_d[i],
            v_c: g.v_c[i],
            current: g.current[i],
        });
    }
    let counts = EventCounts {
        impacts: sim.summary.n_impacts,
        lift_offs: sim.summary.n_lift_offs,
        ..Default::default()
    };
    acc.finish(&counts)
}

fn check_derived_outputs(p: &Params, sim: &Simulation) {
    assert!(sim.failure.is_none(), "{:?}", sim.failure);
    let states = sim.states();
    let g = sim.signals();
    assert_eq!(states.len(), sim.t.len());
    assert_eq!(g.wob.len(), sim.t.len());
    for (s, y) in states.iter().zip(&sim.y) {
        assert_eq!(*s, to_public(y));
    }
    assert_eq!(summary_from_signals(p, sim), sim.summary);
}

#[test]
fn open_loop_summary_equals_the_one_of_the_derived_signals() {
    let p = Params::table1();
    let o = ModelOptions {
        t_end: 10.0,
        output_dt: 1e-3,
        ..Default::default()
    };
    let sim = simulate(&p, &o).unwrap();
    assert!(sim.summary.n_lift_offs > 5, "the case bounces");
    assert!(sim.summary.off_bottom_fraction > 0.01);
    check_derived_outputs(&p, &sim);
}

#[test]
fn sustained_wall_contact_is_derived_with_the_mode_of_each_sample() {
    // Near the whirl frequency with a large mass eccentricity: impacts chatter into sliding
    // contact (tests/model_wall.rs).
    let p = Params {
        omega_d: 6.5,
        e_0: 0.03,
        ..Params::table1()
    };
    let o = ModelOptions {
        t_end: 30.0,
        ..Default::default()
    };
    let sim = simulate(&p, &o).unwrap();
    let g = sim.signals();
    let in_contact = g.contact_mode.iter().filter(|&&m| m != 0).count();
    assert!(in_contact > 10, "sustained contact happens: {in_contact}");
    for (m, f) in g.contact_mode.iter().zip(&g.wall_force) {
        // The wall pushes exactly while the collar is in sustained contact.
        assert_eq!(*m != 0, *f != 0.0, "mode {m} with wall force {f}");
        assert!(*f >= 0.0);
    }
    check_derived_outputs(&p, &sim);
}

#[test]
fn each_sample_uses_the_layer_it_was_drilled_in() {
    let p = Params::table1();
    let soft_k_c = p.k_c / 4.0;
    let f = Formation::Layered {
        layers: vec![
            // About 6 s of drilling at the Table 1 ROP.
            Layer::from_params(&p, 6.0 * p.rop()),
            Layer {
                k_c: soft_k_c,
                ..Layer::from_params(&p, f64::INFINITY)
            },
        ],
    };
    let o = ModelOptions {
        t_end: 12.0,
        controller: Controller::table1_state_feedback(),
        ..Default::default()
    };
    let sim = simulate_formation(&p, &o, &f).unwrap();
    check_derived_outputs(&p, &sim);
    let g = sim.signals();
    let states = sim.states();
    let (mut before, mut after) = (0, 0);
    for (i, &t) in sim.t.iter().enumerate() {
        let (x, phi) = (states[i][9], states[i][4]);
        let pen = x - bit::surface(p.s_0, p.n_b, phi);
        if pen <= 0.0 || (t - 6.0).abs() < 0.1 {
            continue;
        }
        let k_c = if t < 6.0 {
            before += 1;
            p.k_c
        } else {
            after += 1;
            soft_k_c
        };
        let want = k_c * pen;
        assert!(
            (g.wob[i] - want).abs() <= 1e-9 * want,
            "t = {t}: WOB {} but k_c (x − s) = {want}",
            g.wob[i]
        );
    }
    assert!(
        before > 100 && after > 100,
        "{before} / {after} samples checked"
    );
}
