//! Energy balance: with damping, drive and bit contact off, the total energy is conserved
//! (with the elastic moment in Eq. 3); the paper's literal Eq. 3 is not conservative.

use drillcore::model::{
    simulate, to_internal, total_energy, Controller, InitialConditions, Model, ModelOptions,
    Params, WallModel,
};

fn conservative() -> (Params, ModelOptions) {
    let p = Params {
        c_a: 0.0,
        c_rt: 0.0,
        mu_f: 0.0,
        drag_coefficient: 0.0,
        r_m: 0.0,
        ..Params::table1()
    };
    let o = ModelOptions {
        controller: Controller::Voltage(0.0),
        bit_contact: false,
        wall_model: WallModel::None,
        initial: InitialConditions {
            r: 0.02,
            theta: 0.3,
            phi: 0.0,
        },
        t_end: 100.0,
        output_dt: 0.05,
        rtol: 1e-10,
        atol: 1e-12,
        ..Default::default()
    };
    (p, o)
}

/// Largest relative deviation of the total energy from its initial value over the run.
fn energy_drift(p: &Params, o: &ModelOptions) -> (f64, f64) {
    let sim = simulate(p, o).unwrap();
    assert!(sim.failure.is_none(), "{:?}", sim.failure);
    let model = Model::new(*p, *o).unwrap();
    let e: Vec<f64> = sim
        .states()
        .iter()
        .map(|s| total_energy(&model, &to_internal(s)))
        .collect();
    // Energy relative to the scale of its parts (the total includes −F̄ x, so normalise by the
    // kinetic energy of the rotation at ω_d).
    let scale = 0.5 * model.derived.j * p.omega_d * p.omega_d;
    let drift = e.iter().map(|v| (v - e[0]).abs()).fold(0.0, f64::max) / scale;
    (drift, sim.summary.peak_lateral)
}

#[test]
fn total_energy_is_conserved_without_damping_drive_and_bit() {
    let (p, o) = conservative();
    let f = p.derived().critical_frequencies(&p);
    // Many periods of every mode: 100 s is 16 torsional, 63 axial and 106 whirl periods.
    assert!(o.t_end * f.torsional / (2.0 * std::f64::consts::PI) > 15.0);
    let (drift, peak_r) = energy_drift(&p, &o);
    eprintln!("conservative: relative energy drift {drift:e}, peak r {peak_r}");
    assert!(drift < 1e-6, "energy drift {drift}");
    // The lateral motion is really excited (the test would be empty otherwise).
    assert!(peak_r > 0.02);
}

#[test]
fn literal_eq3_without_the_elastic_moment_is_not_conservative() {
    let (p, mut o) = conservative();
    o.elastic_moment = false;
    let (drift, _) = energy_drift(&p, &o);
    let (reference, _) = energy_drift(&p, &conservative().1);
    eprintln!("literal Eq. 3: relative energy drift {drift:e} (with elastic moment {reference:e})");
    assert!(
        drift > 1e3 * reference && drift > 1e-4,
        "literal drift {drift}"
    );
}
