//! pneu: control library for pneumatic servo actuators.
//!
//! This facade re-exports the no_std core ([`core`]) and the simulator
//! ([`sim`]); it also hosts the cross-crate tests and the criterion benches.

pub use pneu_core as core;
pub use pneu_sim as sim;
