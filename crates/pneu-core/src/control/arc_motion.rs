//! Adaptive robust (ARC) motion controller by backstepping for a rodless
//! cylinder whose chamber A has its own proportional valve (SYNC
//! section III-B, steps 1-4; chamber B by
//! [`crate::control::arc_pressure::ArcPressure`], same
//! [`CylinderMeasurement`]). Model: SYNC eq. 1-4, Stribeck friction of eq. 2
//! ([`Stribeck`], correction C2), rodless [`Cylinder`] (`A_a = A_b = A`).
//!
//! - Step 1 (eq. 7-21): `z1 = x - x_d`, `z2 = x' - x_d' + k1 z1`, virtual
//!   pressure `p_ad = [A_b p_b* + (A_a - A_b) p_atm + F_f(v_f) + F_w + M x_r''
//!   - d_F0^] / A_a - (M / A_a) (k2 + h2^2 / (4 eps2)) z2`,
//!   `d_F0^' = Proj(Gamma2 z2 / M)`; `p_b*` per [`CounterPressure`]
//!   (correction C5), `v_f` per [`FrictionVelocity`].
//! - Step 2 (eq. 22-33): `z3 = p_a - p_ad`, virtual flow `q_md` from the
//!   calculable part of `p_ad'` (acceleration from a [`StateVariableFilter`])
//!   and `-(k3 + h3^2 / (4 eps3)) z3 V_a / (R T_s)`; `d_pa0^' = Proj(Gamma3 z3)`.
//! - Step 3 (eq. 34-37): `C_q^` (true over nominal valve flow) by
//!   [`Rls::update`] (correction C4) on [`RegressorFilter`] outputs, while
//!   `|phi| >= min_excitation` and the filters have settled.
//! - Step 4: `q_md / C_q^` as inflow or outflow (leak-aware, as in
//!   [`crate::control::arc_pressure`]) through
//!   [`ChamberValve::command_for_flow`]; [`ArcMotion::update_with_correction`]
//!   adds a correction (SYNC eq. 40-41) before the limits.
//!
//! Each step uses the estimates just updated; the state is updated in place.
//! Derivation, tick order and what the tests measure: docs/derivations.md,
//! section "SYNC: ARC motion controller (backstepping)".
//!
//! Bad ticks ([`crate::control::fault`]): `dt` not finite and positive, a used
//! measurement non-finite or outside [`MeasurementLimits`] (`p_b` only with
//! `CounterPressure::Measured`), a reference outside them, a non-finite
//! correction. They update nothing but the elapsed time (the filters bridge the
//! gap, the RLS waits for them to settle); the command is held, then
//! [`ArcMotionConfig::safe_command`]. A term that overflows (absurd gains only)
//! makes the tick bad (`FaultFlags::NONFINITE_COMMAND`).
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
        // `validate` checks the cylinder, valve, friction, c_q and
        // accel_filter sections.
        let cyl = Cylinder::from_validated(config.cylinder);
        let valve = ChamberValve::from_validated(config.valve);
        let friction = Stribeck::from_validated(config.friction);
        let s = MotionState {
            d_f0: config.d_f0.projection().in_section("d_f0")?,
            d_pa0: config.d_pa0.projection().in_section("d_pa0")?,
            rls: Rls::from_validated(config.c_q.rls),
            reg: RegressorFilter::from_validated(config.c_q.filter),
            accel: StateVariableFilter::from_validated(config.accel_filter),
            started: false,
            gap: T::zero(),
            holdoff: T::zero(),
            saturated: false,
        };
        let guard = FaultGuard::from_validated(config.fault, [config.safe_command])?;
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
        guard.retune(
            config.fault,
            [config.safe_command],
            [config.valve.u_min],
            [config.valve.u_max],
        )?;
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

        // Step 3 data: the regression channels (derivation, step 3).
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

        // Calculable part of p_ad' (eq. 22; derivation, step 2).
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

    #[inline(always)]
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
/// (derivation, step 2), from one `exp` and one `tanh`. `v` is bounded by the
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
