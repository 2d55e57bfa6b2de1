//! pneu-py: the pyo3 bindings of pneu, the extension module `pneu._pneu`.
//!
//! pyo3 code lives only in this crate, as thin wrappers over the pure Rust
//! functions of pneu-core and pneu-sim; the Python package `pneu`
//! (`python/pneu/`) re-exports what this module defines and adds the pure
//! Python parts (MCAP reading, plots, sweeps).
//!
//! Modules:
//!
//! - [`args`]: scalar arguments (reals, counts, text) converted by one
//!   rule set, the errors naming the argument;
//! - [`overrides`]: override values (dicts, lists, numbers) as TOML, with
//!   the depth, size and cycle limits and the one merge rule;
//! - [`errors`]: the exception hierarchy (`pneu.PneuError`, `ConfigError`,
//!   `ScenarioNotFound`, ...) and the conversions from the Rust errors;
//! - [`arrays`]: numpy argument checks (`TypeError` / `ValueError` naming the
//!   argument) and array results without copies;
//! - [`sim`]: scenarios and the simulation (`scenarios`, `scenario_toml`,
//!   `simulate`), the GIL released while a scenario runs;
//! - [`models`]: the model bindings (flows, valves, friction, hysteresis,
//!   RLS, projection, controllers, identification).
//!
//! Built as a cdylib by maturin (`pip install .` at the repository root);
//! the rlib is for `cargo test` and clippy.

// The doc comments of the #[pyclass] and #[pyfunction] items are the
// Python docstrings (help(), the stubs' tests): their `f[0]`, `[f_d + ...]`
// are Python and formulas, not rustdoc links.
#![allow(rustdoc::broken_intra_doc_links)]
#![deny(
    clippy::indexing_slicing,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::unreachable,
    clippy::todo,
    clippy::unimplemented
)]

use pyo3::prelude::*;

pub use pneu_core as core;
pub use pneu_sim as simulator;

pub mod args;
pub mod arrays;
pub mod errors;
pub mod models;
pub mod overrides;
pub mod sim;

/// The extension module `pneu._pneu`.
#[pymodule]
#[pyo3(name = "_pneu")]
fn pneu_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    sim::register(m)?;
    models::register(m)?;
    Ok(())
}
