//! What a sampled controller sees: the measurements at a sample instant, and the sensor model
//! that makes them from the true state — per signal a sample period, a delay, Gaussian noise
//! from a seeded stream, and quantization (docs/controllers.md, "Sensors").
//!
//! Sensor samples are taken on the controller's sample grid t_k = k T: a signal with period
//! T_i = p_i T and delay D_i = d_i T reports at t_k the true value at sample
//! j = ⌊(k − d_i) / p_i⌋ p_i (the latest sample that has arrived; the first one, at t = 0, until
//! then), plus noise drawn once per sensor sample, rounded to its quantum. Each signal has its
//! own random stream (ChaCha8, stream i of the seed), so the noise of one signal does not depend
//! on the settings of another and the same seed gives the same run.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::rhs::wob_at;
use super::setpoint::Setpoint;
use super::state::{idx, State};
use super::Model;
use crate::config::budget::MAX_SENSOR_HISTORY;
use crate::input::text::g;
use crate::input::ConfigError;

/// Number of measured signals.
pub const N_SIGNALS: usize = 6;

/// The measured signals, in the order of [`Measurement::values`]; the last two are downhole.
pub const SIGNALS: [&str; N_SIGNALS] = [
    "table_angle",
    "table_speed",
    "current",
    "top_torque",
    "bit_speed",
    "wob",
];

/// SI units of [`SIGNALS`].
pub const SIGNAL_UNITS: [&str; N_SIGNALS] = ["rad", "rad/s", "A", "N m", "rad/s", "N"];

/// Index of the first downhole signal in [`SIGNALS`] (bit speed and WOB come by telemetry).
pub const FIRST_DOWNHOLE: usize = 4;

/// The measurements at one sample instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement {
    /// Time of the sample, s.
    pub t: f64,
    /// Table angle φ_rt, rad.
    pub table_angle: f64,
    /// Table speed φ̇_rt, rad/s.
    pub table_speed: f64,
    /// Motor current I, A.
    pub current: f64,
    /// Top torque k_T (φ_rt − φ), N m.
    pub top_torque: f64,
    /// Bit speed φ̇, rad/s (downhole).
    pub bit_speed: f64,
    /// WOB F (Eq. 9), N (downhole).
    pub wob: f64,
    /// The setpoint at `t` (known exactly to the controller).
    pub setpoint: Setpoint,
}

impl Measurement {
    /// The exact values at `(t, y)` (internal state) with setpoint `sp`.
    pub fn exact(model: &Model, t: f64, y: &State, sp: Setpoint) -> Self {
        Self {
            t,
            table_angle: y[idx::PHI_RT],
            table_speed: y[idx::PHI_RT_DOT],
            current: y[idx::CURRENT],
            top_torque: model.derived.k_t * (y[idx::PHI_RT] - y[idx::PHI]),
            bit_speed: y[idx::PHI_DOT],
            wob: wob_at(model, y, || y[idx::PHI].sin()),
            setpoint: sp,
        }
    }

    /// The signal values in the order of [`SIGNALS`].
    pub fn values(&self) -> [f64; N_SIGNALS] {
        [
            self.table_angle,
            self.table_speed,
            self.current,
            self.top_torque,
            self.bit_speed,
            self.wob,
        ]
    }

    fn with_values(&self, v: [f64; N_SIGNALS]) -> Self {
        Self {
            table_angle: v[0],
            table_speed: v[1],
            current: v[2],
            top_torque: v[3],
            bit_speed: v[4],
            wob: v[5],
            ..*self
        }
    }
}

/// One signal's sensor.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Sensor {
    /// Sample period, s (0: every controller sample; else a multiple of the controller period).
    pub period: f64,
    /// Delay, s (a multiple of the controller period).
    pub delay: f64,
    /// Standard deviation of the additive Gaussian noise, in the signal's unit.
    pub noise: f64,
    /// Quantization step, in the signal's unit (0: none).
    pub quantum: f64,
}

impl Sensor {
    /// Whether the sensor reports the exact value at every sample.
    pub fn is_ideal(&self) -> bool {
        self.period == 0.0 && self.delay == 0.0 && self.noise == 0.0 && self.quantum == 0.0
    }
}

/// Relative tolerance of "a whole multiple of the controller period" for sensor periods and
/// delays.
pub const SAMPLE_MULTIPLE_RTOL: f64 = 1e-9;

/// Whether `x` (s) is a whole number of controller periods `period` (s), within
/// [`SAMPLE_MULTIPLE_RTOL`] of the larger of the two.
pub fn is_whole_samples(x: f64, period: f64) -> bool {
    (x - (x / period).round() * period).abs() <= SAMPLE_MULTIPLE_RTOL * x.max(period)
}

/// A sensor's timing in controller samples: it samples every `every` samples and reports
/// `lag` samples late.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Timing {
    /// Sample period p_i, controller samples (≥ 1).
    pub every: usize,
    /// Delay d_i, controller samples.
    pub lag: usize,
}

impl Timing {
    /// The timing of `sensor` read every `period` seconds (its period and delay are whole
    /// multiples of `period`, checked by the configuration; a count too large for `usize`
    /// saturates, and `config::budget::check_sensors` keeps it within the history budget).
    pub fn of(sensor: &Sensor, period: f64) -> Self {
        let samples = |x: f64| (x / period).round() as usize;
        Self {
            every: samples(sensor.period).max(1),
            lag: samples(sensor.delay),
        }
    }

    /// The controller sample whose true value is reported at sample `k`:
    /// j = ⌊(k − d_i) / p_i⌋ p_i (the first sample until one has arrived).
    pub fn taken(&self, k: usize) -> usize {
        k.saturating_sub(self.lag) / self.every * self.every
    }

    /// How many past samples [`Timing::taken`] reaches back, plus the current one.
    pub fn depth(&self) -> usize {
        self.lag.saturating_add(self.every).saturating_add(1)
    }
}

/// Refuses timings whose history is deeper than [`MAX_SENSOR_HISTORY`] samples (the check of
/// the buffers sized from them, by the bank and the sampled observer), naming the delay of the
/// first such signal of `sensors`.
pub fn check_depth(timing: &[Timing], sensors: &Sensors, period: f64) -> Result<(), ConfigError> {
    match timing
        .iter()
        .position(|t| t.depth() as f64 > MAX_SENSOR_HISTORY)
    {
        None => Ok(()),
        Some(i) => {
            let key = format!("sensors.{}_delay", SIGNALS[i]);
            let allowed = format!(
                "a delay and period of at most {} samples of {} s together",
                g(MAX_SENSOR_HISTORY),
                g(period)
            );
            Err(ConfigError::out_of_range(
                &key,
                sensors.signals[i].delay,
                allowed,
                None,
            ))
        }
    }
}

/// The sensors of every signal and the noise seed.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Sensors {
    /// One per signal of [`SIGNALS`].
    pub signals: [Sensor; N_SIGNALS],
    /// Seed of the noise streams.
    pub seed: u64,
}

impl Sensors {
    /// Whether every sensor is ideal.
    pub fn are_ideal(&self) -> bool {
        self.signals.iter().all(Sensor::is_ideal)
    }
}

/// The sensors at run time: the history of true values on the sample grid and the noise
/// streams.
#[derive(Clone, Debug)]
pub struct SensorBank {
    sensors: Sensors,
    /// Period and delay of each signal in controller samples.
    timing: [Timing; N_SIGNALS],
    /// True values of the last `history.len()` samples (ring buffer by sample index).
    history: Vec<[f64; N_SIGNALS]>,
    /// Samples taken so far.
    k: usize,
    /// The sensor sample each signal reported last and its reading.
    last: [Option<(usize, f64)>; N_SIGNALS],
    rng: [ChaCha8Rng; N_SIGNALS],
}

impl SensorBank {
    /// The sensors of `sensors` read every `period` seconds (the controller's sample period;
    /// their periods and delays are whole multiples of it, checked by the configuration). A
    /// history deeper than [`MAX_SENSOR_HISTORY`] samples is refused before it is allocated,
    /// naming the delay.
    pub fn new(sensors: Sensors, period: f64) -> Result<Self, ConfigError> {
        let timing = sensors.signals.map(|s| Timing::of(&s, period));
        check_depth(&timing, &sensors, period)?;
        let depth = timing.iter().map(Timing::depth).max().unwrap_or(1);
        let rng = std::array::from_fn(|i| {
            let mut r = ChaCha8Rng::seed_from_u64(sensors.seed);
            r.set_stream(i as u64);
            r
        });
        Ok(Self {
            sensors,
            timing,
            history: vec![[0.0; N_SIGNALS]; depth],
            k: 0,
            last: [None; N_SIGNALS],
            rng,
        })
    }

    /// The sensors it reads.
    pub fn sensors(&self) -> &Sensors {
        &self.sensors
    }

    /// Takes the sample at `exact.t` (the next on the grid) and returns what the sensors report.
    pub fn read(&mut self, exact: &Measurement) -> Measurement {
        let k = self.k;
        let depth = self.history.len();
        self.history[k % depth] = exact.values();
        self.k += 1;
        let mut out = [0.0; N_SIGNALS];
        for (i, slot) in out.iter_mut().enumerate() {
            let s = &self.sensors.signals[i];
            let j = self.timing[i].taken(k);
            *slot = match self.last[i] {
                Some((jj, reading)) if jj == j => reading,
                _ => {
                    let mut v = self.history[j % depth][i];
                    if s.noise > 0.0 {
                        let z: f64 = self.rng[i].sample(StandardNormal);
                        v += s.noise * z;
                    }
                    if s.quantum > 0.0 {
                        v = (v / s.quantum).round() * s.quantum;
                    }
                    self.last[i] = Some((j, v));
                    v
                }
            };
        }
        exact.with_values(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exact(t: f64, v: f64) -> Measurement {
        Measurement {
            t,
            table_angle: v,
            table_speed: v,
            current: v,
            top_torque: v,
            bit_speed: v,
            wob: v,
            setpoint: Setpoint {
                omega_d: 1.0,
                angle: t,
                df_0: 0.0,
            },
        }
    }

    #[test]
    fn delay_and_period_are_whole_samples_of_the_true_signal() {
        let mut s = Sensors::default();
        s.signals[4] = Sensor {
            period: 0.3,
            delay: 0.2,
            ..Sensor::default()
        };
        let mut bank = SensorBank::new(s, 0.1).unwrap();
        let got: Vec<[f64; 6]> = (0..8)
            .map(|k| bank.read(&exact(k as f64 * 0.1, k as f64)).values())
            .collect();
        // Ideal signal 0 reads the value of the same sample.
        assert_eq!(
            got.iter().map(|v| v[0]).collect::<Vec<_>>(),
            [0., 1., 2., 3., 4., 5., 6., 7.]
        );
        // Signal 4: samples 0, 3, 6 arrive 2 samples late.
        assert_eq!(
            got.iter().map(|v| v[4]).collect::<Vec<_>>(),
            [0., 0., 0., 0., 0., 3., 3., 3.]
        );
    }

    #[test]
    fn a_history_beyond_its_budget_is_refused_before_it_is_sized() {
        let mut s = Sensors::default();
        s.signals[1].delay = 1e8;
        let e = SensorBank::new(s, 0.01).unwrap_err();
        assert_eq!(e.key, "sensors.table_speed_delay");
        // Counts beyond usize saturate instead of overflowing.
        let t = Timing::of(&s.signals[1], 1e-300);
        assert_eq!(t.depth(), usize::MAX);
        assert!(SensorBank::new(s, 1e-300).is_err());
    }

    #[test]
    fn noise_is_reproducible_held_per_sample_and_has_its_spread() {
        let mut s = Sensors {
            seed: 7,
            ..Sensors::default()
        };
        s.signals[1].noise = 0.5;
        s.signals[2] = Sensor {
            noise: 2.0,
            period: 0.2,
            quantum: 0.25,
            ..Sensor::default()
        };
        let run = |s: Sensors| {
            let mut bank = SensorBank::new(s, 0.1).unwrap();
            (0..4000)
                .map(|k| bank.read(&exact(k as f64 * 0.1, 1.0)).values())
                .collect::<Vec<_>>()
        };
        let a = run(s);
        assert_eq!(a, run(s));
        let n = a.len() as f64;
        let mean = a.iter().map(|v| v[1]).sum::<f64>() / n;
        let sd = (a.iter().map(|v| (v[1] - mean).powi(2)).sum::<f64>() / n).sqrt();
        assert!(
            (mean - 1.0).abs() < 0.05 && (sd - 0.5).abs() < 0.03,
            "{mean} {sd}"
        );
        // Held over its 2-sample period and quantized.
        assert!(a.chunks(2).all(|c| c[0][2] == c[1][2]));
        assert!(a.iter().all(|v| (v[2] / 0.25).fract() == 0.0));
        // The noise of signal 1 does not depend on signal 2's settings.
        let mut other = s;
        other.signals[2].noise = 0.0;
        assert_eq!(
            run(other).iter().map(|v| v[1]).collect::<Vec<_>>(),
            a.iter().map(|v| v[1]).collect::<Vec<_>>()
        );
    }
}
