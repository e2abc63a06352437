//! Drive voltage laws (Eq. 21 and alternatives) and the interfaces of a user's own law. A law
//! only supplies V_c, so the equations of motion (Eqs. 4–5) never change when one is added.
//!
//! Two kinds of law close the loop (docs/controllers.md):
//! * a [`ContinuousLaw`] is a static function of the time, the true state and the setpoint,
//!   evaluated inside every right-hand-side evaluation (the built-in [`Controller`]s);
//! * a [`SampledLaw`] runs every sample period T on what the sensors report
//!   ([`Measurement`]) and its voltage is held until the next sample (zero-order hold); the
//!   built-in laws run this way with `controller.period > 0`, and so do the observer-based LQR
//!   with sensors and a Python callback.

use std::fmt;
use std::sync::Arc;

use super::params::Derived;
use super::sensor::Measurement;
use super::setpoint::Setpoint;
use super::state::{idx, State};
use super::Model;
use nalgebra::SVector;

use crate::integrate::lane::Lane;

/// A continuous-time drive law: V_c at time `t` from the true internal state `y` (order of
/// [`idx`]) and the setpoint `sp`. It is evaluated at every stage of every step, so it must be
/// a pure function of its arguments.
pub trait ContinuousLaw: Send + Sync {
    /// The motor voltage V_c, V.
    fn voltage(&self, model: &Model, t: f64, y: &State, sp: &Setpoint) -> f64;
}

/// A user's [`ContinuousLaw`] shared by the systems that run it.
#[derive(Clone)]
pub struct CustomLaw(pub Arc<dyn ContinuousLaw>);

impl fmt::Debug for CustomLaw {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("CustomLaw(..)")
    }
}

/// Why a sampled law could not produce a voltage (e.g. a Python callback raised).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("the controller failed at t = {} s: {message}", crate::input::text::time(*.t))]
pub struct ControlError {
    /// Simulated time of the sample, s.
    pub t: f64,
    /// What went wrong.
    pub message: String,
}

/// A sampled-data drive law with a zero-order hold: at t = 0, T, 2T, … it is given the
/// measurements and returns the voltage held until the next sample.
pub trait SampledLaw: Send {
    /// The sample period T, s (> 0, finite).
    fn period(&self) -> f64;

    /// The voltage V_c to hold from the sample at `m.t`. A non-finite result is refused by the
    /// simulator as an error at that time.
    fn sample(&mut self, m: &Measurement) -> Result<f64, ControlError>;

    /// The law's estimate of the bit speed at its last sample, rad/s, if it estimates one (an
    /// observer); recorded as the `bit_speed_estimate` signal.
    fn bit_speed_estimate(&self) -> Option<f64> {
        None
    }
}

/// Table 1 gains K_1..K_5 of Eq. 21.
pub const TABLE1_GAINS: [f64; 5] = [-20.0, 10.0, 1.6, 5.7, 0.013];

/// The control law that sets the motor voltage V_c of Eq. 5.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Controller {
    /// No feedback: V_c = K_m n ω_d ("the open loop voltage", Eq. 21 first term).
    #[default]
    OpenLoop,
    /// A constant voltage V_c (V); `Voltage(0.0)` switches the drive off (energy tests).
    Voltage(f64),
    /// Eq. 21 exactly: V_c = K_m n ω_d − K_1(φ − φ_rt) − K_2(φ_rt − ω_d t) − K_3(φ̇_rt − ω_d)
    /// − K_4(φ̇ − ω_d) − K_5 I, with `k = [K_1, …, K_5]` ([`TABLE1_GAINS`] in Table 1).
    StateFeedback {
        /// Gains K_1..K_5 (V/rad, V/rad, V s/rad, V s/rad, V/A).
        k: [f64; 5],
    },
    /// PI on the table speed: V_c = K_m n ω_d − k_p(φ̇_rt − ω_d) − k_i(φ_rt − ω_d t).
    Pi {
        /// Proportional gain, V s/rad.
        kp: f64,
        /// Integral gain, V/rad.
        ki: f64,
    },
    /// Soft-torque style: the PI law plus proportional feedback of the top torque
    /// k_T(φ_rt − φ): V_c = K_m n ω_d − k_p(φ̇_rt − ω_d) − k_i(φ_rt − ω_d t) − k_t k_T(φ_rt − φ).
    TorqueFeedback {
        /// Proportional gain on table speed, V s/rad.
        kp: f64,
        /// Integral gain on table angle, V/rad.
        ki: f64,
        /// Gain on the top torque, V/(N m).
        kt: f64,
    },
}

impl Controller {
    /// Eq. 21 with the Table 1 gains.
    pub fn table1_state_feedback() -> Self {
        Controller::StateFeedback { k: TABLE1_GAINS }
    }

    /// V_c for the internal state `y` at the setpoint `sp` (only φ, φ̇, φ_rt, φ̇_rt and I are
    /// read, which have the same positions in the public and the internal order). With a
    /// schedule, ω_d is ω_d(t) and ω_d t is ∫ω_d dt (`sp.angle`).
    #[inline]
    pub fn voltage(&self, d: &Derived, sp: &Setpoint, y: &SVector<f64, 11>) -> f64 {
        self.law(
            d,
            sp,
            y[idx::PHI] - y[idx::PHI_RT],
            y[idx::PHI_DOT],
            y[idx::PHI_RT],
            y[idx::PHI_RT_DOT],
            y[idx::CURRENT],
        )
    }

    /// V_c from what a sampled law measures: the top torque k_T (φ_rt − φ) stands for the
    /// twist, the table angle, table speed, bit speed and current as measured.
    pub fn voltage_measured(&self, d: &Derived, m: &Measurement) -> f64 {
        self.law(
            d,
            &m.setpoint,
            -m.top_torque / d.k_t,
            m.bit_speed,
            m.table_angle,
            m.table_speed,
            m.current,
        )
    }

    /// The laws in terms of the twist φ − φ_rt, φ̇, φ_rt, φ̇_rt and I.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn law(
        &self,
        d: &Derived,
        sp: &Setpoint,
        twist: f64,
        phi_dot: f64,
        phi_rt: f64,
        phi_rt_dot: f64,
        current: f64,
    ) -> f64 {
        let omega_d = sp.omega_d;
        let open = d.n_k_m * omega_d;
        match *self {
            Controller::OpenLoop => open,
            Controller::Voltage(v) => v,
            Controller::StateFeedback { k } => eq21(
                &k,
                open,
                omega_d,
                sp.angle,
                [twist, phi_dot, phi_rt, phi_rt_dot, current],
            ),
            Controller::Pi { kp, ki } => {
                open - kp * (phi_rt_dot - omega_d) - ki * (phi_rt - sp.angle)
            }
            Controller::TorqueFeedback { kp, ki, kt } => {
                open - kp * (phi_rt_dot - omega_d) - ki * (phi_rt - sp.angle) + kt * d.k_t * twist
            }
        }
    }

    /// Checks the gains are finite.
    pub fn validate(&self) -> Result<(), super::ModelError> {
        let vals: [f64; 5] = match *self {
            Controller::OpenLoop => [0.0; 5],
            Controller::Voltage(v) => [v, 0.0, 0.0, 0.0, 0.0],
            Controller::StateFeedback { k } => k,
            Controller::Pi { kp, ki } => [kp, ki, 0.0, 0.0, 0.0],
            Controller::TorqueFeedback { kp, ki, kt } => [kp, ki, kt, 0.0, 0.0],
        };
        for v in vals {
            if !v.is_finite() {
                return Err(super::ModelError::InvalidOption {
                    field: "controller",
                    value: v,
                    allowed: "finite gains",
                });
            }
        }
        Ok(())
    }
}

/// Eq. 21 in any lane type: V_c = `open` − K_1(φ − φ_rt) − K_2(φ_rt − ∫ω_d) − K_3(φ̇_rt − ω_d)
/// − K_4(φ̇ − ω_d) − K_5 I with `open` = K_m n ω_d, `angle` = ∫ω_d dt and
/// `x` = [φ − φ_rt, φ̇, φ_rt, φ̇_rt, I].
#[inline(always)]
pub fn eq21<L: Lane>(k: &[L; 5], open: L, omega_d: L, angle: L, x: [L; 5]) -> L {
    let [twist, phi_dot, phi_rt, phi_rt_dot, current] = x;
    open - k[0] * twist
        - k[1] * (phi_rt - angle)
        - k[2] * (phi_rt_dot - omega_d)
        - k[3] * (phi_dot - omega_d)
        - k[4] * current
}

impl ContinuousLaw for Controller {
    #[inline]
    fn voltage(&self, model: &Model, _t: f64, y: &State, sp: &Setpoint) -> f64 {
        Controller::voltage(self, &model.derived, sp, y)
    }
}

/// A built-in law run as a sampled-data controller on measurements (`controller.period > 0`).
#[derive(Clone, Copy, Debug)]
pub struct SampledController {
    /// The law.
    pub law: Controller,
    /// Sample period, s.
    pub period: f64,
    /// Appendix A quantities (k_T, n K_m) of the model it runs on.
    pub derived: Derived,
}

impl SampledLaw for SampledController {
    fn period(&self) -> f64 {
        self.period
    }

    fn sample(&mut self, m: &Measurement) -> Result<f64, ControlError> {
        Ok(self.law.voltage_measured(&self.derived, m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Params;

    #[test]
    fn eq21_terms() {
        let p = Params::table1();
        let d = p.derived();
        let mut y = SVector::<f64, 11>::zeros();
        y[idx::PHI] = 0.5;
        y[idx::PHI_RT] = 1.5;
        y[idx::PHI_DOT] = 10.0;
        y[idx::PHI_RT_DOT] = 12.0;
        y[idx::CURRENT] = 100.0;
        let t = 0.1;
        let sp = Setpoint {
            omega_d: p.omega_d,
            angle: p.omega_d * t,
            df_0: 0.0,
        };
        let v = Controller::table1_state_feedback().voltage(&d, &sp, &y);
        let open = 6.0 * 7.2 * 11.6;
        let want = open + 20.0 * (0.5 - 1.5)
            - 10.0 * (1.5 - 11.6 * t)
            - 1.6 * (12.0 - 11.6)
            - 5.7 * (10.0 - 11.6)
            - 0.013 * 100.0;
        assert!((v - want).abs() < 1e-12, "{v} vs {want}");
        assert!((Controller::OpenLoop.voltage(&d, &sp, &y) - open).abs() < 1e-12);
    }
}
