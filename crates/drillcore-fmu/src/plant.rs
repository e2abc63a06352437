//! The one place a configuration becomes the simulated plant.

use drillcore::config::{ControllerKind, RunConfig};
use drillcore::model::{Drive, Formation, Recording, Simulator};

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
/// built-in `lqr_observer` is an error naming `controller.kind`: its observer matrices are
/// designed outside the configuration (`Config.observer_arrays()` in Python).
pub fn simulator(cfg: &RunConfig, law: Law) -> Result<Simulator, String> {
    let drive =
        match law {
            Law::External(v_c) => Drive::Manual(v_c),
            Law::BuiltIn if cfg.controller.kind == ControllerKind::LqrObserver => return Err(
                "controller.kind = 'lqr_observer' cannot drive the FMU (external_v_c = false): \
                 its observer matrices are designed in Python (Config.observer_arrays()) and \
                 are not part of the configuration; allowed with external_v_c = false: \
                 'open_loop', 'lqr', 'pi', 'torque_feedback' (or external_v_c = true and the \
                 observer in the importer)"
                    .into(),
            ),
            Law::BuiltIn => Drive::Options,
        };
    Simulator::new(
        &cfg.params,
        &cfg.model_options(),
        &Formation::Homogeneous,
        drive,
        Recording::Summary,
    )
    .map_err(|e| e.to_string())
}
