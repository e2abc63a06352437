//! Bring your own controller: the paper's Table 1 case driven by a user-written sampled-data
//! Eq. 21 LQR at 100 Hz (a `SampledLaw`: called every 10 ms with the measurements, its voltage
//! held in between), run through the steppable `Simulator` to t = 30 s, against the open loop
//! and, for reference, the built-in continuous Eq. 21 (docs/controllers.md).
//!
//! `cargo run --release -p drillcore --example own_controller`

use drillcore::config::{ControllerKind, RunConfig};
use drillcore::model::{
    ControlError, Drive, Formation, Measurement, Recording, SampledLaw, Simulation, Simulator,
    STICK_SPEED, TABLE1_GAINS,
};

/// Eq. 21 on what the sensors report, sampled every `period` seconds:
/// V_c = K_m n ω_d − K_1(φ − φ_rt) − K_2(φ_rt − ∫ω_d) − K_3(φ̇_rt − ω_d) − K_4(φ̇ − ω_d) − K_5 I,
/// the twist φ − φ_rt read from the top torque k_T (φ_rt − φ).
struct Lqr {
    /// K_1..K_5.
    k: [f64; 5],
    /// Torsional stiffness k_T, N m/rad.
    k_t: f64,
    /// n K_m, V s/rad: the open-loop voltage is n K_m ω_d.
    n_k_m: f64,
    /// Sample period, s.
    period: f64,
}

impl SampledLaw for Lqr {
    fn period(&self) -> f64 {
        self.period
    }

    fn sample(&mut self, m: &Measurement) -> Result<f64, ControlError> {
        let [k1, k2, k3, k4, k5] = self.k;
        let (omega_d, angle) = (m.setpoint.omega_d, m.setpoint.angle);
        let twist = -m.top_torque / self.k_t;
        Ok(self.n_k_m * omega_d
            - k1 * twist
            - k2 * (m.table_angle - angle)
            - k3 * (m.table_speed - omega_d)
            - k4 * (m.bit_speed - omega_d)
            - k5 * m.current)
    }
}

/// Mean of the bit speed over [t0, t1] on the output grid, rad/s.
fn mean_bit_speed(sim: &Simulation, t0: f64, t1: f64) -> f64 {
    let w = sim.signals().bit_speed;
    let v: Vec<f64> = sim
        .t
        .iter()
        .zip(&w)
        .filter(|(t, _)| (t0..=t1).contains(*t))
        .map(|(_, w)| *w)
        .collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// Runs the Table 1 case under `drive` to `run.t_end`. One `advance_to` integrates to t_end,
/// stopping at every sample of a sampled law on the way; a caller that needs to act between
/// samples advances in smaller steps instead.
fn run(cfg: &RunConfig, drive: Drive) -> Simulation {
    let opts = cfg.model_options();
    let mut sim = Simulator::new(
        &cfg.params,
        &opts,
        &Formation::Homogeneous,
        drive,
        Recording::Full,
    )
    .expect("a valid configuration");
    // A failure is kept and reported by `finish` (`Simulation::failure`).
    let _ = sim.advance_to(sim.t_end());
    sim.finish()
}

fn report(name: &str, sim: &Simulation, omega_d: f64) {
    let s = &sim.summary;
    let mean = mean_bit_speed(sim, 25.0, 30.0);
    println!("{name}:");
    println!(
        "  stick-slip: {} (bit below {STICK_SPEED} rad/s in {:.1} % of the samples; min bit speed {:.3} rad/s)",
        if s.stick_fraction > 0.0 { "yes" } else { "no" },
        100.0 * s.stick_fraction,
        s.min_bit_speed
    );
    println!("  lift-offs: {}", s.n_lift_offs);
    println!(
        "  mean bit speed over 25-30 s: {mean:.4} rad/s vs omega_d = {omega_d} rad/s ({:+.2} %)",
        100.0 * (mean / omega_d - 1.0)
    );
    println!("  wall impacts: {}", s.n_impacts);
    if let Some(f) = &sim.failure {
        println!("  FAILED: {f}");
    }
}

fn main() {
    // Table 1, 30 s, outputs every millisecond; the open loop holds V_c = n K_m ω_d.
    let cfg = RunConfig::paper(ControllerKind::OpenLoop);
    let (p, d) = (&cfg.params, cfg.derived());
    let lqr = Lqr {
        k: TABLE1_GAINS,
        k_t: d.k_t,
        n_k_m: d.n_k_m,
        period: 0.01,
    };
    // Ideal sensors: every signal exact at every sample (the `[sensors]` defaults).
    let drive = Drive::Sampled {
        law: Box::new(lqr),
        sensors: cfg.sensors,
    };
    let closed = run(&cfg, drive);
    let open = run(&cfg, Drive::Options);
    // For reference: the built-in continuous Eq. 21 (`controller.kind = "lqr"`).
    let builtin = run(&RunConfig::paper(ControllerKind::Lqr), Drive::Options);
    println!(
        "Table 1 case, t_end = {} s, omega_d = {} rad/s",
        cfg.run.t_end, p.omega_d
    );
    report("open loop (V_c = n K_m omega_d)", &open, p.omega_d);
    report(
        "user-written Eq. 21 LQR, sampled at 100 Hz (zero-order hold)",
        &closed,
        p.omega_d,
    );
    report(
        "built-in Eq. 21 LQR, continuous (reference)",
        &builtin,
        p.omega_d,
    );
}
