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
}

impl Summary {
    /// The float metrics by name, in declaration order (the one list the bindings export).
    pub fn floats(&self) -> [(&'static str, f64); 11] {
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
        ]
    }

    /// The SI unit of each metric, in the order of [`Summary::floats`] then
    /// [`Summary::counts`] (empty for fractions and counts).
    pub const UNITS: [(&'static str, &'static str); 13] = [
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
    pub fn float_columns(&self) -> [(&'static str, f64); 13] {
        let f = self.summary.floats();
        std::array::from_fn(|i| match i {
            11 => ("f_bar", self.f_bar),
            12 => ("t_reached", self.t_reached),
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
}

/// The summary sample at (t, y) without the full right-hand side: the WOB is Eq. 9 exactly as
/// [`Simulation::signals`] computes it (same expressions, so bitwise equal).
#[inline]
pub(crate) fn sample(s: &Drillstring, t: f64, y: &State) -> Sample {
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
}

impl SummaryAccumulator {
    /// An empty accumulator for a run with `n_planned` output times.
    pub fn new(n_planned: usize) -> Self {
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
        }
    }
}
