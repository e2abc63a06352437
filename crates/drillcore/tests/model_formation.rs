//! Layered formations: interface events, continuity rules, and the paper's Section 4 point —
//! entering a softer formation at constant applied WOB lowers the in-contact axial frequency
//! √((k_a + k_c)/m_a) and changes the vibration regime.

use drillcore::model::{
    simulate, simulate_formation, simulate_summary, Controller, Formation, Layer, ModelError,
    ModelEvent, ModelOptions, Params, Simulation,
};

/// Vibration metrics of the samples in [t0, t1).
struct Window {
    lift_offs: usize,
    wob_mean: f64,
    wob_rms_fluct: f64,
    x_rms_fluct: f64,
    /// Frequency (rad/s) of the largest DFT peak of x − mean in [lo, hi].
    peak: Box<dyn Fn(f64, f64) -> f64>,
}

fn window(sim: &Simulation, t0: f64, t1: f64) -> Window {
    let idx: Vec<usize> = (0..sim.t.len())
        .filter(|&i| sim.t[i] >= t0 && sim.t[i] < t1)
        .collect();
    let n = idx.len() as f64;
    let (states, signals) = (sim.states(), sim.signals());
    let wob: Vec<f64> = idx.iter().map(|&i| signals.wob[i]).collect();
    let x: Vec<f64> = idx.iter().map(|&i| states[i][9]).collect();
    let t: Vec<f64> = idx.iter().map(|&i| sim.t[i]).collect();
    let wm = wob.iter().sum::<f64>() / n;
    let xm = x.iter().sum::<f64>() / n;
    let xc: Vec<f64> = x.iter().map(|v| v - xm).collect();
    let peak = move |lo: f64, hi: f64| {
        let mut best = (lo, 0.0);
        let mut om = lo;
        while om <= hi {
            let (mut re, mut im) = (0.0, 0.0);
            for (tk, v) in t.iter().zip(&xc) {
                let (s, c) = (om * tk).sin_cos();
                re += v * c;
                im += v * s;
            }
            if re * re + im * im > best.1 {
                best = (om, re * re + im * im);
            }
            om += 0.02;
        }
        best.0
    };
    Window {
        lift_offs: sim
            .events
            .iter()
            .filter(|e| matches!(e, ModelEvent::LiftOff { t } if *t >= t0 && *t < t1))
            .count(),
        wob_mean: wm,
        wob_rms_fluct: (wob.iter().map(|w| (w - wm).powi(2)).sum::<f64>() / n).sqrt(),
        x_rms_fluct: (x.iter().map(|v| (v - xm).powi(2)).sum::<f64>() / n).sqrt(),
        peak: Box::new(peak),
    }
}

/// Table 1 rock for `t_if` seconds of drilling, then a rock of contact stiffness `k_soft`.
fn two_layers(p: &Params, t_if: f64, k_soft: f64) -> Formation {
    Formation::Layered {
        layers: vec![
            Layer::from_params(p, t_if * p.rop()),
            Layer {
                k_c: k_soft,
                ..Layer::from_params(p, f64::INFINITY)
            },
        ],
    }
}

fn closed_loop(t_end: f64) -> ModelOptions {
    ModelOptions {
        controller: Controller::table1_state_feedback(),
        t_end,
        ..ModelOptions::default()
    }
}

#[test]
fn one_layer_is_the_homogeneous_run() {
    let p = Params::table1();
    let o = ModelOptions {
        t_end: 5.0,
        ..ModelOptions::default()
    };
    let a = simulate(&p, &o).unwrap();
    let f = Formation::Layered {
        layers: vec![Layer::from_params(&p, 1.0)],
    };
    let b = simulate_formation(&p, &o, &f).unwrap();
    assert_eq!(a.states(), b.states());
    assert_eq!(a.summary, b.summary);
}

#[test]
fn summary_only_run_matches_the_full_run() {
    let p = Params::table1();
    let o = ModelOptions {
        t_end: 8.0,
        ..ModelOptions::default()
    };
    let f = two_layers(&p, 3.0, p.k_c / 10.0);
    let full = simulate_formation(&p, &o, &f).unwrap();
    let s = simulate_summary(&p, &o, &f).unwrap();
    assert_eq!(full.summary, s.summary);
    assert_eq!(full.stats, s.stats);
    assert_eq!(s.final_layer, 1);
    assert_eq!(s.counts.layer_changes, 1);
    assert_eq!(s.t_reached, 8.0);
}

#[test]
fn interface_is_an_event_at_the_time_drilled_through() {
    let p = Params::table1();
    let f = two_layers(&p, 2.0, p.k_c / 4.0);
    let t_if = f.interfaces(&p)[0].t;
    assert!((t_if - 2.0).abs() < 1e-12);
    let sim = simulate_formation(&p, &closed_loop(4.0), &f).unwrap();
    let changes: Vec<_> = sim
        .events
        .iter()
        .filter_map(|e| match *e {
            ModelEvent::LayerChange { t, layer } => Some((t, layer)),
            _ => None,
        })
        .collect();
    assert_eq!(changes.len(), 1);
    assert_eq!(changes[0].1, 1);
    assert!((changes[0].0 - t_if).abs() < 1e-9, "{changes:?}");
    // F̄ is that of the top layer; it does not change at the interface.
    let x0 = p.f_0 / p.k_c;
    assert!((sim.f_bar - (p.derived().k_a * x0 + p.f_0)).abs() < 1e-6);
}

#[test]
fn layer_errors_name_the_layer_and_field() {
    let p = Params::table1();
    let mut f = two_layers(&p, 2.0, -5.0);
    let e = simulate_formation(&p, &ModelOptions::default(), &f).unwrap_err();
    assert!(
        matches!(
            e,
            ModelError::InvalidLayer {
                layer: 1,
                field: "k_c",
                ..
            }
        ),
        "{e}"
    );
    if let Formation::Layered { layers } = &mut f {
        layers[1].k_c = 1e6;
        layers[1].c_2 = -1.0; // ROP < 0
    }
    let e = simulate_formation(&p, &ModelOptions::default(), &f).unwrap_err();
    assert!(
        matches!(
            e,
            ModelError::InvalidLayer {
                layer: 1,
                field: "c_2",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("layer 1 `c_2`"), "{e}");
}

/// The paper's Section 4: "assume that the bit enters a softer formation. By keeping the
/// applied WOB the same, it is clear that axial critical frequency will be lowered due to lower
/// contact stiffness. If the bit speed reaches this new critical frequency, then large
/// amplitude axial vibrations will occur causing large fluctuations in the WOB [...] bit
/// bounce". Closed loop (Table 1 gains, smooth drilling), interface at t = 30 s, 60 s run.
#[test]
fn softer_formation_lowers_the_axial_frequency_and_changes_the_regime() {
    let p = Params::table1();
    let d = p.derived();
    let in_contact = |k_c: f64| ((d.k_a + k_c) / d.m_a).sqrt();

    // (1) k_c / 10: the in-contact axial frequency drops from 26.27 to 9.12 rad/s.
    let soft = p.k_c / 10.0;
    let sim = simulate_formation(&p, &closed_loop(60.0), &two_layers(&p, 30.0, soft)).unwrap();
    assert!(sim.failure.is_none(), "{:?}", sim.failure);
    let before = window(&sim, 15.0, 30.0);
    let after = window(&sim, 45.0, 60.0);
    // Before: the response is forced at the bit speed (surface s_0 sin φ), with the free
    // in-contact axial vibration as the peak above it.
    let forced = (before.peak)(5.0, 15.0);
    let free_before = (before.peak)(15.0, 60.0);
    // After: the free vibration at the new, lower frequency dominates.
    let free_after = (after.peak)(2.0, 60.0);
    eprintln!(
        "k_c/10: axial peak before {free_before:.2} rad/s (theory {:.2}), forced {forced:.2}; \
         after {free_after:.2} (theory {:.2}); WOB fluctuation RMS {:.0} -> {:.0} N; x RMS \
         {:.2} -> {:.2} mm; mean WOB {:.0} -> {:.0} N; lift-offs {} -> {}",
        in_contact(p.k_c),
        in_contact(soft),
        before.wob_rms_fluct,
        after.wob_rms_fluct,
        1e3 * before.x_rms_fluct,
        1e3 * after.x_rms_fluct,
        before.wob_mean,
        after.wob_mean,
        before.lift_offs,
        after.lift_offs
    );
    assert!((free_before / in_contact(p.k_c) - 1.0).abs() < 0.02);
    assert!((forced / p.omega_d - 1.0).abs() < 0.02);
    assert!((free_after / in_contact(soft) - 1.0).abs() < 0.02);
    assert!(after.wob_rms_fluct > 2.0 * before.wob_rms_fluct);
    assert!(after.x_rms_fluct > 5.0 * before.x_rms_fluct);
    // F̄ is kept, so the static WOB settles at k_c' F̄ / (k_a + k_c') (the bit sinks deeper
    // and the drill pipe carries more of the load).
    let static_wob = soft * sim.f_bar / (d.k_a + soft);
    assert!((after.wob_mean / static_wob - 1.0).abs() < 0.01);

    // (2) A rock soft enough that the new critical frequency is the bit speed ω_d: axial
    // resonance under the surface excitation at φ̇ ≈ ω_d, bit bounce where drilling was smooth.
    let resonant = d.m_a * p.omega_d * p.omega_d - d.k_a;
    let sim = simulate_formation(&p, &closed_loop(60.0), &two_layers(&p, 30.0, resonant)).unwrap();
    assert!(sim.failure.is_none(), "{:?}", sim.failure);
    let before = window(&sim, 15.0, 30.0);
    let after = window(&sim, 45.0, 60.0);
    eprintln!(
        "k_c = {resonant:.3e} (critical = omega_d): lift-offs {} -> {}; WOB fluctuation RMS \
         {:.0} -> {:.0} N; x RMS {:.2} -> {:.2} mm",
        before.lift_offs,
        after.lift_offs,
        before.wob_rms_fluct,
        after.wob_rms_fluct,
        1e3 * before.x_rms_fluct,
        1e3 * after.x_rms_fluct
    );
    assert_eq!(before.lift_offs, 0);
    assert!(after.lift_offs >= 10, "{}", after.lift_offs);
    assert!(after.wob_rms_fluct > 5.0 * before.wob_rms_fluct);
}
