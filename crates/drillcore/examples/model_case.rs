//! Runs one configurable case and prints the summary and the event counts.
//!
//! `cargo run --release -p drillcore --example model_case -- omega_d=6.5 e_0=0.03 controller=closed t_end=30`
//! (`tob=literal|flat_bit|<friction arm in m>`, `drag=radius`)

use drillcore::model::{
    simulate, ContactMode, Controller, DragLength, ModelEvent, ModelOptions, Params, TobModel,
    WallModel,
};

fn main() {
    let mut p = Params::table1();
    let mut o = ModelOptions::default();
    for arg in std::env::args().skip(1) {
        let (k, v) = arg.split_once('=').expect("key=value");
        let x: f64 = v.parse().unwrap_or(f64::NAN);
        match k {
            "omega_d" => p.omega_d = x,
            "e_0" => p.e_0 = x,
            "d_h" => p.d_h = x,
            "restitution" => p.restitution = x,
            "mu_w" => p.mu_w = x,
            "f_0" => p.f_0 = x,
            "t_end" => o.t_end = x,
            "r0" => o.initial.r = x,
            "rtol" => o.rtol = x,
            "phi0" => o.initial.phi = x,
            "theta0" => o.initial.theta = x,
            "tob" => {
                o.tob_model = match v {
                    "literal" => TobModel::Literal,
                    "flat_bit" => TobModel::FlatBit,
                    "radius_scaled" => TobModel::RadiusScaled,
                    arm => TobModel::Arm(arm.parse().expect("tob=<arm in m>")),
                }
            }
            "drag" => {
                o.drag_length = match v {
                    "radius" => DragLength::Radius,
                    _ => DragLength::Diameter,
                }
            }
            "atol" => o.atol = x,
            "controller" => {
                o.controller = match v {
                    "closed" => Controller::table1_state_feedback(),
                    _ => Controller::OpenLoop,
                }
            }
            "wall" => {
                if v == "compliant" {
                    o.wall_model = WallModel::Compliant {
                        k_w: 1e8,
                        c_w: 1e4,
                        v_eps: 1e-3,
                    };
                }
            }
            "literal" => o.elastic_moment = v != "1",
            _ => panic!("unknown key {k}"),
        }
    }
    let start = std::time::Instant::now();
    let sim = simulate(&p, &o).expect("valid configuration");
    println!("{:?} in {:?}", sim.stats, start.elapsed());
    println!("{:#?}", sim.summary);
    if let Some(f) = &sim.failure {
        println!("FAILED at t = {:?}: {f}", f.time());
    }
    let c = p.derived().clearance;
    let over = sim
        .signals()
        .lateral_r
        .iter()
        .map(|r| r - c)
        .fold(f64::NEG_INFINITY, f64::max);
    println!(
        "max r - c on outputs: {over:e}; fallbacks {}",
        sim.frictionless_fallbacks
    );
    let mut modes = [0usize; 4];
    for m in &sim.signals().contact_mode {
        modes[*m as usize] += 1;
    }
    println!("samples per mode (free, rolling, sliding, compliant): {modes:?}");
    let mut n = 0;
    for e in &sim.events {
        if matches!(
            e,
            ModelEvent::Impact { .. } | ModelEvent::ContactMode { .. }
        ) && n < 25
        {
            println!("{e:?}");
            n += 1;
        }
    }
    let changes = sim
        .events
        .iter()
        .filter(|e| {
            matches!(
                e,
                ModelEvent::ContactMode {
                    to: ContactMode::Rolling | ContactMode::Sliding,
                    ..
                }
            )
        })
        .count();
    println!("entries into sustained contact: {changes}");
}
