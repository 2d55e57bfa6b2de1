//! Adaptive robust (ARC) motion controller by backstepping for a rodless
//! cylinder whose chamber A has its own proportional valve (SYNC
//! section III-B, steps 1-4). Chamber B is held near a pressure trajectory
//! by [`crate::control::arc_pressure::ArcPressure`]; the two controllers take
//! the same [`CylinderMeasurement`].
//!
//! # Model (SYNC eq. 1-4)
//!
//! ```text
//! M x''  = p_a A_a - p_b A_b + (A_b - A_a) p_atm - F_f(x') - F_w + d_F(t)     (1)
//! p_a'   = (R T_s / V_a) q_ma - alpha p_a A_a x' / V_a + d_pa(t)               (3)
//! q_ma   = alpha_in q_ain - alpha_out q_aout
//! ```
//!
//! with the Stribeck friction of eq. 2 ([`Stribeck`], correction C2),
//! `d_F = d_F0 + d_F~(t)`, `d_pa = d_pa0 + d_pa~(t)`. The cylinder model
//! ([`Cylinder`]) is rodless, `A_a = A_b = A`, so the atmospheric term
//! vanishes; the formulas below keep `A_a`, `A_b` as in the paper.
//! `A_a x'` is [`Cylinder::volume_rate_a`] (0 at the stroke ends when
//! pushing outward).
//!
//! # Step 1 (eq. 7-21): the virtual pressure p_ad
//!
//! ```text
//! z1 = x - x_d,   x_r' = x_d' - k1 z1,   z2 = x' - x_r'                        (7-9)
//! x_r'' = x_d'' - k1 (x' - x_d')
//! p_ad  = p_ada + p_ads1 + p_ads2                                              (11, 13)
//! p_ada = [A_b p_b* + (A_a - A_b) p_atm + F_f(v_f) + F_w + M x_r'' - d_F0^] / A_a (12)
//! p_ads1 = -(M / A_a) k2 z2                                                     (14)
//! p_ads2 = -(M / A_a) (h2^2 / (4 eps2)) z2                                      (15)
//! ```
//!
//! **Counter pressure `p_b*` (correction C5).** Eq. 12 prints the
//! desired counter pressure `p_bd` where eq. 10 has the measured `p_b`.
//! [`CounterPressure::Desired`] (the default, the paper's eq. 12) uses
//! `p_bd`: `p_ad` then depends only on the reference, so measurement noise
//! of `p_b` does not enter the motion command and `p_ad'` needs only the
//! known `p_bd'`; the pressure-loop error `A_b (p_bd - p_b)` becomes part of
//! `d_F~`, kept small by the pressure controller and covered by `h2`.
//! [`CounterPressure::Measured`] uses `p_b` (exact cancellation in eq. 16);
//! `p_b'` is then unknown and its calculable part is taken as `p_bd'`, the
//! rest `(A_b/A_a)(p_b' - p_bd')` being lumped into the z3 uncertainty.
//!
//! **Friction velocity `v_f` (a deviation, [`FrictionVelocity`]).** Eq. 12
//! evaluates `F_f` at the measured `x'` ([`FrictionVelocity::Measured`]).
//! Near `x' = 0` the smooth Stribeck law is very steep (`F_s / eta`, 9000
//! N s/m with the preset): the piston velocity then follows the pressure
//! almost statically, `p_ad` moves with `p_a` through `F_f(x')/A_a`, and
//! `z3 = p_a - p_ad` loses its authority. In simulation this makes the
//! paper's step end in a limit cycle (valve saturating, 0.6 mm error) when
//! the reference velocity enters the tanh region at t = 2 s. The default
//! [`FrictionVelocity::Desired`] compensates `F_f(x_d')` instead (the
//! "desired compensation" of ARC): `p_ad` then depends on the measured
//! velocity only through the linear feedback, the friction slope is
//! multiplied by the known `x_d''`, and the difference `F_f(x') -
//! F_f(x_d')` is part of `d_F~` (it is small while tracking, and mostly
//! damping: it opposes the velocity error). Maximum error on the paper's step
//! with the true model: 0.35 mm (Desired) against 0.64 mm and a
//! limit cycle (Measured).
//!
//! **Robust term.** `h2` [m/s^2] bounds the lumped uncertainty of eq. 16 per
//! unit mass, `|(-d_F0~ + d_F~(t)) / M| <= h2` (with the projection,
//! `(d_F0,max - d_F0,min) / M + sup |d_F~| / M` suffices). Then eq. 15 holds:
//! `z2 (A_a p_ads2 - d_F0~ + d_F~) / M <= -(h2^2/(4 eps2)) z2^2 + h2 |z2| <=
//! eps2`, and `z2 A_a p_ads2 / M = -(h2^2/(4 eps2)) z2^2 <= 0`.
//!
//! **Adaptation of `d_F0`** (eq. 20): `d_F0^' = Proj(Gamma2 z2 / M)`, with
//! [`crate::adapt::Projection`] into `[min, max]` ([`ArcMotionConfig::d_f0`]).
//!
//! # Step 2 (eq. 22-33): the desired virtual flow q_md
//!
//! `z3 = p_a - p_ad`. The calculable part of `p_ad'` (eq. 22) uses the
//! acceleration estimate `a^` (the velocity through the differentiating
//! filter [`StateVariableFilter`], SYNC: "deduced from x' through a
//! differential filter"). With `K2 = k2 + h2^2/(4 eps2)` and `F_f'` the
//! slope `dF_f/dx'` of the Stribeck law (analytic:
//! `F_f' = -2 x' (F_s - F_d) e^(-(x'/x'_s)^2) tanh(x'/eta) / x'_s^2 +
//! [F_d + (F_s - F_d) e^(-(x'/x'_s)^2)] (1 - tanh^2(x'/eta)) / eta + f_v`),
//! the partial derivatives of `p_ad` are (`S_v = F_f'(x')`, `S_t = 0` with
//! `FrictionVelocity::Measured`; `S_v = 0`, `S_t = F_f'(x_d') x_d''` with
//! `Desired`)
//!
//! ```text
//! dp_ad/dx      = -(M / A_a) K2 k1
//! dp_ad/dx'     = (S_v - M k1) / A_a - (M / A_a) K2
//! dp_ad/dt      = S_t / A_a + (M / A_a)(x_d''' + k1 x_d'')
//!                 + (M / A_a) K2 (x_d'' + k1 x_d') + (A_b / A_a) p_bd'
//! dp_ad/dd_F0^  = -1 / A_a
//! p_adc' = dp_ad/dx x' + dp_ad/dx' a^ + dp_ad/dt + dp_ad/dd_F0^ d_F0^'
//! ```
//!
//! (the sum is exactly `d/dt p_ad` when `a^ = x''`). **Deviation:** eq. 22
//! puts `dp_ad/dd_F0^ d_F0^'` in the incalculable part `p_adu'`; it is known
//! on every tick (the adaptation step of this tick), so it is compensated
//! here, which leaves only `dp_ad/dx' (x'' - a^)` (and, with
//! `CounterPressure::Measured`, the counter-pressure rate error) in
//! `p_adu'`. Then
//!
//! ```text
//! q_md   = q_mda + q_mds1 + q_mds2                                             (23, 25)
//! q_mda  = alpha p_a A_a x' / (R T_s) - V_a d_pa0^ / (R T_s)
//!          + V_a p_adc' / (R T_s) - V_a A_a z2 / (R T_s M)                     (24)
//! q_mds1 = -k3 z3 V_a / (R T_s)                                                (26)
//! q_mds2 = -(h3^2 / (4 eps3)) z3 V_a / (R T_s)                                 (27)
//! d_pa0^' = Proj(Gamma3 z3)                                                    (31)
//! ```
//!
//! `h3` [Pa/s] bounds `|-d_pa0~ + d_pa~ - p_adu'|`; eq. 27 follows as for
//! eq. 15. With `q_ma = q_md`: `z2' = -k2 z2 + (A_a p_ads2 - d_F0~ + d_F~)/M
//! + (A_a/M) z3` and `z3' = -k3 z3 - (A_a/M) z2 + (R T_s/V_a) q_mds2 - d_pa0~
//! + d_pa~ - p_adu'`; the coupling terms cancel in `V3 = z2^2/2 + z3^2/2`
//! and eq. 29 holds: `V3' <= -k2 z2^2 - k3 z3^2 + eps2 + eps3`, hence with
//! `k = min(k2, k3)`, `eps = eps2 + eps3`,
//!
//! ```text
//! V3(t) <= V3(t0) e^(-2 k (t - t0)) + (eps / (2 k)) (1 - e^(-2 k (t - t0)))
//! ```
//!
//! (the ultimate bound is `V3 <= eps / (2k)`, half of the `eps / k` one
//! gets by dropping the factor 2 of `2k V3 <= k2 z2^2 + k3 z3^2`).
//! With the adaptation functions of eq. 20, 31 and `d_F~ = d_pa~ = 0`,
//! eq. 33 gives asymptotic tracking. (`V3` adds m^2/s^2 and Pa^2: the
//! paper's unit weights, which the cancellation of the coupling terms
//! requires with this `q_mda`.)
//!
//! # Step 3 (eq. 34-37): on-line estimate of the flow coefficient
//!
//! `C_q` is estimated as the ratio `beta` of the true valve flow to the
//! nominal valve model's flow (`beta = 1`: the nominal valve). Multiplying
//! eq. 3 by `V_a / (R T_s)` and using `V_a p_a' + p_a V_a' = (V_a p_a)'`:
//!
//! ```text
//! [(V_a p_a)' + (alpha - 1) p_a V_a'] / (R T_s) = beta q_m,model + V_a d_pa / (R T_s)
//! q_m,model = alpha_in q_in(u) - alpha_out q_out(u)   (ChamberValve::flow_command at
//!             the command applied over the last period and the present pressures)
//! ```
//!
//! All three signals pass through the same stable filter
//! `G = lambda_f / (s + lambda_f)` ([`RegressorFilter`], relative degree 1),
//! so that `G (V_a p_a)' = lambda_f (V_a p_a - G[V_a p_a])` needs no numerical
//! differentiation of the pressure, giving the linear regression (eq. 34,
//! with `d_pa~ = 0` as the paper assumes, and `d_pa0` neglected in it)
//!
//! ```text
//! y = G[(V_a p_a)'/(R T_s)] + G[(alpha - 1) p_a V_a'/(R T_s)] = phi^T beta,
//! phi = G[q_m,model]                                  [kg/s]
//! ```
//!
//! (the paper's `y = p_af'` scaled by `V_a/(R T_s)` before the filter, which
//! weights every sample by its flow instead of `1/V_a`). `beta` is estimated
//! by the least squares of eq. 35-37 in its sampled form, one sample per
//! tick ([`Rls::update`], correction C4: the prediction error restored
//! in eq. 36 and the normalisation `phi^T Gamma phi` in eq. 37, the
//! covariance bounded by `p_max`), with the bounds of
//! [`FlowCoefficientConfig::rls`] (`theta_min`, `theta_max`, by projection).
//! Sampling eq. 37 at a fixed period `dt` gives the forgetting factor
//! `lambda = e^(-alpha_4 dt)` per sample and a covariance `dt` times the
//! continuous one (for `nu = 0` the two are the same estimator, see
//! [`crate::rls`]); the sampled form is used because it costs no
//! exponential per tick (the continuous form evaluates `e^(-alpha dt)` on
//! every call).
//! The estimate is updated only while `|phi| >= min_excitation` ("RLS not
//! excited" otherwise), and not for five filter time constants after the
//! first tick, a reset or a fault (the filter's initial transient breaks the
//! identity above).
//!
//! # Step 4: the valve command
//!
//! `q_md / C_q^ >= 0` asks for the inflow `q_md / (C_q^ alpha_in)`, `< 0`
//! for the outflow `-q_md / (C_q^ alpha_out)`, corrected for the valve's
//! leakage as described in [`crate::control::arc_pressure`] (flow
//! inversion), and the signed net flow is inverted by
//! [`ChamberValve::command_for_flow`]. A command correction
//! (SYNC eq. 40-41, the synchronisation term: `u_2c = u_2 - u_s`) is
//! added by [`ArcMotion::update_with_correction`] before the actuator limits;
//! [`ValveCommand::saturation`] says which limit was hit, for the outer
//! loop's anti-windup.
//!
//! # Discretisation, anti-windup, faults
//!
//! Per tick of period `dt`: filters (acceleration, regressor) and the RLS
//! first, then `z1`, `z2`, the `d_F0` adaptation (explicit Euler with
//! projection), `p_ad` and `z3` with the updated `d_F0^`, the `d_pa0`
//! adaptation, `q_md` with the updated `d_pa0^`, the inversion with the
//! updated `C_q^`. With `freeze_adaptation_on_saturation`, `d_F0` and
//! `d_pa0` are not adapted on a tick whose previous command was saturated.
//! The state is updated in place (no copy of it per tick: that cost a
//! sixth of the tick); the input checks below bound every input, so for any
//! physically meaningful config every term is finite. Should a term still
//! overflow (only with absurd gains), the tick is reported as bad
//! (`FaultFlags::NONFINITE_COMMAND`) and no command is passed on, but the
//! filters and estimates (still finite and inside their bounds) have
//! advanced on that tick.
//!
//! Bad ticks (see [`crate::control::fault`]): `dt` not finite and positive;
//! `x` outside `[-margin, L + margin]`, `|x'| > v_max`, `p_a` or `p_s` not in
//! `(0, p_max]` (`p_b` too with `CounterPressure::Measured`; otherwise `p_b`
//! is not used), anything non-finite; a reference position outside
//! `[-margin, L + margin]`, `|x_d'| > v_max`, `|x_d''| > a_max`,
//! `|x_d'''| > j_max`, a counter pressure reference not in `(0, p_max]` or
//! with `|p_bd'| > p_rate_max` ([`MeasurementLimits`]), a non-finite
//! correction (a finite one is clamped to `+-(u_max - u_min)`, which
//! changes no command). No estimate, filter or adaptation is updated; only
//! the elapsed time of the bad ticks is remembered so that the filters
//! bridge the gap on the next good tick, and the RLS waits for the filters
//! to settle again. The held command, then the configured safe command
//! ([`ArcMotionConfig::safe_command`], e.g. the MPYE neutral 5 V) is output.
//!
//! # Measured on the test plant
//!
//! The unit tests close the loop on a rodless cylinder built from
//! pneu-core's models (two MPYE-5-1/8-HF single-chamber valves, polytropic
//! chambers, Stribeck friction, DGPIL-25-500, RK4 at 10 kHz, controllers at
//! 1 kHz, supply 0.5 MPa gauge, p_bd = 0.2 MPa gauge, SYNC's step to
//! 0.3 m with [`ArcMotionConfig::sync_paper`]): with the true model the
//! largest tracking error is 0.35 mm (f64 and f32) and the counter pressure
//! stays within 14 Pa of p_bd; with 30 % more mass and friction than
//! modelled the RMS error is 0.14 mm with adaptation against 3.7 mm
//! without; valves 20 % more (less) conductive than modelled give
//! `C_q^ = 1.196` (0.802) after 3 s.
//!
//! Units: m, m/s, m/s^2, m/s^3, N, kg, Pa abs, Pa/s, m^3, kg/s, V, s.

use crate::adapt::Projection;
use crate::chamber::Cylinder;
#[cfg(doc)]
use crate::control::arc_pressure::MeasurementLimits;
use crate::control::arc_pressure::{
    invert_virtual_flow_with, CylinderMeasurement, PressureReference, Saturation, ValveCommand,
};
use crate::control::entry::CorrectedLaw;
use crate::control::fault::{period_ok, FaultFlags, FaultGuard};
use crate::error::{ConfigError, InSection};
use crate::filter::{RegressorFilter, StateVariableFilter};
use crate::friction::Stribeck;
use crate::num::Real;
use crate::rls::{Rls, SVector};
use crate::trajectory::RefSample;
#[cfg(doc)]
use crate::valve::ProportionalValveConfig;
use crate::valve::{ChamberFlow, ChamberValve};

mod config;
pub use config::{
    ArcMotionConfig, ArcMotionGains, CounterPressure, FlowCoefficientConfig, FrictionVelocity,
};

/// The reference of one tick: the motion trajectory and the counter-pressure
/// trajectory (the same one the pressure controller tracks).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ArcMotionReference<T> {
    /// x_d, x_d', x_d'', x_d''' [m, m/s, m/s^2, m/s^3].
    pub motion: RefSample<T>,
    /// p_bd [Pa abs] and p_bd' [Pa/s].
    pub counter: PressureReference<T>,
}

/// Diagnostics of one [`ArcMotion`] tick: every term of the law (zero on a
/// bad tick except the estimates and flags).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ArcMotionDiagnostics<T> {
    /// z1 = x - x_d \[m\] (eq. 7).
    pub z1: T,
    /// z2 = x' - x_r' [m/s] (eq. 9).
    pub z2: T,
    /// z3 = p_a - p_ad \[Pa\].
    pub z3: T,
    /// x_r'' [m/s^2].
    pub xr_acc: T,
    /// Acceleration estimate a^ from the differentiating filter [m/s^2].
    pub acc_estimate: T,
    /// Nominal friction F_f(x') \[N\].
    pub friction: T,
    /// Its slope dF_f/dx' [N s/m].
    pub friction_slope: T,
    /// Virtual pressure p_ad [Pa abs] (eq. 11).
    pub p_ad: T,
    /// Model compensation p_ada \[Pa\] (eq. 12).
    pub p_ada: T,
    /// Linear feedback p_ads1 \[Pa\] (eq. 14).
    pub p_ads1: T,
    /// Robust term p_ads2 \[Pa\] (eq. 15).
    pub p_ads2: T,
    /// Calculable part of p_ad', p_adc' [Pa/s] (eq. 22).
    pub p_adc_rate: T,
    /// dp_ad/dx [Pa/m].
    pub dpad_dx: T,
    /// dp_ad/dx' [Pa s/m].
    pub dpad_dv: T,
    /// dp_ad/dt (through the references) [Pa/s].
    pub dpad_dt: T,
    /// dp_ad/dd_F0^ d_F0^' [Pa/s].
    pub dpad_adapt: T,
    /// Desired virtual flow q_md [kg/s] (eq. 23).
    pub q_md: T,
    /// Model compensation q_mda [kg/s] (eq. 24, the four parts below summed).
    pub q_mda: T,
    /// `alpha p_a A_a x' / (R T_s)` [kg/s].
    pub q_mda_volume: T,
    /// `-V_a d_pa0^ / (R T_s)` [kg/s].
    pub q_mda_disturbance: T,
    /// `V_a p_adc' / (R T_s)` [kg/s].
    pub q_mda_pad: T,
    /// `-V_a A_a z2 / (R T_s M)` [kg/s].
    pub q_mda_coupling: T,
    /// q_mds1 = -k3 z3 V_a / (R T_s) [kg/s] (eq. 26).
    pub q_mds1: T,
    /// q_mds2 [kg/s] (eq. 27).
    pub q_mds2: T,
    /// Estimate d_F0^ \[N\] (after this tick's update).
    pub d_f0: T,
    /// Estimate d_pa0^ [Pa/s].
    pub d_pa0: T,
    /// Flow-coefficient estimate C_q^ (ratio to the nominal valve).
    pub c_q: T,
    /// The projection or clamp acted on d_F0^ this tick.
    pub d_f0_projection_active: bool,
    /// The projection or clamp acted on d_pa0^ this tick.
    pub d_pa0_projection_active: bool,
    /// The bound of C_q^ acted this tick.
    pub c_q_projection_active: bool,
    /// d_F0 / d_pa0 adaptation skipped (previous command saturated).
    pub adaptation_frozen: bool,
    /// `|phi| >= min_excitation` (false: "RLS not excited").
    pub rls_excited: bool,
    /// The RLS updated C_q^ this tick.
    pub rls_updated: bool,
    /// Filtered regression `y` [kg/s].
    pub rls_y: T,
    /// Filtered regressor `phi` [kg/s].
    pub rls_phi: T,
    /// A priori prediction error `y - phi C_q^` [kg/s] (0 if not updated).
    pub rls_error: T,
    /// Step 4: the flow inversion and correction.
    pub valve: ValveCommand<T>,
    /// Fault flags of this tick.
    pub flags: FaultFlags,
}

/// Output of one [`ArcMotion`] tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ArcMotionOutput<T> {
    /// Chamber-A valve command to apply \[V\]: finite, inside
    /// `[u_min, u_max]` (the law's command or the fault policy's).
    pub command: T,
    /// Limit the law's command sits on (`None` on a bad tick).
    pub saturation: Saturation,
    /// Every term of the law.
    pub diag: ArcMotionDiagnostics<T>,
}

/// Constants derived from a validated config.
#[derive(Debug, Clone, Copy, PartialEq)]
struct MotionConstants<T> {
    area_a: T,
    area_b: T,
    inv_m: T,
    inv_aa: T,
    m_aa: T,
    atm_term: T,
    kk2: T,
    kappa2: T,
    kappa3: T,
    inv_rt: T,
    /// The valve law's `rho0 sqrt(T0 / T_s)` at the supply temperature.
    temp_factor: T,
    alpha: [T; 4],
    inv_vs: T,
    inv_eta: T,
    excess: T,
    holdoff: T,
}

/// Everything a tick updates.
#[derive(Debug, Clone, Copy, PartialEq)]
struct MotionState<T: Real> {
    d_f0: Projection<T, 1>,
    d_pa0: Projection<T, 1>,
    rls: Rls<T, 1>,
    reg: RegressorFilter<T, 3>,
    accel: StateVariableFilter<T>,
    started: bool,
    /// Time of bad ticks since the last good one \[s\].
    gap: T,
    /// Time left before the RLS may update \[s\].
    holdoff: T,
    /// The previous law command was saturated.
    saturated: bool,
}

/// The ARC motion controller (module docs).
#[derive(Debug, Clone, Copy)]
pub struct ArcMotion<T: Real> {
    config: ArcMotionConfig<T>,
    cyl: Cylinder<T>,
    valve: ChamberValve<T>,
    friction: Stribeck<T>,
    k: MotionConstants<T>,
    s: MotionState<T>,
    guard: FaultGuard<T, 1>,
}

impl<T: Real> ArcMotion<T> {
    /// Validates `config` and builds the controller at rest (estimates at
    /// their initial values, filters empty, safe command held).
    pub fn new(config: ArcMotionConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        let cyl = Cylinder::new(config.cylinder).in_section("cylinder")?;
        let valve = ChamberValve::new(config.valve).in_section("valve")?;
        let friction = Stribeck::new(config.friction).in_section("friction")?;
        let s = MotionState {
            d_f0: config.d_f0.projection().in_section("d_f0")?,
            d_pa0: config.d_pa0.projection().in_section("d_pa0")?,
            rls: Rls::new(config.c_q.rls)
                .in_section("rls")
                .in_section("c_q")?,
            reg: RegressorFilter::new(config.c_q.filter)
                .in_section("filter")
                .in_section("c_q")?,
            accel: StateVariableFilter::new(config.accel_filter).in_section("accel_filter")?,
            started: false,
            gap: T::zero(),
            holdoff: T::zero(),
            saturated: false,
        };
        let guard = FaultGuard::new(config.fault, [config.safe_command])?;
        let k = Self::constants(&config, &valve, s.reg.lambda());
        Ok(Self {
            config,
            cyl,
            valve,
            friction,
            k,
            s,
            guard,
        })
    }

    fn constants(
        c: &ArcMotionConfig<T>,
        valve: &ChamberValve<T>,
        lambda_f: T,
    ) -> MotionConstants<T> {
        // Rodless cylinder: one area for both sides (module docs).
        let (area_a, area_b) = (c.cylinder.area, c.cylinder.area);
        let (kappa2, kappa3) = c.gains.robust_gains();
        let g = &c.gas;
        let f = &c.friction;
        MotionConstants {
            area_a,
            area_b,
            inv_m: T::one() / c.mass,
            inv_aa: T::one() / area_a,
            m_aa: c.mass / area_a,
            atm_term: (area_a - area_b) * c.p_atm,
            kk2: c.gains.k2 + kappa2,
            kappa2,
            kappa3,
            inv_rt: T::one() / (g.gas_constant * g.temperature),
            temp_factor: valve.temperature_factor(g.temperature),
            alpha: [
                g.alpha_in,
                g.alpha_out,
                T::one() / g.alpha_in,
                T::one() / g.alpha_out,
            ],
            inv_vs: T::one() / f.v_s,
            inv_eta: T::one() / f.eta,
            excess: f.f_s - f.f_d,
            holdoff: T::of(5.0) / lambda_f,
        }
    }

    /// The configuration in use.
    pub fn config(&self) -> &ArcMotionConfig<T> {
        &self.config
    }

    /// Retunes (gains, bounds, nominal models, filters, limits) without
    /// resetting the state (bumpless): the estimates d_F0^, d_pa0^, C_q^
    /// (clamped into the new bounds), the RLS covariance (scaled down to the
    /// new `p_max` if needed), the filter states, the fault state and the
    /// last command are kept. On error nothing changes.
    pub fn set_config(&mut self, config: ArcMotionConfig<T>) -> Result<(), ConfigError> {
        let fresh = Self::new(config)?;
        let mut s = self.s;
        s.d_f0
            .set_config(config.d_f0.projection_config())
            .in_section("d_f0")?;
        s.d_pa0
            .set_config(config.d_pa0.projection_config())
            .in_section("d_pa0")?;
        s.rls
            .set_config(config.c_q.rls)
            .in_section("rls")
            .in_section("c_q")?;
        s.reg
            .set_config(config.c_q.filter)
            .in_section("filter")
            .in_section("c_q")?;
        s.accel
            .set_config(config.accel_filter)
            .in_section("accel_filter")?;
        let mut guard = self.guard;
        guard.set_config(config.fault)?;
        guard.set_safe_command([config.safe_command])?;
        *self = Self { s, guard, ..fresh };
        Ok(())
    }

    /// Back to the state after construction.
    pub fn reset(&mut self) {
        let s = &mut self.s;
        s.d_f0.reset();
        s.d_pa0.reset();
        s.rls.reset();
        s.reg.reset(&[T::zero(); 3]);
        s.accel.reset(T::zero());
        s.started = false;
        s.gap = T::zero();
        s.holdoff = T::zero();
        s.saturated = false;
        self.guard.reset();
    }

    /// The estimate d_F0^ \[N\].
    pub fn d_f0(&self) -> T {
        self.s.d_f0.estimate()[0]
    }

    /// The estimate d_pa0^ [Pa/s].
    pub fn d_pa0(&self) -> T {
        self.s.d_pa0.estimate()[0]
    }

    /// The flow-coefficient estimate C_q^ (share it with the pressure
    /// controller through `ArcPressure::set_flow_coefficient`).
    pub fn flow_coefficient(&self) -> T {
        self.s.rls.estimate()[0]
    }

    /// The command output on the previous tick \[V\].
    pub fn last_command(&self) -> T {
        self.guard.last_command()[0]
    }

    /// True while a fault is latched.
    pub fn is_latched(&self) -> bool {
        self.guard.is_latched()
    }

    crate::control::entry::corrected_entry_points! {
        measurement: CylinderMeasurement<T>,
        reference: ArcMotionReference<T>,
        output: ArcMotionOutput<T>,
        /// One tick of period `dt` \[s\] with an additive chamber-A valve-command
        /// `correction` \[V\] (SYNC eq. 40-41: pass `-u_s` for cylinder 1 and
        /// `+u_s` for cylinder 2), added to the flow inversion's command before
        /// the actuator limits; `output.saturation` tells the outer loop which
        /// limit was hit (for its anti-windup). A finite correction is clamped
        /// to `+-(u_max - u_min)` (no command changes by that), a non-finite one
        /// makes the tick bad (`BAD_REFERENCE`).
        ///
        /// Bad input (module docs) updates no estimate or filter and gives the
        /// held or safe command with `FaultFlags::BAD_INPUT` and the cause. The
        /// returned command is always finite and inside
        /// `[valve.u_min, valve.u_max]`.
    }
}

impl<T: Real> CorrectedLaw<T> for ArcMotion<T> {
    type Measurement = CylinderMeasurement<T>;
    type Reference = ArcMotionReference<T>;
    type Output = ArcMotionOutput<T>;

    #[inline(always)]
    fn check(
        &self,
        meas: &CylinderMeasurement<T>,
        reference: &ArcMotionReference<T>,
        dt: T,
        correction: T,
    ) -> FaultFlags {
        let c = &self.config;
        let lim = &c.limits;
        let mut cause = FaultFlags::NONE;
        if !period_ok(dt) {
            cause |= FaultFlags::BAD_PERIOD;
        }
        let p_b_ok = c.counter_pressure == CounterPressure::Desired || lim.pressure_ok(meas.p_b);
        if !(lim.motion_ok(meas.x, meas.v, c.cylinder.stroke)
            && lim.pressure_ok(meas.p_a)
            && lim.pressure_ok(meas.p_s)
            && p_b_ok)
        {
            cause |= FaultFlags::BAD_MEASUREMENT;
        }
        let m = &reference.motion;
        if !(lim.motion_ok(m.pos, m.vel, c.cylinder.stroke)
            && m.acc.abs() <= lim.a_max
            && m.jerk.abs() <= lim.j_max
            && lim.pressure_reference_ok(&reference.counter)
            && correction.is_finite())
        {
            cause |= FaultFlags::BAD_REFERENCE;
        }
        cause
    }

    #[inline(always)]
    fn command_span(&self) -> T {
        self.config.valve.u_max - self.config.valve.u_min
    }

    #[inline(always)]
    fn law(
        &mut self,
        meas: &CylinderMeasurement<T>,
        reference: &ArcMotionReference<T>,
        dt: T,
        correction: T,
    ) -> ArcMotionOutput<T> {
        let ArcMotion {
            config: c,
            cyl,
            valve: chamber_valve,
            friction: stribeck,
            k,
            s,
            guard,
        } = self;
        let k = &*k;
        let g = &c.gas;
        let gains = &c.gains;
        let (x, v, p_a, p_s) = (meas.x, meas.v, meas.p_a, meas.p_s);
        let dt_f = dt + s.gap;

        // Chamber A volume and its rate.
        let v_a = cyl.volume_a(x).max(g.min_volume);
        let v_a_rate = cyl.volume_rate_a(x, v);

        // Step 3 data: the regression channels (module docs).
        let u_prev = guard.last_command()[0];
        let spool = chamber_valve.spool(u_prev);
        // One evaluation of the flow law per tick: the regression's flows
        // and step 4's inverse are at the same pressures.
        let drives = chamber_valve.drives_at(p_s, c.p_atm, p_a, k.temp_factor);
        let flow = chamber_valve.flow_with(spool, &drives);
        let phi_raw = g.alpha_in * flow.inflow() - g.alpha_out * flow.outflow();
        let closed = closed_flow(chamber_valve, &flow, spool);
        let channels = [
            v_a * p_a * k.inv_rt,
            (g.alpha - T::one()) * p_a * v_a_rate * k.inv_rt,
            phi_raw,
        ];
        let first = !s.started;
        let (acc_estimate, filtered) = if first {
            s.accel.reset(v);
            s.reg.reset(&channels);
            s.holdoff = k.holdoff;
            s.started = true;
            (T::zero(), s.reg.output())
        } else {
            (s.accel.update(dt_f, v).vel, s.reg.update(dt_f, &channels))
        };
        let rls_y = filtered.derivative[0] + filtered.value[1];
        let rls_phi = filtered.value[2];
        let rls_excited = rls_phi.abs() >= c.c_q.min_excitation;
        let (mut rls_updated, mut c_q_active, mut rls_error) = (false, false, T::zero());
        if c.c_q.enabled && !first && s.holdoff <= T::zero() && rls_excited {
            let step = s.rls.update(&SVector::from([rls_phi]), rls_y);
            rls_updated = step.updated;
            c_q_active = step.active[0];
            rls_error = step.error;
        }
        if !first {
            s.holdoff = (s.holdoff - dt_f).max(T::zero());
        }
        let c_q = s.rls.estimate()[0];

        // Step 1: z1, z2 (eq. 7-9).
        let xd = &reference.motion;
        let z1 = x - xd.pos;
        let xr_vel = xd.vel - gains.k1 * z1;
        let z2 = v - xr_vel;
        let xr_acc = xd.acc - gains.k1 * (v - xd.vel);

        // Adaptation of d_F0 (eq. 20), then p_ad with the updated estimate.
        let frozen = c.freeze_adaptation_on_saturation && s.saturated;
        let d_f0_old = s.d_f0.estimate()[0];
        let mut d_f0_active = false;
        if c.d_f0.enabled && !frozen {
            d_f0_active = s.d_f0.update(&SVector::from([z2 * k.inv_m]), dt).active[0];
        }
        let d_f0 = s.d_f0.estimate()[0];
        let d_f0_rate = (d_f0 - d_f0_old) / dt;

        let v_f = match c.friction_velocity {
            FrictionVelocity::Measured => v,
            FrictionVelocity::Desired => xd.vel,
        };
        let (friction, friction_slope) = friction_and_slope(stribeck, k, v_f);
        // Where the slope enters p_ad': through x' (times a^) or through the
        // reference (times x_d'').
        let (slope_v, slope_t) = match c.friction_velocity {
            FrictionVelocity::Measured => (friction_slope, T::zero()),
            FrictionVelocity::Desired => (T::zero(), friction_slope * xd.acc),
        };
        let p_b_star = match c.counter_pressure {
            CounterPressure::Desired => reference.counter.p,
            CounterPressure::Measured => meas.p_b,
        };
        let p_ada = k.inv_aa
            * (k.area_b * p_b_star + k.atm_term + friction + c.external_force + c.mass * xr_acc
                - d_f0);
        let p_ads1 = -k.m_aa * gains.k2 * z2;
        let p_ads2 = -k.m_aa * k.kappa2 * z2;
        let p_ad = p_ada + p_ads1 + p_ads2;
        let z3 = p_a - p_ad;

        // Calculable part of p_ad' (eq. 22, module docs).
        let dpad_dx = -k.m_aa * k.kk2 * gains.k1;
        let dpad_dv = k.inv_aa * (slope_v - c.mass * gains.k1) - k.m_aa * k.kk2;
        let dpad_dt = k.inv_aa * slope_t
            + k.m_aa * (xd.jerk + gains.k1 * xd.acc)
            + k.m_aa * k.kk2 * (xd.acc + gains.k1 * xd.vel)
            + k.area_b * k.inv_aa * reference.counter.rate;
        let dpad_adapt = -k.inv_aa * d_f0_rate;
        let p_adc_rate = dpad_dx * v + dpad_dv * acc_estimate + dpad_dt + dpad_adapt;

        // Step 2: adaptation of d_pa0 (eq. 31), then q_md (eq. 23-27).
        let mut d_pa0_active = false;
        if c.d_pa0.enabled && !frozen {
            d_pa0_active = s.d_pa0.update(&SVector::from([z3]), dt).active[0];
        }
        let d_pa0 = s.d_pa0.estimate()[0];
        let v_rt = v_a * k.inv_rt;
        let q_mda_volume = g.alpha * p_a * v_a_rate * k.inv_rt;
        let q_mda_disturbance = -v_rt * d_pa0;
        let q_mda_pad = v_rt * p_adc_rate;
        let q_mda_coupling = -v_rt * k.area_a * z2 * k.inv_m;
        let q_mda = q_mda_volume + q_mda_disturbance + q_mda_pad + q_mda_coupling;
        let q_mds1 = -gains.k3 * z3 * v_rt;
        let q_mds2 = -k.kappa3 * z3 * v_rt;
        let q_md = q_mda + q_mds1 + q_mds2;

        // Step 4: flow inversion and correction.
        let valve = invert_virtual_flow_with(
            chamber_valve,
            q_md,
            k.alpha,
            c_q,
            &closed,
            &drives,
            correction,
        );
        if !(q_md.is_finite()
            && valve.command.is_finite()
            && d_f0_rate.is_finite()
            && rls_y.is_finite()
            && acc_estimate.is_finite())
        {
            // Overflow somewhere (only with extreme gains): a bad tick.
            return self.bad(FaultFlags::NONFINITE_COMMAND, dt);
        }
        let mut flags = FaultFlags::NONE;
        if valve.saturation != Saturation::None || valve.inverse_saturated {
            flags |= FaultFlags::SATURATED;
        }
        s.saturated = valve.saturation != Saturation::None;
        s.gap = T::zero();
        let guarded = guard.good_tick([valve.command], flags);
        ArcMotionOutput {
            command: guarded.command[0],
            saturation: valve.saturation,
            diag: ArcMotionDiagnostics {
                z1,
                z2,
                z3,
                xr_acc,
                acc_estimate,
                friction,
                friction_slope,
                p_ad,
                p_ada,
                p_ads1,
                p_ads2,
                p_adc_rate,
                dpad_dx,
                dpad_dv,
                dpad_dt,
                dpad_adapt,
                q_md,
                q_mda,
                q_mda_volume,
                q_mda_disturbance,
                q_mda_pad,
                q_mda_coupling,
                q_mds1,
                q_mds2,
                d_f0,
                d_pa0,
                c_q,
                d_f0_projection_active: d_f0_active,
                d_pa0_projection_active: d_pa0_active,
                c_q_projection_active: c_q_active,
                adaptation_frozen: frozen && (c.d_f0.enabled || c.d_pa0.enabled),
                rls_excited,
                rls_updated,
                rls_y,
                rls_phi,
                rls_error,
                valve,
                flags: guarded.flags,
            },
        }
    }

    fn bad(&mut self, cause: FaultFlags, dt: T) -> ArcMotionOutput<T> {
        if period_ok(dt) && self.s.started {
            let gap = self.s.gap + dt;
            if gap.is_finite() {
                self.s.gap = gap;
            }
        }
        // The regression needs the filters flushed of the gap.
        self.s.holdoff = self.k.holdoff;
        let g = self.guard.bad_tick(cause);
        ArcMotionOutput {
            command: g.command[0],
            saturation: Saturation::None,
            diag: ArcMotionDiagnostics {
                d_f0: self.d_f0(),
                d_pa0: self.d_pa0(),
                c_q: self.flow_coefficient(),
                flags: g.flags,
                ..Default::default()
            },
        }
    }
}

/// The nominal Stribeck friction F_f(v) of SYNC eq. 2 (correction
/// C2, the law of [`Stribeck::force`]) and its slope dF_f/dv
/// (module docs), from one `exp` and one `tanh`. `v` is bounded by the
/// measurement check (`|v| <= v_max`) or a finite reference, so no
/// overflow guard is needed here; equal to `Stribeck::force` up to
/// rounding (tested).
fn friction_and_slope<T: Real>(stribeck: &Stribeck<T>, k: &MotionConstants<T>, v: T) -> (T, T) {
    let f = stribeck.config();
    let r = v * k.inv_vs;
    let e = (-(r * r)).exp();
    let th = (v * k.inv_eta).tanh();
    let level = f.f_d + k.excess * e;
    let dlevel = -(r + r) * k.inv_vs * k.excess * e;
    (
        level * th + f.f_v * v,
        dlevel * th + level * (T::one() - th * th) * k.inv_eta + f.f_v,
    )
}

/// The flows of the closed valve (neutral spool) at the pressures of
/// `flow`, the flows at spool position `spool`: every edge flow is its
/// conductance times a drive that depends only on the pressures
/// ([`ProportionalValveConfig`]: `C min(|X|/x_max, 1) + C_leak` on the
/// edge the spool opens, `C_leak` on the other), so the closed flows are
/// the open ones scaled by `C_leak / (C_leak + C s)`.
fn closed_flow<T: Real>(
    valve: &ChamberValve<T>,
    flow: &ChamberFlow<T>,
    spool: T,
) -> ChamberFlow<T> {
    let vc = valve.config();
    let (c, leak) = (vc.flow.conductance, vc.leak_conductance);
    let s = crate::num::clamp_or(spool / vc.x_max, -T::one(), T::one(), T::zero());
    let scale = |open: T| {
        let g = leak + c * open;
        if g > T::zero() {
            leak / g
        } else {
            T::zero()
        }
    };
    if s >= T::zero() {
        ChamberFlow {
            supply_to_chamber: flow.supply_to_chamber * scale(s),
            chamber_to_exhaust: flow.chamber_to_exhaust,
        }
    } else {
        ChamberFlow {
            supply_to_chamber: flow.supply_to_chamber,
            chamber_to_exhaust: flow.chamber_to_exhaust * scale(-s),
        }
    }
}

/// A rodless cylinder with one single-chamber valve per chamber, built from
/// pneu-core's models, for the closed-loop tests of the ARC controllers.
#[cfg(test)]
pub(crate) mod test_plant;

#[cfg(test)]
mod tests;
