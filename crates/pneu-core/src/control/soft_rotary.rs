//! Adaptive robust control of the soft rotary actuator of SOFT (Fig. 3,
//! eq. 16-24): inverse-MPI feedforward and a PI on the rotation give the
//! desired pressure, an ARC pressure law drives a charging and an exhausting
//! on/off valve by PWM, with projection adaptation of the valve conductance
//! parameters `gamma = [K_c1, K_c0]` and a variable- or fixed-volume chamber
//! model.
//!
//! - Outer loop (SOFT eq. 16 with corrections C10 and C11):
//!   `P_d = P_atm + Psi^-1(theta_f) + K_p (theta_d - theta) + K_i int (theta_d - theta) dt`,
//!   clipped to `[p_d_min, p_d_max]`, the integral stored as a term \[Pa\]
//!   with conditional anti-windup. `Psi^-1` is [`MpiInverse`] of a forward
//!   model from **gauge** Pa to rad ([`MpiParams::soft_table2_si`]), driven by
//!   the reference alone: `theta_f = theta_d + tau theta_d'` inverts the
//!   lagged chamber `tau theta' + theta = Psi(P)` (`tau` = `rotation_lag`,
//!   0: the static map of eq. 16); its rate is
//!   `slope(theta_f' >= 0) theta_f'`, `theta_f' = theta_d' + tau theta_d''`
//!   ([`MpiInverse::slope`]), exact along the reference. `theta'` comes from a
//!   [`StateVariableFilter`] of the measured rotation.
//! - Inner loop (SOFT eq. 17-22, correction C6): `S = P - P_d`,
//!   `K_u1 = k R T / V rho0 sqrt(T0/T) P_reg f(P_reg, P)`,
//!   `K_u2 = k R T / V rho0 sqrt(T0/T) P f(P, P_atm)`, `k_v = k P / V`, `f`
//!   the ISO 6358 function of the [`crate::valve::PwmValveConfig`];
//!   charging `u_1 = (K_u1 ^gamma_2 + k_v V' + P_d') / (K_u1 ^gamma_1) - (K + h_1^2/(4 eps)) S / (K_u1 gamma_1,min)`,
//!   exhausting `u_2 = (K_u2 ^gamma_2 - k_v V' - P_d') / (K_u2 ^gamma_1) + (K + h_2^2/(4 eps)) S / (K_u2 gamma_1,min)`,
//!   duties clipped to `[0, duty_max]` ([`FaultFlags::SATURATED`]).
//! - Valve selection: one valve at a time, by the sign of
//!   `D = P_d' + k_v V' - K S` [Pa/s] with a hysteresis band `switch_band`.
//! - Adaptation (SOFT eq. 12-15, 20, 22): `^gamma' = Proj(Gamma psi_j S)` of
//!   the active valve ([`crate::adapt::Projection`]), only on ticks where the
//!   computed duty is applied unclipped and at or above the estimated dead
//!   duty; run internally in l/(s bar) so that `f32` keeps its precision.
//! - Volume: [`VolumeMode::Variable`] from the ToF [`VolumeEstimator`]
//!   (SOFT eq. 10-11; predict-only between samples), [`VolumeMode::Fused`]
//!   from the encoder + ToF [`FusedVolumeEstimator`] (`V' = K_l1 g theta'`
//!   with the filtered rotation rate, the map `l(theta)` learnt from the
//!   ToF; correction C18), or [`VolumeMode::Fixed`] (`V' = 0`); a refused
//!   ToF sample raises [`FaultFlags::ESTIMATOR_DEGRADED`]; `delta_v_max`
//!   bounds the volume-rate error in all three.
//!
//! Derivation (the corrections to eq. 16 and 21b, the Lyapunov bound eq. 23b
//! and when it holds for the sampled loop, the switching rule and the gating
//! of the adaptation, the departures from SOFT): docs/derivations.md, section
//! "SOFT: the soft rotary controller".
//!
//! # Faults
//!
//! Every tick checks: `dt` finite and > 0; `theta` finite and in
//! `[theta_min, theta_max]`; `P` and `P_reg` finite and in
//! `[pressure_min, pressure_max]`; `theta_d` finite and in
//! `[theta_min, theta_max]`, `theta_d'` finite with a finite feedforward
//! rate. A failing tick goes through [`FaultGuard::bad_tick`] and updates
//! nothing: the last command is held, from `fault.latch_after` bad ticks in
//! a row the safe command is output, **both valves closed**, and on recovery
//! the command ramps back ([`crate::control::fault`]). The guard works on one
//! signed command `v = u_1 - u_2`, so a hold or a ramp can never open both
//! valves at once. A bad ToF sample does not make the tick bad. On a good tick
//! the volume estimate, the rate filter and the inverse model advance before
//! the law runs; the integral and `^gamma` are committed only if the raw duty
//! is finite (otherwise the tick is bad with `NONFINITE_COMMAND`).
//!
//! # Units
//!
//! SI inside and in every field: Pa **absolute** for `P`, `P_reg`, `P_d`,
//! `P_atm` (the hysteresis model alone takes gauge Pa), rad and rad/s for
//! the rotation, m for the ToF distance, m^3 and m^3/s for the volume, K,
//! s, m^3/(s Pa) for `gamma`. The preset states the paper's values in their
//! own units next to the SI values (correction C16 for `K_c1`, `K_c0`).

use crate::adapt::{Projection, SVector};
use crate::consts::L_PER_S_BAR;
use crate::control::fault::{period_ok, FaultFlags, FaultGuard, Guarded};
use crate::error::{positive, ConfigError, InSection};
use crate::filter::{Derivatives, StateVariableFilter};
use crate::flow::Iso6358;
use crate::hysteresis::{MpiInverse, MpiParams};
use crate::num::At;
use crate::num::{clamp_or, Real};
use crate::volume::{FusedVolumeEstimator, UpdateOutcome, VolumeEstimate, VolumeEstimator};

mod config;
pub use config::{SoftRotaryConfig, VolumeMode};

/// Scale of `psi` inside the projection: Pa/s per m^3/(s Pa) to MPa/s per
/// l/(s bar) (`L_PER_S_BAR / 1e6`).
const PSI_SCALE: f64 = L_PER_S_BAR * 1.0e-6;
/// Scale of `S` inside the projection: Pa to MPa.
const S_SCALE: f64 = 1.0e-6;
/// `Gamma` in SI [(m^3/(s Pa))^2 / Pa^2] to the projection's units
/// [(l/(s bar))^2 / MPa^2]: `1 / (L_PER_S_BAR^2 * 1e-12)`.
pub(crate) const GAMMA_SCALE: f64 = 1.0 / (L_PER_S_BAR * L_PER_S_BAR * 1.0e-12);
/// A valve whose full opening would move the pressure by less than this
/// [Pa/s] is treated as unable to act (no pressure difference, back flow).
const K_U_FLOOR: f64 = 1.0;

/// The volume estimator of a variable-volume mode.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Estimator<T> {
    Tof(VolumeEstimator<T>),
    Fused(FusedVolumeEstimator<T>),
}

impl<T: Real> Estimator<T> {
    fn new(mode: &VolumeMode<T>) -> Result<Option<Self>, ConfigError> {
        Ok(match *mode {
            VolumeMode::Variable(v) => Some(Self::Tof(VolumeEstimator::new(v)?)),
            VolumeMode::Fused(v) => Some(Self::Fused(FusedVolumeEstimator::new(v)?)),
            VolumeMode::Fixed { .. } => None,
        })
    }

    /// The estimator of a mode that has passed the config's `validate`.
    fn from_validated(mode: &VolumeMode<T>) -> Option<Self> {
        match *mode {
            VolumeMode::Variable(v) => Some(Self::Tof(VolumeEstimator::from_validated(v))),
            VolumeMode::Fused(v) => Some(Self::Fused(FusedVolumeEstimator::from_validated(v))),
            VolumeMode::Fixed { .. } => None,
        }
    }

    #[inline]
    fn estimate(&self) -> VolumeEstimate<T> {
        match self {
            Self::Tof(e) => e.estimate(),
            Self::Fused(e) => e.estimate(),
        }
    }

    fn reset(&mut self) {
        match self {
            Self::Tof(e) => e.reset(),
            Self::Fused(e) => e.reset(),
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
    /// Its acceleration `theta_d''` [rad/s^2] (used only with a
    /// `rotation_lag` > 0; 0 by default).
    pub theta_accel_rad_s2: T,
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
    /// `k_v = k P / V` [Pa/m^3] (the paper's `K_v` is `k_v K_l1`).
    pub k_v: T,
    /// Volume term `k_v V'` [Pa/s] (the paper's `K_v l'`).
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
    /// True if `^gamma` was adapted this tick (module doc, the adaptation item).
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
    estimator: Option<Estimator<T>>,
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
        // `validate` checks the volume, hysteresis and valve sections (the
        // flow law `iso()` with the valve) and `rate_filter_hz` as the
        // filter does (> 0 in Hz and in rad/s).
        let estimator = Estimator::from_validated(&config.volume);
        let inverse = MpiInverse::from_validated(config.hysteresis);
        let rate_filter = StateVariableFilter::from_validated(config.rate_filter());
        let projection = Projection::new(config.projection())?;
        let guard = FaultGuard::from_validated(config.fault, [T::zero()])?;
        let iso = Iso6358::from_validated(config.iso());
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
        let iso = Iso6358::from_validated(config.iso());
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
        let d = config.duty_max;
        guard.retune(config.fault, [T::zero()], [-d], [d])?;
        let estimator = match (config.volume, self.estimator) {
            (VolumeMode::Variable(v), Some(Estimator::Tof(mut e))) => {
                if config.volume != self.config.volume {
                    e.set_config(v).in_section("volume")?;
                }
                Some(Estimator::Tof(e))
            }
            (VolumeMode::Fused(v), Some(Estimator::Fused(mut e))) => {
                if config.volume != self.config.volume {
                    e.set_config(v).in_section("volume")?;
                }
                Some(Estimator::Fused(e))
            }
            (mode, _) => Estimator::new(&mode).in_section("volume")?,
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
    #[inline]
    fn inverse_slope(&self, rising: bool) -> T {
        match self.last_slope {
            Some((r, slope)) if r == rising => slope,
            _ => self.inverse.slope(rising),
        }
    }

    /// Checks a tick's inputs; the empty set means good.
    #[inline]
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
        let (theta_ff, rate_ff) = self.feedforward_target(reference);
        let rising = rate_ff >= T::zero();
        if !in_theta(reference.theta_rad)
            || !in_theta(theta_ff)
            || !(self.inverse_slope(rising) * rate_ff).is_finite()
        {
            cause |= FaultFlags::BAD_REFERENCE;
        }
        cause
    }

    /// The rotation the feedforward inverts and its rate:
    /// `(theta_d + tau theta_d', theta_d' + tau theta_d'')`, or
    /// `(theta_d, theta_d')` when `rotation_lag` is 0.
    #[inline(always)]
    fn feedforward_target(&self, reference: &SoftRotaryReference<T>) -> (T, T) {
        let tau = self.config.rotation_lag;
        if tau > T::zero() {
            (
                reference.theta_rad + tau * reference.theta_rate_rad_s,
                reference.theta_rate_rad_s + tau * reference.theta_accel_rad_s2,
            )
        } else {
            (reference.theta_rad, reference.theta_rate_rad_s)
        }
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
            (None, VolumeMode::Fused(v)) => (v.tof.k_l1 * v.offset + v.tof.k_l0, T::zero()),
        }
    }

    crate::control::entry::entry_points! {
        /// One control tick (module doc): measurements, reference, period `dt`
        /// \[s\]. Never panics, never allocates; `u1`, `u2` are finite, in
        /// `[0, duty_max]`, and at most one is non-zero, for any input including
        /// NaN and infinities. Bad inputs (see the module doc) update no state
        /// and give the held or the safe command with the cause flagged.
        fn update(SoftRotaryMeasurement<T>, SoftRotaryReference<T>) -> SoftRotaryOutput<T>;
        /// [`update`](Self::update) returning only the duties `[u1, u2]` and the
        /// fault flags: the same law, state updates and fault handling (the
        /// same bits), with the diagnostics not computed (for firmware loops).
        fn update_commands(|out| Guarded { command: [out.u1, out.u2], flags: out.diag.flags })
            -> Guarded<T, 2>;
    }

    /// One tick, inlined into both entry points so that the commands-only
    /// one drops the diagnostics.
    #[inline(always)]
    fn tick(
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

        // Outer loop: desired pressure and its rate (eq. 16, corrected).
        let theta = meas.theta_rad;
        if !self.started {
            self.rate_filter.reset(theta);
            self.started = true;
        }
        let theta_rate = self.rate_filter.update(dt, theta).vel;

        // Volume and its rate.
        let (volume, volume_rate, tof) = match self.estimator.as_mut() {
            Some(est) => {
                let outcome = match est {
                    Estimator::Tof(e) => {
                        e.predict(dt);
                        e.update(meas.tof_distance)
                    }
                    Estimator::Fused(e) => {
                        e.predict(dt);
                        e.update(theta, theta_rate, meas.tof_distance)
                    }
                };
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
                VolumeMode::Fused(v) => (v.tof.k_l1 * v.offset + v.tof.k_l0, zero, None),
            },
        };

        let (theta_ff, rate_ff) = self.feedforward_target(reference);
        let p_ff = self.inverse.inverse(theta_ff);
        let rising = rate_ff >= zero;
        let inverse_slope = self.inverse.slope(rising);
        self.last_slope = Some((rising, inverse_slope));
        let p_ff_rate = inverse_slope * rate_ff;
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
mod tests;
