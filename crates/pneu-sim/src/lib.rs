//! pneu-sim (work in progress)
pub use pneu_core as core;
pub mod error;
pub mod fault;
pub mod metrics;
pub mod rk4;
pub mod sensor;
