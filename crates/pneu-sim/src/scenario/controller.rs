//! The controller interface of the run loop, and the one controller that
//! belongs to the simulator rather than to pneu-core: the reference
//! cylinder's PD, part of DESIGN.md's benchmark model.
//!
//! pneu-core's controllers (ARC, FSBASMC, the soft-rotary ARC) are wrapped
//! in a type implementing [`Controller`] and a variant of
//! [`ControllerConfig`]; the wrapper maps the measurement and reference
//! slices onto the core controller's inputs and its outputs onto the
//! command slice (valve voltages, PWM duties), and reports the law's terms
//! as diagnostics.

use crate::config::{self, check_range};
use crate::error::SimConfigError;
use crate::scenario::sync_pair::{SyncPairController, SyncPairControllerConfig};
use crate::scenario::{MetricSpec, Source};
use pneu_core::num::clamp_or;
use serde::{Deserialize, Deserializer, Serialize};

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

    /// One control tick.
    fn update(&mut self, input: &ControlInput<'_>, output: &mut ControlOutput<'_>);

    /// The figures of merit for `summary.json` (tracking errors, control
    /// input statistics); the plant's own metrics are added to them.
    fn metrics(&self) -> Vec<MetricSpec>;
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

/// The controller of a scenario, as `[controller]` with `kind = "..."`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ControllerConfig {
    /// The PD of the reference-cylinder benchmark.
    ReferencePd(ReferencePdConfig),
    /// Seed 000's two ARC controllers with synchronisation
    /// ([`crate::scenario::sync_pair`]).
    SyncPair(Box<SyncPairControllerConfig>),
}

impl ControllerConfig {
    /// The TOML spellings of the kinds.
    pub const KINDS: &'static [&'static str] = &["reference_pd", "sync_pair"];

    /// Validates the section (keys relative to `[controller]`) and builds the
    /// controller for the scenario described by `ctx`.
    pub fn build(
        &self,
        ctx: &ControllerContext<'_>,
    ) -> Result<Box<dyn Controller>, SimConfigError> {
        Ok(match self {
            ControllerConfig::ReferencePd(c) => Box::new(ReferencePd::new(c, ctx)?),
            ControllerConfig::SyncPair(c) => Box::new(SyncPairController::new(c, ctx)?),
        })
    }
}

impl<'de> Deserialize<'de> for ControllerConfig {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        config::deserialize_tagged(d, Self::KINDS, |kind, rest| match kind {
            "sync_pair" => SyncPairControllerConfig::from_table(rest)
                .map(|c| ControllerConfig::SyncPair(Box::new(c))),
            _ => config::variant(rest).map(ControllerConfig::ReferencePd),
        })
    }
}

/// The benchmark PD, as `[controller]` with `kind = "reference_pd"`:
/// `u = clamp(kp (x_ref - x) - kd v, u_min, u_max)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferencePdConfig {
    /// Proportional gain [1/m], in [0, 1e6] (benchmark: 100).
    pub kp: f64,
    /// Velocity gain [s/m], in [0, 1e6] (benchmark: 2).
    pub kd: f64,
    /// Lowest command, in [-1e3, 1e3] (benchmark: -1).
    pub u_min: f64,
    /// Highest command, in [u_min, 1e3] (benchmark: 1).
    pub u_max: f64,
}

/// The benchmark PD (part of DESIGN.md's reference-cylinder model).
///
/// Reads the reference `x_ref` and the measurements `x`, `v`; writes the
/// command `u`. A missing measurement (`None`) keeps the last one received
/// (NaN before the first); a NaN control value gives `u = 0` (valve
/// closed). Diagnostics: `error = x_ref - x` and `u_unclamped`.
#[derive(Debug, Clone, Copy)]
pub struct ReferencePd {
    config: ReferencePdConfig,
    x_ref: usize,
    x: f64,
    v: f64,
}

impl ReferencePd {
    /// Validates `config` and resolves `x_ref`; the plant must take exactly
    /// one command `u`.
    pub fn new(
        config: &ReferencePdConfig,
        ctx: &ControllerContext<'_>,
    ) -> Result<Self, SimConfigError> {
        check_range("kp", config.kp, 0.0, true, 1e6, true)?;
        check_range("kd", config.kd, 0.0, true, 1e6, true)?;
        let lo = check_range("u_min", config.u_min, -1e3, true, 1e3, true)?;
        check_range("u_max", config.u_max, lo, true, 1e3, true)?;
        ctx.expect_commands("kind", &["u"])?;
        Ok(Self {
            config: *config,
            x_ref: ctx.reference_index("kind", "x_ref")?,
            x: f64::NAN,
            v: f64::NAN,
        })
    }
}

impl Controller for ReferencePd {
    fn measurement_names(&self) -> Vec<String> {
        vec!["x".into(), "v".into()]
    }

    fn diagnostic_names(&self) -> Vec<String> {
        vec!["error".into(), "u_unclamped".into()]
    }

    fn update(&mut self, input: &ControlInput<'_>, output: &mut ControlOutput<'_>) {
        if let Some(x) = input.measurements.first().copied().flatten() {
            self.x = x;
        }
        if let Some(v) = input.measurements.get(1).copied().flatten() {
            self.v = v;
        }
        let r = input.reference.get(self.x_ref).copied().unwrap_or(f64::NAN);
        let c = &self.config;
        let e = r - self.x;
        let raw = c.kp * e - c.kd * self.v;
        if let Some(u) = output.commands.first_mut() {
            *u = clamp_or(raw, c.u_min, c.u_max, 0.0);
        }
        for (d, value) in output.diagnostics.iter_mut().zip([e, raw]) {
            *d = value;
        }
    }

    fn metrics(&self) -> Vec<MetricSpec> {
        vec![
            MetricSpec::tracking(
                "",
                "m",
                1.0,
                Source::Plant("x".into()),
                Source::Reference("x_ref".into()),
            ),
            MetricSpec::control_input("", "u", Source::Command("u".into())),
        ]
    }
}
