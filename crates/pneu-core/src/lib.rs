#![doc = include_str!("../README.md")]
#![cfg_attr(not(test), no_std)]
// The per-sample path never panics (CONTRIBUTING.md): no unwrap/expect/panic
// and no indexing that can go out of bounds, outside the unit tests.
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing
    )
)]

pub mod adapt;
pub mod chamber;
pub mod consts;
pub mod control;
pub mod error;
pub mod filter;
pub mod flow;
pub mod friction;
pub mod hysteresis;
pub mod identify;
pub mod num;
pub mod rls;
pub mod trajectory;
pub mod valve;
pub mod volume;

pub use error::{ConfigError, ErrorKind, InSection};
pub use num::Real;
