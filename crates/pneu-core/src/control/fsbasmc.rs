//! Fourier-series-based adaptive sliding-mode control with H-infinity
//! tracking performance (FSBASMC + H-infinity, seed 002 section 3.5,
//! eq. 18-20) for a vertical rodless cylinder driven by one proportional 5/3
//! valve ([`crate::valve::DirectionalValve`], MPYE-5-M5 class).
//!
//! # Plant as the law sees it
//!
//! The valve command moves the spool (seed 002 eq. 1), the spool sets the
//! mass flows (eq. 2-5), the flows set the pressure rates (eq. 12-13) and the
//! pressure rates set the rate of the net force (eq. 14, with DESIGN.md
//! erratum 8: no `sgn(x)` factor). Differentiating eq. 14 once,
//!
//! ```text
//! M y''' = A (P_a' - P_b') - d/dt F_f        =>    y''' = f(x, t) + g(x, t) u + d
//! ```
//!
//! with `u = command - u_n` \[V\] relative to the valve neutral. The command
//! enters linearly through the spool opening, with the gain
//! `g = (A / M) k R T_s (dq_a/du / V_a - dq_b/du / V_b) > 0`: a positive
//! command (spool towards P->A, B->R) raises `y`. Everything else, the volume
//! work `-k P V'/V` (the air spring, about `-k A^2 (P_a/V_a + P_b/V_b) / M`
//! times `y'`), the friction rate and the leakage at neutral, is in `f`; `d`
//! is what no smooth function of time represents. Both `f` and `g` are
//! unknown to the law. Order of magnitude for the seed-002 rig (MPYE-5-M5,
//! 25 mm bore, 2 kg, mid stroke, 0.5 MPa gauge): `g` about 180 m/s^3/V and
//! `f` about `-800 y'` [m/s^3].
//!
//! # Sliding surface (seed 002 eq. 18-19)
//!
//! `e = y - y_m` (eq. 18) and, for `n = 3`, `s = e'' + a_2 e' + a_1 e`
//! (eq. 19) with `a_1 = 40` [1/s^2], `a_2 = 5` [1/s] (the values below
//! eq. 20). `lambda^2 + 5 lambda + 40` is Hurwitz (roots `-2.5 +- 5.81 j`,
//! `omega_n = 6.32` rad/s, damping 0.395): on `s = 0` the error decays like
//! `exp(-2.5 t)`. `s` is in m/s^2.
//!
//! # Fourier-series approximation
//!
//! Along a (repeated) path, `f(x(t), t)` and `g(x(t), t)` are functions of
//! time. On the basis
//!
//! ```text
//! q(t) = [1, cos(w t), sin(w t), ..., cos(H w t), sin(H w t)]^T   (2H + 1 entries)
//! ```
//!
//! with `w = 2 pi / period` (config `period`: the duration of the path, or,
//! as in [`FsbasmcConfig::seed002`], twice it, so that the basis spans the
//! move and the rest after it) they are `f = W_F^T q + eps_f`, `g = W_G^T q + eps_g` with
//! constant (unknown) coefficients `W_F`, `W_G` and bounded truncation
//! residuals. The law uses the estimates `f_hat = W_F_hat^T q` and
//! `g_hat = W_G_hat^T q`. The same basis serves both (`q_F = q_G = q`).
//! Per tick the basis costs one `sin_cos` of the phase `theta = w t`; the
//! harmonics follow from the angle-addition recurrence
//! `cos((k+1) theta) = cos(k theta) cos(theta) - sin(k theta) sin(theta)`,
//! `sin((k+1) theta) = sin(k theta) cos(theta) + cos(k theta) sin(theta)`
//! (a rotation, so rounding errors grow only linearly in `k`: at most about
//! `3 k` ulps at harmonic `k`, checked in the tests up to `H = 32`). The
//! phase is accumulated tick by tick (`w dt`) with a compensated sum and
//! kept wrapped in `[0, 2 pi)`, so it stays within a few ulps of the exact
//! phase over arbitrarily long runs, also in `f32` (an accumulated time
//! would lose the 1 ms increments in `f32` after a few hours).
//!
//! # Control law (seed 002 eq. 20, DESIGN.md erratum 9)
//!
//! ```text
//! u = ( -W_F_hat^T q - a_1 e' - a_2 e'' + y_m''' - s / (2 rho^2) ) / (W_G_hat^T q)
//! ```
//!
//! `rho = 0.2` (seed 002). Eq. 20 as printed is garbled: it shows
//! `-a_1 e - a_2 e - p_21 e - p_22 e + y_m^3` over `W_C^T q_G`. With the
//! surface of eq. 19 and `y''' = f + g u`, the terms that make the sliding
//! dynamics come out are `-a_1 e' - a_2 e''` (they cancel
//! `s' - e''' = a_2 e'' + a_1 e'`) and the reference jerk `y_m'''` (printed
//! as a power); the `p_21`, `p_22` terms look like entries of the Riccati
//! matrix of the general H-infinity design (where `s = B^T P E`) and do not
//! belong to a law on the stated surface; `W_C` is `W_G`. This module
//! implements the corrected form above.
//!
//! The command sent to the valve is `u_n + u`, saturated to
//! `[u_min, u_max]` (the paper's inputs swing +-5 V around 5 V).
//!
//! # Error dynamics
//!
//! With `v = -a_1 e' - a_2 e'' + y_m''' - s/(2 rho^2)` the law reads
//! `g_hat u = v - f_hat`, and
//!
//! ```text
//! s' = e''' + a_2 e'' + a_1 e' = f + g u + d - y_m''' + a_2 e'' + a_1 e'
//!    = (f - f_hat) + (g - g_hat) u + d - s / (2 rho^2)
//!    = -W_F~^T q - W_G~^T q u + eps - s / (2 rho^2),
//! ```
//!
//! where `W~ = W_hat - W` and `eps = eps_f + eps_g u + d` lumps the
//! approximation errors and the disturbance. When the command saturates
//! (`u_a != u`), `s'` carries the extra `g_hat (u_a - u)` (and `g` multiplies
//! `u_a`), which counts as part of `eps`.
//!
//! # Adaptive laws from the Lyapunov function
//!
//! ```text
//! V  = s^2 / 2 + W_F~^T W_F~ / (2 eta_F) + W_G~^T W_G~ / (2 eta_G)
//! V' = s s' + W_F~^T W_F_hat' / eta_F + W_G~^T W_G_hat' / eta_G        (W constant)
//!    = -s^2 / (2 rho^2) + s eps
//!      + W_F~^T (W_F_hat' / eta_F - q s) + W_G~^T (W_G_hat' / eta_G - q s u).
//! ```
//!
//! The brackets vanish with
//!
//! ```text
//! W_F_hat' = eta_F q s,        W_G_hat' = eta_G q s u,
//! ```
//!
//! the adaptive laws (units: `eta_F` in 1/s^2, `eta_G` in 1/(s^2 V^2); `u`
//! is the command actually applied, relative to neutral). Then
//! `V' = -s^2 / (2 rho^2) + s eps`.
//!
//! # H-infinity tracking property
//!
//! From `(s / (2 rho) - rho eps)^2 >= 0`: `s eps <= s^2 / (4 rho^2) + rho^2 eps^2`, so
//!
//! ```text
//! V' <= -s^2 / (4 rho^2) + rho^2 eps^2.
//! ```
//!
//! Integrating over `[0, T]`:
//!
//! ```text
//! V(T) + 1/(4 rho^2) int_0^T s^2 dt  <=  V(0) + rho^2 int_0^T eps^2 dt,
//! ```
//!
//! and since `V(T) >= 0`, for every `T >= 0`
//!
//! ```text
//! int_0^T s^2 dt  <=  4 rho^2 V(0) + 4 rho^4 int_0^T eps^2 dt,
//! V(0) = s(0)^2/2 + |W_F~(0)|^2 / (2 eta_F) + |W_G~(0)|^2 / (2 eta_G).
//! ```
//!
//! The L2 gain from `eps` to `s` is at most `2 rho^2` (0.08 s for
//! `rho = 0.2`). It cannot be improved by another split of the cross term
//! (weighting it by `alpha` gives `rho^4 / (alpha (1 - alpha))`, smallest at
//! `alpha = 1/2`), and it equals the H-infinity norm of the nominal sliding
//! loop `s' = -s/(2 rho^2) + eps`. Through `E(p) = S(p) / (p^2 + a_2 p + a_1)`
//! the L2 gain from `s` to `e` (zero initial `e`, `e'`) is
//! `1 / (a_2 sqrt(a_1 - a_2^2/4)) = 0.0344 s^2` for `a_1 = 40`, `a_2 = 5`
//! (valid when `a_2^2 < 2 a_1`). The unit tests evaluate both sides of the
//! integrated inequality along simulated runs.
//!
//! # Bounded weights: projection and leakage
//!
//! The weights are adapted by the discrete projection law of
//! [`crate::adapt::Projection`] with the diagonal `Gamma = eta I`, inside a
//! box `Omega`: every `|W_F,j| <= w_f_max`, and the box of the gain guard
//! below for `W_G`. (For a diagonal `Gamma` that law's step is exactly the
//! Euler step clamped into the box; it is written out here in one fused
//! pass for speed, and a unit test checks it against `adapt::Projection`
//! step by step.) For any true `W` in `Omega` the projection satisfies
//! `W~^T (Proj(eta tau)/eta - tau) <= 0` (seed 001 eq. 15b), so it only
//! removes terms from `V'` and the bound above holds unchanged. The box is
//! the hard guarantee that the weights cannot drift without bound under
//! measurement noise over long runs.
//!
//! Noise does drift them: the feedback makes `u` oppose `s`, so
//! `W_G,0' = eta_G s u` is negative on average even when `s` is pure noise,
//! and `g_hat` creeps down (towards a higher loop gain) until the box stops
//! it. With 5 um of encoder noise at rest and the seed-002 preset,
//! `W_G,0` reaches its floor within the 5 simulated minutes of the test.
//! That is why the floor (`g_min`) is a gain at which the loop is still
//! well damped, not just a guard against division by zero.
//!
//! Optional leakage (sigma-modification, `leakage = sigma` [1/s], default 0):
//! `W_hat' = Proj(eta q s (u) - sigma (W_hat - W_hat(0)))`. It adds
//! `-(sigma/eta) W~^T (W_hat - W_0) <= -(sigma/(2 eta)) |W~|^2
//! + (sigma/(2 eta)) |W - W_0|^2` to `V'`, so
//!
//! ```text
//! int_0^T s^2 <= 4 rho^2 V(0) + 4 rho^4 int_0^T eps^2
//!               + 2 rho^2 sigma T (|W_F - W_F0|^2 / eta_F + |W_G - W_G0|^2 / eta_G),
//! ```
//!
//! a weaker tracking bound in exchange for weights that return towards their
//! initial values when `s` is only noise (`V` ultimately bounded even under
//! a persistent `eps`). It is a trade-off here, hence off by default: the
//! leakage that holds the noise drift of `W_G,0` to half (5/s) also forgets
//! what was learned about the path within a fraction of a second.
//!
//! # Gain guard: `g_hat >= g_min > 0` at all times
//!
//! Choice: the box for `W_G` is
//!
//! ```text
//! W_G,0 in [g_min + sqrt(2) H b_G, g_max],     W_G,cos_k, W_G,sin_k in [-b_G, b_G]
//! ```
//!
//! (`b_G = w_g_harmonic_max`). Since `|a cos + b sin| <= sqrt(a^2 + b^2)
//! <= sqrt(2) b_G`, every admissible `W_G` gives
//! `g_hat(t) >= W_G,0 - sqrt(2) H b_G >= g_min` for every `t`: the estimated
//! gain can neither vanish nor change sign, and the division is safe. Why
//! this and not the alternatives: the box is convex and fixed, so the
//! projection keeps eq. 15b and the H-infinity bound (provided the true `W_G`
//! lies in it, i.e. the true gain has a mean above `g_min + sqrt(2) H b_G`
//! and harmonics below `b_G`); a projection onto the half-space
//! `{W : W^T q(t) >= g_min}` moves with `t`, so an admissible estimate
//! leaves it a tick later and must jump, which breaks the Lyapunov argument;
//! a floor in the division alone lets the estimate itself cross zero, after
//! which the law no longer matches the derivation. The floor
//! `max(g_hat, g_min)` is kept as a last line against rounding of the
//! recurrence (a few ulps); [`FsbasmcDiagnostics::gain_guard`] reports when
//! the floor acts or the lower bound of `W_G,0` stops the adaptation.
//!
//! # Tuning for one pass: the gain under-estimate and the basis period
//!
//! Two consequences of the law that the tuning has to respect (measured on
//! pneu-sim's `vertical-poly` scenario, whose plant has a true gain of
//! 137-201 m/s^3/V):
//!
//! - **`W_G(0)` below the true gain is the stiff setting.** Every feedback
//!   term is divided by `g_hat`, so with `g_hat = g / r` the loop runs with
//!   `r` times the nominal gains: with `y''' = f + g u`,
//!   `s' = (f - r f_hat) + (r - 1)(y_m''' - a_1 e' - a_2 e'') - r s / (2 rho^2)`.
//!   The nominal loop (`r = 1`) has the sliding pole `1 / (2 rho^2) =
//!   12.5` 1/s and a static stiffness of only `a_1 / (2 rho^2) = 500`
//!   1/s^3 from a residual `f - f_hat` [m/s^3] to `e` \[m\]; seed 002's
//!   `W_G(0) = 20` (in m/s^3/V) with a plant gain near 150 gives `r` about
//!   7-8 and the stiffness that the adaptation of `W_F` then completes.
//!   Starting at the true gain is worse, not better (14.1 mm against
//!   2.28 mm there, the rest of the tuning unchanged). This module
//!   therefore does not try to make `g_hat` converge to `g`; `W_G` only
//!   moves slowly (the gradient law and its noise drift, see "Bounded
//!   weights").
//! - **The basis period sets how long a learned `f` is remembered.** With
//!   `H` harmonics the adaptation step `W' = eta q(t_0) s` changes
//!   `f_hat(t)` by `eta s K(t - t_0)` with the Dirichlet kernel
//!   `K(d) = 1 + 2 sum_k cos(k w d)`, whose main lobe ends at
//!   `d = period / (2H + 1)` and whose next lobe has the opposite sign.
//!   On a repeated path that is what lets `W_F` store a function of time;
//!   in a single pass it means that what was learned more than
//!   `period / (2H + 1)` ago stops helping (0.36 s for the preset's 4 s
//!   and `H = 5`; 1.1 s for 12 s). In `vertical-poly` (one 2 s move)
//!   periods of 4 / 8 / 12 / 20 s give 2.28 / 1.22 / 0.91 / 0.88 mm; the
//!   scenario uses 12 s. The preset keeps 4 s, the cycle of an up-and-down
//!   repetition of the 2 s move.
//! - The rate `eta_F` is limited by the lag in the loop: the derivative
//!   filter (`3 / w`, 3.2 ms at 150 Hz) plus the spool. With a 300 Hz
//!   filter `eta_F = 300` is well damped where 150 Hz rings.
//!
//! # Derivatives and reference
//!
//! `e` is the raw measured error (seed 002 measures position with a 0.1 um
//! encoder at 1 kHz, so `e` itself needs no filtering). `e'` and `e''` come
//! from [`crate::filter::StateVariableFilter`] (critically damped triple
//! pole at `filter.pole_hz`), selected by [`DerivativeSource`]:
//! - `Position`: the filter runs on `e`; `e' = e_f'`, `e'' = e_f''`.
//! - `PositionVelocity`: it runs on the velocity error `v - y_m'`;
//!   `e' = (v - y_m')_f`, `e'' = (v - y_m')_f'`.
//! - `Measured`: `e' = v - y_m'`, `e'' = a - y_m''` from measured velocity
//!   and acceleration (no filter; for plants with an acceleration estimate).
//!
//! Filtering the error rather than the position keeps the filter lag from
//! turning the reference's own derivatives into a spurious error. The
//! reference ([`FsbasmcReference`], e.g. from
//! [`crate::trajectory::Poly5`]) supplies `y_m`, `y_m'`, `y_m''`, `y_m'''`.
//!
//! # Discretisation and saturation
//!
//! Per tick of period `dt` (the time since the previous tick):
//! 1. the phase advances by `w dt` (it is 0 on the first good tick after
//!    construction or reset, i.e. `t = 0` there) and the basis is evaluated;
//! 2. the derivative filter takes the new sample; `s` is formed;
//! 3. `W_F` takes its Euler step with this `s`, **before** the law
//!    (semi-implicit Euler), and the law uses the adapted `f_hat`. The
//!    exchange between `s` and `W_F~` is lossless in continuous time (a
//!    rotation at `sqrt(eta_F (1 + H))` rad/s); explicit Euler on it gains
//!    the fraction `(omega dt)^2` of its energy per tick, the semi-implicit
//!    step does not. On the toy plant of the tests with `eps = 0` the energy
//!    balance `V(T) + int s^2/(2 rho^2) = V(0)` is off by 10 % at 1 kHz with
//!    explicit Euler, by 1.3 % with this step (and the residual shrinks in
//!    proportion to `dt`);
//! 4. the command is saturated and passed through the fault guard;
//! 5. `W_G` takes its Euler step with the command actually applied.
//!
//! Because the sampled law reacts to `s` one tick late, the discrete loop
//! satisfies the integrated H-infinity inequality up to a sampling term of
//! order `dt` (about `(s_{k+1} - s_k)^2 / 2` per tick); the final form
//! `int s^2 <= 4 rho^2 V(0) + 4 rho^4 int eps^2` holds with a wide margin
//! in the tests.
//!
//! Saturation: the command is clipped to `[u_min, u_max]` and
//! [`FaultFlags::SATURATED`] raised. By default the adaptation keeps
//! running with the clipped command (the paper's law; the saturation
//! deficit `g_hat (u_a - u)` then counts in `eps` and the bound holds
//! throughout). With `freeze_when_saturated` the adaptation pauses on
//! ticks whose law, evaluated with the previous weights, saturates (so that
//! `f_hat` does not absorb the deficit); the bound then holds over every
//! interval without such ticks. During the fault guard's recovery ramp the
//! adaptation runs with the ramped command that is applied.
//!
//! # Bad input (see [`crate::control::fault`])
//!
//! A tick with a non-finite or out-of-range measurement (position outside
//! `[pos_min, pos_max]`, `|v| > vel_max` when the velocity is used,
//! `|a| > acc_max` when the acceleration is used), a non-finite reference
//! or a zero, negative or non-finite `dt` runs no part of the law: the
//! phase, the filter and the weights stay as they are. The last command is
//! held, and from `fault.latch_after` bad ticks in a row the **safe command
//! is the valve neutral `u_n`** (spool centred: both chambers closed up to
//! leakage). Good ticks return through the guard's ramp. After a latched
//! fault the derivative filter restarts at the next good sample (its memory
//! is stale); before the latch it bridges the gap. A law that would
//! overflow (e.g. a finite reference 1e308 m away) is a bad tick too
//! ([`FaultFlags::NONFINITE_COMMAND`]) and changes no state either.
//!
//! Latching: `fault.latch_after` bad ticks in a row (default 3, i.e. 3 ms at
//! 1 kHz) latch the fault; the first good tick clears it.
//!
//! Units: SI (m, m/s, m/s^2, m/s^3, s), commands in V.

use crate::adapt::SVector;
use crate::control::fault::{period_ok, FaultConfig, FaultFlags, FaultGuard};
use crate::error::{
    bounds, finite, in_closed, non_negative, positive, ConfigError, ErrorKind, InSection,
};
use crate::filter::{StateVariableFilter, StateVariableFilterConfig};
use crate::num::At;
use crate::num::{clamp_or, Real};
use crate::trajectory::RefSample;

/// Where `e'` and `e''` come from (module docs, "Derivatives").
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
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
    /// Surface coefficient a_1 of `e` [1/s^2], > 0 (seed 002: 40).
    pub a1: T,
    /// Surface coefficient a_2 of `e'` [1/s], > 0 (seed 002: 5).
    pub a2: T,
    /// H-infinity attenuation level rho [s^(1/2)], > 0 (seed 002: 0.2); the
    /// robust term is `-s / (2 rho^2)`.
    pub rho: T,
    /// Period of the Fourier basis \[s\], > 0: `w = 2 pi / period`.
    pub period: T,
    /// Adaptation rate eta_F of `W_F` [1/s^2], >= 0 (0 freezes `W_F`).
    pub eta_f: T,
    /// Adaptation rate eta_G of `W_G` [1/(s^2 V^2)], >= 0 (0 freezes `W_G`).
    pub eta_g: T,
    /// Leakage sigma [1/s], >= 0: pulls the weights towards their initial
    /// values (0 = pure projection; module docs).
    pub leakage: T,
    /// Constant term of `W_F(0)` [m/s^3] (harmonics start at 0), in
    /// `[-w_f_max, w_f_max]` (seed 002: 0).
    pub w_f_initial: T,
    /// Bound on every component of `W_F` [m/s^3], >= 0, with
    /// `(2H + 1) w_f_max / g_min` below a quarter of the largest finite value
    /// (so the law cannot overflow).
    pub w_f_max: T,
    /// Constant term of `W_G(0)` [m/s^3/V] (harmonics start at 0), in
    /// `[g_min + sqrt(2) H w_g_harmonic_max, g_max]` (seed 002: 20000 in
    /// mm/s^3/V, i.e. 20; see [`FsbasmcConfig::seed002`]).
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
    /// saturates (module docs, "Discretisation and saturation").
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
    /// Seed 002 section 3.5 and 4 with this module's choices where the paper
    /// is silent.
    ///
    /// From the paper: `a_1 = 40`, `a_2 = 5`, `rho = 0.2`, `W_F(0) = 0`,
    /// `W_G(0) = [20000, 0, ...]` **read in mm/s^3/V**, i.e. 20 m/s^3/V here.
    /// The paper states no units; its lengths are in mm (200 mm path, 0.9 mm
    /// error), and only `W_G` depends on the length unit (`eta_F`, `eta_G`,
    /// `rho` do not). Taken literally in m/s^3/V, 20000 is about 100 times
    /// the gain of the seed-002 rig (about 180 m/s^3/V), and the loop starts
    /// with 1 % of its design bandwidth (in the unit-test rig the piston then
    /// barely moves: 191 mm error at the end of the path); read in mm it is
    /// about 9 times below the true gain, a fast but damped loop, the usual
    /// way of starting these laws.
    ///
    /// Choices (tuned on the unit-test rig, a DGC-25-500 class cylinder, 2 kg,
    /// MPYE-5-M5, 1 kHz, 0.1 um encoder; see the tests):
    /// - `period = 4 s`, twice the 2 s path: the basis then spans the move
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
    pub fn seed002() -> Self {
        Self {
            a1: T::of(40.0),
            a2: T::of(5.0),
            rho: T::of(0.2),
            period: T::of(4.0),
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
    /// `g_min + sqrt(2) h w_g_harmonic_max` (module docs, "Gain guard").
    pub fn w_g_floor(&self, h: usize) -> T {
        self.g_min + T::of(2.0).sqrt() * T::of(h as f64) * self.w_g_harmonic_max
    }

    /// Checks every field for a controller with `h` harmonics; the error
    /// names the field (`"filter.pole_hz"`, `"fault.latch_after"` for the
    /// nested ones).
    pub fn validate(&self, h: usize) -> Result<(), ConfigError> {
        positive("a1", self.a1)?;
        positive("a2", self.a2)?;
        positive("rho", self.rho)?;
        positive("rho", T::one() / (self.rho * self.rho))?;
        positive("period", self.period)?;
        positive("period", T::two_pi() / self.period)?;
        non_negative("eta_f", self.eta_f)?;
        non_negative("eta_g", self.eta_g)?;
        non_negative("leakage", self.leakage)?;
        non_negative("w_f_max", self.w_f_max)?;
        in_closed("w_f_initial", self.w_f_initial, -self.w_f_max, self.w_f_max)?;
        positive("g_min", self.g_min)?;
        // |f_hat / g_hat| <= (2H + 1) w_f_max / g_min must stay far from
        // overflow (a quarter of the largest finite value).
        let quarter = T::max_value().unwrap_or(T::of(f32::MAX as f64)) * T::of(0.25);
        let u_f_max = T::of((2 * h + 1) as f64) * self.w_f_max / self.g_min;
        if u_f_max.is_nan() || u_f_max > quarter {
            return Err(ConfigError::new("w_f_max", ErrorKind::OutOfRange));
        }
        non_negative("w_g_harmonic_max", self.w_g_harmonic_max)?;
        finite("g_max", self.g_max)?;
        let floor = finite("w_g_harmonic_max", self.w_g_floor(h))?;
        if self.g_max < floor {
            return Err(ConfigError::new("g_max", ErrorKind::OutOfRange));
        }
        in_closed("w_g_initial", self.w_g_initial, floor, self.g_max)?;
        self.filter.validate().in_section("filter")?;
        bounds("u_min", self.u_min, "u_max", self.u_max)?;
        in_closed("u_neutral", self.u_neutral, self.u_min, self.u_max)?;
        bounds("pos_min", self.pos_min, "pos_max", self.pos_max)?;
        positive("vel_max", self.vel_max)?;
        positive("acc_max", self.acc_max)?;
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
    /// The basis at phase `theta` \[rad\]: one `sin_cos`, then the
    /// angle-addition recurrence (module docs). Non-finite `theta` gives
    /// NaN entries.
    pub fn at(theta: T) -> Self {
        let (s1, c1) = theta.sin_cos();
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
/// diagonal `Gamma` its step (seed 001 eq. 14, then the clamp of the Euler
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
            omega: T::two_pi() / c.period,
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
        next.guard.set_config(c.fault)?;
        next.guard.set_safe_command([c.u_neutral])?;
        if c.derivatives != self.config.derivatives {
            next.svf_ready = false;
        }
        next.omega = T::two_pi() / c.period;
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
    pub fn update(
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

        // Law (seed 002 eq. 20, DESIGN.md erratum 9): the terms that do not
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
        // the adapted f_hat (module docs, "Discretisation").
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
        let g = self.guard.good_tick([c.u_neutral + u_sat], flags);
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
mod tests {
    extern crate std;
    use super::*;
    use crate::chamber::{Adiabatic, AdiabaticConfig, Cylinder, CylinderConfig};
    use crate::consts::{G, P_ATM, T_REF};
    use crate::error::ErrorKind;
    use crate::friction::{Piston, PistonConfig, Stribeck, StribeckConfig};
    use crate::trajectory::{Poly5, Poly5Config, Trajectory};
    use crate::valve::{DirectionalValve, ProportionalValveConfig, SpoolLag};
    use core::f64::consts::PI;
    use proptest::prelude::*;
    use std::println;

    type W5 = FourierWeights<f64, 5>;

    fn path() -> Poly5<f64> {
        Poly5::new(Poly5Config::seed002()).unwrap()
    }

    /// `W^T q` with the basis computed directly (2H transcendental calls).
    fn eval_direct<const H: usize>(w: &FourierWeights<f64, H>, theta: f64) -> f64 {
        let mut v = w.c0;
        for k in 0..H {
            let a = (k + 1) as f64 * theta;
            v += w.cos[k] * a.cos() + w.sin[k] * a.sin();
        }
        v
    }

    // -----------------------------------------------------------------------
    // A third-order test plant with known smooth f and g
    // -----------------------------------------------------------------------

    /// `y''' = f(t, y', y'') + g(t) u + d(t)` with
    /// `f = 30 + 40 sin(w t) - 15 cos(2 w t) - 20 y' - 3 y''`,
    /// `g = 150 + 20 cos(w t)`, `d = 0.5 sin(11 t)`, `w = 2 pi / 4 s`.
    /// The time parts of f and g lie exactly in the span of the basis; the
    /// state part and d do not (they are the `eps` of the H-infinity bound).
    /// `unmatched = false` drops both (then `eps = 0`).
    struct Toy {
        w: f64,
        unmatched: f64,
    }

    impl Toy {
        const PERIOD: f64 = 4.0;

        fn new(unmatched: bool) -> Self {
            Self {
                w: 2.0 * PI / Self::PERIOD,
                unmatched: if unmatched { 1.0 } else { 0.0 },
            }
        }
        fn f_time(&self, t: f64) -> f64 {
            30.0 + 40.0 * (self.w * t).sin() - 15.0 * (2.0 * self.w * t).cos()
        }
        fn f(&self, t: f64, x: &[f64; 3]) -> f64 {
            self.f_time(t) - self.unmatched * (20.0 * x[1] + 3.0 * x[2])
        }
        fn g(&self, t: f64) -> f64 {
            150.0 + 20.0 * (self.w * t).cos()
        }
        fn d(&self, t: f64) -> f64 {
            self.unmatched * 0.5 * (11.0 * t).sin()
        }
        fn deriv(&self, t: f64, x: &[f64; 3], u: f64) -> [f64; 3] {
            [x[1], x[2], self.f(t, x) + self.g(t) * u + self.d(t)]
        }
        /// One RK4 step of length `h` from `t` with `u` held.
        fn step(&self, t: f64, x: &mut [f64; 3], u: f64, h: f64) {
            let add = |a: &[f64; 3], k: &[f64; 3], c: f64| {
                [a[0] + c * k[0], a[1] + c * k[1], a[2] + c * k[2]]
            };
            let k1 = self.deriv(t, x, u);
            let k2 = self.deriv(t + h / 2.0, &add(x, &k1, h / 2.0), u);
            let k3 = self.deriv(t + h / 2.0, &add(x, &k2, h / 2.0), u);
            let k4 = self.deriv(t + h, &add(x, &k3, h), u);
            for i in 0..3 {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        /// The coefficients of the time parts (in the basis).
        fn w_f() -> W5 {
            let mut w = W5 {
                c0: 30.0,
                cos: SVector::zeros(),
                sin: SVector::zeros(),
            };
            w.sin[0] = 40.0;
            w.cos[1] = -15.0;
            w
        }
        fn w_g() -> W5 {
            let mut w = W5 {
                c0: 150.0,
                cos: SVector::zeros(),
                sin: SVector::zeros(),
            };
            w.cos[0] = 20.0;
            w
        }
    }

    /// Controller for the toy plant: the seed's surface and rho, neutral 0,
    /// wide limits (the law never saturates), exact measured derivatives.
    /// The true W_G = [150, 20, 0, ...] lies in the box (floor
    /// 5 + sqrt(2) 5 20 = 146.4).
    fn toy_config() -> FsbasmcConfig<f64> {
        FsbasmcConfig {
            period: Toy::PERIOD,
            eta_f: 200.0,
            eta_g: 100.0,
            w_f_max: 1000.0,
            w_g_initial: 200.0,
            g_min: 5.0,
            g_max: 1000.0,
            w_g_harmonic_max: 20.0,
            derivatives: DerivativeSource::Measured,
            u_neutral: 0.0,
            u_min: -1.0e4,
            u_max: 1.0e4,
            pos_min: -10.0,
            pos_max: 10.0,
            vel_max: 100.0,
            acc_max: 1.0e4,
            ..FsbasmcConfig::seed002()
        }
    }

    fn inside_box<const H: usize>(c: &Fsbasmc<f64, H>) -> bool {
        let cfg = c.config();
        let (f, g) = (c.weights_f(), c.weights_g());
        let fm = cfg.w_f_max;
        let gm = cfg.w_g_harmonic_max;
        f.c0.abs() <= fm
            && f.cos.iter().chain(f.sin.iter()).all(|x| x.abs() <= fm)
            && g.c0 >= cfg.w_g_floor(H)
            && g.c0 <= cfg.g_max
            && g.cos.iter().chain(g.sin.iter()).all(|x| x.abs() <= gm)
    }

    fn dist2(a: &W5, b: &W5) -> f64 {
        (a.c0 - b.c0).powi(2) + (a.cos - b.cos).norm_squared() + (a.sin - b.sin).norm_squared()
    }

    struct HinfRun {
        /// int_0^T s^2 dt.
        int_s2: f64,
        /// 4 rho^2 V(0) + 4 rho^4 int eps^2 dt.
        bound: f64,
        /// min over ticks of V(0) + rho^2 int eps^2 - V(t) - int s^2 / (4 rho^2).
        min_margin: f64,
        /// max over ticks of |V(t) + int s^2 / (2 rho^2) - V(0)| (the energy
        /// balance that holds with equality when eps = 0).
        max_balance: f64,
        v0: f64,
        /// max |s| over the run, over its last second, and max |eps| there.
        s_max: f64,
        s_tail: f64,
        eps_tail: f64,
        final_e: f64,
        min_g_used: f64,
    }

    /// Runs the toy plant for `t_end` on the seed-002 path with the controller
    /// at period `dt` and the plant in RK4 steps of 0.1 ms, and evaluates both
    /// sides of the integrated H-infinity inequality (module docs) with the
    /// comparison weights `Toy::w_f()`, `Toy::w_g()`.
    fn hinf_run(offset: f64, start_exact: bool, unmatched: bool, dt: f64, t_end: f64) -> HinfRun {
        let toy = Toy::new(unmatched);
        let cfg = toy_config();
        let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
        if start_exact {
            c.set_weights(&Toy::w_f(), &Toy::w_g());
        }
        let (wf, wg) = (Toy::w_f(), Toy::w_g());
        let (rho, a1, a2) = (cfg.rho, cfg.a1, cfg.a2);
        let traj = path();
        let sub = (dt / 1.0e-4).round() as usize;
        let h = dt / sub as f64;
        let mut x = [offset, 0.0, 0.0];
        let s_of = |t: f64, x: &[f64; 3]| {
            let r = traj.sample(t);
            (x[2] - r.acc) + a2 * (x[1] - r.vel) + a1 * (x[0] - r.pos)
        };
        let lyap = |c: &Fsbasmc<f64, 5>, s: f64| {
            s * s / 2.0
                + dist2(&c.weights_f(), &wf) / (2.0 * cfg.eta_f)
                + dist2(&c.weights_g(), &wg) / (2.0 * cfg.eta_g)
        };
        let v0 = lyap(&c, s_of(0.0, &x));
        let (mut int_s2, mut int_e2) = (0.0, 0.0);
        let mut run = HinfRun {
            int_s2: 0.0,
            bound: 0.0,
            min_margin: f64::INFINITY,
            max_balance: 0.0,
            v0,
            s_max: 0.0,
            s_tail: 0.0,
            eps_tail: 0.0,
            final_e: 0.0,
            min_g_used: f64::INFINITY,
        };
        let n = (t_end / dt).round() as usize;
        for k in 0..n {
            let t = k as f64 * dt;
            // V(t_k) with the weights at t_k.
            let v = lyap(&c, s_of(t, &x));
            let m = v0 + rho * rho * int_e2 - v - int_s2 / (4.0 * rho * rho);
            run.min_margin = run.min_margin.min(m);
            let r = traj.sample(t);
            let out = c.update(
                &FsbasmcMeasurement {
                    pos: x[0],
                    vel: x[1],
                    acc: x[2],
                },
                &r,
                dt,
            );
            run.max_balance = run
                .max_balance
                .max((v + int_s2 / (2.0 * rho * rho) - v0).abs());
            assert!(out.diag.flags.is_empty(), "{:?}", out.diag.flags);
            assert_eq!(out.diag.u_applied, out.diag.u_law);
            assert!(inside_box(&c));
            run.min_g_used = run.min_g_used.min(out.diag.g_hat);
            let u = out.command;
            for j in 0..sub {
                let tj = t + j as f64 * h;
                let theta = toy.w * tj;
                // The time part of f is represented exactly.
                assert!((toy.f_time(tj) - eval_direct(&wf, theta)).abs() < 1e-9);
                let eps = toy.f(tj, &x) - eval_direct(&wf, theta)
                    + (toy.g(tj) - eval_direct(&wg, theta)) * u
                    + toy.d(tj);
                let s = s_of(tj, &x);
                int_s2 += s * s * h;
                int_e2 += eps * eps * h;
                run.s_max = run.s_max.max(s.abs());
                if tj >= t_end - 1.0 {
                    run.s_tail = run.s_tail.max(s.abs());
                    run.eps_tail = run.eps_tail.max(eps.abs());
                }
                toy.step(tj, &mut x, u, h);
            }
        }
        run.int_s2 = int_s2;
        run.bound = 4.0 * rho * rho * v0 + 4.0 * rho.powi(4) * int_e2;
        run.final_e = x[0] - traj.sample(t_end).pos;
        run
    }

    /// The H-infinity tracking bound derived in the module docs holds along
    /// simulated runs of the 1 kHz law: in its final form
    /// `int s^2 <= 4 rho^2 V(0) + 4 rho^4 int eps^2`, and in the integrated
    /// form `V(T) + int s^2 / (4 rho^2) <= V(0) + rho^2 int eps^2` at every
    /// tick up to a sampling term. That term exists because the sampled
    /// adaptation reacts to `s_k`, one tick late, so a tick can gain about
    /// `(s_{k+1} - s_k)^2 / 2`; it is O(dt) and is checked to shrink when the
    /// loop runs 4 times faster. The sliding variable decays into a
    /// neighbourhood: from exact initial weights into the one the nominal
    /// loop gives (`2 rho^2 max |eps|`); from wrong initial weights to less
    /// than half its early peak within 12 s (the persistent `eps` keeps the
    /// weights from converging to the comparison values, so no sharper
    /// claim follows from the theory). Weights stay in their box and `g_hat`
    /// above `g_min` at every tick (asserted inside `hinf_run`).
    #[test]
    fn hinf_tracking_bound_holds_on_a_third_order_plant() {
        let rho = toy_config().rho;
        // (a) exact initial weights and a 5 mm initial error: V(0) = s(0)^2/2.
        // (b) the paper's kind of start: W_F = 0, W_G = [200, 0, ...].
        for (name, offset, exact) in [("exact start", 5.0e-3, true), ("wrong start", 0.0, false)] {
            let r = hinf_run(offset, exact, true, 1.0e-3, 4.0);
            let fast = hinf_run(offset, exact, true, 2.5e-4, 4.0);
            let long = hinf_run(offset, exact, true, 1.0e-3, 12.0);
            println!(
                "{name}: 4 s: int s^2 = {:.4e} <= bound {:.4e} (ratio {:.4}), V(0) = {:.4e}, \
                 min margin {:.3e} (1 kHz) {:.3e} (4 kHz), max |s| {:.4}, tail |s| {:.4} vs \
                 2 rho^2 tail |eps| {:.4}; 12 s: ratio {:.4}, tail |s| {:.4}, final e {:.3e} m; \
                 min g_hat {:.2}",
                r.int_s2,
                r.bound,
                r.int_s2 / r.bound,
                r.v0,
                r.min_margin,
                fast.min_margin,
                r.s_max,
                r.s_tail,
                2.0 * rho * rho * r.eps_tail,
                long.int_s2 / long.bound,
                long.s_tail,
                long.final_e,
                r.min_g_used.min(long.min_g_used)
            );
            for run in [&r, &long] {
                assert!(run.int_s2 <= run.bound, "{name}");
                assert!(
                    run.min_margin >= -1.0e-4 * run.v0,
                    "{name}: {}",
                    run.min_margin
                );
                assert!(run.min_g_used >= toy_config().g_min);
            }
            // The sampling term shrinks with the period (first order or better).
            assert!(
                fast.min_margin.min(0.0) >= 0.5 * r.min_margin.min(0.0),
                "{name}: {} vs {}",
                fast.min_margin,
                r.min_margin
            );
            if exact {
                assert!(r.s_tail <= 2.0 * rho * rho * r.eps_tail, "{name}");
            }
            assert!(long.s_tail <= 0.5 * r.s_max, "{name}");
            assert!(long.final_e.abs() < 1.0e-3, "{name}: {}", long.final_e);
        }
    }

    /// With `eps = 0` (f and g exactly in the span of the basis, no
    /// disturbance) the derivation gives `V' = -s^2 / (2 rho^2)` exactly: the
    /// adaptive laws cancel every cross term. Integrated, `V(T) + int s^2 /
    /// (2 rho^2) = V(0)` at every T, up to the sampling of the law, which
    /// shrinks with the period. Any other adaptive law (wrong sign, wrong
    /// regressor, missing u) leaves the cross terms and breaks the balance
    /// by far more.
    #[test]
    fn lyapunov_energy_balances_when_eps_is_zero() {
        for (offset, exact) in [(5.0e-3, true), (5.0e-3, false), (0.0, false)] {
            let r = hinf_run(offset, exact, false, 1.0e-3, 4.0);
            let fast = hinf_run(offset, exact, false, 2.5e-4, 4.0);
            println!(
                "offset {offset}, exact start {exact}: V(0) = {:.4e}, int s^2 = {:.3e}, \
                 max |V + int s^2/(2 rho^2) - V(0)| / V(0) = {:.2e} at 1 kHz, {:.2e} at 4 kHz",
                r.v0,
                r.int_s2,
                r.max_balance / r.v0,
                fast.max_balance / fast.v0,
            );
            assert!(r.max_balance <= 2.0e-2 * r.v0, "{}", r.max_balance / r.v0);
            assert!(fast.max_balance <= 0.5 * r.max_balance);
            // Something happened: s was not zero.
            assert!(r.int_s2 > 0.0);
        }
    }

    // -----------------------------------------------------------------------
    // Helpers shared by the remaining tests
    // -----------------------------------------------------------------------

    /// The same config in another float type.
    fn cfg_as<T: Real>(c: &FsbasmcConfig<f64>) -> FsbasmcConfig<T> {
        let t = T::of;
        FsbasmcConfig {
            a1: t(c.a1),
            a2: t(c.a2),
            rho: t(c.rho),
            period: t(c.period),
            eta_f: t(c.eta_f),
            eta_g: t(c.eta_g),
            leakage: t(c.leakage),
            w_f_initial: t(c.w_f_initial),
            w_f_max: t(c.w_f_max),
            w_g_initial: t(c.w_g_initial),
            g_min: t(c.g_min),
            g_max: t(c.g_max),
            w_g_harmonic_max: t(c.w_g_harmonic_max),
            freeze_when_saturated: c.freeze_when_saturated,
            derivatives: c.derivatives,
            filter: StateVariableFilterConfig {
                pole_hz: t(c.filter.pole_hz),
            },
            u_neutral: t(c.u_neutral),
            u_min: t(c.u_min),
            u_max: t(c.u_max),
            pos_min: t(c.pos_min),
            pos_max: t(c.pos_max),
            vel_max: t(c.vel_max),
            acc_max: t(c.acc_max),
            fault: c.fault,
        }
    }

    fn in_box<T: Real, const H: usize>(c: &Fsbasmc<T, H>) -> bool {
        let cfg = c.config();
        let (f, g) = (c.weights_f(), c.weights_g());
        let (fm, gm) = (cfg.w_f_max, cfg.w_g_harmonic_max);
        f.c0.abs() <= fm
            && f.cos.iter().chain(f.sin.iter()).all(|x| x.abs() <= fm)
            && g.c0 >= cfg.w_g_floor(H)
            && g.c0 <= cfg.g_max
            && g.cos.iter().chain(g.sin.iter()).all(|x| x.abs() <= gm)
    }

    fn meas(pos: f64, vel: f64, acc: f64) -> FsbasmcMeasurement<f64> {
        FsbasmcMeasurement { pos, vel, acc }
    }

    fn refs(pos: f64, vel: f64, acc: f64, jerk: f64) -> FsbasmcReference<f64> {
        RefSample {
            pos,
            vel,
            acc,
            jerk,
        }
    }

    /// Seed-002 config with measured derivatives (no filter state), used
    /// where a test needs two controllers to compute identical laws.
    fn measured_config() -> FsbasmcConfig<f64> {
        FsbasmcConfig {
            derivatives: DerivativeSource::Measured,
            ..FsbasmcConfig::seed002()
        }
    }

    /// Drives `c` with a fixed offset from a moving reference for `n` ticks.
    fn warm_up(c: &mut Fsbasmc<f64, 5>, n: usize) -> FsbasmcOutput<f64> {
        let traj = path();
        let mut out = None;
        for k in 0..n {
            let r = traj.sample(0.5 + k as f64 * 1.0e-3);
            out = Some(c.update(
                &meas(r.pos + 1.0e-3, r.vel + 0.01, r.acc - 0.05),
                &r,
                1.0e-3,
            ));
        }
        out.unwrap()
    }

    // -----------------------------------------------------------------------
    // Configuration
    // -----------------------------------------------------------------------

    #[test]
    fn config_validation_names_the_field() {
        let ok = FsbasmcConfig::<f64>::seed002();
        assert!(Fsbasmc::<f64, 5>::new(ok).is_ok());
        let err = |c: FsbasmcConfig<f64>| Fsbasmc::<f64, 5>::new(c).unwrap_err();
        let cases: [(FsbasmcConfig<f64>, &str, ErrorKind); 14] = [
            (
                FsbasmcConfig { a1: 0.0, ..ok },
                "a1",
                ErrorKind::NotPositive,
            ),
            (
                FsbasmcConfig { a2: -1.0, ..ok },
                "a2",
                ErrorKind::NotPositive,
            ),
            (
                FsbasmcConfig {
                    rho: f64::NAN,
                    ..ok
                },
                "rho",
                ErrorKind::NotFinite,
            ),
            (
                FsbasmcConfig { rho: 1e-200, ..ok },
                "rho",
                ErrorKind::NotFinite,
            ),
            (
                FsbasmcConfig { period: 0.0, ..ok },
                "period",
                ErrorKind::NotPositive,
            ),
            (
                FsbasmcConfig { eta_f: -1.0, ..ok },
                "eta_f",
                ErrorKind::Negative,
            ),
            (
                FsbasmcConfig {
                    leakage: f64::INFINITY,
                    ..ok
                },
                "leakage",
                ErrorKind::NotFinite,
            ),
            (
                FsbasmcConfig {
                    w_f_initial: 2.0e4,
                    ..ok
                },
                "w_f_initial",
                ErrorKind::OutOfRange,
            ),
            (
                FsbasmcConfig { g_min: 0.0, ..ok },
                "g_min",
                ErrorKind::NotPositive,
            ),
            // 15 + sqrt(2) 5 0.5 = 18.54 > 18.
            (
                FsbasmcConfig {
                    w_g_initial: 18.0,
                    ..ok
                },
                "w_g_initial",
                ErrorKind::OutOfRange,
            ),
            (
                FsbasmcConfig {
                    g_max: 18.0,
                    w_g_initial: 18.0,
                    ..ok
                },
                "g_max",
                ErrorKind::OutOfRange,
            ),
            (
                FsbasmcConfig {
                    u_neutral: 11.0,
                    ..ok
                },
                "u_neutral",
                ErrorKind::OutOfRange,
            ),
            (
                FsbasmcConfig { vel_max: 0.0, ..ok },
                "vel_max",
                ErrorKind::NotPositive,
            ),
            // (2H + 1) w_f_max / g_min would leave no headroom below overflow.
            (
                FsbasmcConfig {
                    w_f_max: 1.0e308,
                    ..ok
                },
                "w_f_max",
                ErrorKind::OutOfRange,
            ),
        ];
        for (c, field, kind) in cases {
            assert_eq!(err(c), ConfigError::new(field, kind), "{field}");
        }
        let e = err(FsbasmcConfig {
            filter: StateVariableFilterConfig { pole_hz: -1.0 },
            ..ok
        });
        assert!(e.is_at("filter.pole_hz"), "{e}");
        let e = err(FsbasmcConfig {
            fault: FaultConfig {
                latch_after: 0,
                recovery_ticks: 1,
            },
            ..ok
        });
        assert_eq!(e.field, "fault.latch_after");
        let e = err(FsbasmcConfig { u_min: 11.0, ..ok });
        assert_eq!(e, ConfigError::new("u_min", ErrorKind::BoundsReversed));
        // The floor depends on H: with no harmonics 18 is admissible.
        assert!(Fsbasmc::<f64, 0>::new(FsbasmcConfig {
            w_g_initial: 18.0,
            ..ok
        })
        .is_ok());
    }

    /// The preset carries the paper's surface, rho and initial weights
    /// (W_G(0) = 20000 mm/s^3/V = 20 m/s^3/V).
    #[test]
    fn seed002_preset_starts_from_the_papers_weights() {
        let c = Fsbasmc::<f64, 5>::new(FsbasmcConfig::seed002()).unwrap();
        let cfg = c.config();
        assert_eq!((cfg.a1, cfg.a2, cfg.rho), (40.0, 5.0, 0.2));
        let (f, g) = (c.weights_f(), c.weights_g());
        assert_eq!(f.norm(), 0.0);
        assert_eq!(g.c0, 20.0);
        assert_eq!(g.cos.norm() + g.sin.norm(), 0.0);
        assert_eq!(c.phase(), 0.0);
        assert_eq!(c.fault_guard().last_command(), [cfg.u_neutral]);
    }

    // -----------------------------------------------------------------------
    // Basis, phase, law and adaptation step
    // -----------------------------------------------------------------------

    /// The angle-addition recurrence against 2H direct calls: the error of
    /// harmonic k stays within a few ulps times k (f64, H = 32) and within
    /// the same in f32 (H = 16, against f64 references).
    #[test]
    fn recurrence_matches_direct_harmonics() {
        let mut worst64 = 0.0f64;
        let mut worst32 = 0.0f64;
        for i in 0..4000 {
            let theta = i as f64 * (2.0 * PI / 4000.0) + 1.0e-3;
            let b = FourierBasis::<f64, 32>::at(theta);
            for k in 0..32 {
                let a = (k + 1) as f64 * theta;
                let err = (b.cos[k] - a.cos()).abs().max((b.sin[k] - a.sin()).abs());
                worst64 = worst64.max(err / ((k + 1) as f64 * f64::EPSILON));
            }
            let b32 = FourierBasis::<f32, 16>::at(theta as f32);
            let t32 = (theta as f32) as f64;
            for k in 0..16 {
                let a = (k + 1) as f64 * t32;
                let err = (b32.cos[k] as f64 - a.cos())
                    .abs()
                    .max((b32.sin[k] as f64 - a.sin()).abs());
                worst32 = worst32.max(err / ((k + 1) as f64 * f32::EPSILON as f64));
            }
        }
        println!("recurrence error: f64 {worst64:.2} k eps, f32 {worst32:.2} k eps");
        assert!(worst64 <= 6.0, "{worst64}");
        assert!(worst32 <= 6.0, "{worst32}");
        let w = FourierWeights::<f64, 3> {
            c0: 1.0,
            cos: SVector::from([0.5, -0.25, 2.0]),
            sin: SVector::from([1.5, 0.75, -1.0]),
        };
        let theta = 2.3;
        assert!((w.eval(&FourierBasis::at(theta)) - eval_direct(&w, theta)).abs() < 1e-14);
        assert!(FourierBasis::<f64, 2>::at(f64::NAN).cos[1].is_nan());
    }

    /// The phase advances by w dt per good tick from 0 at the first tick,
    /// stays in [0, 2 pi) and within a few ulps of the exact phase over a
    /// million ticks (compensated sum), in f64 and f32; huge finite periods
    /// keep it in range, a period whose phase step overflows is a bad
    /// period.
    #[test]
    fn phase_is_wrapped_and_accurate() {
        let mut c = Fsbasmc::<f64, 5>::new(FsbasmcConfig::seed002()).unwrap();
        let step = c.omega * 1.0e-3;
        let n = 1_000_000u64;
        for _ in 0..n {
            (c.phase, c.phase_comp) = c.advance(step);
            assert!(c.phase >= 0.0 && c.phase < 2.0 * PI);
        }
        // Distance on the circle (0 and 2 pi are the same phase).
        let circ = |a: f64, b: f64| {
            let d = (a - b).rem_euclid(2.0 * PI);
            d.min(2.0 * PI - d)
        };
        let exact = (n as f64 * step).rem_euclid(2.0 * PI);
        println!(
            "f64 phase error after 1e6 ticks: {:.2e} rad",
            circ(c.phase, exact)
        );
        assert!(circ(c.phase, exact) < 1.0e-13);
        let mut c32 = Fsbasmc::<f32, 5>::new(cfg_as(&FsbasmcConfig::seed002())).unwrap();
        let step32 = c32.omega * 1.0e-3;
        for _ in 0..n {
            (c32.phase, c32.phase_comp) = c32.advance(step32);
            assert!(c32.phase >= 0.0 && c32.phase < 2.0 * core::f32::consts::PI);
        }
        // One turn is the f32 value of 2 pi (a 1.7e-7 rad shorter cycle).
        let tau32 = core::f32::consts::TAU as f64;
        let exact32 = (n as f64 * step32 as f64).rem_euclid(tau32);
        println!(
            "f32 phase error after 1e6 ticks: {:.2e} rad",
            circ(c32.phase as f64, exact32)
        );
        assert!(circ(c32.phase as f64, exact32) < 2.0e-6);
        // Through update: first tick at phase 0, then + w dt.
        let mut c = Fsbasmc::<f64, 5>::new(measured_config()).unwrap();
        let r = refs(0.1, 0.0, 0.0, 0.0);
        assert_eq!(c.update(&meas(0.1, 0.0, 0.0), &r, 1.0e-3).diag.phase, 0.0);
        let p = c.update(&meas(0.1, 0.0, 0.0), &r, 1.0e-3).diag.phase;
        assert!((p - c.omega * 1.0e-3).abs() < 1e-15);
        let huge = c.update(&meas(0.1, 0.0, 0.0), &r, 1.0e300);
        assert!(huge.diag.flags.is_empty());
        assert!(c.phase() >= 0.0 && c.phase() < 2.0 * PI);
        let overflow = c.update(&meas(0.1, 0.0, 0.0), &r, f64::MAX);
        assert!(overflow.diag.flags.contains(FaultFlags::BAD_PERIOD));
    }

    /// One tick recomputed from the documented formulas: the sliding
    /// variable, each term of eq. 20 (with the W_F adapted first), and the
    /// Euler steps `W_F += dt eta_F q s`, `W_G += dt eta_G q s u`.
    #[test]
    fn law_and_adaptation_step_match_the_formulas() {
        let cfg = toy_config();
        let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
        let wf = W5 {
            c0: 3.0,
            cos: SVector::from([1.0, -2.0, 0.5, 0.25, -0.125]),
            sin: SVector::from([-1.5, 0.75, 2.0, -0.5, 1.0]),
        };
        let wg = W5 {
            c0: 170.0,
            cos: SVector::from([3.0, -1.0, 0.5, 2.0, -4.0]),
            sin: SVector::from([1.0, 2.0, -3.0, 0.5, 1.5]),
        };
        c.set_weights(&wf, &wg);
        assert_eq!(c.weights_f(), wf);
        assert_eq!(c.weights_g(), wg);
        // Zero error leaves the weights alone (s = 0) and moves the phase.
        let dt = 1.0e-3;
        let rest = refs(0.1, 0.05, 0.3, 1.5);
        for _ in 0..137 {
            c.update(&meas(0.1, 0.05, 0.3), &rest, dt);
        }
        assert_eq!(c.weights_f(), wf);
        assert_eq!(c.weights_g(), wg);
        let (e, ed, edd) = (2.0e-3, 0.01, -0.2);
        let out = c.update(&meas(0.1 + e, 0.05 + ed, 0.3 + edd), &rest, dt);
        let d = out.diag;
        let theta = (137.0 * c.omega * dt).rem_euclid(2.0 * PI);
        assert!((d.phase - theta).abs() < 1e-12);
        let s = edd + cfg.a2 * ed + cfg.a1 * e;
        assert!((d.s - s).abs() < 1e-12 && (d.e - e).abs() < 1e-15);
        assert!((d.e_dot - ed).abs() < 1e-15 && (d.e_ddot - edd).abs() < 1e-15);
        // q directly.
        let q = |k: usize, sin: bool| {
            let a = (k + 1) as f64 * theta;
            if sin {
                a.sin()
            } else {
                a.cos()
            }
        };
        let wf_new = c.weights_f();
        assert!((wf_new.c0 - (wf.c0 + dt * cfg.eta_f * s)).abs() < 1e-12);
        for k in 0..5 {
            assert!((wf_new.cos[k] - (wf.cos[k] + dt * cfg.eta_f * q(k, false) * s)).abs() < 1e-12);
            assert!((wf_new.sin[k] - (wf.sin[k] + dt * cfg.eta_f * q(k, true) * s)).abs() < 1e-12);
        }
        let f_hat = eval_direct(&wf_new, theta);
        let g_hat = eval_direct(&wg, theta);
        assert!((d.f_hat - f_hat).abs() < 1e-10 && (d.g_hat - g_hat).abs() < 1e-10);
        assert_eq!(d.g_used, d.g_hat);
        let k = 1.0 / (2.0 * cfg.rho * cfg.rho);
        let terms = [
            (d.u_f, -f_hat / g_hat),
            (d.u_e_dot, -cfg.a1 * ed / g_hat),
            (d.u_e_ddot, -cfg.a2 * edd / g_hat),
            (d.u_jerk, rest.jerk / g_hat),
            (d.u_robust, -s * k / g_hat),
        ];
        for (got, want) in terms {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
        let u = (-f_hat - cfg.a1 * ed - cfg.a2 * edd + rest.jerk - s * k) / g_hat;
        assert!((d.u_law - u).abs() < 1e-12);
        assert_eq!(d.u_applied, d.u_law);
        assert_eq!(out.command, cfg.u_neutral + d.u_law);
        let wg_new = c.weights_g();
        let ds = dt * cfg.eta_g * s * d.u_applied;
        assert!((wg_new.c0 - (wg.c0 + ds)).abs() < 1e-12);
        for k in 0..5 {
            assert!((wg_new.cos[k] - (wg.cos[k] + ds * q(k, false))).abs() < 1e-12);
            assert!((wg_new.sin[k] - (wg.sin[k] + ds * q(k, true))).abs() < 1e-12);
        }
        assert!((d.w_f_norm - wf_new.norm()).abs() < 1e-12);
        assert!((d.w_g_norm - wg_new.norm()).abs() < 1e-12);
        assert!(!d.gain_guard && !d.w_f_projection && !d.w_g_projection && !d.adaptation_frozen);
    }

    /// The fused adaptation step is `adapt::Projection`'s discrete law with
    /// `Gamma = eta I` and `tau = q k - (sigma / eta) (W - W_0)`: both are
    /// run side by side on a pseudo-random sequence that also drives
    /// components into their bounds and back; estimates agree to rounding,
    /// and the bound flags agree.
    #[test]
    fn adaptation_step_equals_adapt_projection() {
        use crate::adapt::{Projection, ProjectionConfig};
        const H: usize = 4;
        let (eta, sigma, dt) = (50.0, 0.7, 1.0e-3);
        let (lo, hi, hm, init) = (2.0, 9.0, 0.3, 4.0);
        let mut w = Weights::<f64, H>::new((lo, hi), hm, init);
        let mut p0 =
            Projection::new(ProjectionConfig::diagonal([eta], [lo], [hi], [init])).unwrap();
        let hcfg = ProjectionConfig::diagonal([eta; H], [-hm; H], [hm; H], [0.0; H]);
        let (mut pc, mut ps) = (
            Projection::new(hcfg).unwrap(),
            Projection::new(hcfg).unwrap(),
        );
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let (mut flagged, mut pushed) = (0, 0);
        for i in 0..20_000 {
            let basis = FourierBasis::<f64, H>::at(3.0 * rnd() + 3.0);
            // Long pushes in one direction alternate with noise.
            let k = match (i / 1000) % 4 {
                0 | 2 => 2.0 * rnd(),
                1 => 20.0 + rnd(),
                _ => -20.0 + rnd(),
            };
            let step = w.adapt(&basis, eta, k, sigma, dt);
            let leak = sigma / eta;
            let t0 = p0.update(&SVector::from([k - leak * (p0.estimate()[0] - init)]), dt);
            let tc = pc.update(&(basis.cos * k - pc.estimate() * leak), dt);
            let ts = ps.update(&(basis.sin * k - ps.estimate() * leak), dt);
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + b.abs());
            assert!(
                close(w.w.c0, p0.estimate()[0]),
                "{i}: {} vs {}",
                w.w.c0,
                p0.estimate()[0]
            );
            for j in 0..H {
                assert!(close(w.w.cos[j], pc.estimate()[j]), "{i} cos {j}");
                assert!(close(w.w.sin[j], ps.estimate()[j]), "{i} sin {j}");
            }
            let any = t0.active[0] || tc.active.iter().chain(ts.active.iter()).any(|&a| a);
            assert_eq!(step.any_active, any, "{i}");
            flagged += step.any_active as usize;
            pushed += step.c0_active_low as usize;
            // Resynchronise rounding so the comparison stays step by step.
            p0.set_estimate(&SVector::from([w.w.c0]));
            pc.set_estimate(&w.w.cos);
            ps.set_estimate(&w.w.sin);
        }
        println!("bounds acted on {flagged} of 20000 steps ({pushed} at the lower bound of c0)");
        assert!(flagged > 2000 && flagged < 18_000 && pushed > 100);
    }

    /// With s = 0 the leakage alone acts: `W - W_0` shrinks by exactly
    /// `1 - sigma dt` per tick (W_0 = the initial weights).
    #[test]
    fn leakage_pulls_the_weights_back_geometrically() {
        let sigma = 2.0;
        let cfg = FsbasmcConfig {
            leakage: sigma,
            ..toy_config()
        };
        let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
        let mut wf = Toy::w_f();
        wf.cos[4] = -7.0;
        let wg = Toy::w_g();
        c.set_weights(&wf, &wg);
        let dt = 1.0e-3;
        let r = refs(0.1, 0.0, 0.0, 0.0);
        let n = 500;
        for _ in 0..n {
            let out = c.update(&meas(0.1, 0.0, 0.0), &r, dt);
            assert_eq!(out.diag.s, 0.0);
        }
        let a = (1.0 - sigma * dt).powi(n);
        let (f, g) = (c.weights_f(), c.weights_g());
        assert!((f.c0 - a * wf.c0).abs() < 1e-9);
        assert!((f.sin[0] - a * wf.sin[0]).abs() < 1e-9);
        assert!((f.cos[4] - a * wf.cos[4]).abs() < 1e-9);
        assert!((g.c0 - (cfg.w_g_initial + a * (wg.c0 - cfg.w_g_initial))).abs() < 1e-9);
        assert!((g.cos[0] - a * wg.cos[0]).abs() < 1e-9);
    }

    /// The gain guard: an aggressive W_G adaptation that drives g_hat down
    /// stops at the box, g_hat never goes below g_min, and the flag says
    /// so; weights set far outside are clamped into the box.
    #[test]
    fn gain_guard_keeps_g_hat_above_g_min() {
        let cfg = FsbasmcConfig {
            eta_g: 1.0e6,
            w_g_harmonic_max: 1.0,
            ..toy_config()
        };
        let floor = cfg.w_g_floor(5);
        let toy = Toy::new(true);
        let traj = path();
        let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
        let mut x = [0.0, 0.0, 0.0];
        let (dt, sub) = (1.0e-3, 10);
        let (mut guard_ticks, mut min_g) = (0, f64::INFINITY);
        for k in 0..4000 {
            let t = k as f64 * dt;
            let out = c.update(&meas(x[0], x[1], x[2]), &traj.sample(t), dt);
            assert!(out.diag.g_hat >= cfg.g_min - 1e-9, "{}", out.diag.g_hat);
            assert!(out.diag.g_used >= cfg.g_min);
            assert!(in_box(&c));
            min_g = min_g.min(out.diag.g_hat);
            if out.diag.gain_guard {
                guard_ticks += 1;
                assert!(c.weights_g().c0 <= floor);
            }
            for j in 0..sub {
                toy.step(
                    t + j as f64 * dt / sub as f64,
                    &mut x,
                    out.command,
                    dt / sub as f64,
                );
            }
        }
        println!("gain guard active on {guard_ticks} ticks, min g_hat {min_g:.3} (floor of W_G,0 {floor:.3})");
        assert!(guard_ticks > 0);
        let mut low = c.weights_g();
        low.c0 = -1.0e9;
        low.cos[0] = 1.0e9;
        c.set_weights(&c.weights_f(), &low);
        assert_eq!(c.weights_g().c0, floor);
        assert_eq!(c.weights_g().cos[0], cfg.w_g_harmonic_max);
    }

    /// Saturation: the command is clipped to the valve range and flagged;
    /// with `freeze_when_saturated` the weights do not move on such ticks,
    /// without it they do.
    #[test]
    fn saturation_is_clipped_and_optionally_freezes_the_adaptation() {
        for freeze in [true, false] {
            let cfg = FsbasmcConfig {
                freeze_when_saturated: freeze,
                ..measured_config()
            };
            let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
            let before = (c.weights_f(), c.weights_g());
            // 40 cm below the reference and falling: the law asks for far
            // more than +5 V.
            let out = c.update(&meas(0.05, -0.5, 0.0), &refs(0.45, 0.0, 0.0, 0.0), 1.0e-3);
            assert!(out.diag.u_law > 5.0);
            assert_eq!(out.command, cfg.u_max);
            assert_eq!(out.diag.u_applied, cfg.u_max - cfg.u_neutral);
            assert!(out.diag.flags.contains(FaultFlags::SATURATED));
            assert_eq!(out.diag.adaptation_frozen, freeze);
            assert_eq!((c.weights_f(), c.weights_g()) == before, freeze);
        }
    }

    // -----------------------------------------------------------------------
    // Faults, retuning, reset
    // -----------------------------------------------------------------------

    /// Bad ticks (NaN, inf, out of range, dt = 0 / NaN / negative / inf)
    /// change no state, hold the last command, latch to the neutral valve on
    /// the third in a row, and the command ramps back to the law without a
    /// jump.
    #[test]
    fn bad_ticks_change_no_state_and_recover_without_a_jump() {
        let cfg = measured_config();
        let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
        let last = warm_up(&mut c, 40).command;
        assert!((last - cfg.u_neutral).abs() > 0.05, "{last}");
        let snap = c;
        let r = refs(0.2, 0.1, 0.0, 0.0);
        let good = meas(0.201, 0.1, 0.0);
        let nan = f64::NAN;
        let bad: [(
            FsbasmcMeasurement<f64>,
            FsbasmcReference<f64>,
            f64,
            FaultFlags,
        ); 10] = [
            (meas(nan, 0.1, 0.0), r, 1e-3, FaultFlags::BAD_MEASUREMENT),
            (good, r, 0.0, FaultFlags::BAD_PERIOD),
            (good, r, nan, FaultFlags::BAD_PERIOD),
            (good, r, -1e-3, FaultFlags::BAD_PERIOD),
            (good, r, f64::INFINITY, FaultFlags::BAD_PERIOD),
            (meas(0.9, 0.1, 0.0), r, 1e-3, FaultFlags::BAD_MEASUREMENT),
            (meas(0.2, nan, 0.0), r, 1e-3, FaultFlags::BAD_MEASUREMENT),
            (
                meas(0.2, 0.1, f64::INFINITY),
                r,
                1e-3,
                FaultFlags::BAD_MEASUREMENT,
            ),
            (
                meas(0.2, 0.1, 0.0),
                refs(0.2, 0.1, 0.0, nan),
                1e-3,
                FaultFlags::BAD_REFERENCE,
            ),
            (
                meas(0.2, 0.1, 0.0),
                refs(f64::INFINITY, 0.1, 0.0, 0.0),
                1e-3,
                FaultFlags::BAD_REFERENCE,
            ),
        ];
        for (i, (m, rr, dt, cause)) in bad.iter().enumerate() {
            let out = c.update(m, rr, *dt);
            assert!(
                out.diag.flags.contains(FaultFlags::BAD_INPUT | *cause),
                "{i}"
            );
            if i < 2 {
                assert_eq!(out.command, last, "{i}");
                assert!(!out.diag.flags.contains(FaultFlags::LATCHED));
            } else {
                assert_eq!(out.command, cfg.u_neutral, "{i}");
                assert!(out.diag.flags.contains(FaultFlags::LATCHED));
            }
            assert_eq!(out.diag.u_law, 0.0);
            assert_eq!(c.weights_f(), snap.weights_f());
            assert_eq!(c.weights_g(), snap.weights_g());
            assert_eq!(c.phase(), snap.phase());
            assert_eq!(c.svf, snap.svf);
        }
        // A finite reference so far away that the law overflows: a bad tick
        // (NONFINITE_COMMAND) that changes no state either.
        let huge = c.update(&good, &refs(1.0e308, 0.1, 0.0, 0.0), 1e-3);
        assert!(huge
            .diag
            .flags
            .contains(FaultFlags::BAD_INPUT | FaultFlags::NONFINITE_COMMAND));
        assert_eq!(huge.command, cfg.u_neutral);
        assert_eq!(
            (c.svf, c.phase(), c.weights_f()),
            (snap.svf, snap.phase(), snap.weights_f())
        );
        // Recovery: the first good tick computes the same law as a
        // controller that never saw the fault; the command ramps from the
        // neutral to the law over `recovery_ticks` ticks (FaultGuard: the
        // fraction k/n of the way), so it never jumps.
        let mut twin = snap;
        let want = twin.update(&good, &r, 1e-3);
        let n = cfg.fault.recovery_ticks as usize;
        let (lo, hi) = (cfg.u_min - cfg.u_neutral, cfg.u_max - cfg.u_neutral);
        let mut prev = cfg.u_neutral;
        for k in 1..=n + 1 {
            let out = c.update(&good, &r, 1e-3);
            if k == 1 {
                assert_eq!(out.diag.u_law, want.diag.u_law);
            }
            let law = out.diag.u_law.clamp(lo, hi);
            if k <= n {
                assert!(out.diag.flags.contains(FaultFlags::RECOVERING));
                let ramp = cfg.u_neutral + law * (k as f64 / n as f64);
                assert!(
                    (out.command - ramp).abs() < 1e-12,
                    "{k}: {} vs {ramp}",
                    out.command
                );
                assert!((out.command - prev).abs() <= 1.5 * hi / n as f64, "{k}");
            } else {
                assert!(!out.diag.flags.contains(FaultFlags::RECOVERING));
                assert_eq!(out.command, cfg.u_neutral + law);
            }
            prev = out.command;
        }
    }

    /// With the position filter, a single bad sample is bridged (the filter
    /// keeps its memory), while after a latched fault the filter restarts
    /// at the next good sample (zero derivative estimates).
    #[test]
    fn derivative_filter_restarts_only_after_a_latched_fault() {
        let cfg = FsbasmcConfig::<f64>::seed002();
        let traj = path();
        let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
        let mut k = 0;
        let mut tick = |c: &mut Fsbasmc<f64, 5>, bad: bool| {
            let t = 0.5 + k as f64 * 1e-3;
            k += 1;
            let r = traj.sample(t);
            // 1 mm/s slower than the path: e' = -1e-3 m/s.
            let y = r.pos - 1.0e-3 * t;
            c.update(
                &meas(if bad { f64::NAN } else { y }, f64::NAN, f64::NAN),
                &r,
                1e-3,
            )
        };
        let mut out = tick(&mut c, false);
        for _ in 0..300 {
            out = tick(&mut c, false);
        }
        assert!((out.diag.e_dot + 1.0e-3).abs() < 1e-5, "{}", out.diag.e_dot);
        tick(&mut c, true);
        let bridged = tick(&mut c, false);
        assert!(bridged.diag.e_dot < -0.5e-3, "{}", bridged.diag.e_dot);
        for _ in 0..3 {
            tick(&mut c, true);
        }
        assert!(c.fault_guard().is_latched());
        let restarted = tick(&mut c, false);
        assert_eq!((restarted.diag.e_dot, restarted.diag.e_ddot), (0.0, 0.0));
        // A law that overflows (a reference 1e308 m away) restores the filter
        // to its state before the sample.
        let before = c;
        let r = traj.sample(1.0);
        let out = c.update(
            &meas(r.pos, f64::NAN, f64::NAN),
            &refs(1.0e308, 0.0, 0.0, 0.0),
            1e-3,
        );
        assert!(out.diag.flags.contains(FaultFlags::NONFINITE_COMMAND));
        assert_eq!(c.svf, before.svf);
        assert_eq!(
            (c.phase(), c.weights_f(), c.weights_g()),
            (before.phase(), before.weights_f(), before.weights_g())
        );
    }

    /// set_config keeps weights, phase and filter: retuning rho changes the
    /// next command by exactly the change of the robust term; retuning
    /// eta_F by exactly the change of this tick's semi-implicit W_F step;
    /// an invalid config is refused and changes nothing; narrower boxes
    /// clamp the weights.
    #[test]
    fn retuning_is_bumpless() {
        let cfg = measured_config();
        let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
        warm_up(&mut c, 300);
        let (m, r, dt) = (meas(0.101, 0.02, 0.1), refs(0.1, 0.03, 0.0, 0.5), 1e-3);
        let mut base = c;
        let o0 = base.update(&m, &r, dt);
        // rho
        let mut b = c;
        b.set_config(FsbasmcConfig { rho: 0.3, ..cfg }).unwrap();
        assert_eq!(
            (b.weights_f(), b.weights_g(), b.phase()),
            (c.weights_f(), c.weights_g(), c.phase())
        );
        let o1 = b.update(&m, &r, dt);
        assert!((o1.diag.u_robust - o0.diag.u_robust * (0.04 / 0.09)).abs() < 1e-12);
        assert_eq!(
            (o1.diag.u_f, o1.diag.u_e_dot, o1.diag.u_jerk),
            (o0.diag.u_f, o0.diag.u_e_dot, o0.diag.u_jerk)
        );
        assert!(((o1.command - o0.command) - (o1.diag.u_robust - o0.diag.u_robust)).abs() < 1e-12);
        // eta_F: f_hat differs by dt (eta' - eta) |q|^2 s, |q|^2 = 1 + H.
        let mut b = c;
        b.set_config(FsbasmcConfig {
            eta_f: 2.0 * cfg.eta_f,
            ..cfg
        })
        .unwrap();
        let o2 = b.update(&m, &r, dt);
        let df = dt * cfg.eta_f * 6.0 * o0.diag.s;
        assert!(
            ((o2.diag.f_hat - o0.diag.f_hat) - df).abs() < 1e-9,
            "{} vs {df}",
            o2.diag.f_hat - o0.diag.f_hat
        );
        assert!(((o2.command - o0.command) + df / o0.diag.g_used).abs() < 1e-9);
        // Invalid: refused, nothing changes.
        let mut b = c;
        assert!(b
            .set_config(FsbasmcConfig { rho: -1.0, ..cfg })
            .unwrap_err()
            .is_at("rho"));
        assert_eq!(b.config(), c.config());
        assert_eq!(b.update(&m, &r, dt), o0);
        // Narrower boxes clamp.
        let mut b = c;
        let f_max = 0.5 * c.weights_f().c0.abs();
        b.set_config(FsbasmcConfig {
            w_f_max: f_max,
            ..cfg
        })
        .unwrap();
        assert_eq!(b.weights_f().c0.abs(), f_max);
    }

    /// reset returns to the state after construction.
    #[test]
    fn reset_returns_to_the_initial_state() {
        let cfg = FsbasmcConfig::<f64>::seed002();
        let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
        let fresh = c;
        warm_up(&mut c, 200);
        assert_ne!(c.weights_f(), fresh.weights_f());
        c.reset();
        assert_eq!(
            (c.weights_f(), c.weights_g(), c.phase()),
            (fresh.weights_f(), fresh.weights_g(), 0.0)
        );
        let mut f = fresh;
        let (m, r) = (meas(0.101, 0.0, 0.0), refs(0.1, 0.0, 0.0, 0.0));
        assert_eq!(c.update(&m, &r, 1e-3), f.update(&m, &r, 1e-3));
    }

    // -----------------------------------------------------------------------
    // Closed loops in f32 and f64
    // -----------------------------------------------------------------------

    /// The toy plant (f64) under a controller in `T` for 12 s (three basis
    /// periods): the seed-002 path, then rest. Returns the max |e| over the
    /// first period and over the last second.
    fn toy_loop<T: Real, const H: usize>(cfg: FsbasmcConfig<f64>) -> (f64, f64) {
        let toy = Toy::new(true);
        let traj = path();
        let mut c = Fsbasmc::<T, H>::new(cfg_as::<T>(&cfg)).unwrap();
        let (lo, hi) = (cfg.u_min, cfg.u_max);
        let mut x = [0.0, 0.0, 0.0];
        let (dt, sub) = (1.0e-3, 10);
        let (mut early, mut tail) = (0.0f64, 0.0f64);
        for k in 0..12_000 {
            let t = k as f64 * dt;
            let r = traj.sample(t);
            let out = c.update(
                &FsbasmcMeasurement {
                    pos: T::of(x[0]),
                    vel: T::of(x[1]),
                    acc: T::of(x[2]),
                },
                &RefSample {
                    pos: T::of(r.pos),
                    vel: T::of(r.vel),
                    acc: T::of(r.acc),
                    jerk: T::of(r.jerk),
                },
                T::of(dt),
            );
            let u = out.command.to_f64();
            assert!(u.is_finite() && u >= lo && u <= hi);
            assert!(out.diag.flags.is_empty(), "{:?}", out.diag.flags);
            assert!(in_box(&c));
            for j in 0..sub {
                toy.step(t + j as f64 * dt / sub as f64, &mut x, u, dt / sub as f64);
            }
            let e = (x[0] - r.pos).abs();
            if t < 4.0 {
                early = early.max(e);
            }
            if t >= 11.0 {
                tail = tail.max(e);
            }
        }
        (early, tail)
    }

    /// Both float types instantiate and regulate the toy plant with every
    /// derivative source (the filter sources see the plant's position, or
    /// position and velocity): the error of the last second is less than
    /// half that of the first period, and f32 follows f64 closely. H = 0
    /// (constant estimates only) works too.
    #[test]
    fn closed_loops_in_f32_and_f64() {
        for src in [
            DerivativeSource::Measured,
            DerivativeSource::PositionVelocity,
            DerivativeSource::Position,
        ] {
            let cfg = FsbasmcConfig {
                derivatives: src,
                ..toy_config()
            };
            let (e64, t64) = toy_loop::<f64, 5>(cfg);
            let (e32, t32) = toy_loop::<f32, 5>(cfg);
            println!(
                "{src:?}: max |e| first period / last second: f64 {:.3} / {:.3} mm, f32 {:.3} / {:.3} mm",
                e64 * 1e3,
                t64 * 1e3,
                e32 * 1e3,
                t32 * 1e3
            );
            assert!(t64 < 0.5 * e64 && t32 < 0.5 * e32, "{src:?}");
            assert!((t32 - t64).abs() < 0.2 * t64 + 1.0e-5, "{src:?}");
        }
        let cfg = FsbasmcConfig {
            w_g_initial: 200.0,
            ..toy_config()
        };
        let (e0, t0) = toy_loop::<f64, 0>(cfg);
        println!(
            "H = 0: max |e| first period {:.3} mm, last second {:.3} mm",
            e0 * 1e3,
            t0 * 1e3
        );
        assert!(t0 < e0);
    }

    // -----------------------------------------------------------------------
    // The vertical cylinder of seed 002
    // -----------------------------------------------------------------------

    /// Vertical rodless cylinder (DGC-25-500 class: 4.909e-4 m^2, 0.5 m
    /// stroke, 10 mm dead length) on an MPYE-5-M5 class 5/3 valve (0.4
    /// l/(s bar), 3 ms spool lag), 2 kg moving mass with gravity, Stribeck
    /// friction (Coulomb 25 N, static 35 N, Stribeck velocity 15 mm/s,
    /// viscous 50 N s/m), adiabatic chambers, 0.5 MPa gauge supply. All from
    /// pneu-core's models; RK4 at 20 kHz. State x (0 at the bottom end), v,
    /// p_a (lower chamber), p_b.
    struct Rig {
        cyl: Cylinder<f64>,
        gas: Adiabatic<f64>,
        piston: Piston<f64>,
        friction: Stribeck<f64>,
        valve: DirectionalValve<f64>,
        lag: SpoolLag<f64>,
        p_s: f64,
        x: [f64; 4],
    }

    impl Rig {
        /// Encoder zero (y = 0) at 150 mm from the bottom end.
        const X0: f64 = 0.15;
        const MASS: f64 = 2.0;

        fn new() -> Self {
            let cyl = Cylinder::new(CylinderConfig::dgpil_25_500()).unwrap();
            let area = cyl.config().area;
            let valve = DirectionalValve::new(ProportionalValveConfig::mpye_5_m5()).unwrap();
            let lag = valve.spool_lag();
            let p_b = 3.0e5;
            Self {
                cyl,
                gas: Adiabatic::new(AdiabaticConfig::air()).unwrap(),
                piston: Piston::new(PistonConfig::rodless(area, Self::MASS, G)).unwrap(),
                friction: Stribeck::new(StribeckConfig {
                    f_d: 25.0,
                    f_s: 35.0,
                    v_s: 0.015,
                    eta: 2.0e-3,
                    f_v: 50.0,
                })
                .unwrap(),
                valve,
                lag,
                p_s: 5.0e5 + P_ATM,
                // At rest with the pressure force balancing the weight.
                x: [Self::X0, 0.0, p_b + Self::MASS * G / area, p_b],
            }
        }

        fn deriv(&self, st: &[f64; 4], spool: f64) -> [f64; 4] {
            let [x, v, pa, pb] = *st;
            let vol = self.cyl.volumes(x, v);
            let q = self.valve.flows(spool, self.p_s, P_ATM, pa, pb, T_REF);
            let dpa =
                self.gas
                    .pressure_rate_net(pa, q.into_a(), T_REF, vol.volume_a, vol.volume_rate_a);
            let dpb =
                self.gas
                    .pressure_rate_net(pb, q.into_b(), T_REF, vol.volume_b, vol.volume_rate_b);
            let m = self.piston.motion(&self.friction, x, v, pa, pb, 0.0);
            // End stops: stiff springs outside the stroke.
            let l = self.cyl.config().stroke;
            let stop = if x < 0.0 {
                -1.0e6 * x - 2.0e3 * v
            } else if x > l {
                -1.0e6 * (x - l) - 2.0e3 * v
            } else {
                0.0
            };
            [v, m.acceleration + stop / Self::MASS, dpa, dpb]
        }

        /// Advances by `h` with the valve command `u` [V] held (spool lag
        /// exact, mechanics and pressures RK4).
        fn step(&mut self, u: f64, h: f64) {
            let spool = self.lag.step(u, h);
            let add = |a: &[f64; 4], k: &[f64; 4], c: f64| {
                [
                    a[0] + c * k[0],
                    a[1] + c * k[1],
                    a[2] + c * k[2],
                    a[3] + c * k[3],
                ]
            };
            let k1 = self.deriv(&self.x, spool);
            let k2 = self.deriv(&add(&self.x, &k1, h / 2.0), spool);
            let k3 = self.deriv(&add(&self.x, &k2, h / 2.0), spool);
            let k4 = self.deriv(&add(&self.x, &k3, h), spool);
            for i in 0..4 {
                self.x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }

        /// The encoder reading: 0.1 um resolution, zero at `X0`.
        fn encoder(&self) -> f64 {
            ((self.x[0] - Self::X0) / 1.0e-7).round() * 1.0e-7
        }
    }

    /// The seed-002 path (0 -> 200 mm in 2 s) once, or repeated up and down
    /// (period 4 s).
    fn rig_reference(t: f64, cycle: bool) -> RefSample<f64> {
        let traj = path();
        if !cycle {
            return traj.sample(t);
        }
        let tc = t.rem_euclid(4.0);
        if tc < 2.0 {
            traj.sample(tc)
        } else {
            let d = traj.sample(tc - 2.0);
            RefSample {
                pos: 0.2 - d.pos,
                vel: -d.vel,
                acc: -d.acc,
                jerk: -d.jerk,
            }
        }
    }

    struct RigRun {
        /// max |e| per 2 s segment [m].
        max_e: std::vec::Vec<f64>,
        saturated: usize,
        /// Mean |command change| per tick [V].
        mean_du: f64,
        min_g_used: f64,
    }

    /// The rig under a controller in `T` at 1 kHz for `t_end`, the encoder
    /// as the only measurement; asserts at every tick that the command is
    /// finite and inside the valve range, the weights inside their box and
    /// g_hat above g_min.
    fn run_rig<T: Real>(cfg: FsbasmcConfig<f64>, t_end: f64, cycle: bool) -> RigRun {
        let cfg = FsbasmcConfig {
            pos_min: -Rig::X0,
            pos_max: 0.5 - Rig::X0,
            ..cfg
        };
        let mut rig = Rig::new();
        let mut c = Fsbasmc::<T, 5>::new(cfg_as::<T>(&cfg)).unwrap();
        let (dt, sub) = (1.0e-3, 20);
        let n = (t_end / dt).round() as usize;
        let mut run = RigRun {
            max_e: std::vec![0.0; n.div_ceil(2000)],
            saturated: 0,
            mean_du: 0.0,
            min_g_used: f64::INFINITY,
        };
        let mut prev = cfg.u_neutral;
        for k in 0..n {
            let t = k as f64 * dt;
            let r = rig_reference(t, cycle);
            let out = c.update(
                &FsbasmcMeasurement {
                    pos: T::of(rig.encoder()),
                    vel: T::of(f64::NAN),
                    acc: T::of(f64::NAN),
                },
                &RefSample {
                    pos: T::of(r.pos),
                    vel: T::of(r.vel),
                    acc: T::of(r.acc),
                    jerk: T::of(r.jerk),
                },
                T::of(dt),
            );
            let u = out.command.to_f64();
            assert!(u.is_finite() && u >= cfg.u_min && u <= cfg.u_max, "{u}");
            assert!(
                !out.diag.flags.contains(FaultFlags::BAD_INPUT),
                "{:?}",
                out.diag.flags
            );
            assert!(in_box(&c));
            assert!(out.diag.g_used.to_f64() >= cfg.g_min);
            run.min_g_used = run.min_g_used.min(out.diag.g_used.to_f64());
            if out.diag.flags.contains(FaultFlags::SATURATED) {
                run.saturated += 1;
            }
            run.mean_du += (u - prev).abs() / n as f64;
            prev = u;
            let e = (rig.x[0] - Rig::X0 - r.pos).abs();
            run.max_e[k / 2000] = run.max_e[k / 2000].max(e);
            for _ in 0..sub {
                rig.step(u, dt / sub as f64);
            }
        }
        run
    }

    /// Seed 002 section 4: the 200 mm / 2 s path on the vertical cylinder
    /// with the seed-002 preset (only the position range moved to the
    /// encoder frame). The paper's experiment reached about 0.9 mm; this
    /// rig's figures are printed. Asserted bounds, about twice the measured
    /// values (2.2 mm moving, 1.2 mm at rest): 5 mm while moving (2.5 % of
    /// the path) and 3 mm in the second after it. They separate the
    /// adaptive law from what the same loop does without the Fourier
    /// estimates (more than 30 mm, next test) with room for f32 and libm
    /// differences. Commands stay inside 0-10 V at every tick (run_rig).
    #[test]
    fn cylinder_tracks_the_seed002_path() {
        let run = run_rig::<f64>(FsbasmcConfig::seed002(), 3.0, false);
        let run32 = run_rig::<f32>(FsbasmcConfig::seed002(), 3.0, false);
        println!(
            "cylinder, seed-002 preset: max |e| {:.3} mm moving, {:.3} mm in the next second \
             (f32 controller: {:.3} / {:.3} mm); {} saturated ticks, mean |du| {:.4} V/tick, \
             min g_hat {:.2}",
            run.max_e[0] * 1e3,
            run.max_e[1] * 1e3,
            run32.max_e[0] * 1e3,
            run32.max_e[1] * 1e3,
            run.saturated,
            run.mean_du,
            run.min_g_used
        );
        for r in [&run, &run32] {
            assert!(r.max_e[0] < 5.0e-3, "{}", r.max_e[0]);
            assert!(r.max_e[1] < 3.0e-3, "{}", r.max_e[1]);
        }
        assert!((run32.max_e[0] - run.max_e[0]).abs() < 0.25 * run.max_e[0]);
    }

    /// What does the tracking: the same loop with the adaptation off
    /// (eta_F = eta_G = 0, only the robust and derivative terms on the
    /// paper's initial weights) misses the path by more than ten times as
    /// much; and the paper's W_G(0) = 20000 read in m/s^3/V instead of
    /// mm/s^3/V leaves the piston nearly still (FsbasmcConfig::seed002).
    #[test]
    fn cylinder_needs_the_fourier_estimates_and_the_mm_reading() {
        let adaptive = run_rig::<f64>(FsbasmcConfig::seed002(), 2.0, false).max_e[0];
        let fixed = run_rig::<f64>(
            FsbasmcConfig {
                eta_f: 0.0,
                eta_g: 0.0,
                ..FsbasmcConfig::seed002()
            },
            2.0,
            false,
        )
        .max_e[0];
        let literal = run_rig::<f64>(
            FsbasmcConfig {
                w_g_initial: 20_000.0,
                g_max: 5.0e4,
                ..FsbasmcConfig::seed002()
            },
            2.0,
            false,
        )
        .max_e[0];
        println!(
            "max |e| over the path: adaptive {:.2} mm, no adaptation {:.2} mm, W_G(0) = 20000 m/s^3/V {:.1} mm",
            adaptive * 1e3,
            fixed * 1e3,
            literal * 1e3
        );
        assert!(fixed > 10.0 * adaptive);
        assert!(literal > 0.1, "{literal}");
    }

    /// The point of a Fourier basis in time: on a repeated path (up and down,
    /// period 4 s = the basis period) the weights keep what they learned,
    /// and the error of the third cycle is below that of the first.
    #[test]
    fn cylinder_error_shrinks_over_repeated_cycles() {
        let run = run_rig::<f64>(FsbasmcConfig::seed002(), 12.0, true);
        let cycle = |i: usize| run.max_e[2 * i].max(run.max_e[2 * i + 1]);
        println!(
            "repeated up/down cycles: max |e| per cycle {:.3} / {:.3} / {:.3} mm",
            cycle(0) * 1e3,
            cycle(1) * 1e3,
            cycle(2) * 1e3
        );
        assert!(cycle(2) < cycle(0), "{} vs {}", cycle(2), cycle(0));
    }

    /// Long runs on noise: the encoder reading jitters by a few um around a
    /// reference at rest, so `s` is nothing but filtered noise, for 300 000
    /// ticks (5 minutes at 1 kHz). Noise drifts `W_G` systematically: the
    /// feedback makes `u` oppose `s`, so `W_G,0' = eta_G s u < 0` on
    /// average. Without leakage the drift goes on until the box stops it, on
    /// its floor; a leakage of 5/s settles it about halfway (module docs:
    /// the box is the guarantee, leakage a trade-off). Weights stay in their
    /// box, the command finite and in 0-10 V throughout.
    #[test]
    fn weights_stay_bounded_on_long_noisy_runs() {
        let r = refs(0.1, 0.0, 0.0, 0.0);
        let mut drift = [0.0f64; 2];
        let mut wf = [0.0f64; 2];
        let cfg0 = FsbasmcConfig::<f64>::seed002();
        for (i, sigma) in [0.0, 5.0].into_iter().enumerate() {
            let mut seed = 11u64;
            let mut noise = move || {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1.0e-5
            };
            let cfg = FsbasmcConfig {
                leakage: sigma,
                ..cfg0
            };
            let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
            for k in 0..300_000 {
                let y = ((0.1 + noise()) / 1.0e-7).round() * 1.0e-7;
                let out = c.update(&meas(y, f64::NAN, f64::NAN), &r, 1.0e-3);
                assert!(out.command.is_finite() && (0.0..=10.0).contains(&out.command));
                if k % 100 == 0 {
                    assert!(in_box(&c));
                }
                wf[i] = wf[i].max(out.diag.w_f_norm);
            }
            assert!(in_box(&c));
            drift[i] = c.weights_g().c0 - cfg.w_g_initial;
        }
        println!(
            "3e5 noisy ticks: W_G,0 drift {:.4} without leakage, {:.4} with sigma = 5 \
             (floor at {:.4}); max |W_F| {:.3} / {:.3} m/s^3",
            drift[0],
            drift[1],
            cfg0.w_g_floor(5) - cfg0.w_g_initial,
            wf[0],
            wf[1]
        );
        // Without leakage the drift ends on the floor of the box.
        assert!((drift[0] - (cfg0.w_g_floor(5) - cfg0.w_g_initial)).abs() < 1e-9);
        assert!(drift[1].abs() < 0.75 * drift[0].abs());
    }

    // -----------------------------------------------------------------------
    // Arbitrary inputs
    // -----------------------------------------------------------------------

    /// Mostly plausible values, sometimes anything (NaN, inf, huge, tiny).
    fn value() -> impl Strategy<Value = f64> {
        prop_oneof![6 => -0.3f64..0.8, 1 => -1.0e6f64..1.0e6, 1 => prop::num::f64::ANY]
    }

    fn period() -> impl Strategy<Value = f64> {
        prop_oneof![6 => 1.0e-4f64..2.0e-2, 1 => prop::num::f64::ANY, 1 => Just(0.0)]
    }

    type Tick = (f64, f64, f64, f64, f64, f64, f64, f64);

    fn check_arbitrary<T: Real>(
        ticks: &[Tick],
        src: DerivativeSource,
    ) -> Result<(), TestCaseError> {
        let cfg = cfg_as::<T>(&FsbasmcConfig {
            derivatives: src,
            ..FsbasmcConfig::seed002()
        });
        let mut c = Fsbasmc::<T, 5>::new(cfg).unwrap();
        for &(p, v, a, rp, rv, ra, rj, dt) in ticks {
            let out = c.update(
                &FsbasmcMeasurement {
                    pos: T::of(p),
                    vel: T::of(v),
                    acc: T::of(a),
                },
                &RefSample {
                    pos: T::of(rp),
                    vel: T::of(rv),
                    acc: T::of(ra),
                    jerk: T::of(rj),
                },
                T::of(dt),
            );
            prop_assert!(out.command.is_finite());
            prop_assert!(out.command >= cfg.u_min && out.command <= cfg.u_max);
            prop_assert!(in_box(&c));
            prop_assert!(c.phase() >= T::zero() && c.phase() < T::two_pi());
            let d = out.diag;
            if !d.flags.contains(FaultFlags::BAD_INPUT) {
                prop_assert!(d.g_used >= cfg.g_min);
                for x in [
                    d.s,
                    d.e,
                    d.e_dot,
                    d.e_ddot,
                    d.f_hat,
                    d.g_hat,
                    d.u_f,
                    d.u_robust,
                    d.u_law,
                    d.u_applied,
                ] {
                    prop_assert!(x.is_finite());
                }
            }
            prop_assert!(d.w_f_norm.is_finite() && d.w_g_norm.is_finite());
        }
        Ok(())
    }

    proptest! {
        /// update never panics, and whatever comes in, the command is finite
        /// and inside the valve range, the weights inside their box, the
        /// phase in [0, 2 pi) and every diagnostic of a good tick finite.
        #[test]
        fn arbitrary_inputs_give_finite_in_range_commands(
            ticks in proptest::collection::vec(
                (value(), value(), value(), value(), value(), value(), value(), period()),
                1..60,
            ),
            src in 0usize..3,
        ) {
            let src = [
                DerivativeSource::Position,
                DerivativeSource::PositionVelocity,
                DerivativeSource::Measured,
            ][src];
            check_arbitrary::<f64>(&ticks, src)?;
            check_arbitrary::<f32>(&ticks, src)?;
        }
    }
}
