//! PyO3 bindings of `drillcore`: conversions, error mapping and GIL release only.
//! Every function here converts Python data to Rust, calls the pure core, and converts back.

use pyo3::prelude::*;

/// The `drillstring._drillcore` extension module.
#[pymodule]
fn _drillcore(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
