//! Adaptive robust control of the soft rotary actuator of seed 001 (Fig. 3,
//! eq. 16-24): inverse-MPI feedforward and a PI on the rotation give the
//! desired pressure, an ARC pressure law drives a charging and an exhausting
//! on/off valve by PWM, with projection adaptation of the valve conductance
//! parameters `gamma = [K_c1, K_c0]` and a variable- or fixed-volume chamber
//! model.
//!
//! # Outer loop: desired pressure (seed 001 eq. 16, corrected)
//!
//! ```text
//! P_d  = P_atm + Psi^-1(theta_d) + K_p (theta_d - theta) + K_i int (theta_d - theta) dt   (16a)
//! P_d' = dPsi^-1(theta_d)/dt + K_p (theta_d' - theta') + K_i (theta_d - theta)            (16b)
//! ```
//!
//! Two changes against the printed eq. 16, both checked by tests:
//! - **Argument of the inverse model: `theta_d`, not `x_1 = theta`.** Fig. 3
//!   and the text ("desired rotation (theta_d) is fed into an inverse
//!   hysteresis model to generate a feedforward desired pressure") feed the
//!   reference. `Psi^-1(theta)` would ask for the pressure that holds the
//!   *present* rotation: with an exact model it is a pressure the plant
//!   already has, so it carries no information about the target and the
//!   whole tracking would rest on the PI (test
//!   `inverse_of_the_reference_is_the_feedforward`: fed the measured
//!   rotation, the loop does not move; fed the reference, it tracks with
//!   the PI switched off). Measurement noise would also drive the inverse
//!   model's memory through spurious reversals.
//! - **Sign of the PI: `theta_d - theta`.** The rotation grows with the
//!   pressure (the MPI loading curve has slope `W_d W_h > 0`), so a rotation
//!   that lags (`theta < theta_d`) needs more pressure: `K_p (theta_d -
//!   theta)` with `K_p > 0`. The printed `K_p (x_1 - x_1d)` with the
//!   positive gains of appendix D is positive feedback (test
//!   `pi_raises_the_pressure_when_the_rotation_lags`).
//!
//! `Psi^-1` is [`MpiInverse`] of the configured forward model, which maps
//! **gauge** pressure \[Pa\] to rotation \[rad\] (the Table II preset
//! [`MpiParams::seed001_table2_si`]); `P_atm` turns its output into Pa abs.
//! It has its own memory, driven by `theta_d` alone (on good ticks).
//!
//! `dPsi^-1(theta_d)/dt` is computed analytically, not by differencing:
//! between corners the inverse MPI is linear in its input with the slope of
//! its active operators, [`MpiInverse::slope`] (the cumulative weights of
//! the deadzones passed and the plays dragged in the direction of motion),
//! so `dPsi^-1/dt = slope(theta_d' >= 0) theta_d'`. This is exact along the
//! reference (no half-tick lag, no noise: it uses `theta_d'`, which the
//! reference supplies), and one-sided at corners, where the true derivative
//! jumps. The integral term's contribution to `P_d'` is its actual increment
//! per tick divided by `dt` (`K_i e` unless the anti-windup froze it).
//!
//! `theta'` comes from a critically damped third-order differentiating
//! filter of the measured rotation ([`StateVariableFilter`], pole at
//! `rate_filter_hz`), started at the first sample; the proportional and
//! integral terms use the raw `theta`.
//!
//! The integral is stored as the term `I = K_i int e dt` \[Pa\] (so a change
//! of `K_i` does not jump), limited to `+-integral_limit`, and not
//! integrated while `P_d` is clipped and the error pushes further
//! (conditional anti-windup). `P_d` is clipped to `[p_d_min, p_d_max]`;
//! while clipped, `P_d' = 0`.
//!
//! # Inner loop: ARC pressure law (seed 001 eq. 17-22)
//!
//! With `S = P - P_d`, `C(u) = gamma_1 u - gamma_2` (eq. 2) and eq. 3-4 with
//! `T_in = T_out = T` (`temperature`, the seed's `T0`):
//!
//! ```text
//! S' = +K_u1 (gamma_1 u_1 - gamma_2) - k_v (V'_est + delta_V) - P_d'   charging   (17)
//! S' = -K_u2 (gamma_1 u_2 - gamma_2) - k_v (V'_est + delta_V) - P_d'   exhausting
//! K_u1 = k R T / V * rho0 sqrt(T0/T) P_reg f(P_reg, P)    [Pa/s per m^3/(s Pa)]
//! K_u2 = k R T / V * rho0 sqrt(T0/T) P     f(P, P_atm)
//! k_v  = k P / V                                          [Pa/m^3]
//! ```
//!
//! `f` is the valve's ISO 6358 function ([`Iso6358::flow_per_conductance`]
//! of the configured [`PwmValveConfig`]: critical ratio, subsonic exponent,
//! laminar end region). The seed's `K_v (l' + delta_l)` with
//! `K_v = k P K_l1 / V` is `k_v K_l1 (l' + delta_l) = k_v (V' + delta_V)`:
//! we keep the volume rate `V' = K_l1 l'` and its error bound
//! `delta_V_max = K_l1 delta_l,max` (`delta_v_max`, m^3/s), which means the
//! same in both volume modes. The diagnostics report `k_v` and the term
//! `k_v V'`.
//!
//! Charging (eq. 18-20; `^` marks estimates):
//! ```text
//! u_1  = u_1f + u_1s1 + u_1s2                                            (18a)
//! u_1f = (K_u1 ^gamma_2 + k_v V' + P_d') / (K_u1 ^gamma_1)                (18b)
//! u_1s1 = -K S / (K_u1 gamma_1,min)                                       (18c)
//! u_1s2 = -h_1^2 S / (4 eps K_u1 gamma_1,min)                             (18d)
//! h_1  = |psi_1,1| (gamma_1,max - gamma_1,min) + |psi_1,2| (gamma_2,max - gamma_2,min)
//!        + k_v delta_V_max                                               (19)
//! psi_1 = [K_u1 u_1f, -K_u1],  tau_1 = psi_1 S                           (20a)
//! ```
//! Exhausting, **derived from eq. 17's exhausting line** (eq. 21b is
//! garbled: DESIGN.md erratum 6). Asking for `S' = -K S` with the estimates
//! gives `-K_u2 (^gamma_1 u_2f - ^gamma_2) - k_v V' - P_d' = 0`, so
//! ```text
//! u_2f = (K_u2 ^gamma_2 - k_v V' - P_d') / (K_u2 ^gamma_1)                (21b)
//! u_2s1 = +K S / (K_u2 gamma_1,min)                                       (21c)
//! u_2s2 = +h_2^2 S / (4 eps K_u2 gamma_1,min)                             (21d)
//! psi_2 = [-K_u2 u_2f, K_u2],  tau_2 = psi_2 S                           (22b, c)
//! h_2  = sum_j |psi_2,j| (gamma_j,max - gamma_j,min) + k_v delta_V_max    (22a)
//! ```
//! Substituting into eq. 17 (with `~gamma = ^gamma - gamma`) gives, for the
//! active valve `j`,
//! `S' = -(gamma_1/gamma_1,min) (K + h_j^2/(4 eps)) S - psi_j^T ~gamma - k_v delta_V`:
//! the signs of 21c-d (positive: the exhausting valve opens when the
//! pressure is too high, `S > 0`) agree with the seed, and `psi_2` is eq.
//! 22b. The robust term is the seed's smooth `h^2/(4 eps)` form: with
//! `|psi^T ~gamma + k_v delta_V| <= h` and `|S| h <= h^2 S^2/(4 eps) + eps`,
//! `V_1 = S^2/2` obeys `V_1' <= -(gamma_1/gamma_1,min) K S^2 + eps <= -2 K V_1 + eps`
//! (23a), hence eq. 23b, `V_1(t) <= V_1(0) e^{-2Kt} + eps/(2K) (1 - e^{-2Kt})`.
//!
//! The duty is clipped to `[0, duty_max]`; a clip raises
//! [`FaultFlags::SATURATED`]. If the active valve cannot move the pressure
//! (`K_u gamma_1,max` below 1 Pa/s: no pressure difference, or back flow,
//! `P >= P_reg` for charging, `P <= P_atm` for exhausting) it stays closed
//! and `SATURATED` is raised.
//!
//! # Which valve acts (switching rule)
//!
//! Only one valve acts at a time. The choice follows the sign of the
//! pressure rate the valves must supply, the nominal law without the robust
//! term: `D = P_d' + k_v V' - K S` [Pa/s] (charging for `D > 0`, exhausting
//! for `D < 0`). At `D = 0` the nominal laws of both valves (`u_f + u_s1`
//! with `gamma_1,min = ^gamma_1`) ask for the estimated dead duty
//! `^gamma_2/^gamma_1`, i.e. zero flow, so the modelled flow changes little
//! across a switch. To stop the valves chattering around `D = 0` (pressure
//! noise of a few hundred Pa times `K` moves `D` by thousands of Pa/s, and
//! the dynamics make it cross zero often) the selection has a hysteresis
//! band: the charging valve hands over only when `D < -switch_band` and
//! takes over again only when `D > +switch_band`. Inside the band the
//! selected valve's law runs as usual; when `D` has the other valve's sign
//! it mostly asks for a duty below its dead duty (no flow) or a negative
//! one, clipped at 0 (closed), so the band delays a hand-over by at most
//! `switch_band` of required pressure rate (test
//! `switching_band_stops_valve_chatter`).
//!
//! # Adaptation (seed 001 eq. 12-15, 20, 22)
//!
//! `^gamma' = Proj(Gamma tau_j)` of the active valve, with the discontinuous
//! projection of [`crate::adapt::Projection`] (diagonal `Gamma`, bounds
//! `gamma_min`, `gamma_max`, Euler over the tick, never outside the box).
//! One `gamma` serves both valves, as in the seed (same valve type). The
//! seed's bounds `[0.5661, 0.0073]`, `[0.5750, 0.0684]` read as l/(s bar)
//! (DESIGN.md, as [`PwmValveConfig::seed_001`] does) and are stored in SI,
//! m^3/(s Pa). The initial estimate is the configured valve's `k_c1`,
//! `k_c0`.
//!
//! The estimate is adapted only on ticks where the law is applied as
//! computed, i.e. the raw duty is inside `[^gamma_2/^gamma_1, duty_max]`
//! and the fault guard passes it unchanged (not during a recovery ramp):
//! not clipped, and at or above the estimated dead duty, where the model's
//! `C(u) = gamma_1 u - gamma_2` is non-negative. Below it the model predicts
//! a negative flow that the valve cannot produce (the real conductance is
//! `max(C(u), 0)`), and a clipped duty breaks the cancellation the
//! adaptation law relies on (eq. 28-29); adapting there would drive
//! `^gamma` by errors the model cannot explain. (Inside the box the region
//! above the *estimated* dead duty includes duties between it and the true
//! one, where the valve is still closed; there the error `S < 0` lowers
//! `^gamma_1` and raises `^gamma_2`, moving the estimated dead duty towards
//! the true one.)
//!
//! Internally the projection runs in scaled coordinates (gamma in l/(s bar),
//! `tau` in (MPa^2/s) per l/(s bar)) so that `f32` keeps its precision; the
//! law is the same (`Gamma` scaled accordingly, module constant docs).
//!
//! # Volume modes
//!
//! - [`VolumeMode::Variable`]: `V`, `V'` from the ToF volume estimator
//!   ([`VolumeEstimator`], seed 001 eq. 10-11). Each good tick predicts over
//!   `dt` and processes the ToF sample if one came (`Some`): ToF sensors
//!   update at tens of Hz, the estimator predicts in between (a `None` is the
//!   normal case and raises nothing). A sample the estimator refuses (NIS
//!   gate, outside its range, a re-acquisition restart) or a non-finite one
//!   raises [`FaultFlags::ESTIMATOR_DEGRADED`]; the law keeps running on the
//!   prediction, and the error it makes is what `delta_v_max` has to cover.
//! - [`VolumeMode::Fixed`]: the seed's baseline, a constant `V`, `V' = 0`;
//!   the ToF sample is ignored. The real volume rate then acts as a
//!   disturbance that `delta_v_max` may be set to cover.
//!
//! # Discrete time: when eq. 23b holds for the sampled loop
//!
//! Eq. 23 is a continuous-time result; here the law is evaluated every `dt`
//! and held (PWM averaged over the period). On an interval of ticks where the
//! same valve acts, unclipped and at or above the *true* dead duty (so the
//! plant is eq. 17 with the applied `u`), write the one-tick map of the
//! sampled error as `S_{k+1} = c_k S_k + b_k` with
//! `c_k = 1 - a_k dt`, `a_k = (gamma_1/gamma_1,min) (K + h_k^2/(4 eps))` the
//! rate the law puts on `S` at the sample, and `b_k` the rest: `dt` times the
//! parametric and volume-rate error at the sample (`|.| <= dt h_k`) plus the
//! drift of `S'` while the duty is held (`K_u`, `k_v V'`, `P_d'` move within
//! the tick; `O(dt^2)`). Let `q = e^{-2 K dt}`.
//!
//! **Lemma.** If on every tick of the interval `0 <= c_k`, `c_k^2 < q` and
//! `b_k^2 q / (q - c_k^2) <= (eps/K) (1 - q)`, then at the ticks of the
//! interval `V_k = S_k^2/2` satisfies eq. 23b,
//! `V_k <= V_0 e^{-2K t_k} + eps/(2K) (1 - e^{-2K t_k})`.
//!
//! *Proof.* `(c|S| + |b|)^2 <= c^2 S^2/(1 - theta) + b^2/theta` for
//! `theta` in (0, 1); with `theta = 1 - c^2/q`,
//! `S_{k+1}^2 <= q S_k^2 + b_k^2 q/(q - c_k^2) <= q S_k^2 + (eps/K)(1 - q)`,
//! i.e. `V_{k+1} - eps/(2K) <= q (V_k - eps/(2K))`; iterate. QED.
//!
//! What the conditions ask of the tuning: `c_k >= 0` and `c_k^2 < q` mean
//! `K dt < a_k dt <= 1` (first order), i.e.
//! `(gamma_1,max/gamma_1,min) (K + h_max^2/(4 eps)) dt <= 1`: `eps` may not
//! be chosen below about `h_max^2 dt / 4`, which puts a floor of about
//! `h_max sqrt(dt/(4K))` on the guaranteed ultimate bound `sqrt(eps/K)` of
//! `|S|` (2-3 kPa at 1 kHz for this actuator; the preset's `eps` gives
//! 8 kPa). The last condition is, to first order in `dt`, the
//! continuous-time completing of the square: with `b_k = dt w_k`,
//! `q - c_k^2 ~ 2 dt (a_k - K)` and it reads `w_k^2 <= 4 eps (a_k - K)`,
//! implied by `|w_k| <= h_k`; the second-order terms (`a_k^2 dt^2` in
//! `c_k^2`, the intra-tick drift in `b_k`) must fit in the slack between
//! the actual uncertainty `|psi^T ~gamma + k_v delta_V|` and its worst-case
//! bound `h_k`. The test `pressure_error_obeys_eq23b_on_a_one_valve_interval`
//! measures `c_k`, `b_k` in a closed loop (true model: rigid chamber of
//! known volume, PI off so that `P_d'` is exact, `gamma` unknown inside its
//! box), asserts the conditions on every tick of a charging and of an
//! exhausting interval, and then the bound.
//!
//! # Faults
//!
//! Every tick checks: `dt` finite and > 0; `theta` finite and in
//! `[theta_min, theta_max]`; `P` and `P_reg` finite and in
//! `[pressure_min, pressure_max]`; `theta_d` finite and in
//! `[theta_min, theta_max]`, `theta_d'` finite with a finite feedforward
//! rate `(Psi^-1)' theta_d'`. A failing
//! tick goes through [`FaultGuard::bad_tick`] and updates nothing (no
//! integral, filter, inverse model, volume estimate or `^gamma`): the last
//! command is held, from `fault.latch_after` bad ticks in a row the safe
//! command is output, **both valves closed** (`u_1 = u_2 = 0`), and on
//! recovery the command ramps back over `fault.recovery_ticks` ticks
//! ([`crate::control::fault`]). The guard works on one signed command
//! `v = u_1 - u_2` in `[-duty_max, duty_max]` (`u_1 = max(v, 0)`,
//! `u_2 = max(-v, 0)`), so a hold or a recovery ramp can never open both
//! valves at once. The ToF sample is auxiliary: a bad one does not make the
//! tick bad (see volume modes). On a good tick the volume estimate, the
//! rate filter and the inverse model advance before the law runs; the
//! integral and `^gamma` are committed only if the law's raw duty `u_raw`
//! is finite (it is for plausible inputs; an overflow, e.g. from a reference
//! rate of 1e190 rad/s, makes the tick bad with `NONFINITE_COMMAND`).
//!
//! # Units
//!
//! SI inside and in every field: Pa **absolute** for `P`, `P_reg`, `P_d`,
//! `P_atm` (the hysteresis model alone takes gauge Pa), rad and rad/s for
//! the rotation, m for the ToF distance, m^3 and m^3/s for the volume, K,
//! s, m^3/(s Pa) for `gamma`. The preset states the seed's values in their
//! own units next to the SI values.
//!
//! # Deviations from seed 001, in brief
//!
//! - Eq. 16: `Psi^-1(theta_d)` (Fig. 3) instead of `Psi^-1(x_1)`, and the PI
//!   on `theta_d - theta` instead of `x_1 - x_1d` (sign); `P_atm` added to
//!   the gauge model's output; anti-windup and a clip of `P_d`.
//! - Eq. 21b rederived from eq. 17 (erratum 6), with the robust term and
//!   `h_2` of eq. 22; 21c-d kept.
//! - `K_v (l' + delta_l)` written as `k_v (V' + delta_V)` so that one bound
//!   serves both volume modes (same quantity, `V' = K_l1 l'`).
//! - Valve selection by the sign of the required rate with a hysteresis
//!   band (the seed says only "when the only valve 1 is operated").
//! - Adaptation gated to ticks where the linear conductance model and the
//!   computed duty hold (the seed adapts always).
//! - `eps`, `delta_l,max` and the filter, band and limit values are ours
//!   (not given); appendix D's "K_c = 20" is not used (its role is not
//!   stated); appendix D's "K_s" is the `K` of eq. 18c.
//! - Eq. 23b is shown for the sampled loop under the conditions of the
//!   lemma above (the seed's proof is continuous-time).

use crate::adapt::{Projection, ProjectionConfig, SVector};
use crate::chamber::AdiabaticConfig;
use crate::consts::{L_PER_S_BAR, P_ATM, T_REF};
use crate::control::fault::{period_ok, FaultConfig, FaultFlags, FaultGuard};
use crate::error::{
    bounds, finite, in_closed, non_negative, positive, ConfigError, ErrorKind, InSection,
};
use crate::filter::{Derivatives, StateVariableFilter, StateVariableFilterConfig};
use crate::flow::{Iso6358, Iso6358Config};
use crate::hysteresis::{MpiInverse, MpiParams};
use crate::num::At;
use crate::num::{clamp_or, Real};
use crate::valve::PwmValveConfig;
use crate::volume::{
    UpdateOutcome, VolumeEstimate, VolumeEstimator, VolumeEstimatorConfig, K_L1_SEED001,
};

/// Scale of `psi` inside the projection: Pa/s per m^3/(s Pa) to MPa/s per
/// l/(s bar) (`L_PER_S_BAR / 1e6`).
const PSI_SCALE: f64 = L_PER_S_BAR * 1.0e-6;
/// Scale of `S` inside the projection: Pa to MPa.
const S_SCALE: f64 = 1.0e-6;
/// `Gamma` in SI [(m^3/(s Pa))^2 / Pa^2] to the projection's units
/// [(l/(s bar))^2 / MPa^2]: `1 / (L_PER_S_BAR^2 * 1e-12)`.
const GAMMA_SCALE: f64 = 1.0 / (L_PER_S_BAR * L_PER_S_BAR * 1.0e-12);
/// A valve whose full opening would move the pressure by less than this
/// [Pa/s] is treated as unable to act (no pressure difference, back flow).
const K_U_FLOOR: f64 = 1.0;

/// How the controller obtains the chamber volume and its rate.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VolumeMode<T> {
    /// Variable volume: `V`, `V'` from the ToF volume estimator with this
    /// configuration (seed 001 eq. 10-11, Fig. 3).
    Variable(VolumeEstimatorConfig<T>),
    /// Fixed volume (the seed's baseline): constant `volume` [m^3], > 0,
    /// `V' = 0`.
    Fixed {
        /// The constant chamber volume [m^3], > 0.
        volume: T,
    },
}

/// Configuration of [`SoftRotary`] (SI units, see the module doc).
///
/// Safe command: **both valves closed**, `u_1 = u_2 = 0` (output once a
/// fault latches, see the module doc).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftRotaryConfig<T: Real, const N: usize = 10, const M: usize = 10> {
    /// Forward MPI hysteresis model, **gauge pressure \[Pa\] -> rotation
    /// \[rad\]** (seed 001 eq. 9a); its inverse is the feedforward. Checked by
    /// [`MpiParams::validate`] (errors in section `hysteresis`).
    pub hysteresis: MpiParams<T, N, M>,
    /// Proportional gain `K_p` of the PI on the rotation error [Pa/rad],
    /// >= 0.
    pub k_p: T,
    /// Integral gain `K_i` [Pa/(rad s)], >= 0.
    pub k_i: T,
    /// Bound on the integral term `|K_i int e dt|` \[Pa\], >= 0.
    pub integral_limit: T,
    /// Pole of the differentiating filter that gives `theta'` \[Hz\], > 0.
    pub rate_filter_hz: T,
    /// ARC gain `K` [1/s], > 0 (the designed decay rate of `|S|`).
    pub k: T,
    /// Robust-term parameter `eps` [Pa^2/s], > 0 (eq. 18d, 21d, 23).
    pub epsilon: T,
    /// Adaptation gains, the diagonal of `Gamma` [(m^3/(s Pa))^2 / Pa^2],
    /// each > 0.
    pub adaptation_gain: [T; 2],
    /// Lower bounds `gamma_min = [K_c1,min, K_c0,min]` [m^3/(s Pa)]:
    /// `gamma_min[0] > 0`, `gamma_min[1] >= 0`.
    pub gamma_min: [T; 2],
    /// Upper bounds `gamma_max` [m^3/(s Pa)], `>= gamma_min`, and
    /// `gamma_max[1] < gamma_min[0]` (every valve in the box opens at full
    /// duty; else `NotInvertible`).
    pub gamma_max: [T; 2],
    /// The on/off valves (both the same type): flow function (critical
    /// ratio, exponent, laminar region, reference state) and, in `k_c1`,
    /// `k_c0`, the initial estimate of `gamma`, which must lie inside the
    /// bounds (`valve.k_c1`, `valve.k_c0`: `OutOfRange`).
    pub valve: PwmValveConfig<T>,
    /// Gas: heat ratio `k`, gas constant `R`, volume guard `min_volume`.
    pub chamber: AdiabaticConfig<T>,
    /// Gas temperature in and out of the chamber \[K\], > 0 (the seed's `T0`).
    pub temperature: T,
    /// Atmospheric (exhaust) pressure [Pa abs], > 0; also the zero of the
    /// hysteresis model's gauge pressure.
    pub p_atm: T,
    /// Bound on the volume-rate error `delta_V_max = K_l1 delta_l,max`
    /// [m^3/s], >= 0 (eq. 11, 19).
    pub delta_v_max: T,
    /// Hysteresis band of the valve selection [Pa/s], >= 0 (module doc).
    pub switch_band: T,
    /// Largest PWM duty, in (0, 1] (the seed's "maximum PWM input").
    pub duty_max: T,
    /// Lowest desired pressure [Pa abs], > 0.
    pub p_d_min: T,
    /// Highest desired pressure [Pa abs], >= `p_d_min`; keep it below the
    /// regulator pressure.
    pub p_d_max: T,
    /// Variable or fixed volume (errors in section `volume`).
    pub volume: VolumeMode<T>,
    /// Lowest plausible rotation measurement \[rad\].
    pub theta_min: T,
    /// Highest plausible rotation measurement \[rad\], >= `theta_min`.
    pub theta_max: T,
    /// Lowest plausible pressure measurement (`P`, `P_reg`) [Pa abs], > 0.
    pub pressure_min: T,
    /// Highest plausible pressure measurement [Pa abs], >= `pressure_min`.
    pub pressure_max: T,
    /// Fault policy.
    pub fault: FaultConfig,
}

impl<T: Real> SoftRotaryConfig<T, 10, 10> {
    /// Seed 001's controller (appendix D) on its actuator, in SI. The seed's
    /// values and how they are read:
    /// - hysteresis: Table II, kPa gauge -> deg, converted to Pa -> rad
    ///   ([`MpiParams::seed001_table2_si`]);
    /// - `K_p = 1.5`, `K_i = 1.5` read as kPa/deg and kPa/(deg s) (the
    ///   units of Table I and Table II): `k_p = 1500 * 180/pi =
    ///   85 943.7 Pa/rad`, `k_i = 85 943.7 Pa/(rad s)`;
    /// - `K = K_s = 15` [1/s] (no unit to convert);
    /// - `Gamma = 10` read as (l/(s bar))^2 per MPa^2 (gamma in l/(s bar),
    ///   `psi` in MPa/s per l/(s bar), `S` in MPa: the reading under which 10
    ///   moves `^gamma_2` across its range in about half a second for a
    ///   1 kPa pressure error on this actuator), i.e. `1e-27` in SI;
    /// - bounds `gamma_1 in [0.5661, 0.5750]`, `gamma_2 in [0.0073, 0.0684]`
    ///   l/(s bar), converted to m^3/(s Pa); initial estimate at their
    ///   midpoints ([`PwmValveConfig::seed_001`], b = 0.35);
    /// - maximum PWM input 1.0.
    ///
    /// Not in the seed, our choices: `eps = 1e9 Pa^2/s` (over the actuator's
    /// range, 13-41 cm^3 and 120-200 kPa abs, `h` is 0.3-1.2e6 Pa/s, so the
    /// robust gain `h^2/(4 eps)` is 20-360 1/s and the discrete-time
    /// condition `(K + h^2/(4 eps)) dt <= 1` holds at 1 kHz with margin; the
    /// guaranteed ultimate bound `sqrt(eps/K)` is 8 kPa, actual errors are
    /// far smaller); `delta_l,max = 20 mm/s` (`delta_v_max = K_l1 * 0.02`);
    /// integral limit 30 kPa; rate filter pole 20 Hz; switching band
    /// 10 kPa/s (`K S` of 0.7 kPa); `P_d` in `[P_atm, P_atm + 80 kPa]` (the range of Table II's
    /// fit); variable volume with [`VolumeEstimatorConfig::seed001`];
    /// plausible rotations `[-90, 270]` deg, pressures `[20 kPa, 1.1 MPa]`
    /// abs; `T = 293.15 K`, `P_atm = 101 325 Pa`; default fault policy
    /// (the fault latches after 3 bad ticks in a row, 3 ms at 1 kHz; 20-tick
    /// recovery ramp).
    /// The seed's "inverse hysteresis model's gain K_c = 20" is not used:
    /// the seed does not say what it multiplies.
    pub fn seed001() -> Self {
        let per_deg = 180.0 / core::f64::consts::PI;
        Self {
            hysteresis: MpiParams::seed001_table2_si(),
            k_p: T::of(1.5e3 * per_deg),
            k_i: T::of(1.5e3 * per_deg),
            integral_limit: T::of(30.0e3),
            rate_filter_hz: T::of(20.0),
            k: T::of(15.0),
            epsilon: T::of(1.0e9),
            adaptation_gain: [T::of(10.0 / GAMMA_SCALE); 2],
            gamma_min: [T::of(0.5661 * L_PER_S_BAR), T::of(0.0073 * L_PER_S_BAR)],
            gamma_max: [T::of(0.5750 * L_PER_S_BAR), T::of(0.0684 * L_PER_S_BAR)],
            valve: PwmValveConfig::seed_001(),
            chamber: AdiabaticConfig::air(),
            temperature: T::of(T_REF),
            p_atm: T::of(P_ATM),
            delta_v_max: T::of(K_L1_SEED001 * 0.02),
            switch_band: T::of(1.0e4),
            duty_max: T::one(),
            p_d_min: T::of(P_ATM),
            p_d_max: T::of(P_ATM + 80.0e3),
            volume: VolumeMode::Variable(VolumeEstimatorConfig::seed001()),
            theta_min: T::of(-90.0 / per_deg),
            theta_max: T::of(270.0 / per_deg),
            pressure_min: T::of(20.0e3),
            pressure_max: T::of(1.1e6),
            fault: FaultConfig::default(),
        }
    }
}

impl<T: Real, const N: usize, const M: usize> SoftRotaryConfig<T, N, M> {
    /// The same config with another volume mode.
    pub fn with_volume_mode(mut self, volume: VolumeMode<T>) -> Self {
        self.volume = volume;
        self
    }

    /// Checks every field (see each field's doc); the error names the field
    /// (`hysteresis.w_h`, `valve.b`, `volume.gate_nis`, `fault.latch_after`,
    /// ...).
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.hysteresis.validate().in_section("hysteresis")?;
        non_negative("k_p", self.k_p)?;
        non_negative("k_i", self.k_i)?;
        non_negative("integral_limit", self.integral_limit)?;
        positive("rate_filter_hz", self.rate_filter_hz)?;
        positive("rate_filter_hz", self.rate_filter_hz * T::two_pi())?;
        positive("k", self.k)?;
        positive("epsilon", self.epsilon)?;
        for g in self.adaptation_gain {
            positive("adaptation_gain", g)?;
            positive("adaptation_gain", g * T::of(GAMMA_SCALE))?;
        }
        for j in 0..2 {
            bounds(
                "gamma_min",
                self.gamma_min.at(j),
                "gamma_max",
                self.gamma_max.at(j),
            )?;
            finite("gamma_min", self.gamma_min.at(j) / T::of(L_PER_S_BAR))?;
            finite("gamma_max", self.gamma_max.at(j) / T::of(L_PER_S_BAR))?;
        }
        positive("gamma_min", self.gamma_min[0])?;
        non_negative("gamma_min", self.gamma_min[1])?;
        if self.gamma_max[1] >= self.gamma_min[0] {
            return Err(ConfigError::new("gamma_max", ErrorKind::NotInvertible));
        }
        self.valve.validate().in_section("valve")?;
        in_closed(
            "k_c1",
            self.valve.k_c1,
            self.gamma_min[0],
            self.gamma_max[0],
        )
        .in_section("valve")?;
        in_closed(
            "k_c0",
            self.valve.k_c0,
            self.gamma_min[1],
            self.gamma_max[1],
        )
        .in_section("valve")?;
        self.chamber.validate().in_section("chamber")?;
        positive("temperature", self.temperature)?;
        positive("p_atm", self.p_atm)?;
        non_negative("delta_v_max", self.delta_v_max)?;
        non_negative("switch_band", self.switch_band)?;
        positive("duty_max", self.duty_max)?;
        in_closed("duty_max", self.duty_max, T::zero(), T::one())?;
        positive("p_d_min", self.p_d_min)?;
        bounds("p_d_min", self.p_d_min, "p_d_max", self.p_d_max)?;
        match self.volume {
            VolumeMode::Variable(v) => v.validate().in_section("volume")?,
            VolumeMode::Fixed { volume } => {
                positive("volume", volume).in_section("volume")?;
            }
        }
        bounds("theta_min", self.theta_min, "theta_max", self.theta_max)?;
        positive("pressure_min", self.pressure_min)?;
        bounds(
            "pressure_min",
            self.pressure_min,
            "pressure_max",
            self.pressure_max,
        )?;
        self.fault.validate()
    }

    fn projection(&self) -> ProjectionConfig<T, 2> {
        let s = T::of(1.0 / L_PER_S_BAR);
        let g = T::of(GAMMA_SCALE);
        ProjectionConfig::diagonal(
            [self.adaptation_gain[0] * g, self.adaptation_gain[1] * g],
            [self.gamma_min[0] * s, self.gamma_min[1] * s],
            [self.gamma_max[0] * s, self.gamma_max[1] * s],
            [self.valve.k_c1 * s, self.valve.k_c0 * s],
        )
    }

    fn iso(&self) -> Iso6358Config<T> {
        Iso6358Config {
            conductance: self.valve.k_c1,
            b: self.valve.b,
            m: self.valve.m,
            laminar_ratio: self.valve.laminar_ratio,
            t_ref: self.valve.t_ref,
            rho_ref: self.valve.rho_ref,
        }
    }

    fn rate_filter(&self) -> StateVariableFilterConfig<T> {
        StateVariableFilterConfig {
            pole_hz: self.rate_filter_hz,
        }
    }
}

/// Measurements of one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SoftRotaryMeasurement<T> {
    /// Rotation `theta` \[rad\].
    pub theta_rad: T,
    /// Chamber pressure `P` [Pa abs].
    pub pressure: T,
    /// Regulator (supply) pressure `P_reg` [Pa abs].
    pub p_reg: T,
    /// ToF distance sample `l` \[m\] if one arrived this tick (used in
    /// variable-volume mode only).
    pub tof_distance: Option<T>,
}

/// Reference of one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SoftRotaryReference<T> {
    /// Desired rotation `theta_d` \[rad\].
    pub theta_rad: T,
    /// Its rate `theta_d'` [rad/s].
    pub theta_rate_rad_s: T,
}

/// The valve that the law drives.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Valve {
    /// The charging valve (regulator to chamber, `u_1`).
    #[default]
    Charging,
    /// The exhausting valve (chamber to atmosphere, `u_2`).
    Exhausting,
}

/// Each term of one tick's law (the held state on a bad tick: terms zero,
/// estimates as they stand).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SoftRotaryDiagnostics<T> {
    /// Desired pressure `P_d` [Pa abs] (after the clip).
    pub p_d: T,
    /// Its rate `P_d'` [Pa/s].
    pub p_d_rate: T,
    /// Feedforward `Psi^-1(theta_d)` [Pa gauge].
    pub p_ff: T,
    /// Its rate `slope * theta_d'` [Pa/s].
    pub p_ff_rate: T,
    /// Local slope of the inverse model in the direction of `theta_d'`
    /// [Pa/rad].
    pub inverse_slope: T,
    /// Proportional term `K_p (theta_d - theta)` \[Pa\].
    pub p_prop: T,
    /// Integral term `K_i int (theta_d - theta) dt` \[Pa\].
    pub p_int: T,
    /// True if `P_d` was clipped to `[p_d_min, p_d_max]`.
    pub p_d_limited: bool,
    /// Filtered rotation rate `theta'` [rad/s].
    pub theta_rate: T,
    /// Pressure error `S = P - P_d` \[Pa\].
    pub s: T,
    /// `K_u1` [Pa/s per m^3/(s Pa)].
    pub k_u1: T,
    /// `K_u2` [Pa/s per m^3/(s Pa)].
    pub k_u2: T,
    /// `k_v = k P / V` [Pa/m^3] (the seed's `K_v` is `k_v K_l1`).
    pub k_v: T,
    /// Volume term `k_v V'` [Pa/s] (the seed's `K_v l'`).
    pub volume_term: T,
    /// Required valve pressure rate `D = P_d' + k_v V' - K S` [Pa/s].
    pub required_rate: T,
    /// The valve the law drives this tick.
    pub valve: Valve,
    /// Feedforward duty `u_f` of the active valve (18b / 21b).
    pub u_f: T,
    /// Stabilising duty `u_s1` (18c / 21c).
    pub u_s1: T,
    /// Robust duty `u_s2` (18d / 21d).
    pub u_s2: T,
    /// Robustness function `h` of the active valve (19 / 22a) [Pa/s].
    pub h: T,
    /// `u_f + u_s1 + u_s2` before the clip.
    pub u_raw: T,
    /// The estimate `^gamma = [K_c1, K_c0]` used by this tick's law
    /// [m^3/(s Pa)].
    pub gamma_hat: [T; 2],
    /// Projection bounds that acted in this tick's adaptation step.
    pub projection_active: [bool; 2],
    /// True if `^gamma` was adapted this tick (module doc).
    pub adapting: bool,
    /// Chamber volume used by the law [m^3].
    pub volume: T,
    /// Volume rate used by the law [m^3/s].
    pub volume_rate: T,
    /// What the volume estimator did with this tick's ToF sample (`None`
    /// in fixed-volume mode and on bad ticks).
    pub tof: Option<UpdateOutcome<T>>,
    /// Fault flags of this tick.
    pub flags: FaultFlags,
}

/// Output of [`SoftRotary::update`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftRotaryOutput<T> {
    /// Charging valve duty `u_1` in `[0, duty_max]`.
    pub u1: T,
    /// Exhausting valve duty `u_2` in `[0, duty_max]`; at most one of `u1`,
    /// `u2` is non-zero.
    pub u2: T,
    /// Terms of the law, estimates, flags.
    pub diag: SoftRotaryDiagnostics<T>,
}

/// A snapshot of the controller's state (for logging and tests).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftRotaryState<T: Real, const N: usize> {
    /// `^gamma` [m^3/(s Pa)].
    pub gamma_hat: [T; 2],
    /// Integral term \[Pa\].
    pub integral: T,
    /// Last input `theta_d` of the inverse model \[rad\].
    pub inverse_input: T,
    /// Last output of the inverse model [Pa gauge].
    pub inverse_output: T,
    /// The inverse model's play states.
    pub inverse_plays: SVector<T, N>,
    /// The rate filter's state.
    pub rate_filter: Derivatives<T>,
    /// The volume estimate (variable-volume mode).
    pub volume: Option<VolumeEstimate<T>>,
    /// The selected valve.
    pub valve: Valve,
    /// False until the first good tick (the rate filter starts there).
    pub started: bool,
}

/// The soft rotary ARC controller (module doc).
#[derive(Debug, Clone, Copy)]
pub struct SoftRotary<T: Real, const N: usize = 10, const M: usize = 10> {
    config: SoftRotaryConfig<T, N, M>,
    inverse: MpiInverse<T, N, M>,
    rate_filter: StateVariableFilter<T>,
    projection: Projection<T, 2>,
    estimator: Option<VolumeEstimator<T>>,
    guard: FaultGuard<T, 1>,
    iso: Iso6358<T>,
    // k R T rho0 sqrt(T0/T) [Pa m^3 / (m^3/(s Pa)) per Pa s]: K_u is this
    // over V times p_up f (see `update`).
    krt_flow: T,
    // 1 / gamma_1,min and 1 / (4 eps).
    inv_g1min: T,
    inv_4eps: T,
    integral: T,
    valve: Valve,
    started: bool,
    // `inverse.slope(rising)` at the inverse model's present state, as the
    // last good tick computed it (`None` after a change of the model): the
    // next tick's input check needs the same value.
    last_slope: Option<(bool, T)>,
}

impl<T: Real, const N: usize, const M: usize> SoftRotary<T, N, M> {
    /// Validates `config` ([`SoftRotaryConfig::validate`]) and builds the
    /// controller at rest: inverse model at `hysteresis.y0`, zero integral,
    /// `^gamma` at the valve's `k_c1`, `k_c0`, volume estimator at its prior,
    /// charging valve selected, both valves closed.
    pub fn new(config: SoftRotaryConfig<T, N, M>) -> Result<Self, ConfigError> {
        config.validate()?;
        let estimator = match config.volume {
            VolumeMode::Variable(v) => Some(VolumeEstimator::new(v).in_section("volume")?),
            VolumeMode::Fixed { .. } => None,
        };
        let inverse = MpiInverse::new(config.hysteresis).in_section("hysteresis")?;
        let rate_filter = StateVariableFilter::new(config.rate_filter())?;
        let projection = Projection::new(config.projection())?;
        let guard = FaultGuard::new(config.fault, [T::zero()])?;
        let iso = Iso6358::new(config.iso()).in_section("valve")?;
        let krt_flow = Self::krt_flow(&config, &iso)?;
        Ok(Self {
            config,
            inverse,
            rate_filter,
            projection,
            estimator,
            guard,
            iso,
            krt_flow,
            inv_g1min: T::one() / config.gamma_min[0],
            inv_4eps: T::one() / (T::of(4.0) * config.epsilon),
            integral: T::zero(),
            valve: Valve::Charging,
            started: false,
            last_slope: None,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &SoftRotaryConfig<T, N, M> {
        &self.config
    }

    /// Retunes without resetting the state (bumpless): `^gamma` is kept
    /// (clamped into new bounds), the integral term kept (clamped into the
    /// new limit), the rate filter and volume estimator keep their states
    /// (a switch of volume mode starts a new estimator at its prior), the
    /// fault state is kept. If the hysteresis parameters change, the inverse
    /// model restarts from the forward play state recovered from its
    /// present state (`p_{N-1} = q_{N-1}/W_{N-1}`,
    /// `p_i = p_{i+1} + (q_i - q_{i+1})/W_i` with the old weights; projected
    /// into the new thresholds' bands), so the pressure history is kept.
    /// An invalid config is refused and nothing changes.
    pub fn set_config(&mut self, config: SoftRotaryConfig<T, N, M>) -> Result<(), ConfigError> {
        config.validate()?;
        let iso = Iso6358::new(config.iso()).in_section("valve")?;
        let krt_flow = Self::krt_flow(&config, &iso)?;
        // Parts whose configuration is unchanged are not touched (a
        // filter's retune rescales its state, which may round).
        let mut rate_filter = self.rate_filter;
        if config.rate_filter_hz != self.config.rate_filter_hz {
            rate_filter.set_config(config.rate_filter())?;
        }
        let mut projection = self.projection;
        if config.projection() != self.config.projection() {
            projection.set_config(config.projection())?;
        }
        let mut guard = self.guard;
        guard.set_config(config.fault)?;
        let estimator = match (config.volume, self.estimator) {
            (VolumeMode::Variable(v), Some(mut e)) => {
                if config.volume != self.config.volume {
                    e.set_config(v).in_section("volume")?;
                }
                Some(e)
            }
            (VolumeMode::Variable(v), None) => Some(VolumeEstimator::new(v).in_section("volume")?),
            (VolumeMode::Fixed { .. }, _) => None,
        };
        let inverse = if config.hysteresis == self.config.hysteresis {
            self.inverse
        } else {
            self.carried_inverse(&config.hysteresis)?
        };
        self.iso = iso;
        self.rate_filter = rate_filter;
        self.projection = projection;
        self.guard = guard;
        self.estimator = estimator;
        self.inverse = inverse;
        self.last_slope = None;
        self.krt_flow = krt_flow;
        self.inv_g1min = T::one() / config.gamma_min[0];
        self.inv_4eps = T::one() / (T::of(4.0) * config.epsilon);
        self.integral = clamp_or(
            self.integral,
            -config.integral_limit,
            config.integral_limit,
            T::zero(),
        );
        self.config = config;
        Ok(())
    }

    /// `k R T rho0 sqrt(T0/T)` [J/kg * kg/m^3]: `K_u = krt_flow / V * p_up f`.
    fn krt_flow(config: &SoftRotaryConfig<T, N, M>, iso: &Iso6358<T>) -> Result<T, ConfigError> {
        let c = &config.chamber;
        let v = c.heat_ratio
            * c.gas_constant
            * config.temperature
            * iso.temperature_factor(config.temperature);
        positive("temperature", v)
    }

    /// A new inverse model for `params`, started at the forward play state
    /// that the present inverse state encodes (see [`Self::set_config`]).
    fn carried_inverse(
        &self,
        params: &MpiParams<T, N, M>,
    ) -> Result<MpiInverse<T, N, M>, ConfigError> {
        let q = self.inverse.state();
        let w = &self.config.hysteresis.w_h;
        let mut cum = [T::zero(); N];
        let mut c = T::zero();
        for (i, ci) in cum.iter_mut().enumerate() {
            c += w[i];
            *ci = c;
        }
        let mut p = SVector::<T, N>::zeros();
        if N > 0 {
            p.put(N - 1, q.at(N - 1) / cum.at(N - 1));
            for i in (0..N - 1).rev() {
                p.put(i, p.at(i + 1) + (q.at(i) - q.at(i + 1)) / cum.at(i));
            }
            for i in 1..N {
                let band = params.r_h.at(i) - params.r_h.at(i - 1);
                p.put(
                    i,
                    clamp_or(p.at(i), p.at(i - 1) - band, p.at(i - 1) + band, p.at(i - 1)),
                );
            }
        }
        let mut carried = *params;
        carried.y0 = p;
        match MpiInverse::new(carried) {
            Ok(inv) => Ok(inv),
            // Rounding pushed the projected state a hair outside a band (or
            // overflowed): restart from the configured initial state.
            Err(_) => MpiInverse::new(*params).in_section("hysteresis"),
        }
    }

    /// Back to the state after construction (inverse model at
    /// `hysteresis.y0`, filters, estimates and fault state reset).
    pub fn reset(&mut self) {
        if let Ok(inv) = MpiInverse::new(self.config.hysteresis) {
            self.inverse = inv;
        }
        self.last_slope = None;
        self.rate_filter.reset(T::zero());
        self.projection.reset();
        if let Some(e) = self.estimator.as_mut() {
            e.reset();
        }
        self.guard.reset();
        self.integral = T::zero();
        self.valve = Valve::Charging;
        self.started = false;
    }

    /// The current estimate `^gamma = [K_c1, K_c0]` [m^3/(s Pa)].
    pub fn gamma_hat(&self) -> [T; 2] {
        let e = self.projection.estimate();
        let s = T::of(L_PER_S_BAR);
        [e[0] * s, e[1] * s]
    }

    /// A snapshot of the state.
    pub fn state(&self) -> SoftRotaryState<T, N> {
        SoftRotaryState {
            gamma_hat: self.gamma_hat(),
            integral: self.integral,
            inverse_input: self.inverse.input(),
            inverse_output: self.inverse.output(),
            inverse_plays: self.inverse.state(),
            rate_filter: self.rate_filter.output(),
            volume: self.estimator.map(|e| e.estimate()),
            valve: self.valve,
            started: self.started,
        }
    }

    /// [`MpiInverse::slope`] of the inverse model at its present state,
    /// taken from the last good tick when it asked for the same direction.
    fn inverse_slope(&self, rising: bool) -> T {
        match self.last_slope {
            Some((r, slope)) if r == rising => slope,
            _ => self.inverse.slope(rising),
        }
    }

    /// Checks a tick's inputs; the empty set means good.
    fn check(
        &self,
        meas: &SoftRotaryMeasurement<T>,
        reference: &SoftRotaryReference<T>,
        dt: T,
    ) -> FaultFlags {
        let c = &self.config;
        let mut cause = FaultFlags::NONE;
        if !period_ok(dt) {
            cause |= FaultFlags::BAD_PERIOD;
        }
        // The bounds are finite (validated), so these comparisons, written
        // so that NaN fails them, also refuse NaN and +-inf.
        let in_p = |p: T| p >= c.pressure_min && p <= c.pressure_max;
        let in_theta = |th: T| th >= c.theta_min && th <= c.theta_max;
        if !in_theta(meas.theta_rad) || !in_p(meas.pressure) || !in_p(meas.p_reg) {
            cause |= FaultFlags::BAD_MEASUREMENT;
        }
        // A reference outside the plausible rotation range, or with a rate
        // whose feedforward `slope * theta_d'` overflows, would give a
        // non-finite feedforward (Psi^-1 of 1e308 is NaN). The slope is
        // finite and > 0, so the product is also non-finite for a NaN or
        // infinite rate.
        let rising = reference.theta_rate_rad_s >= T::zero();
        if !in_theta(reference.theta_rad)
            || !(self.inverse_slope(rising) * reference.theta_rate_rad_s).is_finite()
        {
            cause |= FaultFlags::BAD_REFERENCE;
        }
        cause
    }

    /// The diagnostics of a tick on which the law did not run.
    fn held_diag(&self, flags: FaultFlags) -> SoftRotaryDiagnostics<T> {
        let (volume, volume_rate) = self.volume_now();
        SoftRotaryDiagnostics {
            p_ff: self.inverse.output(),
            p_int: self.integral,
            valve: self.valve,
            gamma_hat: self.gamma_hat(),
            volume,
            volume_rate,
            flags,
            ..Default::default()
        }
    }

    fn volume_now(&self) -> (T, T) {
        match (self.estimator, self.config.volume) {
            (Some(e), _) => {
                let v = e.estimate();
                (v.volume, v.volume_rate)
            }
            (None, VolumeMode::Fixed { volume }) => (volume, T::zero()),
            (None, VolumeMode::Variable(v)) => (v.k_l1 * v.initial_distance + v.k_l0, T::zero()),
        }
    }

    /// One control tick (module doc): measurements, reference, period `dt`
    /// \[s\]. Never panics, never allocates; `u1`, `u2` are finite, in
    /// `[0, duty_max]`, and at most one is non-zero, for any input including
    /// NaN and infinities. Bad inputs (see the module doc) update no state
    /// and give the held or the safe command with the cause flagged.
    pub fn update(
        &mut self,
        meas: &SoftRotaryMeasurement<T>,
        reference: &SoftRotaryReference<T>,
        dt: T,
    ) -> SoftRotaryOutput<T> {
        let cause = self.check(meas, reference, dt);
        if !cause.is_empty() {
            let g = self.guard.bad_tick(cause);
            return self.output(g.command[0], self.held_diag(g.flags));
        }
        let c = &self.config;
        let zero = T::zero();
        let mut flags = FaultFlags::NONE;

        // Volume and its rate.
        let (volume, volume_rate, tof) = match self.estimator.as_mut() {
            Some(est) => {
                est.predict(dt);
                let outcome = est.update(meas.tof_distance);
                let degraded = match outcome {
                    UpdateOutcome::Accepted { .. } => false,
                    UpdateOutcome::Missing => meas.tof_distance.is_some(),
                    _ => true,
                };
                if degraded {
                    flags |= FaultFlags::ESTIMATOR_DEGRADED;
                }
                let e = est.estimate();
                (e.volume, e.volume_rate, Some(outcome))
            }
            None => match c.volume {
                VolumeMode::Fixed { volume } => (volume, zero, None),
                // Unreachable (a variable mode always has an estimator).
                VolumeMode::Variable(v) => (v.k_l1 * v.initial_distance + v.k_l0, zero, None),
            },
        };

        // Outer loop: desired pressure and its rate (eq. 16, corrected).
        let theta = meas.theta_rad;
        if !self.started {
            self.rate_filter.reset(theta);
            self.started = true;
        }
        let theta_rate = self.rate_filter.update(dt, theta).vel;
        let p_ff = self.inverse.inverse(reference.theta_rad);
        let rising = reference.theta_rate_rad_s >= zero;
        let inverse_slope = self.inverse.slope(rising);
        self.last_slope = Some((rising, inverse_slope));
        let p_ff_rate = inverse_slope * reference.theta_rate_rad_s;
        let e = reference.theta_rad - theta;
        let e_rate = reference.theta_rate_rad_s - theta_rate;
        let p_prop = c.k_p * e;
        let base = c.p_atm + p_ff + p_prop;
        let unclipped = self.integral + c.k_i * e * dt;
        let candidate = clamp_or(
            unclipped,
            -c.integral_limit,
            c.integral_limit,
            self.integral,
        );
        let trial = base + candidate;
        let winds_up = (trial > c.p_d_max && e > zero) || (trial < c.p_d_min && e < zero);
        let integral = if winds_up { self.integral } else { candidate };
        // The integral term's actual rate over this tick.
        let integral_rate = if integral == unclipped {
            c.k_i * e
        } else {
            (integral - self.integral) / dt
        };
        let p_d_raw = base + integral;
        let p_d = clamp_or(p_d_raw, c.p_d_min, c.p_d_max, c.p_d_min);
        let p_d_limited = p_d != p_d_raw;
        let p_d_rate = if p_d_limited {
            zero
        } else {
            p_ff_rate + c.k_p * e_rate + integral_rate
        };

        // Inner loop coefficients (eq. 17).
        let p = meas.pressure;
        let v_guard = if volume > c.chamber.min_volume {
            volume
        } else {
            c.chamber.min_volume
        };
        let inv_v = T::one() / v_guard;
        // K_u = k R T / V * rho0 sqrt(T0/T) p_up f (the temperature factor
        // of `Iso6358::flow_per_conductance` is a constant here).
        let kappa = self.krt_flow * inv_v;
        let k_u1 = kappa * self.iso.pressure_term(meas.p_reg, p);
        let k_u2 = kappa * self.iso.pressure_term(p, c.p_atm);
        let k_v = c.chamber.heat_ratio * p * inv_v;
        let volume_term = k_v * volume_rate;
        let s = p - p_d;
        let drive = p_d_rate + volume_term;
        let required_rate = drive - c.k * s;

        // Valve selection with a hysteresis band.
        let valve = match self.valve {
            Valve::Charging if required_rate < -c.switch_band => Valve::Exhausting,
            Valve::Exhausting if required_rate > c.switch_band => Valve::Charging,
            v => v,
        };
        let (k_u, sigma) = match valve {
            Valve::Charging => (k_u1, T::one()),
            Valve::Exhausting => (k_u2, -T::one()),
        };

        // ARC law of the active valve (eq. 18-19 / 21-22).
        let gh = self.gamma_hat();
        let dg = [
            c.gamma_max[0] - c.gamma_min[0],
            c.gamma_max[1] - c.gamma_min[1],
        ];
        let able = k_u * c.gamma_max[0] > T::of(K_U_FLOOR);
        let (u_f, u_s1, u_s2, h, u_raw, psi) = if able {
            // One division: 1/(K_u ^gamma_1), and 1/K_u from it.
            let inv_kg = T::one() / (k_u * gh[0]);
            let u_f = (k_u * gh[1] + sigma * drive) * inv_kg;
            let psi = [sigma * k_u * u_f, -sigma * k_u];
            let h = psi[0].abs() * dg[0] + psi[1].abs() * dg[1] + k_v * c.delta_v_max;
            // -sigma S / (K_u gamma_1,min)
            let w = -sigma * s * (inv_kg * gh[0]) * self.inv_g1min;
            let u_s1 = c.k * w;
            let u_s2 = h * h * self.inv_4eps * w;
            (u_f, u_s1, u_s2, h, u_f + u_s1 + u_s2, psi)
        } else {
            (zero, zero, zero, zero, zero, [zero, zero])
        };
        let u = clamp_or(u_raw, zero, c.duty_max, zero);
        if !able || u != u_raw {
            flags |= FaultFlags::SATURATED;
        }
        let adapting = able && u == u_raw && u_raw * gh[0] >= gh[1];

        // A law that overflowed (u_raw NaN or +-inf, from absurd but finite
        // inputs) is a bad tick, not a saturation: nothing is committed.
        let law = if u_raw.is_finite() { sigma * u } else { u_raw };
        // The output is built before the calls below and returned as is:
        // its fields are stored once, where the caller receives them, not
        // kept live across the calls and copied at the end.
        let mut out = SoftRotaryOutput {
            u1: zero,
            u2: zero,
            diag: SoftRotaryDiagnostics {
                p_d,
                p_d_rate,
                p_ff,
                p_ff_rate,
                inverse_slope,
                p_prop,
                p_int: integral,
                p_d_limited,
                theta_rate,
                s,
                k_u1,
                k_u2,
                k_v,
                volume_term,
                required_rate,
                valve,
                u_f,
                u_s1,
                u_s2,
                h,
                u_raw,
                gamma_hat: gh,
                projection_active: [false; 2],
                adapting: false,
                volume,
                volume_rate,
                tof,
                flags,
            },
        };
        let g = self.guard.good_tick([law], flags);
        out.diag.flags = g.flags;
        (out.u1, out.u2) = self.duties(g.command[0]);
        // A law that overflowed commits nothing else (module doc). While
        // the command ramps back after a fault the valve does not get the
        // law's duty: no adaptation on those ticks.
        if !g.flags.contains(FaultFlags::NONFINITE_COMMAND) {
            self.integral = integral;
            self.valve = valve;
            if adapting && !g.flags.contains(FaultFlags::RECOVERING) {
                let ss = s * T::of(S_SCALE);
                let ps = T::of(PSI_SCALE);
                let tau = SVector::<T, 2>::new(psi[0] * ps * ss, psi[1] * ps * ss);
                let step = self.projection.update(&tau, dt);
                out.diag.projection_active = step.active;
                out.diag.adapting = step.updated;
            }
        }
        out
    }

    /// Splits the signed command into the two duties (at most one > 0).
    fn output(&self, v: T, diag: SoftRotaryDiagnostics<T>) -> SoftRotaryOutput<T> {
        let (u1, u2) = self.duties(v);
        SoftRotaryOutput { u1, u2, diag }
    }

    /// The two duties `(u_1, u_2) = (max(v, 0), max(-v, 0))` of the signed
    /// command `v`, clipped to `duty_max` (NaN: both closed).
    #[inline(always)]
    fn duties(&self, v: T) -> (T, T) {
        let d = self.config.duty_max;
        let zero = T::zero();
        let v = clamp_or(v, -d, d, zero);
        (
            if v > zero { v } else { zero },
            if v < zero { -v } else { zero },
        )
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::chamber::{Adiabatic, GasStream};
    use crate::hysteresis::Mpi;
    use crate::trajectory::{Sine, SineConfig, Trajectory};
    use crate::valve::PwmValve;
    use crate::volume::K_L0_SEED001;
    use proptest::prelude::*;
    use std::vec::Vec;

    const DEG: f64 = core::f64::consts::PI / 180.0;
    /// Control period \[s\] and plant substeps per tick (20 kHz Euler).
    const DT: f64 = 1.0e-3;
    const SUB: usize = 20;
    /// Regulator pressure [Pa abs] (about 100 kPa gauge).
    const P_REG: f64 = 2.0e5;
    /// True valve coefficients [l/(s bar)]: inside the bounds, away from the
    /// initial estimate (the midpoints 0.57055, 0.03785).
    const KC1_TRUE: f64 = 0.5720;
    const KC0_TRUE: f64 = 0.0560;

    /// xorshift64* with a Box-Muller normal: seeded test noise.
    struct Rng(u64);
    impl Rng {
        fn uniform(&mut self) -> f64 {
            let mut x = self.0;
            x ^= x >> 12;
            x ^= x << 25;
            x ^= x >> 27;
            self.0 = x;
            (x.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn normal(&mut self) -> f64 {
            let u1 = self.uniform().max(1e-300);
            let u2 = self.uniform();
            (-2.0 * u1.ln()).sqrt() * (core::f64::consts::TAU * u2).cos()
        }
    }

    /// The soft actuator plant (f64): adiabatic chamber (seed 001 eq. 3,
    /// `chamber::Adiabatic`) whose volume follows the rotation,
    /// `V = K_l1 l + K_l0`, `l = L0 + K_L theta` (the `volume` preset's
    /// coefficients), two PWM valves averaged over the period with the true
    /// coefficients, and the rotation a first-order lag of the forward MPI
    /// model (Table II, SI) of the gauge pressure. Explicit Euler.
    struct Plant {
        p: f64,
        theta: f64,
        mpi: Mpi<f64, 10, 10>,
        charge: PwmValve<f64>,
        exhaust: PwmValve<f64>,
        gas: Adiabatic<f64>,
        /// Lag of the rotation \[s\].
        tau: f64,
        /// Rotation-independent volume instead of the soft chamber.
        rigid: Option<f64>,
    }

    const L0: f64 = 0.085;
    /// Distance per rotation [m/rad]: 60 mm over 120 deg.
    const K_L: f64 = 0.060 / (120.0 * DEG);

    impl Plant {
        /// At rest at rotation `theta0` on the virgin loading curve.
        fn new(theta0: f64) -> Self {
            let params = MpiParams::<f64, 10, 10>::seed001_table2_si();
            let p_gauge = MpiInverse::new(params).unwrap().inverse(theta0);
            let mut mpi = Mpi::new(params).unwrap();
            let theta = mpi.forward(p_gauge);
            let valve = PwmValve::new(
                PwmValveConfig::with_coefficients_l_per_s_bar(KC1_TRUE, KC0_TRUE, 0.35)
                    .with_laminar_ratio(0.995),
            )
            .unwrap();
            Self {
                p: P_ATM + p_gauge,
                theta,
                mpi,
                charge: valve,
                exhaust: valve,
                gas: Adiabatic::new(AdiabaticConfig::air()).unwrap(),
                tau: 0.05,
                rigid: None,
            }
        }
        fn distance(&self) -> f64 {
            L0 + K_L * self.theta
        }
        fn volume(&self) -> f64 {
            self.rigid
                .unwrap_or(K_L1_SEED001 * self.distance() + K_L0_SEED001)
        }
        /// Advances one control period with the duties held.
        fn step(&mut self, u1: f64, u2: f64) {
            let h = DT / SUB as f64;
            for _ in 0..SUB {
                let target = self.mpi.forward(self.p - P_ATM);
                let rate = (target - self.theta) / self.tau;
                let v = self.volume();
                let v_rate = if self.rigid.is_some() {
                    0.0
                } else {
                    K_L1_SEED001 * K_L * rate
                };
                let q1 = self.charge.charge_flow(u1, P_REG, self.p, T_REF);
                let q2 = self.exhaust.exhaust_flow(u2, self.p, P_ATM, T_REF);
                let dp = self.gas.pressure_rate(
                    self.p,
                    GasStream {
                        mass_flow: q1,
                        temperature: T_REF,
                    },
                    GasStream {
                        mass_flow: q2,
                        temperature: T_REF,
                    },
                    v,
                    v_rate,
                );
                self.p += h * dp;
                self.theta += h * rate;
            }
        }
    }

    /// The smooth reference: 20 -> 80 -> 20 deg, raised cosine at `hz`.
    fn sine(hz: f64) -> Sine<f64> {
        Sine::new(SineConfig {
            amplitude: 30.0 * DEG,
            frequency_hz: hz,
            phase: -core::f64::consts::FRAC_PI_2,
            offset: 50.0 * DEG,
        })
        .unwrap()
    }

    /// Noise and sampling of one closed-loop run.
    #[derive(Clone, Copy)]
    struct Sensors {
        /// Pressure noise std \[Pa\].
        p_std: f64,
        /// ToF noise std \[m\].
        tof_std: f64,
        /// Control ticks per ToF sample.
        tof_every: usize,
        /// Spike window \[s\]: samples replaced by scattered spikes.
        spikes: Option<(f64, f64)>,
    }

    const CLEAN: Sensors = Sensors {
        p_std: 0.0,
        tof_std: 0.0,
        tof_every: 33,
        spikes: None,
    };

    /// One tick's record.
    #[derive(Clone, Copy)]
    struct Rec {
        t: f64,
        theta: f64,
        theta_d: f64,
        /// The plant's chamber volume [m^3].
        v_true: f64,
        u1: f64,
        u2: f64,
        diag: SoftRotaryDiagnostics<f64>,
    }

    /// Runs a closed loop of `secs` seconds with the controller in `T`.
    fn run<T: Real>(
        config: SoftRotaryConfig<T>,
        reference: &dyn Fn(f64) -> (f64, f64),
        secs: f64,
        sensors: Sensors,
        plant: &mut Plant,
    ) -> Vec<Rec> {
        let mut ctrl = SoftRotary::new(config).unwrap();
        let mut rng = Rng(0x5eed_0001);
        let n = (secs / DT).round() as usize;
        let mut out = Vec::with_capacity(n);
        for k in 0..n {
            let t = k as f64 * DT;
            let (th_d, th_d_rate) = reference(t);
            let mut tof = None;
            if k % sensors.tof_every == 0 {
                let mut l = plant.distance() + sensors.tof_std * rng.normal();
                if let Some((a, b)) = sensors.spikes {
                    if t >= a && t < b {
                        // A hand in the beam: scattered short readings.
                        l = 0.082 + 0.02 * rng.uniform();
                    }
                }
                tof = Some(T::of(l));
            }
            let meas = SoftRotaryMeasurement {
                theta_rad: T::of(plant.theta),
                pressure: T::of(plant.p + sensors.p_std * rng.normal()),
                p_reg: T::of(P_REG),
                tof_distance: tof,
            };
            let r = SoftRotaryReference {
                theta_rad: T::of(th_d),
                theta_rate_rad_s: T::of(th_d_rate),
            };
            let o = ctrl.update(&meas, &r, T::of(DT));
            let (u1, u2) = (o.u1.to_f64(), o.u2.to_f64());
            out.push(Rec {
                t,
                theta: plant.theta,
                theta_d: th_d,
                v_true: plant.volume(),
                u1,
                u2,
                diag: to_f64(&o.diag),
            });
            plant.step(u1, u2);
        }
        out
    }

    fn to_f64<T: Real>(d: &SoftRotaryDiagnostics<T>) -> SoftRotaryDiagnostics<f64> {
        let f = |x: T| x.to_f64();
        SoftRotaryDiagnostics {
            p_d: f(d.p_d),
            p_d_rate: f(d.p_d_rate),
            p_ff: f(d.p_ff),
            p_ff_rate: f(d.p_ff_rate),
            inverse_slope: f(d.inverse_slope),
            p_prop: f(d.p_prop),
            p_int: f(d.p_int),
            p_d_limited: d.p_d_limited,
            theta_rate: f(d.theta_rate),
            s: f(d.s),
            k_u1: f(d.k_u1),
            k_u2: f(d.k_u2),
            k_v: f(d.k_v),
            volume_term: f(d.volume_term),
            required_rate: f(d.required_rate),
            valve: d.valve,
            u_f: f(d.u_f),
            u_s1: f(d.u_s1),
            u_s2: f(d.u_s2),
            h: f(d.h),
            u_raw: f(d.u_raw),
            gamma_hat: d.gamma_hat.map(f),
            projection_active: d.projection_active,
            adapting: d.adapting,
            volume: f(d.volume),
            volume_rate: f(d.volume_rate),
            tof: d.tof.map(|o| match o {
                UpdateOutcome::Accepted { nis } => UpdateOutcome::Accepted { nis: f(nis) },
                UpdateOutcome::Rejected { nis } => UpdateOutcome::Rejected { nis: f(nis) },
                UpdateOutcome::OutOfRange => UpdateOutcome::OutOfRange,
                UpdateOutcome::Reacquired => UpdateOutcome::Reacquired,
                UpdateOutcome::Missing => UpdateOutcome::Missing,
            }),
            flags: d.flags,
        }
    }

    fn sine_ref(hz: f64) -> impl Fn(f64) -> (f64, f64) {
        let s = sine(hz);
        move |t| {
            let r = s.sample(t);
            (r.pos, r.vel)
        }
    }

    /// RMS of `x` over the records with `t >= from`.
    fn rms(recs: &[Rec], from: f64, x: impl Fn(&Rec) -> f64) -> f64 {
        let v: Vec<f64> = recs.iter().filter(|r| r.t >= from).map(x).collect();
        (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
    }

    /// The invariants every tick must satisfy: duties in `[0, duty_max]`, at
    /// most one open, `^gamma` inside its bounds.
    fn check_invariants(recs: &[Rec], cfg: &SoftRotaryConfig<f64>) {
        for r in recs {
            assert!(r.u1.is_finite() && r.u2.is_finite());
            assert!(
                (0.0..=cfg.duty_max).contains(&r.u1),
                "u1 {} at {}",
                r.u1,
                r.t
            );
            assert!(
                (0.0..=cfg.duty_max).contains(&r.u2),
                "u2 {} at {}",
                r.u2,
                r.t
            );
            assert!(r.u1 == 0.0 || r.u2 == 0.0, "both open at {}", r.t);
            for j in 0..2 {
                // The f32 estimate, widened, may sit on an f32-rounded bound.
                let tol = 1e-6 * cfg.gamma_max[j];
                assert!(
                    r.diag.gamma_hat[j] >= cfg.gamma_min[j] - tol
                        && r.diag.gamma_hat[j] <= cfg.gamma_max[j] + tol,
                    "gamma_hat[{j}] = {} at {}",
                    r.diag.gamma_hat[j],
                    r.t
                );
            }
        }
    }

    /// A mid-stroke volume for the fixed-volume mode: the soft chamber at
    /// 50 deg.
    fn mid_volume() -> f64 {
        K_L1_SEED001 * (L0 + K_L * 50.0 * DEG) + K_L0_SEED001
    }

    fn fixed_config(volume: f64) -> SoftRotaryConfig<f64> {
        SoftRotaryConfig::seed001().with_volume_mode(VolumeMode::Fixed { volume })
    }

    fn meas(theta: f64, p: f64) -> SoftRotaryMeasurement<f64> {
        SoftRotaryMeasurement {
            theta_rad: theta,
            pressure: p,
            p_reg: P_REG,
            tof_distance: None,
        }
    }

    fn reference(theta: f64, rate: f64) -> SoftRotaryReference<f64> {
        SoftRotaryReference {
            theta_rad: theta,
            theta_rate_rad_s: rate,
        }
    }

    #[test]
    fn preset_is_the_seed_in_si() {
        let c = SoftRotaryConfig::<f64>::seed001();
        c.validate().unwrap();
        // 1.5 kPa/deg and 1.5 kPa/(deg s).
        assert!((c.k_p * DEG - 1500.0).abs() < 1e-9);
        assert!((c.k_i * DEG - 1500.0).abs() < 1e-9);
        assert_eq!(c.k, 15.0);
        assert_eq!(c.duty_max, 1.0);
        // Gamma = 10 in (l/(s bar))^2 / MPa^2.
        for g in c.adaptation_gain {
            assert!((g * GAMMA_SCALE - 10.0).abs() < 1e-12);
        }
        let lsb = |x: f64| x / L_PER_S_BAR;
        assert!((lsb(c.gamma_min[0]) - 0.5661).abs() < 1e-12);
        assert!((lsb(c.gamma_min[1]) - 0.0073).abs() < 1e-12);
        assert!((lsb(c.gamma_max[0]) - 0.5750).abs() < 1e-12);
        assert!((lsb(c.gamma_max[1]) - 0.0684).abs() < 1e-12);
        // The initial estimate is the middle of the box.
        let ctrl = SoftRotary::new(c).unwrap();
        let g = ctrl.gamma_hat();
        assert!((lsb(g[0]) - 0.5 * (0.5661 + 0.5750)).abs() < 1e-12);
        assert!((lsb(g[1]) - 0.5 * (0.0073 + 0.0684)).abs() < 1e-12);
        // f32 instantiates the same preset.
        SoftRotary::new(SoftRotaryConfig::<f32>::seed001()).unwrap();
    }

    #[test]
    fn validation_names_the_field() {
        let good = SoftRotaryConfig::<f64>::seed001();
        type Edit = fn(&mut SoftRotaryConfig<f64>);
        let cases: [(Edit, &str, ErrorKind); 16] = [
            (
                |c| c.hysteresis.w_h[0] = 0.0,
                "hysteresis.w_h",
                ErrorKind::NotPositive,
            ),
            (|c| c.k_p = -1.0, "k_p", ErrorKind::Negative),
            (|c| c.k_i = f64::NAN, "k_i", ErrorKind::NotFinite),
            (
                |c| c.rate_filter_hz = 0.0,
                "rate_filter_hz",
                ErrorKind::NotPositive,
            ),
            (|c| c.k = 0.0, "k", ErrorKind::NotPositive),
            (|c| c.epsilon = -1.0, "epsilon", ErrorKind::NotPositive),
            (
                |c| c.adaptation_gain[1] = 0.0,
                "adaptation_gain",
                ErrorKind::NotPositive,
            ),
            (
                |c| c.gamma_min[0] = 1.0,
                "gamma_min",
                ErrorKind::BoundsReversed,
            ),
            (
                |c| c.gamma_max[1] = 0.6e-8,
                "gamma_max",
                ErrorKind::NotInvertible,
            ),
            (
                |c| c.valve.k_c1 = 0.58e-8,
                "valve.k_c1",
                ErrorKind::OutOfRange,
            ),
            (|c| c.valve.b = 1.0, "valve.b", ErrorKind::OutOfRange),
            (
                |c| c.chamber.min_volume = 0.0,
                "chamber.min_volume",
                ErrorKind::NotPositive,
            ),
            (|c| c.duty_max = 1.5, "duty_max", ErrorKind::OutOfRange),
            (|c| c.p_d_max = 0.5e5, "p_d_min", ErrorKind::BoundsReversed),
            (
                |c| c.volume = VolumeMode::Fixed { volume: 0.0 },
                "volume.volume",
                ErrorKind::NotPositive,
            ),
            (
                |c| c.fault.latch_after = 0,
                "fault.latch_after",
                ErrorKind::NotPositive,
            ),
        ];
        for (edit, path, kind) in cases {
            let mut c = good;
            edit(&mut c);
            let e = SoftRotary::new(c).unwrap_err();
            assert!(e.is_at(path), "{path}: got {e}");
            assert_eq!(e.kind, kind, "{path}");
        }
        let mut c = good;
        if let VolumeMode::Variable(ref mut v) = c.volume {
            v.gate_nis = 0.0;
        }
        assert!(SoftRotary::new(c).unwrap_err().is_at("volume.gate_nis"));
    }

    /// One tick's terms recomputed from the documented formulas (eq. 17-22
    /// with erratum 6), for both valves; plugging the duty into eq. 17 with
    /// the estimates as the truth gives `S' = -(^gamma_1/gamma_1,min)
    /// (K + h^2/(4 eps)) S`.
    #[test]
    fn arc_terms_follow_eq18_and_the_derived_exhausting_law() {
        let v = mid_volume();
        let c = fixed_config(v);
        let (k, r, t) = (1.4, 287.0, T_REF);
        let iso = Iso6358::new(c.iso()).unwrap();
        for (p, want) in [(1.20e5, Valve::Charging), (1.60e5, Valve::Exhausting)] {
            let mut ctrl = SoftRotary::new(c).unwrap();
            // theta_d = theta = 45 deg, at rest: P_d = P_atm + Psi^-1(45 deg).
            let th = 45.0 * DEG;
            let o = ctrl.update(&meas(th, p), &reference(th, 0.0), DT);
            let d = o.diag;
            let p_ff = MpiInverse::new(c.hysteresis).unwrap().inverse(th);
            assert!((d.p_ff - p_ff).abs() < 1e-9);
            assert!((d.p_d - (P_ATM + p_ff)).abs() < 1e-6);
            assert_eq!(d.p_d_rate, 0.0);
            let s = p - d.p_d;
            assert!((d.s - s).abs() < 1e-6);
            assert_eq!(d.valve, want);
            // The estimate the law used (update adapts it afterwards).
            let g = d.gamma_hat;
            let ku1 = k * r * t / v * iso.flow_per_conductance(P_REG, p, t);
            let ku2 = k * r * t / v * iso.flow_per_conductance(p, P_ATM, t);
            // The same as the seed's rho0 k R T0 / V * P f(P, ...) at T = T0.
            let f2 = iso.flow_function(P_ATM / p);
            assert!((ku2 - 1.185 * k * r * t / v * p * f2).abs() < 1e-9 * ku2);
            assert!((d.k_u1 - ku1).abs() < 1e-9 * ku1);
            assert!((d.k_u2 - ku2).abs() < 1e-9 * ku2);
            let kv = k * p / v;
            assert!((d.k_v - kv).abs() < 1e-9 * kv);
            let dg = [
                c.gamma_max[0] - c.gamma_min[0],
                c.gamma_max[1] - c.gamma_min[1],
            ];
            let (uf, us1, us2, h, ku) = if want == Valve::Charging {
                let uf = ku1 * g[1] / (ku1 * g[0]);
                let h = (ku1 * uf).abs() * dg[0] + ku1 * dg[1] + kv * c.delta_v_max;
                let den = ku1 * c.gamma_min[0];
                (
                    uf,
                    -c.k * s / den,
                    -h * h * s / (4.0 * c.epsilon * den),
                    h,
                    ku1,
                )
            } else {
                let uf = ku2 * g[1] / (ku2 * g[0]);
                let h = (ku2 * uf).abs() * dg[0] + ku2 * dg[1] + kv * c.delta_v_max;
                let den = ku2 * c.gamma_min[0];
                (
                    uf,
                    c.k * s / den,
                    h * h * s / (4.0 * c.epsilon * den),
                    h,
                    ku2,
                )
            };
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + b.abs());
            assert!(close(d.u_f, uf) && close(d.u_s1, us1) && close(d.u_s2, us2));
            assert!(close(d.h, h));
            let u = uf + us1 + us2;
            assert!(u > 0.0 && u < 1.0, "unsaturated case: {u}");
            let (u1, u2) = if want == Valve::Charging {
                (u, 0.0)
            } else {
                (0.0, u)
            };
            assert!(close(o.u1, u1) && close(o.u2, u2));
            // Eq. 17 with gamma = ^gamma, dl/dt = 0, P_d' = 0.
            let s_rate = if want == Valve::Charging {
                ku * (g[0] * u - g[1])
            } else {
                -ku * (g[0] * u - g[1])
            };
            let designed = -(g[0] / c.gamma_min[0]) * (c.k + h * h / (4.0 * c.epsilon)) * s;
            assert!(
                (s_rate - designed).abs() < 1e-6 * designed.abs(),
                "{s_rate} vs {designed}"
            );
            // The error shrinks: charging when the pressure is low,
            // exhausting when it is high.
            assert!(s_rate * s < 0.0);
        }
    }

    /// Rigid chamber (rotation-independent volume), fixed-volume mode with
    /// that exact volume, PI off (so `P_d' = dPsi^-1(theta_d)/dt` is exact):
    /// the true model, the only uncertainty is `gamma`, inside its bounds.
    /// After a step of the reference (up: charging, down: exhausting), on
    /// the interval where that valve acts alone, unclipped and above the
    /// true dead duty, the measured one-tick map `S_{k+1} = c_k S_k + b_k`
    /// satisfies the lemma's conditions (module doc) on every tick, and
    /// `V_1 = S^2/2` obeys eq. 23b at every tick.
    #[test]
    fn pressure_error_obeys_eq23b_on_a_one_valve_interval() {
        let v = mid_volume();
        let mut c = fixed_config(v);
        c.k_p = 0.0;
        c.k_i = 0.0;
        let dead_true = KC0_TRUE / KC1_TRUE;
        for (from, to, valve) in [
            (20.0, 70.0, Valve::Charging),
            (70.0, 35.0, Valve::Exhausting),
        ] {
            let mut plant = Plant::new(from * DEG);
            plant.rigid = Some(v);
            let step = |t: f64| {
                if t < 0.1 {
                    (from * DEG, 0.0)
                } else {
                    (to * DEG, 0.0)
                }
            };
            let recs = run(c, &step, 0.4, CLEAN, &mut plant);
            check_invariants(&recs, &c);
            let acts = |r: &Rec| {
                let u = r.u1 + r.u2;
                r.diag.valve == valve && u == r.diag.u_raw && u >= dead_true && u < c.duty_max
            };
            // The interval: from the first such tick after the step to the
            // last one before it first stops (or the end of the run).
            let k0 = (100..recs.len()).find(|&k| acts(&recs[k])).unwrap();
            let k1 = (k0..recs.len() - 1)
                .find(|&k| !acts(&recs[k]))
                .unwrap_or(recs.len() - 1);
            assert!(k1 - k0 >= 30, "{valve:?}: interval of {} ticks", k1 - k0);
            let g1 = KC1_TRUE * L_PER_S_BAR;
            let q = (-2.0 * c.k * DT).exp();
            let rhs = c.epsilon / c.k * (1.0 - q);
            let mut worst = 0.0f64;
            for k in k0..k1 {
                let d = &recs[k].diag;
                let a = g1 / c.gamma_min[0] * (c.k + d.h * d.h / (4.0 * c.epsilon));
                let ck = 1.0 - a * DT;
                let bk = recs[k + 1].diag.s - ck * d.s;
                assert!(ck >= 0.0 && ck * ck < q, "{valve:?} tick {k}: c = {ck}");
                let lhs = bk * bk * q / (q - ck * ck);
                worst = worst.max(lhs / rhs);
                assert!(lhs <= rhs, "{valve:?} tick {k}: {lhs} > {rhs}");
            }
            // The bound itself (eq. 23b), at every tick of the interval.
            let v0 = 0.5 * recs[k0].diag.s.powi(2);
            for (i, r) in recs[k0..=k1].iter().enumerate() {
                let t = i as f64 * DT;
                let e = (-2.0 * c.k * t).exp();
                let bound = v0 * e + c.epsilon / (2.0 * c.k) * (1.0 - e);
                let v1 = 0.5 * r.diag.s.powi(2);
                assert!(
                    v1 <= bound,
                    "{valve:?} tick {}: V1 = {v1} > {bound}",
                    k0 + i
                );
            }
            // A large initial error (well above the ultimate bound
            // sqrt(eps/K) = 8.2 kPa, so the bound has teeth), of the sign
            // that calls for this valve, and a small final one.
            let s0 = recs[k0].diag.s;
            let s1 = recs[k1].diag.s.abs();
            assert!(s0.abs() > 1.5 * (c.epsilon / c.k).sqrt(), "{valve:?}: {s0}");
            assert_eq!(s0 < 0.0, valve == Valve::Charging);
            assert!(s1 < 0.1 * (c.epsilon / c.k).sqrt(), "{valve:?}: {s1}");
            std::println!(
                "eq. 23b, {valve:?}: {} ticks, |S| {:.0} -> {s1:.0} Pa, worst b-condition ratio {worst:.3}",
                k1 - k0,
                s0.abs()
            );
        }
    }

    const NOISY: Sensors = Sensors {
        p_std: 200.0,
        tof_std: 0.002,
        tof_every: 33,
        spikes: None,
    };

    fn tracking_metrics(recs: &[Rec], from: f64) -> (f64, f64, f64) {
        let e = rms(recs, from, |r| (r.theta - r.theta_d) / DEG);
        let s = rms(recs, from, |r| r.diag.s);
        let u = rms(recs, from, |r| r.u1 + r.u2);
        (e, s, u)
    }

    #[test]
    fn tracks_a_smooth_reference_f64() {
        let cfg = SoftRotaryConfig::<f64>::seed001();
        for (name, sensors) in [("clean", CLEAN), ("noisy", NOISY)] {
            let mut plant = Plant::new(20.0 * DEG);
            let recs = run(cfg, &sine_ref(0.25), 12.0, sensors, &mut plant);
            check_invariants(&recs, &cfg);
            // After the first cycle: rotation RMSE [deg], S RMS [Pa], PWM RMS.
            let (e, s, u) = tracking_metrics(&recs, 4.0);
            std::println!("f64 {name}: rotation RMSE {e:.3} deg, S RMS {s:.0} Pa, PWM RMS {u:.3}");
            assert!(e < 1.0, "{name}: rotation RMSE {e} deg");
            assert!(s < 2.0e3, "{name}: S RMS {s} Pa");
            assert!(recs.iter().any(|r| r.diag.adapting));
            assert!(recs.iter().any(|r| r.u1 > 0.0) && recs.iter().any(|r| r.u2 > 0.0));
        }
    }

    #[test]
    fn tracks_a_smooth_reference_f32() {
        let cfg = SoftRotaryConfig::<f32>::seed001();
        let cfg64 = SoftRotaryConfig::<f64>::seed001();
        let mut plant = Plant::new(20.0 * DEG);
        let recs = run(cfg, &sine_ref(0.25), 12.0, NOISY, &mut plant);
        check_invariants(&recs, &cfg64);
        let (e, s, u) = tracking_metrics(&recs, 4.0);
        std::println!("f32 noisy: rotation RMSE {e:.3} deg, S RMS {s:.0} Pa, PWM RMS {u:.3}");
        assert!(e < 1.0, "rotation RMSE {e} deg");
        assert!(s < 2.0e3, "S RMS {s} Pa");
        assert!(recs.iter().any(|r| r.diag.adapting));
    }

    /// Both volume modes on the same soft plant, sensors and reference; the
    /// PWM RMS of each is reported, not ranked.
    #[test]
    fn variable_and_fixed_volume_modes_both_run() {
        for (name, cfg) in [
            ("variable", SoftRotaryConfig::<f64>::seed001()),
            ("fixed", fixed_config(mid_volume())),
        ] {
            let mut plant = Plant::new(20.0 * DEG);
            let recs = run(cfg, &sine_ref(0.25), 12.0, NOISY, &mut plant);
            check_invariants(&recs, &cfg);
            let (e, s, u) = tracking_metrics(&recs, 4.0);
            std::println!(
                "{name} volume: rotation RMSE {e:.3} deg, S RMS {s:.0} Pa, PWM RMS {u:.3}"
            );
            assert!(e < 1.5, "{name}: rotation RMSE {e} deg");
            if name == "fixed" {
                assert!(recs.iter().all(|r| r.diag.volume == mid_volume()));
                assert!(recs.iter().all(|r| r.diag.volume_rate == 0.0));
            } else {
                // The estimate follows the soft chamber.
                let vmin = recs
                    .iter()
                    .map(|r| r.diag.volume)
                    .fold(f64::INFINITY, f64::min);
                let vmax = recs.iter().map(|r| r.diag.volume).fold(0.0, f64::max);
                assert!(vmax > 1.4 * vmin, "{vmin} .. {vmax}");
            }
        }
    }

    /// Bursts of scattered ToF readings (a hand in the beam): 0.5 s, and a
    /// 2 s stress case. The estimator rejects them, `ESTIMATOR_DEGRADED` is
    /// raised on those ticks and (nearly) no others, the law runs on through
    /// the burst on the prediction, the volume estimate recovers after it,
    /// and the tracking stays bounded: as good as without the burst for the
    /// short one; for the long one (2 s of constant-velocity prediction
    /// drifts the volume estimate to its range limits) degraded but stable,
    /// and as good as the baseline once the samples are back.
    #[test]
    fn tof_spike_burst_does_not_destabilise() {
        let cfg = SoftRotaryConfig::<f64>::seed001();
        let mut plant = Plant::new(20.0 * DEG);
        let base = run(cfg, &sine_ref(0.25), 12.0, NOISY, &mut plant);
        // (burst, allowed RMSE during it as a multiple of the baseline)
        for (burst, during_factor) in [((5.0, 5.5), 1.2), ((5.0, 7.0), 5.0)] {
            let spiky = Sensors {
                spikes: Some(burst),
                ..NOISY
            };
            let mut plant = Plant::new(20.0 * DEG);
            let recs = run(cfg, &sine_ref(0.25), 12.0, spiky, &mut plant);
            check_invariants(&recs, &cfg);
            let degraded: Vec<&Rec> = recs
                .iter()
                .filter(|r| r.diag.flags.contains(FaultFlags::ESTIMATOR_DEGRADED))
                .collect();
            // Most samples of the burst are gated out (a few may fall inside
            // the gate by chance).
            let samples = ((burst.1 - burst.0) / (33.0 * DT)) as usize;
            let inside = degraded
                .iter()
                .filter(|r| r.t >= burst.0 && r.t < burst.1)
                .count();
            assert!(inside > samples / 2, "{inside} of {samples}");
            // Outside the burst: the samples refused while the estimate
            // re-converges after it (the prediction drifted), and the
            // 3-sigma gate's ordinary false alarms (0.27 % of samples).
            let settle = burst.1 + 1.0;
            let stray = degraded
                .iter()
                .filter(|r| r.t < burst.0 || r.t >= settle)
                .count();
            let others = (12.0 - (settle - burst.0)) / (33.0 * DT);
            assert!((stray as f64) < 0.01 * others + 1.0, "{stray}");
            // The law ran on every tick (no bad tick, no latch).
            assert!(recs
                .iter()
                .all(|r| !r.diag.flags.contains(FaultFlags::BAD_INPUT)));
            // The volume estimate is back on the plant's volume.
            let v_err = rms(&recs, settle, |r| (r.diag.volume - r.v_true) / r.v_true);
            let v_err_base = rms(&base, settle, |r| (r.diag.volume - r.v_true) / r.v_true);
            assert!(v_err < 0.05 && v_err < 2.0 * v_err_base + 0.005, "{v_err}");
            let window = |recs: &[Rec], a: f64, b: f64| {
                let w: Vec<Rec> = recs
                    .iter()
                    .filter(|r| r.t >= a && r.t < b)
                    .copied()
                    .collect();
                rms(&w, a, |r| (r.theta - r.theta_d) / DEG)
            };
            let (a, b) = (burst.0, burst.1 + 0.5);
            let (e_base, e_burst) = (window(&base, a, b), window(&recs, a, b));
            let (e_base2, e_after) = (window(&base, 8.0, 12.0), window(&recs, 8.0, 12.0));
            std::println!(
                "ToF burst {:.1} s: {} degraded ticks ({inside} in the burst, {stray} stray), \
                 rotation RMSE {e_burst:.3} deg during (baseline {e_base:.3}), {e_after:.3} \
                 after (baseline {e_base2:.3}), volume error RMS after {v_err:.4}",
                burst.1 - burst.0,
                degraded.len()
            );
            assert!(
                e_burst < during_factor * e_base + 0.1,
                "{e_burst} vs {e_base}"
            );
            assert!(e_after < 1.2 * e_base2 + 0.1, "{e_after} vs {e_base2}");
            let p_max = recs
                .iter()
                .map(|r| r.diag.p_d + r.diag.s)
                .fold(0.0, f64::max);
            assert!(p_max < P_REG);
        }
    }

    /// Drives `ctrl` on the soft plant along the sine for `ticks` ticks
    /// (clean sensors, ToF every 33 ticks); returns the last output.
    fn drive(
        ctrl: &mut SoftRotary<f64>,
        plant: &mut Plant,
        t0: usize,
        ticks: usize,
    ) -> SoftRotaryOutput<f64> {
        let r = sine_ref(0.25);
        let mut last = None;
        for k in t0..t0 + ticks {
            let (th, rate) = r(k as f64 * DT);
            let mut m = meas(plant.theta, plant.p);
            if k % 33 == 0 {
                m.tof_distance = Some(plant.distance());
            }
            let o = ctrl.update(&m, &reference(th, rate), DT);
            plant.step(o.u1, o.u2);
            last = Some(o);
        }
        last.unwrap()
    }

    #[test]
    fn pi_raises_the_pressure_when_the_rotation_lags() {
        let c = SoftRotaryConfig::<f64>::seed001();
        let th_d = 45.0 * DEG;
        let lag = 0.05;
        let mut on = SoftRotary::new(c).unwrap();
        let mut lagging = SoftRotary::new(c).unwrap();
        let a = on
            .update(&meas(th_d, 1.3e5), &reference(th_d, 0.0), DT)
            .diag;
        let b = lagging
            .update(&meas(th_d - lag, 1.3e5), &reference(th_d, 0.0), DT)
            .diag;
        // P_d grows by K_p e + K_i e dt, P_d' by K_i e (first tick: the
        // rate filter starts at the sample, theta' = 0).
        let dp = b.p_d - a.p_d;
        assert!((dp - (c.k_p * lag + c.k_i * lag * DT)).abs() < 1e-6, "{dp}");
        assert!(dp > 0.0);
        assert!((b.p_d_rate - a.p_d_rate - c.k_i * lag).abs() < 1e-6);
        // Closed loop: the PI with this sign reduces the tracking error of
        // the feedforward alone.
        let mut ff_only = c;
        ff_only.k_p = 0.0;
        ff_only.k_i = 0.0;
        let mut e = [0.0; 2];
        for (i, cfg) in [c, ff_only].into_iter().enumerate() {
            let mut plant = Plant::new(20.0 * DEG);
            let recs = run(cfg, &sine_ref(0.25), 8.0, CLEAN, &mut plant);
            e[i] = tracking_metrics(&recs, 4.0).0;
        }
        std::println!(
            "rotation RMSE: PI + feedforward {:.3} deg, feedforward alone {:.3} deg",
            e[0],
            e[1]
        );
        assert!(e[0] < 0.5 * e[1], "{e:?}");
    }

    /// Fig. 3's `Psi^-1(theta_d)` against the printed eq. 16a's
    /// `Psi^-1(x_1)` (the measured rotation), both with the PI off: the
    /// reference's inverse tracks; the measured rotation's inverse asks for
    /// the pressure the plant already has, and the rotation stays put.
    #[test]
    fn inverse_of_the_reference_is_the_feedforward() {
        let mut c = SoftRotaryConfig::<f64>::seed001();
        c.k_p = 0.0;
        c.k_i = 0.0;
        let r = sine_ref(0.25);
        let mut e = [0.0; 2];
        let mut travel = [0.0; 2];
        for (i, literal) in [false, true].into_iter().enumerate() {
            let mut ctrl = SoftRotary::new(c).unwrap();
            let mut plant = Plant::new(20.0 * DEG);
            let (mut sum, mut n, mut hi) = (0.0, 0.0, 0.0f64);
            for k in 0..8000 {
                let t = k as f64 * DT;
                let (th_d, rate) = r(t);
                let fed = if literal {
                    reference(plant.theta, ctrl.state().rate_filter.vel)
                } else {
                    reference(th_d, rate)
                };
                let mut m = meas(plant.theta, plant.p);
                if k % 33 == 0 {
                    m.tof_distance = Some(plant.distance());
                }
                let o = ctrl.update(&m, &fed, DT);
                plant.step(o.u1, o.u2);
                if t >= 4.0 {
                    sum += ((plant.theta - th_d) / DEG).powi(2);
                    n += 1.0;
                }
                hi = hi.max(plant.theta / DEG);
            }
            e[i] = (sum / n).sqrt();
            travel[i] = hi - 20.0;
        }
        std::println!(
            "feedforward alone: Psi^-1(theta_d) RMSE {:.2} deg (travel {:.1} deg), Psi^-1(theta) RMSE {:.2} deg (travel {:.1} deg)",
            e[0], travel[0], e[1], travel[1]
        );
        assert!(e[0] < 3.0, "{e:?}");
        assert!(travel[0] > 55.0 && travel[1] < 2.0, "{travel:?}");
        assert!(e[1] > 10.0 * e[0]);
    }

    /// `P_ff' = slope * theta_d'` is the rate of the inverse model's output
    /// along the reference: it matches the per-tick increments of `P_ff` to
    /// first order on every tick without a corner, and is one-sided at the
    /// corners.
    #[test]
    fn feedforward_rate_matches_the_inverse_model_increments() {
        let c = fixed_config(mid_volume());
        let mut ctrl = SoftRotary::new(c).unwrap();
        let r = sine_ref(0.25);
        let mut prev: Option<SoftRotaryDiagnostics<f64>> = None;
        let (mut ok, mut total) = (0usize, 0usize);
        for k in 0..8000 {
            let (th, rate) = r(k as f64 * DT);
            let d = ctrl.update(&meas(th, 1.3e5), &reference(th, rate), DT).diag;
            if let Some(p) = prev {
                // The increment over the tick, against the mean of the
                // one-sided rates at both ends (trapezoid: exact for a
                // constant slope and a linear reference rate).
                if p.inverse_slope == d.inverse_slope && p.p_ff_rate.abs() > 1.0 {
                    let inc = (d.p_ff - p.p_ff) / DT;
                    let mean = 0.5 * (p.p_ff_rate + d.p_ff_rate);
                    assert!(
                        (inc - mean).abs() < 1e-3 * mean.abs() + 1e-3,
                        "tick {k}: {inc} vs {mean}"
                    );
                    ok += 1;
                }
                total += 1;
            }
            prev = Some(d);
        }
        // Corners (a play reaching its edge, a deadzone engaging, the
        // reversals) are a small fraction of the ticks.
        assert!(ok as f64 > 0.9 * total as f64, "{ok} of {total}");
    }

    #[test]
    fn fault_handling_holds_latches_and_recovers_without_a_jump() {
        let c = SoftRotaryConfig::<f64>::seed001();
        let mut ctrl = SoftRotary::new(c).unwrap();
        let mut plant = Plant::new(20.0 * DEG);
        let last = drive(&mut ctrl, &mut plant, 0, 700);
        assert!(last.u1 + last.u2 > 0.0, "a valve is open before the fault");
        let twin = ctrl;
        let st = ctrl.state();
        let (th_d, rate) = sine_ref(0.25)(0.7);
        let good_m = meas(plant.theta, plant.p);
        let good_r = reference(th_d, rate);
        let mut bad_m = good_m;
        bad_m.theta_rad = f64::NAN;
        let mut bad_r = good_r;
        bad_r.theta_rad = f64::INFINITY;
        let mut p_out = good_m;
        p_out.pressure = 5.0e6;
        let mut reg_inf = good_m;
        reg_inf.p_reg = f64::INFINITY;
        let mut th_out = good_m;
        th_out.theta_rad = 10.0;
        let cases: [(
            SoftRotaryMeasurement<f64>,
            SoftRotaryReference<f64>,
            f64,
            FaultFlags,
        ); 8] = [
            (bad_m, good_r, DT, FaultFlags::BAD_MEASUREMENT),
            (good_m, good_r, 0.0, FaultFlags::BAD_PERIOD),
            (good_m, good_r, f64::NAN, FaultFlags::BAD_PERIOD),
            (good_m, good_r, -DT, FaultFlags::BAD_PERIOD),
            (good_m, bad_r, DT, FaultFlags::BAD_REFERENCE),
            (p_out, good_r, DT, FaultFlags::BAD_MEASUREMENT),
            (reg_inf, good_r, DT, FaultFlags::BAD_MEASUREMENT),
            (
                th_out,
                good_r,
                f64::INFINITY,
                FaultFlags::BAD_MEASUREMENT | FaultFlags::BAD_PERIOD,
            ),
        ];
        for (i, (m, r, dt, cause)) in cases.iter().enumerate() {
            let o = ctrl.update(m, r, *dt);
            assert!(
                o.diag.flags.contains(FaultFlags::BAD_INPUT | *cause),
                "case {i}"
            );
            // Nothing moved: no integral, filter, inverse, estimate, gamma.
            assert_eq!(ctrl.state(), st, "case {i}");
            if i + 1 < c.fault.latch_after as usize {
                // Held.
                assert_eq!((o.u1, o.u2), (last.u1, last.u2), "case {i}");
                assert!(!o.diag.flags.contains(FaultFlags::LATCHED));
            } else {
                // Latched: both valves closed.
                assert_eq!((o.u1, o.u2), (0.0, 0.0), "case {i}");
                assert!(o.diag.flags.contains(FaultFlags::LATCHED));
            }
        }
        // Recovery: the law runs from the held state (the same law output
        // as a twin that never saw the bad ticks), and the command ramps up
        // from closed over `recovery_ticks` ticks.
        let mut twin = twin;
        let o = ctrl.update(&good_m, &good_r, DT);
        let t = twin.update(&good_m, &good_r, DT);
        assert_eq!(o.diag.u_raw, t.diag.u_raw);
        // Everything advanced like the twin's, except `^gamma`: the valve
        // gets the ramp, not the law, so there is no adaptation while
        // recovering (the twin adapted).
        let (sc, mut st_twin) = (ctrl.state(), twin.state());
        assert!(t.diag.adapting && !o.diag.adapting);
        assert_eq!(sc.gamma_hat, st.gamma_hat);
        st_twin.gamma_hat = sc.gamma_hat;
        assert_eq!(sc, st_twin);
        assert!(o.diag.flags.contains(FaultFlags::RECOVERING));
        let n = c.fault.recovery_ticks as f64;
        let v = |o: &SoftRotaryOutput<f64>| o.u1 - o.u2;
        let law = |o: &SoftRotaryOutput<f64>| match o.diag.valve {
            Valve::Charging => clamp_or(o.diag.u_raw, 0.0, 1.0, 0.0),
            Valve::Exhausting => -clamp_or(o.diag.u_raw, 0.0, 1.0, 0.0),
        };
        assert!((v(&o) - law(&o) / n).abs() < 1e-12);
        let mut prev = v(&o);
        for k in 2..=c.fault.recovery_ticks as usize + 1 {
            let o = ctrl.update(&good_m, &good_r, DT);
            let expected = if k as f64 <= n {
                law(&o) * k as f64 / n
            } else {
                law(&o)
            };
            assert!((v(&o) - expected).abs() < 1e-12, "tick {k}");
            assert!((v(&o) - prev).abs() <= 1.0 / n + 1e-12, "tick {k}: jump");
            assert_eq!(o.diag.flags.contains(FaultFlags::RECOVERING), k as f64 <= n);
            if k as f64 <= n {
                assert!(!o.diag.adapting);
                assert_eq!(ctrl.gamma_hat(), st.gamma_hat);
            }
            prev = v(&o);
        }
        // A non-finite ToF sample is not a bad tick: the law runs on the
        // prediction and flags the estimator.
        let mut m = good_m;
        m.tof_distance = Some(f64::NAN);
        let before = ctrl.state();
        let o = ctrl.update(&m, &good_r, DT);
        assert!(o.diag.flags.contains(FaultFlags::ESTIMATOR_DEGRADED));
        assert!(!o.diag.flags.contains(FaultFlags::BAD_INPUT));
        assert_ne!(ctrl.state(), before);
        // An out-of-range ToF sample as well.
        m.tof_distance = Some(5.0);
        let o = ctrl.update(&m, &good_r, DT);
        assert!(o.diag.flags.contains(FaultFlags::ESTIMATOR_DEGRADED));
        assert_eq!(o.diag.tof, Some(UpdateOutcome::OutOfRange));
    }

    #[test]
    fn bumpless_retuning_changes_only_the_retuned_terms() {
        let c = SoftRotaryConfig::<f64>::seed001();
        let mut ctrl = SoftRotary::new(c).unwrap();
        let mut plant = Plant::new(20.0 * DEG);
        drive(&mut ctrl, &mut plant, 0, 1500);
        let (th_d, rate) = sine_ref(0.25)(1.5);
        let m = meas(plant.theta - 0.01, plant.p);
        let r = reference(th_d, rate);
        let st = ctrl.state();
        let mut a = ctrl;
        let base = a.update(&m, &r, DT).diag;
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * (1.0 + x.abs().max(y.abs()));
        // K doubled: only u_s1 changes (doubles).
        let mut b = ctrl;
        let mut c2 = c;
        c2.k = 2.0 * c.k;
        b.set_config(c2).unwrap();
        assert_eq!(b.state(), st);
        let d = b.update(&m, &r, DT).diag;
        assert!(close(d.p_d, base.p_d) && close(d.s, base.s) && close(d.u_f, base.u_f));
        assert!(close(d.h, base.h) && close(d.u_s2, base.u_s2));
        assert!(close(d.u_s1, 2.0 * base.u_s1));
        assert!(!d.flags.contains(FaultFlags::RECOVERING));
        // eps doubled: only u_s2 changes (halves).
        let mut b = ctrl;
        let mut c2 = c;
        c2.epsilon = 2.0 * c.epsilon;
        b.set_config(c2).unwrap();
        assert_eq!(b.state(), st);
        let d = b.update(&m, &r, DT).diag;
        assert!(close(d.u_s1, base.u_s1) && close(d.u_s2, 0.5 * base.u_s2));
        // K_i tripled: the integral term keeps its value, only this tick's
        // increment changes.
        let mut b = ctrl;
        let mut c2 = c;
        c2.k_i = 3.0 * c.k_i;
        b.set_config(c2).unwrap();
        assert_eq!(b.state(), st);
        let d = b.update(&m, &r, DT).diag;
        let e = r.theta_rad - m.theta_rad;
        assert!(close(
            d.p_int - st.integral,
            3.0 * (base.p_int - st.integral)
        ));
        assert!((d.p_int - base.p_int - 2.0 * c.k_i * e * DT).abs() < 1e-9);
        assert!((d.p_d - base.p_d - 2.0 * c.k_i * e * DT).abs() < 1e-9);
        // Gamma doubled: this tick's law is unchanged, the adaptation step
        // doubles.
        let mut b = ctrl;
        let mut c2 = c;
        c2.adaptation_gain = [2.0 * c.adaptation_gain[0], 2.0 * c.adaptation_gain[1]];
        b.set_config(c2).unwrap();
        let d = b.update(&m, &r, DT).diag;
        assert_eq!(d.u_raw, base.u_raw);
        assert!(base.adapting);
        for j in 0..2 {
            let step_a = a.gamma_hat()[j] - st.gamma_hat[j];
            let step_b = b.gamma_hat()[j] - st.gamma_hat[j];
            assert!(
                (step_b - 2.0 * step_a).abs() < 1e-6 * step_a.abs() + 1e-24,
                "{j}"
            );
        }
        // An invalid config is refused and changes nothing.
        let mut b = ctrl;
        let mut bad = c;
        bad.epsilon = f64::NAN;
        assert!(b.set_config(bad).unwrap_err().is_at("epsilon"));
        assert_eq!(b.state(), st);
        assert_eq!(b.config(), &c);
        // Switching the volume mode: fixed, then variable again (a new
        // estimator at its prior).
        let mut b = ctrl;
        b.set_config(fixed_config(mid_volume())).unwrap();
        assert!(b.state().volume.is_none());
        assert_eq!(b.state().gamma_hat, st.gamma_hat);
        b.set_config(c).unwrap();
        assert!(b.state().volume.is_some());
    }

    /// A change of the hysteresis model keeps the pressure history: the
    /// forward play state recovered from the inverse state maps back to the
    /// same inverse state (only the deadzone weights changed here, which
    /// leave the plays alone).
    #[test]
    fn hysteresis_retune_carries_the_inverse_state() {
        let c = SoftRotaryConfig::<f64>::seed001();
        let mut ctrl = SoftRotary::new(c).unwrap();
        let mut plant = Plant::new(20.0 * DEG);
        drive(&mut ctrl, &mut plant, 0, 2600);
        let st = ctrl.state();
        // Same parameters through the carrying path: a round trip.
        let same = ctrl.carried_inverse(&c.hysteresis).unwrap();
        for i in 0..10 {
            assert!((same.state()[i] - st.inverse_plays[i]).abs() < 1e-6, "{i}");
        }
        assert!((same.output() - st.inverse_output).abs() < 1e-6);
        // New deadzone weights: the plays are kept.
        let mut c2 = c;
        c2.hysteresis.w_d[0] *= 1.1;
        ctrl.set_config(c2).unwrap();
        let st2 = ctrl.state();
        for i in 0..10 {
            assert!(
                (st2.inverse_plays[i] - st.inverse_plays[i]).abs() < 1e-6,
                "{i}"
            );
        }
        assert!((st2.inverse_output - st.inverse_output).abs() < 1e-6);
    }

    #[test]
    fn reset_returns_to_the_initial_state() {
        let c = SoftRotaryConfig::<f64>::seed001();
        let fresh = SoftRotary::new(c).unwrap();
        let mut ctrl = fresh;
        let mut plant = Plant::new(20.0 * DEG);
        drive(&mut ctrl, &mut plant, 0, 1000);
        assert_ne!(ctrl.state(), fresh.state());
        ctrl.reset();
        assert_eq!(ctrl.state(), fresh.state());
        let (m, r) = (meas(0.5, 1.3e5), reference(0.6, 0.1));
        let mut f = fresh;
        assert_eq!(ctrl.update(&m, &r, DT), f.update(&m, &r, DT));
    }

    /// With pressure noise (300 Pa), the valve selection flips far less
    /// often with the preset hysteresis band than without, along the sine
    /// and at a constant reference, at no cost in tracking.
    #[test]
    fn switching_band_stops_valve_chatter() {
        let hold = |_t: f64| (50.0 * DEG, 0.0);
        let sine = sine_ref(0.25);
        type Case<'a> = (&'a str, &'a dyn Fn(f64) -> (f64, f64), f64);
        let refs: [Case; 2] = [("sine", &sine, 20.0), ("constant", &hold, 50.0)];
        let preset = SoftRotaryConfig::<f64>::seed001().switch_band;
        for (name, r, start) in refs {
            let mut flips = [0usize; 2];
            let mut e = [0.0; 2];
            for (i, band) in [0.0, preset].into_iter().enumerate() {
                let mut c = SoftRotaryConfig::<f64>::seed001();
                c.switch_band = band;
                let mut plant = Plant::new(start * DEG);
                let sensors = Sensors {
                    p_std: 300.0,
                    ..NOISY
                };
                let recs = run(c, r, 6.0, sensors, &mut plant);
                check_invariants(&recs, &c);
                flips[i] = recs
                    .windows(2)
                    .filter(|w| w[0].diag.valve != w[1].diag.valve)
                    .count();
                e[i] = tracking_metrics(&recs, 2.0).0;
            }
            std::println!(
                "{name}: valve selection flips in 6 s: {} without band, {} with {preset} Pa/s; rotation RMSE {:.3} / {:.3} deg",
                flips[0], flips[1], e[0], e[1]
            );
            assert!(flips[1] * 3 < flips[0], "{name}: {flips:?}");
            assert!(e[1] < 1.2 * e[0] + 0.05, "{name}: {e:?}");
        }
    }

    /// `^gamma` moves only on ticks where the law was applied as computed
    /// and at or above the estimated dead duty (module doc), and then by the
    /// projected law.
    #[test]
    fn adaptation_only_where_the_model_holds() {
        let c = SoftRotaryConfig::<f64>::seed001();
        let mut plant = Plant::new(20.0 * DEG);
        let recs = run(c, &sine_ref(0.25), 6.0, NOISY, &mut plant);
        let (mut on, mut off) = (0, 0);
        for w in recs.windows(2) {
            let (d, next) = (&w[0].diag, &w[1].diag);
            if d.adapting {
                let u = w[0].u1 + w[0].u2;
                assert_eq!(u, d.u_raw);
                assert!(d.u_raw * d.gamma_hat[0] >= d.gamma_hat[1]);
                on += 1;
            } else {
                assert_eq!(next.gamma_hat, d.gamma_hat);
                assert_eq!(d.projection_active, [false; 2]);
                off += 1;
            }
        }
        assert!(on > 1000 && off > 100, "{on} {off}");
    }

    /// Arbitrary values (normal, extreme, NaN, +-inf) for every input.
    fn any_value(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
        prop_oneof![
            6 => lo..hi,
            1 => Just(f64::NAN),
            1 => Just(f64::INFINITY),
            1 => Just(f64::NEG_INFINITY),
            1 => -1.0e12f64..1.0e12,
            1 => Just(0.0),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn update_is_total_and_in_limits(
            fixed in any::<bool>(),
            ticks in proptest::collection::vec(
                (
                    any_value(-0.5, 2.5),
                    any_value(0.9e5, 2.2e5),
                    any_value(1.5e5, 2.5e5),
                    proptest::option::of(any_value(0.07, 0.17)),
                    any_value(-0.5, 2.5),
                    any_value(-5.0, 5.0),
                    prop_oneof![4 => Just(DT), 1 => any_value(0.0, 0.1)],
                ),
                1..120,
            ),
        ) {
            let c = if fixed { fixed_config(mid_volume()) } else { SoftRotaryConfig::seed001() };
            let mut ctrl = SoftRotary::new(c).unwrap();
            for (th, p, preg, tof, th_d, rate, dt) in ticks {
                let m = SoftRotaryMeasurement { theta_rad: th, pressure: p, p_reg: preg, tof_distance: tof };
                let o = ctrl.update(&m, &reference(th_d, rate), dt);
                prop_assert!(o.u1.is_finite() && o.u2.is_finite());
                prop_assert!((0.0..=1.0).contains(&o.u1) && (0.0..=1.0).contains(&o.u2));
                prop_assert!(o.u1 == 0.0 || o.u2 == 0.0);
                let g = ctrl.gamma_hat();
                for (j, gj) in g.iter().enumerate() {
                    prop_assert!(*gj >= c.gamma_min[j] && *gj <= c.gamma_max[j]);
                }
                let pressures = c.pressure_min..=c.pressure_max;
                let good = dt.is_finite() && dt > 0.0 && th_d.is_finite() && rate.is_finite()
                    && (c.theta_min..=c.theta_max).contains(&th)
                    && (c.theta_min..=c.theta_max).contains(&th_d)
                    && pressures.contains(&p)
                    && pressures.contains(&preg);
                let bad = !good;
                prop_assert_eq!(o.diag.flags.contains(FaultFlags::BAD_INPUT), bad);
            }
        }
    }
}
