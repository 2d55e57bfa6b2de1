//! Sensor models applied to the plant's true values: slower update rate,
//! additive Gaussian noise, quantisation and a sample delay.
//!
//! A [`Sensor`] is called once per control tick with the true value and
//! returns what the controller reads on that tick:
//!
//! 1. **Update rate** ([`RateGate`]): a sensor slower than the loop (the
//!    VL53-class ToF sensor of SOFT updates at tens of Hz, correction
//!    C7) takes a sample only on some ticks; on the others it returns
//!    `None` and the controller predicts (the Kalman filter of SOFT does).
//! 2. **Noise** ([`GaussianNoise`]): zero-mean Gaussian with standard deviation
//!    `noise_std`, drawn from a seeded ChaCha8 generator, so a run repeats bit
//!    for bit with the same seed (pressure transducers: a few hundred Pa).
//! 3. **Quantisation** ([`quantize`]): the noisy value is rounded to the
//!    nearest multiple of `resolution` (the 0.1 um optical encoder of
//!    VERT, a few um for the MTS transducer of SYNC). Rounding to nearest
//!    gives an error uniform in `[-resolution/2, resolution/2]`; a real
//!    incremental encoder truncates counts, an offset of half a count that
//!    no controller here can tell from a zero offset.
//! 4. **Delay** ([`DelayLine`]): the reading sampled at tick `k` is delivered
//!    at tick `k + delay_ticks` (transmission, filtering in the transducer);
//!    during the first `delay_ticks` ticks there is no reading yet (`None`).
//!
//! Units are those of the signal (SI: m, Pa abs, rad); the config does not
//! know them, the section that holds it names the signal. Nothing allocates
//! per tick: the delay ring buffer is allocated once at construction.

use crate::error::{check_count, check_non_negative, check_positive, SimConfigError};
use rand::rngs::ChaCha8Rng;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Rounds `x` to the nearest multiple of `step` (ties away from zero).
///
/// `step <= 0` or non-finite means no quantisation: `x` is returned as is.
/// A NaN or infinite `x` is returned unchanged (NaN stays NaN).
pub fn quantize(x: f64, step: f64) -> f64 {
    if step > 0.0 && step.is_finite() && x.is_finite() {
        (x / step).round() * step
    } else {
        x
    }
}

/// A per-signal seed derived from a scenario's master seed and a name
/// (`derive_seed(seed, "sensor.tof")`), so that every noise source has its
/// own stream and adding a sensor does not shift the others' noise.
///
/// FNV-1a 64 of the name, mixed with the master seed by two SplitMix64
/// finalisers: fixed arithmetic, the same on every platform and version.
pub fn derive_seed(master: u64, name: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in name.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    splitmix64(master ^ splitmix64(h))
}

fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A seeded source of zero-mean Gaussian noise.
///
/// ChaCha8 (`rand`'s `ChaCha8Rng`, seeded with `seed_from_u64`) feeds
/// `rand_distr`'s ziggurat `StandardNormal`; both are value-stable within
/// the pinned minor versions, and a golden-value test fails if a dependency
/// update changes the stream. Not `Clone` (the generator is not): build a
/// second source from the same seed instead.
#[derive(Debug)]
pub struct GaussianNoise {
    std: f64,
    seed: u64,
    rng: ChaCha8Rng,
}

impl GaussianNoise {
    /// Noise with standard deviation `std` (the signal's unit, finite and
    /// `>= 0`; the error names `noise_std`) from the stream of `seed`.
    pub fn new(std: f64, seed: u64) -> Result<Self, SimConfigError> {
        check_non_negative("noise_std", std)?;
        Ok(Self {
            std,
            seed,
            rng: ChaCha8Rng::seed_from_u64(seed),
        })
    }

    /// The standard deviation.
    pub fn std(&self) -> f64 {
        self.std
    }

    /// The next sample, `std * N(0, 1)`. With `std == 0` it returns 0.0 and
    /// draws nothing from the generator.
    pub fn sample(&mut self) -> f64 {
        if self.std == 0.0 {
            return 0.0;
        }
        let z: f64 = StandardNormal.sample(&mut self.rng);
        self.std * z
    }

    /// Restarts the stream from its seed.
    pub fn reset(&mut self) {
        self.rng = ChaCha8Rng::seed_from_u64(self.seed);
    }
}

/// A fixed-length delay: [`DelayLine::push`] returns the value pushed
/// `delay` calls before (or the fill value while the line is filling).
///
/// The ring buffer is allocated once by [`DelayLine::new`]; pushing never
/// allocates.
#[derive(Debug, Clone)]
pub struct DelayLine<T: Copy> {
    buf: Box<[T]>,
    head: usize,
    fill: T,
}

impl<T: Copy> DelayLine<T> {
    /// A line of `delay` samples, initially all `fill`. `delay == 0` passes
    /// values straight through.
    pub fn new(delay: usize, fill: T) -> Self {
        Self {
            buf: vec![fill; delay].into_boxed_slice(),
            head: 0,
            fill,
        }
    }

    /// The delay in samples.
    pub fn delay(&self) -> usize {
        self.buf.len()
    }

    /// Stores `v` and returns the value pushed `delay` calls ago.
    pub fn push(&mut self, v: T) -> T {
        if self.buf.is_empty() {
            return v;
        }
        let out = core::mem::replace(&mut self.buf[self.head], v);
        self.head += 1;
        if self.head == self.buf.len() {
            self.head = 0;
        }
        out
    }

    /// Refills the line with its fill value.
    pub fn reset(&mut self) {
        self.buf.fill(self.fill);
        self.head = 0;
    }
}

/// Decides on which control ticks a sensor slower than the loop samples.
///
/// With `p = control_rate / update_rate` ticks per update (`p >= 1`, not
/// necessarily an integer), update `n` happens on the first tick `k >= n p`
/// (up to a 1e-6-tick tolerance so that an integer `p` computed in floating
/// point gives exact periods): tick 0 samples, the intervals are `floor(p)`
/// or `ceil(p)` ticks and the long-run rate is exactly the update rate, with
/// no drift (`n p` is recomputed, not accumulated).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateGate {
    period_ticks: f64,
    tick: u64,
    updates: u64,
}

impl RateGate {
    /// A gate that opens every `period_ticks` ticks on average; `period_ticks`
    /// must be finite and `>= 1` (checked by [`Sensor::new`]; a smaller or
    /// non-finite value is taken as 1, every tick).
    pub fn new(period_ticks: f64) -> Self {
        let period_ticks = if period_ticks >= 1.0 && period_ticks.is_finite() {
            period_ticks
        } else {
            1.0
        };
        Self {
            period_ticks,
            tick: 0,
            updates: 0,
        }
    }

    /// The average number of ticks per update.
    pub fn period_ticks(&self) -> f64 {
        self.period_ticks
    }

    /// Advances one tick; `true` if the sensor samples on this tick.
    pub fn tick(&mut self) -> bool {
        let due = self.updates as f64 * self.period_ticks;
        let open = self.tick as f64 + 1e-6 >= due;
        if open {
            self.updates += 1;
        }
        self.tick += 1;
        open
    }

    /// Back to tick 0 (which samples).
    pub fn reset(&mut self) {
        self.tick = 0;
        self.updates = 0;
    }
}

/// Largest accepted `delay_ticks`.
pub const MAX_DELAY_TICKS: u32 = 100_000;

/// A sensor's parameters, as a TOML section; every key is optional and the
/// defaults give an ideal sensor (every tick, no noise, no quantisation, no
/// delay):
/// ```toml
/// [sensors.tof]
/// noise_std = 1.0e-3      # m
/// resolution = 1.0e-3     # m
/// delay_ticks = 5
/// update_rate_hz = 30.0
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// Quantisation step in the signal's unit, finite and `>= 0`; 0 = none.
    #[serde(default)]
    pub resolution: f64,
    /// Standard deviation of the additive Gaussian noise in the signal's unit,
    /// finite and `>= 0`; 0 = none.
    #[serde(default)]
    pub noise_std: f64,
    /// Ticks between sampling and delivery, in [0, 100000].
    #[serde(default)]
    pub delay_ticks: u32,
    /// Sampling rate (Hz) when slower than the control loop, in (0,
    /// control rate]; absent = every tick.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub update_rate_hz: Option<f64>,
}

impl SensorConfig {
    /// Checks every field against a loop of period `control_period_s` (s);
    /// errors name the key (`resolution`, `noise_std`, `delay_ticks`,
    /// `update_rate_hz`, or `control_period_s` for a bad period) and the
    /// allowed range.
    pub fn validate(&self, control_period_s: f64) -> Result<(), SimConfigError> {
        check_positive("control_period_s", control_period_s)?;
        check_non_negative("resolution", self.resolution)?;
        check_non_negative("noise_std", self.noise_std)?;
        check_count("delay_ticks", self.delay_ticks, 0, MAX_DELAY_TICKS)?;
        if let Some(rate) = self.update_rate_hz {
            let control_rate = 1.0 / control_period_s;
            check_positive("update_rate_hz", rate)?;
            // A rate within rounding of the control rate means every tick.
            if rate > control_rate * (1.0 + 1e-9) {
                return Err(SimConfigError::new(
                    "update_rate_hz",
                    format!(
                        "must be in (0, {}] (the control rate), got {}",
                        crate::error::Num(control_rate),
                        crate::error::Num(rate)
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// One sensor channel: rate gate, noise, quantisation and delay, in that
/// order (see the module doc). Not `Clone` (see [`GaussianNoise`]).
#[derive(Debug)]
pub struct Sensor {
    config: SensorConfig,
    gate: RateGate,
    noise: GaussianNoise,
    delay: DelayLine<Option<f64>>,
}

impl Sensor {
    /// Validates `config` for a loop of period `control_period_s` (see
    /// [`SensorConfig::validate`]) and seeds the noise with `seed` (use
    /// [`derive_seed`] to give each sensor its own stream). Allocates the
    /// delay buffer once.
    pub fn new(
        config: &SensorConfig,
        control_period_s: f64,
        seed: u64,
    ) -> Result<Self, SimConfigError> {
        config.validate(control_period_s)?;
        let period_ticks = config
            .update_rate_hz
            .map_or(1.0, |rate| (1.0 / (rate * control_period_s)).max(1.0));
        Ok(Self {
            config: *config,
            gate: RateGate::new(period_ticks),
            noise: GaussianNoise::new(config.noise_std, seed)?,
            delay: DelayLine::new(config.delay_ticks as usize, None),
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &SensorConfig {
        &self.config
    }

    /// One control tick: the reading the controller gets, given the true
    /// value now. `None` on ticks without an update (slower sensor) and
    /// during the first `delay_ticks` ticks.
    ///
    /// Noise is drawn only on ticks that sample, one draw per sample, so the
    /// noise sequence does not depend on the delay.
    ///
    /// A NaN or infinite true value is delivered unchanged (noise and
    /// quantisation leave it as it is), so a diverging plant shows in the
    /// measurement rather than being hidden.
    pub fn sample(&mut self, true_value: f64) -> Option<f64> {
        let fresh = if self.gate.tick() {
            let noisy = true_value + self.noise.sample();
            Some(quantize(noisy, self.config.resolution))
        } else {
            None
        };
        self.delay.push(fresh)
    }

    /// Back to the state after construction (tick 0, empty delay line, noise
    /// stream restarted): the same inputs then give the same readings.
    pub fn reset(&mut self) {
        self.gate.reset();
        self.noise.reset();
        self.delay.reset();
    }
}

#[cfg(test)]
mod tests;
