//! pneu-py: the pyo3 bindings of pneu.
//!
//! Nothing is bound yet: the Python package is its own issue. The crate exists
//! so that the workspace layout is in place.

pub use pneu_core as core;
pub use pneu_sim as sim;
