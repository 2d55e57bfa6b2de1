//! Test support shared by pneu's unit tests, cross-crate tests, benchmarks
//! and examples: seeded pseudo-random generators ([`rng`]) whose streams
//! the tests rely on bit for bit, the counting global allocator with the
//! quietest-of-N rule ([`alloc`]), relative differences ([`approx`]), laws
//! written out from the papers as references ([`mod@reference`]), the
//! reference-cylinder benchmark written out ([`reference_cylinder`]), the f64 copy
//! of an f32 config ([`widen!`]), table-driven checks of config validation
//! ([`refusals!`]) and, with the
//! `logs` feature, readers of the simulator's output (module `logs`: MCAP
//! topics and fields, summaries).
//!
//! Nothing here depends on pneu's crates, so each of them can take this
//! crate as a dev-dependency.

pub mod alloc;
pub mod approx;
#[cfg(feature = "logs")]
pub mod logs;
pub mod reference;
pub mod reference_cylinder;
mod refusals;
pub mod rng;
mod widen;

pub use rng::{Lcg64, SplitMix64, XorShift64, XorShift64Star};
