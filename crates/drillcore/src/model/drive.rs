//! Drive voltage laws (Eq. 21 and alternatives). Every controller here is a static function of
//! the time and the state, so the equations of motion (Eqs. 4–5) never change when a law is
//! added: the law only supplies V_c.

use super::params::{Derived, Params};
use super::state::idx;
use nalgebra::SVector;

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

    /// V_c at time `t` for the internal state `y` (only φ, φ̇, φ_rt, φ̇_rt and I are read, which
    /// have the same positions in the public and the internal order).
    #[inline]
    pub fn voltage(&self, p: &Params, d: &Derived, t: f64, y: &SVector<f64, 11>) -> f64 {
        let open = d.n_k_m * p.omega_d;
        let phi = y[idx::PHI];
        let phi_dot = y[idx::PHI_DOT];
        let phi_rt = y[idx::PHI_RT];
        let phi_rt_dot = y[idx::PHI_RT_DOT];
        let current = y[idx::CURRENT];
        match *self {
            Controller::OpenLoop => open,
            Controller::Voltage(v) => v,
            Controller::StateFeedback { k } => {
                open - k[0] * (phi - phi_rt)
                    - k[1] * (phi_rt - p.omega_d * t)
                    - k[2] * (phi_rt_dot - p.omega_d)
                    - k[3] * (phi_dot - p.omega_d)
                    - k[4] * current
            }
            Controller::Pi { kp, ki } => {
                open - kp * (phi_rt_dot - p.omega_d) - ki * (phi_rt - p.omega_d * t)
            }
            Controller::TorqueFeedback { kp, ki, kt } => {
                open - kp * (phi_rt_dot - p.omega_d)
                    - ki * (phi_rt - p.omega_d * t)
                    - kt * d.k_t * (phi_rt - phi)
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

#[cfg(test)]
mod tests {
    use super::*;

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
        let v = Controller::table1_state_feedback().voltage(&p, &d, t, &y);
        let open = 6.0 * 7.2 * 11.6;
        let want = open + 20.0 * (0.5 - 1.5)
            - 10.0 * (1.5 - 11.6 * t)
            - 1.6 * (12.0 - 11.6)
            - 5.7 * (10.0 - 11.6)
            - 0.013 * 100.0;
        assert!((v - want).abs() < 1e-12, "{v} vs {want}");
        assert!((Controller::OpenLoop.voltage(&p, &d, t, &y) - open).abs() < 1e-12);
    }
}
