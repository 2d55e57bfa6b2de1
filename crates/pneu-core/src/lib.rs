//! # pneu-core
//!
//! `no_std`, allocation-free building blocks for pneumatic servo control:
//! gas-flow, valve, chamber and friction models, and (in later modules) the
//! estimators and controllers built on them.
//!
//! Conventions that hold in every module:
//! - SI units inside: Pa **absolute**, m, m^3, kg, s, K, kg/s. Conversions
//!   (kPa, l/(s bar), mm) live only at the edges and say so in their names.
//! - Every model is generic over [`Real`] (implemented for `f32` and `f64`).
//! - Configuration is plain data, validated once by a constructor that returns
//!   `Result<_, ConfigError>`; the [`ConfigError`] names the offending field.
//!   The per-sample path takes no `Result` and never panics.
//! - Each function documents what a NaN or out-of-range input gives.
//! - Equations are cited as `KEY eq. K`, where KEY names one of the three
//!   papers the library implements (`docs/references.md`: SYNC, two
//!   synchronised rodless cylinders; SOFT, the soft rotary actuator; VERT,
//!   the vertical rodless cylinder), and the corrections made to them as
//!   `correction CN` (`docs/derivations.md`).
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
