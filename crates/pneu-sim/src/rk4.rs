//! Fixed-step classical Runge-Kutta (RK4) integration of a plant between
//! control ticks.
//!
//! The controller runs at the control rate (1 kHz in the papers); the plant is
//! integrated with `substeps` RK4 steps of `h = 1 / (control_rate_hz *
//! substeps)` per control period, the input held constant over the period (a
//! zero-order hold, as a DAC or a PWM average does). 10 to 20 substeps (10 to
//! 20 kHz) resolve the chamber pressure dynamics of the papers' cylinders.
//!
//! The state is a plain `[f64; N]` (`N` a const generic): no allocation, no
//! indirection, and a plant can name its components by index constants. A
//! plant implements [`System`]: the right-hand side `dx/dt = f(t, x, u)` and,
//! optionally, a [`System::project`] hook run after every substep to apply
//! hard constraints (end stops, pressures kept in their physical band).
//!
//! Classical RK4 (Butcher tableau 0 | 1/2 1/2 | 1/2 0 1/2 | 1 0 0 1, weights
//! 1/6 1/3 1/3 1/6): local error O(h^5), global error O(h^4) on a smooth
//! right-hand side, exact for solutions that are cubic polynomials in `t`.
//! A projection or a discontinuous right-hand side (an end stop, a valve
//! switching) lowers the order locally; that is the physics, not the
//! integrator.

use crate::config::check_range;
use crate::error::{check_count, check_positive, SimConfigError};
use serde::{Deserialize, Serialize};

/// A continuous-time system `dx/dt = f(t, x, u)` with an `N`-component state.
///
/// `Input` is what the controller commands (valve voltages, PWM duties, a load
/// torque): whatever type the plant wants, held constant over one control
/// period by [`Rk4::advance`].
pub trait System<const N: usize> {
    /// The input held constant over a step.
    type Input: ?Sized;

    /// The time derivative of the state at time `t` (s), state `x` and input
    /// `u`. It should return finite values for any finite state it can reach;
    /// a non-finite component makes [`Rk4::advance`] stop with [`Diverged`].
    fn derivative(&self, t: f64, x: &[f64; N], u: &Self::Input) -> [f64; N];

    /// Called after every RK4 substep with the new state and the time `t` at
    /// the end of the substep. A plant enforces hard constraints here: a
    /// piston at an end stop is put back on the stop with its velocity into
    /// the stop set to zero, a chamber pressure that overshot the supply by
    /// integration error is clamped. The default does nothing.
    ///
    /// A projection is applied between steps, so the next step starts from
    /// the projected state; it must map finite states to finite states.
    fn project(&mut self, t: f64, x: &mut [f64; N]) {
        let _ = (t, x);
    }
}

/// One classical RK4 step of size `h` from `(t, x)` with input `u` held
/// constant; returns the state at `t + h`. No projection is applied (see
/// [`Rk4::advance`] for the loop that projects and checks).
///
/// NaN or infinite `t`, `h` or `x` propagate into the result (no panic).
pub fn rk4_step<S, const N: usize>(sys: &S, t: f64, x: &[f64; N], u: &S::Input, h: f64) -> [f64; N]
where
    S: System<N> + ?Sized,
{
    let half = 0.5 * h;
    let k1 = sys.derivative(t, x, u);
    let x2 = axpy(x, half, &k1);
    let k2 = sys.derivative(t + half, &x2, u);
    let x3 = axpy(x, half, &k2);
    let k3 = sys.derivative(t + half, &x3, u);
    let x4 = axpy(x, h, &k3);
    let k4 = sys.derivative(t + h, &x4, u);
    let sixth = h / 6.0;
    core::array::from_fn(|i| x[i] + sixth * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]))
}

/// `x + a * k`, component-wise.
#[inline]
fn axpy<const N: usize>(x: &[f64; N], a: f64, k: &[f64; N]) -> [f64; N] {
    core::array::from_fn(|i| x[i] + a * k[i])
}

/// Largest accepted control rate (Hz).
pub const MAX_CONTROL_RATE_HZ: f64 = 1.0e6;
/// Largest accepted number of substeps per control period.
pub const MAX_SUBSTEPS: u32 = 100_000;

/// The integration grid: the control rate and the RK4 substeps per period.
///
/// As a TOML section:
/// ```toml
/// [integrator]
/// control_rate_hz = 1000.0
/// substeps = 10          # h = 1e-4 s
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rk4Config {
    /// Control rate (Hz), in (0, 1e6]. The input is held over `1 / control_rate_hz`.
    pub control_rate_hz: f64,
    /// RK4 steps per control period, in [1, 100000].
    pub substeps: u32,
}

impl Rk4Config {
    /// Checks every field; the error names it (`control_rate_hz`, `substeps`)
    /// with the allowed range.
    pub fn validate(&self) -> Result<(), SimConfigError> {
        let rate = self.control_rate_hz;
        check_positive("control_rate_hz", rate)?;
        check_range(
            "control_rate_hz",
            rate,
            0.0,
            false,
            MAX_CONTROL_RATE_HZ,
            true,
        )?;
        check_count("substeps", self.substeps, 1, MAX_SUBSTEPS)?;
        Ok(())
    }
}

/// The plant state stopped being finite during [`Rk4::advance`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Diverged {
    /// Start time (s) of the substep whose result was not finite.
    pub t: f64,
    /// Index of the first non-finite state component.
    pub component: usize,
}

impl core::fmt::Display for Diverged {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "plant state component {} became non-finite in the RK4 step starting at t = {} s",
            self.component, self.t
        )
    }
}

impl std::error::Error for Diverged {}

/// A validated fixed-step RK4 integrator for one control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rk4 {
    config: Rk4Config,
    period: f64,
    h: f64,
}

impl Rk4 {
    /// Validates `config` (see [`Rk4Config::validate`]) and precomputes the
    /// control period and the step size.
    pub fn new(config: Rk4Config) -> Result<Self, SimConfigError> {
        config.validate()?;
        let period = 1.0 / config.control_rate_hz;
        Ok(Self {
            config,
            period,
            h: period / f64::from(config.substeps),
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> Rk4Config {
        self.config
    }

    /// The control period `1 / control_rate_hz` (s).
    pub fn period(&self) -> f64 {
        self.period
    }

    /// The RK4 step size `period / substeps` (s).
    pub fn step_size(&self) -> f64 {
        self.h
    }

    /// RK4 substeps per control period.
    pub fn substeps(&self) -> u32 {
        self.config.substeps
    }

    /// The time (s) of control tick `k`: `k * period`, computed by one
    /// multiplication so that long runs do not accumulate rounding in `t`.
    pub fn tick_time(&self, k: u64) -> f64 {
        k as f64 * self.period
    }

    /// Integrates `sys` over one control period from time `t0`, in place:
    /// `substeps` RK4 steps with the input `u` held, substep `j` starting at
    /// `t0 + j * h`, each followed by [`System::project`] at its end time.
    ///
    /// After each substep the state is checked: if a component is NaN or
    /// infinite, `x` is left at the last finite (projected) state and
    /// [`Diverged`] says when and which component. A non-finite `t0` is
    /// passed to the system as is (its derivative decides). Allocates nothing.
    pub fn advance<S, const N: usize>(
        &self,
        sys: &mut S,
        t0: f64,
        x: &mut [f64; N],
        u: &S::Input,
    ) -> Result<(), Diverged>
    where
        S: System<N> + ?Sized,
    {
        for j in 0..self.config.substeps {
            let t = t0 + f64::from(j) * self.h;
            let mut next = rk4_step(&*sys, t, x, u, self.h);
            let t_end = t0 + f64::from(j + 1) * self.h;
            sys.project(t_end, &mut next);
            if let Some(component) = next.iter().position(|v| !v.is_finite()) {
                return Err(Diverged { t, component });
            }
            *x = next;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
