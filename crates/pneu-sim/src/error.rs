//! The configuration error of the simulator: a dotted key and a reason.
//!
//! pneu-core's [`pneu_core::ConfigError`] is `Copy` and names a field with a
//! `&'static str`, as a `no_std` crate must. The simulator validates configs
//! read from TOML files and `--set key.path=value` overrides, where the key is
//! only known at run time (`faults[2].end_s`, `sensors.tof.update_rate_hz`) and
//! the message should say the allowed range and the value found. So its error
//! owns a `String` key and reason; validation happens once at setup, never per
//! tick, so the allocation costs nothing that matters.

use core::fmt;

/// A rejected simulator configuration value: which key and why.
///
/// `key` is the dotted path of the value as written in the config
/// (`"delay_ticks"`, `"faults[1].end_s"`); a loader that nests a config in a
/// larger file prepends its section with [`SimConfigError::prefixed`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SimConfigError {
    /// The offending key, dotted (`faults[0].start_s`).
    pub key: String,
    /// What is wrong and what is allowed (`must be in [0, 10000], got 20000`).
    pub reason: String,
}

impl SimConfigError {
    /// An error for `key` with a human-readable `reason`.
    pub fn new(key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            reason: reason.into(),
        }
    }

    /// The same error with `prefix` prepended to the key: `prefixed("sensors.tof")`
    /// turns `delay_ticks` into `sensors.tof.delay_ticks`, and a key that starts
    /// with an index (`[2].end_s`) is joined without a dot. An empty prefix
    /// changes nothing.
    pub fn prefixed(mut self, prefix: &str) -> Self {
        if prefix.is_empty() {
            return self;
        }
        self.key = if self.key.is_empty() {
            prefix.to_owned()
        } else if self.key.starts_with('[') {
            format!("{prefix}{}", self.key)
        } else {
            format!("{prefix}.{}", self.key)
        };
        self
    }
}

impl fmt::Display for SimConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // The key as an excerpt: a key path of user text thousands of
        // characters long must not push the reason out of a bounded message.
        write!(
            f,
            "invalid `{}`: {}",
            crate::text::excerpt(&self.key),
            self.reason
        )
    }
}

impl std::error::Error for SimConfigError {}

impl From<pneu_core::ConfigError> for SimConfigError {
    fn from(e: pneu_core::ConfigError) -> Self {
        Self::new(e.field, e.kind.describe())
    }
}

/// A number as error messages print it: the shortest digits that read back
/// as the same `f64`, written plainly (`0.1`, `101325`, `600000`, `-1.5`,
/// `0.0001`) unless the plain form is more than three characters longer
/// than the exponent form (`1e300`, `1e-300`, `1.5e-7`, `2e6`); `NaN`, `inf`,
/// `-inf`. `{}` alone would print every digit of `1e300`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        if x.is_nan() {
            return f.write_str("NaN");
        }
        if x.is_infinite() {
            return f.write_str(if x > 0.0 { "inf" } else { "-inf" });
        }
        // Both are Rust's shortest round-trip digits.
        let plain = format!("{x}");
        let exp = format!("{x:e}");
        f.write_str(if plain.len() <= exp.len() + 3 {
            &plain
        } else {
            &exp
        })
    }
}

/// Checks that `x` is finite; the reason quotes the value found.
pub fn check_finite(key: &str, x: f64) -> Result<f64, SimConfigError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(SimConfigError::new(
            key,
            format!("must be a finite number, got {}", Num(x)),
        ))
    }
}

/// Checks that `x` is finite and that `holds(x)`; the reason is "must be
/// `rule`, got `x`".
fn check_rule(
    key: &str,
    x: f64,
    holds: bool,
    rule: impl fmt::Display,
) -> Result<f64, SimConfigError> {
    check_finite(key, x)?;
    if holds {
        Ok(x)
    } else {
        Err(SimConfigError::new(
            key,
            format!("must be {rule}, got {}", Num(x)),
        ))
    }
}

/// Checks that `x` is finite and `> 0`.
pub fn check_positive(key: &str, x: f64) -> Result<f64, SimConfigError> {
    check_rule(key, x, x > 0.0, "greater than 0")
}

/// Checks that `x` is finite and `>= 0`.
pub fn check_non_negative(key: &str, x: f64) -> Result<f64, SimConfigError> {
    check_rule(key, x, x >= 0.0, "0 or greater")
}

/// Checks that `x` is finite and inside the closed interval `[lo, hi]`.
pub fn check_in_closed(key: &str, x: f64, lo: f64, hi: f64) -> Result<f64, SimConfigError> {
    let holds = x >= lo && x <= hi;
    check_rule(key, x, holds, format_args!("in [{}, {}]", Num(lo), Num(hi)))
}

/// Checks that the count `n` is inside the closed interval `[lo, hi]`.
pub fn check_count(key: &str, n: u32, lo: u32, hi: u32) -> Result<u32, SimConfigError> {
    if (lo..=hi).contains(&n) {
        Ok(n)
    } else {
        Err(SimConfigError::new(
            key,
            format!("must be in [{lo}, {hi}], got {n}"),
        ))
    }
}

#[cfg(test)]
mod tests;
