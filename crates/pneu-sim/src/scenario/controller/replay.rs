//! Open-loop replay: the plant gets the commands of a recording instead of
//! a control law's, as `[controller]` with `kind = "replay"`.
//!
//! ```toml
//! [controller]
//! kind = "replay"
//! file = "run.mcap"          # an MCAP log or a CSV table ([`crate::recording`])
//! # format = "mcap"          # "mcap" | "csv" (default: by the file's extension)
//! channel = "/command"       # the MCAP topic; CSV: columns `command.FIELD`
//! # time = "t_s"             # MCAP: JSON time field (s) or "log_time";
//! #                          # CSV: time column (default "t")
//! # start_s = 0.0            # recording time of the run's t = 0 (s)
//! # max_gap_s = 0.0015       # longest sample interval held over (s)
//! [controller.fields]        # plant command = recorded field (optional)
//! u = "u_applied"
//! ```
//!
//! Relative paths are read from the working directory. A plant command
//! without an entry in `[controller.fields]` takes the field
//! `COMMAND_applied` if the channel has it (the command a pneu-sim run
//! applied after its valve faults), else `COMMAND`. Parquet tables are not
//! read (no Parquet reader is a dependency): convert them to CSV.
//!
//! **Interpolation: zero-order hold at the control rate.** The tick at run
//! time `t` applies the last sample whose recording time is at most
//! `start_s + t` (within a millionth of a control period, so that times
//! written as decimals land on their tick), held over the whole control
//! period. A recording at another rate is resampled so: a slower one holds
//! each sample over several ticks, a faster one is decimated (no
//! averaging). Replaying a log of pneu-sim through the same scenario
//! therefore applies every tick's own command, and the plant signals come
//! out bit for bit.
//!
//! **What is refused** (at setup, before anything runs or is written; the
//! error names the file, the channel, and the field and time at fault):
//! a missing file, channel or field; a truncated MCAP file; a time that is
//! not finite or does not increase; a NaN or infinite command (a NaN
//! stretch is reported from its first sample, with its length); a gap
//! between two samples longer than `max_gap_s` (default 1.5 times the
//! recording's median sample interval: jitter passes, a lost sample does
//! not); a recording that starts after `start_s`, or ends more than
//! `max_gap_s` before the run's last tick (shorter than the run); and an
//! MCAP log of pneu-sim written for another plant kind (its commands mean
//! something else: a valve voltage against a normalised command).
//!
//! Measurements: none (sensors given under `[sensors.NAME]` are still
//! sampled and logged). Diagnostics: `recording_t_s`, the recording time of
//! the sample applied. Metrics: `COMMAND_rms`, `COMMAND_mean_abs`,
//! `COMMAND_total_variation` per plant command.

use crate::config::check_range;
use crate::error::SimConfigError;
use crate::metrics::{MetricSpec, Source};
use crate::recording::{RecordedChannel, RecordingFormat};
use crate::scenario::controller::{ControlInput, ControlOutput, Controller, ControllerContext};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Default gap allowance: this many median sample intervals.
pub const GAP_FACTOR: f64 = 1.5;

/// Time tolerance of the hold, as a fraction of the control period.
pub const TIME_TOLERANCE: f64 = 1e-6;

fn default_channel() -> String {
    "/command".into()
}

/// The `[controller]` section of kind `replay` (module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplayControllerConfig {
    /// The recording (MCAP or CSV), relative to the working directory.
    pub file: String,
    /// The file's format (default: by its extension).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub format: Option<RecordingFormat>,
    /// The MCAP topic, or the CSV column prefix (`/command`: columns
    /// `command.FIELD`; `""`: columns by their own names).
    #[serde(default = "default_channel")]
    pub channel: String,
    /// The time field (MCAP, s, or `log_time`) or column (CSV, s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<String>,
    /// Recording time of the run's `t = 0` (s), finite.
    #[serde(default)]
    pub start_s: f64,
    /// Longest interval between two samples the hold bridges (s), in
    /// (0, 1e6] (default: 1.5 median sample intervals).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_gap_s: Option<f64>,
    /// Recorded field per plant command (default: `COMMAND_applied`, else
    /// `COMMAND`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub fields: BTreeMap<String, String>,
}

/// Replays recorded commands (module doc).
#[derive(Debug, Clone)]
pub struct ReplayController {
    file: PathBuf,
    channel: String,
    /// Sample times relative to `start_s` (s), increasing.
    time_s: Vec<f64>,
    /// Per plant command, its samples.
    values: Vec<Vec<f64>>,
    commands: Vec<String>,
    start_s: f64,
    max_gap_s: f64,
    tolerance_s: f64,
    period_s: f64,
    cursor: usize,
    recorded_plant_kind: Option<String>,
}

impl ReplayController {
    /// Reads and checks the recording (module doc) for the plant's
    /// commands. Errors name `file`, `channel`, `fields.COMMAND`,
    /// `start_s` or `max_gap_s`.
    pub fn new(
        config: &ReplayControllerConfig,
        ctx: &ControllerContext<'_>,
    ) -> Result<Self, SimConfigError> {
        let start_s = check_range("start_s", config.start_s, -1e9, true, 1e9, true)?;
        let max_gap = match config.max_gap_s {
            Some(g) => Some(check_range("max_gap_s", g, 0.0, false, 1e6, true)?),
            None => None,
        };
        for key in config.fields.keys() {
            if !ctx.command_names.contains(&key.as_str()) {
                return Err(SimConfigError::new(
                    format!("fields.{key}"),
                    format!(
                        "is not a command of the plant (commands: {})",
                        ctx.command_names.join(", ")
                    ),
                ));
            }
        }
        let file = PathBuf::from(&config.file);
        let rec = RecordedChannel::read(
            &file,
            config.format,
            &config.channel,
            config.time.as_deref(),
        )
        .map_err(|e| SimConfigError::new("file", e.to_string()))?;
        let here = |reason: String| {
            SimConfigError::new(
                "file",
                format!(
                    "recording {}, channel `{}`: {reason}",
                    file.display(),
                    config.channel
                ),
            )
        };
        check_times(&rec.time_s).map_err(&here)?;
        let mut values = Vec::with_capacity(ctx.command_names.len());
        for command in ctx.command_names {
            let field = pick_field(&rec, &config.fields, command).map_err(|reason| {
                let key = if config.fields.contains_key(*command) {
                    format!("fields.{command}")
                } else {
                    "fields".to_owned()
                };
                SimConfigError::new(
                    key,
                    format!(
                        "recording {}, channel `{}`: {reason}",
                        file.display(),
                        config.channel
                    ),
                )
            })?;
            let column = &rec.fields[&field];
            check_finite_values(&field, column, &rec.time_s).map_err(&here)?;
            values.push(column.clone());
        }
        let median = median_interval(&rec.time_s).unwrap_or(ctx.control_period_s);
        let max_gap_s = max_gap.unwrap_or(GAP_FACTOR * median);
        check_gaps(&rec.time_s, max_gap_s, max_gap.is_some()).map_err(&here)?;
        let tolerance_s = TIME_TOLERANCE * ctx.control_period_s;
        let first = rec.time_s[0];
        if first > start_s + tolerance_s {
            return Err(here(format!(
                "starts at t = {first} s, after the run's first tick (start_s = {start_s} s)"
            )));
        }
        Ok(Self {
            recorded_plant_kind: rec.recorded_plant_kind(),
            time_s: rec.time_s.iter().map(|t| t - start_s).collect(),
            values,
            commands: ctx.command_names.iter().map(|c| (*c).to_owned()).collect(),
            file,
            channel: config.channel.clone(),
            start_s,
            max_gap_s,
            tolerance_s,
            period_s: ctx.control_period_s,
            cursor: 0,
        })
    }

    /// The recording's file.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// Recording time of the last sample (s).
    pub fn end_s(&self) -> f64 {
        self.time_s.last().copied().unwrap_or(0.0) + self.start_s
    }
}

/// The recorded field for `command`: the configured one, else
/// `COMMAND_applied`, else `COMMAND`.
fn pick_field(
    rec: &RecordedChannel,
    fields: &BTreeMap<String, String>,
    command: &str,
) -> Result<String, String> {
    let known = || rec.field_names().join(", ");
    if let Some(f) = fields.get(command) {
        return if rec.fields.contains_key(f) {
            Ok(f.clone())
        } else {
            Err(format!("has no field `{f}` (fields: {})", known()))
        };
    }
    let applied = format!("{command}_applied");
    for f in [applied.as_str(), command] {
        if rec.fields.contains_key(f) {
            return Ok(f.to_owned());
        }
    }
    Err(format!(
        "has no field `{applied}` or `{command}` for the plant command `{command}` \
         (fields: {}); name one in [controller.fields]",
        known()
    ))
}

/// Times finite and strictly increasing.
fn check_times(t: &[f64]) -> Result<(), String> {
    for (i, &ti) in t.iter().enumerate() {
        if !ti.is_finite() {
            return Err(format!(
                "the time of sample {i} is {ti}, not a finite number"
            ));
        }
        if i > 0 && ti <= t[i - 1] {
            return Err(format!(
                "the time does not increase at sample {i}: t = {ti} s after t = {} s",
                t[i - 1]
            ));
        }
    }
    Ok(())
}

/// Every value finite; the first bad one is named with the length of its
/// stretch.
fn check_finite_values(field: &str, v: &[f64], t: &[f64]) -> Result<(), String> {
    let Some(i) = v.iter().position(|x| !x.is_finite()) else {
        return Ok(());
    };
    let len = v[i..].iter().take_while(|x| !x.is_finite()).count();
    let end = t.get(i + len - 1).copied().unwrap_or(f64::NAN);
    Err(format!(
        "field `{field}` is {} from t = {} s (sample {i}) to t = {end} s ({len} samples); \
         a replayed command must be finite",
        v[i], t[i]
    ))
}

/// The median interval between samples, if there are two or more.
fn median_interval(t: &[f64]) -> Option<f64> {
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if d.is_empty() {
        return None;
    }
    d.sort_by(f64::total_cmp);
    Some(d[d.len() / 2])
}

fn check_gaps(t: &[f64], max_gap_s: f64, configured: bool) -> Result<(), String> {
    for w in t.windows(2) {
        if w[1] - w[0] > max_gap_s {
            let rule = if configured {
                "max_gap_s".to_owned()
            } else {
                format!("max_gap_s, by default {GAP_FACTOR} median sample intervals")
            };
            return Err(format!(
                "a gap of {} s from t = {} s to t = {} s, longer than {max_gap_s} s ({rule}); \
                 set controller.max_gap_s to hold over it",
                w[1] - w[0],
                w[0],
                w[1]
            ));
        }
    }
    Ok(())
}

impl Controller for ReplayController {
    fn measurement_names(&self) -> Vec<String> {
        Vec::new()
    }

    fn diagnostic_names(&self) -> Vec<String> {
        vec!["recording_t_s".into()]
    }

    fn check_run(&self, ticks: u64, plant_kind: &str) -> Result<(), SimConfigError> {
        if let Some(kind) = &self.recorded_plant_kind {
            if kind != plant_kind {
                return Err(SimConfigError::new(
                    "file",
                    format!(
                        "recording {} was written by a scenario whose plant is of kind `{kind}`, \
                         but this scenario's plant is `{plant_kind}`: its commands mean \
                         something else",
                        self.file.display()
                    ),
                ));
            }
        }
        let last_tick = ticks.saturating_sub(1) as f64 * self.period_s;
        let end = self.time_s.last().copied().unwrap_or(0.0);
        if last_tick - end > self.max_gap_s + self.tolerance_s {
            return Err(SimConfigError::new(
                "file",
                format!(
                    "recording {}, channel `{}`: ends at t = {} s, but the run's last tick \
                     is at t = {} s ({ticks} ticks of {} s from start_s = {} s): shorten \
                     duration_s to at most {} s or give a longer recording",
                    self.file.display(),
                    self.channel,
                    self.end_s(),
                    last_tick + self.start_s,
                    self.period_s,
                    self.start_s,
                    end + self.period_s
                ),
            ));
        }
        Ok(())
    }

    fn update(&mut self, input: &ControlInput<'_>, output: &mut ControlOutput<'_>) {
        let limit = input.t + self.tolerance_s;
        while self
            .time_s
            .get(self.cursor + 1)
            .is_some_and(|&next| next <= limit)
        {
            self.cursor += 1;
        }
        for (c, track) in output.commands.iter_mut().zip(&self.values) {
            if let Some(&v) = track.get(self.cursor) {
                *c = v;
            }
        }
        if let (Some(d), Some(&t)) = (output.diagnostics.first_mut(), self.time_s.get(self.cursor))
        {
            *d = t + self.start_s;
        }
    }

    fn metrics(&self) -> Vec<MetricSpec> {
        self.commands
            .iter()
            .map(|c| MetricSpec::control_input("", c, Source::Command(c.clone())))
            .collect()
    }
}

#[cfg(test)]
mod tests;
