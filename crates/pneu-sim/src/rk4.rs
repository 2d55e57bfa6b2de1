//! Fixed-step classical Runge-Kutta (RK4) integration of a plant between
//! control ticks.
//!
//! The controller runs at the control rate (1 kHz in the seeds); the plant is
//! integrated with `substeps` RK4 steps of `h = 1 / (control_rate_hz *
//! substeps)` per control period, the input held constant over the period (a
//! zero-order hold, as a DAC or a PWM average does). 10 to 20 substeps (10 to
//! 20 kHz) resolve the chamber pressure dynamics of the seeds' cylinders.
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

use crate::error::{check_positive, SimConfigError};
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
        check_positive("control_rate_hz", self.control_rate_hz)?;
        if self.control_rate_hz > MAX_CONTROL_RATE_HZ {
            return Err(SimConfigError::new(
                "control_rate_hz",
                format!(
                    "must be in (0, {MAX_CONTROL_RATE_HZ}], got {}",
                    self.control_rate_hz
                ),
            ));
        }
        if self.substeps == 0 || self.substeps > MAX_SUBSTEPS {
            return Err(SimConfigError::new(
                "substeps",
                format!("must be in [1, {MAX_SUBSTEPS}], got {}", self.substeps),
            ));
        }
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
mod tests {
    use super::*;

    /// dx/dt = f(t, x) given as a closure, input ignored.
    struct Ode<F>(F);
    impl<F: Fn(f64, &[f64; N]) -> [f64; N], const N: usize> System<N> for Ode<F> {
        type Input = ();
        fn derivative(&self, t: f64, x: &[f64; N], _u: &()) -> [f64; N] {
            (self.0)(t, x)
        }
    }

    /// Integrates from 0 to `t_end` with `n` plain RK4 steps.
    fn integrate<S: System<N, Input = ()>, const N: usize>(
        sys: &S,
        x0: [f64; N],
        t_end: f64,
        n: u32,
    ) -> [f64; N] {
        let h = t_end / f64::from(n);
        let mut x = x0;
        for j in 0..n {
            x = rk4_step(sys, f64::from(j) * h, &x, &(), h);
        }
        x
    }

    fn rk(rate: f64, substeps: u32) -> Rk4 {
        Rk4::new(Rk4Config {
            control_rate_hz: rate,
            substeps,
        })
        .unwrap()
    }

    #[test]
    fn fourth_order_convergence_on_nonlinear_odes_with_exact_solutions() {
        // x' = 1 + x^2, x(0) = 0: x = tan(t) (autonomous, nonlinear).
        let tan_ode = Ode(|_t: f64, x: &[f64; 1]| [1.0 + x[0] * x[0]]);
        // x' = x cos(t), x(0) = 1: x = exp(sin t) (the stage times matter).
        let exp_sin = Ode(|t: f64, x: &[f64; 1]| [x[0] * t.cos()]);
        let cases: [(&dyn Fn(u32) -> f64, f64); 2] = [
            (&|n| integrate(&tan_ode, [0.0], 1.2, n)[0], 1.2f64.tan()),
            (
                &|n| integrate(&exp_sin, [1.0], 3.0, n)[0],
                3.0f64.sin().exp(),
            ),
        ];
        for (solve, exact) in cases {
            let errs: Vec<f64> = [20, 40, 80, 160]
                .iter()
                .map(|&n| (solve(n) - exact).abs())
                .collect();
            for w in errs.windows(2) {
                let ratio = w[0] / w[1];
                assert!(
                    (12.0..=20.0).contains(&ratio),
                    "ratio {ratio}, errors {errs:?}"
                );
            }
        }
    }

    /// A Duffing oscillator with a held input, no closed form: the substep
    /// loop of `Rk4::advance` converges at order 4 against a fine-step run.
    struct Duffing;
    impl System<2> for Duffing {
        type Input = f64;
        fn derivative(&self, _t: f64, x: &[f64; 2], u: &f64) -> [f64; 2] {
            [x[1], -0.3 * x[1] - x[0] - 4.0 * x[0].powi(3) + u]
        }
    }

    fn run_duffing(substeps: u32) -> [f64; 2] {
        let r = rk(20.0, substeps);
        let mut x = [0.8, 0.0];
        for k in 0..20u64 {
            let u = if k < 10 { 1.0 } else { -0.5 };
            r.advance(&mut Duffing, r.tick_time(k), &mut x, &u).unwrap();
        }
        x
    }

    #[test]
    fn substep_loop_converges_at_fourth_order_against_a_fine_solution() {
        let fine = run_duffing(4096);
        let err = |s| {
            let x = run_duffing(s);
            (x[0] - fine[0]).hypot(x[1] - fine[1])
        };
        let (e1, e2, e3) = (err(4), err(8), err(16));
        for ratio in [e1 / e2, e2 / e3] {
            assert!(
                (12.0..=20.0).contains(&ratio),
                "ratio {ratio}: {e1} {e2} {e3}"
            );
        }
    }

    #[test]
    fn exact_for_cubic_polynomials_in_t() {
        // x' = 3 a t^2 + 2 b t + c: x = a t^3 + b t^2 + c t + x0, one big step.
        let (a, b, c, x0) = (1.7, -2.3, 0.9, 0.4);
        let poly = Ode(move |t: f64, _x: &[f64; 1]| [3.0 * a * t * t + 2.0 * b * t + c]);
        let exact = |t: f64| a * t.powi(3) + b * t * t + c * t + x0;
        for (t0, h) in [(0.0, 1.0), (0.5, 2.5), (-3.0, 0.7)] {
            let x = rk4_step(&poly, t0, &[exact(t0)], &(), h)[0];
            assert!((x - exact(t0 + h)).abs() <= 1e-12 * exact(t0 + h).abs().max(1.0));
        }
        // The chain x1' = x2, x2' = x3, x3' = 6 has x1 = t^3 (x depends on the
        // state now): RK4 is exact because the augmented system matrix is
        // nilpotent of order 4.
        let chain = Ode(|_t: f64, x: &[f64; 3]| [x[1], x[2], 6.0]);
        let r = rk(2.0, 3); // h = 1/6 s
        let mut x = [0.0, 0.0, 0.0];
        let mut s = chain;
        for k in 0..7u64 {
            r.advance(&mut s, r.tick_time(k), &mut x, &()).unwrap();
        }
        let t: f64 = 3.5;
        assert!((x[0] - t.powi(3)).abs() < 1e-12 * t.powi(3));
        assert!((x[1] - 3.0 * t * t).abs() < 1e-12 * 3.0 * t * t);
        assert!((x[2] - 6.0 * t).abs() < 1e-12 * 6.0 * t);
    }

    struct Harmonic(f64);
    impl System<2> for Harmonic {
        type Input = ();
        fn derivative(&self, _t: f64, x: &[f64; 2], _u: &()) -> [f64; 2] {
            [x[1], -self.0 * self.0 * x[0]]
        }
    }

    #[test]
    fn harmonic_oscillator_energy_drift_follows_the_rk4_amplification_factor() {
        // For x'' = -w^2 x, one RK4 step multiplies the energy by
        // |R(i th)|^2 = 1 - th^6/72 + th^8/576 (th = w h): the energy decays
        // monotonically, by n th^6/72 = T w th^5/72 over T, which is O(h^4)
        // and faster (h^5) for this linear oscillator.
        let w = 2.0 * std::f64::consts::PI;
        let energy = |x: &[f64; 2]| 0.5 * (x[1] * x[1] + w * w * x[0] * x[0]);
        let drift = |n: u32| {
            let x = integrate(&Harmonic(w), [1.0, 0.0], 10.0, n);
            let e0 = energy(&[1.0, 0.0]);
            let th = w * 10.0 / f64::from(n);
            let factor = 1.0 - th.powi(6) / 72.0 + th.powi(8) / 576.0;
            let predicted = 1.0 - factor.powi(n as i32);
            let measured = (e0 - energy(&x)) / e0;
            assert!(
                measured > 0.0,
                "RK4 dissipates energy of a linear oscillator"
            );
            assert!(
                (measured - predicted).abs() <= 1e-9 + 1e-6 * predicted,
                "n {n}: measured {measured}, predicted {predicted}"
            );
            measured
        };
        let (d1, d2, d3) = (drift(200), drift(400), drift(800));
        // Halving h divides the drift by ~2^5 = 32: at least the h^4 of the
        // brief (16) with margin.
        for ratio in [d1 / d2, d2 / d3] {
            assert!(
                (28.0..=36.0).contains(&ratio),
                "ratio {ratio}: {d1} {d2} {d3}"
            );
        }
    }

    struct Pendulum;
    impl System<2> for Pendulum {
        type Input = ();
        fn derivative(&self, _t: f64, x: &[f64; 2], _u: &()) -> [f64; 2] {
            [x[1], -x[0].sin()]
        }
    }

    #[test]
    fn pendulum_energy_error_is_fourth_order() {
        // A nonlinear oscillator: the energy error at a fixed time behaves as
        // the global error, O(h^4). Amplitude 2 rad, T = 7.3 s, 400 to 1600
        // steps (energy errors 7.5e-10 to 2.4e-12, well above rounding).
        let energy = |x: &[f64; 2]| 0.5 * x[1] * x[1] - x[0].cos();
        let x0 = [2.0, 0.0];
        let err = |n| (energy(&integrate(&Pendulum, x0, 7.3, n)) - energy(&x0)).abs();
        let (e1, e2, e3) = (err(400), err(800), err(1600));
        for ratio in [e1 / e2, e2 / e3] {
            // Measured: 18.1 and 17.1 (24.6 and 22.0 at 50/100/200 steps,
            // still pre-asymptotic).
            assert!(
                (12.0..=20.0).contains(&ratio),
                "ratio {ratio}: {e1} {e2} {e3}"
            );
        }
    }

    /// A mass pushed against a wall at x = 0.1 by a constant force, with a
    /// projection that stops it there.
    struct Wall {
        hits: u32,
    }
    impl System<2> for Wall {
        type Input = f64;
        fn derivative(&self, _t: f64, x: &[f64; 2], u: &f64) -> [f64; 2] {
            [x[1], *u]
        }
        fn project(&mut self, _t: f64, x: &mut [f64; 2]) {
            if x[0] > 0.1 {
                x[0] = 0.1;
                x[1] = x[1].min(0.0);
                self.hits += 1;
            }
        }
    }

    #[test]
    fn projection_runs_after_every_substep() {
        let r = rk(100.0, 10);
        let mut sys = Wall { hits: 0 };
        let mut x = [0.0, 0.0];
        for k in 0..100u64 {
            r.advance(&mut sys, r.tick_time(k), &mut x, &1.0).unwrap();
            assert!(x[0] <= 0.1);
        }
        // x = t^2 / 2 reaches 0.1 at t = sqrt(0.2) = 0.447 s, after which
        // every one of the remaining substeps is projected.
        assert_eq!(x, [0.1, 0.0]);
        let first_hit = (0.2f64.sqrt() / r.step_size()).ceil() as u32;
        assert_eq!(sys.hits, 1000 - first_hit + 1);
    }

    struct Blowup;
    impl System<1> for Blowup {
        type Input = ();
        fn derivative(&self, _t: f64, x: &[f64; 1], _u: &()) -> [f64; 1] {
            [x[0] * x[0] * 1e300]
        }
    }

    #[test]
    fn divergence_stops_at_the_last_finite_state() {
        let r = rk(1.0, 100);
        let mut x = [1.0];
        let e = r.advance(&mut Blowup, 0.0, &mut x, &()).unwrap_err();
        assert_eq!(e.component, 0);
        assert!(x[0].is_finite());
        assert_eq!(e.t, 0.0, "the first substep already overflows");
        assert!(e.to_string().contains("component 0"));
        // A NaN initial state diverges at once and is left as it was.
        let mut y = [f64::NAN];
        assert!(r.advance(&mut Blowup, 0.0, &mut y, &()).is_err());
        assert!(y[0].is_nan());
    }

    #[test]
    fn config_validation_names_the_field() {
        let bad = |rate, substeps| {
            Rk4::new(Rk4Config {
                control_rate_hz: rate,
                substeps,
            })
            .unwrap_err()
        };
        assert_eq!(bad(0.0, 10).key, "control_rate_hz");
        assert_eq!(bad(f64::NAN, 10).key, "control_rate_hz");
        assert_eq!(bad(2e6, 10).key, "control_rate_hz");
        let e = bad(1000.0, 0);
        assert_eq!(e.key, "substeps");
        assert_eq!(e.reason, "must be in [1, 100000], got 0");
        let r = rk(1000.0, 10);
        assert_eq!(r.period(), 1e-3);
        assert!((r.step_size() - 1e-4).abs() < 1e-20);
        assert_eq!(r.tick_time(1000), 1.0);
    }

    #[test]
    fn config_reads_from_toml_and_rejects_unknown_keys() {
        let c: Rk4Config = toml::from_str("control_rate_hz = 1000.0\nsubsteps = 10").unwrap();
        assert_eq!(c.substeps, 10);
        let e = toml::from_str::<Rk4Config>("control_rate_hz = 1000.0\nsubsteps = 10\nh = 1")
            .unwrap_err();
        assert!(e.to_string().contains("unknown field `h`"), "{e}");
    }
}
