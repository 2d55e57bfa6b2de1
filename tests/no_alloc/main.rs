//! Zero heap allocations on pneu-core's per-tick paths, counted with
//! pneu-testkit's counting global allocator: one binary for all of them
//! (a global allocator is per binary), one module per area. Each test
//! counts through [`pneu_testkit::alloc::quietest`], which serialises the
//! counting sections and reports the quietest repetition.
//!
//! pneu-core links no `alloc` crate, so this holds by construction; the
//! tests guard the facade and the inlined generics.

pneu_testkit::counting_allocator!();

mod arc;
mod core_paths;
mod fsbasmc;
mod hysteresis;
mod soft_rotary;
