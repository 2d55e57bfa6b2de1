//! Discrete PID with anti-windup and a filtered derivative, and the baseline
//! PID position controller built on it (for comparisons with the adaptive
//! laws).
//!
//! The law, per tick of period `dt` \[s\], on an error `e`:
//!
//! ```text
//! u = kp e + I + kd D,    I <- I + ki e dt,    D = LP(de/dt)
//! ```
//!
//! - `I` is the integral *term* (already multiplied by `ki`), so a change of
//!   `ki` does not make the output jump (bumpless retuning).
//! - `D` is the backward difference `(e_k - e_{k-1}) / dt` through a
//!   first-order low-pass ([`crate::filter::LowPass1`]) at
//!   `derivative_cutoff_hz`; on the first tick after construction or reset it
//!   is zero. Callers that measure the rate (a velocity) pass it with
//!   [`Pid::update_with_rate`] instead.
//! - Anti-windup by conditional integration (clamping): the integral does not
//!   grow while the output is saturated and the error pushes further into
//!   the limit; it is also kept inside `[out_min, out_max]`.
//!
//! Seed 000 eq. 39 writes the synchronisation PID with an unscaled sum,
//! `u_s(k+1) = kp e(k) + ki' sum_{i=0}^{k-1} e(k-i) + kd (e(k) - e(k-1)) / T`;
//! it is this law with `ki' = ki T` and no derivative filter.

use crate::control::fault::{all_finite, period_ok, FaultConfig, FaultFlags, FaultGuard};
use crate::error::{bounds, finite, in_closed, non_negative, positive, ConfigError, InSection};
use crate::filter::{LowPass1, LowPass1Config};
use crate::num::{clamp_or, Real};

/// Gains and limits of a [`Pid`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PidConfig<T> {
    /// Proportional gain [output unit / error unit], >= 0.
    pub kp: T,
    /// Integral gain [output unit / (error unit s)], >= 0.
    pub ki: T,
    /// Derivative gain [output unit s / error unit], >= 0.
    pub kd: T,
    /// Cut-off of the derivative low-pass \[Hz\], > 0.
    pub derivative_cutoff_hz: T,
    /// Lower output limit, finite.
    pub out_min: T,
    /// Upper output limit, finite, >= `out_min`.
    pub out_max: T,
}

impl<T: Real> PidConfig<T> {
    /// Checks every field; the error names it.
    pub fn validate(&self) -> Result<(), ConfigError> {
        non_negative("kp", self.kp)?;
        non_negative("ki", self.ki)?;
        non_negative("kd", self.kd)?;
        positive("derivative_cutoff_hz", self.derivative_cutoff_hz)?;
        bounds("out_min", self.out_min, "out_max", self.out_max)?;
        Ok(())
    }
}

/// Each term of one PID evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PidTerms<T> {
    /// Proportional term `kp e`.
    pub p: T,
    /// Integral term `I` (after this tick's update).
    pub i: T,
    /// Derivative term `kd D`.
    pub d: T,
    /// `p + i + d` before the output limits.
    pub unsaturated: T,
    /// The output, inside `[out_min, out_max]`.
    pub output: T,
    /// True if the limits clipped the output.
    pub saturated: bool,
}

/// Discrete PID state (see the module docs for the law).
#[derive(Debug, Clone, Copy)]
pub struct Pid<T> {
    config: PidConfig<T>,
    integral: T,
    prev_error: T,
    has_prev: bool,
    derivative: LowPass1<T>,
}

impl<T: Real> Pid<T> {
    /// A PID at rest (zero integral, no previous error).
    pub fn new(config: PidConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        let derivative = LowPass1::new(LowPass1Config {
            cutoff_hz: config.derivative_cutoff_hz,
        })?;
        Ok(Self {
            config,
            integral: T::zero(),
            prev_error: T::zero(),
            has_prev: false,
            derivative,
        })
    }

    /// The gains in use.
    pub fn config(&self) -> &PidConfig<T> {
        &self.config
    }

    /// Retunes without touching the state (bumpless): the integral term is
    /// kept as it is, and clipped into the new output limits.
    pub fn set_config(&mut self, config: PidConfig<T>) -> Result<(), ConfigError> {
        config.validate()?;
        self.derivative.set_config(LowPass1Config {
            cutoff_hz: config.derivative_cutoff_hz,
        })?;
        self.config = config;
        self.integral = clamp_or(self.integral, config.out_min, config.out_max, T::zero());
        Ok(())
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.integral = T::zero();
        self.prev_error = T::zero();
        self.has_prev = false;
        self.derivative.reset(T::zero());
    }

    /// The integral term.
    pub fn integral(&self) -> T {
        self.integral
    }

    /// Sets the integral term (clipped into the output limits; a NaN is
    /// ignored). An outer loop uses it for its own anti-windup, restoring
    /// the value from before a tick whose output it could not apply.
    pub fn set_integral(&mut self, integral: T) {
        let c = &self.config;
        self.integral = clamp_or(integral, c.out_min, c.out_max, self.integral);
    }

    /// One tick on error `e` with the derivative from the filtered backward
    /// difference. Non-finite `e` or a bad `dt` (zero, negative, NaN, inf):
    /// the state is not touched and the terms of the held state are returned
    /// with `p = d = 0` (callers normally filter bad ticks out before).
    pub fn update(&mut self, e: T, dt: T) -> PidTerms<T> {
        if !e.is_finite() || !period_ok(dt) {
            return self.held();
        }
        let raw_rate = if self.has_prev {
            (e - self.prev_error) / dt
        } else {
            T::zero()
        };
        if !raw_rate.is_finite() {
            return self.held();
        }
        let rate = if self.has_prev {
            self.derivative.update(dt, raw_rate)
        } else {
            T::zero()
        };
        self.prev_error = e;
        self.has_prev = true;
        self.step(e, rate, dt)
    }

    /// One tick with a measured error rate `e_rate` (for example
    /// `v_ref - v`), used unfiltered. Bad input as for [`Pid::update`].
    pub fn update_with_rate(&mut self, e: T, e_rate: T, dt: T) -> PidTerms<T> {
        if !e.is_finite() || !e_rate.is_finite() || !period_ok(dt) {
            return self.held();
        }
        self.prev_error = e;
        self.has_prev = true;
        self.step(e, e_rate, dt)
    }

    fn held(&self) -> PidTerms<T> {
        let c = &self.config;
        let output = clamp_or(self.integral, c.out_min, c.out_max, c.out_min);
        PidTerms {
            p: T::zero(),
            i: self.integral,
            d: T::zero(),
            unsaturated: self.integral,
            output,
            saturated: output != self.integral,
        }
    }

    fn step(&mut self, e: T, rate: T, dt: T) -> PidTerms<T> {
        let c = self.config;
        let p = c.kp * e;
        let d = c.kd * rate;
        let candidate = self.integral + c.ki * e * dt;
        let trial = p + candidate + d;
        // Conditional integration: refuse the step if it pushes further into
        // a saturated limit.
        let winds_up = (trial > c.out_max && e > T::zero()) || (trial < c.out_min && e < T::zero());
        if !winds_up && candidate.is_finite() {
            self.integral = clamp_or(candidate, c.out_min, c.out_max, self.integral);
        }
        let unsaturated = p + self.integral + d;
        // `p + i + d` is NaN when huge gains overflow the terms to +inf and
        // -inf; the output then falls back on the (clamped) integral, which
        // is inside the limits (0 need not be).
        let held = clamp_or(self.integral, c.out_min, c.out_max, c.out_min);
        let output = clamp_or(unsaturated, c.out_min, c.out_max, held);
        PidTerms {
            p,
            i: self.integral,
            d,
            unsaturated,
            output,
            saturated: output != unsaturated,
        }
    }
}

/// Configuration of the baseline [`PidPosition`] controller: a PID on the
/// position error with the velocity error as derivative signal, added to an
/// offset (for example 5 V, the neutral of a 5/3 valve).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PidPositionConfig<T> {
    /// PID gains; `out_min`/`out_max` are the command limits (e.g. 0 and 10 V).
    pub pid: PidConfig<T>,
    /// Command at zero PID output, inside the limits (e.g. the valve neutral).
    pub offset: T,
    /// Lowest plausible position measurement \[m\]; below it a sample is bad.
    pub x_min: T,
    /// Highest plausible position measurement \[m\].
    pub x_max: T,
    /// Command output once a fault latches (e.g. the neutral), inside the
    /// limits.
    pub safe_command: T,
    /// Fault policy (see [`crate::control::fault`]).
    pub fault: FaultConfig,
}

/// Measurements of [`PidPosition`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PositionMeasurement<T> {
    /// Position \[m\].
    pub x: T,
    /// Velocity [m/s].
    pub v: T,
}

/// Reference of [`PidPosition`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PositionReference<T> {
    /// Desired position \[m\].
    pub x: T,
    /// Desired velocity [m/s].
    pub v: T,
}

/// Output of [`PidPosition::update`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidPositionOutput<T> {
    /// Command to the actuator, inside the limits and finite.
    pub command: T,
    /// The PID terms of this tick (zero-gain terms on a bad tick).
    pub terms: PidTerms<T>,
    /// Fault flags of this tick.
    pub flags: FaultFlags,
}

/// Baseline PID position controller with anti-windup and the shared fault
/// policy. Bad ticks (non-finite or out-of-range position, non-finite
/// velocity or reference, bad `dt`) leave the integral untouched.
#[derive(Debug, Clone, Copy)]
pub struct PidPosition<T> {
    config: PidPositionConfig<T>,
    pid: Pid<T>,
    guard: FaultGuard<T, 1>,
}

impl<T: Real> PidPosition<T> {
    /// Validates `config` (nested fields are named `pid.kp`, ...).
    pub fn new(config: PidPositionConfig<T>) -> Result<Self, ConfigError> {
        Self::validate(&config)?;
        Ok(Self {
            config,
            pid: Pid::new(Self::shifted(&config))?,
            guard: FaultGuard::new(config.fault, [config.safe_command])?,
        })
    }

    fn validate(config: &PidPositionConfig<T>) -> Result<(), ConfigError> {
        config.pid.validate().in_section("pid")?;
        let (lo, hi) = (config.pid.out_min, config.pid.out_max);
        in_closed("offset", config.offset, lo, hi)?;
        in_closed("safe_command", config.safe_command, lo, hi)?;
        bounds("x_min", config.x_min, "x_max", config.x_max)?;
        finite("x_min", config.x_min)?;
        config.fault.validate()
    }

    /// The PID sees limits relative to the offset.
    fn shifted(config: &PidPositionConfig<T>) -> PidConfig<T> {
        PidConfig {
            out_min: config.pid.out_min - config.offset,
            out_max: config.pid.out_max - config.offset,
            ..config.pid
        }
    }

    /// The configuration in use.
    pub fn config(&self) -> &PidPositionConfig<T> {
        &self.config
    }

    /// Retunes gains and limits, keeping the integral (bumpless).
    pub fn set_config(&mut self, config: PidPositionConfig<T>) -> Result<(), ConfigError> {
        Self::validate(&config)?;
        self.pid.set_config(Self::shifted(&config))?;
        self.guard.set_config(config.fault)?;
        self.guard.set_safe_command([config.safe_command])?;
        self.config = config;
        Ok(())
    }

    /// Back to the initial state.
    pub fn reset(&mut self) {
        self.pid.reset();
        self.guard.reset();
    }

    /// One tick.
    pub fn update(
        &mut self,
        meas: &PositionMeasurement<T>,
        reference: &PositionReference<T>,
        dt: T,
    ) -> PidPositionOutput<T> {
        let c = &self.config;
        let mut cause = FaultFlags::NONE;
        if !period_ok(dt) {
            cause |= FaultFlags::BAD_PERIOD;
        }
        if !all_finite(&[meas.x, meas.v]) || meas.x < c.x_min || meas.x > c.x_max {
            cause |= FaultFlags::BAD_MEASUREMENT;
        }
        if !all_finite(&[reference.x, reference.v]) {
            cause |= FaultFlags::BAD_REFERENCE;
        }
        if !cause.is_empty() {
            let g = self.guard.bad_tick(cause);
            return PidPositionOutput {
                command: g.command[0],
                terms: PidTerms::default(),
                flags: g.flags,
            };
        }
        let terms = self
            .pid
            .update_with_rate(reference.x - meas.x, reference.v - meas.v, dt);
        let mut flags = FaultFlags::NONE;
        if terms.saturated {
            flags |= FaultFlags::SATURATED;
        }
        // The PID works in limits shifted by the offset; shifting back can
        // round an ulp outside `[out_min, out_max]`, so clamp once more.
        let command = clamp_or(
            c.offset + terms.output,
            c.pid.out_min,
            c.pid.out_max,
            c.safe_command,
        );
        let g = self.guard.good_tick([command], flags);
        PidPositionOutput {
            command: g.command[0],
            terms,
            flags: g.flags,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::ErrorKind;
    use proptest::prelude::*;

    fn cfg(kp: f64, ki: f64, kd: f64) -> PidConfig<f64> {
        PidConfig {
            kp,
            ki,
            kd,
            derivative_cutoff_hz: 1.0e9,
            out_min: -10.0,
            out_max: 10.0,
        }
    }

    #[test]
    fn validation_names_the_field() {
        let mut c = cfg(1.0, 1.0, 1.0);
        c.kd = -1.0;
        assert_eq!(
            Pid::new(c).unwrap_err(),
            ConfigError::new("kd", ErrorKind::Negative)
        );
        let mut c = cfg(1.0, 1.0, 1.0);
        c.out_min = 11.0;
        assert_eq!(
            Pid::new(c).unwrap_err(),
            ConfigError::new("out_min", ErrorKind::BoundsReversed)
        );
        let mut p = position_config();
        p.pid.ki = f64::NAN;
        let e = PidPosition::new(p).unwrap_err();
        assert!(e.is_at("pid.ki"), "{e}");
        let mut p = position_config();
        p.offset = 11.0;
        assert!(PidPosition::new(p).unwrap_err().is_at("offset"));
    }

    /// With an unfiltered derivative the law equals seed 000 eq. 39 with
    /// ki' = ki T (the sequence starts at e(0) = 0, where eq. 39's sum,
    /// which omits e(0), and this law agree).
    #[test]
    fn matches_seed_000_eq_39() {
        let (kp, ki, kd, t) = (2.0, 30.0, 0.05, 1.0e-3);
        let mut pid = Pid::new(cfg(kp, ki, kd)).unwrap();
        let e: [f64; 8] = [0.0, 0.01, 0.03, 0.02, -0.01, -0.02, 0.005, 0.0];
        for k in 0..e.len() {
            let out = pid.update(e[k], t);
            let sum: f64 = (0..k).map(|i| e[k - i]).sum();
            let prev = if k == 0 { e[0] } else { e[k - 1] };
            let eq39 = kp * e[k] + ki * t * sum + kd * (e[k] - prev) / t;
            assert!(
                (out.output - eq39).abs() < 1e-12,
                "k = {k}: {} vs {eq39}",
                out.output
            );
        }
    }

    #[test]
    fn integral_accumulates_ki_e_dt() {
        let mut pid = Pid::new(cfg(0.0, 4.0, 0.0)).unwrap();
        let mut out = PidTerms::default();
        for _ in 0..100 {
            out = pid.update(0.5, 1.0e-2);
        }
        assert!((out.i - 4.0 * 0.5 * 1.0).abs() < 1e-12);
    }

    #[test]
    fn derivative_filter_is_first_order() {
        // A ramp e = r t has de/dt = r; through the 10 Hz low-pass the
        // derivative term approaches kd r like 1 - exp(-w t).
        let mut c = cfg(0.0, 0.0, 1.0);
        c.derivative_cutoff_hz = 10.0;
        let mut pid = Pid::new(c).unwrap();
        let (r, dt) = (3.0, 1.0e-3);
        let w = 2.0 * core::f64::consts::PI * 10.0;
        let mut out = PidTerms::default();
        for k in 0..=200 {
            out = pid.update(r * k as f64 * dt, dt);
        }
        // 200 filtered samples of the constant rate r (the first tick has no rate).
        let expected = r * (1.0 - (-w * dt * 200.0).exp());
        assert!((out.d - expected).abs() < 1e-9, "{} vs {expected}", out.d);
    }

    #[test]
    fn anti_windup_stops_the_integral_in_saturation() {
        let mut pid = Pid::new(cfg(1.0, 100.0, 0.0)).unwrap();
        for _ in 0..1000 {
            let out = pid.update(20.0, 1.0e-3);
            assert_eq!(out.output, 10.0);
            assert!(out.saturated);
        }
        // The integral did not run away: it is inside the output limits, so
        // the output leaves saturation as soon as the error turns.
        assert!(pid.integral() <= 10.0);
        let out = pid.update(-15.0, 1.0e-3);
        assert!(out.output < 10.0, "{}", out.output);
    }

    #[test]
    fn retuning_is_bumpless() {
        let mut pid = Pid::new(cfg(1.0, 10.0, 0.0)).unwrap();
        for _ in 0..50 {
            pid.update(0.2, 1.0e-3);
        }
        let before = pid.update(0.0, 1.0e-3).output;
        pid.set_config(cfg(1.0, 40.0, 0.0)).unwrap();
        let after = pid.update(0.0, 1.0e-3).output;
        assert_eq!(before, after);
        assert!(pid.set_config(cfg(-1.0, 1.0, 0.0)).is_err());
        assert_eq!(pid.config().ki, 40.0);
    }

    #[test]
    fn bad_input_leaves_the_state_alone() {
        let mut pid = Pid::new(cfg(1.0, 10.0, 1.0)).unwrap();
        pid.update(0.3, 1.0e-3);
        let i = pid.integral();
        for (e, dt) in [
            (f64::NAN, 1e-3),
            (0.3, 0.0),
            (0.3, -1.0),
            (0.3, f64::NAN),
            (f64::INFINITY, 1e-3),
        ] {
            let out = pid.update(e, dt);
            assert_eq!(pid.integral(), i);
            assert!(out.output.is_finite());
        }
    }

    fn position_config() -> PidPositionConfig<f64> {
        PidPositionConfig {
            pid: PidConfig {
                kp: 60.0,
                ki: 120.0,
                kd: 8.0,
                derivative_cutoff_hz: 100.0,
                out_min: 0.0,
                out_max: 10.0,
            },
            offset: 5.0,
            x_min: -0.01,
            x_max: 0.51,
            safe_command: 5.0,
            fault: FaultConfig::default(),
        }
    }

    /// Plant x'' = g (u - 5) - c v - d with a constant disturbance d: the
    /// integral removes the steady-state error; commands stay in [0, 10].
    fn run_closed_loop<T: Real>() -> (T, T) {
        let cfg = position_config();
        let cfg_t = PidPositionConfig {
            pid: PidConfig {
                kp: T::of(cfg.pid.kp),
                ki: T::of(cfg.pid.ki),
                kd: T::of(cfg.pid.kd),
                derivative_cutoff_hz: T::of(100.0),
                out_min: T::zero(),
                out_max: T::of(10.0),
            },
            offset: T::of(5.0),
            x_min: T::of(-0.01),
            x_max: T::of(0.51),
            safe_command: T::of(5.0),
            fault: FaultConfig::default(),
        };
        let mut c = PidPosition::new(cfg_t).unwrap();
        let (g, damp, d) = (T::of(2.0), T::of(5.0), T::of(0.3));
        let dt = T::of(1.0e-3);
        let (mut x, mut v) = (T::of(0.1), T::zero());
        let target = T::of(0.2);
        let mut max_u_dev = T::zero();
        for _ in 0..8000 {
            let out = c.update(
                &PositionMeasurement { x, v },
                &PositionReference {
                    x: target,
                    v: T::zero(),
                },
                dt,
            );
            assert!(out.command >= T::zero() && out.command <= T::of(10.0));
            max_u_dev = max_u_dev.max((out.command - T::of(5.0)).abs());
            // 10 explicit Euler substeps per tick, command held.
            let h = dt / T::of(10.0);
            for _ in 0..10 {
                let a = g * (out.command - T::of(5.0)) - damp * v - d;
                x += v * h;
                v += a * h;
            }
        }
        (x - target, max_u_dev)
    }

    #[test]
    fn closed_loop_reaches_the_target_despite_a_constant_disturbance() {
        let (e64, u64_) = run_closed_loop::<f64>();
        assert!(e64.abs() < 1e-5, "f64 error {e64}");
        assert!(u64_ > 0.0);
        let (e32, _) = run_closed_loop::<f32>();
        assert!(e32.abs() < 1e-4, "f32 error {e32}");
    }

    #[test]
    fn faults_hold_the_integral_and_recover_without_a_jump() {
        let mut c = PidPosition::new(position_config()).unwrap();
        let r = PositionReference { x: 0.2, v: 0.0 };
        let m = PositionMeasurement { x: 0.19, v: 0.0 };
        let mut last = 0.0;
        for _ in 0..10 {
            last = c.update(&m, &r, 1e-3).command;
        }
        let i = c.pid.integral();
        let bad = c.update(
            &PositionMeasurement {
                x: f64::NAN,
                v: 0.0,
            },
            &r,
            1e-3,
        );
        assert_eq!(bad.command, last);
        assert!(bad.flags.contains(FaultFlags::BAD_MEASUREMENT));
        assert!(c.update(&m, &r, 0.0).flags.contains(FaultFlags::BAD_PERIOD));
        let latched = c.update(&PositionMeasurement { x: 9.0, v: 0.0 }, &r, 1e-3);
        assert!(latched.flags.contains(FaultFlags::LATCHED));
        assert_eq!(latched.command, 5.0);
        assert_eq!(c.pid.integral(), i);
        let back = c.update(&m, &r, 1e-3);
        assert!(back.flags.contains(FaultFlags::RECOVERING));
        // First of 20 ramp steps from the safe command towards the law (which
        // has integrated one more tick, ki e dt = 1.2e-3, since `last`).
        let law = last + 120.0 * 0.01 * 1e-3;
        assert!(
            ((back.command - 5.0) - (law - 5.0) / 20.0).abs() < 1e-9,
            "{}",
            back.command
        );
    }

    proptest! {
        #[test]
        fn commands_are_finite_and_inside_limits(
            xs in proptest::collection::vec((prop::num::f64::ANY, prop::num::f64::ANY, prop::num::f64::ANY, prop::num::f64::ANY), 1..40)
        ) {
            let mut c = PidPosition::new(position_config()).unwrap();
            for (x, v, r, dt) in xs {
                let out = c.update(&PositionMeasurement { x, v }, &PositionReference { x: r, v: 0.0 }, dt);
                prop_assert!(out.command.is_finite());
                prop_assert!((0.0..=10.0).contains(&out.command));
                prop_assert!(c.pid.integral().is_finite());
            }
        }
    }
}
