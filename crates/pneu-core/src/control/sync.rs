//! Synchronisation of two cylinders (SYNC section III-C, eq. 38-41).
//!
//! The synchronisation error is the difference of the two tracking errors,
//! `e_s = e_x1 - e_x2` with `e_xi = x_i - x_d` (eq. 38). A discrete PID on
//! it ([`crate::control::pid::Pid`], eq. 39 with `ki' = ki T`, anti-windup
//! and a filtered derivative) gives `u_s`, which is subtracted from the
//! chamber-A valve command of cylinder 1 and added to that of cylinder 2
//! (eq. 40-41: `u_2c = u_2 - u_s`, `u_3c = u_3 + u_s`). A cylinder that runs
//! ahead (`e_s > 0`) is thus held back and the other pushed on. The PID's
//! output limits bound the correction \[V\]; the motion controllers saturate
//! the corrected commands to the valve range.

use crate::control::fault::period_ok;
use crate::control::pid::{Pid, PidConfig, PidTerms};
use crate::error::{ConfigError, InSection};
use crate::num::Real;

/// Configuration of [`SyncPid`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SyncConfig<T> {
    /// PID gains on `e_s` [V/m, V/(m s), V s/m]; `out_min`/`out_max` bound
    /// the correction `u_s` \[V\].
    pub pid: PidConfig<T>,
}

impl<T: Real> SyncConfig<T> {
    /// Checks the PID (errors named `pid.kp`, ...).
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.pid.validate().in_section("pid")
    }
}

/// One tick of the synchronisation law.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SyncOutput<T> {
    /// Synchronisation error `e_s = e_x1 - e_x2` \[m\] (eq. 38).
    pub error: T,
    /// Correction `u_s` \[V\]: subtract from cylinder 1, add to cylinder 2.
    pub correction: T,
    /// The PID terms.
    pub terms: PidTerms<T>,
    /// False if the inputs were bad and the PID did not run (the correction
    /// is then held at the integral term).
    pub updated: bool,
}

/// The synchronisation PID of SYNC eq. 38-41.
#[derive(Debug, Clone, Copy)]
pub struct SyncPid<T> {
    pid: Pid<T>,
}

impl<T: Real> SyncPid<T> {
    /// A synchronisation PID at rest.
    pub fn new(config: SyncConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            pid: Pid::new(config.pid).in_section("pid")?,
        })
    }

    /// Retunes, keeping the integral (bumpless).
    pub fn set_config(&mut self, config: SyncConfig<T>) -> Result<(), ConfigError> {
        config.validate()?;
        self.pid.set_config(config.pid).in_section("pid")
    }

    /// The gains in use.
    pub fn config(&self) -> SyncConfig<T> {
        SyncConfig {
            pid: *self.pid.config(),
        }
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.pid.reset();
    }

    /// The integral term of the PID \[V\].
    pub fn integral(&self) -> T {
        self.pid.integral()
    }

    /// Restores the integral term (see [`Pid::set_integral`]).
    pub fn set_integral(&mut self, integral: T) {
        self.pid.set_integral(integral);
    }

    /// One tick with the two tracking errors `e_x1 = x_1 - x_d`,
    /// `e_x2 = x_2 - x_d` \[m\]. Non-finite errors or a bad `dt` leave the PID
    /// untouched (`updated = false`).
    pub fn update(&mut self, e_x1: T, e_x2: T, dt: T) -> SyncOutput<T> {
        let error = e_x1 - e_x2;
        let updated = error.is_finite() && period_ok(dt);
        let terms = self.pid.update(error, dt);
        SyncOutput {
            error,
            correction: terms.output,
            terms,
            updated,
        }
    }
}

#[cfg(test)]
mod tests;
