//! Observer-based state feedback inside the integration loop: Eq. 21 applied to the estimate of
//! a Luenberger observer (a steady-state Kalman filter, designed in the core by
//! [`ObserverController::design`], [`design`]; Python's scipy `design_observer` is its
//! independent check) that sees surface measurements only.
//!
//! The observer state is that of the reduced model (Eqs. 18–20) augmented with the load torque
//! on the bit ([`zidx`]):
//!
//! ```text
//! ẑ = (φ − φ_rt, φ_rt − ω_d t, φ̇_rt − ω_d, φ̇ − ω_d, I, τ)
//! ```
//!
//! and the measurements, computed from the true state, are ([`meas`]):
//!
//! ```text
//! y = (φ_rt − ω_d t, φ̇_rt − ω_d, I, k_T (φ_rt − φ))
//! ```
//!
//! (table angle and speed deviations, motor current, top torque). The observer and the law are
//!
//! ```text
//! ẑ' = A ẑ + B u + w + L (y − C ẑ) + r(t),     u = V_c − K_m n ω_d = −K · ẑ\[:5\],
//! V_c = K_m n ω_d − K_1 ẑ_1 − K_2 ẑ_2 − K_3 ẑ_3 − K_4 ẑ_4 − K_5 ẑ_5
//! ```
//!
//! **Reference frame** ([`reference_term`]): every deviation is taken from the setpoint of the
//! same instant, ω_d(t) and ∫ω_d of the `[setpoint]` schedule (constant: the parameters' ω_d).
//! With a time-varying ω_d the deviations φ̇_rt − ω_d and φ̇ − ω_d change by −ω̇_d, and the
//! table damping −c_rt ω_d / J_d of w with ω_d; A, B, C, L and w are designed at the
//! parameters' ω_d, so the run adds
//! r(t) = −ω̇_d(t) (e₃ + e₄) − c_rt (ω_d(t) − ω_d) / J_d e₃ (zero for a constant ω_d).
//!
//! with the Eq. 21 gains K. [`ObservedDrillstring`] integrates the 11 model states and the
//! [`N_OBS`] observer states together (`System<17>`); it delegates the events and jumps of the
//! hybrid model to [`Drillstring`] on the first 11 components. The observer states are the
//! controller's memory and do not jump at impacts.
//!
//! **Start of the observer** ([`ObserverStart`]): by default the observer has been running
//! while the string turned off bottom and has converged to that steady state, so ẑ(0) holds the
//! true initial deviations from the setpoint of t = 0 (the wind-up −c_v ω_d(0) / k_T, the table
//! angle, zero speed errors, the off-bottom current) and τ(0) = c_v ω_d(0), the off-bottom load; the torque on bit that appears
//! when the bit is put on bottom at t = 0 is unknown to it. [`ObserverStart::Zero`] starts from
//! ẑ = 0 instead (a cold start), [`ObserverStart::Given`] from any vector.

use std::collections::VecDeque;

use nalgebra::{SMatrix, SVector};
use thiserror::Error;

use crate::integrate::{self, Direction, Jump, Stats, System};

pub mod design;
mod riccati;

use super::contact::WallContact;
use super::drive::{ControlError, SampledLaw};
use super::hybrid::Drillstring;
use super::outputs::{output_times, Simulation};
use super::rhs::accelerations;
use super::sensor::{check_depth, Measurement, Sensors, Timing};
use super::simulate::{run_full, run_summary};
use super::simulator::Drive;
use super::state::{idx, State};
use super::summary::{sample, Envelope, RunSummary, Sample, SummaryAccumulator};
use super::{Controller, Formation, Model, ModelError, ModelOptions, Params};
use crate::config::budget::{self, Keys};

/// Number of model states (the first components of [`ObservedState`]).
pub const N_MODEL: usize = 11;
/// Number of observer states ẑ (reduced model of Eqs. 18–20 plus the load torque).
pub const N_OBS: usize = 6;
/// Number of measurements y.
pub const N_MEAS: usize = 4;
/// Dimension of the integrated state: model states, then observer states.
pub const N_OBSERVED: usize = N_MODEL + N_OBS;

/// Model states followed by the observer state ẑ.
pub type ObservedState = SVector<f64, N_OBSERVED>;
/// An observer state ẑ.
pub type ObserverVector = SVector<f64, N_OBS>;
/// A measurement vector y.
pub type Measurements = SVector<f64, N_MEAS>;

/// Indices into the observer state ẑ.
pub mod zidx {
    /// Twist φ − φ_rt, rad.
    pub const TWIST: usize = 0;
    /// Table angle deviation φ_rt − ω_d t (the integral state), rad.
    pub const TABLE_ANGLE: usize = 1;
    /// Table speed deviation φ̇_rt − ω_d, rad/s.
    pub const TABLE_SPEED: usize = 2;
    /// Bit speed deviation φ̇ − ω_d, rad/s.
    pub const BIT_SPEED: usize = 3;
    /// Motor current I, A.
    pub const CURRENT: usize = 4;
    /// Load torque on the bit τ (TOB plus the viscous torque), N m.
    pub const LOAD_TORQUE: usize = 5;
}

/// Indices into the measurement vector y (the rows of C).
pub mod meas {
    /// Table angle deviation φ_rt − ω_d t, rad.
    pub const TABLE_ANGLE: usize = 0;
    /// Table speed deviation φ̇_rt − ω_d, rad/s.
    pub const TABLE_SPEED: usize = 1;
    /// Motor current I, A.
    pub const CURRENT: usize = 2;
    /// Top torque k_T (φ_rt − φ), N m.
    pub const TOP_TORQUE: usize = 3;
}

/// A rejected observer matrix.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum ObserverError {
    /// Wrong shape; `found` is written like a numpy shape, e.g. `(5, 5)` or `(6,)`.
    #[error("observer.{name}: expected {expected} but found {found}")]
    Shape {
        /// Matrix name (`A`, `B`, `C`, `L`, `w`, `z0`).
        name: &'static str,
        /// The accepted shape(s).
        expected: String,
        /// The shape given.
        found: String,
    },
    /// A non-finite entry.
    #[error("observer.{name}[{index}] = {value}: must be finite")]
    NonFinite {
        /// Matrix name.
        name: &'static str,
        /// Position of the entry, `i, j` (or `i` for a vector).
        index: String,
        /// The rejected value.
        value: f64,
    },
    /// The observer gain of `controller.kind = "lqr_observer"` cannot be designed
    /// ([`ObserverController::design`]).
    #[error(
        "controller.kind = \"lqr_observer\": the observer gain cannot be designed for \
         controller.period = {period} s: {reason}"
    )]
    Design {
        /// The sample period designed for, s (0: the continuous observer).
        period: f64,
        /// Why: no stabilising Riccati solution, a singular matrix, a non-finite result.
        reason: String,
    },
}

impl ObserverError {
    /// Name of the rejected matrix (`A`, `B`, `C`, `L`, `w`, `z0`); `L` for a failed design.
    pub fn name(&self) -> &'static str {
        match self {
            ObserverError::Shape { name, .. } | ObserverError::NonFinite { name, .. } => name,
            ObserverError::Design { .. } => "L",
        }
    }
}

/// Writes a shape like numpy does: `(6, 6)`, `(6,)`, `()`.
pub fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => {
            let parts: Vec<String> = shape.iter().map(|n| n.to_string()).collect();
            format!("({})", parts.join(", "))
        }
    }
}

/// An `R × C` matrix from row-major data of the given shape. For `C = 1` both `(R,)` and
/// `(R, 1)` are accepted. Entries must be finite.
pub fn matrix_from_row_major<const R: usize, const C: usize>(
    name: &'static str,
    shape: &[usize],
    data: &[f64],
) -> Result<SMatrix<f64, R, C>, ObserverError> {
    let ok = shape == [R, C] || (C == 1 && shape == [R]);
    if !ok || data.len() != R * C {
        let expected = if C == 1 {
            format!("({R},) or ({R}, 1)")
        } else {
            format!("({R}, {C})")
        };
        return Err(ObserverError::Shape {
            name,
            expected,
            found: shape_str(shape),
        });
    }
    let m = SMatrix::<f64, R, C>::from_row_slice(data);
    check_finite(name, &m)?;
    Ok(m)
}

fn check_finite<const R: usize, const C: usize>(
    name: &'static str,
    m: &SMatrix<f64, R, C>,
) -> Result<(), ObserverError> {
    for i in 0..R {
        for j in 0..C {
            let value = m[(i, j)];
            if !value.is_finite() {
                let index = if C == 1 {
                    i.to_string()
                } else {
                    format!("{i}, {j}")
                };
                return Err(ObserverError::NonFinite { name, index, value });
            }
        }
    }
    Ok(())
}

/// Initial observer state ẑ(0) (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum ObserverStart {
    /// The off-bottom steady state the observer has converged to before t = 0: ẑ_1..ẑ_5 the
    /// true initial deviations, τ = c_v ω_d. The default.
    #[default]
    OffBottom,
    /// ẑ = 0 (cold start).
    Zero,
    /// A given ẑ(0).
    Given(ObserverVector),
}

/// Gain names as configuration keys, for error messages.
const GAIN_KEYS: [&str; 5] = [
    "controller.k1",
    "controller.k2",
    "controller.k3",
    "controller.k4",
    "controller.k5",
];

/// The observer matrices and the Eq. 21 gains acting on its estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObserverController {
    /// Observer model matrix A (6 × 6).
    pub a: SMatrix<f64, N_OBS, N_OBS>,
    /// Input vector B (6), input u = V_c − K_m n ω_d.
    pub b: ObserverVector,
    /// Measurement matrix C (4 × 6), rows in the order of [`meas`].
    pub c: SMatrix<f64, N_MEAS, N_OBS>,
    /// Observer gain L (6 × 4).
    pub l: SMatrix<f64, N_OBS, N_MEAS>,
    /// Constant term w (6) of the observer model.
    pub w: ObserverVector,
    /// Eq. 21 gains K_1..K_5 applied to ẑ_1..ẑ_5.
    pub k: [f64; 5],
    /// Initial observer state.
    pub start: ObserverStart,
    /// The sample period L was designed for, s: 0 for the gain of the continuous observer
    /// above (run sampled, it is discretized with L inside, [`SampledObserver`]); T > 0 for the
    /// gain of the discrete prediction estimator of the zero-order-hold model at T
    /// (`drillstring.observer.design_observer(period=T)`), which runs only sampled at that T.
    pub design_period: f64,
}

impl ObserverController {
    /// Checks that every matrix entry, gain and a given start vector is finite.
    pub fn validate(&self) -> Result<(), ModelError> {
        check_finite("A", &self.a)?;
        check_finite("B", &self.b)?;
        check_finite("C", &self.c)?;
        check_finite("L", &self.l)?;
        check_finite("w", &self.w)?;
        if let ObserverStart::Given(z0) = &self.start {
            check_finite("z0", z0)?;
        }
        if !(self.design_period.is_finite() && self.design_period >= 0.0) {
            return Err(ModelError::InvalidOption {
                field: "observer.period",
                value: self.design_period,
                allowed: ">= 0 and finite (s; 0 = a continuous gain)",
            });
        }
        for (field, &value) in GAIN_KEYS.iter().zip(&self.k) {
            if !value.is_finite() {
                return Err(ModelError::InvalidOption {
                    field,
                    value,
                    allowed: "finite",
                });
            }
        }
        Ok(())
    }

    /// Controller input u = V_c − K_m n ω_d = −K · ẑ\[:5\].
    #[inline]
    pub fn input(&self, z: &ObserverVector) -> f64 {
        -(0..5).map(|i| self.k[i] * z[i]).sum::<f64>()
    }

    /// Observer derivative ẑ' = A ẑ + B u + w + L (y − C ẑ).
    #[inline]
    pub fn derivative(&self, z: &ObserverVector, u: f64, y: &Measurements) -> ObserverVector {
        self.a * z + self.b * u + self.w + self.l * (y - self.c * z)
    }
}

/// The measurements of [`meas`] from the true (internal) model state at time `t`, as
/// deviations from the setpoint of `t` (ω_d(t), ∫ω_d).
#[inline]
pub fn measurements(model: &Model, t: f64, x: &State) -> Measurements {
    let sp = model.options.setpoints.at(&model.params, t);
    Measurements::new(
        x[idx::PHI_RT] - sp.angle,
        x[idx::PHI_RT_DOT] - sp.omega_d,
        x[idx::CURRENT],
        model.derived.k_t * (x[idx::PHI_RT] - x[idx::PHI]),
    )
}

/// The true value of ẑ at (t, x) in the observer's convention: the deviations of the reduced
/// model from the setpoint of `t` and τ = T + c_v ω_d(t) (TOB of Eq. 11 plus the viscous
/// torque at ω_d; the drag, elastic and wall moments of Eq. 3 are not part of it). For
/// comparing the estimate with the truth.
pub fn reduced_state(model: &Model, t: f64, x: &State) -> ObserverVector {
    let sp = model.options.setpoints.at(&model.params, t);
    let tob = accelerations(model, t, x, 0.0, WallContact::Free)
        .forces
        .tob;
    ObserverVector::new(
        x[idx::PHI] - x[idx::PHI_RT],
        x[idx::PHI_RT] - sp.angle,
        x[idx::PHI_RT_DOT] - sp.omega_d,
        x[idx::PHI_DOT] - sp.omega_d,
        x[idx::CURRENT],
        tob + model.derived.c_v * sp.omega_d,
    )
}

/// The term r the reference adds to the observer model at a setpoint ω_d of rate ω̇_d
/// (module documentation): r = −ω̇_d (e₃ + e₄) − c_rt (ω_d − ω_d⁰) / J_d e₃, with ω_d⁰ the
/// parameters' ω_d at which w is designed. Zero for a constant ω_d = ω_d⁰.
#[inline]
pub fn reference_term(model: &Model, omega_d: f64, rate: f64) -> ObserverVector {
    let p = &model.params;
    let mut r = ObserverVector::zeros();
    r[zidx::TABLE_SPEED] = -rate - p.c_rt * (omega_d - p.omega_d) / model.derived.j_drive;
    r[zidx::BIT_SPEED] = -rate;
    r
}

/// The drillstring with the observer-based controller: `System<17>` (model, then ẑ).
#[derive(Clone, Debug)]
pub struct ObservedDrillstring {
    /// The hybrid model (its own controller is not used).
    pub inner: Drillstring,
    /// Observer and gains.
    pub observer: ObserverController,
}

impl ObservedDrillstring {
    /// Wraps `model`; the voltage law is the observer's, `model.options.controller` is unused.
    pub fn new(model: Model, observer: ObserverController) -> Self {
        Self::wrap(Drillstring::new(model), observer)
    }

    /// Wraps a hybrid system (e.g. one of [`Drillstring::with_formation`]); its controller is
    /// unused.
    pub fn wrap(inner: Drillstring, observer: ObserverController) -> Self {
        Self { inner, observer }
    }

    /// The model part of `y`.
    #[inline]
    pub fn model_state(y: &ObservedState) -> State {
        y.fixed_rows::<N_MODEL>(0).into_owned()
    }

    /// The observer part ẑ of `y`.
    #[inline]
    pub fn estimate(y: &ObservedState) -> ObserverVector {
        y.fixed_rows::<N_OBS>(N_MODEL).into_owned()
    }

    /// ω_d(t), rad/s.
    #[inline]
    pub fn omega_d(&self, t: f64) -> f64 {
        let m = &self.inner.model;
        m.options.setpoints.at(&m.params, t).omega_d
    }

    /// Motor voltage V_c = K_m n ω_d(t) − K · ẑ\[:5\], V.
    #[inline]
    pub fn voltage(&self, t: f64, z: &ObserverVector) -> f64 {
        self.inner.model.derived.n_k_m * self.omega_d(t) + self.observer.input(z)
    }

    /// ẑ(0) for the model's initial state (see [`ObserverStart`]).
    pub fn initial_estimate(&self) -> ObserverVector {
        let m = &self.inner.model;
        match self.observer.start {
            ObserverStart::OffBottom => {
                // The true deviations without the torque on bit (not yet seen at t = 0).
                let mut z = reduced_state(m, 0.0, &m.initial_state());
                z[zidx::LOAD_TORQUE] = m.derived.c_v * self.omega_d(0.0);
                z
            }
            ObserverStart::Zero => ObserverVector::zeros(),
            ObserverStart::Given(z) => z,
        }
    }

    /// The initial integrated state: the model's initial state, then ẑ(0).
    pub fn initial_state(&self) -> ObservedState {
        let mut y = ObservedState::zeros();
        y.fixed_rows_mut::<N_MODEL>(0)
            .copy_from(&self.inner.model.initial_state());
        y.fixed_rows_mut::<N_OBS>(N_MODEL)
            .copy_from(&self.initial_estimate());
        y
    }
}

impl System<N_OBSERVED> for ObservedDrillstring {
    #[inline]
    fn rhs(&self, t: f64, y: &ObservedState, dy: &mut ObservedState) {
        let x = Self::model_state(y);
        let z = Self::estimate(y);
        let u = self.observer.input(&z);
        let m = &self.inner.model;
        let setpoints = &m.options.setpoints;
        let omega_d = setpoints.at(&m.params, t).omega_d;
        let dx = accelerations(
            m,
            t,
            &x,
            m.derived.n_k_m * omega_d + u,
            self.inner.contact(),
        )
        .dy;
        let mut dz = self.observer.derivative(&z, u, &measurements(m, t, &x));
        if !setpoints.omega_d.is_empty() {
            dz += reference_term(m, omega_d, setpoints.omega_d.rate(t));
        }
        dy.fixed_rows_mut::<N_MODEL>(0).copy_from(&dx);
        dy.fixed_rows_mut::<N_OBS>(N_MODEL).copy_from(&dz);
    }

    fn n_events(&self) -> usize {
        self.inner.n_events()
    }

    fn events(&self, t: f64, y: &ObservedState, g: &mut [f64]) {
        self.inner.events(t, &Self::model_state(y), g);
    }

    fn direction(&self, i: usize) -> Direction {
        self.inner.direction(i)
    }

    fn jump(&mut self, i: usize, t: f64, y: &mut ObservedState) -> Jump {
        // Wall and bit events act on the model states only; the estimate is continuous.
        let mut x = Self::model_state(y);
        let jump = self.inner.jump(i, t, &mut x);
        y.fixed_rows_mut::<N_MODEL>(0).copy_from(&x);
        jump
    }
}

/// The observer-based LQR as a sampled-data law with sample period T. With a continuous gain
/// (`design_period = 0`) the observer of [`ObserverController`] is discretized exactly for a
/// zero-order hold of its inputs (u and the measurements held over the sample),
///
/// ```text
/// ẑ_{k+1} = Φ ẑ_k + Γ (B u_k + w + L y_k),   Φ = e^{F T},  Γ = ∫_0^T e^{F s} ds,  F = A − L C;
/// ```
///
/// with a gain designed for T (`design_period = T`) it is the discrete prediction estimator
/// of the zero-order-hold model,
///
/// ```text
/// ẑ_{k+1} = Φ ẑ_k + Γ (B u_k + w) + L (y_k − C ẑ_k),   Φ = e^{A T},  Γ = ∫_0^T e^{A s} ds;
/// ```
///
/// both with u_k = −K · ẑ_k\[:5\] and V_c = K_m n ω_d(t_k) + u_k (the measurement of sample k
/// acts from sample k + 1 on). Φ and Γ are one exponential of the block matrix
/// [[F T, I T], [0, 0]] (F = A for the discrete gain). The measurements are what the
/// sensors report (`Measurement`), as deviations from the setpoint: y = (φ_rt − ∫ω_d,
/// φ̇_rt − ω_d, I, top torque).
///
/// Delayed measurements are deviations from the reference of the sample they were taken at.
/// With the discrete gain a delay of d samples (the smallest of the four signals') is
/// compensated: the measurement of sample k − d updates the estimate of sample k − d, which
/// is predicted forward over the inputs since, ẑ_k = Φ^{d−1} ẑ_{k−d+1} + Σ Φ^i Γ (B u + w).
#[derive(Clone, Debug)]
pub struct SampledObserver {
    observer: ObserverController,
    phi: SMatrix<f64, N_OBS, N_OBS>,
    gamma: SMatrix<f64, N_OBS, N_OBS>,
    z: ObserverVector,
    period: f64,
    n_k_m: f64,
    /// The plant's model, for the reference term r ([`reference_term`]).
    model: Model,
    /// Whether ω_d follows a schedule (else r = 0).
    scheduled: bool,
    /// ω_d + ẑ_4 at the last sample, rad/s.
    estimate: Option<f64>,
    /// Whether L is the discrete gain (`design_period = period`).
    discrete: bool,
    /// Period and delay of the four observed signals in samples (from the sensors).
    timing: [Timing; N_MEAS],
    /// The delay d compensated by prediction, samples (discrete gain only; else 0).
    delay: usize,
    /// (∫ω_d, ω_d) of the last samples, a ring buffer by sample index: the references of the
    /// delayed measurements.
    reference: Vec<(f64, f64)>,
    /// The inputs u of the samples after the one `z` refers to (at most `delay`).
    inputs: VecDeque<f64>,
    /// Samples taken so far.
    k: usize,
}

/// Relative distance within which a sample period is the observer's design period.
const SAME_PERIOD: f64 = 1e-9;

impl SampledObserver {
    /// The law for `model` (its ẑ(0) by [`ObserverStart`]) sampled every `period` seconds on
    /// what `sensors` report (their delays and periods are whole multiples of `period`).
    pub fn new(
        observer: ObserverController,
        period: f64,
        model: &Model,
        sensors: &Sensors,
    ) -> Result<Self, ModelError> {
        observer.validate()?;
        if !(period.is_finite() && period > 0.0) {
            return Err(ModelError::InvalidOption {
                field: "controller.period",
                value: period,
                allowed: "> 0 and finite for a sampled law",
            });
        }
        let discrete = observer.design_period > 0.0;
        if discrete && (observer.design_period - period).abs() > SAME_PERIOD * period {
            return Err(ModelError::InvalidOption {
                field: "controller.period",
                value: period,
                allowed: "the sample period the observer gain was designed for \
                          (observer.period)",
            });
        }
        let f = if discrete {
            observer.a
        } else {
            observer.a - observer.l * observer.c
        };
        let mut block = SMatrix::<f64, 12, 12>::zeros();
        block
            .fixed_view_mut::<N_OBS, N_OBS>(0, 0)
            .copy_from(&(f * period));
        block
            .fixed_view_mut::<N_OBS, N_OBS>(0, N_OBS)
            .copy_from(&(SMatrix::<f64, N_OBS, N_OBS>::identity() * period));
        let e = block.exp();
        let z = ObservedDrillstring::new(*model, observer).initial_estimate();
        // The sensors' signals begin with the four observed ones, in the order of `meas`.
        let timing: [Timing; N_MEAS] =
            std::array::from_fn(|i| Timing::of(&sensors.signals[i], period));
        let delay = if discrete {
            timing.iter().map(|t| t.lag).min().unwrap_or(0)
        } else {
            0
        };
        // The buffers below are sized from the period and the sensors: budgeted first.
        let keys = Keys {
            period: "controller.period",
            ..Keys::OPTIONS
        };
        let o = &model.options;
        budget::check_period(period, o.t_end, o.max_steps, &keys)?;
        check_depth(&timing, sensors, period)?;
        let depth = timing.iter().map(Timing::depth).max().unwrap_or(1);
        Ok(Self {
            observer,
            phi: e.fixed_view::<N_OBS, N_OBS>(0, 0).into_owned(),
            gamma: e.fixed_view::<N_OBS, N_OBS>(0, N_OBS).into_owned(),
            z,
            period,
            n_k_m: model.derived.n_k_m,
            model: *model,
            scheduled: !model.options.setpoints.omega_d.is_empty(),
            estimate: None,
            discrete,
            timing,
            delay,
            reference: vec![(0.0, 0.0); depth],
            inputs: VecDeque::with_capacity(delay + 1),
            k: 0,
        })
    }

    /// The observer's state: the prior estimate ẑ of sample k − d, where k is the next sample
    /// and d the compensated delay (`delay_samples`).
    pub fn estimate(&self) -> &ObserverVector {
        &self.z
    }

    /// The reference term r ([`reference_term`]) over the interval from sample j to j + 1: at
    /// ω_d(t_j) with the secant rate (ω_d(t_{j+1}) − ω_d(t_j)) / T, exact on a linear piece of
    /// the schedule. Both samples must have been taken.
    fn reference(&self, j: usize) -> ObserverVector {
        let depth = self.reference.len();
        let (now, next) = (
            self.reference[j % depth].1,
            self.reference[(j + 1) % depth].1,
        );
        reference_term(&self.model, now, (next - now) / self.period)
    }

    /// w + r over the interval from sample j to j + 1 (w alone for a constant ω_d).
    fn drift(&self, j: usize) -> ObserverVector {
        if self.scheduled {
            self.observer.w + self.reference(j)
        } else {
            self.observer.w
        }
    }

    /// The delay d the observer compensates, in samples: with a gain designed for the sample
    /// period, the smallest delay of the four observed signals (the measurement of sample
    /// k − d updates the estimate of sample k − d, which is then predicted forward over the
    /// inputs since); 0 with a continuous gain.
    pub fn delay_samples(&self) -> usize {
        self.delay
    }
}

impl SampledLaw for SampledObserver {
    fn period(&self) -> f64 {
        self.period
    }

    fn sample(&mut self, m: &Measurement) -> Result<f64, ControlError> {
        let sp = &m.setpoint;
        let k = self.k;
        self.k += 1;
        let depth = self.reference.len();
        self.reference[k % depth] = (sp.angle, sp.omega_d);
        // Each measurement is a deviation from the reference of the sample it was taken at
        // (the sensor bank's rule, `Timing::taken`).
        let taken = |i: usize| self.reference[self.timing[i].taken(k) % depth];
        let y = Measurements::new(
            m.table_angle - taken(meas::TABLE_ANGLE).0,
            m.table_speed - taken(meas::TABLE_SPEED).1,
            m.current,
            m.top_torque,
        );
        let o = &self.observer;
        let u = if self.delay == 0 {
            // The prediction made at sample k − 1 did not know ω_d(t_k) yet.
            if self.scheduled && k > 0 {
                self.z += self.gamma * self.reference(k - 1);
            }
            let u = o.input(&self.z);
            self.estimate = Some(sp.omega_d + self.z[zidx::BIT_SPEED]);
            self.z = if self.discrete {
                self.phi * self.z + self.gamma * (o.b * u + o.w) + o.l * (y - o.c * self.z)
            } else {
                self.phi * self.z + self.gamma * (o.b * u + o.w + o.l * y)
            };
            u
        } else {
            // The measurement of sample k − d updates the estimate of that sample (before
            // sample d there is none), which is then predicted forward to sample k.
            let d = self.delay;
            if k >= d {
                let u_then = self.inputs.pop_front().unwrap_or(0.0);
                let w = self.drift(k - d);
                let o = &self.observer;
                self.z =
                    self.phi * self.z + self.gamma * (o.b * u_then + w) + o.l * (y - o.c * self.z);
            }
            // The inputs left are those of the samples from `first` on.
            let first = if k >= d { k + 1 - d } else { 0 };
            let mut now = self.z;
            for (i, &u_since) in self.inputs.iter().enumerate() {
                let w = self.drift(first + i);
                now = self.phi * now + self.gamma * (self.observer.b * u_since + w);
            }
            let u = self.observer.input(&now);
            self.estimate = Some(sp.omega_d + now[zidx::BIT_SPEED]);
            self.inputs.push_back(u);
            u
        };
        Ok(self.n_k_m * sp.omega_d + u)
    }

    fn bit_speed_estimate(&self) -> Option<f64> {
        self.estimate
    }
}

/// Runs the model under the observer-based controller.
///
/// Like [`super::simulate()`] (same validation, initial state, outputs and failure reporting),
/// with the motor voltage V_c = K_m n ω_d − K · ẑ\[:5\] from the observer instead of
/// `opts.controller` (which is ignored). `Signals::v_c` is the applied voltage and
/// `Signals::bit_speed_estimate` the estimated bit speed ω_d + ẑ_4.
pub fn simulate_observed(
    params: &Params,
    opts: &ModelOptions,
    observer: &ObserverController,
) -> Result<Simulation, ModelError> {
    simulate_observed_formation(params, opts, &Formation::Homogeneous, observer)
}

/// [`simulate_observed`] drilling `formation` (as [`super::simulate_formation`]). With
/// `opts.controller_period > 0` the observer runs sampled ([`SampledObserver`]) on what
/// `opts.sensors` report; `bit_speed_estimate` is then the estimate of the last sample.
pub fn simulate_observed_formation(
    params: &Params,
    opts: &ModelOptions,
    formation: &Formation,
    observer: &ObserverController,
) -> Result<Simulation, ModelError> {
    let opts = observer_options(opts, observer)?;
    if opts.controller_period > 0.0 {
        let drive = sampled_drive(params, &opts, formation, observer)?;
        return run_full(params, &opts, formation, drive);
    }
    let inner = Drillstring::with_formation(params, &opts, formation)?;
    let times = output_times(opts.t_end, opts.output_dt);
    let mut sim = Simulation::with_capacity(times.len(), inner.model.f_bar);
    let (sys, acc, result) = run_continuous(inner, observer, &times, &mut |s, t, y| {
        let z = ObservedDrillstring::estimate(y);
        let x = ObservedDrillstring::model_state(y);
        let estimate = s.omega_d(t) + z[zidx::BIT_SPEED];
        let out = sample(&s.inner, t, &x, s.voltage(t, &z));
        sim.record_estimated(&s.inner, &x, &out, estimate);
        out
    });
    match result {
        Ok(stats) => sim.stats = stats,
        Err(e) => sim.failure = Some(ModelError::Solve(e)),
    }
    sim.events = sys.inner.log;
    sim.frictionless_fallbacks = sys.inner.frictionless_fallbacks;
    sim.summary = acc.finish(&sys.inner.counts);
    sim.failure = sim
        .failure
        .or_else(|| sim.summary.non_finite_failure(acc.t_last()));
    Ok(sim)
}

/// [`simulate_observed_formation`] keeping only the summary, every summary sample handed to
/// `on_sample` (the batch engine's `lqr_observer`).
pub fn simulate_observed_summary(
    params: &Params,
    opts: &ModelOptions,
    formation: &Formation,
    observer: &ObserverController,
    on_sample: &mut dyn FnMut(usize, &Sample),
) -> Result<RunSummary, ModelError> {
    let opts = observer_options(opts, observer)?;
    if opts.controller_period > 0.0 {
        let drive = sampled_drive(params, &opts, formation, observer)?;
        return run_summary(params, &opts, formation, drive, on_sample);
    }
    let mut inner = Drillstring::with_formation(params, &opts, formation)?;
    inner.keep_log = false;
    let times = output_times(opts.t_end, opts.output_dt);
    let mut index = 0;
    let (sys, acc, result) = run_continuous(inner, observer, &times, &mut |s, t, y| {
        let z = ObservedDrillstring::estimate(y);
        let x = sample(
            &s.inner,
            t,
            &ObservedDrillstring::model_state(y),
            s.voltage(t, &z),
        );
        on_sample(index, &x);
        index += 1;
        x
    });
    let summary = acc.finish(&sys.inner.counts);
    let (stats, failure) = match result {
        Ok(stats) => match summary.non_finite_failure(acc.t_last()) {
            None => (stats, None),
            failure => (Stats::default(), failure),
        },
        Err(e) => (Stats::default(), Some(ModelError::Solve(e))),
    };
    Ok(RunSummary {
        stats,
        summary,
        f_bar: sys.inner.model.f_bar,
        frictionless_fallbacks: sys.inner.frictionless_fallbacks,
        counts: sys.inner.counts,
        final_layer: sys.inner.layer,
        t_reached: acc.t_last(),
        failure,
    })
}

/// The options of an observer run: checked observer, the drive's own law unused.
fn observer_options(
    opts: &ModelOptions,
    observer: &ObserverController,
) -> Result<ModelOptions, ModelError> {
    observer.validate()?;
    if observer.design_period > 0.0 && opts.controller_period == 0.0 {
        return Err(ModelError::InvalidOption {
            field: "controller.period",
            value: 0.0,
            allowed: "the sample period the observer gain was designed for (observer.period); \
                      a discrete gain does not run continuous",
        });
    }
    Ok(ModelOptions {
        controller: Controller::OpenLoop,
        ..*opts
    })
}

/// The observer-based LQR sampled every `opts.controller_period` (> 0) on the measurements of
/// `opts.sensors`, as the options and the drive of a [`Simulator`](super::Simulator): the
/// options' voltage law is the open loop (the observer's law replaces it). The continuous
/// observer (`controller_period = 0`) is a 17-state system and runs only in
/// [`simulate_observed_formation`] and [`simulate_observed_summary`].
pub fn sampled_observer_drive(
    params: &Params,
    opts: &ModelOptions,
    formation: &Formation,
    observer: &ObserverController,
) -> Result<(ModelOptions, Drive), ModelError> {
    if opts.controller_period.is_nan() || opts.controller_period <= 0.0 {
        return Err(ModelError::InvalidOption {
            field: "controller.period",
            value: opts.controller_period,
            allowed: "> 0 for the observer-based LQR in a Simulator (the continuous observer \
                      runs in simulate)",
        });
    }
    let opts = observer_options(opts, observer)?;
    let drive = sampled_drive(params, &opts, formation, observer)?;
    Ok((opts, drive))
}

/// The sampled observer of a run with `opts.controller_period > 0`.
fn sampled_drive(
    params: &Params,
    opts: &ModelOptions,
    formation: &Formation,
    observer: &ObserverController,
) -> Result<Drive, ModelError> {
    let model = Drillstring::with_formation(params, opts, formation)?.model;
    let law = SampledObserver::new(*observer, opts.controller_period, &model, &opts.sensors)?;
    Ok(Drive::Sampled {
        law: Box::new(law),
        sensors: opts.sensors,
    })
}

/// Relative distance within which a schedule kink is the end of the run (as in `Simulator`).
const SAME_INSTANT: f64 = 1e-12;

/// Integrates the continuous observer loop over `times`; `out` records each output sample and
/// returns the summary sample. The integration stops at every kink of a setpoint schedule
/// (logged as the event `setpoint`) and resumes with a fresh derivative, as `Simulator` runs
/// do, so no step straddles a corner of ω_d(t) or F_0(t); without a schedule it is one
/// integration over the run.
fn run_continuous(
    inner: Drillstring,
    observer: &ObserverController,
    times: &[f64],
    out: &mut dyn FnMut(&ObservedDrillstring, f64, &ObservedState) -> Sample,
) -> (
    ObservedDrillstring,
    SummaryAccumulator,
    Result<Stats, integrate::SolveError>,
) {
    let opts = inner.model.options;
    let mut sys = ObservedDrillstring::wrap(inner, *observer);
    let y0 = sys.initial_state();
    let iopts = opts.integrator_options::<N_OBSERVED>();
    let mut acc = SummaryAccumulator::new(times.len(), Envelope::of(&sys.inner.model));
    let mut record = |s: &ObservedDrillstring, t, y: &ObservedState| acc.push(&out(s, t, y));
    let result = integrate_piecewise(&mut sys, y0, opts.t_end, times, iopts, &mut record);
    (sys, acc, result)
}

/// [`run_continuous`]'s integration from t = 0 to `t_end`, one piece per schedule kink.
fn integrate_piecewise(
    sys: &mut ObservedDrillstring,
    y0: ObservedState,
    t_end: f64,
    times: &[f64],
    iopts: integrate::Options<N_OBSERVED>,
    out: &mut dyn FnMut(&ObservedDrillstring, f64, &ObservedState),
) -> Result<Stats, integrate::SolveError> {
    if !(t_end.is_finite() && t_end > 0.0) {
        iopts.validate()?;
        return Err(integrate::SolveError::InvalidTimeSpan { t0: 0.0, t_end });
    }
    let mut run = integrate::Integrator::new(sys, 0.0, y0, iopts)?;
    let eps = SAME_INSTANT * t_end.max(1.0);
    let mut next = 0;
    while run.t() < t_end {
        let setpoints = &sys.inner.model.options.setpoints;
        let kink = setpoints
            .next_kink(run.t() + eps)
            .filter(|&k| k < t_end - eps);
        let stop = kink.unwrap_or(t_end);
        let last = next + times[next..].partition_point(|&t| t <= stop);
        let termination = run.advance_to(sys, stop, &times[next..last], out)?;
        next = last;
        if matches!(termination, integrate::Termination::Stopped { .. }) {
            break;
        }
        if kink.is_some() {
            sys.inner.note_setpoint(stop);
            run.refresh(sys)?;
        }
    }
    Ok(run.stats())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_are_checked_with_numpy_style_messages() {
        let e = matrix_from_row_major::<6, 6>("A", &[5, 5], &[0.0; 25]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "observer.A: expected (6, 6) but found (5, 5)"
        );
        let e = matrix_from_row_major::<6, 1>("B", &[6, 2], &[0.0; 12]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "observer.B: expected (6,) or (6, 1) but found (6, 2)"
        );
        assert!(matrix_from_row_major::<6, 1>("B", &[6], &[1.0; 6]).is_ok());
        assert!(matrix_from_row_major::<6, 1>("B", &[6, 1], &[1.0; 6]).is_ok());
        let mut data = [0.0; 24];
        data[4 * 6 - 1] = f64::NAN;
        let e = matrix_from_row_major::<4, 6>("C", &[4, 6], &data).unwrap_err();
        assert!(matches!(
            e,
            ObserverError::NonFinite { name: "C", ref index, .. } if index == "3, 5"
        ));
    }

    #[test]
    fn row_major_order() {
        let data: Vec<f64> = (0..24).map(f64::from).collect();
        let c = matrix_from_row_major::<4, 6>("C", &[4, 6], &data).unwrap();
        assert_eq!(c[(0, 1)], 1.0);
        assert_eq!(c[(1, 0)], 6.0);
    }
}
