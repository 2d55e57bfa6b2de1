//! Controllers: one module per control law, all with the same shape.
//!
//! Every controller has a validated `…Config` (physical units, `Result` at
//! construction), a state, and one `update` per tick that takes the
//! measurements, the reference (with its derivatives) and the period, and
//! returns the actuator commands together with diagnostics (each term of the
//! law, the estimates, active projections, fault flags). `update` never
//! allocates or panics, its commands are always finite and inside the
//! actuator limits, `reset` returns to the initial state, and `set_config`
//! swaps gains without touching the state (bumpless retuning). Next to it,
//! `update_commands` is the same tick (the same inlined code, so the same
//! state and bits) returning only the commands and fault flags
//! ([`fault::Guarded`]), with the diagnostics not computed: the entry point
//! for firmware loops.
//!
//! Bad input is handled the same way everywhere, by [`fault::FaultGuard`]: a
//! NaN, infinite or out-of-range measurement, or a zero, negative or NaN
//! period, updates no integrator and no estimate; see [`fault`] for what is
//! commanded while the input is bad and how the controller recovers.

pub mod arc_motion;
pub mod arc_pressure;
mod entry;
pub mod fault;
pub mod fsbasmc;
pub mod pid;
pub mod soft_rotary;
pub mod sync;
pub mod sync_pair;
