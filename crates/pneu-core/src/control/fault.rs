//! Fault handling shared by every controller: what to command while the
//! inputs are bad, when a fault latches, and how the command returns.
//!
//! Policy (the same for every controller, tuned by [`FaultConfig`]):
//! 1. A tick whose inputs are bad (non-finite or out-of-range measurement or
//!    reference, non-positive or NaN period) runs no part of the law: no
//!    integrator, filter or estimate is updated. The controller raises
//!    [`FaultFlags::BAD_INPUT`] (and the specific cause).
//! 2. While fewer than `latch_after` bad ticks have come in a row, the last
//!    good command is held (a single dropped sample does not kick the valve).
//! 3. From the `latch_after`-th bad tick in a row the fault latches
//!    ([`FaultFlags::LATCHED`]) and the controller's configured safe command
//!    is output (for example both chamber valves closed or a 5/3 valve at
//!    neutral). With `latch_after = 1` every bad tick gives the safe command.
//! 4. When good ticks return the law runs again from its held state, and the
//!    command moves linearly from what was last output to the law's command
//!    over `recovery_ticks` ticks ([`FaultFlags::RECOVERING`]), so there is no
//!    command jump. The latch clears on the first good tick; the count of bad
//!    ticks is kept in [`FaultGuard::total_bad`].
//! 5. A law output that is not finite is never passed on: it counts as a bad
//!    tick with [`FaultFlags::NONFINITE_COMMAND`].

use crate::error::{ConfigError, ErrorKind};
use crate::num::Real;

/// Bit set of fault causes and states reported with every command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FaultFlags(pub u16);

impl FaultFlags {
    /// No fault.
    pub const NONE: Self = Self(0);
    /// This tick's inputs were bad; the law did not run.
    pub const BAD_INPUT: Self = Self(1 << 0);
    /// A measurement was NaN, infinite or outside its physical range.
    pub const BAD_MEASUREMENT: Self = Self(1 << 1);
    /// The reference was NaN or infinite.
    pub const BAD_REFERENCE: Self = Self(1 << 2);
    /// The period was zero, negative, NaN or infinite.
    pub const BAD_PERIOD: Self = Self(1 << 3);
    /// The law produced a non-finite command (treated as a bad tick).
    pub const NONFINITE_COMMAND: Self = Self(1 << 4);
    /// `latch_after` bad ticks in a row: the safe command is output.
    pub const LATCHED: Self = Self(1 << 5);
    /// Ramping back from the fault command to the law's command.
    pub const RECOVERING: Self = Self(1 << 6);
    /// The law's command was clipped to the actuator limits.
    pub const SATURATED: Self = Self(1 << 7);
    /// An auxiliary estimator rejected or lacked its sample (e.g. a ToF
    /// spike was gated out); the law ran on predictions.
    pub const ESTIMATOR_DEGRADED: Self = Self(1 << 8);

    /// True if every bit of `other` is set.
    pub const fn contains(self, other: Self) -> bool {
        self.0 & other.0 == other.0
    }
    /// True if any bit of `other` is set.
    pub const fn intersects(self, other: Self) -> bool {
        self.0 & other.0 != 0
    }
    /// Union.
    pub const fn union(self, other: Self) -> Self {
        Self(self.0 | other.0)
    }
    /// Sets the bits of `other`.
    pub fn insert(&mut self, other: Self) {
        self.0 |= other.0;
    }
    /// True if no bit is set.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }
}

impl core::ops::BitOr for FaultFlags {
    type Output = Self;
    fn bitor(self, rhs: Self) -> Self {
        self.union(rhs)
    }
}

impl core::ops::BitOrAssign for FaultFlags {
    fn bitor_assign(&mut self, rhs: Self) {
        self.insert(rhs);
    }
}

/// Tuning of the fault policy (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FaultConfig {
    /// Bad ticks in a row after which the fault latches and the safe command
    /// is output (>= 1). Default 3 (3 ms at 1 kHz).
    pub latch_after: u32,
    /// Ticks over which the command ramps back after a fault (0 = no ramp).
    /// Default 20.
    pub recovery_ticks: u32,
}

impl Default for FaultConfig {
    fn default() -> Self {
        Self {
            latch_after: 3,
            recovery_ticks: 20,
        }
    }
}

impl FaultConfig {
    /// Checks `latch_after >= 1`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.latch_after == 0 {
            return Err(ConfigError::new(
                "fault.latch_after",
                ErrorKind::NotPositive,
            ));
        }
        Ok(())
    }
}

/// The command a guard lets through this tick, with the fault flags.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guarded<T, const K: usize> {
    /// Command to send to the actuators.
    pub command: [T; K],
    /// Fault causes and states of this tick.
    pub flags: FaultFlags,
}

/// Applies the fault policy to a controller with `K` command channels.
#[derive(Debug, Clone, Copy)]
pub struct FaultGuard<T, const K: usize> {
    config: FaultConfig,
    safe: [T; K],
    last: [T; K],
    ramp_from: [T; K],
    ramp_left: u32,
    bad_in_row: u32,
    total_bad: u64,
}

impl<T: Real, const K: usize> FaultGuard<T, K> {
    /// A guard with the given policy and safe command (which must be finite;
    /// it is also the command held before the first good tick).
    pub fn new(config: FaultConfig, safe: [T; K]) -> Result<Self, ConfigError> {
        config.validate()?;
        Self::from_validated(config, safe)
    }

    /// [`new`](Self::new) with a policy that has passed `validate` (its
    /// owner's `validate` checked it); the safe command is still checked.
    pub(crate) fn from_validated(config: FaultConfig, safe: [T; K]) -> Result<Self, ConfigError> {
        debug_assert!(config.validate().is_ok());
        if safe.iter().any(|s| !s.is_finite()) {
            return Err(ConfigError::new("safe_command", ErrorKind::NotFinite));
        }
        Ok(Self {
            config,
            safe,
            last: safe,
            ramp_from: safe,
            ramp_left: 0,
            bad_in_row: 0,
            total_bad: 0,
        })
    }

    /// Replaces the policy, keeping the fault state.
    pub fn set_config(&mut self, config: FaultConfig) -> Result<(), ConfigError> {
        config.validate()?;
        self.set_policy(config);
        Ok(())
    }

    /// A validated policy; a recovery ramp under way is shortened to the
    /// new `recovery_ticks` if it is longer.
    fn set_policy(&mut self, config: FaultConfig) {
        self.config = config;
        self.ramp_left = self.ramp_left.min(config.recovery_ticks);
    }

    /// Replaces the safe command (finite), keeping the fault state; a
    /// latched guard outputs the new one from its next tick.
    pub fn set_safe_command(&mut self, safe: [T; K]) -> Result<(), ConfigError> {
        if safe.iter().any(|s| !s.is_finite()) {
            return Err(ConfigError::new("safe_command", ErrorKind::NotFinite));
        }
        self.safe = safe;
        Ok(())
    }

    /// Retunes the guard for a controller's new config: the policy, the
    /// safe command (finite, inside `[lo, hi]`) and the actuator limits
    /// `[lo, hi]` of each channel. The held command and the start of a
    /// recovery ramp are clamped into the new limits, so that every output
    /// after a retune (held, ramped or safe) lies inside them. On error
    /// nothing changes.
    pub fn retune(
        &mut self,
        config: FaultConfig,
        safe: [T; K],
        lo: [T; K],
        hi: [T; K],
    ) -> Result<(), ConfigError> {
        config.validate()?;
        for ((&s, &l), &h) in safe.iter().zip(lo.iter()).zip(hi.iter()) {
            if !s.is_finite() {
                return Err(ConfigError::new("safe_command", ErrorKind::NotFinite));
            }
            if l.is_nan() || h.is_nan() || l > h {
                return Err(ConfigError::new("limits", ErrorKind::BoundsReversed));
            }
            if s < l || s > h {
                return Err(ConfigError::new("safe_command", ErrorKind::OutOfRange));
            }
        }
        self.set_policy(config);
        self.safe = safe;
        let ends = self.last.iter_mut().zip(self.ramp_from.iter_mut());
        for ((last, from), ((&l, &h), &s)) in ends.zip(lo.iter().zip(hi.iter()).zip(safe.iter())) {
            *last = crate::num::clamp_or(*last, l, h, s);
            *from = crate::num::clamp_or(*from, l, h, s);
        }
        Ok(())
    }

    /// Back to the state after construction.
    pub fn reset(&mut self) {
        self.last = self.safe;
        self.ramp_from = self.safe;
        self.ramp_left = 0;
        self.bad_in_row = 0;
        self.total_bad = 0;
    }

    /// The safe command.
    pub fn safe_command(&self) -> [T; K] {
        self.safe
    }

    /// The command output on the previous tick.
    pub fn last_command(&self) -> [T; K] {
        self.last
    }

    /// True while the fault is latched.
    pub fn is_latched(&self) -> bool {
        self.bad_in_row >= self.config.latch_after
    }

    /// Bad ticks since construction or reset.
    pub fn total_bad(&self) -> u64 {
        self.total_bad
    }

    /// Bad ticks in a row up to now.
    pub fn bad_in_row(&self) -> u32 {
        self.bad_in_row
    }

    /// A tick whose inputs are bad (`cause` names why): holds the last
    /// command, or outputs the safe command once latched.
    pub fn bad_tick(&mut self, cause: FaultFlags) -> Guarded<T, K> {
        self.bad_in_row = self.bad_in_row.saturating_add(1);
        self.total_bad = self.total_bad.saturating_add(1);
        let mut flags = FaultFlags::BAD_INPUT | cause;
        if self.is_latched() {
            flags |= FaultFlags::LATCHED;
            self.last = self.safe;
        }
        // Whatever is output now is where the recovery ramp starts.
        self.ramp_from = self.last;
        self.ramp_left = self.config.recovery_ticks;
        Guarded {
            command: self.last,
            flags,
        }
    }

    /// A tick on which the law ran and produced `law` (already inside the
    /// actuator limits). A non-finite entry makes it a bad tick instead.
    /// After a fault the output ramps from the fault command to `law`.
    ///
    /// The usual tick (finite law, no ramp under way) is inlined into the
    /// caller; a ramp or a non-finite law goes to `guarded_tick`.
    #[inline]
    pub fn good_tick(&mut self, law: [T; K], flags: FaultFlags) -> Guarded<T, K> {
        if self.ramp_left == 0 && law.iter().all(|u| u.is_finite()) {
            self.bad_in_row = 0;
            self.last = law;
            return Guarded {
                command: law,
                flags,
            };
        }
        self.guarded_tick(law, flags)
    }

    /// [`FaultGuard::good_tick`] for every case: a non-finite law, the
    /// recovery ramp, or neither.
    fn guarded_tick(&mut self, law: [T; K], flags: FaultFlags) -> Guarded<T, K> {
        if law.iter().any(|u| !u.is_finite()) {
            return self.bad_tick(flags | FaultFlags::NONFINITE_COMMAND);
        }
        let was_faulted = self.bad_in_row > 0;
        self.bad_in_row = 0;
        let mut flags = flags;
        let mut command = law;
        if self.ramp_left > 0 && (was_faulted || self.ramp_left < self.config.recovery_ticks) {
            // Fraction of the way from the fault command to the law.
            let total = T::of(self.config.recovery_ticks as f64);
            let done = T::of((self.config.recovery_ticks - self.ramp_left + 1) as f64);
            let s = done / total;
            for (c, (&from, &to)) in command
                .iter_mut()
                .zip(self.ramp_from.iter().zip(law.iter()))
            {
                // Kept between the two ends: the interpolation can round
                // past them (5 + (1e-52 - 5) * 1 = 0), and both ends are
                // inside the actuator limits.
                let (lo, hi) = if from <= to { (from, to) } else { (to, from) };
                *c = crate::num::clamp_or(from + (to - from) * s, lo, hi, to);
            }
            self.ramp_left -= 1;
            flags |= FaultFlags::RECOVERING;
        } else {
            self.ramp_left = 0;
        }
        self.last = command;
        Guarded { command, flags }
    }
}

/// True if `dt` is a usable period (finite and > 0).
#[inline]
pub fn period_ok<T: Real>(dt: T) -> bool {
    dt.is_finite() && dt > T::zero()
}

/// True if every value is finite.
#[inline]
pub fn all_finite<T: Real>(values: &[T]) -> bool {
    values.iter().all(|v| v.is_finite())
}

#[cfg(test)]
mod tests;
