//! # pneu-sim
//!
//! The simulator of pneu (std): it runs pneu-core's controllers unchanged
//! against simulated plants, with sensor models and injected faults, and
//! records every tick in an MCAP log and the figures of merit in a summary.
//!
//! One control tick, as the simulation loop is meant to run it (1 kHz in the
//! seeds):
//!
//! 1. [`fault::FaultSchedule::update`] at the tick time (transitions go to
//!    the log and the summary);
//! 2. each true plant signal through its [`sensor::Sensor`], then through
//!    [`fault::FaultSchedule::apply_sensor`]: the controller's measurements;
//! 3. the controller's update (pneu-core), its commands through
//!    [`fault::FaultSchedule::apply_command`];
//! 4. the plant over one control period: [`rk4::Rk4::advance`], `substeps`
//!    RK4 steps with the commands held, the load and supply from
//!    [`fault::FaultSchedule::load`] / [`fault::FaultSchedule::supply_pressure`];
//! 5. one message per signal group to [`log::McapLogger`] and one sample per
//!    figure to [`metrics::Metrics`]; the loop polls a [`log::StopFlag`]
//!    ([`log::install_interrupt_handler`]) so that Ctrl-C finishes the log.
//!
//! Modules:
//!
//! - [`rk4`]: fixed-step classical RK4 over `[f64; N]` states, a [`rk4::System`]
//!   trait with a post-substep projection hook (end stops), divergence
//!   detection.
//! - [`plant`]: the simulated plants: [`plant::cylinder`] (rodless cylinder
//!   with separate meter-in/meter-out valves (SYNC) or a 5/3 valve
//!   (VERT), horizontal or vertical, Stribeck or Karnopp friction,
//!   inelastic end stops, supply air mass), [`plant::pair`] (two such
//!   cylinders, SYNC's synchronised pair), [`plant::reference`] (the
//!   reference-cylinder benchmark model, docs/reference-cylinder.md) and
//!   [`plant::soft_rotary`] (SOFT's soft rotary actuator), behind the
//!   object-safe [`plant::PlantModel`].
//! - [`sensor`]: update rate slower than the loop, seeded Gaussian noise,
//!   quantisation, sample delay.
//! - [`fault`]: a TOML-configured schedule of dropouts, NaN, stuck sensors,
//!   disturbance spikes, load steps, supply drops and stuck valves.
//! - [`metrics`]: streaming max / RMS / mean absolute error, input RMS, mean
//!   absolute value and total variation, integrals (air mass), flat dotted
//!   keys for `summary.json`.
//! - [`log`]: the MCAP logger (JSON messages, JSON-Schema channels, zstd,
//!   lz4 or uncompressed chunks, streamed) and the interrupt flag.
//! - [`record`]: the in-memory [`record::Recorder`] (every logged signal as
//!   a column, for the Python bindings) and [`record::Tee`]; it and the
//!   MCAP logger are the run loop's [`log::SignalSink`]s.
//! - [`scenario`]: the scenario TOML format, the [`scenario::Controller`]
//!   and [`scenario::Reference`] interfaces, the run loop
//!   ([`scenario::Simulation`]) and its [`scenario::RunSummary`], and the
//!   built-in scenarios ([`scenario::builtin`]).
//! - [`config`]: reading configs from TOML with the key path in every error,
//!   tagged sections, range checks and `--set` overrides.
//! - [`error`]: the configuration error (dotted key and reason with the
//!   allowed range) that every simulator config returns.
//!
//! The `pneu-sim` binary (`src/bin/pneu-sim.rs`) lists, shows and runs the
//! scenarios: `pneu-sim run` writes `<name>.mcap` and `<name>.summary.json`
//! and prints the metrics.
//!
//! Conventions: SI units inside (Pa absolute, m, m^3, kg, s, K); configs are
//! serde structs with `deny_unknown_fields`, validated once, with errors that
//! name the key; the per-tick paths do not allocate (checked by
//! `tests/no_alloc.rs`) and do not panic on NaN or out-of-range values.

pub use pneu_core as core;

pub mod config;
pub mod error;
pub mod fault;
pub mod log;
pub mod metrics;
pub mod plant;
pub mod record;
pub mod rk4;
pub mod scenario;
pub mod sensor;

pub use error::SimConfigError;
