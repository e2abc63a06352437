//! "The bit enters a softer formation" (Section 4): Table 1 rock, then a layer with a softer
//! contact stiffness at the same applied WOB; prints the vibration metrics before and after
//! the interface. `cargo run --release --example formation_softer [open|closed] [k_c ratio]
//! [t_interface]`.

use drillcore::model::{
    simulate_formation, Controller, Formation, Layer, ModelEvent, ModelOptions, Params, Simulation,
};

/// Metrics of a time window [t0, t1) (printed with `{:#?}`).
#[derive(Debug)]
#[allow(dead_code)] // the fields are read through Debug only
struct Window {
    lift_offs: usize,
    wob_mean: f64,
    wob_rms_fluct: f64,
    x_rms_fluct: f64,
    dominant_axial: f64,
    dominant_axial_above_15: f64,
    zero_crossing_axial: f64,
    min_bit_speed: f64,
    bit_speed_std: f64,
    peak_lateral: f64,
    off_bottom: f64,
}

fn window(sim: &Simulation, t0: f64, t1: f64) -> Window {
    let idx: Vec<usize> = (0..sim.t.len())
        .filter(|&i| sim.t[i] >= t0 && sim.t[i] < t1)
        .collect();
    let n = idx.len() as f64;
    let mean = |f: &dyn Fn(usize) -> f64| idx.iter().map(|&i| f(i)).sum::<f64>() / n;
    let (states, signals) = (sim.states(), sim.signals());
    let wob = |i: usize| signals.wob[i];
    let x = |i: usize| states[i][9];
    let w = |i: usize| states[i][5];
    let wm = mean(&wob);
    let xm = mean(&x);
    let bm = mean(&w);
    let dt = sim.t[1] - sim.t[0];
    // Dominant angular frequency of x − mean (DFT magnitude peak on a 0.05 rad/s grid).
    let mut best = (0.0, 0.0);
    let mut best15 = (0.0, 0.0);
    let mut om = 0.5;
    while om < 60.0 {
        let (mut re, mut im) = (0.0, 0.0);
        for &i in &idx {
            let (s, c) = (om * sim.t[i]).sin_cos();
            re += (x(i) - xm) * c;
            im += (x(i) - xm) * s;
        }
        let a = re * re + im * im;
        if a > best.1 {
            best = (om, a);
        }
        if om > 15.0 && a > best15.1 {
            best15 = (om, a);
        }
        om += 0.05;
    }
    let crossings = idx
        .windows(2)
        .filter(|p| (x(p[0]) - xm) * (x(p[1]) - xm) < 0.0)
        .count() as f64;
    Window {
        lift_offs: sim
            .events
            .iter()
            .filter(|e| matches!(e, ModelEvent::LiftOff { t } if *t >= t0 && *t < t1))
            .count(),
        wob_mean: wm,
        wob_rms_fluct: mean(&|i| (wob(i) - wm).powi(2)).sqrt(),
        x_rms_fluct: mean(&|i| (x(i) - xm).powi(2)).sqrt(),
        dominant_axial: best.0,
        dominant_axial_above_15: best15.0,
        zero_crossing_axial: std::f64::consts::PI * crossings / (n * dt),
        min_bit_speed: idx.iter().map(|&i| w(i)).fold(f64::INFINITY, f64::min),
        bit_speed_std: mean(&|i| (w(i) - bm).powi(2)).sqrt(),
        peak_lateral: idx.iter().map(|&i| states[i][0]).fold(0.0, f64::max),
        off_bottom: idx.iter().filter(|&&i| wob(i) == 0.0).count() as f64 / n,
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let closed = args.get(1).is_none_or(|a| a == "closed");
    let ratio: f64 = args.get(2).map_or(10.0, |a| a.parse().unwrap());
    let t_if: f64 = args.get(3).map_or(30.0, |a| a.parse().unwrap());
    let p = Params::table1();
    let opts = ModelOptions {
        controller: if closed {
            Controller::table1_state_feedback()
        } else {
            Controller::OpenLoop
        },
        t_end: 2.0 * t_if,
        ..ModelOptions::default()
    };
    let hard = Layer::from_params(&p, t_if * p.rop());
    let soft = Layer {
        k_c: p.k_c / ratio,
        ..Layer::from_params(&p, f64::INFINITY)
    };
    let f = Formation::Layered {
        layers: vec![hard, soft],
    };
    let sim = simulate_formation(&p, &opts, &f).unwrap();
    assert!(sim.failure.is_none(), "{:?}", sim.failure);
    let d = p.derived();
    let w_in = |k_c: f64| ((d.k_a + k_c) / d.m_a).sqrt();
    println!(
        "{} loop, k_c {:.3e} -> {:.3e}: in-contact axial {:.2} -> {:.2} rad/s; interface at {:.2} s",
        if closed { "closed" } else { "open" },
        p.k_c,
        soft.k_c,
        w_in(p.k_c),
        w_in(soft.k_c),
        f.interfaces(&p)[0].t
    );
    let half = 0.5 * t_if;
    println!("before [{half}, {t_if}): {:#?}", window(&sim, half, t_if));
    println!(
        "after [{}, {}): {:#?}",
        t_if + half,
        2.0 * t_if,
        window(&sim, t_if + half, 2.0 * t_if)
    );
    println!(
        "just after [{}, {}): {:#?}",
        t_if,
        t_if + half,
        window(&sim, t_if, t_if + half)
    );
}
