//! The controller interface of the run loop: what a controller reads and
//! writes on one tick ([`ControlInput`], [`ControlOutput`]), the
//! [`Controller`] trait, what its builder knows about the scenario
//! ([`ControllerContext`]) and the hold of a missing reading
//! ([`HeldReading`]).
//!
//! The adapters, one per `[controller]` kind, each in its own module:
//! [`reference_pd`] (the reference cylinder's PD, part of the
//! reference-cylinder benchmark, docs/reference-cylinder.md, the one
//! controller that belongs to the simulator), and the wrappers of
//! pneu-core's controllers [`fsbasmc`] (VERT), [`sync_pair`] (SYNC) and
//! [`soft_rotary`] (SOFT); and [`replay`], which applies the commands of a
//! recording instead of a law's (open-loop replay). A wrapper maps the measurement and reference
//! slices onto the core controller's inputs and its outputs onto the
//! command slice (valve voltages, PWM duties), and reports the law's terms
//! as diagnostics. The kind dispatch is
//! [`ControllerConfig`](crate::scenario::ControllerConfig).

use crate::config::check_within;
use crate::error::SimConfigError;
use crate::metrics::MetricSpec;

pub mod fsbasmc;
pub mod reference_pd;
pub mod replay;
pub mod soft_rotary;
pub mod sync_pair;

/// What a controller gets on one tick.
#[derive(Debug, Clone, Copy)]
pub struct ControlInput<'a> {
    /// Tick time (s).
    pub t: f64,
    /// The reference signals, in the order of [`Reference::names`](crate::scenario::Reference::names).
    pub reference: &'a [f64],
    /// The measurements, in the order of
    /// [`Controller::measurement_names`]: `None` on ticks without a reading
    /// (slower sensor, delay line filling, dropout fault); a NaN fault gives
    /// `Some(NaN)`.
    pub measurements: &'a [Option<f64>],
}

/// What a controller writes on one tick. Every slice has the length of its
/// name list; the run loop zeroes nothing between ticks (a controller that
/// does not write an entry leaves its last value).
#[derive(Debug)]
pub struct ControlOutput<'a> {
    /// The commands, in the plant's command order
    /// ([`PlantModel::command_names`](crate::plant::PlantModel::command_names)).
    pub commands: &'a mut [f64],
    /// Parameter estimates ([`Controller::estimate_names`]), logged on
    /// `/estimates`.
    pub estimates: &'a mut [f64],
    /// Other internal signals, the terms of the law
    /// ([`Controller::diagnostic_names`]), logged on `/diagnostics`.
    pub diagnostics: &'a mut [f64],
}

/// The slices of [`ControlInput`] and [`ControlOutput`], owned and kept
/// from tick to tick (a controller that does not write an entry leaves its
/// last value).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ControlBuffers {
    /// The reference signals ([`ControlInput::reference`]).
    pub reference: Vec<f64>,
    /// The measurements ([`ControlInput::measurements`]).
    pub measurements: Vec<Option<f64>>,
    /// The commands ([`ControlOutput::commands`]).
    pub commands: Vec<f64>,
    /// The estimates ([`ControlOutput::estimates`]).
    pub estimates: Vec<f64>,
    /// The diagnostics ([`ControlOutput::diagnostics`]).
    pub diagnostics: Vec<f64>,
}

impl ControlBuffers {
    /// Buffers for `controller` with `references` reference signals and
    /// `commands` commands: references, commands, estimates and diagnostics
    /// 0, no measurement.
    pub fn new(controller: &dyn Controller, references: usize, commands: usize) -> Self {
        Self {
            reference: vec![0.0; references],
            measurements: vec![None; controller.measurement_names().len()],
            commands: vec![0.0; commands],
            estimates: vec![0.0; controller.estimate_names().len()],
            diagnostics: vec![0.0; controller.diagnostic_names().len()],
        }
    }

    /// Forgets the measurements and the outputs: no measurement, commands 0,
    /// estimates and diagnostics `outputs` (the references stay).
    pub fn clear(&mut self, outputs: f64) {
        self.measurements.fill(None);
        self.commands.fill(0.0);
        self.estimates.fill(outputs);
        self.diagnostics.fill(outputs);
    }

    /// One tick of `controller` at time `t` (s) on these buffers.
    pub fn update(&mut self, controller: &mut dyn Controller, t: f64) {
        let input = ControlInput {
            t,
            reference: &self.reference,
            measurements: &self.measurements,
        };
        let mut output = ControlOutput {
            commands: &mut self.commands,
            estimates: &mut self.estimates,
            diagnostics: &mut self.diagnostics,
        };
        controller.update(&input, &mut output);
    }
}

/// A controller as the run loop sees it (object safe: a scenario holds a
/// `Box<dyn Controller>`).
///
/// The name lists are read once at setup; names must be valid log field
/// names (`[A-Za-z_][A-Za-z0-9_]*`). `update` runs once per tick, must not
/// allocate and must not panic on NaN or missing measurements.
pub trait Controller {
    /// The plant signals it measures, in the order of
    /// [`ControlInput::measurements`]; each gets a sensor (`[sensors.NAME]`
    /// or an ideal one) and is a sensor fault target.
    fn measurement_names(&self) -> Vec<String>;

    /// Names of its parameter estimates (may be empty).
    fn estimate_names(&self) -> Vec<String> {
        Vec::new()
    }

    /// Names of its diagnostic outputs (may be empty).
    fn diagnostic_names(&self) -> Vec<String> {
        Vec::new()
    }

    /// What the estimate or diagnostic `name` is, with its unit, as the
    /// log's schema describes it; `None`: not one of its signals.
    fn signal_description(&self, name: &str) -> Option<String> {
        let _ = name;
        None
    }

    /// The diagnostics that are NaN (logged as `null`) on the ticks where a
    /// measurement they are computed from is lost ([`HeldReading`]: no
    /// reading yet, none for longer than [`MAX_HOLD_S`], or NaN); the other
    /// diagnostics stay finite whatever the measurements.
    fn lost_reading_diagnostics(&self) -> Vec<String> {
        Vec::new()
    }

    /// Checks what only the whole scenario tells, once at setup: the run's
    /// length in ticks and the plant's kind (`PlantConfig::kind`). A
    /// controller that plays a recording refuses a run longer than it, or
    /// a plant of another kind. Default: nothing to check.
    fn check_run(&self, _ticks: u64, _plant_kind: &str) -> Result<(), SimConfigError> {
        Ok(())
    }

    /// One control tick.
    fn update(&mut self, input: &ControlInput<'_>, output: &mut ControlOutput<'_>);

    /// The figures of merit for `summary.json` (tracking errors, control
    /// input statistics); the plant's own metrics are added to them.
    fn metrics(&self) -> Vec<MetricSpec>;

    /// The output limits its config sets, per command: the run checks
    /// each against the plant's actuator range
    /// ([`crate::plant::PlantModel::command_ranges`]).
    fn output_limits(&self) -> Vec<OutputLimits>;
}

/// The limits `[min, max]` a controller's config puts on one command, with
/// the keys (relative to `[controller]`) that set them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputLimits {
    /// Index of the command in the plant's command names.
    pub command: usize,
    /// Lowest command.
    pub min: f64,
    /// Highest command.
    pub max: f64,
    /// The key of `min` (`"u_min"`, `"law.u_min"`).
    pub min_key: &'static str,
    /// The key of `max`.
    pub max_key: &'static str,
}

impl OutputLimits {
    /// Checks that `[min, max]` lies inside the plant's `range` for the
    /// command named `name`: a controller that may ask for more than the
    /// actuator gives would saturate silently. The error names the key and
    /// the plant's range.
    pub fn check(&self, name: &str, range: [f64; 2]) -> Result<(), SimConfigError> {
        let whose = format!("the plant's range of command `{name}`");
        check_within(self.min_key, self.min, range, &whose)?;
        check_within(self.max_key, self.max, range, &whose)?;
        Ok(())
    }
}

/// Longest time (s) an adapter keeps using the last reading of a
/// measurement that stopped arriving; from the next missing tick on the
/// reading counts as lost and is passed as NaN, a bad input for pneu-core's
/// fault policy (held command, then the safe command). 50 ms: longer than
/// any sample gap of the built-in sensors on the signals held this way (they
/// sample every tick; the 30 Hz ToF is passed as an `Option` and not held),
/// short enough that a lost position sensor cannot run the loop open for
/// long. A sensor slower than 20 Hz on a held signal therefore reads as lost.
pub const MAX_HOLD_S: f64 = 0.05;

/// The last reading of one measurement, held over ticks without a reading
/// for at most `ceil(MAX_HOLD_S / period)` ticks ([`MAX_HOLD_S`]), NaN
/// before the first reading and after the hold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldReading {
    value: f64,
    missing: u32,
    limit: u32,
}

impl HeldReading {
    /// No reading yet, for a controller running every `period_s` seconds.
    pub fn new(period_s: f64) -> Self {
        let ticks = (MAX_HOLD_S / period_s).ceil();
        let limit = if ticks.is_finite() && ticks >= 1.0 {
            ticks.min(f64::from(u32::MAX)) as u32
        } else {
            1
        };
        Self {
            value: f64::NAN,
            missing: 0,
            limit,
        }
    }

    /// Takes this tick's reading (`None`: none) and returns the value to use.
    pub fn update(&mut self, reading: Option<f64>) -> f64 {
        match reading {
            Some(v) => {
                self.value = v;
                self.missing = 0;
                v
            }
            None => {
                self.missing = self.missing.saturating_add(1);
                self.get()
            }
        }
    }

    /// The value in use: the last reading while held, else NaN.
    pub fn get(&self) -> f64 {
        if self.missing > self.limit {
            f64::NAN
        } else {
            self.value
        }
    }

    /// Ticks a missing reading is held.
    pub fn limit_ticks(&self) -> u32 {
        self.limit
    }
}

/// What a controller's builder knows about the scenario.
#[derive(Debug, Clone, Copy)]
pub struct ControllerContext<'a> {
    /// Control period (s).
    pub control_period_s: f64,
    /// The reference signals offered.
    pub reference_names: &'a [String],
    /// The plant's true signals (what can be measured).
    pub plant_signal_names: &'a [&'static str],
    /// The plant's commands (what the controller must write).
    pub command_names: &'a [&'static str],
    /// The scenario's master seed.
    pub seed: u64,
}

impl ControllerContext<'_> {
    /// Index of reference signal `name`; the error (key `key`) lists the
    /// signals offered.
    pub fn reference_index(&self, key: &str, name: &str) -> Result<usize, SimConfigError> {
        self.reference_names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| {
                SimConfigError::new(
                    key,
                    format!(
                        "needs the reference signal `{name}`, but the reference gives: {}",
                        self.reference_names.join(", ")
                    ),
                )
            })
    }

    /// Checks that the plant takes exactly `names` as its commands.
    pub fn expect_commands(&self, key: &str, names: &[&str]) -> Result<(), SimConfigError> {
        if self.command_names == names {
            Ok(())
        } else {
            Err(SimConfigError::new(
                key,
                format!(
                    "drives the commands [{}], but the plant takes [{}]",
                    names.join(", "),
                    self.command_names.join(", ")
                ),
            ))
        }
    }
}

#[cfg(test)]
mod tests;
