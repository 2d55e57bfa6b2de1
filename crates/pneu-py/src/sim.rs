//! Scenarios and simulation: `scenarios()`, `scenario_toml(name)`.

use crate::errors;
use pneu_sim::scenario::builtin::{builtin, BUILTIN};
use pyo3::prelude::*;

/// The names of the built-in scenarios, in `pneu-sim list` order.
#[pyfunction]
pub fn scenarios() -> Vec<&'static str> {
    BUILTIN.iter().map(|b| b.name).collect()
}

/// The built-in scenario `name` as TOML text (the file under `scenarios/`,
/// with its comments), as `pneu-sim show NAME` prints it.
#[pyfunction]
pub fn scenario_toml(name: &str) -> PyResult<&'static str> {
    builtin(name)
        .map(|b| b.toml)
        .ok_or_else(|| errors::scenario_not_found(name))
}

/// Adds the simulation functions and classes to `m`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_toml, m)?)?;
    Ok(())
}
