//! The benchmark PD of the reference-cylinder benchmark
//! (docs/reference-cylinder.md), as `[controller]` with
//! `kind = "reference_pd"`.

use crate::config::{check_closed, check_range};
use crate::error::SimConfigError;
use crate::metrics::{MetricSpec, Source};
use crate::scenario::controller::{
    position_loop_metrics, ControlInput, ControlOutput, Controller, ControllerContext, HeldReading,
    OutputLimits,
};
use pneu_core::num::clamp_or;
use serde::{Deserialize, Serialize};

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
    /// Highest command, in (u_min, 1e3] (benchmark: 1): an empty range would
    /// make the law a constant command.
    pub u_max: f64,
}

/// The benchmark PD (part of the reference-cylinder benchmark, docs/reference-cylinder.md).
///
/// Reads the reference `x_ref` and the measurements `x`, `v`; writes the
/// command `u`. A missing measurement (`None`) keeps the last one received
/// for up to [`MAX_HOLD_S`](super::MAX_HOLD_S) (NaN before the first and after that); a NaN
/// control value gives `u = 0` (valve closed). No other fault policy (the
/// benchmark law): no flag, no ramp. Diagnostics: `error = x_ref - x` and
/// `u_unclamped`.
#[derive(Debug, Clone, Copy)]
pub struct ReferencePd {
    config: ReferencePdConfig,
    x_ref: usize,
    x: HeldReading,
    v: HeldReading,
}

impl ReferencePd {
    /// Validates `config` and resolves `x_ref`; the plant must take exactly
    /// one command `u`.
    pub fn new(
        config: &ReferencePdConfig,
        ctx: &ControllerContext<'_>,
    ) -> Result<Self, SimConfigError> {
        check_closed("kp", config.kp, 0.0, 1e6)?;
        check_closed("kd", config.kd, 0.0, 1e6)?;
        let lo = check_closed("u_min", config.u_min, -1e3, 1e3)?;
        check_range("u_max", config.u_max, lo, false, 1e3, true)?;
        ctx.expect_commands("kind", &["u"])?;
        Ok(Self {
            config: *config,
            x_ref: ctx.reference_index("kind", "x_ref")?,
            x: HeldReading::new(ctx.control_period_s),
            v: HeldReading::new(ctx.control_period_s),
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

    fn signal_description(&self, name: &str) -> Option<String> {
        match name {
            "error" => Some("m (x_ref - x, from the held position)".into()),
            "u_unclamped" => {
                Some("valve command kp e - kd v before the clamp to [u_min, u_max]".into())
            }
            _ => None,
        }
    }

    /// Both: the error and the unclamped command are computed from the held
    /// position and velocity.
    fn lost_reading_diagnostics(&self) -> Vec<String> {
        self.diagnostic_names()
    }

    fn update(&mut self, input: &ControlInput<'_>, output: &mut ControlOutput<'_>) {
        let x = self.x.update(input.measurements.first().copied().flatten());
        let v = self.v.update(input.measurements.get(1).copied().flatten());
        let r = input.reference.get(self.x_ref).copied().unwrap_or(f64::NAN);
        let c = &self.config;
        let e = r - x;
        let raw = c.kp * e - c.kd * v;
        if let Some(u) = output.commands.first_mut() {
            *u = clamp_or(raw, c.u_min, c.u_max, 0.0);
        }
        for (d, value) in output.diagnostics.iter_mut().zip([e, raw]) {
            *d = value;
        }
    }

    /// `u` within `[u_min, u_max]`.
    fn output_limits(&self) -> Vec<OutputLimits> {
        vec![OutputLimits {
            command: 0,
            min: self.config.u_min,
            max: self.config.u_max,
            min_key: "u_min",
            max_key: "u_max",
        }]
    }

    fn metrics(&self) -> Vec<MetricSpec> {
        position_loop_metrics(Source::Command("u".into()))
    }
}
