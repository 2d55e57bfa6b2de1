//! Volume estimator of SOFT section III-C (eq. 10-11, Fig. 3): a Kalman
//! filter on the time-of-flight distance `l` gives `l` and `dl/dt`, then
//! `V_a = K_l1 l + K_l0` (eq. 10) and `dV_a/dt = K_l1 dl/dt` (eq. 11, whose
//! noise term `K_l1 delta_l` the controller treats as a bounded
//! uncertainty).
//!
//! # Units of K_l1, K_l0 (SOFT eq. 10, correction C7)
//! The paper prints `[K_l1, K_l0] = [0.0362, -1.6307]` without units. We
//! read `l` in mm (what VL53-class sensors report) and `V_a` in units of
//! `10^4 mm^3 = 10 cm^3` (the axis multiplier of an FEM volume in mm^3):
//! `K_l1 = 0.0362 * 1e-5 m^3 / 1e-3 m = 3.62e-4 m^2` (an effective wall area
//! of 3.6 cm^2) and `K_l0 = -1.6307e-5 m^3`. Over the preset's distance range
//! 80-160 mm this gives 12.7-41.6 cm^3 (at 100 mm, 19.9 cm^3): tens of cm^3
//! that change by tens of percent, as correction C7 asks. The other readings
//! give implausible volumes: mm and cm^3 (2 cm^3 at 100 mm, smaller than
//! the sensor), mm and m^3, or m and anything (negative below 45 m).
//! [`VolumeEstimatorConfig::soft_paper`] is this reading, converted to SI.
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
//!   of freedom: 9 is the 3-sigma gate, p = 0.27 %) is rejected and counted
//!   (decided as `(z - l)^2 <= gate_nis (P_ll + r)`, so the division only
//!   runs for a sample that passes, or to report a refused one's NIS);
//!   so is any sample outside `[distance_min, distance_max]`. This is what
//!   rejects the paper's scenario a2 (a hand in the beam). A missing (`None`)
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
//! - **Covariance**: the update for the optimal gain in information form,
//!   `P <- (r P + det(P) [[0, 0], [0, 1]]) / s` with `s = P_ll + r` (equal
//!   to `P - P H^T H P / s` and to the Joseph form for this gain, without the
//!   cancellation of a difference), symmetric by construction (one
//!   off-diagonal element is stored). After every predict and update the
//!   variances lie in `[0, var_max_*]` and the covariance
//!   `|P_ll'| <= sqrt(P_ll P_l'l')` (a value outside, NaN included, is
//!   clamped there), so P stays positive semi-definite and bounded;
//!   `P_ll + r >= r > 0` keeps the gain finite. A prediction that would
//!   overflow resets P to its caps.
//! - The distance estimate is kept inside `[distance_min, distance_max]`;
//!   the config requires a positive volume at both ends, so `V_a > 0`
//!   always (the pressure dynamics divide by it).
//!
//! [`fused`] holds the encoder + ToF estimator, whose volume rate follows
//! the rotation at the control rate (derivation: docs/derivations.md,
//! correction C18).

pub mod fused;
pub use fused::{FusedCounters, FusedVolumeConfig, FusedVolumeEstimator};

use crate::error::{check_clauses, Checks, ConfigError, ErrorKind};
use crate::num::{clamp_or, Real};

/// `K_l1` of SOFT eq. 10 in SI [m^3/m = m^2]: 0.0362 read as
/// `10^4 mm^3` per mm (module doc).
pub const K_L1_SOFT: f64 = 0.0362 * 1.0e-5 / 1.0e-3;
/// `K_l0` of SOFT eq. 10 in SI [m^3]: -1.6307 read as `10^4 mm^3`.
pub const K_L0_SOFT: f64 = -1.6307 * 1.0e-5;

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
    /// SOFT's actuator: `K_l1`, `K_l0` = [`K_L1_SOFT`],
    /// [`K_L0_SOFT`]; the values the paper does not give are our choices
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
    pub fn soft_paper() -> Self {
        Self {
            k_l1: T::of(K_L1_SOFT),
            k_l0: T::of(K_L0_SOFT),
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
        let mut c = Checks::new();
        check_clauses!(c, self;
            finite: k_l1, k_l0;
            non_negative: distance_min;
            bounds: distance_min..distance_max;
        );
        c.refuse(
            self.distance_min >= self.distance_max,
            "distance_min",
            ErrorKind::BoundsReversed,
        );
        for (field, l) in [
            ("distance_min", self.distance_min),
            ("distance_max", self.distance_max),
        ] {
            let v = self.k_l1 * l + self.k_l0;
            c.refuse(
                !v.is_finite() || v <= T::zero(),
                field,
                ErrorKind::OutOfRange,
            );
        }
        check_clauses!(c, self;
            in_closed: initial_distance in [distance_min, distance_max];
            positive: distance_std;
        );
        c.positive("distance_std", self.distance_std * self.distance_std);
        check_clauses!(c, self; non_negative: accel_psd, initial_rate_std);
        c.finite(
            "initial_rate_std",
            self.initial_rate_std * self.initial_rate_std,
        );
        c.positive("gate_nis", self.gate_nis);
        c.refuse(
            self.reacquire_after == 0,
            "reacquire_after",
            ErrorKind::OutOfRange,
        );
        check_clauses!(c, self;
            non_negative: reacquire_spread;
            positive: var_max_distance, var_max_rate;
        );
        c.done()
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
        /// Normalised innovation squared [-], > `gate_nis` up to the
        /// rounding of the gate (which compares `nu^2` with `gate_nis s`);
        /// 0 for a stuck sample of [`FusedVolumeEstimator`].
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

/// The SOFT volume estimator: constant-velocity Kalman filter on the ToF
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
    run: RefusalRun<T>,
    counters: VolumeCounters,
}

impl<T: Real> VolumeEstimator<T> {
    /// Builds the estimator at its prior: `l = initial_distance`, `l' = 0`,
    /// `P = diag(var_max_distance, initial_rate_std^2)` (so the first
    /// in-range sample passes the gate when the caps cover the range).
    pub fn new(config: VolumeEstimatorConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self::from_validated(config))
    }

    /// Builds from a config that has passed `validate` (its owner's
    /// `validate` checked it as one of its sections), without checking it
    /// again.
    pub(crate) fn from_validated(config: VolumeEstimatorConfig<T>) -> Self {
        debug_assert!(config.validate().is_ok());
        let mut s = Self {
            config,
            r: config.distance_std * config.distance_std,
            l: config.initial_distance,
            v: T::zero(),
            p11: T::zero(),
            p12: T::zero(),
            p22: T::zero(),
            run: RefusalRun::new(),
            counters: VolumeCounters::default(),
        };
        s.reset();
        s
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
        self.run.clear();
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
        self.run.clear();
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
        self.run.clear();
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
    #[inline(always)]
    fn condition(&mut self) {
        let c = &self.config;
        let caps = (c.var_max_distance, c.var_max_rate);
        if !covariance_in_bounds([self.p11, self.p12, self.p22], caps) {
            bound_covariance_cold([&mut self.p11, &mut self.p12, &mut self.p22], caps);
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
        // Summed so that P_ll meets one addition and P_ll' two: the terms
        // in `dt` alone do not wait for P.
        let p11 = ((self.p11 + q * dt3 / T::of(3.0)) + (dt + dt) * self.p12) + dt2 * self.p22;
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
        // Inline: in a long outage the caps act on every call, and the
        // clamp's branches keep the capped values off the chain through P.
        let c = &self.config;
        let caps = (c.var_max_distance, c.var_max_rate);
        bound_covariance([&mut self.p11, &mut self.p12, &mut self.p22], caps);
    }

    /// Processes one ToF sample `z` \[m\] (`None` when no sample arrived this
    /// tick). `None`, NaN or +-inf: counted missing, nothing else happens.
    /// Outside the distance range: counted rejected (and out of range).
    /// Otherwise gated on the NIS; an accepted sample updates the state
    /// (optimal-gain form), a rejected one may trigger a re-acquisition
    /// (module doc).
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
        let s = self.p11 + self.r;
        let nu = z - self.l;
        let nu2 = nu * nu;
        if let Some(inv_s) = gate(nu2, s, self.config.gate_nis) {
            self.correct(nu, inv_s);
            self.run.clear();
            self.counters.accepted = self.counters.accepted.saturating_add(1);
            return UpdateOutcome::Accepted { nis: nu2 * inv_s };
        }
        self.gated(z, nu2, s)
    }

    /// A sample the gate refused (innovation squared `nu2` [m^2], its
    /// variance `s` [m^2]): counts it into the run of consistent refusals
    /// and re-acquires at `reacquire_after` of them (module doc).
    #[cold]
    #[inline(never)]
    fn gated(&mut self, z: T, nu2: T, s: T) -> UpdateOutcome<T> {
        if self.run.push(z, self.config.reacquire_spread) >= self.config.reacquire_after {
            self.restart(z);
            self.counters.reacquired = self.counters.reacquired.saturating_add(1);
            return UpdateOutcome::Reacquired;
        }
        self.counters.rejected = self.counters.rejected.saturating_add(1);
        UpdateOutcome::Rejected {
            nis: nu2 * (T::one() / s),
        }
    }

    /// Kalman correction with innovation `nu` and the inverse `inv_s` of its
    /// variance `s = P_ll + r`, `H = [1, 0]`, optimal gain `K = P H^T / s`:
    /// `x += K nu` and, in information form (module doc),
    /// `P <- (r P + det(P) [[0, 0], [0, 1]]) / s`: one product by `inv_s`
    /// after the division, each element a sum of non-negative terms up to
    /// rounding of `det(P)`.
    #[inline(always)]
    fn correct(&mut self, nu: T, inv_s: T) {
        let (p11, p12, p22, r) = (self.p11, self.p12, self.p22, self.r);
        let k1 = p11 * inv_s;
        let k2 = p12 * inv_s;
        self.l += k1 * nu;
        self.v += k2 * nu;
        let det = p11 * p22 - p12 * p12;
        self.p11 = r * p11 * inv_s;
        self.p12 = r * p12 * inv_s;
        self.p22 = (det + r * p22) * inv_s;
        self.clamp_distance();
        self.condition();
    }

    /// `predict(dt)` then `update(z)`; returns the update's outcome.
    pub fn step(&mut self, dt: T, z: Option<T>) -> UpdateOutcome<T> {
        self.predict(dt);
        self.update(z)
    }
}

/// `x` capped at `cap` (for `x` not NaN).
#[inline(always)]
pub(crate) fn at_most<T: Real>(x: T, cap: T) -> T {
    if x > cap {
        cap
    } else {
        x
    }
}

/// `+inf` of `T`.
#[inline(always)]
fn infinity<T: Real>() -> T {
    T::of(f64::INFINITY)
}

/// Both finite: `x - x` is 0 for a finite `x` and NaN for an infinite or
/// NaN one, so the sum is 0 exactly when both are finite.
#[inline(always)]
#[allow(clippy::eq_op)] // `x - x` is the test, not a mistake
pub(crate) fn both_finite<T: Real>(a: T, b: T) -> bool {
    (a - a) + (b - b) == T::zero()
}

/// The NIS gate: `Some(1 / s)` when the innovation squared `nu2 >= 0` and
/// its variance `s` pass, `nu2 / s <= gate_nis`, else `None`. Decided as
/// `nu2 <= gate_nis s < inf` (the division only runs for a sample that
/// passes); a NaN, a negative `s`, an infinite `nu2` or `s`, a bound
/// `gate_nis s` that overflows and an `s` whose inverse overflows (0 or
/// subnormal) are refused. For every other `s > 0` this is the decision
/// `nu2 (1 / s) <= gate_nis` but where the two roundings differ, within
/// an ulp or two of the boundary.
#[inline(always)]
pub(crate) fn gate<T: Real>(nu2: T, s: T, gate_nis: T) -> Option<T> {
    let bound = gate_nis * s;
    // `nu2 <= bound` fails for NaN; with `bound` finite, `nu2` and `s` are
    // finite and `s >= 0` (`s` = -0 cannot be summed from `r > 0`).
    if nu2 <= bound && bound < infinity() {
        let inv_s = T::one() / s;
        if inv_s < infinity() {
            return Some(inv_s);
        }
    }
    None
}

/// True when the 2x2 covariance `[[p11, p12], [p12, p22]]` is already what
/// [`bound_covariance`] makes of it: variances in `[0, cap]` and
/// `p12^2 <= p11 p22` (false for any NaN). The callers test this on the
/// hot path and leave the clamping to the rare case it fails.
#[inline(always)]
pub(crate) fn covariance_in_bounds<T: Real>(
    [p11, p12, p22]: [T; 3],
    (cap11, cap22): (T, T),
) -> bool {
    p11 >= T::zero() && p11 <= cap11 && p22 >= T::zero() && p22 <= cap22 && p12 * p12 <= p11 * p22
}

/// Makes the 2x2 covariance `[[p11, p12], [p12, p22]]` PSD and bounded:
/// variances into `[0, cap]` (NaN to the cap), covariance into
/// `+-sqrt(p11 p22)` (NaN to 0). The bound is compared squared, so the
/// square root only runs when it is violated (or `p12` is NaN).
#[inline(always)]
pub(crate) fn bound_covariance<T: Real>([p11, p12, p22]: [&mut T; 3], (cap11, cap22): (T, T)) {
    *p11 = clamp_or(*p11, T::zero(), cap11, cap11);
    *p22 = clamp_or(*p22, T::zero(), cap22, cap22);
    let lim2 = *p11 * *p22;
    if p12.is_nan() || *p12 * *p12 > lim2 {
        let lim = lim2.sqrt();
        *p12 = clamp_or(*p12, -lim, lim, T::zero());
    }
}

/// [`bound_covariance`] out of line, for the callers that reach it only
/// when [`covariance_in_bounds`] fails.
#[cold]
#[inline(never)]
pub(crate) fn bound_covariance_cold<T: Real>(p: [&mut T; 3], caps: (T, T)) {
    bound_covariance(p, caps);
}

/// The run of consecutive ToF samples the gate refused, with its spread
/// (re-acquisition, module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RefusalRun<T> {
    len: u32,
    min: T,
    max: T,
}

impl<T: Real> RefusalRun<T> {
    pub(crate) fn new() -> Self {
        Self {
            len: 0,
            min: T::zero(),
            max: T::zero(),
        }
    }

    /// Ends the run (an accepted sample, a reset or a re-acquisition).
    pub(crate) fn clear(&mut self) {
        self.len = 0;
    }

    /// Adds the refused sample `z` \[m\]; a run whose spread grows past
    /// `spread` \[m\] starts again at `z`. Returns the run's length.
    pub(crate) fn push(&mut self, z: T, spread: T) -> u32 {
        if self.len == 0 {
            *self = Self {
                len: 1,
                min: z,
                max: z,
            };
        } else {
            self.min = self.min.min(z);
            self.max = self.max.max(z);
            self.len = self.len.saturating_add(1);
            if self.max - self.min > spread {
                *self = Self {
                    len: 1,
                    min: z,
                    max: z,
                };
            }
        }
        self.len
    }
}

#[cfg(test)]
mod tests;
