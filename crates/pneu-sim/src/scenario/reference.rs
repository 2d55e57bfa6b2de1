//! Reference trajectories: what the controller tracks, evaluated at each
//! tick time.
//!
//! A reference produces named signals (logged on `/reference`); a
//! controller picks the ones it needs by name at setup. New trajectories
//! (the step through trajectory initialisation of SYNC, the 5th-order
//! polynomial of VERT, the soft-rotary cases of SOFT) are variants of
//! [`ReferenceConfig`] returning a `Box<dyn` [`Reference`]`>`.

use crate::config::{self, check_closed, check_range};
use crate::error::SimConfigError;
use pneu_core::trajectory::{Poly5, Poly5Config, SmoothStep, SmoothStepConfig, Trajectory};
use serde::{Deserialize, Deserializer, Serialize};
use std::f64::consts::PI;

/// A reference trajectory (object safe).
pub trait Reference {
    /// The signal names, valid log field names, fixed at construction.
    fn names(&self) -> Vec<String>;

    /// Writes the signals at time `t` (s) into `out` (in [`names`](Self::names)
    /// order). NaN `t` gives NaN signals. Must not allocate.
    fn eval(&self, t: f64, out: &mut [f64]);
}

/// The reference of a scenario, as `[reference]` with `kind = "..."`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ReferenceConfig {
    /// A sinusoid.
    Sine(SineConfig),
    /// A 5th-order (minimum-jerk) point-to-point move, then a hold.
    Poly5(Poly5RefConfig),
    /// A step through the third-order trajectory initialiser (SYNC).
    SmoothStep(SmoothStepRefConfig),
}

impl ReferenceConfig {
    /// The TOML spellings of the kinds.
    pub const KINDS: &'static [&'static str] = &["sine", "poly5", "smooth_step"];

    /// Validates the section (keys relative to `[reference]`) and builds
    /// the reference.
    pub fn build(&self) -> Result<Box<dyn Reference>, SimConfigError> {
        Ok(match self {
            ReferenceConfig::Sine(c) => Box::new(Sine::new(c)?),
            ReferenceConfig::Poly5(c) => Box::new(Poly5Ref::new(c)?),
            ReferenceConfig::SmoothStep(c) => Box::new(SmoothStepRef::new(c)?),
        })
    }
}

impl<'de> Deserialize<'de> for ReferenceConfig {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        config::deserialize_tagged(d, Self::KINDS, |kind, rest| match kind {
            "poly5" => config::variant(rest).map(ReferenceConfig::Poly5),
            "smooth_step" => config::variant(rest).map(ReferenceConfig::SmoothStep),
            _ => config::variant(rest).map(ReferenceConfig::Sine),
        })
    }
}

/// `y(t) = offset + amplitude sin(2 pi frequency_hz t + phase)`, as
/// `[reference]` with `kind = "sine"`; in the unit of the plant signal
/// `output` (m for a position).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SineConfig {
    /// The plant signal the reference is for (`x`): the signals are named
    /// `{output}_ref`, `{output}_ref_dot`, `{output}_ref_ddot`. A name of
    /// the form `[A-Za-z_][A-Za-z0-9_]*`, at most 32 characters.
    pub output: String,
    /// Mean value, in [-1e6, 1e6].
    pub offset: f64,
    /// Amplitude, in [-1e6, 1e6].
    pub amplitude: f64,
    /// Frequency (Hz), in [0, 1e4].
    pub frequency_hz: f64,
    /// Phase (rad), in [-1e3, 1e3].
    pub phase: f64,
}

/// The names of a reference's `N` signals for the plant signal `output`
/// (the value and its first `N - 1` derivatives, `N` at most 4):
/// `{output}_ref`, `{output}_ref_dot`, `{output}_ref_ddot`,
/// `{output}_ref_dddot`.
fn signal_names<const N: usize>(output: &str) -> [String; N] {
    const SUFFIXES: [&str; 4] = ["", "_dot", "_ddot", "_dddot"];
    core::array::from_fn(|i| format!("{output}_ref{}", SUFFIXES[i]))
}

/// Writes `values` into `out` (as many as both hold).
fn write_values<const N: usize>(out: &mut [f64], values: [f64; N]) {
    for (o, v) in out.iter_mut().zip(values) {
        *o = v;
    }
}

/// Checks the `output` key of a reference: `[A-Za-z_][A-Za-z0-9_]*`, at
/// most 32 characters.
fn check_output_name(name: &str) -> Result<(), SimConfigError> {
    let mut chars = name.chars();
    let valid = matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
        && name.len() <= 32;
    if valid {
        Ok(())
    } else {
        Err(SimConfigError::new(
            "output",
            format!("must be a name of the form [A-Za-z_][A-Za-z0-9_]*, at most 32 characters, got `{name}`"),
        ))
    }
}

/// A step from `start` to `end` through the trajectory initialiser
/// `w^3 / (s + w)^3` (SYNC section IV: "a step to 0.3 m through the
/// trajectory initialisation"; pneu-core's [`SmoothStep`], whose doc gives
/// the closed form), as `[reference]` with `kind = "smooth_step"`; in the
/// unit of the plant signal `output` (m for a position).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SmoothStepRefConfig {
    /// The plant signal the reference is for (`x`): the signals are named
    /// `{output}_ref`, `{output}_ref_dot`, `{output}_ref_ddot`,
    /// `{output}_ref_dddot` (the ARC motion controller needs the jerk).
    pub output: String,
    /// Value before the step, in [-1e6, 1e6] (SYNC: 0 m).
    pub start: f64,
    /// Step target, in [-1e6, 1e6] (SYNC: 0.3 m).
    pub end: f64,
    /// Triple pole w of the initialiser (rad/s), in (0, 1e4] (SYNC does
    /// not give it; pneu-core's preset is 4 rad/s: 95 % of the step after
    /// 1.6 s).
    pub pole_rad_s: f64,
}

/// The smooth step with its first three derivatives.
#[derive(Debug, Clone)]
pub struct SmoothStepRef {
    step: SmoothStep<f64>,
    names: [String; 4],
}

impl SmoothStepRef {
    /// Validates `config`; errors name `output`, `start`, `end`,
    /// `pole_rad_s`.
    pub fn new(config: &SmoothStepRefConfig) -> Result<Self, SimConfigError> {
        let name = &config.output;
        check_output_name(name)?;
        check_closed("start", config.start, -1e6, 1e6)?;
        check_closed("end", config.end, -1e6, 1e6)?;
        check_range("pole_rad_s", config.pole_rad_s, 0.0, false, 1e4, true)?;
        let step = SmoothStep::new(SmoothStepConfig {
            start: config.start,
            end: config.end,
            pole_rad_s: config.pole_rad_s,
        })
        .map_err(|e| SimConfigError::new("pole_rad_s", e.to_string()))?;
        Ok(Self {
            step,
            names: signal_names(name),
        })
    }
}

impl Reference for SmoothStepRef {
    fn names(&self) -> Vec<String> {
        self.names.to_vec()
    }

    /// `[y, y', y'', y''']` of [`SmoothStep::sample`]: `t < 0` or NaN gives
    /// the start at rest (pneu-core's policy), `t` large the end at rest.
    fn eval(&self, t: f64, out: &mut [f64]) {
        let r = self.step.sample(t);
        write_values(out, [r.pos, r.vel, r.acc, r.jerk]);
    }
}

/// A sinusoidal reference with its first two derivatives.
#[derive(Debug, Clone)]
pub struct Sine {
    config: SineConfig,
    omega: f64,
    names: [String; 3],
}

impl Sine {
    /// Validates `config`.
    pub fn new(config: &SineConfig) -> Result<Self, SimConfigError> {
        let name = &config.output;
        check_output_name(name)?;
        check_closed("offset", config.offset, -1e6, 1e6)?;
        check_closed("amplitude", config.amplitude, -1e6, 1e6)?;
        check_closed("frequency_hz", config.frequency_hz, 0.0, 1e4)?;
        check_closed("phase", config.phase, -1e3, 1e3)?;
        Ok(Self {
            omega: 2.0 * PI * config.frequency_hz,
            names: signal_names(name),
            config: config.clone(),
        })
    }
}

impl Reference for Sine {
    fn names(&self) -> Vec<String> {
        self.names.to_vec()
    }

    /// `[y, y', y'']` at `t`: `offset + A sin(w t + phi)`, `A w cos(..)`,
    /// `-A w^2 sin(..)` with `w = 2 pi f`.
    fn eval(&self, t: f64, out: &mut [f64]) {
        let c = &self.config;
        let (s, co) = (self.omega * t + c.phase).sin_cos();
        let values = [
            c.offset + c.amplitude * s,
            c.amplitude * self.omega * co,
            -c.amplitude * self.omega * self.omega * s,
        ];
        write_values(out, values);
    }
}

/// The 5th-order point-to-point move of VERT section 4 (200 mm in 2 s),
/// as `[reference]` with `kind = "poly5"`: from `start` at rest, starting
/// at `t0_s`, to `end` at rest `duration_s` later, held before and after
/// ([`pneu_core::trajectory::Poly5`]: `x = x0 + D (10 tau^3 - 15 tau^4 + 6
/// tau^5)`, `tau = (t - t0) / T`). Signals `{output}_ref`,
/// `{output}_ref_dot`, `{output}_ref_ddot`, `{output}_ref_dddot` (position,
/// velocity, acceleration, jerk: FSBASMC needs the jerk, VERT eq. 20).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Poly5RefConfig {
    /// The plant signal the reference is for (`x`), as for `sine`.
    pub output: String,
    /// Start position, in [-1e6, 1e6] (m for a position).
    pub start: f64,
    /// End position, in [-1e6, 1e6].
    pub end: f64,
    /// Time the move starts (s), in [0, 1e6].
    pub t0_s: f64,
    /// Duration of the move (s), in (0, 1e6].
    pub duration_s: f64,
}

/// A [`Poly5RefConfig`] reference.
#[derive(Debug, Clone)]
pub struct Poly5Ref {
    path: Poly5<f64>,
    t0: f64,
    names: [String; 4],
}

impl Poly5Ref {
    /// Validates `config`.
    pub fn new(config: &Poly5RefConfig) -> Result<Self, SimConfigError> {
        let name = &config.output;
        check_output_name(name)?;
        check_closed("start", config.start, -1e6, 1e6)?;
        check_closed("end", config.end, -1e6, 1e6)?;
        check_closed("t0_s", config.t0_s, 0.0, 1e6)?;
        check_range("duration_s", config.duration_s, 0.0, false, 1e6, true)?;
        let path = Poly5::new(Poly5Config {
            start: config.start,
            end: config.end,
            duration: config.duration_s,
        })?;
        Ok(Self {
            path,
            t0: config.t0_s,
            names: signal_names(name),
        })
    }
}

impl Reference for Poly5Ref {
    fn names(&self) -> Vec<String> {
        self.names.to_vec()
    }

    /// Position, velocity, acceleration and jerk at `t`; before `t0_s` the
    /// start, after the move the end, both at rest (zero derivatives); NaN
    /// `t` gives NaN signals.
    fn eval(&self, t: f64, out: &mut [f64]) {
        let values = if t.is_nan() {
            [f64::NAN; 4]
        } else {
            let r = self.path.sample(t - self.t0);
            [r.pos, r.vel, r.acc, r.jerk]
        };
        write_values(out, values);
    }
}

#[cfg(test)]
mod tests;
