//! Streaming figures of merit: constant memory whatever the run's length.
//!
//! An [`Accumulator`] takes one sample per control tick and keeps the count,
//! compensated sums of the value, its absolute value and its square, the
//! extremes, the total variation and a time integral. From those it gives
//! the papers' figures:
//!
//! - tracking error `e = y - y_ref`: maximum absolute, RMS `sqrt(mean e^2)`
//!   and mean absolute error (seed 001 Table I: rotation and pressure MAE and
//!   RMSE; seeds 000 and 002: maximum and RMS error);
//! - control input `u`: RMS and mean absolute value (seed 001 Table I, "PWM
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
    pub fn add(&mut self, outputs: &[(Stat, &str)], scale: f64) -> Result<MetricId, MetricsError> {
        for (i, (_, k)) in outputs.iter().enumerate() {
            if k.is_empty() || k.split('.').any(str::is_empty) {
                return Err(MetricsError::BadKey((*k).to_owned()));
            }
            let taken = self
                .entries
                .iter()
                .flat_map(|e| e.outputs.iter())
                .any(|(_, other)| other == k)
                || outputs[..i].iter().any(|(_, other)| other == k);
            if taken {
                return Err(MetricsError::DuplicateKey((*k).to_owned()));
            }
        }
        if !(scale.is_finite() && scale != 0.0) {
            let first = outputs.first().map_or("", |(_, k)| *k);
            return Err(MetricsError::BadScale(first.to_owned()));
        }
        self.entries.push(Entry {
            acc: Accumulator::new(),
            outputs: outputs.iter().map(|(s, k)| (*s, (*k).to_owned())).collect(),
            scale,
        });
        Ok(MetricId(self.entries.len() - 1))
    }

    /// A tracking error in the unit `unit` (`"m"`): keys
    /// `{prefix}.max_abs_error_{unit}`, `{prefix}.rms_error_{unit}` and
    /// `{prefix}.mean_abs_error_{unit}` (no prefix: `max_abs_error_m`...).
    pub fn tracking_error(
        &mut self,
        prefix: &str,
        unit: &str,
        scale: f64,
    ) -> Result<MetricId, MetricsError> {
        let max = key(prefix, &format!("max_abs_error_{unit}"));
        let rms = key(prefix, &format!("rms_error_{unit}"));
        let mae = key(prefix, &format!("mean_abs_error_{unit}"));
        self.add(
            &[
                (Stat::MaxAbs, &max),
                (Stat::Rms, &rms),
                (Stat::MeanAbs, &mae),
            ],
            scale,
        )
    }

    /// A control input named `name` (`"u"`): keys `{prefix}.{name}_rms`,
    /// `{prefix}.{name}_mean_abs` and `{prefix}.{name}_total_variation`.
    pub fn control_input(&mut self, prefix: &str, name: &str) -> Result<MetricId, MetricsError> {
        let rms = key(prefix, &format!("{name}_rms"));
        let ma = key(prefix, &format!("{name}_mean_abs"));
        let tv = key(prefix, &format!("{name}_total_variation"));
        self.add(
            &[
                (Stat::Rms, &rms),
                (Stat::MeanAbs, &ma),
                (Stat::TotalVariation, &tv),
            ],
            1.0,
        )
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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs().max(1.0)
    }

    #[test]
    fn hand_computed_sequence() {
        let mut a = Accumulator::new();
        for x in [3.0, -4.0, 1.0, 0.0] {
            a.push(x);
        }
        assert_eq!(a.count(), 4);
        assert_eq!(a.max_abs(), 4.0);
        assert_eq!(a.mean_abs(), 2.0); // (3 + 4 + 1 + 0) / 4
        assert_eq!(a.rms(), (26.0f64 / 4.0).sqrt()); // 9 + 16 + 1 + 0
        assert_eq!(a.mean(), 0.0);
        assert_eq!(a.min(), -4.0);
        assert_eq!(a.max(), 3.0);
        assert_eq!(a.total_variation(), 13.0); // 7 + 5 + 1
        assert_eq!(a.last(), 0.0);
        assert_eq!(a.non_finite_count(), 0);
    }

    #[test]
    fn sinusoid_rms_over_whole_periods() {
        // A sin(2 pi k / N) sampled over whole periods: the mean square is
        // exactly A^2 / 2 (N >= 3), the mean |x| is (2 / N) cot(pi / N) A
        // (sum of sin(2 pi k / N) over a half period is cot(pi / N)), which
        // tends to 2A / pi, and with N divisible by 4 the peaks are sampled,
        // so the total variation is 4A per period minus the final step
        // A sin(2 pi / N) back to zero that is not taken.
        let amp = 0.05;
        let n_per = 1000;
        let mut a = Accumulator::new();
        for k in 0..7 * n_per {
            a.push(amp * (2.0 * PI * k as f64 / n_per as f64).sin());
        }
        let n = n_per as f64;
        assert!(close(a.rms(), amp / 2f64.sqrt(), 1e-12), "{}", a.rms());
        let mae = 2.0 / n / (PI / n).tan() * amp;
        assert!(close(a.mean_abs(), mae, 1e-12), "{} {mae}", a.mean_abs());
        assert!(close(a.mean_abs(), 2.0 * amp / PI, 1e-5));
        assert!(close(a.max_abs(), amp, 1e-12));
        assert!(a.mean().abs() < 1e-15);
        let tv = 28.0 * amp - amp * (2.0 * PI / n).sin();
        assert!(
            close(a.total_variation(), tv, 1e-12),
            "{} {tv}",
            a.total_variation()
        );
    }

    #[test]
    fn integral_of_a_held_flow() {
        // 2e-4 kg/s for 0.5 s then 1e-4 kg/s for 1 s at dt = 1 ms: 2e-4 kg.
        let mut a = Accumulator::new();
        for k in 0..1500 {
            a.push_dt(if k < 500 { 2e-4 } else { 1e-4 }, 1e-3);
        }
        assert!(close(a.integral(), 2e-4, 1e-12), "{}", a.integral());
        let mut b = Accumulator::new();
        b.push_dt(1.0, -1e-3);
        assert!(b.integral().is_nan());
    }

    #[test]
    fn non_finite_samples_poison_the_statistics() {
        let mut a = Accumulator::new();
        assert!(a.rms().is_nan() && a.max_abs().is_nan() && a.last().is_nan());
        a.push(1.0);
        a.push(f64::NAN);
        a.push(2.0);
        assert_eq!(a.non_finite_count(), 1);
        for s in [
            Stat::MaxAbs,
            Stat::Rms,
            Stat::MeanAbs,
            Stat::TotalVariation,
            Stat::Max,
        ] {
            assert!(a.stat(s).is_nan(), "{s:?}");
        }
        assert_eq!(a.stat(Stat::Count), 3.0);
        assert_eq!(a.last(), 2.0);
        let mut b = Accumulator::new();
        b.push(f64::INFINITY);
        assert!(b.max_abs().is_nan());
        b.reset();
        b.push(1.0);
        assert_eq!(b.max_abs(), 1.0);
    }

    #[test]
    fn compensated_sums_stay_exact_over_long_runs() {
        // 1e7 samples of 0.1: a naive sum drifts by ~1e-9 relative.
        let mut a = Accumulator::new();
        for _ in 0..10_000_000 {
            a.push(0.1);
        }
        assert!(
            (a.mean() - 0.1).abs() <= 2.0 * f64::EPSILON * 0.1,
            "{}",
            a.mean()
        );
        assert!(
            (a.rms() - 0.1).abs() <= 2.0 * f64::EPSILON * 0.1,
            "{}",
            a.rms()
        );
    }

    proptest! {
        #[test]
        fn streaming_matches_batch_formulas(xs in proptest::collection::vec(-1e3f64..1e3, 1..200)) {
            let mut a = Accumulator::new();
            for &x in &xs { a.push(x); }
            let n = xs.len() as f64;
            let rms = (xs.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
            let mae = xs.iter().map(|x| x.abs()).sum::<f64>() / n;
            let max = xs.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let tv: f64 = xs.windows(2).map(|w| (w[1] - w[0]).abs()).sum();
            prop_assert!(close(a.rms(), rms, 1e-12));
            prop_assert!(close(a.mean_abs(), mae, 1e-12));
            prop_assert_eq!(a.max_abs(), max);
            prop_assert!(close(a.total_variation(), tv, 1e-12));
            // Invariants: mean |x| <= rms <= max |x|.
            prop_assert!(a.mean_abs() <= a.rms() * (1.0 + 1e-12));
            prop_assert!(a.rms() <= a.max_abs() * (1.0 + 1e-12));
        }
    }

    #[test]
    fn collection_produces_dotted_scaled_keys() {
        let mut m = Metrics::new();
        let e1 = m.tracking_error("cyl1", "m", 1.0).unwrap();
        let u1 = m.control_input("cyl1", "u").unwrap();
        let top = m.tracking_error("", "m", 1.0).unwrap();
        let rot = m
            .add(
                &[
                    (Stat::MeanAbs, "a1.fixed.rotation_mae_deg"),
                    (Stat::Rms, "a1.fixed.rotation_rmse_deg"),
                ],
                180.0 / PI,
            )
            .unwrap();
        let air = m
            .add(
                &[(Stat::Integral, "air_mass_kg"), (Stat::Count, "ticks")],
                1.0,
            )
            .unwrap();
        for k in 0..4 {
            let s = if k % 2 == 0 { 1.0 } else { -1.0 };
            m.push(e1, 1e-3 * s);
            m.push(u1, 2.0 * s);
            m.push(top, 3e-3);
            m.push(rot, PI / 180.0 * s);
            m.push_dt(air, 1e-4, 1e-3);
        }
        let s = m.summary();
        let keys: Vec<&str> = s.keys().map(|k| k.as_str()).collect();
        assert_eq!(
            keys,
            [
                "a1.fixed.rotation_mae_deg",
                "a1.fixed.rotation_rmse_deg",
                "air_mass_kg",
                "cyl1.max_abs_error_m",
                "cyl1.mean_abs_error_m",
                "cyl1.rms_error_m",
                "cyl1.u_mean_abs",
                "cyl1.u_rms",
                "cyl1.u_total_variation",
                "max_abs_error_m",
                "mean_abs_error_m",
                "rms_error_m",
                "ticks",
            ]
        );
        assert_eq!(s["cyl1.max_abs_error_m"], 1e-3);
        assert_eq!(s["cyl1.u_rms"], 2.0);
        assert_eq!(s["cyl1.u_total_variation"], 12.0);
        assert!(close(s["a1.fixed.rotation_rmse_deg"], 1.0, 1e-12));
        assert!(close(s["air_mass_kg"], 4e-7, 1e-12));
        assert_eq!(s["ticks"], 4.0);
        assert_eq!(s["rms_error_m"], 3e-3);
        assert_eq!(m.get(u1).unwrap().count(), 4);
        m.reset();
        assert!(m.summary()["cyl1.u_rms"].is_nan());
        // NaN serialises as null in summary.json.
        assert!(serde_json::to_string(&m.summary())
            .unwrap()
            .contains("\"cyl1.u_rms\":null"));
    }

    #[test]
    fn collection_rejects_bad_keys_and_scales() {
        let mut m = Metrics::new();
        m.tracking_error("cyl1", "m", 1.0).unwrap();
        assert_eq!(
            m.tracking_error("cyl1", "m", 1.0).unwrap_err(),
            MetricsError::DuplicateKey("cyl1.max_abs_error_m".into())
        );
        assert_eq!(
            m.add(&[(Stat::Rms, "a"), (Stat::Max, "a")], 1.0)
                .unwrap_err(),
            MetricsError::DuplicateKey("a".into())
        );
        assert!(matches!(
            m.add(&[(Stat::Rms, "a..b")], 1.0),
            Err(MetricsError::BadKey(_))
        ));
        assert!(matches!(
            m.add(&[(Stat::Rms, "")], 1.0),
            Err(MetricsError::BadKey(_))
        ));
        assert!(matches!(
            m.add(&[(Stat::Rms, "z")], f64::NAN),
            Err(MetricsError::BadScale(_))
        ));
        assert!(matches!(
            m.add(&[(Stat::Rms, "z")], 0.0),
            Err(MetricsError::BadScale(_))
        ));
        assert!(m.add(&[(Stat::Rms, "z")], -1.0).is_ok());
    }
}
