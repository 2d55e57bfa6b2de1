//! Linear filters for the estimation loops: first- and second-order
//! low-passes, a third-order state-variable differentiating filter (filtered
//! value, first and second derivative) and the stable regressor filter used to
//! estimate parameters without differentiating a noisy pressure.
//!
//! # Discretisation
//! Every filter is a continuous-time linear system, discretised **exactly**
//! (through the matrix exponential, not by approximation) for the sample
//! period `dt` passed to each `update`. The discrete poles are `exp(s_i dt)`,
//! inside the unit circle for every `dt > 0` whatever the ratio of `dt` to
//! the time constant, so no filter can become unstable (unlike forward
//! Euler) and none needs prewarping (unlike the bilinear transform, which
//! keeps stability but warps the frequency axis). Two holds are used:
//! - [`LowPass1`] and [`LowPass2`]: zero-order hold (ZOH), the input held
//!   over the step. Suited to smoothing a held command or a measurement; at
//!   the sample instants the output is exactly the continuous response to
//!   the held input, which is what the tests check.
//! - [`StateVariableFilter`] and [`RegressorFilter`]: first-order hold (FOH,
//!   triangle hold), the input interpolated linearly between samples. Their
//!   outputs include derivatives: with a staircase input the filtered
//!   derivatives jump at every sample and the filtered acceleration ripples
//!   at the sample rate (sampling that ripple at a fixed phase biases it),
//!   while with a piecewise-linear input the filtered signal is continuously
//!   differentiable, a ramp is reproduced exactly (exact slope, zero
//!   acceleration after the transient) and the regressor filter's identity
//!   `x_f' = lambda_f (x - x_f)` holds at every sample instant. FOH also has
//!   no half-sample hold delay.
//!
//! With the scaled state `z` (`z' = w (A0 z + B0 u)`, `theta = w dt`) the
//! updates are `z <- z + M1 (A0 z + B0 u)` (ZOH) and
//! `z <- z + M1 (A0 z + B0 u_prev) + M2 B0 (u - u_prev)` (FOH), with
//! `M1 = theta phi_1(theta A0)`, `M2 = theta phi_2(theta A0)`,
//! `phi_1(X) = (e^X - I) X^-1`, `phi_2(X) = (phi_1(X) - I) X^-1`: this is
//! algebraically `e^{A dt} z + int_0^dt e^{A (dt - s)} B u(s) ds`, and in
//! this form a state at equilibrium (`A0 z + B0 u = 0`) is reproduced bit
//! for bit, so the DC gain is exactly 1. `M1`, `M2` are computed by scaling
//! and squaring with a Taylor series, or beyond 100 time constants of the
//! slowest mode by their exact asymptotic forms, and only when `dt` changes
//! (each filter caches the `dt` its coefficients were computed for).
//!
//! # Invalid inputs
//! A non-finite or non-positive `dt` (NaN, +-inf, 0, negative) or a
//! non-finite input (NaN, +-inf) leaves the state unchanged and the update
//! returns the previous output ("hold"). Every frequency in a config is in
//! **Hz** (the field name says so) and is converted once to rad/s.

use crate::error::{positive, ConfigError, ErrorKind};
use crate::num::At;
use crate::num::Real;
use nalgebra::{SMatrix, SVector};

/// True for a usable sample period: finite and > 0.
#[inline]
fn valid_dt<T: Real>(dt: T) -> bool {
    dt.is_finite() && dt > T::zero()
}

/// Hz to rad/s.
#[inline]
fn rad_s<T: Real>(hz: T) -> T {
    hz * T::two_pi()
}

/// Steps longer than this many time constants of the slowest mode use the
/// asymptotic form of the hold gains (exact to `e^{-100} < 1e-40`).
const MAX_TIME_CONSTANTS: f64 = 100.0;

/// Hold gains of `z' = w (A0 z + B0 u)` over one step `dt = theta / w`:
/// `M1 = theta phi_1(theta A0)` and `M2 = theta phi_2(theta A0)` with
/// `phi_1(X) = sum_k X^k/(k+1)!`, `phi_2(X) = sum_k X^k/(k+2)!`. The exact
/// ZOH step is `z + M1 (A0 z + B0 u)`, the exact FOH step (input linear from
/// `u0` to `u1`) is `z + M1 (A0 z + B0 u0) + M2 B0 (u1 - u0)`.
///
/// For `theta <= theta_cap`: scaling and squaring, `Y = theta A0 / 2^s` with
/// `||Y||_inf <= 1/2`, 17-term Taylor series (truncation below `1e-19`), then
/// `s` doublings `phi_1(2Y) = phi_1(Y) (e^Y + I) / 2`,
/// `phi_2(2Y) = ((e^Y + I) phi_2(Y) + phi_1(Y)) / 4`, `e^Y = I + Y phi_1(Y)`.
/// For `theta > theta_cap` (more than [`MAX_TIME_CONSTANTS`] time constants,
/// `e^{theta A0}` negligible): `M1 = -A0^-1`, `M2 = -A0^-1 - A0^-2 / theta`,
/// which also covers `theta = inf`.
fn hold_gains<T: Real, const N: usize>(
    a0: &SMatrix<T, N, N>,
    a0_inv: &SMatrix<T, N, N>,
    theta: T,
    theta_cap: T,
) -> (SMatrix<T, N, N>, SMatrix<T, N, N>) {
    if theta > theta_cap {
        let m1 = -*a0_inv;
        let m2 = m1 - a0_inv * a0_inv * (T::one() / theta);
        return (m1, m2);
    }
    let x = a0 * theta;
    let mut norm = T::zero();
    for i in 0..N {
        let mut row = T::zero();
        for j in 0..N {
            row += x.at((i, j)).abs();
        }
        norm = norm.max(row);
    }
    let half = T::of(0.5);
    let quarter = T::of(0.25);
    let mut scale = T::one();
    let mut squarings = 0u32;
    // theta <= theta_cap keeps the count small (< 40 for valid configs); the
    // bound only makes termination obvious.
    while norm * scale > half && squarings < 256 {
        scale *= half;
        squarings += 1;
    }
    let mut y = x * scale;
    let id = SMatrix::<T, N, N>::identity();
    // term = Y^k / k!
    let mut term = id;
    let mut f1 = id;
    let mut f2 = id * half;
    for k in 1..=16u32 {
        term = term * y * (T::one() / T::of(f64::from(k)));
        f1 += term * (T::one() / T::of(f64::from(k + 1)));
        f2 += term * (T::one() / T::of(f64::from((k + 1) * (k + 2))));
    }
    for _ in 0..squarings {
        let e_plus_i = id + id + y * f1;
        f2 = (e_plus_i * f2 + f1) * quarter;
        f1 = f1 * e_plus_i * half;
        y *= T::of(2.0);
    }
    (f1 * theta, f2 * theta)
}

// ---------------------------------------------------------------------------
// First-order low-pass
// ---------------------------------------------------------------------------

/// Configuration of [`LowPass1`]: `y = w / (s + w) u`, `w = 2 pi cutoff_hz`.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowPass1Config<T> {
    /// Cut-off (-3 dB) frequency \[Hz\], > 0 and finite.
    pub cutoff_hz: T,
}

impl<T: Real> LowPass1Config<T> {
    /// Checks every field (`cutoff_hz` > 0, finite).
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("cutoff_hz", self.cutoff_hz)?;
        positive("cutoff_hz", rad_s(self.cutoff_hz))?;
        Ok(())
    }
}

/// First-order low-pass `y = w / (s + w) u`, exact ZOH discretisation
/// `y <- y + (1 - e^{-w dt}) (u - y)` (the coefficient via `exp_m1`, cached
/// per `dt`). Unit DC gain; the output stays inside the convex hull of the
/// initial state and the inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowPass1<T> {
    config: LowPass1Config<T>,
    w: T,
    coef: T,
    coef_dt: T,
    y: T,
}

impl<T: Real> LowPass1<T> {
    /// Builds the filter at rest at 0.
    pub fn new(config: LowPass1Config<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            w: rad_s(config.cutoff_hz),
            coef: T::zero(),
            coef_dt: T::zero(),
            y: T::zero(),
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &LowPass1Config<T> {
        &self.config
    }

    /// Retunes (bumpless: the state is kept); an invalid config is refused and
    /// the filter left unchanged.
    pub fn set_config(&mut self, config: LowPass1Config<T>) -> Result<(), ConfigError> {
        config.validate()?;
        self.config = config;
        self.w = rad_s(config.cutoff_hz);
        self.coef_dt = T::zero();
        Ok(())
    }

    /// Sets the state to `y` (steady state for a constant input `y`). A
    /// non-finite `y` is ignored.
    pub fn reset(&mut self, y: T) {
        if y.is_finite() {
            self.y = y;
        }
    }

    /// The current output.
    pub fn output(&self) -> T {
        self.y
    }

    /// Advances by `dt` \[s\] with `u` held over the step and returns the new
    /// output. Non-finite or non-positive `dt`, or non-finite `u`: state held,
    /// previous output returned. A finite `u` so large that the state would
    /// overflow (`|u - y|` beyond the largest float) is refused the same way.
    pub fn update(&mut self, dt: T, u: T) -> T {
        if !valid_dt(dt) || !u.is_finite() {
            return self.y;
        }
        if dt != self.coef_dt {
            // exp_m1 keeps the coefficient accurate for w dt << 1 and gives
            // exactly 1 for w dt large (and for w dt = inf).
            self.coef = -(-(self.w * dt)).exp_m1();
            self.coef_dt = dt;
        }
        let y = self.y + self.coef * (u - self.y);
        if y.is_finite() {
            self.y = y;
        }
        self.y
    }
}

// ---------------------------------------------------------------------------
// Second-order low-pass
// ---------------------------------------------------------------------------

/// Largest accepted damping ratio of [`LowPass2Config`]: beyond it, use two
/// first-order filters.
pub const MAX_DAMPING: f64 = 100.0;

/// Configuration of [`LowPass2`]: `y = w^2 / (s^2 + 2 zeta w s + w^2) u`,
/// `w = 2 pi natural_freq_hz`.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowPass2Config<T> {
    /// Natural frequency \[Hz\], > 0 and finite.
    pub natural_freq_hz: T,
    /// Damping ratio zeta [-], in `(0, MAX_DAMPING]` (1 = critically damped,
    /// 0.7071 = Butterworth).
    pub damping: T,
}

impl<T: Real> LowPass2Config<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("natural_freq_hz", self.natural_freq_hz)?;
        positive("natural_freq_hz", rad_s(self.natural_freq_hz))?;
        positive("damping", self.damping)?;
        if self.damping > T::of(MAX_DAMPING) {
            return Err(ConfigError::new("damping", ErrorKind::OutOfRange));
        }
        Ok(())
    }
}

/// Second-order low-pass `y'' + 2 zeta w y' + w^2 y = w^2 u`, exact ZOH
/// discretisation (state `z = [y, y' / w]`, `z' = w (A0 z + B0 u)`). Unit DC
/// gain. [`rate`](Self::rate) gives the filtered derivative `y'`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowPass2<T> {
    config: LowPass2Config<T>,
    w: T,
    a0: SMatrix<T, 2, 2>,
    a0_inv: SMatrix<T, 2, 2>,
    /// `theta = w dt` beyond which the asymptotic hold gains are used.
    theta_cap: T,
    m: SMatrix<T, 2, 2>,
    m_dt: T,
    z: SVector<T, 2>,
}

impl<T: Real> LowPass2<T> {
    /// Builds the filter at rest at 0.
    pub fn new(config: LowPass2Config<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        let mut f = Self {
            config,
            w: T::one(),
            a0: SMatrix::zeros(),
            a0_inv: SMatrix::zeros(),
            theta_cap: T::one(),
            m: SMatrix::zeros(),
            m_dt: T::zero(),
            z: SVector::zeros(),
        };
        f.apply(config);
        Ok(f)
    }

    fn apply(&mut self, config: LowPass2Config<T>) {
        let zeta = config.damping;
        let two_zeta = zeta + zeta;
        self.config = config;
        self.w = rad_s(config.natural_freq_hz);
        // A0 = [[0, 1], [-1, -2 zeta]], det 1, inverse [[-2 zeta, -1], [1, 0]].
        self.a0 = SMatrix::<T, 2, 2>::new(T::zero(), T::one(), -T::one(), -two_zeta);
        self.a0_inv = SMatrix::<T, 2, 2>::new(-two_zeta, -T::one(), T::one(), T::zero());
        // Slowest decay rate over w: zeta (underdamped) or
        // 1 / (zeta + sqrt(zeta^2 - 1)).
        let decay = if zeta < T::one() {
            zeta
        } else {
            T::one() / (zeta + (zeta * zeta - T::one()).max(T::zero()).sqrt())
        };
        self.theta_cap = T::of(MAX_TIME_CONSTANTS) / decay;
        self.m_dt = T::zero();
    }

    /// The configuration in use.
    pub fn config(&self) -> &LowPass2Config<T> {
        &self.config
    }

    /// Retunes (bumpless: output and its derivative are kept); an invalid
    /// config is refused and the filter left unchanged.
    pub fn set_config(&mut self, config: LowPass2Config<T>) -> Result<(), ConfigError> {
        config.validate()?;
        let (y, dy) = (self.output(), self.rate());
        self.apply(config);
        self.z = SVector::<T, 2>::new(y, dy / self.w);
        Ok(())
    }

    /// Sets the state to the steady state for a constant input `y` (output
    /// `y`, derivative 0). A non-finite `y` is ignored.
    pub fn reset(&mut self, y: T) {
        if y.is_finite() {
            self.z = SVector::<T, 2>::new(y, T::zero());
        }
    }

    /// The current output y.
    pub fn output(&self) -> T {
        self.z.at(0)
    }

    /// The current output derivative y' [unit/s].
    pub fn rate(&self) -> T {
        self.z.at(1) * self.w
    }

    /// Advances by `dt` \[s\] with `u` held and returns the new output.
    /// Non-finite or non-positive `dt`, or non-finite `u`: state held,
    /// previous output returned. A finite `u` so large that the state or the
    /// rate would overflow is refused the same way (the state stays finite).
    pub fn update(&mut self, dt: T, u: T) -> T {
        if !valid_dt(dt) || !u.is_finite() {
            return self.output();
        }
        if dt != self.m_dt {
            self.m = hold_gains(&self.a0, &self.a0_inv, self.w * dt, self.theta_cap).0;
            self.m_dt = dt;
        }
        let b0 = SVector::<T, 2>::new(T::zero(), u);
        let z = self.z + self.m * (self.a0 * self.z + b0);
        if z.iter().all(|x| x.is_finite()) && (z.at(1) * self.w).is_finite() {
            self.z = z;
        }
        self.output()
    }
}

// ---------------------------------------------------------------------------
// Third-order state-variable (differentiating) filter
// ---------------------------------------------------------------------------

/// Configuration of [`StateVariableFilter`]: a triple real pole at
/// `s = -w`, `w = 2 pi pole_hz`.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateVariableFilterConfig<T> {
    /// Frequency of the triple pole \[Hz\], > 0 and finite. The -3 dB
    /// bandwidth of the value output is `0.51 pole_hz`
    /// (`sqrt(2^(1/3) - 1)`).
    pub pole_hz: T,
}

impl<T: Real> StateVariableFilterConfig<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("pole_hz", self.pole_hz)?;
        positive("pole_hz", rad_s(self.pole_hz))?;
        Ok(())
    }
}

/// Filtered value and its first two derivatives.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Derivatives<T> {
    /// Filtered value `x_f` [unit].
    pub pos: T,
    /// First derivative `x_f'` [unit/s].
    pub vel: T,
    /// Second derivative `x_f''` [unit/s^2].
    pub acc: T,
}

/// The "differential filter" of seed 000 step 2: a critically damped
/// third-order state-variable filter `x_f = w^3 / (s + w)^3 x` whose states
/// are `x_f`, `x_f'` and `x_f''`, i.e. filtered position, velocity and
/// acceleration of a sampled position (or velocity, acceleration and jerk of
/// a sampled velocity, as seed 000 uses it) without numerical
/// differentiation.
///
/// Exact FOH discretisation (input linear between samples, scaled state
/// `z = [x_f, x_f'/w, x_f''/w^2]`). FOH rather than ZOH because a held
/// (staircase) input makes the filtered acceleration ripple at the sample
/// rate, and sampling that ripple at a fixed phase biases `x_f''` by about
/// `slope w^3 dt^2 / 12`, more than the signal itself for a slow input and a
/// fast filter; with FOH a ramp is reproduced exactly, so after the transient
/// `x_f' = slope` and `x_f'' = 0` exactly and the value lags by `3 / w`.
/// FOH also has no half-sample hold delay.
///
/// Starting at rest at 0, the first step interpolates from 0 to the first
/// sample: call [`reset`](Self::reset) with the first sample to start
/// without a transient.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateVariableFilter<T> {
    config: StateVariableFilterConfig<T>,
    w: T,
    m1: SMatrix<T, 3, 3>,
    /// `M2 B0`, the only part of M2 the update needs.
    m2_b0: SVector<T, 3>,
    m_dt: T,
    z: SVector<T, 3>,
    x_prev: T,
}

/// The part of a [`StateVariableFilter`] a sample changes
/// ([`StateVariableFilter::snapshot`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SvfSnapshot<T> {
    z: SVector<T, 3>,
    x_prev: T,
}

impl<T: Real> StateVariableFilter<T> {
    /// `A0` of `(s + 1)^3` in companion form.
    fn a0() -> SMatrix<T, 3, 3> {
        let (o, l) = (T::zero(), T::one());
        let three = T::of(3.0);
        SMatrix::<T, 3, 3>::new(o, l, o, o, o, l, -l, -three, -three)
    }

    /// `A0^-1` (det `A0` = -1).
    fn a0_inv() -> SMatrix<T, 3, 3> {
        let (o, l) = (T::zero(), T::one());
        let three = T::of(3.0);
        SMatrix::<T, 3, 3>::new(-three, -three, -l, l, o, o, o, l, o)
    }

    /// Builds the filter at rest at 0.
    pub fn new(config: StateVariableFilterConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            w: rad_s(config.pole_hz),
            m1: SMatrix::zeros(),
            m2_b0: SVector::zeros(),
            m_dt: T::zero(),
            z: SVector::zeros(),
            x_prev: T::zero(),
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &StateVariableFilterConfig<T> {
        &self.config
    }

    /// Retunes (bumpless: value, velocity and acceleration are kept); an
    /// invalid config is refused and the filter left unchanged.
    pub fn set_config(&mut self, config: StateVariableFilterConfig<T>) -> Result<(), ConfigError> {
        config.validate()?;
        let d = self.output();
        self.config = config;
        self.w = rad_s(config.pole_hz);
        self.m_dt = T::zero();
        self.z = SVector::<T, 3>::new(d.pos, d.vel / self.w, d.acc / (self.w * self.w));
        Ok(())
    }

    /// Sets the state to the steady state for a constant input `x` (value
    /// `x`, zero derivatives, previous sample `x`). A non-finite `x` is
    /// ignored.
    pub fn reset(&mut self, x: T) {
        if x.is_finite() {
            self.z = SVector::<T, 3>::new(x, T::zero(), T::zero());
            self.x_prev = x;
        }
    }

    /// What a sample or a reset changes: the state and the previous sample
    /// (the transition matrices cached for the last period are a function
    /// of that period alone and need no saving), to be put back with
    /// [`restore`](Self::restore).
    pub(crate) fn snapshot(&self) -> SvfSnapshot<T> {
        SvfSnapshot {
            z: self.z,
            x_prev: self.x_prev,
        }
    }

    /// Puts back a [`snapshot`](Self::snapshot): the samples since then are
    /// undone.
    pub(crate) fn restore(&mut self, s: SvfSnapshot<T>) {
        self.z = s.z;
        self.x_prev = s.x_prev;
    }

    /// The current filtered value and derivatives.
    pub fn output(&self) -> Derivatives<T> {
        Derivatives {
            pos: self.z.at(0),
            vel: self.z.at(1) * self.w,
            acc: self.z.at(2) * self.w * self.w,
        }
    }

    /// Advances by `dt` \[s\] to the new sample `x` (linear from the previous
    /// sample) and returns the new estimates. Non-finite or non-positive
    /// `dt`, or non-finite `x`: state held, previous estimates returned. A
    /// finite `x` so large that the state or a derivative would overflow is
    /// refused the same way (previous sample kept too).
    pub fn update(&mut self, dt: T, x: T) -> Derivatives<T> {
        if !valid_dt(dt) || !x.is_finite() {
            return self.output();
        }
        if dt != self.m_dt {
            let (m1, m2) = hold_gains(
                &Self::a0(),
                &Self::a0_inv(),
                self.w * dt,
                T::of(MAX_TIME_CONSTANTS),
            );
            self.m1 = m1;
            self.m2_b0 = m2.column(2).into_owned();
            self.m_dt = dt;
        }
        let three = T::of(3.0);
        // A0 z + B0 x_prev
        let f = SVector::<T, 3>::new(
            self.z.at(1),
            self.z.at(2),
            self.x_prev - self.z.at(0) - three * (self.z.at(1) + self.z.at(2)),
        );
        let z = self.z + self.m1 * f + self.m2_b0 * (x - self.x_prev);
        let w = self.w;
        if z.iter().all(|v| v.is_finite())
            && (z.at(1) * w).is_finite()
            && (z.at(2) * w * w).is_finite()
        {
            self.z = z;
            self.x_prev = x;
        }
        self.output()
    }
}

// ---------------------------------------------------------------------------
// Regressor filter (seed 000 step 3)
// ---------------------------------------------------------------------------

/// Configuration of [`RegressorFilter`]: `G(s) = lambda_f / (s + lambda_f)`,
/// `lambda_f = 2 pi cutoff_hz`.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegressorFilterConfig<T> {
    /// Cut-off frequency `lambda_f / (2 pi)` \[Hz\], > 0 and finite.
    pub cutoff_hz: T,
}

impl<T: Real> RegressorFilterConfig<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("cutoff_hz", self.cutoff_hz)?;
        positive("cutoff_hz", rad_s(self.cutoff_hz))?;
        Ok(())
    }
}

/// One output of [`RegressorFilter`]: per channel the filtered signal
/// `G x` and its derivative `s G x`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Filtered<T, const N: usize> {
    /// `x_f = lambda_f / (s + lambda_f) x` per channel [unit].
    pub value: [T; N],
    /// `x_f' = lambda_f s / (s + lambda_f) x = lambda_f (x - x_f)` [unit/s].
    pub derivative: [T; N],
}

/// The stable regressor filter of seed 000 step 3 (eq. 34), on `N` channels
/// sharing one filter `G(s) = lambda_f / (s + lambda_f)` (relative degree 1,
/// unit DC gain).
///
/// The linear regression `p' = phi^T beta` cannot be used as is, because
/// differentiating a measured pressure amplifies its noise. Filtering both
/// sides with the same `G` gives `y = G p' = phi_f^T beta` (eq. 34), where
/// `G p' = s G p = lambda_f (p - G p)` needs no differentiation (the
/// `derivative` output, for zero initial conditions) and `phi_f = G phi`
/// (the `value` output). Put `p` and the regressor components in the same
/// filter (or in filters with the same config, updated with the same `dt`)
/// so that both sides see the same discretised `G`. Filtering with
/// `1 / (s + lambda_f)` instead, as the regressor filter is often written,
/// scales both sides by the same constant `1 / lambda_f` and leaves `beta`
/// unchanged; the unit DC gain used here keeps `phi_f` in the units of
/// `phi`.
///
/// Exact FOH discretisation (the input is interpolated linearly between
/// samples): with `a = e^{-lambda_f dt}` and `c = 1 - (1 - a)/(lambda_f dt)`,
/// `x_f <- x_f + (1 - a)(x_prev - x_f) + c (x - x_prev)`, a convex
/// combination of `x_f`, `x_prev`, `x` (so stable and bounded for any
/// `dt > 0`), and `derivative = lambda_f (x - x_f)` is the exact derivative
/// of the continuous filtered signal at the sample instant. Coefficients are
/// cached per `dt`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegressorFilter<T, const N: usize> {
    config: RegressorFilterConfig<T>,
    lambda: T,
    c_a: T,
    c_b: T,
    coef_dt: T,
    xf: [T; N],
    x_prev: [T; N],
}

impl<T: Real, const N: usize> RegressorFilter<T, N> {
    /// Builds the filter at rest at 0 (zero initial conditions, as the
    /// identity `G p' = s G p` requires).
    pub fn new(config: RegressorFilterConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            lambda: rad_s(config.cutoff_hz),
            c_a: T::zero(),
            c_b: T::zero(),
            coef_dt: T::zero(),
            xf: [T::zero(); N],
            x_prev: [T::zero(); N],
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &RegressorFilterConfig<T> {
        &self.config
    }

    /// `lambda_f` [rad/s].
    pub fn lambda(&self) -> T {
        self.lambda
    }

    /// Retunes (the filtered values are kept); an invalid config is refused
    /// and the filter left unchanged.
    pub fn set_config(&mut self, config: RegressorFilterConfig<T>) -> Result<(), ConfigError> {
        config.validate()?;
        self.config = config;
        self.lambda = rad_s(config.cutoff_hz);
        self.coef_dt = T::zero();
        Ok(())
    }

    /// Sets every channel to the steady state for the constant input `x`
    /// (value `x`, derivative 0). Ignored if any element is non-finite.
    pub fn reset(&mut self, x: &[T; N]) {
        if x.iter().all(|v| v.is_finite()) {
            self.xf = *x;
            self.x_prev = *x;
        }
    }

    /// The current filtered values and derivatives.
    pub fn output(&self) -> Filtered<T, N> {
        let mut derivative = [T::zero(); N];
        for ((d, &x), &xf) in derivative.iter_mut().zip(&self.x_prev).zip(&self.xf) {
            *d = self.lambda * (x - xf);
        }
        Filtered {
            value: self.xf,
            derivative,
        }
    }

    /// Advances by `dt` \[s\] to the new sample `x` (linear interpolation from
    /// the previous sample) and returns the filtered values and derivatives.
    /// Non-finite or non-positive `dt`, or any non-finite element of `x`:
    /// every channel is held (the regression needs aligned channels) and the
    /// previous output is returned. So is a finite `x` so large that a value
    /// or a derivative would overflow.
    pub fn update(&mut self, dt: T, x: &[T; N]) -> Filtered<T, N> {
        if !valid_dt(dt) || !x.iter().all(|v| v.is_finite()) {
            return self.output();
        }
        if dt != self.coef_dt {
            let lh = self.lambda * dt;
            // 1 - a, accurate for small lambda dt.
            self.c_a = -(-lh).exp_m1();
            // c = 1 - (1 - a)/(lambda dt) = sum_{k>=1} (-1)^(k+1) x^k/(k+1)!,
            // by series for small x where the direct form cancels.
            self.c_b = if lh < T::of(0.1) {
                let mut term = T::one();
                let mut sum = T::zero();
                for k in 1..=9u32 {
                    term = -term * lh / T::of(f64::from(k + 1));
                    sum -= term;
                }
                sum
            } else {
                T::one() - self.c_a / lh
            };
            self.coef_dt = dt;
        }
        let mut xf_new = self.xf;
        let mut ok = true;
        for ((xf, &xp), &xi) in xf_new.iter_mut().zip(&self.x_prev).zip(x) {
            *xf += self.c_a * (xp - *xf) + self.c_b * (xi - xp);
            ok &= xf.is_finite() && (self.lambda * (xi - *xf)).is_finite();
        }
        if ok {
            self.xf = xf_new;
            self.x_prev = *x;
        }
        self.output()
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use proptest::prelude::*;
    use std::vec::Vec;

    const TAU: f64 = core::f64::consts::TAU;

    fn lp1(f: f64) -> LowPass1<f64> {
        LowPass1::new(LowPass1Config { cutoff_hz: f }).unwrap()
    }
    fn lp2(f: f64, zeta: f64) -> LowPass2<f64> {
        LowPass2::new(LowPass2Config {
            natural_freq_hz: f,
            damping: zeta,
        })
        .unwrap()
    }
    fn svf(f: f64) -> StateVariableFilter<f64> {
        StateVariableFilter::new(StateVariableFilterConfig { pole_hz: f }).unwrap()
    }
    fn rf<const N: usize>(f: f64) -> RegressorFilter<f64, N> {
        RegressorFilter::new(RegressorFilterConfig { cutoff_hz: f }).unwrap()
    }

    /// Unit step response of w^2/(s^2 + 2 zeta w s + w^2) and its derivative.
    fn lp2_step(w: f64, zeta: f64, t: f64) -> (f64, f64) {
        if zeta < 1.0 {
            let wd = w * (1.0 - zeta * zeta).sqrt();
            let e = (-zeta * w * t).exp();
            let y = 1.0 - e * ((wd * t).cos() + zeta * w / wd * (wd * t).sin());
            let dy = e * w * w / wd * (wd * t).sin();
            (y, dy)
        } else if zeta == 1.0 {
            let e = (-w * t).exp();
            (1.0 - e * (1.0 + w * t), w * w * t * e)
        } else {
            let r = (zeta * zeta - 1.0).sqrt();
            let (s1, s2) = (-w * (zeta - r), -w * (zeta + r));
            let y = 1.0 + (s2 * (s1 * t).exp() - s1 * (s2 * t).exp()) / (s1 - s2);
            let dy = s1 * s2 * ((s1 * t).exp() - (s2 * t).exp()) / (s1 - s2);
            (y, dy)
        }
    }

    /// l1 norm of the impulse response of the second-order low-pass:
    /// (1 + q) / (1 - q), q = exp(-pi zeta / sqrt(1 - zeta^2)) (alternating
    /// half-cycle lobes decaying by q); 1 when not underdamped.
    fn lp2_l1(zeta: f64) -> f64 {
        if zeta >= 1.0 {
            1.0
        } else {
            let q = (-core::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
            (1.0 + q) / (1.0 - q)
        }
    }

    /// Unit step response of w^3/(s+w)^3 and its first two derivatives.
    fn svf_step(w: f64, t: f64) -> (f64, f64, f64) {
        let a = w * t;
        let e = (-a).exp();
        (
            1.0 - e * (1.0 + a + a * a / 2.0),
            w * a * a / 2.0 * e,
            w * w * e * (a - a * a / 2.0),
        )
    }

    /// Unit ramp response of w^3/(s+w)^3 from rest (value; derivative = step
    /// response; second derivative = impulse response).
    fn svf_ramp(w: f64, t: f64) -> (f64, f64, f64) {
        let a = w * t;
        let e = (-a).exp();
        let (s, ds, _) = svf_step(w, t);
        (t - (3.0 - e * (3.0 + 2.0 * a + a * a / 2.0)) / w, s, ds)
    }

    #[test]
    fn config_errors_name_the_field() {
        let e = LowPass1::<f64>::new(LowPass1Config { cutoff_hz: 0.0 }).unwrap_err();
        assert_eq!(e, ConfigError::new("cutoff_hz", ErrorKind::NotPositive));
        let e = LowPass1::<f64>::new(LowPass1Config {
            cutoff_hz: f64::NAN,
        })
        .unwrap_err();
        assert_eq!(e, ConfigError::new("cutoff_hz", ErrorKind::NotFinite));
        // 2 pi f overflows to inf in f32.
        let e = LowPass1::<f32>::new(LowPass1Config { cutoff_hz: 3.0e38 }).unwrap_err();
        assert_eq!(e, ConfigError::new("cutoff_hz", ErrorKind::NotFinite));
        let e = LowPass2::<f64>::new(LowPass2Config {
            natural_freq_hz: -1.0,
            damping: 0.7,
        })
        .unwrap_err();
        assert_eq!(
            e,
            ConfigError::new("natural_freq_hz", ErrorKind::NotPositive)
        );
        for (zeta, kind) in [
            (0.0, ErrorKind::NotPositive),
            (f64::INFINITY, ErrorKind::NotFinite),
            (101.0, ErrorKind::OutOfRange),
        ] {
            let e = LowPass2::<f64>::new(LowPass2Config {
                natural_freq_hz: 1.0,
                damping: zeta,
            })
            .unwrap_err();
            assert_eq!(e, ConfigError::new("damping", kind));
        }
        let e = StateVariableFilter::<f64>::new(StateVariableFilterConfig { pole_hz: -0.0 })
            .unwrap_err();
        assert_eq!(e, ConfigError::new("pole_hz", ErrorKind::NotPositive));
        let e = RegressorFilter::<f64, 2>::new(RegressorFilterConfig {
            cutoff_hz: f64::NEG_INFINITY,
        })
        .unwrap_err();
        assert_eq!(e, ConfigError::new("cutoff_hz", ErrorKind::NotFinite));
        // A refused retune leaves the filter as it was.
        let mut f = lp1(5.0);
        f.update(1e-3, 1.0);
        let before = f;
        assert!(f.set_config(LowPass1Config { cutoff_hz: 0.0 }).is_err());
        assert_eq!(f, before);
    }

    #[test]
    fn lowpass1_is_the_exact_step_response_and_dc_gain_one() {
        let f_c = 10.0;
        let w = TAU * f_c;
        let mut f = lp1(f_c);
        let mut t = 0.0;
        // Changing periods: each change recomputes the cached coefficient.
        for k in 0..3000 {
            let dt = [1e-3, 2.5e-4, 3e-3][k % 3];
            t += dt;
            let y = f.update(dt, 2.5);
            let exact = 2.5 * (1.0 - (-w * t).exp());
            assert!((y - exact).abs() < 1e-12, "k {k}: {y} vs {exact}");
        }
        // DC gain 1 (to the last bits), and an equilibrium is kept exactly.
        assert!((f.output() - 2.5).abs() < 4.0 * f64::EPSILON * 2.5);
        f.reset(-4.0);
        for _ in 0..10 {
            assert_eq!(f.update(1e-3, -4.0), -4.0);
        }
    }

    #[test]
    fn coefficients_are_cached_per_dt() {
        let mut f = lp1(3.0);
        f.update(1e-3, 1.0);
        assert_eq!(f.coef_dt, 1e-3);
        let c = f.coef;
        assert_eq!(c, -(-TAU * 3.0 * 1e-3f64).exp_m1());
        f.update(1e-3, 1.0);
        assert_eq!((f.coef, f.coef_dt), (c, 1e-3));
        f.update(2e-3, 1.0);
        assert_eq!(f.coef_dt, 2e-3);
        assert_eq!(f.coef, -(-TAU * 3.0 * 2e-3f64).exp_m1());
        // Retuning invalidates the cache.
        f.set_config(LowPass1Config { cutoff_hz: 6.0 }).unwrap();
        assert_eq!(f.coef_dt, 0.0);
        f.update(2e-3, 1.0);
        assert_eq!(f.coef, -(-TAU * 6.0 * 2e-3f64).exp_m1());
        // Matrix filters: same dt keeps the gains, a new dt replaces them.
        let mut s = svf(4.0);
        s.update(1e-3, 1.0);
        let (m1, m_dt) = (s.m1, s.m_dt);
        s.update(1e-3, 2.0);
        assert_eq!((s.m1, s.m_dt), (m1, m_dt));
        s.update(2e-3, 2.0);
        assert_eq!(s.m_dt, 2e-3);
        assert_ne!(s.m1, m1);
    }

    #[test]
    fn lowpass2_matches_the_continuous_step_response_for_every_damping() {
        for zeta in [0.05, 0.3, core::f64::consts::FRAC_1_SQRT_2, 1.0, 1.5, 20.0] {
            let f_n = 4.0;
            let w = TAU * f_n;
            let mut f = lp2(f_n, zeta);
            let mut t = 0.0;
            let mut max_err: f64 = 0.0;
            for k in 0..4000 {
                let dt = if k % 2 == 0 { 1e-3 } else { 4e-4 };
                t += dt;
                f.update(dt, 1.0);
                let (y, dy) = lp2_step(w, zeta, t);
                max_err = max_err.max((f.output() - y).abs());
                max_err = max_err.max((f.rate() - dy).abs() / w);
            }
            assert!(max_err < 1e-11, "zeta {zeta}: {max_err}");
        }
    }

    #[test]
    fn lowpass2_dc_gain_is_one() {
        let mut f = lp2(2.0, 0.7);
        for _ in 0..20_000 {
            f.update(1e-3, -3.25);
        }
        assert!((f.output() + 3.25).abs() < 1e-12);
        assert!(f.rate().abs() < 1e-10);
        // Equilibrium is kept bit for bit.
        f.reset(7.5);
        for _ in 0..100 {
            assert_eq!(f.update(1e-3, 7.5), 7.5);
        }
        assert_eq!(f.rate(), 0.0);
    }

    #[test]
    fn svf_is_the_exact_foh_ramp_response() {
        // Linear interpolation reproduces a ramp exactly, so the samples are
        // the continuous ramp response, whatever the (changing) step.
        let (f_p, r) = (5.0, 0.4);
        let w = TAU * f_p;
        let mut f = svf(f_p);
        let mut t = 0.0;
        for k in 0..3000 {
            let dt = [1e-3, 5e-4, 2e-3, 0.05][k % 4];
            t += dt;
            let d = f.update(dt, r * t);
            let (y, dy, ddy) = svf_ramp(w, t);
            assert!((d.pos - r * y).abs() < 1e-12 * (1.0 + t), "{t}");
            assert!((d.vel - r * dy).abs() < 1e-12 * w, "{t}");
            assert!((d.acc - r * ddy).abs() < 1e-12 * w * w, "{t}");
        }
        // After the transient: exact slope, zero acceleration, lag 3/w.
        let d = f.output();
        assert!((d.vel - r).abs() < 1e-12, "{}", d.vel);
        assert!(d.acc.abs() < 1e-9, "{}", d.acc);
        assert!((d.pos - r * (t - 3.0 / w)).abs() < 1e-11);
    }

    #[test]
    fn svf_dc_gain_is_one() {
        let mut f = svf(5.0);
        for _ in 0..20_000 {
            f.update(1e-3, 0.125);
        }
        let d = f.output();
        assert!((d.pos - 0.125).abs() < 1e-14);
        assert!(d.vel.abs() < 1e-12 && d.acc.abs() < 1e-10);
        f.reset(-0.75);
        let rest = Derivatives {
            pos: -0.75,
            vel: 0.0,
            acc: 0.0,
        };
        for _ in 0..100 {
            assert_eq!(f.update(1e-3, -0.75), rest);
        }
    }

    #[test]
    fn svf_recovers_the_derivatives_of_a_slow_sinusoid() {
        // Signal at 0.1 Hz, filter pole at 50 Hz: omega/w = 0.002, phase lag
        // 3 atan(0.002) = 0.006 rad, so velocity and acceleration are within
        // 1 % of their amplitude after the transient.
        let (amp, f_s, dt) = (0.05, 0.1, 1e-3);
        let om = TAU * f_s;
        let mut f = svf(50.0);
        let (mut ev, mut ea): (f64, f64) = (0.0, 0.0);
        for k in 1..=40_000 {
            let t = k as f64 * dt;
            let d = f.update(dt, amp * (om * t).sin());
            if t > 1.0 {
                ev = ev.max((d.vel - amp * om * (om * t).cos()).abs());
                ea = ea.max((d.acc + amp * om * om * (om * t).sin()).abs());
            }
        }
        let (ev, ea) = (ev / (amp * om), ea / (amp * om * om));
        std::println!("svf sine: relative vel err {ev:.3e}, acc err {ea:.3e}");
        assert!(ev < 0.01, "vel err {ev}");
        assert!(ea < 0.01, "acc err {ea}");
    }

    #[test]
    fn regressor_filter_derivative_is_the_derivative_of_its_value() {
        // x_f' output against central differences of the x_f sequence. FOH
        // makes x_f continuously differentiable, so the central-difference
        // error is O(dt^2): measured 2.5e-4 of the derivative amplitude at
        // dt = 1 ms and 6.4e-5 at 0.5 ms (factor 3.9).
        let sig = |t: f64| 0.8 * (TAU * 1.3 * t).sin() + 0.3 * (TAU * 4.1 * t + 0.4).cos() + 0.2;
        let mut errs = [0.0; 2];
        for (slot, dt) in [1e-3, 5e-4].into_iter().enumerate() {
            let mut f = rf::<1>(8.0);
            let n = (2.0 / dt) as usize;
            let out: Vec<Filtered<f64, 1>> = (0..=n)
                .map(|k| f.update(dt, &[sig(k as f64 * dt)]))
                .collect();
            let scale = out
                .iter()
                .map(|o| o.derivative[0].abs())
                .fold(0.0, f64::max);
            let mut err: f64 = 0.0;
            for k in 1..n {
                let fd = (out[k + 1].value[0] - out[k - 1].value[0]) / (2.0 * dt);
                err = err.max((fd - out[k].derivative[0]).abs());
            }
            errs[slot] = err / scale;
        }
        std::println!("regressor filter: derivative vs central difference {errs:?}");
        assert!(errs[0] < 1e-3, "{errs:?}");
        assert!(errs[1] < errs[0] / 3.0, "{errs:?}");
    }

    #[test]
    fn regressor_filter_satisfies_the_filtered_regression() {
        // p' = phi * beta with p = sin(w t), phi = w cos(w t), beta = 1.5: the
        // filtered derivative of p equals beta times the filtered phi (both
        // sides through the same G), without differentiating p.
        let beta = 1.5;
        let om = TAU * 2.0;
        let dt = 1e-3;
        let mut f = rf::<2>(5.0);
        let mut err: f64 = 0.0;
        for k in 0..4000 {
            let t = k as f64 * dt;
            let o = f.update(dt, &[(om * t).sin(), beta * om * (om * t).cos()]);
            // After the start-up transient (e^{-lambda t} < 1e-13 at 1 s):
            // the filter starts at rest at 0 and phi(0) = beta om != 0.
            if t > 1.0 {
                err = err.max((beta * o.derivative[0] - o.value[1]).abs());
            }
        }
        // Amplitude of G phi: beta om / sqrt(1 + (om/lambda)^2) = 17; the
        // difference is the interpolation error, O(dt^2) (measured 6.2e-4,
        // i.e. 4e-5 of the amplitude).
        std::println!("regressor filter: regression residual {err:.3e}");
        assert!(err < 2e-3, "{err}");
        // Equilibrium reproduced exactly, derivative 0.
        f.reset(&[2.0, -1.0]);
        let o = f.update(dt, &[2.0, -1.0]);
        assert_eq!(o.value, [2.0, -1.0]);
        assert_eq!(o.derivative, [0.0, 0.0]);
    }

    #[test]
    fn regressor_filter_is_the_exact_foh_response() {
        // A ramp x = r t is reproduced exactly by linear interpolation, so the
        // samples equal the continuous response r (t - (1 - e^{-l t})/l).
        let r = 2.0;
        let l = TAU * 3.0;
        let mut f = rf::<1>(3.0);
        let mut t = 0.0;
        for k in 0..3000 {
            let dt = [1e-3, 7e-3, 2e-5, 0.5][k % 4];
            t += dt;
            let o = f.update(dt, &[r * t]);
            let exact = r * (t - (1.0 - (-l * t).exp()) / l);
            let dexact = r * (1.0 - (-l * t).exp());
            assert!((o.value[0] - exact).abs() < 1e-12 * (1.0 + t), "{t}");
            assert!((o.derivative[0] - dexact).abs() < 1e-10, "{t}");
        }
    }

    #[test]
    fn every_filter_holds_on_bad_dt_or_input() {
        let bad_dt = [0.0, -1e-3, f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        let bad_u = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        let mut a = lp1(5.0);
        let mut b = lp2(5.0, 0.5);
        let mut c = svf(5.0);
        let mut d = rf::<2>(5.0);
        for k in 0..50 {
            let u = (k as f64 * 0.3).sin();
            a.update(1e-3, u);
            b.update(1e-3, u);
            c.update(1e-3, u);
            d.update(1e-3, &[u, -u]);
        }
        let (a0, b0, c0, d0) = (a, b, c, d);
        for dt in bad_dt {
            assert_eq!(a.update(dt, 1.0), a0.output());
            assert_eq!(b.update(dt, 1.0), b0.output());
            assert_eq!(c.update(dt, 1.0), c0.output());
            assert_eq!(d.update(dt, &[1.0, 1.0]), d0.output());
        }
        for u in bad_u {
            assert_eq!(a.update(1e-3, u), a0.output());
            assert_eq!(b.update(1e-3, u), b0.output());
            assert_eq!(c.update(1e-3, u), c0.output());
            // One bad channel holds all channels.
            assert_eq!(d.update(1e-3, &[0.5, u]), d0.output());
        }
        assert_eq!((a, b, c, d), (a0, b0, c0, d0));
        // reset with a non-finite value is ignored.
        a.reset(f64::NAN);
        b.reset(f64::INFINITY);
        c.reset(f64::NAN);
        d.reset(&[0.0, f64::NAN]);
        assert_eq!((a, b, c, d), (a0, b0, c0, d0));
    }

    #[test]
    fn stable_for_dt_far_beyond_the_time_constant() {
        // dt = 10 tau (tau = 1/w) and far more, with a bounded input |u| <= 1.
        // ZOH/FOH samples are the continuous response to a held/interpolated
        // input bounded by 1, so |y| <= l1 norm of the impulse response: 1 for
        // the first-order filters and the SVF, lp2_l1(0.2) = 3.2 for LowPass2.
        let f_c = 50.0;
        let tau = 1.0 / (TAU * f_c);
        let zeta = 0.2;
        for dt in [10.0 * tau, 1e3 * tau, 1e6, 1e300] {
            let mut a = lp1(f_c);
            let mut b = lp2(f_c, zeta);
            let mut c = svf(f_c);
            let mut d = rf::<1>(f_c);
            for k in 0..10_000 {
                let u = ((k * 7919 % 1000) as f64 / 500.0) - 1.0;
                let ya = a.update(dt, u);
                let yb = b.update(dt, u);
                let yc = c.update(dt, u);
                let yd = d.update(dt, &[u]).value[0];
                assert!(ya.abs() <= 1.0 && yd.abs() <= 1.0);
                assert!(yb.abs() <= lp2_l1(zeta) + 1e-9 && b.rate().is_finite());
                assert!(yc.pos.abs() <= 1.0 + 1e-9 && yc.vel.is_finite() && yc.acc.is_finite());
            }
            for _ in 0..200 {
                a.update(dt, 0.5);
                b.update(dt, 0.5);
                c.update(dt, 0.5);
                d.update(dt, &[0.5]);
            }
            for y in [a.output(), b.output(), c.output().pos, d.output().value[0]] {
                assert!((y - 0.5).abs() < 1e-9, "dt {dt}: {y}");
            }
        }
        // One step far longer than the time constants: the FOH SVF sits on
        // the ramp asymptote, value u1 - 3 (u1 - u0) / (w dt), slope
        // (u1 - u0) / dt, no acceleration.
        let w = TAU * f_c;
        let mut c = svf(f_c);
        let d = c.update(1e6, 2.0);
        assert!((d.pos - (2.0 - 6.0 / (w * 1e6))).abs() < 1e-15, "{d:?}");
        assert!(
            (d.vel - 2.0e-6).abs() < 1e-18 && d.acc.abs() < 1e-18,
            "{d:?}"
        );
    }

    #[test]
    fn hold_gains_are_continuous_at_the_asymptotic_switch() {
        let a0 = StateVariableFilter::<f64>::a0();
        let inv = StateVariableFilter::<f64>::a0_inv();
        assert!((a0 * inv - SMatrix::<f64, 3, 3>::identity()).abs().max() < 1e-15);
        let cap = MAX_TIME_CONSTANTS;
        let below = hold_gains(&a0, &inv, cap, cap);
        let above = hold_gains(&a0, &inv, cap * (1.0 + 1e-12), cap);
        assert!(
            (below.0 - above.0).abs().max() < 1e-11,
            "{:?}",
            below.0 - above.0
        );
        assert!(
            (below.1 - above.1).abs().max() < 1e-11,
            "{:?}",
            below.1 - above.1
        );
        let mut b = lp2(1.0, 0.3);
        b.update(1.0, 0.0);
        let (a0, inv, cap) = (b.a0, b.a0_inv, b.theta_cap);
        assert!((a0 * inv - SMatrix::<f64, 2, 2>::identity()).abs().max() < 1e-15);
        let below = hold_gains(&a0, &inv, cap, cap);
        let above = hold_gains(&a0, &inv, cap * (1.0 + 1e-12), cap);
        assert!((below.0 - above.0).abs().max() < 1e-11);
        // Against the definitions at a moderate theta (scaling and squaring
        // used): e^X = I + X phi_1 and phi_1 = I + X phi_2, with e^X from a
        // plain 80-term Taylor series (||X|| = 4).
        let x = a0 * 2.5;
        let (m1, m2) = hold_gains(&a0, &inv, 2.5, cap);
        let id = SMatrix::<f64, 2, 2>::identity();
        let (mut e, mut term) = (id, id);
        for k in 1..80 {
            term = term * x / k as f64;
            e += term;
        }
        assert!((id + x * m1 / 2.5 - e).abs().max() < 1e-13);
        assert!((id + x * m2 / 2.5 - m1 / 2.5).abs().max() < 1e-13);
    }

    #[test]
    fn discrete_poles_are_inside_the_unit_circle() {
        // The ZOH transition Ad = I + M A0 = e^{theta A0}: its determinant is
        // e^{tr(theta A0)} = e^{-2 zeta theta} (Liouville) and its trace the
        // sum of e^{s_i h}; Jury's conditions |det| < 1, |tr| < 1 + det put
        // both eigenvalues inside the unit circle.
        for zeta in [0.1, 1.0, 3.0] {
            for theta in [1e-3, 0.5, 10.0, 300.0] {
                let mut f = lp2(1.0, zeta);
                let dt = theta / f.w;
                f.update(dt, 0.0);
                let ad = SMatrix::<f64, 2, 2>::identity() + f.m * f.a0;
                let (tr, det) = (ad.trace(), ad.determinant());
                let tr_exact = if zeta < 1.0 {
                    let wd = (1.0 - zeta * zeta).sqrt();
                    2.0 * (-zeta * theta).exp() * (wd * theta).cos()
                } else if zeta == 1.0 {
                    2.0 * (-theta).exp()
                } else {
                    let r = (zeta * zeta - 1.0).sqrt();
                    (-(zeta - r) * theta).exp() + (-(zeta + r) * theta).exp()
                };
                let det_exact = (-2.0 * zeta * theta).exp();
                assert!(
                    det.abs() < 1.0 && tr.abs() < 1.0 + det,
                    "zeta {zeta} theta {theta}"
                );
                if theta <= f.theta_cap {
                    assert!((det - det_exact).abs() < 1e-12, "zeta {zeta} theta {theta}");
                    assert!((tr - tr_exact).abs() < 1e-12, "zeta {zeta} theta {theta}");
                } else {
                    // Asymptotic branch: Ad = 0 to within e^{-100}.
                    assert!(ad.abs().max() < 1e-15);
                }
            }
        }
    }

    #[test]
    fn f32_filters_have_unit_dc_gain_and_track_the_responses() {
        let mut a = LowPass1::<f32>::new(LowPass1Config { cutoff_hz: 10.0 }).unwrap();
        let mut b = LowPass2::<f32>::new(LowPass2Config {
            natural_freq_hz: 10.0,
            damping: 0.7,
        })
        .unwrap();
        let mut c =
            StateVariableFilter::<f32>::new(StateVariableFilterConfig { pole_hz: 10.0 }).unwrap();
        let mut d =
            RegressorFilter::<f32, 1>::new(RegressorFilterConfig { cutoff_hz: 10.0 }).unwrap();
        let w = TAU * 10.0;
        for k in 1..=5000 {
            let t = k as f64 * 1e-3;
            a.update(1e-3, 1.0);
            b.update(1e-3, 1.0);
            let o = c.update(1e-3, (t as f32).min(0.2));
            d.update(1e-3, &[1.0]);
            if k <= 200 {
                assert!((a.output() as f64 - (1.0 - (-w * t).exp())).abs() < 1e-5);
                assert!((b.output() as f64 - lp2_step(w, 0.7, t).0).abs() < 1e-5);
                let (y, dy, _) = svf_ramp(w, t);
                assert!((o.pos as f64 - y).abs() < 1e-5, "{t}");
                assert!((o.vel as f64 - dy).abs() < 1e-4, "{t}");
            }
        }
        // In f32 the increment z += M (A0 z + B0 u) stops once it falls below
        // half an ulp: within about eps / (w dt) = 2e-6 of the target here.
        for y in [a.output(), b.output(), d.output().value[0]] {
            assert!((y - 1.0).abs() < 1e-5, "{y}");
        }
        assert!((c.output().pos - 0.2).abs() < 1e-6);
    }

    proptest! {
        #[test]
        fn first_order_filters_stay_in_the_hull_of_their_inputs(
            steps in proptest::collection::vec(
                (prop_oneof![
                    4 => 1e-6f64..10.0,
                    1 => Just(f64::NAN),
                    1 => Just(-1.0),
                    1 => Just(0.0),
                    1 => Just(f64::INFINITY),
                    1 => Just(1e300),
                ],
                prop_oneof![8 => -100.0f64..100.0, 1 => Just(f64::NAN), 1 => Just(f64::INFINITY)]),
                1..200),
            f_c in 0.01f64..1e3,
        ) {
            let mut a = lp1(f_c);
            let mut d = rf::<1>(f_c);
            let (mut lo, mut hi) = (0.0f64, 0.0f64);
            for (dt, u) in steps {
                if dt.is_finite() && dt > 0.0 && u.is_finite() {
                    lo = lo.min(u);
                    hi = hi.max(u);
                }
                let ya = a.update(dt, u);
                let o = d.update(dt, &[u]);
                let tol = 1e-12 * hi.abs().max(lo.abs()).max(1.0);
                prop_assert!(ya >= lo - tol && ya <= hi + tol);
                prop_assert!(o.value[0] >= lo - tol && o.value[0] <= hi + tol);
                prop_assert!(o.derivative[0].is_finite());
            }
        }

        #[test]
        fn higher_order_filters_respect_their_l1_bound(
            steps in proptest::collection::vec((1e-7f64..1e3, -1.0f64..1.0), 1..300),
            f_c in 0.01f64..1e3,
            zeta in 0.05f64..100.0,
        ) {
            // |y| <= ||h||_1 max |u| for the continuous response to the held
            // (ZOH) or interpolated (FOH) input, which the samples reproduce.
            let mut b = lp2(f_c, zeta);
            let mut c = svf(f_c);
            let bound = lp2_l1(zeta);
            for (dt, u) in steps {
                let yb = b.update(dt, u);
                let yc = c.update(dt, u);
                prop_assert!(yb.abs() <= bound * (1.0 + 1e-9) && b.rate().is_finite());
                prop_assert!(yc.pos.abs() <= 1.0 + 1e-9);
                prop_assert!(yc.vel.is_finite() && yc.acc.is_finite());
            }
        }
    }
}
