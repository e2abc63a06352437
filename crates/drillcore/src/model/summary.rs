//! The run summary: the metrics computed one output sample at a time (O(1) memory).

use crate::integrate::Stats;

use super::hybrid::{lateral_r, Drillstring};
use super::log::EventCounts;
use super::rhs::wob_at;
use super::state::{idx, State};
use super::{Model, ModelError};

/// Bit speed below which the bit counts as stuck in [`Summary::stick_fraction`], rad/s.
pub const STICK_SPEED: f64 = 0.1;

/// Run summary, computed from the output samples.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Summary {
    /// Largest bit speed, rad/s.
    pub peak_bit_speed: f64,
    /// Smallest bit speed, rad/s.
    pub min_bit_speed: f64,
    /// Fraction of samples with |φ̇| < [`STICK_SPEED`] (0.1 rad/s).
    pub stick_fraction: f64,
    /// Fraction of samples with the bit off bottom (WOB = 0).
    pub off_bottom_fraction: f64,
    /// Number of collar/wall impacts.
    pub n_impacts: usize,
    /// Number of lift-offs (bit bounce).
    pub n_lift_offs: usize,
    /// Largest lateral displacement r, m.
    pub peak_lateral: f64,
    /// RMS of the top torque, N m.
    pub rms_top_torque: f64,
    /// Largest |top torque|, N m.
    pub peak_top_torque: f64,
    /// Mean WOB over the second half of the run, N.
    pub mean_wob_last_half: f64,
    /// Mean bit speed over the second half of the run, rad/s.
    pub mean_bit_speed_last_half: f64,
    /// Largest |φ̇_rt − ω_d| over the run, rad/s.
    pub max_table_speed_deviation: f64,
    /// Fraction of samples in sustained or compliant wall contact.
    pub wall_contact_fraction: f64,
    /// Largest |V_c|, the motor voltage the right-hand side used, V.
    pub peak_v_c: f64,
    /// Largest |I|, A.
    pub peak_current: f64,
    /// Fraction of samples outside the drive's plausible [`Envelope`] (|I| above the stall
    /// current or |V_c| above twice the open-loop voltage): a run with any such sample drove
    /// its motor beyond what the model's drive can represent (docs/model.md, "Drive envelope").
    pub out_of_range_fraction: f64,
}

impl Summary {
    /// The float metrics by name, in declaration order (the one list the bindings export).
    pub fn floats(&self) -> [(&'static str, f64); 14] {
        [
            ("peak_bit_speed", self.peak_bit_speed),
            ("min_bit_speed", self.min_bit_speed),
            ("stick_fraction", self.stick_fraction),
            ("off_bottom_fraction", self.off_bottom_fraction),
            ("peak_lateral", self.peak_lateral),
            ("rms_top_torque", self.rms_top_torque),
            ("peak_top_torque", self.peak_top_torque),
            ("mean_wob_last_half", self.mean_wob_last_half),
            ("mean_bit_speed_last_half", self.mean_bit_speed_last_half),
            ("max_table_speed_deviation", self.max_table_speed_deviation),
            ("wall_contact_fraction", self.wall_contact_fraction),
            ("peak_v_c", self.peak_v_c),
            ("peak_current", self.peak_current),
            ("out_of_range_fraction", self.out_of_range_fraction),
        ]
    }

    /// The SI unit of each metric, in the order of [`Summary::floats`] then
    /// [`Summary::counts`] (empty for fractions and counts).
    pub const UNITS: [(&'static str, &'static str); 16] = [
        ("peak_bit_speed", "rad/s"),
        ("min_bit_speed", "rad/s"),
        ("stick_fraction", ""),
        ("off_bottom_fraction", ""),
        ("peak_lateral", "m"),
        ("rms_top_torque", "N m"),
        ("peak_top_torque", "N m"),
        ("mean_wob_last_half", "N"),
        ("mean_bit_speed_last_half", "rad/s"),
        ("max_table_speed_deviation", "rad/s"),
        ("wall_contact_fraction", ""),
        ("peak_v_c", "V"),
        ("peak_current", "A"),
        ("out_of_range_fraction", ""),
        ("n_impacts", ""),
        ("n_lift_offs", ""),
    ];

    /// The first float metric that is not finite, if any (a run that produced one has
    /// failed, whatever the integrator said).
    pub fn first_non_finite(&self) -> Option<&'static str> {
        self.floats()
            .into_iter()
            .find(|(_, v)| !v.is_finite())
            .map(|(name, _)| name)
    }

    /// A run whose summary has a non-finite metric has failed, whatever the integrator said:
    /// `non_finite` at `t`, the last output time.
    pub fn non_finite_failure(&self, t: f64) -> Option<ModelError> {
        self.first_non_finite()
            .map(|_| ModelError::Solve(crate::integrate::SolveError::NonFinite { t }))
    }

    /// The count metrics by name.
    pub fn counts(&self) -> [(&'static str, usize); 2] {
        [
            ("n_impacts", self.n_impacts),
            ("n_lift_offs", self.n_lift_offs),
        ]
    }
}

/// A summary-only run: the [`Summary`] and counters of [`simulate_formation`](super::simulate_formation), computed
/// while integrating (the same samples on the `output_dt` grid, so the summary is identical),
/// without storing outputs or the event log: memory is independent of the run length.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunSummary {
    /// The summary, as [`Simulation::summary`](super::Simulation::summary).
    pub summary: Summary,
    /// Integrator statistics (zero if the integration failed).
    pub stats: Stats,
    /// F̄ of Eq. 8, N.
    pub f_bar: f64,
    /// Impacts that fell back to the frictionless map.
    pub frictionless_fallbacks: usize,
    /// Events by kind.
    pub counts: EventCounts,
    /// Layer the bit is in at the end (0 for a homogeneous formation).
    pub final_layer: usize,
    /// Last output time reached, s (`t_end` unless the integration failed).
    pub t_reached: f64,
    /// `None` if the run reached `t_end`; otherwise why and when it stopped.
    pub failure: Option<ModelError>,
}

impl RunSummary {
    /// The float columns of a batch result: the summary's floats, `f_bar` and `t_reached`.
    pub fn float_columns(&self) -> [(&'static str, f64); 16] {
        let f = self.summary.floats();
        std::array::from_fn(|i| match i {
            14 => ("f_bar", self.f_bar),
            15 => ("t_reached", self.t_reached),
            _ => f[i],
        })
    }

    /// The integer columns of a batch result: the summary's counts, the event counts, the
    /// final layer and the integrator statistics.
    pub fn count_columns(&self) -> [(&'static str, usize); 10] {
        let [impacts, lift_offs] = self.summary.counts();
        [
            impacts,
            lift_offs,
            ("n_touch_downs", self.counts.touch_downs),
            ("n_contact_mode_changes", self.counts.contact_modes),
            ("final_layer", self.final_layer),
            ("n_rhs", self.stats.n_rhs),
            ("n_accepted", self.stats.n_accepted),
            ("n_rejected", self.stats.n_rejected),
            ("n_events", self.stats.n_events),
            ("frictionless_fallbacks", self.frictionless_fallbacks),
        ]
    }
}

/// The quantities of one output sample that the summary uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// WOB, N.
    pub wob: f64,
    /// Bit speed, rad/s.
    pub bit_speed: f64,
    /// Table speed, rad/s.
    pub table_speed: f64,
    /// Top torque, N m.
    pub top_torque: f64,
    /// Lateral displacement r, m.
    pub lateral_r: f64,
    /// Axial bit displacement x, m.
    pub axial: f64,
    /// Contact-mode code.
    pub contact_mode: u8,
    /// The setpoint ω_d(t), rad/s (the reference of the table-speed deviation).
    pub omega_d: f64,
    /// Motor voltage V_c, V: the voltage the right-hand side used at (t, y).
    pub v_c: f64,
    /// Motor current I, A.
    pub current: f64,
}

/// The summary sample at (t, y) with the motor voltage `v_c` the right-hand side used there,
/// without the full right-hand side: the WOB is Eq. 9 exactly as
/// [`Simulation::signals`](super::Simulation::signals) computes it (same expressions, so
/// bitwise equal).
#[inline]
pub(crate) fn sample(s: &Drillstring, t: f64, y: &State, v_c: f64) -> Sample {
    let m = &s.model;
    let wob = wob_at(m, y, || libm::sin(y[idx::PHI]));
    let omega_d = m.options.setpoints.at(&m.params, t).omega_d;
    Sample {
        omega_d,
        t,
        wob,
        bit_speed: y[idx::PHI_DOT],
        table_speed: y[idx::PHI_RT_DOT],
        top_torque: top_torque(m, y),
        lateral_r: lateral_r(y),
        axial: y[idx::AX],
        contact_mode: s.mode(y).code(),
        v_c,
        current: y[idx::CURRENT],
    }
}

/// The plausible range of the drive state (docs/model.md, "Drive envelope"). The paper gives
/// no ratings of its DC motor, so the envelope is written in terms of the run's own nominal
/// operating point: the open-loop voltage V_o = K_m n ω_d at the largest ω_d of the run, the
/// stall current V_o / R_m (the most a motor draws at its nominal voltage: more needs a
/// voltage beyond V_o across R_m), and 2 V_o. Samples outside it are counted in
/// [`Summary::out_of_range_fraction`]; they are reported, not limited (drive limits are model
/// options of their own).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Envelope {
    /// Largest plausible |I|, A.
    pub current: f64,
    /// Largest plausible |V_c|, V.
    pub v_c: f64,
}

impl Envelope {
    /// The envelope of `m`: at the largest ω_d of its parameters and schedule.
    pub fn of(m: &Model) -> Self {
        let omega_max = m
            .options
            .setpoints
            .omega_d
            .points()
            .map(|(_, w)| w)
            .fold(m.params.omega_d, f64::max);
        let v_open = m.derived.n_k_m * omega_max;
        Self {
            current: v_open / m.params.r_m,
            v_c: 2.0 * v_open,
        }
    }

    /// No envelope (every sample inside).
    pub const NONE: Envelope = Envelope {
        current: f64::INFINITY,
        v_c: f64::INFINITY,
    };

    /// Whether the sample is inside (a NaN is not).
    #[inline]
    fn holds(&self, s: &Sample) -> bool {
        s.current.abs() <= self.current && s.v_c.abs() <= self.v_c
    }
}

/// Top torque k_T (φ_rt − φ), N m.
#[inline]
pub(crate) fn top_torque(m: &Model, y: &State) -> f64 {
    m.derived.k_t * (y[idx::PHI_RT] - y[idx::PHI])
}

/// The [`Summary`] computed one sample at a time (O(1) memory). "Second half" means the
/// samples with index ≥ n/2 of the `n` planned output times (t ≥ t_end/2 on the grid);
/// fractions and the RMS are over the samples reached.
#[derive(Clone, Copy, Debug)]
pub struct SummaryAccumulator {
    half: usize,
    n: usize,
    t_last: f64,
    peak_bit_speed: f64,
    min_bit_speed: f64,
    n_stick: usize,
    n_off_bottom: usize,
    peak_lateral: f64,
    sum_top_torque_sq: f64,
    peak_top_torque: f64,
    sum_wob_last: f64,
    sum_bit_speed_last: f64,
    n_last: usize,
    max_table_dev: f64,
    n_wall: usize,
    peak_v_c: f64,
    peak_current: f64,
    n_out: usize,
    envelope: Envelope,
}

impl SummaryAccumulator {
    /// An empty accumulator for a run with `n_planned` output times, its samples checked
    /// against `envelope`.
    pub fn new(n_planned: usize, envelope: Envelope) -> Self {
        Self {
            half: n_planned / 2,
            n: 0,
            t_last: 0.0,
            peak_bit_speed: f64::NEG_INFINITY,
            min_bit_speed: f64::INFINITY,
            n_stick: 0,
            n_off_bottom: 0,
            peak_lateral: 0.0,
            sum_top_torque_sq: 0.0,
            peak_top_torque: 0.0,
            sum_wob_last: 0.0,
            sum_bit_speed_last: 0.0,
            n_last: 0,
            max_table_dev: 0.0,
            n_wall: 0,
            peak_v_c: 0.0,
            peak_current: 0.0,
            n_out: 0,
            envelope,
        }
    }

    /// The time of the last sample pushed (0 before any), s.
    pub fn t_last(&self) -> f64 {
        self.t_last
    }

    /// Adds one output sample.
    pub fn push(&mut self, s: &Sample) {
        self.t_last = s.t;
        self.peak_bit_speed = self.peak_bit_speed.max(s.bit_speed);
        self.min_bit_speed = self.min_bit_speed.min(s.bit_speed);
        self.n_stick += usize::from(s.bit_speed.abs() < STICK_SPEED);
        self.n_off_bottom += usize::from(s.wob == 0.0);
        self.peak_lateral = self.peak_lateral.max(s.lateral_r);
        self.sum_top_torque_sq += s.top_torque * s.top_torque;
        self.peak_top_torque = self.peak_top_torque.max(s.top_torque.abs());
        if self.n >= self.half {
            self.sum_wob_last += s.wob;
            self.sum_bit_speed_last += s.bit_speed;
            self.n_last += 1;
        }
        self.max_table_dev = self.max_table_dev.max((s.table_speed - s.omega_d).abs());
        self.n_wall += usize::from(s.contact_mode != 0);
        // NaN-propagating maxima: a non-finite voltage or current fails the run.
        self.peak_v_c = nan_max(self.peak_v_c, s.v_c.abs());
        self.peak_current = nan_max(self.peak_current, s.current.abs());
        self.n_out += usize::from(!self.envelope.holds(s));
        self.n += 1;
    }

    /// The summary so far, with the event counts of the run. Means over the second half are
    /// NaN if no sample of the second half was reached (a run that failed early).
    pub fn finish(&self, counts: &EventCounts) -> Summary {
        if self.n == 0 {
            // No sample was reached (a run that failed at once): nothing was measured.
            let nan = f64::NAN;
            return Summary {
                peak_bit_speed: nan,
                min_bit_speed: nan,
                stick_fraction: nan,
                off_bottom_fraction: nan,
                n_impacts: counts.impacts,
                n_lift_offs: counts.lift_offs,
                peak_lateral: nan,
                rms_top_torque: nan,
                peak_top_torque: nan,
                mean_wob_last_half: nan,
                mean_bit_speed_last_half: nan,
                max_table_speed_deviation: nan,
                wall_contact_fraction: nan,
                peak_v_c: nan,
                peak_current: nan,
                out_of_range_fraction: nan,
            };
        }
        let nf = self.n as f64;
        let last = self.n_last as f64;
        Summary {
            peak_bit_speed: self.peak_bit_speed,
            min_bit_speed: self.min_bit_speed,
            stick_fraction: self.n_stick as f64 / nf,
            off_bottom_fraction: self.n_off_bottom as f64 / nf,
            n_impacts: counts.impacts,
            n_lift_offs: counts.lift_offs,
            peak_lateral: self.peak_lateral,
            rms_top_torque: (self.sum_top_torque_sq / nf).sqrt(),
            peak_top_torque: self.peak_top_torque,
            mean_wob_last_half: self.sum_wob_last / last,
            mean_bit_speed_last_half: self.sum_bit_speed_last / last,
            max_table_speed_deviation: self.max_table_dev,
            wall_contact_fraction: self.n_wall as f64 / nf,
            peak_v_c: self.peak_v_c,
            peak_current: self.peak_current,
            out_of_range_fraction: self.n_out as f64 / nf,
        }
    }
}

/// max(a, b) that is NaN if either is.
#[inline]
fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Interpolation, ModelOptions, Params, Schedule};

    #[test]
    fn the_envelope_is_the_stall_current_and_twice_the_open_loop_voltage() {
        let p = Params::table1();
        let m = Model::new(p, ModelOptions::default()).unwrap();
        let e = Envelope::of(&m);
        // docs/model.md, "Drive envelope": 50.1 kA and 1002 V at Table 1.
        let v_open = p.k_m * p.n * p.omega_d;
        assert_eq!(e.current, v_open / p.r_m);
        assert_eq!((e.current / 100.0).round() * 100.0, 50_100.0);
        assert_eq!(e.v_c.round(), 1002.0);
        // A schedule up to a higher speed widens it.
        let mut opts = ModelOptions::default();
        opts.setpoints.omega_d = Schedule::new(
            "omega_d",
            &[(0.0, 2.0), (10.0, 20.0)],
            Interpolation::Linear,
            |x| x > 0.0,
            "> 0",
        )
        .unwrap();
        let fast = Envelope::of(&Model::new(p, opts).unwrap());
        assert_eq!(fast.v_c, 2.0 * p.k_m * p.n * 20.0);
    }
}
