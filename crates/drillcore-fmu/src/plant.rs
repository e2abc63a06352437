//! The one place a configuration becomes the simulated plant.

use drillcore::config::{ControllerKind, RunConfig};
use drillcore::model::{sampled_observer_drive, Drive, Formation, Recording, Simulator};

/// What sets the motor voltage V_c of the plant (the parameter `external_v_c`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Law {
    /// The FMU's input, held: [`Drive::Manual`] with this voltage, V.
    External(f64),
    /// The configuration's law `controller.kind` ([`Drive::Options`]): continuous, or sampled
    /// with a zero-order hold every `controller.period` on the `[sensors]`.
    BuiltIn,
}

/// The plant of `cfg` closed by `law`: its parameters and model options, a homogeneous
/// formation and summary-only recording (the importer records the outputs it wants). The
/// built-in `lqr_observer` runs sampled (`controller.period` > 0) with the observer the core
/// designs for that period ([`RunConfig::observer`]); the continuous observer is a 17-state
/// system that only whole runs integrate, so with `controller.period = 0` it is an error naming
/// `controller.kind` and `controller.period`.
pub fn simulator(cfg: &RunConfig, law: Law) -> Result<Simulator, String> {
    let formation = Formation::Homogeneous;
    let (opts, drive) = match law {
        Law::External(v_c) => (cfg.model_options(), Drive::Manual(v_c)),
        Law::BuiltIn if cfg.controller.kind == ControllerKind::LqrObserver => {
            if cfg.controller.period <= 0.0 {
                return Err(
                    "controller.kind = 'lqr_observer' drives the FMU (external_v_c = \
                            false) only sampled: set controller.period > 0 s (e.g. 0.01); the \
                            continuous observer is a 17-state system that whole runs \
                            integrate, not a steppable plant"
                        .into(),
                );
            }
            let observer = cfg
                .observer()
                .map_err(|e| e.to_string())?
                .ok_or("controller.kind = 'lqr_observer' has no observer")?;
            sampled_observer_drive(&cfg.params, &cfg.model_options(), &formation, &observer)
                .map_err(|e| e.to_string())?
        }
        Law::BuiltIn => (cfg.model_options(), Drive::Options),
    };
    Simulator::new(&cfg.params, &opts, &formation, drive, Recording::Summary)
        .map_err(|e| e.to_string())
}
