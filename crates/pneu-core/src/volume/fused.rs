//! Encoder + ToF volume estimator for the soft rotary chamber (SOFT eq.
//! 10-11 with the rotation as a second sensor): the ToF distance is modelled
//! as a map of the measured rotation, `l = o + g (theta - theta_c)`, whose
//! offset `o` \[m\] and gain `g` [m/rad] a Kalman filter learns online from
//! the ToF samples. Between samples the distance follows the encoder at the
//! control rate, so the volume rate `dV/dt = K_l1 g theta'` has the
//! encoder's bandwidth instead of a 30 Hz sensor's.
//!
//! # Model
//! State `x = [o, g]`, random walks of power spectral densities
//! `offset_psd` [m^2/s], `gain_psd` [(m/rad)^2/s]:
//! `P <- P + diag(q_o, q_g) dt`. Measurement `z = o + g d + noise`,
//! `d = theta - theta_c`, `H = [1, d]`, variance `r = distance_std^2`.
//! What the map does not explain (wall ballooning with pressure, the load's
//! deflection) moves the offset and gain slowly; the random walks let the
//! filter follow it.
//!
//! # Robustness
//! - **Gating** on the NIS `nu^2 / (H P H^T + r)` against `gate_nis`
//!   (decided without the division, a non-finite innovation or variance
//!   refused), and the distance range, as in [`super::VolumeEstimator`]
//!   (SOFT case a2).
//! - **Re-acquisition** after `reacquire_after` consistent rejections
//!   (spread <= `reacquire_spread`): the offset restarts so that the map
//!   passes through the last of them, the gain is kept.
//! - **Stuck ToF**: `stuck_after` consecutive samples bit-identical to the
//!   first of them while the encoder moved more than `stuck_motion` are
//!   refused (counted in `stuck`) until the reading changes: a frozen
//!   sensor cannot pull the gain to 0. The map keeps the last learnt state.
//! - **Encoder**: a non-finite `theta` or `theta'` keeps the last finite
//!   rotation, zero rate, and skips the ToF update (counted in
//!   `encoder_missing`); a stuck encoder gives zero volume rate and the
//!   offset follows the ToF through the gate and the re-acquisition.
//! - **Covariance**: the optimal-gain update `P - P H^T H P / s` (what the
//!   Joseph form gives for this gain) in information form,
//!   `P <- (r P + det(P) [[d^2, -d], [-d, 1]]) / s`: no difference of
//!   nearly equal terms, one product by `1 / s` after the division. After
//!   every step the variances lie in `[0, var_max_offset]`,
//!   `[0, var_max_gain]` and `|P_og| <= sqrt(P_oo P_gg)` (a value outside,
//!   NaN included, is clamped there).
//! - The distance is kept inside `[distance_min, distance_max]`, so
//!   `V > 0`.

use super::{
    at_most, both_finite, bound_covariance_cold, covariance_in_bounds, gate, RefusalRun,
    UpdateOutcome, VolumeEstimate, VolumeEstimatorConfig,
};
use crate::error::{check_clauses, Checks, ConfigError, ErrorKind};
use crate::num::Real;

/// Configuration of [`FusedVolumeEstimator`] (SI units).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FusedVolumeConfig<T> {
    /// The ToF side: `k_l1`, `k_l0`, distance range, `distance_std`,
    /// `gate_nis`, `reacquire_after`, `reacquire_spread` as in
    /// [`VolumeEstimatorConfig`] (its rate fields are not used); errors in
    /// section `tof`.
    pub tof: VolumeEstimatorConfig<T>,
    /// Rotation `theta_c` at which `o` is the distance \[rad\], finite.
    pub theta_center: T,
    /// Prior offset `o`: the distance at `theta_c` \[m\], finite.
    pub offset: T,
    /// Prior gain `g = dl/dtheta` [m/rad], finite.
    pub gain: T,
    /// Prior standard deviation of `o` \[m\], >= 0.
    pub offset_std: T,
    /// Prior standard deviation of `g` [m/rad], >= 0.
    pub gain_std: T,
    /// Random-walk PSD of `o` [m^2/s], >= 0.
    pub offset_psd: T,
    /// Random-walk PSD of `g` [(m/rad)^2/s], >= 0.
    pub gain_psd: T,
    /// Cap on the variance of `o` [m^2], > 0.
    pub var_max_offset: T,
    /// Cap on the variance of `g` [(m/rad)^2], > 0.
    pub var_max_gain: T,
    /// Identical ToF samples in a row that make the sensor stuck, >= 2.
    pub stuck_after: u32,
    /// Encoder motion over those samples that makes them suspect \[rad\], >= 0.
    pub stuck_motion: T,
}

impl<T: Real> FusedVolumeConfig<T> {
    /// SOFT's actuator with [`VolumeEstimatorConfig::soft_paper`] as its
    /// ToF side; our choices for the map: prior `l = 110 mm + 28.6 mm/rad
    /// (theta - 50 deg)` (the preset geometry, 60 mm per 120 deg), std
    /// 10 mm and 10 mm/rad; random walks `q_o = 2e-6 m^2/s` (about 1.4 mm
    /// of drift per second, what the load and the wall's ballooning move)
    /// and `q_g = 1e-5 (m/rad)^2/s`; caps (40 mm)^2 and (50 mm/rad)^2;
    /// stuck after 10 identical samples (0.33 s at 30 Hz) while the encoder
    /// moved more than 2 deg.
    pub fn soft_paper() -> Self {
        let deg = core::f64::consts::PI / 180.0;
        let gain = 0.060 / (120.0 * deg);
        Self {
            tof: VolumeEstimatorConfig::soft_paper(),
            theta_center: T::of(50.0 * deg),
            offset: T::of(0.085 + gain * 50.0 * deg),
            gain: T::of(gain),
            offset_std: T::of(0.010),
            gain_std: T::of(0.010),
            offset_psd: T::of(2.0e-6),
            gain_psd: T::of(1.0e-5),
            var_max_offset: T::of(0.040 * 0.040),
            var_max_gain: T::of(0.050 * 0.050),
            stuck_after: 10,
            stuck_motion: T::of(2.0 * deg),
        }
    }

    /// Checks every field (see each field's doc); the error names it.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut c = Checks::new();
        check_clauses!(c, self;
            sections: tof;
            finite: theta_center, offset, gain;
            non_negative: offset_std, gain_std, offset_psd, gain_psd, stuck_motion;
        );
        c.finite("offset_std", self.offset_std * self.offset_std);
        c.finite("gain_std", self.gain_std * self.gain_std);
        check_clauses!(c, self; positive: var_max_offset, var_max_gain);
        c.refuse(self.stuck_after < 2, "stuck_after", ErrorKind::OutOfRange);
        c.done()
    }
}

/// Counters of [`FusedVolumeEstimator::update`]: those of the ToF side
/// (as in [`super::VolumeCounters`]) plus refused stuck samples and ticks
/// without a finite encoder reading.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FusedCounters {
    /// ToF samples used.
    pub accepted: u64,
    /// ToF samples refused (gate, range or stuck).
    pub rejected: u64,
    /// Of which outside the distance range.
    pub out_of_range: u64,
    /// Of which refused as stuck.
    pub stuck: u64,
    /// `None` or non-finite ToF samples.
    pub missing: u64,
    /// Re-acquisitions.
    pub reacquired: u64,
    /// Ticks with a non-finite `theta` or `theta'`.
    pub encoder_missing: u64,
}

/// The encoder + ToF volume estimator (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct FusedVolumeEstimator<T> {
    config: FusedVolumeConfig<T>,
    r: T,
    o: T,
    g: T,
    // The covariance elements lie apart (none next to another; `repr(C)`
    // keeps this order), so that `update` loads them one by one and the
    // values `predict` just stored reach it by store forwarding: a wide
    // load over two narrow stores cannot be forwarded and waits for them
    // to retire.
    p11: T,
    theta: T,
    p12: T,
    theta_rate: T,
    p22: T,
    run: RefusalRun<T>,
    same_len: u32,
    same_z: T,
    same_theta: T,
    counters: FusedCounters,
}

impl<T: Real> FusedVolumeEstimator<T> {
    /// Builds the estimator at its prior (`o`, `g` and their stds from the
    /// config, `theta = theta_c`, zero rate).
    pub fn new(config: FusedVolumeConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self::from_validated(config))
    }

    /// Builds from a config that has passed `validate` (its owner's
    /// `validate` checked it as one of its sections), without checking it
    /// again.
    pub(crate) fn from_validated(config: FusedVolumeConfig<T>) -> Self {
        debug_assert!(config.validate().is_ok());
        let z = T::zero();
        let mut s = Self {
            config,
            r: config.tof.distance_std * config.tof.distance_std,
            o: z,
            g: z,
            p11: z,
            p12: z,
            p22: z,
            theta: z,
            theta_rate: z,
            run: RefusalRun::new(),
            same_len: 0,
            same_z: z,
            same_theta: z,
            counters: FusedCounters::default(),
        };
        s.reset();
        s
    }

    /// The configuration in use.
    pub fn config(&self) -> &FusedVolumeConfig<T> {
        &self.config
    }

    /// Retunes keeping `o`, `g` and the rotation (covariance clamped into
    /// the new caps, runs cleared); an invalid config changes nothing.
    pub fn set_config(&mut self, config: FusedVolumeConfig<T>) -> Result<(), ConfigError> {
        config.validate()?;
        self.config = config;
        self.r = config.tof.distance_std * config.tof.distance_std;
        self.run.clear();
        self.same_len = 0;
        self.condition();
        Ok(())
    }

    /// Back to the prior, counters cleared.
    pub fn reset(&mut self) {
        let c = self.config;
        self.o = c.offset;
        self.g = c.gain;
        self.p11 = c.offset_std * c.offset_std;
        self.p12 = T::zero();
        self.p22 = c.gain_std * c.gain_std;
        self.theta = c.theta_center;
        self.theta_rate = T::zero();
        self.run.clear();
        self.same_len = 0;
        self.counters = FusedCounters::default();
        self.condition();
    }

    /// The outcome counters.
    pub fn counters(&self) -> FusedCounters {
        self.counters
    }

    /// The learnt map `(o, g)`: distance at `theta_c` \[m\], slope [m/rad].
    pub fn map(&self) -> (T, T) {
        (self.o, self.g)
    }

    /// The current estimate: `l = o + g (theta - theta_c)` clamped into the
    /// range, `l' = g theta'` (0 at a bound it points out of), eq. 10-11;
    /// `distance_var = H P H^T`, `rate_var = theta'^2 P_gg`.
    pub fn estimate(&self) -> VolumeEstimate<T> {
        let c = &self.config.tof;
        let d = self.theta - self.config.theta_center;
        let raw = self.o + self.g * d;
        let mut rate = self.g * self.theta_rate;
        let l = if raw <= c.distance_min {
            rate = rate.max(T::zero());
            c.distance_min
        } else if raw >= c.distance_max {
            rate = rate.min(T::zero());
            c.distance_max
        } else if raw.is_finite() {
            raw
        } else {
            c.distance_min
        };
        VolumeEstimate {
            distance: l,
            distance_rate: rate,
            volume: c.k_l1 * l + c.k_l0,
            volume_rate: c.k_l1 * rate,
            distance_var: self.p11 + (self.p12 + self.p12) * d + self.p22 * d * d,
            rate_var: self.p22 * self.theta_rate * self.theta_rate,
        }
    }

    /// Advances the random walks by `dt` \[s\]; non-finite or non-positive
    /// `dt`: nothing happens.
    #[inline]
    pub fn predict(&mut self, dt: T) {
        if !(dt.is_finite() && dt > T::zero()) {
            return;
        }
        // The increments are >= 0 and not NaN, so the variances only grow
        // (into their caps): the bound on `P_og` and the map stay as the
        // last `condition` left them.
        let c = &self.config;
        self.p11 = at_most(self.p11 + c.offset_psd * dt, c.var_max_offset);
        self.p22 = at_most(self.p22 + c.gain_psd * dt, c.var_max_gain);
    }

    /// Takes this tick's encoder reading `theta` \[rad\], its rate `theta'`
    /// [rad/s] and the ToF sample `z` \[m\] (`None` between samples).
    /// Non-finite `theta` or `theta'`: the last rotation is kept with zero
    /// rate and the sample is not used (`Missing`).
    #[inline]
    pub fn update(&mut self, theta: T, theta_rate: T, z: Option<T>) -> UpdateOutcome<T> {
        if !both_finite(theta, theta_rate) {
            return self.encoder_missing();
        }
        self.theta = theta;
        self.theta_rate = theta_rate;
        // In range implies finite: one test on the common path.
        let (lo, hi) = (self.config.tof.distance_min, self.config.tof.distance_max);
        let z = match z {
            Some(z) if z >= lo && z <= hi => z,
            Some(z) => return self.unusable(z),
            None => {
                self.counters.missing = self.counters.missing.saturating_add(1);
                return UpdateOutcome::Missing;
            }
        };
        if self.is_stuck(z) {
            return self.stuck();
        }
        let d = self.theta - self.config.theta_center;
        // H P H^T + r, summed as (P_oo + r + 2 d P_og) + d^2 P_gg: the
        // products of `d` do not wait for P, so few operations follow it.
        let s = (self.p11 + self.r + (d + d) * self.p12) + d * d * self.p22;
        let nu = z - (self.o + self.g * d);
        let nu2 = nu * nu;
        if let Some(inv_s) = gate(nu2, s, self.config.tof.gate_nis) {
            self.correct(nu, d, inv_s);
            self.run.clear();
            self.counters.accepted = self.counters.accepted.saturating_add(1);
            return UpdateOutcome::Accepted { nis: nu2 * inv_s };
        }
        self.gated(z, d, nu2, s)
    }

    /// A non-finite `theta` or `theta'`: the last rotation kept, zero rate.
    #[cold]
    #[inline(never)]
    fn encoder_missing(&mut self) -> UpdateOutcome<T> {
        self.theta_rate = T::zero();
        self.counters.encoder_missing = self.counters.encoder_missing.saturating_add(1);
        self.counters.missing = self.counters.missing.saturating_add(1);
        UpdateOutcome::Missing
    }

    /// A sample that is not finite (`Missing`) or outside the distance
    /// range (`OutOfRange`).
    #[cold]
    #[inline(never)]
    fn unusable(&mut self, z: T) -> UpdateOutcome<T> {
        if !z.is_finite() {
            self.counters.missing = self.counters.missing.saturating_add(1);
            return UpdateOutcome::Missing;
        }
        self.counters.rejected = self.counters.rejected.saturating_add(1);
        self.counters.out_of_range = self.counters.out_of_range.saturating_add(1);
        UpdateOutcome::OutOfRange
    }

    /// A sample refused as stuck (module doc).
    #[cold]
    #[inline(never)]
    fn stuck(&mut self) -> UpdateOutcome<T> {
        self.counters.rejected = self.counters.rejected.saturating_add(1);
        self.counters.stuck = self.counters.stuck.saturating_add(1);
        UpdateOutcome::Rejected { nis: T::zero() }
    }

    /// A sample the gate refused (innovation squared `nu2` [m^2], its
    /// variance `s` [m^2]): counts it into the run of consistent refusals
    /// and re-acquires at `reacquire_after` of them (module doc).
    #[cold]
    #[inline(never)]
    fn gated(&mut self, z: T, d: T, nu2: T, s: T) -> UpdateOutcome<T> {
        let nis = nu2 * (T::one() / s);
        let c = &self.config.tof;
        if self.run.push(z, c.reacquire_spread) >= c.reacquire_after {
            self.o = z - self.g * d;
            self.p11 = self.r;
            self.p12 = T::zero();
            self.run.clear();
            self.condition();
            self.counters.reacquired = self.counters.reacquired.saturating_add(1);
            return UpdateOutcome::Reacquired;
        }
        self.counters.rejected = self.counters.rejected.saturating_add(1);
        UpdateOutcome::Rejected { nis }
    }

    /// `predict(dt)` then `update(theta, theta_rate, z)`.
    pub fn step(&mut self, dt: T, theta: T, theta_rate: T, z: Option<T>) -> UpdateOutcome<T> {
        self.predict(dt);
        self.update(theta, theta_rate, z)
    }

    /// Tracks runs of bit-identical samples; true while the present run is
    /// `stuck_after` long and the encoder moved more than `stuck_motion`.
    fn is_stuck(&mut self, z: T) -> bool {
        if self.same_len > 0 && z == self.same_z {
            self.same_len = self.same_len.saturating_add(1);
        } else {
            self.same_len = 1;
            self.same_z = z;
            self.same_theta = self.theta;
        }
        self.same_len >= self.config.stuck_after
            && (self.theta - self.same_theta).abs() > self.config.stuck_motion
    }

    /// Correction with the optimal gain `K = P H^T / s` (`H = [1, d]`,
    /// `inv_s = 1 / s`, `s = H P H^T + r`): `x += K nu` and
    /// `P <- P - P H^T H P / s = (r P + det(P) [[d^2, -d], [-d, 1]]) / s`
    /// (information form, module doc); `condition` keeps the result a
    /// covariance despite rounding.
    #[inline(always)]
    fn correct(&mut self, nu: T, d: T, inv_s: T) {
        let (p11, p12, p22, r) = (self.p11, self.p12, self.p22, self.r);
        let k1 = (p11 + p12 * d) * inv_s;
        let k2 = (p12 + p22 * d) * inv_s;
        self.o += k1 * nu;
        self.g += k2 * nu;
        let det = p11 * p22 - p12 * p12;
        // `d det` first: `d d` alone could overflow where `d det` is 0.
        let d_det = d * det;
        self.p11 = (d * d_det + r * p11) * inv_s;
        self.p12 = (r * p12 - d_det) * inv_s;
        self.p22 = (det + r * p22) * inv_s;
        self.condition();
    }

    /// Variances into their caps (NaN to the cap), `|P_og|` into
    /// `sqrt(P_oo P_gg)` (NaN to 0); a non-finite `o` or `g` back to the
    /// prior. Tested on the hot path, fixed in [`Self::repair`].
    #[inline(always)]
    fn condition(&mut self) {
        let c = &self.config;
        let caps = (c.var_max_offset, c.var_max_gain);
        if !(covariance_in_bounds([self.p11, self.p12, self.p22], caps)
            && both_finite(self.o, self.g))
        {
            self.repair();
        }
    }

    /// What [`Self::condition`] does when a value is out of bounds.
    #[cold]
    #[inline(never)]
    fn repair(&mut self) {
        let c = &self.config;
        let caps = (c.var_max_offset, c.var_max_gain);
        bound_covariance_cold([&mut self.p11, &mut self.p12, &mut self.p22], caps);
        if !(self.o.is_finite() && self.g.is_finite()) {
            self.o = c.offset;
            self.g = c.gain;
        }
    }
}

#[cfg(test)]
mod tests;
