//! Streaming figures of merit: constant memory whatever the run's length.
//!
//! An [`Accumulator`] takes one sample per control tick and keeps the count,
//! compensated sums of the value, its absolute value and its square, the
//! extremes, the total variation and a time integral. From those it gives
//! the papers' figures:
//!
//! - tracking error `e = y - y_ref`: maximum absolute, RMS `sqrt(mean e^2)`
//!   and mean absolute error (SOFT Table I: rotation and pressure MAE and
//!   RMSE; SYNC and VERT: maximum and RMS error);
//! - control input `u`: RMS and mean absolute value (SOFT Table I, "PWM
//!   MA" and "PWM RMS") and total variation `sum |u_k - u_(k-1)|` (how
//!   smooth the command is, chattering shows here);
//! - air mass consumed: the integral of the supply mass flow (kg/s) over
//!   time, [`Accumulator::push_dt`]. The plant's mass flow changes between
//!   ticks; a plant that integrates the consumed mass as a state of its RK4
//!   gets the exact value, and can report it with [`Stat::Last`].
//!
//! A [`Metrics`] collection names its accumulators' outputs with flat dotted
//! keys (`cyl1.rms_error_m`) and produces the `BTreeMap<String, f64>` of
//! `summary.json`'s `metrics` object. Keys carry their unit (`_m`, `_deg`,
//! `_kpa`); a per-accumulator scale converts the SI samples at output (rad to
//! deg, Pa to kPa), so the simulation pushes SI values only.
//!
//! Non-finite samples: a NaN or infinite sample makes every statistic of its
//! accumulator NaN (a diverged run must not look good), and is counted
//! ([`Accumulator::non_finite_count`]). An accumulator without samples gives
//! NaN too. `serde_json` writes NaN as `null`.

use std::collections::BTreeMap;
use std::fmt;

/// Neumaier-compensated sum: the error stays at a few ulps of the total over
/// any number of terms, instead of growing with the count.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Sum {
    s: f64,
    c: f64,
}

impl Sum {
    fn add(&mut self, x: f64) {
        let t = self.s + x;
        if self.s.abs() >= x.abs() {
            self.c += (self.s - t) + x;
        } else {
            self.c += (x - t) + self.s;
        }
        self.s = t;
    }

    fn value(&self) -> f64 {
        self.s + self.c
    }
}

/// A statistic an [`Accumulator`] can report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stat {
    /// `max |x|`.
    MaxAbs,
    /// `sqrt(mean x^2)`.
    Rms,
    /// `mean |x|`.
    MeanAbs,
    /// `mean x`.
    Mean,
    /// `min x`.
    Min,
    /// `max x`.
    Max,
    /// `sum |x_k - x_(k-1)|`.
    TotalVariation,
    /// `sum x_k dt_k` over the samples pushed with [`Accumulator::push_dt`].
    Integral,
    /// The last sample.
    Last,
    /// The number of samples (not scaled).
    Count,
}

/// Streaming statistics of one signal (see the module doc). O(1) memory and
/// time per sample, no allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accumulator {
    n: u64,
    non_finite: u64,
    sum: Sum,
    sum_abs: Sum,
    sum_sq: Sum,
    integral: Sum,
    tv: Sum,
    max_abs: f64,
    min: f64,
    max: f64,
    last: Option<f64>,
}

impl Default for Accumulator {
    fn default() -> Self {
        Self::new()
    }
}

impl Accumulator {
    /// An empty accumulator.
    pub const fn new() -> Self {
        Self {
            n: 0,
            non_finite: 0,
            sum: Sum { s: 0.0, c: 0.0 },
            sum_abs: Sum { s: 0.0, c: 0.0 },
            sum_sq: Sum { s: 0.0, c: 0.0 },
            integral: Sum { s: 0.0, c: 0.0 },
            tv: Sum { s: 0.0, c: 0.0 },
            max_abs: 0.0,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            last: None,
        }
    }

    /// Adds one sample. A NaN or infinite `x` is counted as non-finite and
    /// makes every statistic NaN from then on.
    pub fn push(&mut self, x: f64) {
        self.n += 1;
        if !x.is_finite() {
            self.non_finite += 1;
        }
        self.sum.add(x);
        self.sum_abs.add(x.abs());
        self.sum_sq.add(x * x);
        if let Some(prev) = self.last {
            self.tv.add((x - prev).abs());
        }
        // `f64::max` ignores NaN; the non-finite count covers that case.
        self.max_abs = self.max_abs.max(x.abs());
        self.min = self.min.min(x);
        self.max = self.max.max(x);
        self.last = Some(x);
    }

    /// Adds one sample held over `dt` seconds: [`push`](Self::push) plus
    /// `x * dt` to the integral (a left Riemann sum for a zero-order-held
    /// signal). A non-finite or negative `dt` counts as a non-finite sample.
    pub fn push_dt(&mut self, x: f64, dt: f64) {
        self.push(x);
        if !(dt.is_finite() && dt >= 0.0) {
            self.non_finite += 1;
        }
        self.integral.add(x * dt);
    }

    /// Number of samples.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// Number of non-finite samples (and bad `dt`s) seen.
    pub fn non_finite_count(&self) -> u64 {
        self.non_finite
    }

    fn valid(&self) -> bool {
        self.n > 0 && self.non_finite == 0
    }

    fn or_nan(&self, v: f64) -> f64 {
        if self.valid() {
            v
        } else {
            f64::NAN
        }
    }

    /// `max |x|`; NaN when empty or after a non-finite sample.
    pub fn max_abs(&self) -> f64 {
        self.or_nan(self.max_abs)
    }

    /// `sqrt(mean x^2)`; NaN when empty or after a non-finite sample.
    pub fn rms(&self) -> f64 {
        self.or_nan((self.sum_sq.value() / self.n as f64).max(0.0).sqrt())
    }

    /// `mean |x|`; NaN when empty or after a non-finite sample.
    pub fn mean_abs(&self) -> f64 {
        self.or_nan(self.sum_abs.value() / self.n as f64)
    }

    /// `mean x`; NaN when empty or after a non-finite sample.
    pub fn mean(&self) -> f64 {
        self.or_nan(self.sum.value() / self.n as f64)
    }

    /// `min x`; NaN when empty or after a non-finite sample.
    pub fn min(&self) -> f64 {
        self.or_nan(self.min)
    }

    /// `max x`; NaN when empty or after a non-finite sample.
    pub fn max(&self) -> f64 {
        self.or_nan(self.max)
    }

    /// `sum |x_k - x_(k-1)|` (0 for one sample); NaN when empty or after a
    /// non-finite sample.
    pub fn total_variation(&self) -> f64 {
        self.or_nan(self.tv.value())
    }

    /// `sum x_k dt_k` of the [`push_dt`](Self::push_dt) samples; NaN when
    /// empty or after a non-finite sample or `dt`.
    pub fn integral(&self) -> f64 {
        self.or_nan(self.integral.value())
    }

    /// The last sample (NaN when empty; the last sample itself may be NaN).
    pub fn last(&self) -> f64 {
        self.last.unwrap_or(f64::NAN)
    }

    /// The statistic `stat` (see the individual methods).
    pub fn stat(&self, stat: Stat) -> f64 {
        match stat {
            Stat::MaxAbs => self.max_abs(),
            Stat::Rms => self.rms(),
            Stat::MeanAbs => self.mean_abs(),
            Stat::Mean => self.mean(),
            Stat::Min => self.min(),
            Stat::Max => self.max(),
            Stat::TotalVariation => self.total_variation(),
            Stat::Integral => self.integral(),
            Stat::Last => self.last(),
            Stat::Count => self.n as f64,
        }
    }

    /// Back to empty.
    pub fn reset(&mut self) {
        *self = Self::new();
    }
}

/// A key rejected by [`Metrics`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MetricsError {
    /// Two outputs with the same key.
    DuplicateKey(String),
    /// An empty key, or one with an empty dotted segment (`a..b`, `.a`).
    BadKey(String),
    /// A scale that is NaN, infinite or zero.
    BadScale(String),
}

impl fmt::Display for MetricsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MetricsError::DuplicateKey(k) => write!(f, "metric key `{k}` is registered twice"),
            MetricsError::BadKey(k) => {
                write!(f, "metric key `{k}` is empty or has an empty segment")
            }
            MetricsError::BadScale(k) => {
                write!(f, "metric `{k}` has a scale that is zero or not finite")
            }
        }
    }
}

impl std::error::Error for MetricsError {}

/// Handle of an accumulator registered in a [`Metrics`] collection.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MetricId(usize);

#[derive(Debug, Clone)]
struct Entry {
    acc: Accumulator,
    outputs: Vec<(Stat, String)>,
    scale: f64,
}

/// Joins a prefix and a name with a dot; an empty prefix gives the name
/// alone (`key("cyl1", "u_rms") == "cyl1.u_rms"`, `key("", "u_rms") ==
/// "u_rms"`).
pub fn key(prefix: &str, name: &str) -> String {
    if prefix.is_empty() {
        name.to_owned()
    } else {
        format!("{prefix}.{name}")
    }
}

/// The statistics of a tracking error and the stem of each key.
const TRACKING_STATS: [(Stat, &str); 3] = [
    (Stat::MaxAbs, "max_abs_error"),
    (Stat::Rms, "rms_error"),
    (Stat::MeanAbs, "mean_abs_error"),
];

/// The statistics of a control input and the suffix of each key.
const CONTROL_INPUT_STATS: [(Stat, &str); 3] = [
    (Stat::Rms, "rms"),
    (Stat::MeanAbs, "mean_abs"),
    (Stat::TotalVariation, "total_variation"),
];

/// `(statistic, key(prefix, name(part)))` for each `(statistic, part)`.
fn stat_keys(
    prefix: &str,
    stats: &[(Stat, &str)],
    name: impl Fn(&str) -> String,
) -> Vec<(Stat, String)> {
    stats
        .iter()
        .map(|(stat, part)| (*stat, key(prefix, &name(part))))
        .collect()
}

/// The keys of a tracking error in the unit `unit` (`"m"`):
/// `{prefix}.max_abs_error_{unit}`, `{prefix}.rms_error_{unit}`,
/// `{prefix}.mean_abs_error_{unit}` (no prefix: `max_abs_error_m`...).
pub fn tracking_keys(prefix: &str, unit: &str) -> Vec<(Stat, String)> {
    stat_keys(prefix, &TRACKING_STATS, |stem| format!("{stem}_{unit}"))
}

/// The keys of a control input named `name` (`"u"`):
/// `{prefix}.{name}_rms`, `{prefix}.{name}_mean_abs`,
/// `{prefix}.{name}_total_variation`.
pub fn control_input_keys(prefix: &str, name: &str) -> Vec<(Stat, String)> {
    stat_keys(prefix, &CONTROL_INPUT_STATS, |stat| {
        format!("{name}_{stat}")
    })
}

/// A named collection of accumulators producing flat dotted keys.
///
/// Registration allocates (at setup); [`push`](Self::push) does not.
#[derive(Debug, Clone, Default)]
pub struct Metrics {
    entries: Vec<Entry>,
}

impl Metrics {
    /// An empty collection.
    pub fn new() -> Self {
        Self::default()
    }

    /// Registers an accumulator that reports `outputs` (statistic and full
    /// key each), every statistic but [`Stat::Count`] multiplied by `scale`
    /// at output (`180 / pi` for rad to deg, `1e-3` for Pa to kPa).
    pub fn add<K: AsRef<str>>(
        &mut self,
        outputs: &[(Stat, K)],
        scale: f64,
    ) -> Result<MetricId, MetricsError> {
        for (i, (_, k)) in outputs.iter().enumerate() {
            let k = k.as_ref();
            if k.is_empty() || k.split('.').any(str::is_empty) {
                return Err(MetricsError::BadKey(k.to_owned()));
            }
            let taken = self
                .entries
                .iter()
                .flat_map(|e| e.outputs.iter())
                .any(|(_, other)| other == k)
                || outputs[..i].iter().any(|(_, other)| other.as_ref() == k);
            if taken {
                return Err(MetricsError::DuplicateKey(k.to_owned()));
            }
        }
        if !(scale.is_finite() && scale != 0.0) {
            let first = outputs.first().map_or("", |(_, k)| k.as_ref());
            return Err(MetricsError::BadScale(first.to_owned()));
        }
        self.entries.push(Entry {
            acc: Accumulator::new(),
            outputs: outputs
                .iter()
                .map(|(s, k)| (*s, k.as_ref().to_owned()))
                .collect(),
            scale,
        });
        Ok(MetricId(self.entries.len() - 1))
    }

    /// A tracking error in the unit `unit` (`"m"`), keys
    /// [`tracking_keys`].
    pub fn tracking_error(
        &mut self,
        prefix: &str,
        unit: &str,
        scale: f64,
    ) -> Result<MetricId, MetricsError> {
        self.add(&tracking_keys(prefix, unit), scale)
    }

    /// A control input named `name` (`"u"`), keys [`control_input_keys`].
    pub fn control_input(&mut self, prefix: &str, name: &str) -> Result<MetricId, MetricsError> {
        self.add(&control_input_keys(prefix, name), 1.0)
    }

    /// Adds a sample to accumulator `id` (see [`Accumulator::push`]). An id
    /// from another collection that is out of range is ignored.
    pub fn push(&mut self, id: MetricId, x: f64) {
        if let Some(e) = self.entries.get_mut(id.0) {
            e.acc.push(x);
        }
    }

    /// Adds a sample held over `dt` (see [`Accumulator::push_dt`]).
    pub fn push_dt(&mut self, id: MetricId, x: f64, dt: f64) {
        if let Some(e) = self.entries.get_mut(id.0) {
            e.acc.push_dt(x, dt);
        }
    }

    /// The accumulator behind `id`.
    pub fn get(&self, id: MetricId) -> Option<&Accumulator> {
        self.entries.get(id.0).map(|e| &e.acc)
    }

    /// Every output, keyed and scaled, sorted by key.
    pub fn summary(&self) -> BTreeMap<String, f64> {
        let mut out = BTreeMap::new();
        for e in &self.entries {
            for (stat, k) in &e.outputs {
                let v = e.acc.stat(*stat);
                let v = if *stat == Stat::Count { v } else { v * e.scale };
                out.insert(k.clone(), v);
            }
        }
        out
    }

    /// Empties every accumulator, keeping the registrations.
    pub fn reset(&mut self) {
        for e in &mut self.entries {
            e.acc.reset();
        }
    }
}

/// Where a metric reads its value each tick.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// A reference signal by name (`x_ref`).
    Reference(String),
    /// A true plant signal by name (`x`, `p_a`).
    Plant(String),
    /// A measurement by name (NaN while the sensor delivers nothing).
    Measurement(String),
    /// A controller command by name, as the controller computed it (before a
    /// stuck-valve fault).
    Command(String),
    /// A controller estimate by name.
    Estimate(String),
    /// A controller diagnostic by name.
    Diagnostic(String),
}

/// The signal a metric accumulates.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MetricSignal {
    /// One source.
    Value(Source),
    /// `a - b` (a tracking error `y - y_ref`, a synchronisation error
    /// `x_1 - x_2`).
    Difference(Source, Source),
}

/// When a metric samples its signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sampling {
    /// Once per control tick, at the tick time (before the plant advances).
    EveryTick,
    /// Once, from the plant at the end of the run (a consumed air mass).
    Final,
}

/// One figure of merit of `summary.json`: a signal, when to sample it, and
/// the statistics to report under which flat dotted keys (scaled by
/// `scale` at output: rad to deg, Pa to kPa).
#[derive(Debug, Clone, PartialEq)]
pub struct MetricSpec {
    /// The signal.
    pub signal: MetricSignal,
    /// When it is sampled.
    pub sampling: Sampling,
    /// `(statistic, key)` pairs.
    pub outputs: Vec<(Stat, String)>,
    /// Output scale (SI samples times `scale`).
    pub scale: f64,
}

impl MetricSpec {
    /// The tracking error `actual - desired` in unit `unit`, keys
    /// [`tracking_keys`].
    pub fn tracking(prefix: &str, unit: &str, scale: f64, actual: Source, desired: Source) -> Self {
        Self {
            signal: MetricSignal::Difference(actual, desired),
            sampling: Sampling::EveryTick,
            outputs: tracking_keys(prefix, unit),
            scale,
        }
    }

    /// A control input, keys [`control_input_keys`].
    pub fn control_input(prefix: &str, name: &str, command: Source) -> Self {
        Self {
            signal: MetricSignal::Value(command),
            sampling: Sampling::EveryTick,
            outputs: control_input_keys(prefix, name),
            scale: 1.0,
        }
    }

    /// The value of `source` at the end of the run, under `key`.
    pub fn final_value(key: &str, source: Source) -> Self {
        Self {
            signal: MetricSignal::Value(source),
            sampling: Sampling::Final,
            outputs: vec![(Stat::Last, key.to_owned())],
            scale: 1.0,
        }
    }
}

#[cfg(test)]
mod tests;
