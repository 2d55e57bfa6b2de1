//! Test support shared by pneu's unit tests, cross-crate tests, benchmarks
//! and examples: seeded pseudo-random generators ([`rng`]) whose streams
//! the tests rely on bit for bit, and the counting global allocator with
//! the quietest-of-N rule ([`alloc`]) and, with the `logs` feature, readers
//! of the simulator's output (module `logs`: MCAP topics and fields, summaries),
//! and the reference-cylinder benchmark written out ([`reference_cylinder`]).
//!
//! Nothing here depends on pneu's crates, so each of them can take this
//! crate as a dev-dependency.

pub mod alloc;
#[cfg(feature = "logs")]
pub mod logs;
pub mod reference_cylinder;
pub mod rng;

pub use rng::{Lcg64, SplitMix64, XorShift64, XorShift64Star};
