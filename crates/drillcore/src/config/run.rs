//! A configuration as a run: the one place where a [`RunConfig`] becomes a simulation with the
//! controller it names, `lqr_observer` included (its observer is designed in the core,
//! [`ObserverController::design`]). No kind falls back to another.
//!
//! ```
//! use drillcore::config::{ControllerKind, RunConfig, Value};
//! use drillcore::model::Formation;
//!
//! let mut cfg = RunConfig::paper(ControllerKind::LqrObserver);
//! cfg.set("run.t_end", &Value::Real(0.5)).unwrap();
//! cfg.set("controller.period", &Value::Real(0.01)).unwrap();
//! let sim = cfg.simulate(&Formation::Homogeneous, None).unwrap();
//! assert!(sim.failure.is_none());
//! // The voltage is the observer-based law's, not the open loop's K_m n ω_d.
//! let open = cfg.derived().n_k_m * cfg.params.omega_d;
//! assert!(sim.signals().v_c.iter().any(|&v| (v - open).abs() > 1.0));
//! ```

use super::{ControllerKind, RunConfig};
use crate::integrate::Cancel;
use crate::model::{self, Formation, ModelError, ObserverController, Simulation};

impl RunConfig {
    /// The observer-based controller of `controller.kind = "lqr_observer"`, designed in the
    /// core for `controller.period` (0: the continuous observer) with the Eq. 21 gains
    /// `controller.gains`; `None` for every other kind.
    ///
    /// # Errors
    /// The design's errors ([`ObserverController::design`]; a failed design names
    /// `controller.kind`).
    pub fn observer(&self) -> Result<Option<ObserverController>, ModelError> {
        if self.controller.kind != ControllerKind::LqrObserver {
            return Ok(None);
        }
        let c = &self.controller;
        ObserverController::design(&self.params, c.period, c.gains).map(Some)
    }

    /// The whole run of this configuration drilling `formation`, with every output, under the
    /// controller `controller.kind` names ([`model::simulate_formation`] or, for
    /// `lqr_observer`, [`model::simulate_observed_formation`] with [`RunConfig::observer`]).
    /// An integration failure is data (`Simulation::failure`), as in those functions; `cancel`
    /// stops the run at its next step ([`ModelOptions::cancel`](model::ModelOptions::cancel)).
    ///
    /// # Errors
    /// Rejected parameters or options, or an observer that cannot be designed.
    pub fn simulate(
        &self,
        formation: &Formation,
        cancel: Option<Cancel>,
    ) -> Result<Simulation, ModelError> {
        let opts = model::ModelOptions {
            cancel,
            ..self.model_options()
        };
        match self.observer()? {
            None => model::simulate_formation(&self.params, &opts, formation),
            Some(observer) => {
                model::simulate_observed_formation(&self.params, &opts, formation, &observer)
            }
        }
    }
}
