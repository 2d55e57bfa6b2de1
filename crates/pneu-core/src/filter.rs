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

/// Checks a frequency field \[Hz\]: finite and > 0 in Hz and in rad/s.
fn check_hz<T: Real>(field: &'static str, hz: T) -> Result<(), ConfigError> {
    positive(field, hz)?;
    positive(field, rad_s(hz))?;
    Ok(())
}

/// A config of one frequency field \[Hz\] (doc comments given): the
/// struct and its `validate` ([`check_hz`]).
macro_rules! frequency_config {
    ($(#[$doc:meta])* $name:ident { $(#[$field_doc:meta])* $field:ident }) => {
        $(#[$doc])*
        #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct $name<T> {
            $(#[$field_doc])*
            pub $field: T,
        }

        impl<T: Real> $name<T> {
            /// Checks every field.
            pub fn validate(&self) -> Result<(), ConfigError> {
                check_hz(stringify!($field), self.$field)
            }
        }
    };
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

frequency_config! {
    /// Configuration of [`LowPass1`]: `y = w / (s + w) u`, `w = 2 pi cutoff_hz`.
    LowPass1Config {
        /// Cut-off (-3 dB) frequency \[Hz\], > 0 and finite.
        cutoff_hz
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
        check_hz("natural_freq_hz", self.natural_freq_hz)?;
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

frequency_config! {
    /// Configuration of [`StateVariableFilter`]: a triple real pole at
    /// `s = -w`, `w = 2 pi pole_hz`.
    StateVariableFilterConfig {
        /// Frequency of the triple pole \[Hz\], > 0 and finite. The -3 dB
        /// bandwidth of the value output is `0.51 pole_hz`
        /// (`sqrt(2^(1/3) - 1)`).
        pole_hz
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

/// The "differential filter" of SYNC step 2: a critically damped
/// third-order state-variable filter `x_f = w^3 / (s + w)^3 x` whose states
/// are `x_f`, `x_f'` and `x_f''`, i.e. filtered position, velocity and
/// acceleration of a sampled position (or velocity, acceleration and jerk of
/// a sampled velocity, as SYNC uses it) without numerical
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
        Ok(Self::from_validated(config))
    }

    /// Builds from a config that has passed `validate` (its owner's
    /// `validate` checked it as one of its sections), without checking it
    /// again.
    pub(crate) fn from_validated(config: StateVariableFilterConfig<T>) -> Self {
        debug_assert!(config.validate().is_ok());
        Self {
            config,
            w: rad_s(config.pole_hz),
            m1: SMatrix::zeros(),
            m2_b0: SVector::zeros(),
            m_dt: T::zero(),
            z: SVector::zeros(),
            x_prev: T::zero(),
        }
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
// Regressor filter (SYNC step 3)
// ---------------------------------------------------------------------------

frequency_config! {
    /// Configuration of [`RegressorFilter`]: `G(s) = lambda_f / (s + lambda_f)`,
    /// `lambda_f = 2 pi cutoff_hz`.
    RegressorFilterConfig {
        /// Cut-off frequency `lambda_f / (2 pi)` \[Hz\], > 0 and finite.
        cutoff_hz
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

/// The stable regressor filter of SYNC step 3 (eq. 34), on `N` channels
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
        Ok(Self::from_validated(config))
    }

    /// Builds from a config that has passed `validate` (its owner's
    /// `validate` checked it as one of its sections), without checking it
    /// again.
    pub(crate) fn from_validated(config: RegressorFilterConfig<T>) -> Self {
        debug_assert!(config.validate().is_ok());
        Self {
            config,
            lambda: rad_s(config.cutoff_hz),
            c_a: T::zero(),
            c_b: T::zero(),
            coef_dt: T::zero(),
            xf: [T::zero(); N],
            x_prev: [T::zero(); N],
        }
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
mod tests;
