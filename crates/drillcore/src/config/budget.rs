//! The budgets of a run, checked before anything is sized from a setting: the output samples
//! (`run.max_samples`), the steps a largest step forces ([`MAX_STEPS_AT_MAX_STEP`]), the samples
//! of a sampled-data law (each is a stop of the integration, so at most `solver.max_steps`) and
//! the sensor histories ([`MAX_SENSOR_HISTORY`]). One function per budget, shared by
//! [`RunConfig::validate`](super::RunConfig::validate) and the core's entry points
//! (`ModelOptions::validate`, the `Simulator`'s sampled laws, `SampledObserver::new`), each
//! naming the keys as its caller spells them ([`Keys`]), so both give the same sentence.

use super::schema::{self, SAMPLED_PERIOD};
use super::ConfigError;
use crate::input::text::{g, repr};
use crate::model::sensor::{Sensors, SIGNALS, SIGNAL_UNITS};

/// Most steps a run may be forced to take by `solver.max_step` (t_end / max_step): a smaller
/// largest step is a slip that would run for minutes.
pub const MAX_STEPS_AT_MAX_STEP: f64 = 1e7;

/// Memory of one stored output sample of a single run (states, signals, mode), bytes.
pub const BYTES_PER_SAMPLE: f64 = 420.0;

/// Most controller samples a sensor's history holds, its delay plus its period plus one
/// (`sensor::Timing::depth`; 48 bytes a sample in the sensor bank, 16 in the observer's
/// reference buffer): a 10 s telemetry delay at a 10 µs sample period fits.
pub const MAX_SENSOR_HISTORY: f64 = 1e6;

/// How the caller spells the keys a budget error names.
#[derive(Clone, Copy, Debug)]
pub struct Keys {
    /// The run's end time.
    pub t_end: &'static str,
    /// The output interval.
    pub dt: &'static str,
    /// The output-sample budget.
    pub max_samples: &'static str,
    /// The largest step.
    pub max_step: &'static str,
    /// The step budget.
    pub max_steps: &'static str,
    /// The sample period of a sampled-data law.
    pub period: &'static str,
}

impl Keys {
    /// The keys of a configuration file (`run.dt`).
    pub const CONFIG: Keys = Keys {
        t_end: "run.t_end",
        dt: "run.dt",
        max_samples: "run.max_samples",
        max_step: "solver.max_step",
        max_steps: "solver.max_steps",
        period: "controller.period",
    };
    /// The fields of `ModelOptions` (`output_dt`).
    pub const OPTIONS: Keys = Keys {
        t_end: "t_end",
        dt: "output_dt",
        max_samples: "max_samples",
        max_step: "max_step",
        max_steps: "max_steps",
        period: "controller_period",
    };
}

/// The error naming `key` = `v` (out of `allowed`), with `why` after the range.
fn refuse(key: &str, v: f64, allowed: String, why: &str) -> ConfigError {
    let mut e = ConfigError::out_of_range(key, v, allowed, None);
    if !why.is_empty() {
        e.message = format!("{} ({why})", e.message);
    }
    e
}

/// The output grid: 0 < dt ≤ t_end, and ⌊t_end / dt⌋ + 1 samples within `max_samples`.
pub fn check_output(
    t_end: f64,
    dt: f64,
    max_samples: usize,
    keys: &Keys,
) -> Result<(), ConfigError> {
    if dt > t_end {
        let allowed = format!("(0, {}] s", g(t_end));
        return Err(refuse(keys.dt, dt, allowed, ""));
    }
    let samples = (t_end / dt).floor() + 1.0;
    if samples > max_samples as f64 {
        let mut e = ConfigError::value(
            keys.dt,
            format!(
                "{} = {} s with {} = {} s gives {} output samples (about {} bytes stored), \
                 above the budget {} = {}: raise {} or {}, or shorten {}",
                keys.t_end,
                g(t_end),
                keys.dt,
                g(dt),
                g(samples),
                g(samples * BYTES_PER_SAMPLE),
                keys.max_samples,
                max_samples,
                keys.dt,
                keys.max_samples,
                keys.t_end
            ),
            format!(">= {} s", g(t_end / (max_samples as f64 - 1.0).max(1.0))),
        );
        e.number = Some(dt);
        e.value = Some(repr(dt));
        return Err(e);
    }
    Ok(())
}

/// The largest step: t_end / max_step at most [`MAX_STEPS_AT_MAX_STEP`].
pub fn check_max_step(t_end: f64, max_step: f64, keys: &Keys) -> Result<(), ConfigError> {
    let floor = t_end / MAX_STEPS_AT_MAX_STEP;
    if max_step < floor {
        let allowed = format!(
            ">= {} / {} = {} s",
            keys.t_end,
            g(MAX_STEPS_AT_MAX_STEP),
            g(floor)
        );
        let why = format!(
            "steps of at most {} s would need more than {} steps to reach {} = {} s",
            g(max_step),
            g(MAX_STEPS_AT_MAX_STEP),
            keys.t_end,
            g(t_end)
        );
        return Err(refuse(keys.max_step, max_step, allowed, &why));
    }
    Ok(())
}

/// The sample period of a sampled-data law over `span` seconds: 0 (continuous) or within
/// [`SAMPLED_PERIOD`], and at most `max_steps` samples (each sample stops the integration, so it
/// costs at least one step).
pub fn check_period(
    period: f64,
    span: f64,
    max_steps: usize,
    keys: &Keys,
) -> Result<(), ConfigError> {
    if period == 0.0 {
        return Ok(());
    }
    let least = SAMPLED_PERIOD.lo.unwrap_or(0.0);
    let floor = (span / max_steps as f64).max(least);
    if !(period.is_finite() && SAMPLED_PERIOD.contains(period) && period >= floor) {
        let allowed = format!("0 (continuous) or >= {} s", g(floor));
        let why = format!(
            "a sampled law's period is at least {} s, and each sample stops the integration: \
             at most {} = {} samples over {} s",
            g(least),
            keys.max_steps,
            max_steps,
            g(span)
        );
        return Err(refuse(keys.period, period, allowed, &why));
    }
    Ok(())
}

/// The sensors of a law sampled every `period` (> 0, checked) seconds in a run of `t_end`
/// seconds, before anything is sized from them: every setting finite and ≥ 0, each period and
/// delay at most t_end and their sum at most [`MAX_SENSOR_HISTORY`] controller samples. Errors
/// name the key `sensors.<signal>_<setting>` with its range.
pub fn check_sensors(sensors: &Sensors, period: f64, t_end: f64) -> Result<(), ConfigError> {
    for (i, s) in sensors.signals.iter().enumerate() {
        let key = |what: &str| format!("sensors.{}_{what}", SIGNALS[i]);
        for (what, v, unit) in [
            ("noise", s.noise, SIGNAL_UNITS[i]),
            ("quantum", s.quantum, SIGNAL_UNITS[i]),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                let allowed = schema::Range::NON_NEGATIVE.text(unit);
                return Err(refuse(&key(what), v, allowed, ""));
            }
        }
        // The history holds delay + period + 1 samples: the period takes what the delay
        // leaves.
        let history = (MAX_SENSOR_HISTORY - 1.0) * period;
        let lag = if s.delay.is_finite() { s.delay } else { 0.0 };
        for (what, v, most) in [
            ("delay", s.delay, history - period),
            ("period", s.period, history - lag),
        ] {
            let upper = t_end.min(most.max(0.0));
            if !(v.is_finite() && v >= 0.0 && v <= upper) {
                let allowed = format!("[0, {}] s", g(upper));
                let why = if upper < t_end {
                    format!(
                        "a sensor history holds at most {} samples of controller.period = {} s, \
                         its delay and period together",
                        g(MAX_SENSOR_HISTORY),
                        g(period)
                    )
                } else {
                    "at most the run's length t_end".to_string()
                };
                return Err(refuse(&key(what), v, allowed, &why));
            }
        }
    }
    Ok(())
}
