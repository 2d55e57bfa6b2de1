//! Synchronisation of two cylinders (seed 000 section III-C, eq. 38-41).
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

/// The synchronisation PID of seed 000 eq. 38-41.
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
mod tests {
    use super::*;
    use crate::error::ErrorKind;

    fn config() -> SyncConfig<f64> {
        SyncConfig {
            pid: PidConfig {
                kp: 200.0,
                ki: 2000.0,
                kd: 0.0,
                derivative_cutoff_hz: 50.0,
                out_min: -1.0,
                out_max: 1.0,
            },
        }
    }

    #[test]
    fn error_and_correction_follow_eq_38_to_41() {
        let mut s = SyncPid::new(config()).unwrap();
        // Cylinder 1 ahead by 2 mm: positive e_s, positive correction that
        // is subtracted from cylinder 1.
        let out = s.update(0.003, 0.001, 1e-3);
        assert!((out.error - 0.002).abs() < 1e-15);
        let expected = 200.0 * 0.002 + 2000.0 * 0.002 * 1e-3;
        assert!((out.correction - expected).abs() < 1e-12);
        assert!(out.updated);
    }

    #[test]
    fn bad_input_is_not_integrated() {
        let mut s = SyncPid::new(config()).unwrap();
        s.update(0.002, 0.0, 1e-3);
        let i = s.pid.integral();
        assert!(!s.update(f64::NAN, 0.0, 1e-3).updated);
        assert!(!s.update(0.002, 0.0, 0.0).updated);
        assert_eq!(s.pid.integral(), i);
    }

    #[test]
    fn validation_names_the_nested_field() {
        let mut c = config();
        c.pid.kp = -1.0;
        let e = SyncPid::new(c).unwrap_err();
        assert!(e.is_at("pid.kp"), "{e}");
        assert_eq!(e.kind, ErrorKind::Negative);
    }

    /// Two first-order axes x_i' = b_i u_i with different gains (different
    /// friction/valve behaviour) tracking the same ramp under the same P law:
    /// the synchronisation term shrinks the largest synchronisation error.
    #[test]
    fn synchronisation_reduces_the_synchronisation_error() {
        fn run(with_sync: bool) -> f64 {
            let mut s = SyncPid::new(config()).unwrap();
            let (b1, b2) = (1.0, 0.6);
            let (mut x1, mut x2) = (0.0f64, 0.0f64);
            let dt = 1e-3;
            let mut worst = 0.0f64;
            for k in 0..2000 {
                let t = k as f64 * dt;
                let xd = 0.1 * t;
                let (e1, e2) = (x1 - xd, x2 - xd);
                let u_s = if with_sync {
                    s.update(e1, e2, dt).correction
                } else {
                    0.0
                };
                let u1 = (-20.0 * e1 + 0.1 - u_s).clamp(-1.0, 1.0);
                let u2 = (-20.0 * e2 + 0.1 + u_s).clamp(-1.0, 1.0);
                x1 += b1 * u1 * dt;
                x2 += b2 * u2 * dt;
                worst = worst.max((e1 - e2).abs());
            }
            worst
        }
        let (off, on) = (run(false), run(true));
        assert!(on < 0.5 * off, "with sync {on}, without {off}");
    }
}
