//! Fourier-series-based adaptive sliding-mode control with H-infinity
//! tracking performance (FSBASMC + H-infinity, VERT section 3.5,
//! eq. 18-20) for a vertical rodless cylinder driven by one proportional 5/3
//! valve ([`crate::valve::DirectionalValve`], MPYE-5-M5 class).
//!
//! The plant, seen from the law, is `y''' = f(x, t) + g(x, t) u + d` (VERT
//! eq. 14 differentiated once, with correction C8), `u = command - u_n` \[V\]
//! relative to the valve neutral, `g > 0`, `f` and `g` unknown.
//!
//! - Surface (VERT eq. 18-19): `e = y - y_m`, `s = e'' + a_2 e' + a_1 e`
//!   \[m/s^2\], `a_1 = 40` \[1/s^2\], `a_2 = 5` \[1/s\].
//! - Fourier estimates: `f_hat = W_F^T q(t)`, `g_hat = W_G^T q(t)` on the
//!   basis `q = [1, cos(w t), sin(w t), ..., cos(H w t), sin(H w t)]`,
//!   `w = 2 pi / basis_period_s`; one `sin_cos` per tick, the harmonics by the
//!   angle-addition recurrence ([`FourierBasis`]), the phase accumulated with a
//!   compensated sum and wrapped to `[0, 2 pi)`.
//! - Law (VERT eq. 20, correction C9):
//!   `u = (-f_hat - a_1 e' - a_2 e'' + y_m''' - s / (2 rho^2)) / g_hat`,
//!   `rho = 0.2`; the command `u_n + u` is clipped to `[u_min, u_max]`.
//! - Adaptive laws (correction C9): `W_F' = Proj(eta_F q s)`,
//!   `W_G' = Proj(eta_G q s u)` with `u` the command applied, optional
//!   leakage `-sigma (W - W(0))`, into a box that keeps
//!   `g_hat >= g_min > 0` for every `t` ([`FsbasmcConfig::w_g_floor`]).
//!   They give `int s^2 <= 4 rho^2 V(0) + 4 rho^4 int eps^2`.
//! - Per tick: phase and basis, derivative filter ([`DerivativeSource`]),
//!   `s`, `W_F` step (before the law: semi-implicit Euler), law, saturation
//!   and fault guard, `W_G` step with the applied command.
//!   [`FsbasmcDiagnostics::gain_guard`] reports when the gain floor acts.
//!
//! Derivation (error dynamics, Lyapunov function, H-infinity bound, the gain
//! guard, tuning and discretisation): docs/derivations.md, section
//! "VERT: FSBASMC".
//!
//! # Bad input (see [`crate::control::fault`])
//!
//! A tick with a non-finite or out-of-range measurement (position outside
//! `[pos_min, pos_max]`, `|v| > vel_max` when the velocity is used,
//! `|a| > acc_max` when the acceleration is used), a non-finite reference
//! or a zero, negative or non-finite `dt` runs no part of the law: the
//! phase, the filter and the weights stay as they are. The last command is
//! held, and from `fault.latch_after` bad ticks in a row (default 3) the
//! **safe command is the valve neutral `u_n`** (spool centred: both chambers
//! closed up to leakage). Good ticks return through the guard's ramp. After
//! a latched fault the derivative filter restarts at the next good sample;
//! before the latch it bridges the gap. A law that would overflow is a bad
//! tick too ([`FaultFlags::NONFINITE_COMMAND`]) and changes no state either.
//!
//! Units: SI (m, m/s, m/s^2, m/s^3, s), commands in V; `eta_F` in 1/s^2,
//! `eta_G` in 1/(s^2 V^2), `leakage` in 1/s.

use crate::adapt::SVector;
use crate::control::fault::{period_ok, FaultConfig, FaultFlags, FaultGuard, Guarded};
use crate::error::{check_fields, finite, in_closed, positive, ConfigError, ErrorKind, InSection};
use crate::filter::{StateVariableFilter, StateVariableFilterConfig};
use crate::num::At;
use crate::num::{clamp_or, Real};
use crate::trajectory::RefSample;

/// Where `e'` and `e''` come from (docs/derivations.md, section "VERT: FSBASMC", "Derivatives and reference").
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DerivativeSource {
    /// State-variable filter on the position error (encoder only).
    Position,
    /// State-variable filter on the velocity error (position and velocity
    /// measured).
    PositionVelocity,
    /// Measured velocity and acceleration used as they are.
    Measured,
}

/// Configuration of [`Fsbasmc`] (SI units, commands in V).
///
/// Safe command: the valve neutral `u_neutral` (see the module docs).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FsbasmcConfig<T> {
    /// Surface coefficient a_1 of `e` [1/s^2], > 0 (VERT: 40).
    pub a1: T,
    /// Surface coefficient a_2 of `e'` [1/s], > 0 (VERT: 5).
    pub a2: T,
    /// H-infinity attenuation level rho [s^(1/2)], > 0 (VERT: 0.2); the
    /// robust term is `-s / (2 rho^2)`.
    pub rho: T,
    /// Period of the Fourier basis \[s\], > 0: `w = 2 pi / basis_period_s`
    /// (not the control period, which is the `dt` of each update).
    pub basis_period_s: T,
    /// Adaptation rate eta_F of `W_F` [1/s^2], >= 0 (0 freezes `W_F`).
    pub eta_f: T,
    /// Adaptation rate eta_G of `W_G` [1/(s^2 V^2)], >= 0 (0 freezes `W_G`).
    pub eta_g: T,
    /// Leakage sigma [1/s], >= 0: pulls the weights towards their initial
    /// values (0 = pure projection; docs/derivations.md, section "VERT: FSBASMC", "Bounded weights").
    pub leakage: T,
    /// Constant term of `W_F(0)` [m/s^3] (harmonics start at 0), in
    /// `[-w_f_max, w_f_max]` (VERT: 0).
    pub w_f_initial: T,
    /// Bound on every component of `W_F` [m/s^3], >= 0, with
    /// `(2H + 1) w_f_max / g_min` below a quarter of the largest finite value
    /// (so the law cannot overflow).
    pub w_f_max: T,
    /// Constant term of `W_G(0)` [m/s^3/V] (harmonics start at 0), in
    /// `[g_min + sqrt(2) H w_g_harmonic_max, g_max]` (VERT: 20000 in
    /// mm/s^3/V, i.e. 20; see [`FsbasmcConfig::vert_paper`]).
    pub w_g_initial: T,
    /// Lower bound of the estimated input gain `g_hat(t)` [m/s^3/V], > 0.
    pub g_min: T,
    /// Upper bound of the constant term of `W_G` [m/s^3/V].
    pub g_max: T,
    /// Bound on every harmonic coefficient of `W_G` [m/s^3/V], >= 0; with
    /// `H` harmonics the constant term is kept above
    /// `g_min + sqrt(2) H w_g_harmonic_max`, which must not exceed `g_max`.
    pub w_g_harmonic_max: T,
    /// Pause the adaptation on ticks whose law (with the previous weights)
    /// saturates (docs/derivations.md, section "VERT: FSBASMC", "Discretisation and saturation").
    pub freeze_when_saturated: bool,
    /// Source of `e'` and `e''`.
    pub derivatives: DerivativeSource,
    /// Derivative filter (unused with [`DerivativeSource::Measured`]).
    pub filter: StateVariableFilterConfig<T>,
    /// Valve neutral u_n \[V\], inside `[u_min, u_max]`; also the safe command.
    pub u_neutral: T,
    /// Lowest valve command \[V\].
    pub u_min: T,
    /// Highest valve command \[V\], >= `u_min`.
    pub u_max: T,
    /// Lowest plausible position measurement \[m\].
    pub pos_min: T,
    /// Highest plausible position measurement \[m\], >= `pos_min`.
    pub pos_max: T,
    /// Largest plausible |velocity| [m/s], > 0 (checked when used).
    pub vel_max: T,
    /// Largest plausible |acceleration| [m/s^2], > 0 (checked when used).
    pub acc_max: T,
    /// Fault policy.
    pub fault: FaultConfig,
}

impl<T: Real> FsbasmcConfig<T> {
    /// VERT section 3.5 and 4 with this module's choices where the paper
    /// is silent.
    ///
    /// From the paper: `a_1 = 40`, `a_2 = 5`, `rho = 0.2`, `W_F(0) = 0`,
    /// `W_G(0) = [20000, 0, ...]` **read in mm/s^3/V**, i.e. 20 m/s^3/V here.
    /// The paper states no units; its lengths are in mm (200 mm path, 0.9 mm
    /// error), and only `W_G` depends on the length unit (`eta_F`, `eta_G`,
    /// `rho` do not). Taken literally in m/s^3/V, 20000 is about 100 times
    /// the gain of the VERT rig (about 180 m/s^3/V), and the loop starts
    /// with 1 % of its design bandwidth (in the unit-test rig the piston then
    /// barely moves: 191 mm error at the end of the path); read in mm it is
    /// about 9 times below the true gain, a fast but damped loop, the usual
    /// way of starting these laws.
    ///
    /// Choices (tuned on the unit-test rig, a DGC-25-500 class cylinder, 2 kg,
    /// MPYE-5-M5, 1 kHz, 0.1 um encoder; see the tests):
    /// - `basis_period_s = 4 s`, twice the 2 s path: the basis then spans the move
    ///   and the rest that follows it, instead of replaying the move's `f`
    ///   during the rest (period 2 s: about 5 mm error at rest instead of
    ///   about 1 mm), and it is the cycle time of an up-and-down repetition.
    /// - `eta_F = 200` [1/s^2], `eta_G = 10` [1/(s^2 V^2)], no leakage, no
    ///   freeze on saturation (in repeated up-and-down cycles freezing let a
    ///   saturated limit cycle build up: 11 mm against 1.7 mm).
    /// - Gain guard `g_min = 15` m/s^3/V with `|W_G harmonics| <= 0.5`, so
    ///   `W_G,0 >= 18.5`: the gradient law for `W_G` pushes `g_hat` down
    ///   while the feedback opposes `s` (`s u < 0`), i.e. towards a higher
    ///   loop gain, and with the rig's spool lag and derivative filter a gain
    ///   estimate below about 15 ends in a saturated limit cycle; `W_G,0 <=
    ///   2000`, `|W_F,j| <= 10^4` m/s^3.
    /// - Encoder-only derivatives through a 150 Hz filter: the lag of `e''`
    ///   limits the loop (with the same gains, 80 Hz gave several times the
    ///   error and 40 Hz a saturated limit cycle in the tuning runs).
    /// - MPYE command range 0-10 V with neutral 5 V, positions in
    ///   [-0.01, 0.51] m, |v| <= 5 m/s, |a| <= 500 m/s^2, the default fault
    ///   policy.
    pub fn vert_paper() -> Self {
        Self {
            a1: T::of(40.0),
            a2: T::of(5.0),
            rho: T::of(0.2),
            basis_period_s: T::of(4.0),
            eta_f: T::of(200.0),
            eta_g: T::of(10.0),
            leakage: T::zero(),
            w_f_initial: T::zero(),
            w_f_max: T::of(1.0e4),
            w_g_initial: T::of(20.0),
            g_min: T::of(15.0),
            g_max: T::of(2000.0),
            w_g_harmonic_max: T::of(0.5),
            freeze_when_saturated: false,
            derivatives: DerivativeSource::Position,
            filter: StateVariableFilterConfig {
                pole_hz: T::of(150.0),
            },
            u_neutral: T::of(5.0),
            u_min: T::zero(),
            u_max: T::of(10.0),
            pos_min: T::of(-0.01),
            pos_max: T::of(0.51),
            vel_max: T::of(5.0),
            acc_max: T::of(500.0),
            fault: FaultConfig::default(),
        }
    }

    /// Lower bound of the constant term of `W_G` for `h` harmonics:
    /// `g_min + sqrt(2) h w_g_harmonic_max` (docs/derivations.md, section "VERT: FSBASMC", "Gain guard").
    pub fn w_g_floor(&self, h: usize) -> T {
        self.g_min + T::of(2.0).sqrt() * T::of(h as f64) * self.w_g_harmonic_max
    }

    /// Checks every field for a controller with `h` harmonics; the error
    /// names the field (`"filter.pole_hz"`, `"fault.latch_after"` for the
    /// nested ones).
    pub fn validate(&self, h: usize) -> Result<(), ConfigError> {
        check_fields!(self; positive: a1, a2, rho);
        positive("rho", T::one() / (self.rho * self.rho))?;
        positive("basis_period_s", self.basis_period_s)?;
        positive("basis_period_s", T::two_pi() / self.basis_period_s)?;
        check_fields!(self; non_negative: eta_f, eta_g, leakage, w_f_max);
        in_closed("w_f_initial", self.w_f_initial, -self.w_f_max, self.w_f_max)?;
        positive("g_min", self.g_min)?;
        // |f_hat / g_hat| <= (2H + 1) w_f_max / g_min must stay far from
        // overflow (a quarter of the largest finite value).
        let quarter = T::max_value().unwrap_or(T::of(f32::MAX as f64)) * T::of(0.25);
        let u_f_max = T::of((2 * h + 1) as f64) * self.w_f_max / self.g_min;
        if u_f_max.is_nan() || u_f_max > quarter {
            return Err(ConfigError::new("w_f_max", ErrorKind::OutOfRange));
        }
        check_fields!(self; non_negative: w_g_harmonic_max; finite: g_max);
        let floor = finite("w_g_harmonic_max", self.w_g_floor(h))?;
        if self.g_max < floor {
            return Err(ConfigError::new("g_max", ErrorKind::OutOfRange));
        }
        in_closed("w_g_initial", self.w_g_initial, floor, self.g_max)?;
        check_fields!(self;
            sections: filter;
            bounds: u_min..u_max;
            in_closed: u_neutral in [u_min, u_max];
            bounds: pos_min..pos_max;
            positive: vel_max, acc_max;
        );
        self.fault.validate()
    }
}

/// The reference of [`Fsbasmc::update`]: `y_m` \[m\] and its first three
/// derivatives (`pos`, `vel`, `acc`, `jerk`), e.g. a
/// [`crate::trajectory::Trajectory`] sample.
pub type FsbasmcReference<T> = RefSample<T>;

/// Measurements of [`Fsbasmc::update`]. Fields the configured
/// [`DerivativeSource`] does not use are ignored (they may be NaN).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FsbasmcMeasurement<T> {
    /// Position y \[m\] (always used).
    pub pos: T,
    /// Velocity [m/s] (`PositionVelocity`, `Measured`).
    pub vel: T,
    /// Acceleration [m/s^2] (`Measured`).
    pub acc: T,
}

impl<T: Real> FsbasmcMeasurement<T> {
    /// A position \[m\] alone, velocity and acceleration NaN: the
    /// measurement of an encoder-only loop (`Position` derivatives).
    pub fn position(pos: T) -> Self {
        Self {
            pos,
            vel: T::of(f64::NAN),
            acc: T::of(f64::NAN),
        }
    }
}

/// Fourier basis `[1, cos(theta), sin(theta), ..., cos(H theta), sin(H
/// theta)]` without its constant entry 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FourierBasis<T: Real, const H: usize> {
    /// `cos(k theta)`, k = 1..H.
    pub cos: SVector<T, H>,
    /// `sin(k theta)`, k = 1..H.
    pub sin: SVector<T, H>,
}

impl<T: Real, const H: usize> FourierBasis<T, H> {
    /// The basis at phase `theta` \[rad\]: one `sin_cos` (in `T`'s own
    /// precision, [`Real::sin_cos_own`]), then the angle-addition
    /// recurrence (module docs). Non-finite `theta` gives NaN entries.
    pub fn at(theta: T) -> Self {
        let (s1, c1) = theta.sin_cos_own();
        Self::from_first(c1, s1)
    }

    /// The basis from `cos(theta)`, `sin(theta)` by the recurrence
    /// `c_{k+1} = c_k c_1 - s_k s_1`, `s_{k+1} = s_k c_1 + c_k s_1`.
    pub fn from_first(c1: T, s1: T) -> Self {
        let mut cos = SVector::<T, H>::zeros();
        let mut sin = SVector::<T, H>::zeros();
        let (mut c, mut s) = (c1, s1);
        for k in 0..H {
            cos.put(k, c);
            sin.put(k, s);
            let next_c = c * c1 - s * s1;
            s = s * c1 + c * s1;
            c = next_c;
        }
        Self { cos, sin }
    }
}

/// Fourier coefficients `W = [c0, cos_1, sin_1, ..., cos_H, sin_H]`, stored
/// by kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FourierWeights<T: Real, const H: usize> {
    /// Constant term.
    pub c0: T,
    /// Coefficients of `cos(k theta)`, k = 1..H.
    pub cos: SVector<T, H>,
    /// Coefficients of `sin(k theta)`, k = 1..H.
    pub sin: SVector<T, H>,
}

impl<T: Real, const H: usize> FourierWeights<T, H> {
    /// `W^T q` on `basis`.
    pub fn eval(&self, basis: &FourierBasis<T, H>) -> T {
        self.c0 + self.cos.dot(&basis.cos) + self.sin.dot(&basis.sin)
    }

    /// `W^T W`.
    pub fn norm_squared(&self) -> T {
        self.c0 * self.c0 + self.cos.norm_squared() + self.sin.norm_squared()
    }

    /// Euclidean norm `|W|`.
    pub fn norm(&self) -> T {
        self.norm_squared().sqrt()
    }
}

/// Each term of the law and the estimates, for logging and tuning. On a bad
/// tick every term is 0 and only the weight norms, `phase` and `flags` are
/// meaningful.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FsbasmcDiagnostics<T> {
    /// Sliding variable s = e'' + a_2 e' + a_1 e [m/s^2].
    pub s: T,
    /// Error e = y - y_m \[m\].
    pub e: T,
    /// Error rate estimate e' [m/s].
    pub e_dot: T,
    /// Error acceleration estimate e'' [m/s^2].
    pub e_ddot: T,
    /// f_hat = W_F^T q [m/s^3].
    pub f_hat: T,
    /// g_hat = W_G^T q [m/s^3/V].
    pub g_hat: T,
    /// The divisor used, `max(g_hat, g_min)` [m/s^3/V].
    pub g_used: T,
    /// `-f_hat / g` \[V\].
    pub u_f: T,
    /// `-a_1 e' / g` \[V\].
    pub u_e_dot: T,
    /// `-a_2 e'' / g` \[V\].
    pub u_e_ddot: T,
    /// `y_m''' / g` \[V\].
    pub u_jerk: T,
    /// Robust (H-infinity) term `-s / (2 rho^2 g)` \[V\].
    pub u_robust: T,
    /// The law `u`, sum of the five terms \[V\], relative to neutral.
    pub u_law: T,
    /// The command applied, relative to neutral \[V\] (after saturation and
    /// the fault guard).
    pub u_applied: T,
    /// |W_F| [m/s^3].
    pub w_f_norm: T,
    /// |W_G| [m/s^3/V].
    pub w_g_norm: T,
    /// The gain guard acted: the floor `g_min` was used, or the lower bound
    /// of `W_G,0` stopped the adaptation.
    pub gain_guard: bool,
    /// A bound of the `W_F` box acted in this tick's adaptation step.
    pub w_f_projection: bool,
    /// A bound of the `W_G` box acted in this tick's adaptation step.
    pub w_g_projection: bool,
    /// The adaptation was paused (`freeze_when_saturated` and a saturating
    /// law).
    pub adaptation_frozen: bool,
    /// Phase `w t` of the Fourier basis, in [0, 2 pi) \[rad\].
    pub phase: T,
    /// Fault flags of this tick.
    pub flags: FaultFlags,
}

impl<T: Copy> FsbasmcDiagnostics<T> {
    /// The law's terms in field order, `s` to `u_applied` (the estimates,
    /// `phase`, the guards and the flags left out).
    pub fn terms(&self) -> [T; 14] {
        [
            self.s,
            self.e,
            self.e_dot,
            self.e_ddot,
            self.f_hat,
            self.g_hat,
            self.g_used,
            self.u_f,
            self.u_e_dot,
            self.u_e_ddot,
            self.u_jerk,
            self.u_robust,
            self.u_law,
            self.u_applied,
        ]
    }
}

/// Output of [`Fsbasmc::update`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FsbasmcOutput<T> {
    /// Valve command \[V\], finite and inside `[u_min, u_max]`.
    pub command: T,
    /// Terms, estimates and flags of this tick.
    pub diag: FsbasmcDiagnostics<T>,
}

/// One weight vector and its box: the constant term in `[c0_lo, c0_hi]`,
/// every harmonic coefficient in `[-h_max, h_max]`; initial values `c0_init`
/// and 0.
///
/// The adaptation is the discrete projection law of
/// [`crate::adapt::Projection`] with the diagonal `Gamma = eta I`: for a
/// diagonal `Gamma` its step (SOFT eq. 14, then the clamp of the Euler
/// step into the box) is exactly "clamp the Euler step into the box", which
/// is what [`Weights::adapt`] does, fused with the basis products in one
/// pass. Six generic `Projection` updates per tick (constant, cos and sin
/// parts of `W_F` and `W_G`) took more than half of a tick's instructions;
/// the unit test `adaptation_step_equals_adapt_projection` checks the two
/// step by step.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Weights<T: Real, const H: usize> {
    w: FourierWeights<T, H>,
    c0_init: T,
    c0_lo: T,
    c0_hi: T,
    h_max: T,
}

/// What one adaptation step of a weight vector did.
#[derive(Debug, Clone, Copy, Default)]
struct WeightStep {
    any_active: bool,
    c0_active_low: bool,
}

impl<T: Real, const H: usize> Weights<T, H> {
    /// At the initial values (validated bounds, `c0_init` inside them).
    fn new(c0_bounds: (T, T), h_max: T, c0_init: T) -> Self {
        Self {
            w: FourierWeights {
                c0: c0_init,
                cos: SVector::zeros(),
                sin: SVector::zeros(),
            },
            c0_init,
            c0_lo: c0_bounds.0,
            c0_hi: c0_bounds.1,
            h_max,
        }
    }

    /// New box and initial value; the weights are kept, clamped into the box.
    fn set_box(&mut self, c0_bounds: (T, T), h_max: T, c0_init: T) {
        self.c0_init = c0_init;
        self.c0_lo = c0_bounds.0;
        self.c0_hi = c0_bounds.1;
        self.h_max = h_max;
        let w = self.w;
        self.set(&w);
    }

    fn reset(&mut self) {
        *self = Self::new((self.c0_lo, self.c0_hi), self.h_max, self.c0_init);
    }

    /// Overwrites the weights, clamped into the box; NaN keeps the current.
    fn set(&mut self, w: &FourierWeights<T, H>) {
        let (lo, hi) = (-self.h_max, self.h_max);
        self.w.c0 = clamp_or(w.c0, self.c0_lo, self.c0_hi, self.w.c0);
        for k in 0..H {
            self.w
                .cos
                .put(k, clamp_or(w.cos.at(k), lo, hi, self.w.cos.at(k)));
            self.w
                .sin
                .put(k, clamp_or(w.sin.at(k), lo, hi, self.w.sin.at(k)));
        }
    }

    /// One projected Euler step of `W' = eta q k - sigma (W - W_0)` over
    /// `dt`, with `k = s` (F) or `s u` (G): every component becomes
    /// `clamp(W_j + dt (eta q_j k - sigma (W_j - W_0j)))` and is flagged
    /// when the clamp acts. A non-finite step leaves the weights alone.
    fn adapt(&mut self, basis: &FourierBasis<T, H>, eta: T, k: T, sigma: T, dt: T) -> WeightStep {
        let gain = dt * eta * k;
        // W_j + dt (... - sigma W_j) = keep W_j + ..., W_0 = 0 for harmonics.
        let keep = T::one() - dt * sigma;
        if !gain.is_finite() || !keep.is_finite() {
            return WeightStep::default();
        }
        // Every operand is finite here (bounded weights, |q| <= 1), so the
        // clamps need no NaN handling (`clip` is one max and one min).
        let c0 = keep * self.w.c0 + (T::one() - keep) * self.c0_init + gain;
        let c0_new = clip(c0, self.c0_lo, self.c0_hi);
        let low = c0 < self.c0_lo;
        let mut active = c0_new != c0;
        self.w.c0 = c0_new;
        let (lo, hi) = (-self.h_max, self.h_max);
        let c = self.w.cos * keep + basis.cos * gain;
        let sn = self.w.sin * keep + basis.sin * gain;
        self.w.cos = c.map(|x| clip(x, lo, hi));
        self.w.sin = sn.map(|x| clip(x, lo, hi));
        active |= self.w.cos != c || self.w.sin != sn;
        WeightStep {
            any_active: active,
            c0_active_low: low,
        }
    }
}

/// `x` clamped to `[lo, hi]` for finite `x` (a NaN `x` passes through:
/// callers guarantee finite input; `num::clamp_or` is the NaN-safe form).
#[inline(always)]
fn clip<T: Real>(x: T, lo: T, hi: T) -> T {
    let x = if x < lo { lo } else { x };
    if x > hi {
        hi
    } else {
        x
    }
}

/// The FSBASMC + H-infinity controller with `H` harmonics (module docs).
#[derive(Debug, Clone, Copy)]
pub struct Fsbasmc<T: Real, const H: usize> {
    config: FsbasmcConfig<T>,
    omega: T,
    robust_gain: T,
    w_f: Weights<T, H>,
    w_g: Weights<T, H>,
    svf: StateVariableFilter<T>,
    /// The filter has been initialised with a sample.
    svf_ready: bool,
    /// The clock has started (phase 0 at the first good tick).
    started: bool,
    phase: T,
    /// Rounding carried by the compensated phase sum (Kahan).
    phase_comp: T,
    guard: FaultGuard<T, 1>,
}

impl<T: Real, const H: usize> Fsbasmc<T, H> {
    /// Validates `config` (see [`FsbasmcConfig::validate`]) and starts at
    /// rest: initial weights, phase 0, the filter uninitialised (its first
    /// good sample initialises it), the neutral command held.
    pub fn new(config: FsbasmcConfig<T>) -> Result<Self, ConfigError> {
        config.validate(H)?;
        let c = &config;
        Ok(Self {
            config,
            omega: T::two_pi() / c.basis_period_s,
            robust_gain: T::one() / (T::of(2.0) * c.rho * c.rho),
            w_f: Weights::new((-c.w_f_max, c.w_f_max), c.w_f_max, c.w_f_initial),
            w_g: Weights::new((c.w_g_floor(H), c.g_max), c.w_g_harmonic_max, c.w_g_initial),
            svf: StateVariableFilter::new(c.filter).in_section("filter")?,
            svf_ready: false,
            started: false,
            phase: T::zero(),
            phase_comp: T::zero(),
            guard: FaultGuard::new(c.fault, [c.u_neutral])?,
        })
    }

    /// Half the largest finite value of `T`.
    fn half_max() -> T {
        T::max_value().unwrap_or(T::of(f32::MAX as f64)) * T::of(0.5)
    }

    /// The configuration in use.
    pub fn config(&self) -> &FsbasmcConfig<T> {
        &self.config
    }

    /// Retunes without resetting the state (bumpless): the weights are kept
    /// (clamped into the new boxes), as are the phase, the derivative filter
    /// (its outputs are continuous across a pole change) and the fault
    /// state. Changing `derivatives` restarts the filter at the next good
    /// sample. On error nothing changes.
    pub fn set_config(&mut self, config: FsbasmcConfig<T>) -> Result<(), ConfigError> {
        config.validate(H)?;
        let c = &config;
        let mut next = *self;
        next.w_f
            .set_box((-c.w_f_max, c.w_f_max), c.w_f_max, c.w_f_initial);
        next.w_g
            .set_box((c.w_g_floor(H), c.g_max), c.w_g_harmonic_max, c.w_g_initial);
        next.svf.set_config(c.filter).in_section("filter")?;
        next.guard
            .retune(c.fault, [c.u_neutral], [c.u_min], [c.u_max])?;
        if c.derivatives != self.config.derivatives {
            next.svf_ready = false;
        }
        next.omega = T::two_pi() / c.basis_period_s;
        next.robust_gain = T::one() / (T::of(2.0) * c.rho * c.rho);
        next.config = config;
        *self = next;
        Ok(())
    }

    /// Back to the state after construction.
    pub fn reset(&mut self) {
        self.w_f.reset();
        self.w_g.reset();
        self.svf.reset(T::zero());
        self.svf_ready = false;
        self.started = false;
        self.phase = T::zero();
        self.phase_comp = T::zero();
        self.guard.reset();
    }

    /// The current estimate `W_F_hat` [m/s^3].
    pub fn weights_f(&self) -> FourierWeights<T, H> {
        self.w_f.w
    }

    /// The current estimate `W_G_hat` [m/s^3/V].
    pub fn weights_g(&self) -> FourierWeights<T, H> {
        self.w_g.w
    }

    /// Overwrites the weights (e.g. learned in an earlier run), each clamped
    /// into its box; a NaN component keeps its current value.
    pub fn set_weights(&mut self, w_f: &FourierWeights<T, H>, w_g: &FourierWeights<T, H>) {
        self.w_f.set(w_f);
        self.w_g.set(w_g);
    }

    /// Phase `w t` of the basis \[rad\], in [0, 2 pi).
    pub fn phase(&self) -> T {
        self.phase
    }

    /// The fault guard (latch state, bad-tick counts).
    pub fn fault_guard(&self) -> &FaultGuard<T, 1> {
        &self.guard
    }

    /// Checks this tick's inputs; returns the fault causes (empty if good).
    fn check(&self, m: &FsbasmcMeasurement<T>, r: &FsbasmcReference<T>, dt: T) -> FaultFlags {
        let c = &self.config;
        let mut cause = FaultFlags::NONE;
        if !period_ok(dt) || !(self.omega * dt).is_finite() {
            cause |= FaultFlags::BAD_PERIOD;
        }
        // Written so that NaN fails every comparison.
        // Only the signals the derivative source uses are tested.
        let pos_ok = m.pos >= c.pos_min && m.pos <= c.pos_max;
        let vel_ok = || m.vel.abs() <= c.vel_max;
        let acc_ok = || m.acc.abs() <= c.acc_max;
        let meas_ok = match c.derivatives {
            DerivativeSource::Position => pos_ok,
            DerivativeSource::PositionVelocity => pos_ok && vel_ok(),
            DerivativeSource::Measured => pos_ok && vel_ok() && acc_ok(),
        };
        if !meas_ok {
            cause |= FaultFlags::BAD_MEASUREMENT;
        }
        if !(r.pos.is_finite() && r.vel.is_finite() && r.acc.is_finite() && r.jerk.is_finite()) {
            cause |= FaultFlags::BAD_REFERENCE;
        }
        cause
    }

    fn bad(&mut self, cause: FaultFlags) -> FsbasmcOutput<T> {
        let g = self.guard.bad_tick(cause);
        FsbasmcOutput {
            command: g.command[0],
            diag: FsbasmcDiagnostics {
                w_f_norm: self.w_f.w.norm(),
                w_g_norm: self.w_g.w.norm(),
                phase: self.phase,
                flags: g.flags,
                ..FsbasmcDiagnostics::default()
            },
        }
    }

    /// The phase advanced by `step` (finite, >= 0), wrapped into [0, 2 pi).
    ///
    /// Compensated (Kahan) summation: the rounding of each addition is
    /// carried to the next, so the phase stays within a few ulps of
    /// `w sum(dt) mod 2 pi` over any number of ticks, in `f32` too (plain
    /// summation drifts by about 0.06 rad per million `f32` ticks). The
    /// wrap `p - 2 pi` is exact for `p` in `[2 pi, 4 pi)` (Sterbenz).
    /// Returns the new phase and compensation.
    fn advance(&self, step: T) -> (T, T) {
        let two_pi = T::two_pi();
        let y = step - self.phase_comp;
        let mut p = self.phase + y;
        let mut comp = (p - self.phase) - y;
        if p >= two_pi {
            p -= two_pi;
            if p >= two_pi {
                p -= two_pi * (p / two_pi).floor();
                comp = T::zero();
            }
        }
        // Huge steps lose the fraction entirely; any phase is as good then.
        if p >= T::zero() && p < two_pi && comp.is_finite() {
            (p, comp)
        } else {
            (T::zero(), T::zero())
        }
    }

    crate::control::entry::entry_points! {
        /// One control tick of period `dt` \[s\] with measurement `meas` and
        /// reference `reference` (module docs for the law and the order of the
        /// steps).
        ///
        /// Bad input (module docs; NaN/inf anywhere used, out-of-range
        /// measurement, `dt` zero, negative, NaN or infinite) changes no state
        /// and gives the held or, once latched, the safe (neutral) command with
        /// `BAD_INPUT` and the cause flagged. The command is always finite and
        /// inside `[u_min, u_max]`; a law that overflows counts as a bad tick
        /// (`NONFINITE_COMMAND`).
        fn update(FsbasmcMeasurement<T>, FsbasmcReference<T>) -> FsbasmcOutput<T>;
        /// [`update`](Self::update) returning only the valve command and the
        /// fault flags: the same law, state updates and fault handling (the
        /// same bits), with the diagnostics not computed (for firmware loops).
        fn update_commands(|out| Guarded { command: [out.command], flags: out.diag.flags })
            -> Guarded<T, 1>;
    }

    /// One tick, inlined into both entry points so that the commands-only
    /// one drops the diagnostics.
    #[inline(always)]
    fn tick(
        &mut self,
        meas: &FsbasmcMeasurement<T>,
        reference: &FsbasmcReference<T>,
        dt: T,
    ) -> FsbasmcOutput<T> {
        let cause = self.check(meas, reference, dt);
        if !cause.is_empty() {
            return self.bad(cause);
        }
        let c = &self.config;
        // t = 0 at the first good tick after construction or reset.
        let (phase, phase_comp) = if self.started {
            self.advance(self.omega * dt)
        } else {
            (self.phase, self.phase_comp)
        };
        let basis = FourierBasis::<T, H>::at(phase);

        // Error and its derivatives (the filter before this sample is kept
        // to be restored if the law's output turns out unusable).
        let e = meas.pos - reference.pos;
        let restart = !self.svf_ready || self.guard.is_latched();
        let svf_before = self.svf.snapshot();
        let (e_dot, e_ddot) = match c.derivatives {
            DerivativeSource::Position => {
                if restart {
                    self.svf.reset(e);
                }
                let d = self.svf.update(dt, e);
                (d.vel, d.acc)
            }
            DerivativeSource::PositionVelocity => {
                let ev = meas.vel - reference.vel;
                if restart {
                    self.svf.reset(ev);
                }
                let d = self.svf.update(dt, ev);
                (d.pos, d.vel)
            }
            DerivativeSource::Measured => (meas.vel - reference.vel, meas.acc - reference.acc),
        };
        let s = e_ddot + c.a2 * e_dot + c.a1 * e;

        // Law (VERT eq. 20, correction C9): the terms that do not
        // depend on W_F first.
        let g_hat = self.w_g.w.eval(&basis);
        // NaN cannot occur here (finite weights and basis), but would floor too.
        let floored = g_hat < c.g_min || g_hat.is_nan();
        let g_used = if floored { c.g_min } else { g_hat };
        let inv_g = T::one() / g_used;
        let u_e_dot = -c.a1 * e_dot * inv_g;
        let u_e_ddot = -c.a2 * e_ddot * inv_g;
        let u_jerk = reference.jerk * inv_g;
        let u_robust = -s * self.robust_gain * inv_g;
        let u_rest = u_e_dot + u_e_ddot + u_jerk + u_robust;
        // |u_f| <= (2H + 1) w_f_max / g_min <= MAX / 4 (validated), so with
        // |u_rest| <= MAX / 2 the law cannot overflow whatever W_F does.
        if u_rest.is_nan() || u_rest.abs() > Self::half_max() {
            self.svf.restore(svf_before);
            return self.bad(FaultFlags::NONFINITE_COMMAND);
        }
        let (lo, hi) = (c.u_min - c.u_neutral, c.u_max - c.u_neutral);
        // The pause is decided on the law with the weights of the last tick.
        let frozen = c.freeze_when_saturated && {
            let u_old = u_rest - self.w_f.w.eval(&basis) * inv_g;
            clamp_or(u_old, lo, hi, T::zero()) != u_old
        };

        // Semi-implicit Euler: W_F is adapted first and this tick's law uses
        // the adapted f_hat (docs/derivations.md, section "VERT: FSBASMC", "Discretisation").
        let sf = if !frozen && c.eta_f > T::zero() {
            self.w_f.adapt(&basis, c.eta_f, s, c.leakage, dt)
        } else {
            WeightStep::default()
        };
        let f_hat = self.w_f.w.eval(&basis);
        let u_f = -f_hat * inv_g;
        let u_law = u_f + u_rest;
        let u_sat = clamp_or(u_law, lo, hi, T::zero());
        let mut flags = FaultFlags::NONE;
        if u_sat != u_law {
            flags |= FaultFlags::SATURATED;
        }
        // Shifting back by u_n can round an ulp outside `[u_min, u_max]`
        // (for limits that are not exact in binary): clamp once more.
        let u_cmd = clamp_or(c.u_neutral + u_sat, c.u_min, c.u_max, c.u_neutral);
        let g = self.guard.good_tick([u_cmd], flags);
        let command = g.command[0];
        // Exact when the guard passed the law through (u_n + u - u_n need
        // not round back to u).
        let u_applied = if g.flags.contains(FaultFlags::RECOVERING) {
            command - c.u_neutral
        } else {
            u_sat
        };

        // Commit the phase; adapt W_G with the applied command.
        self.svf_ready = true;
        self.started = true;
        self.phase = phase;
        self.phase_comp = phase_comp;
        let sg = if !frozen && c.eta_g > T::zero() {
            self.w_g
                .adapt(&basis, c.eta_g, s * u_applied, c.leakage, dt)
        } else {
            WeightStep::default()
        };
        FsbasmcOutput {
            command,
            diag: FsbasmcDiagnostics {
                s,
                e,
                e_dot,
                e_ddot,
                f_hat,
                g_hat,
                g_used,
                u_f,
                u_e_dot,
                u_e_ddot,
                u_jerk,
                u_robust,
                u_law,
                u_applied,
                w_f_norm: self.w_f.w.norm(),
                w_g_norm: self.w_g.w.norm(),
                gain_guard: floored || sg.c0_active_low,
                w_f_projection: sf.any_active,
                w_g_projection: sg.any_active,
                adaptation_frozen: frozen,
                phase,
                flags: g.flags,
            },
        }
    }
}

#[cfg(test)]
mod tests;
