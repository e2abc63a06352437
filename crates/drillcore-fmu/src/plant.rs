//! The one place a configuration becomes the simulated plant.

use drillcore::config::RunConfig;
use drillcore::model::{Drive, Formation, ModelError, Recording, Simulator};

/// The plant of `cfg` driven by the held motor voltage `v_c` (V): its parameters and model
/// options, a homogeneous formation, [`Drive::Manual`] (the FMU's input) and summary-only
/// recording (the importer records the outputs it wants).
pub fn simulator(cfg: &RunConfig, v_c: f64) -> Result<Simulator, ModelError> {
    Simulator::new(
        &cfg.params,
        &cfg.model_options(),
        &Formation::Homogeneous,
        Drive::Manual(v_c),
        Recording::Summary,
    )
}
