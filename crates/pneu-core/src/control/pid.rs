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
//! SYNC eq. 39 writes the synchronisation PID with an unscaled sum,
//! `u_s(k+1) = kp e(k) + ki' sum_{i=0}^{k-1} e(k-i) + kd (e(k) - e(k-1)) / T`;
//! it is this law with `ki' = ki T` and no derivative filter.

use crate::control::fault::{all_finite, period_ok, FaultConfig, FaultFlags, FaultGuard, Guarded};
use crate::error::{check_fields, in_closed, ConfigError, InSection};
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
        check_fields!(self;
            non_negative: kp, ki, kd;
            positive: derivative_cutoff_hz;
            bounds: out_min..out_max;
        );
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

impl<T: Real> PidPositionConfig<T> {
    /// A position loop on a 0.5 m stroke (a DGPIL-25-500 class cylinder)
    /// driving a 0-10 V proportional valve with its neutral at 5 V (an
    /// MPYE class valve): command limits 0 and 10 V, offset and safe command
    /// at the neutral, positions plausible in [-0.01, 0.51] m (1 cm
    /// margins), the default fault policy. `kp` [V/m], `ki` [V/(m s)], `kd`
    /// [V s/m], `derivative_cutoff_hz` \[Hz\].
    pub fn mpye_dgpil_25_500(kp: T, ki: T, kd: T, derivative_cutoff_hz: T) -> Self {
        Self {
            pid: PidConfig {
                kp,
                ki,
                kd,
                derivative_cutoff_hz,
                out_min: T::zero(),
                out_max: T::of(10.0),
            },
            offset: T::of(5.0),
            x_min: T::of(-0.01),
            x_max: T::of(0.51),
            safe_command: T::of(5.0),
            fault: FaultConfig::default(),
        }
    }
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
        check_fields!(config; bounds: x_min..x_max; finite: x_min);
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
        self.guard.retune(
            config.fault,
            [config.safe_command],
            [config.pid.out_min],
            [config.pid.out_max],
        )?;
        self.config = config;
        Ok(())
    }

    /// Back to the initial state.
    pub fn reset(&mut self) {
        self.pid.reset();
        self.guard.reset();
    }

    crate::control::entry::entry_points! {
        /// One tick.
        fn update(PositionMeasurement<T>, PositionReference<T>) -> PidPositionOutput<T>;
        /// [`update`](Self::update) returning only the command and the fault
        /// flags: the same law, state updates and fault handling (the same
        /// bits), with the PID terms not returned (for firmware loops).
        fn update_commands(|out| Guarded { command: [out.command], flags: out.flags })
            -> Guarded<T, 1>;
    }

    /// One tick, inlined into both entry points.
    #[inline(always)]
    fn tick(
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
mod tests;
