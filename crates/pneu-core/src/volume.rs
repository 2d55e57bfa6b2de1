//! Volume estimator of seed 001 section III-C (eq. 10-11, Fig. 3): a Kalman
//! filter on the time-of-flight distance `l` gives `l` and `dl/dt`, then
//! `V_a = K_l1 l + K_l0` (eq. 10) and `dV_a/dt = K_l1 dl/dt` (eq. 11, whose
//! noise term `K_l1 delta_l` the controller treats as a bounded
//! uncertainty).
//!
//! # Units of K_l1, K_l0 (seed 001 eq. 10, DESIGN.md erratum 7)
//! The seed prints `[K_l1, K_l0] = [0.0362, -1.6307]` without units. We
//! read `l` in mm (what VL53-class sensors report) and `V_a` in units of
//! `10^4 mm^3 = 10 cm^3` (the axis multiplier of an FEM volume in mm^3):
//! `K_l1 = 0.0362 * 1e-5 m^3 / 1e-3 m = 3.62e-4 m^2` (an effective wall area
//! of 3.6 cm^2) and `K_l0 = -1.6307e-5 m^3`. Over the preset's distance range
//! 80-160 mm this gives 12.7-41.6 cm^3 (at 100 mm, 19.9 cm^3): tens of cm^3
//! that change by tens of percent, as the erratum asks. The other readings
//! give implausible volumes: mm and cm^3 (2 cm^3 at 100 mm, smaller than
//! the sensor), mm and m^3, or m and anything (negative below 45 m).
//! [`VolumeEstimatorConfig::seed001`] is this reading, converted to SI.
//!
//! # Model
//! Constant-velocity process model, state `x = [l, l']` [m, m/s], driven by
//! continuous white acceleration of power spectral density `q`
//! (`accel_psd`, m^2/s^3), discretised exactly:
//! `F = [[1, dt], [0, 1]]`, `Q = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]`.
//! Measurement `z = l + noise`, variance `r = distance_std^2`.
//! The ToF sensor updates at tens of Hz, slower than the control loop:
//! [`predict`](VolumeEstimator::predict) runs every control tick and
//! [`update`](VolumeEstimator::update) when a sample arrives
//! ([`step`](VolumeEstimator::step) does both).
//!
//! # Robustness
//! - **Gating**: a sample whose normalised innovation squared
//!   `NIS = (z - l)^2 / (P_ll + r)` exceeds `gate_nis` (chi-square, 1 degree
//!   of freedom: 9 is the 3-sigma gate, p = 0.27 %) is rejected and counted;
//!   so is any sample outside `[distance_min, distance_max]`. This is what
//!   rejects the seed's scenario a2 (a hand in the beam). A missing (`None`)
//!   or non-finite sample is counted as missing. Either way the step is
//!   predict-only.
//! - **Re-acquisition**: the variance growth during predict-only steps
//!   widens the gate, but the variance cap can stop it short of a persistent
//!   offset (a sensor knocked to a new position, a tuning with small `q`):
//!   the filter would then reject every sample forever. Rule: when
//!   `reacquire_after` consecutive gated rejections all lie within
//!   `reacquire_spread` of each other (their max - min; a consistent new
//!   level, not the scattered readings of a hand in the beam), the filter
//!   restarts at the last of them (`l = z`, `l' = 0`,
//!   `P = diag(r, initial_rate_std^2)`) and counts a re-acquisition. A
//!   rejected sample that breaks the spread restarts the run at itself;
//!   an accepted sample ends the run; out-of-range and missing samples
//!   leave it as it is.
//! - **Covariance**: Joseph-form update, symmetric by construction (one
//!   off-diagonal element is stored, the Joseph product's two are averaged),
//!   variances clamped to `[0, var_max_*]` and the covariance
//!   `|P_ll'| <= sqrt(P_ll P_l'l')`, so P stays positive semi-definite and
//!   bounded; `P_ll + r >= r > 0` keeps the gain finite. A prediction that
//!   would overflow resets P to its caps.
//! - The distance estimate is kept inside `[distance_min, distance_max]`;
//!   the config requires a positive volume at both ends, so `V_a > 0`
//!   always (the pressure dynamics divide by it).

use crate::error::{bounds, finite, in_closed, non_negative, positive, ConfigError, ErrorKind};
use crate::num::{clamp_or, Real};

/// `K_l1` of seed 001 eq. 10 in SI [m^3/m = m^2]: 0.0362 read as
/// `10^4 mm^3` per mm (module doc).
pub const K_L1_SEED001: f64 = 0.0362 * 1.0e-5 / 1.0e-3;
/// `K_l0` of seed 001 eq. 10 in SI [m^3]: -1.6307 read as `10^4 mm^3`.
pub const K_L0_SEED001: f64 = -1.6307 * 1.0e-5;

/// Configuration of [`VolumeEstimator`] (SI units).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VolumeEstimatorConfig<T> {
    /// `K_l1` of eq. 10 [m^2], finite (the slope dV/dl).
    pub k_l1: T,
    /// `K_l0` of eq. 10 [m^3], finite.
    pub k_l0: T,
    /// Smallest plausible distance \[m\], >= 0; `k_l1 distance_min + k_l0` must
    /// be > 0 (else `OutOfRange`).
    pub distance_min: T,
    /// Largest plausible distance \[m\], > `distance_min`; the volume there must
    /// be > 0 too (else `OutOfRange`).
    pub distance_max: T,
    /// Prior distance before the first sample \[m\], in
    /// `[distance_min, distance_max]`; its variance is `var_max_distance`.
    pub initial_distance: T,
    /// Standard deviation of the ToF noise \[m\], > 0.
    pub distance_std: T,
    /// Power spectral density q of the white acceleration driving the
    /// constant-velocity model [m^2/s^3], >= 0 (0: no process noise).
    pub accel_psd: T,
    /// Standard deviation of the rate at start and after a re-acquisition
    /// [m/s], >= 0.
    pub initial_rate_std: T,
    /// NIS gate (chi-square, 1 degree of freedom) [-], > 0.
    pub gate_nis: T,
    /// Consecutive consistent rejections that trigger a re-acquisition, >= 1
    /// (`u32::MAX`: never in practice).
    pub reacquire_after: u32,
    /// Largest spread (max - min) of those rejections \[m\], >= 0.
    pub reacquire_spread: T,
    /// Cap on the distance variance [m^2], > 0.
    pub var_max_distance: T,
    /// Cap on the rate variance [(m/s)^2], > 0.
    pub var_max_rate: T,
}

impl<T: Real> VolumeEstimatorConfig<T> {
    /// Seed 001's actuator: `K_l1`, `K_l0` = [`K_L1_SEED001`],
    /// [`K_L0_SEED001`]; the values the seed does not give are our choices
    /// for a VL53-class sensor inside that actuator:
    /// - distance range 80-160 mm (12.7-41.6 cm^3), prior 120 mm;
    /// - noise 2 mm (VL53L0X/L1X ranging at short distance);
    /// - q = 1e-4 m^2/s^3: with samples every T = 33 ms the steady-state
    ///   filter has the bandwidth `w0 = (q / (r T))^(1/4)` = 5.2 rad/s,
    ///   position noise `sqrt(sqrt(2) q^(1/4) (r T)^(3/4))` = 1.0 mm (from
    ///   2 mm) and lag `a / w0^2` = 0.3 mm under 8 mm/s^2 (a 20 mm, 0.1 Hz
    ///   motion);
    /// - 3-sigma gate (NIS 9), re-acquisition after 10 rejected samples
    ///   (0.33 s at 30 Hz) within 12 mm (6 sigma of the noise, above the
    ///   expected 3.1-sigma range of 10 noise samples);
    /// - variance caps (40 mm)^2, three of which cover the whole range, so a
    ///   long outage never locks the gate, and (0.5 m/s)^2; initial rate std
    ///   50 mm/s.
    pub fn seed001() -> Self {
        Self {
            k_l1: T::of(K_L1_SEED001),
            k_l0: T::of(K_L0_SEED001),
            distance_min: T::of(0.080),
            distance_max: T::of(0.160),
            initial_distance: T::of(0.120),
            distance_std: T::of(0.002),
            accel_psd: T::of(1.0e-4),
            initial_rate_std: T::of(0.05),
            gate_nis: T::of(9.0),
            reacquire_after: 10,
            reacquire_spread: T::of(0.012),
            var_max_distance: T::of(0.040 * 0.040),
            var_max_rate: T::of(0.25),
        }
    }

    /// Checks every field (see each field's doc); the error names the field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        finite("k_l1", self.k_l1)?;
        finite("k_l0", self.k_l0)?;
        non_negative("distance_min", self.distance_min)?;
        bounds(
            "distance_min",
            self.distance_min,
            "distance_max",
            self.distance_max,
        )?;
        if self.distance_min >= self.distance_max {
            return Err(ConfigError::new("distance_min", ErrorKind::BoundsReversed));
        }
        for (field, l) in [
            ("distance_min", self.distance_min),
            ("distance_max", self.distance_max),
        ] {
            let v = self.k_l1 * l + self.k_l0;
            if !v.is_finite() || v <= T::zero() {
                return Err(ConfigError::new(field, ErrorKind::OutOfRange));
            }
        }
        in_closed(
            "initial_distance",
            self.initial_distance,
            self.distance_min,
            self.distance_max,
        )?;
        positive("distance_std", self.distance_std)?;
        positive("distance_std", self.distance_std * self.distance_std)?;
        non_negative("accel_psd", self.accel_psd)?;
        non_negative("initial_rate_std", self.initial_rate_std)?;
        finite(
            "initial_rate_std",
            self.initial_rate_std * self.initial_rate_std,
        )?;
        positive("gate_nis", self.gate_nis)?;
        if self.reacquire_after == 0 {
            return Err(ConfigError::new("reacquire_after", ErrorKind::OutOfRange));
        }
        non_negative("reacquire_spread", self.reacquire_spread)?;
        positive("var_max_distance", self.var_max_distance)?;
        positive("var_max_rate", self.var_max_rate)?;
        Ok(())
    }
}

/// Estimated distance, volume and their rates, with the variances.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VolumeEstimate<T> {
    /// Distance `l` \[m\].
    pub distance: T,
    /// Rate `dl/dt` [m/s].
    pub distance_rate: T,
    /// Volume `V_a = K_l1 l + K_l0` [m^3] (eq. 10), > 0.
    pub volume: T,
    /// Volume rate `dV_a/dt = K_l1 dl/dt` [m^3/s] (eq. 11).
    pub volume_rate: T,
    /// Variance of `l` [m^2].
    pub distance_var: T,
    /// Variance of `dl/dt` [(m/s)^2].
    pub rate_var: T,
}

/// What [`VolumeEstimator::update`] did with a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum UpdateOutcome<T> {
    /// Used; `nis` is its normalised innovation squared.
    Accepted {
        /// Normalised innovation squared [-].
        nis: T,
    },
    /// Refused by the NIS gate (predict-only step).
    Rejected {
        /// Normalised innovation squared [-], > `gate_nis`.
        nis: T,
    },
    /// Outside `[distance_min, distance_max]`: refused (predict-only step).
    OutOfRange,
    /// The last of a run of consistent rejections: the filter restarted at
    /// this sample.
    Reacquired,
    /// `None` or a non-finite value (predict-only step).
    Missing,
}

/// Counters of [`VolumeEstimator::update`] outcomes. Each update increments
/// exactly one of `accepted`, `rejected`, `missing`, `reacquired`
/// (saturating); `out_of_range` counts the subset of `rejected` refused for
/// being outside the distance range.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct VolumeCounters {
    /// Samples used.
    pub accepted: u64,
    /// Samples refused (gate or range).
    pub rejected: u64,
    /// Of which outside the distance range.
    pub out_of_range: u64,
    /// `None` or non-finite samples.
    pub missing: u64,
    /// Re-acquisitions (the sample that triggered each).
    pub reacquired: u64,
}

/// The seed 001 volume estimator: constant-velocity Kalman filter on the ToF
/// distance with NIS gating, re-acquisition and bounded covariance (module
/// doc), then eq. 10-11.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VolumeEstimator<T> {
    config: VolumeEstimatorConfig<T>,
    r: T,
    l: T,
    v: T,
    p11: T,
    p12: T,
    p22: T,
    run_len: u32,
    run_min: T,
    run_max: T,
    counters: VolumeCounters,
}

impl<T: Real> VolumeEstimator<T> {
    /// Builds the estimator at its prior: `l = initial_distance`, `l' = 0`,
    /// `P = diag(var_max_distance, initial_rate_std^2)` (so the first
    /// in-range sample passes the gate when the caps cover the range).
    pub fn new(config: VolumeEstimatorConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        let mut s = Self {
            config,
            r: config.distance_std * config.distance_std,
            l: config.initial_distance,
            v: T::zero(),
            p11: T::zero(),
            p12: T::zero(),
            p22: T::zero(),
            run_len: 0,
            run_min: T::zero(),
            run_max: T::zero(),
            counters: VolumeCounters::default(),
        };
        s.reset();
        Ok(s)
    }

    /// The configuration in use.
    pub fn config(&self) -> &VolumeEstimatorConfig<T> {
        &self.config
    }

    /// Retunes, keeping the state (the distance clamped into the new range,
    /// the covariance into the new caps, the rejection run cleared); an
    /// invalid config is refused and the estimator left unchanged.
    pub fn set_config(&mut self, config: VolumeEstimatorConfig<T>) -> Result<(), ConfigError> {
        config.validate()?;
        self.config = config;
        self.r = config.distance_std * config.distance_std;
        self.clamp_distance();
        self.condition();
        self.run_len = 0;
        Ok(())
    }

    /// Back to the prior of [`new`](Self::new), counters cleared.
    pub fn reset(&mut self) {
        let c = self.config;
        self.l = c.initial_distance;
        self.v = T::zero();
        self.p11 = c.var_max_distance;
        self.p12 = T::zero();
        self.p22 = c.initial_rate_std * c.initial_rate_std;
        self.run_len = 0;
        self.counters = VolumeCounters::default();
        self.condition();
    }

    /// Restarts at distance `l` \[m\] (clamped into the range) with zero rate
    /// and `P = diag(r, initial_rate_std^2)`; counters kept. A non-finite `l`
    /// is ignored.
    pub fn reset_to(&mut self, l: T) {
        if l.is_finite() {
            self.restart(l);
        }
    }

    fn restart(&mut self, l: T) {
        self.l = l;
        self.v = T::zero();
        self.p11 = self.r;
        self.p12 = T::zero();
        self.p22 = self.config.initial_rate_std * self.config.initial_rate_std;
        self.run_len = 0;
        self.clamp_distance();
        self.condition();
    }

    /// The outcome counters.
    pub fn counters(&self) -> VolumeCounters {
        self.counters
    }

    /// The current estimate (eq. 10-11).
    pub fn estimate(&self) -> VolumeEstimate<T> {
        VolumeEstimate {
            distance: self.l,
            distance_rate: self.v,
            volume: self.config.k_l1 * self.l + self.config.k_l0,
            volume_rate: self.config.k_l1 * self.v,
            distance_var: self.p11,
            rate_var: self.p22,
        }
    }

    /// Keeps `l` in range; at a bound, an outward rate is zeroed.
    fn clamp_distance(&mut self) {
        let (lo, hi) = (self.config.distance_min, self.config.distance_max);
        if self.l <= lo {
            self.l = lo;
            self.v = self.v.max(T::zero());
        } else if self.l >= hi {
            self.l = hi;
            self.v = self.v.min(T::zero());
        }
    }

    /// Symmetric by construction; variances into `[0, cap]` (NaN to the
    /// cap), covariance into `+-sqrt(P_ll P_l'l')` (NaN to 0): PSD, bounded.
    fn condition(&mut self) {
        let c = &self.config;
        self.p11 = clamp_or(self.p11, T::zero(), c.var_max_distance, c.var_max_distance);
        self.p22 = clamp_or(self.p22, T::zero(), c.var_max_rate, c.var_max_rate);
        // |P_ll'| <= sqrt(P_ll P_l'l'), compared squared: the sqrt only runs
        // when the bound is violated (or P_ll' is NaN).
        let lim2 = self.p11 * self.p22;
        if self.p12.is_nan() || self.p12 * self.p12 > lim2 {
            let lim = lim2.sqrt();
            self.p12 = clamp_or(self.p12, -lim, lim, T::zero());
        }
    }

    /// Advances the estimate by `dt` \[s\] (constant-velocity model, exact
    /// `F`, `Q`). Non-finite or non-positive `dt`: nothing happens. A step
    /// so long that `P` overflows sets `P` to its caps; the distance stays
    /// in range (an outward rate is zeroed at a bound).
    #[inline]
    pub fn predict(&mut self, dt: T) {
        if !(dt.is_finite() && dt > T::zero()) {
            return;
        }
        let q = self.config.accel_psd;
        let dt2 = dt * dt;
        let dt3 = dt2 * dt;
        let p11 = self.p11 + (dt + dt) * self.p12 + dt2 * self.p22 + q * dt3 / T::of(3.0);
        let p12 = self.p12 + dt * self.p22 + q * dt2 * T::of(0.5);
        let p22 = self.p22 + q * dt;
        if p11.is_finite() && p12.is_finite() && p22.is_finite() {
            self.p11 = p11;
            self.p12 = p12;
            self.p22 = p22;
        } else {
            self.p11 = self.config.var_max_distance;
            self.p12 = T::zero();
            self.p22 = self.config.var_max_rate;
        }
        let l = self.l + self.v * dt;
        // Finite or +-inf (huge dt): the clamp brings it back into range.
        self.l = if l.is_nan() { self.l } else { l };
        self.clamp_distance();
        self.condition();
    }

    /// Processes one ToF sample `z` \[m\] (`None` when no sample arrived this
    /// tick). `None`, NaN or +-inf: counted missing, nothing else happens.
    /// Outside the distance range: counted rejected (and out of range).
    /// Otherwise gated on the NIS; an accepted sample updates the state
    /// (Joseph form), a rejected one may trigger a re-acquisition (module
    /// doc).
    #[inline]
    pub fn update(&mut self, z: Option<T>) -> UpdateOutcome<T> {
        let z = match z {
            Some(z) if z.is_finite() => z,
            _ => {
                self.counters.missing = self.counters.missing.saturating_add(1);
                return UpdateOutcome::Missing;
            }
        };
        if z < self.config.distance_min || z > self.config.distance_max {
            self.counters.rejected = self.counters.rejected.saturating_add(1);
            self.counters.out_of_range = self.counters.out_of_range.saturating_add(1);
            return UpdateOutcome::OutOfRange;
        }
        let inv_s = T::one() / (self.p11 + self.r);
        let nu = z - self.l;
        let nis = nu * nu * inv_s;
        if nis <= self.config.gate_nis {
            self.correct(nu, inv_s);
            self.run_len = 0;
            self.counters.accepted = self.counters.accepted.saturating_add(1);
            return UpdateOutcome::Accepted { nis };
        }
        // Rejected: track the run of consistent rejections.
        if self.run_len == 0 {
            self.run_len = 1;
            self.run_min = z;
            self.run_max = z;
        } else {
            self.run_min = self.run_min.min(z);
            self.run_max = self.run_max.max(z);
            self.run_len = self.run_len.saturating_add(1);
            if self.run_max - self.run_min > self.config.reacquire_spread {
                self.run_len = 1;
                self.run_min = z;
                self.run_max = z;
            }
        }
        if self.run_len >= self.config.reacquire_after {
            self.restart(z);
            self.counters.reacquired = self.counters.reacquired.saturating_add(1);
            return UpdateOutcome::Reacquired;
        }
        self.counters.rejected = self.counters.rejected.saturating_add(1);
        UpdateOutcome::Rejected { nis }
    }

    /// Kalman correction with innovation `nu` and the inverse `inv_s` of its
    /// variance, Joseph form `P = (I - K H) P (I - K H)^T + K r K^T`,
    /// `H = [1, 0]`.
    fn correct(&mut self, nu: T, inv_s: T) {
        let k1 = self.p11 * inv_s;
        let k2 = self.p12 * inv_s;
        self.l += k1 * nu;
        self.v += k2 * nu;
        let g = T::one() - k1;
        // A = (I - K H) P
        let a11 = g * self.p11;
        let a12 = g * self.p12;
        let a21 = self.p12 - k2 * self.p11;
        let a22 = self.p22 - k2 * self.p12;
        // A (I - K H)^T + r K K^T
        let r = self.r;
        let n11 = a11 * g + r * k1 * k1;
        let n12 = a12 - a11 * k2 + r * k1 * k2;
        let n21 = a21 * g + r * k1 * k2;
        let n22 = a22 - a21 * k2 + r * k2 * k2;
        self.p11 = n11;
        self.p12 = (n12 + n21) * T::of(0.5);
        self.p22 = n22;
        self.clamp_distance();
        self.condition();
    }

    /// `predict(dt)` then `update(z)`; returns the update's outcome.
    pub fn step(&mut self, dt: T, z: Option<T>) -> UpdateOutcome<T> {
        self.predict(dt);
        self.update(z)
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use nalgebra::{Matrix2, Vector2};
    use proptest::prelude::*;
    use std::vec::Vec;

    const TAU: f64 = core::f64::consts::TAU;

    /// xorshift64* with Box-Muller: seeded, reproducible test noise.
    struct Rng(u64);
    impl Rng {
        fn next_u64(&mut self) -> u64 {
            let mut x = self.0;
            x ^= x >> 12;
            x ^= x << 25;
            x ^= x >> 27;
            self.0 = x;
            x.wrapping_mul(0x2545_F491_4F6C_DD1D)
        }
        fn uniform(&mut self) -> f64 {
            (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
        }
        fn gauss(&mut self) -> f64 {
            let u1 = self.uniform().max(1e-300);
            let u2 = self.uniform();
            (-2.0 * u1.ln()).sqrt() * (TAU * u2).cos()
        }
    }

    fn preset() -> VolumeEstimatorConfig<f64> {
        VolumeEstimatorConfig::seed001()
    }

    fn psd_ok(e: &VolumeEstimator<f64>) -> bool {
        let c = e.config;
        e.p11.is_finite()
            && e.p12.is_finite()
            && e.p22.is_finite()
            && e.p11 >= 0.0
            && e.p22 >= 0.0
            && e.p11 <= c.var_max_distance
            && e.p22 <= c.var_max_rate
            && e.p12 * e.p12 <= e.p11 * e.p22 * (1.0 + 1e-12)
    }

    #[test]
    fn preset_reading_gives_tens_of_cm3() {
        let c = preset();
        c.validate().unwrap();
        let mut e = VolumeEstimator::new(c).unwrap();
        // Seed 001 eq. 10 with l in mm and V in 10^4 mm^3 = 1e-5 m^3.
        let paper = |l_mm: f64| (0.0362 * l_mm - 1.6307) * 1e-5;
        for l_mm in [80.0, 100.0, 120.0, 160.0] {
            e.reset_to(l_mm * 1e-3);
            let v = e.estimate().volume;
            assert!((v - paper(l_mm)).abs() < 1e-18, "{l_mm}: {v}");
        }
        let (v_lo, v_hi) = (paper(80.0), paper(160.0));
        assert!(v_lo > 10e-6 && v_hi < 100e-6, "{v_lo} {v_hi}");
        assert!(v_hi / v_lo - 1.0 > 0.2);
        // dV/dt = K_l1 dl/dt
        e.reset_to(0.1);
        e.v = 0.02;
        let est = e.estimate();
        assert_eq!(est.volume_rate, K_L1_SEED001 * 0.02);
    }

    #[test]
    fn config_errors_name_the_field() {
        let base = preset();
        let check = |f: &dyn Fn(&mut VolumeEstimatorConfig<f64>), field: &'static str, kind| {
            let mut c = base;
            f(&mut c);
            assert_eq!(
                VolumeEstimator::new(c).unwrap_err(),
                ConfigError::new(field, kind),
                "{field}"
            );
        };
        use ErrorKind::*;
        check(&|c| c.k_l1 = f64::NAN, "k_l1", NotFinite);
        check(&|c| c.k_l0 = f64::INFINITY, "k_l0", NotFinite);
        check(&|c| c.distance_min = -0.01, "distance_min", Negative);
        check(&|c| c.distance_max = 0.05, "distance_min", BoundsReversed);
        check(&|c| c.distance_max = 0.08, "distance_min", BoundsReversed);
        // V(0.04 m) = 3.62e-4 * 0.04 - 1.6307e-5 < 0
        check(&|c| c.distance_min = 0.04, "distance_min", OutOfRange);
        check(
            &|c| {
                c.k_l1 = -1e-4;
                c.k_l0 = 1.5e-5;
            },
            "distance_max",
            OutOfRange,
        );
        check(
            &|c| c.initial_distance = 0.2,
            "initial_distance",
            OutOfRange,
        );
        check(&|c| c.distance_std = 0.0, "distance_std", NotPositive);
        check(&|c| c.distance_std = 1e-200, "distance_std", NotPositive);
        check(&|c| c.accel_psd = -1.0, "accel_psd", Negative);
        check(
            &|c| c.initial_rate_std = f64::NAN,
            "initial_rate_std",
            NotFinite,
        );
        check(&|c| c.gate_nis = 0.0, "gate_nis", NotPositive);
        check(&|c| c.reacquire_after = 0, "reacquire_after", OutOfRange);
        check(
            &|c| c.reacquire_spread = -1e-3,
            "reacquire_spread",
            Negative,
        );
        check(
            &|c| c.var_max_distance = 0.0,
            "var_max_distance",
            NotPositive,
        );
        check(
            &|c| c.var_max_rate = f64::INFINITY,
            "var_max_rate",
            NotFinite,
        );
        // A refused retune leaves the estimator unchanged.
        let mut e = VolumeEstimator::new(base).unwrap();
        e.step(0.03, Some(0.1));
        let before = e;
        let mut bad = base;
        bad.gate_nis = -1.0;
        assert!(e.set_config(bad).is_err());
        assert_eq!(e, before);
    }

    #[test]
    fn static_model_is_the_exact_recursive_mean() {
        // q = 0 and a known zero rate: the filter is the scalar estimator of
        // a constant, whose posterior after n samples is
        // l_n = (l0/p0 + sum z / r) / (1/p0 + n/r), P_n = 1 / (1/p0 + n/r).
        let mut c = preset();
        c.accel_psd = 0.0;
        c.initial_rate_std = 0.0;
        c.gate_nis = 1e30;
        let mut e = VolumeEstimator::new(c).unwrap();
        let (l0, p0, r) = (
            c.initial_distance,
            c.var_max_distance,
            c.distance_std.powi(2),
        );
        let mut rng = Rng(7);
        let mut sum = 0.0;
        for n in 1..=2000 {
            // predict-only ticks in between change nothing (v = 0, q = 0)
            for _ in 0..(n % 5) {
                e.predict(1e-3 + 1e-2 * rng.uniform());
            }
            let z = 0.1 + 0.002 * rng.gauss();
            sum += z;
            assert!(matches!(e.update(Some(z)), UpdateOutcome::Accepted { .. }));
            let info = 1.0 / p0 + n as f64 / r;
            let mean = (l0 / p0 + sum / r) / info;
            let est = e.estimate();
            assert!((est.distance - mean).abs() < 1e-13, "n {n}");
            assert!(
                (est.distance_var - 1.0 / info).abs() < 1e-12 / info,
                "n {n}"
            );
            assert_eq!(est.distance_rate, 0.0);
        }
        assert_eq!(e.counters().accepted, 2000);
    }

    #[test]
    fn zero_process_noise_is_the_batch_line_fit() {
        // q = 0: the state is a line l(t) = l(0) + v t, and the filter must
        // give the batch MAP estimate of (l(0), v) from the prior and all
        // samples (information form, 2x2), propagated to the last sample.
        let mut c = preset();
        c.accel_psd = 0.0;
        c.initial_rate_std = 0.5;
        c.var_max_distance = 1.0;
        c.var_max_rate = 1.0;
        c.gate_nis = 1e30;
        let mut e = VolumeEstimator::new(c).unwrap();
        e.reset_to(0.1);
        let r = c.distance_std.powi(2);
        let mut lambda = Matrix2::new(1.0 / r, 0.0, 0.0, 1.0 / 0.25);
        let mut eta = Vector2::new(0.1 / r, 0.0);
        let mut rng = Rng(11);
        let mut t = 0.0;
        for k in 0..300 {
            let dt = 0.02 + 0.03 * rng.uniform();
            t += dt;
            e.predict(dt);
            let z = 0.1 + 0.004 * t + 0.002 * rng.gauss();
            assert!(matches!(e.update(Some(z)), UpdateOutcome::Accepted { .. }));
            let h = Vector2::new(1.0, t);
            lambda += h * h.transpose() / r;
            eta += h * z / r;
            if k % 30 == 29 {
                let cov0 = lambda.try_inverse().unwrap();
                let th = cov0 * eta;
                let f = Matrix2::new(1.0, t, 0.0, 1.0);
                let cov = f * cov0 * f.transpose();
                let est = e.estimate();
                assert!((est.distance - (th[0] + th[1] * t)).abs() < 1e-11, "k {k}");
                assert!((est.distance_rate - th[1]).abs() < 1e-10, "k {k}");
                assert!((est.distance_var - cov[(0, 0)]).abs() < 1e-9 * cov[(0, 0)]);
                assert!((est.rate_var - cov[(1, 1)]).abs() < 1e-9 * cov[(1, 1)]);
                assert!((e.p12 - cov[(0, 1)]).abs() < 1e-9 * cov[(0, 1)].abs());
            }
        }
        // The fit found the slope of the data.
        assert!((e.estimate().distance_rate - 0.004).abs() < 1e-3);
    }

    #[test]
    fn matches_a_textbook_kalman_filter_with_process_noise() {
        // Independent reference: standard-form KF with nalgebra matrices,
        // P = F P F^T + Q, K = P H^T / S, P = (I - K H) P.
        let mut c = preset();
        c.gate_nis = 1e30;
        c.var_max_distance = 1.0;
        c.var_max_rate = 100.0;
        c.accel_psd = 0.05;
        let q = c.accel_psd;
        let r = c.distance_std.powi(2);
        let mut e = VolumeEstimator::new(c).unwrap();
        let mut x = Vector2::new(c.initial_distance, 0.0);
        let mut p = Matrix2::new(c.var_max_distance, 0.0, 0.0, c.initial_rate_std.powi(2));
        let mut rng = Rng(3);
        let mut t = 0.0;
        let mut last_k1 = 0.0;
        let mut k1 = 0.0;
        for k in 0..3000 {
            let dt = 1e-3 * (1.0 + 30.0 * rng.uniform());
            t += dt;
            let f = Matrix2::new(1.0, dt, 0.0, 1.0);
            let qm = Matrix2::new(dt.powi(3) / 3.0, dt * dt / 2.0, dt * dt / 2.0, dt) * q;
            x = f * x;
            p = f * p * f.transpose() + qm;
            e.predict(dt);
            let z = 0.12 + 0.02 * (TAU * 0.1 * t).sin() + 0.002 * rng.gauss();
            let s = p[(0, 0)] + r;
            let kg = Vector2::new(p[(0, 0)], p[(1, 0)]) / s;
            x += kg * (z - x[0]);
            p = (Matrix2::identity() - kg * Vector2::new(1.0, 0.0).transpose()) * p;
            e.update(Some(z));
            let est = e.estimate();
            assert!((est.distance - x[0]).abs() < 1e-12, "k {k}");
            assert!((est.distance_rate - x[1]).abs() < 1e-10, "k {k}");
            assert!(
                (est.distance_var - p[(0, 0)]).abs() < 1e-9 * p[(0, 0)],
                "k {k}"
            );
            assert!((est.rate_var - p[(1, 1)]).abs() < 1e-9 * p[(1, 1)], "k {k}");
            last_k1 = k1;
            k1 = kg[0];
        }
        // Random dt, so the gain fluctuates, but it stays a proper gain.
        assert!(k1 > 0.0 && k1 < 1.0 && last_k1 > 0.0 && last_k1 < 1.0);
    }

    /// Results of [`spike_scenario`].
    struct SpikeRun<T> {
        spikes: u64,
        out_of_range_spikes: u64,
        spikes_used: u64,
        genuine: u64,
        genuine_rejected: u64,
        expect_missing: u64,
        samples: u64,
        rms: f64,
        max_err: f64,
        rms_rate: f64,
        est: VolumeEstimator<T>,
    }

    /// The spike scenario on T: 1 kHz prediction, ToF at 30.3 Hz (every 33
    /// ticks), truth 0.12 + 0.02 sin(2 pi 0.1 t) m, 2 mm noise, dropouts
    /// (`None` every 17th sample, NaN every 29th), in-range spikes (pairs
    /// 25-35 mm off the truth, every 40 samples) and out-of-range spikes (a
    /// hand on the sensor, 30 mm, or no target, 8.19 m). Errors are measured
    /// after 2 s.
    fn spike_scenario<T: Real>(seconds: f64) -> SpikeRun<T> {
        let mut e = VolumeEstimator::new(VolumeEstimatorConfig::<T>::seed001()).unwrap();
        let mut rng = Rng(42);
        let dt = 1e-3;
        let mut r = SpikeRun {
            spikes: 0,
            out_of_range_spikes: 0,
            spikes_used: 0,
            genuine: 0,
            genuine_rejected: 0,
            expect_missing: 0,
            samples: 0,
            rms: 0.0,
            max_err: 0.0,
            rms_rate: 0.0,
            est: e,
        };
        let (mut se, mut sv, mut n) = (0.0, 0.0, 0.0);
        let ticks = (seconds / dt) as u64;
        for tick in 1..=ticks {
            let t = tick as f64 * dt;
            let truth = 0.12 + 0.02 * (TAU * 0.1 * t).sin();
            let rate = 0.02 * TAU * 0.1 * (TAU * 0.1 * t).cos();
            e.predict(T::of(dt));
            if tick % 33 == 0 {
                r.samples += 1;
                let idx = r.samples;
                let phase = idx % 40;
                let (z, spike) = if idx % 17 == 0 {
                    (None, false)
                } else if idx % 29 == 0 {
                    (Some(f64::NAN), false)
                } else if phase == 20 || phase == 21 {
                    let sign = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
                    (Some(truth + sign * (0.025 + 0.01 * rng.uniform())), true)
                } else if phase == 30 {
                    (Some(if idx % 80 == 30 { 0.03 } else { 8.19 }), true)
                } else {
                    (Some(truth + 0.002 * rng.gauss()), false)
                };
                let out = e.update(z.map(T::of));
                let used = matches!(
                    out,
                    UpdateOutcome::Accepted { .. } | UpdateOutcome::Reacquired
                );
                if spike {
                    let zv = z.unwrap_or(0.0);
                    r.out_of_range_spikes += u64::from(!(0.08..=0.16).contains(&zv));
                    r.spikes += 1;
                    r.spikes_used += u64::from(used);
                } else if z.is_some_and(f64::is_finite) {
                    r.genuine += 1;
                    r.genuine_rejected += u64::from(!used);
                } else {
                    r.expect_missing += 1;
                }
            }
            if t > 2.0 {
                let est = e.estimate();
                let err = est.distance.to_f64() - truth;
                se += err * err;
                sv += (est.distance_rate.to_f64() - rate).powi(2);
                r.max_err = r.max_err.max(err.abs());
                n += 1.0;
            }
        }
        r.rms = (se / n).sqrt();
        r.rms_rate = (sv / n).sqrt();
        r.est = e;
        r
    }

    #[test]
    fn rejects_injected_spikes_while_tracking_a_moving_target() {
        let r = spike_scenario::<f64>(60.0);
        let c = r.est.counters();
        std::println!(
            "spikes {} (used {}), genuine {} (rejected {}), rms {:.3e} m, max {:.3e} m, \
             rate rms {:.3e} m/s, {c:?}",
            r.spikes,
            r.spikes_used,
            r.genuine,
            r.genuine_rejected,
            r.rms,
            r.max_err,
            r.rms_rate
        );
        assert!(r.spikes > 100);
        assert_eq!(r.spikes_used, 0, "every spike is rejected");
        // Rejections are exactly the spikes plus rare genuine tail samples
        // (3-sigma gate: 0.27 % expected); no re-acquisition on spikes.
        assert_eq!(c.rejected, r.spikes + r.genuine_rejected);
        assert_eq!(c.out_of_range, r.out_of_range_spikes);
        assert!(r.genuine_rejected * 100 <= r.genuine);
        assert_eq!(c.reacquired, 0);
        assert_eq!(c.missing, r.expect_missing);
        assert_eq!(
            c.accepted + c.rejected + c.missing + c.reacquired,
            r.samples
        );
        // Tracking: the 2 mm noise is filtered down to the steady-state
        // 1.0 mm of the preset's doc plus its 0.3 mm lag (measured: rms
        // 1.02 mm, max 3.4 mm, rate rms 3.2 mm/s against a 12.6 mm/s rate
        // amplitude and a 5.2 mm/s steady-state rate std); the volume is
        // eq. 10.
        assert!(r.rms < 1.2e-3, "rms {}", r.rms);
        assert!(r.max_err < 4.0e-3, "max {}", r.max_err);
        assert!(r.rms_rate < 5.2e-3, "rate rms {}", r.rms_rate);
        let est = r.est.estimate();
        assert_eq!(est.volume, K_L1_SEED001 * est.distance + K_L0_SEED001);
        assert!(psd_ok(&r.est));
    }

    #[test]
    fn f32_estimator_tracks_and_rejects_spikes() {
        let r = spike_scenario::<f32>(30.0);
        std::println!(
            "f32: rms {:.3e} max {:.3e} genuine rejected {}/{}",
            r.rms,
            r.max_err,
            r.genuine_rejected,
            r.genuine
        );
        assert!(r.spikes > 50);
        assert_eq!(r.spikes_used, 0);
        assert!(r.genuine_rejected * 100 <= r.genuine);
        assert!(
            r.rms < 1.2e-3 && r.max_err < 4.0e-3,
            "{} {}",
            r.rms,
            r.max_err
        );
        let c = r.est.counters();
        assert_eq!(c.reacquired, 0);
        assert_eq!(
            c.accepted + c.rejected + c.missing + c.reacquired,
            r.samples
        );
    }

    /// Static target at 0.1 m, then a persistent jump to 0.13 m at sample
    /// 150; q = 0 so P never grows back and the gate stays narrow.
    fn jump_run(reacquire_after: u32) -> (Vec<UpdateOutcome<f64>>, VolumeEstimator<f64>) {
        let mut c = preset();
        c.accel_psd = 0.0;
        c.reacquire_after = reacquire_after;
        let mut e = VolumeEstimator::new(c).unwrap();
        let mut rng = Rng(5);
        let mut out = Vec::new();
        for k in 0..300 {
            let truth = if k < 150 { 0.10 } else { 0.13 };
            out.push(e.step(0.033, Some(truth + 0.002 * rng.gauss())));
        }
        (out, e)
    }

    #[test]
    fn reacquires_after_a_persistent_jump() {
        // Without the rule the filter locks out: every sample after the jump
        // is rejected.
        let (out, e) = jump_run(u32::MAX);
        assert!(out[150..]
            .iter()
            .all(|o| matches!(o, UpdateOutcome::Rejected { .. })));
        assert!((e.estimate().distance - 0.10).abs() < 1e-3);
        // With K = 10: re-acquired on the 10th consistent rejection, then
        // tracking the new level.
        let (out, e) = jump_run(10);
        let first = out
            .iter()
            .position(|o| matches!(o, UpdateOutcome::Reacquired))
            .unwrap();
        assert_eq!(first, 159, "{:?}", &out[150..170]);
        assert!(out[150..159]
            .iter()
            .all(|o| matches!(o, UpdateOutcome::Rejected { .. })));
        let c = e.counters();
        assert_eq!(c.reacquired, 1);
        assert_eq!(c.accepted + c.rejected + c.missing + c.reacquired, 300);
        assert!(
            (e.estimate().distance - 0.13).abs() < 1.5e-3,
            "{:?}",
            e.estimate()
        );
        let late_rejects = out[160..]
            .iter()
            .filter(|o| !matches!(o, UpdateOutcome::Accepted { .. }))
            .count();
        assert!(late_rejects <= 2, "{late_rejects}");
    }

    #[test]
    fn scattered_rejections_never_reacquire() {
        // A hand in the beam: readings 25 mm either side of the truth,
        // alternating, so any two consecutive rejections are 50 mm apart.
        // Static model (q = 0, zero rate), so the gate stays narrow.
        let mut c = preset();
        c.accel_psd = 0.0;
        c.initial_rate_std = 0.0;
        let mut e = VolumeEstimator::new(c).unwrap();
        let mut rng = Rng(9);
        for _ in 0..100 {
            e.step(0.033, Some(0.11 + 0.002 * rng.gauss()));
        }
        for k in 0..200 {
            let z = if k % 2 == 0 { 0.085 } else { 0.135 };
            assert!(matches!(
                e.step(0.033, Some(z)),
                UpdateOutcome::Rejected { .. }
            ));
        }
        assert_eq!(e.counters().reacquired, 0);
        assert!((e.estimate().distance - 0.11).abs() < 1e-3);
        // The truth is accepted again at once.
        assert!(matches!(
            e.step(0.033, Some(0.111)),
            UpdateOutcome::Accepted { .. }
        ));
    }

    #[test]
    fn bad_inputs_leave_the_state_alone() {
        let mut e = VolumeEstimator::new(preset()).unwrap();
        for k in 0..30 {
            e.step(0.033, Some(0.1 + 1e-4 * k as f64));
        }
        let before = e;
        for dt in [0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            e.predict(dt);
        }
        assert_eq!(e, before);
        for z in [
            None,
            Some(f64::NAN),
            Some(f64::INFINITY),
            Some(f64::NEG_INFINITY),
        ] {
            assert_eq!(e.update(z), UpdateOutcome::Missing);
        }
        assert_eq!(e.counters().missing, before.counters().missing + 4);
        let mut e2 = e;
        e2.counters = before.counters;
        assert_eq!(e2, before);
        // reset_to(NaN) is ignored; step = predict + update.
        e.reset_to(f64::NAN);
        let mut a = e;
        let mut b = e;
        assert_eq!(a.step(0.01, Some(0.103)), {
            b.predict(0.01);
            b.update(Some(0.103))
        });
        assert_eq!(a, b);
        // Retuning keeps the state.
        let mut c = preset();
        c.gate_nis = 16.0;
        let mut d = e;
        d.set_config(c).unwrap();
        assert_eq!(
            (d.l, d.v, d.p11, d.p12, d.p22),
            (e.l, e.v, e.p11, e.p12, e.p22)
        );
    }

    #[test]
    fn covariance_stays_bounded_over_a_long_outage() {
        let mut e = VolumeEstimator::new(preset()).unwrap();
        e.step(0.033, Some(0.1));
        e.v = 0.01;
        for _ in 0..1_000_000 {
            e.predict(1e-3);
        }
        assert!(psd_ok(&e));
        assert_eq!(e.p11, preset().var_max_distance);
        // Drifted into the upper bound; an outward rate is stopped there.
        assert_eq!(e.estimate().distance, preset().distance_max);
        assert!(e.estimate().distance_rate <= 0.0);
        // No lockout: the caps cover the range, the next sample is accepted.
        assert!(matches!(
            e.update(Some(0.085)),
            UpdateOutcome::Accepted { .. }
        ));
        // An absurd step overflows P: caps, distance still in range.
        e.v = 0.3;
        e.predict(1e300);
        assert!(psd_ok(&e));
        let est = e.estimate();
        assert!(est.distance >= 0.08 && est.distance <= 0.16);
        assert!(est.volume > 0.0);
    }

    proptest! {
        #[test]
        fn invariants_hold_for_any_input_sequence(
            steps in proptest::collection::vec(
                (prop_oneof![
                    4 => 1e-5f64..0.1,
                    1 => Just(f64::NAN),
                    1 => Just(-1.0),
                    1 => Just(f64::INFINITY),
                    1 => 1.0f64..1e6,
                ],
                prop_oneof![
                    2 => Just(None),
                    6 => (0.07f64..0.17).prop_map(Some),
                    1 => Just(Some(f64::NAN)),
                    1 => (-1e3f64..1e3).prop_map(Some),
                ]),
                1..400),
            q in 0.0f64..1.0,
            gate in 0.5f64..50.0,
            k in 1u32..20,
        ) {
            let mut c = preset();
            c.accel_psd = q;
            c.gate_nis = gate;
            c.reacquire_after = k;
            let mut e = VolumeEstimator::new(c).unwrap();
            let n = steps.len() as u64;
            for (dt, z) in steps {
                e.step(dt, z);
                let est = e.estimate();
                prop_assert!(psd_ok(&e));
                prop_assert!(est.distance >= c.distance_min && est.distance <= c.distance_max);
                prop_assert!(est.distance_rate.is_finite() && est.volume > 0.0);
                prop_assert!(est.volume_rate.is_finite());
            }
            let cn = e.counters();
            prop_assert_eq!(cn.accepted + cn.rejected + cn.missing + cn.reacquired, n);
            prop_assert!(cn.out_of_range <= cn.rejected);
        }
    }
}
