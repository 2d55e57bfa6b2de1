//! pneu-sim: the simulator of pneu (RK4 plants, scenarios, metrics, logs).
//!
//! Nothing is implemented here yet: the simulator is its own issue. The crate
//! exists so that the workspace layout is in place and the facade builds.

pub use pneu_core as core;
