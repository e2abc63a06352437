//! Runs the Table 1 case open loop and closed loop and prints the summaries.
//!
//! `cargo run --release -p drillcore --example model_run -- [open|closed] [t_end]`

use drillcore::model::{simulate, Controller, ModelEvent, ModelOptions, Params};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).map(String::as_str).unwrap_or("open");
    let t_end: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(30.0);
    let p = Params::table1();
    let mut o = ModelOptions {
        t_end,
        ..Default::default()
    };
    if which == "closed" {
        o.controller = Controller::table1_state_feedback();
    }
    let start = std::time::Instant::now();
    let sim = simulate(&p, &o).expect("valid configuration");
    let el = start.elapsed();
    println!("{which}: {:?} in {el:?}", sim.stats);
    println!("{:#?}", sim.summary);
    if let Some(f) = &sim.failure {
        println!("FAILED at t = {:?}: {f}", f.time());
    }
    let first_lift = sim
        .events
        .iter()
        .find(|e| matches!(e, ModelEvent::LiftOff { .. }));
    println!("first lift-off: {first_lift:?}");
    let step = (sim.t.len() / 60).max(1);
    println!("   t      phidot  phirt_dot   wob       tob      top_tq    r       mode");
    let g = sim.signals();
    for i in (0..sim.t.len()).step_by(step) {
        println!(
            "{:6.2} {:8.3} {:8.3} {:9.0} {:9.0} {:9.0} {:8.5} {}",
            sim.t[i],
            g.bit_speed[i],
            g.table_speed[i],
            g.wob[i],
            g.tob[i],
            g.top_torque[i],
            g.lateral_r[i],
            g.contact_mode[i]
        );
    }
}
