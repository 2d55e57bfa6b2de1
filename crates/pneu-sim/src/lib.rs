#![doc = include_str!("../README.md")]

pub use pneu_core as core;

pub mod config;
pub mod error;
pub mod fault;
pub mod log;
pub mod metrics;
pub mod plant;
pub mod record;
pub mod recording;
pub mod rk4;
pub mod scenario;
pub mod sensor;

pub use error::SimConfigError;
