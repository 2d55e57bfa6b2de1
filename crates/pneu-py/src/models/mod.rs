//! The model bindings of `pneu`: flows, valve maps, friction, hysteresis,
//! RLS, projection, the controllers as stateful objects and identification
//! (owned by the models half of the Python package; registered into
//! `pneu._pneu` by [`register`]).

use pyo3::prelude::*;

/// Adds the model classes and functions to the module `_m`.
pub fn register(_m: &Bound<'_, PyModule>) -> PyResult<()> {
    Ok(())
}
