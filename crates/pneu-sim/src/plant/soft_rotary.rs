//! The soft rotary actuator of SOFT (section II, eq. 1-4, 9a, 10), with
//! its own TRUE parameters (different from the controller's estimates).
//!
//! State `[P, theta]` (Pa abs, rad). Inputs per control period: the duties
//! `u_1` (charging valve, regulator -> chamber) and `u_2` (exhausting valve,
//! chamber -> atmosphere), each in [0, 1], averaged over the PWM period
//! (SOFT eq. 2: conductance `C(u) = max(K_c1 u - K_c0, 0)`, NaN duty:
//! closed), the load torque `tau_L` (N m, load `torque`) and the regulator
//! pressure `P_reg` (supply `regulator`).
//!
//! - Valve flows (SOFT eq. 4a-b, [`PwmValve`]): `q_1 = C(u_1) rho0
//!   sqrt(T0/T) P_reg f(P/P_reg)`, `q_2 = C(u_2) rho0 sqrt(T0/T) P
//!   f(P_atm/P)`, signed (back flow when the pressure difference reverses),
//!   with the TRUE `K_c1`, `K_c0` (inside SOFT eq. 12's bounds, away
//!   from the controller's initial estimate at their midpoints).
//! - Chamber (SOFT eq. 3, [`Adiabatic`]): `P' = (k R T (q_1 - q_2) - k P
//!   V') / V`, inflow and outflow at `T`.
//! - Volume (SOFT eq. 10): `V = K_l1 l + K_l0`, with the ToF distance a
//!   function of the rotation and of the gauge pressure (the wall balloons),
//!   `l = l_0 + k_l theta + k_b (P - P_atm)` (defaults: 85 mm at theta = 0,
//!   60 mm per 120 deg, so 14.5 cm^3 at 0 deg and 28.9 cm^3 at 80 deg
//!   unpressurised, plus 6 mm, 2.2 cm^3, at 80 kPa gauge). The rotation
//!   alone does not give the volume: at one rotation the pressure differs
//!   between loading and unloading (hysteresis) and with the load (a loaded
//!   chamber needs more pressure for the same rotation). With
//!   `V' = K_l1 (k_l theta' + k_b P')` in eq. 3 the pressure rate is
//!   `P' = (k R T (q_1 - q_2) - k P K_l1 k_l theta') / (V + k P K_l1 k_b)`:
//!   the ballooning wall adds a capacitance.
//! - Rotation: a first-order lag toward the loaded hysteretic equilibrium,
//!   `theta' = (theta_eq - theta) / tau_r`, `theta_eq = max(Psi(P - P_atm) -
//!   tau_L / k_t, 0)`: `Psi` is the forward MPI model (SOFT eq. 9a) with
//!   the plant's TRUE parameters (Table II in SI, play weights `w_h` times
//!   `w_h_scale`, deadzone weights `w_d` times `w_d_scale`, all thresholds
//!   times `threshold_scale`); the load acts as a torsional spring of
//!   stiffness `k_t` that takes `tau_L / k_t` off the rotation (a linear
//!   compliance model: the paper gives no torque model); the actuator rests
//!   on its stop at `theta = 0`.
//!
//! **Hysteresis is not an ODE state.** The MPI operator has memory (its play
//! states) and is rate independent, so it is not differentiable along the
//! RK4 stages. [`SoftRotaryPlant::advance`] evaluates `Psi` once per RK4
//! substep, at the substep's start pressure (this advances the play
//! memory), and holds `theta_eq` through the four stages of that substep.
//! This is first order in the substep for the coupling `P -> theta_eq` (the
//! lag `tau_r` = 50 ms is 500 substeps of the scenario's 100 us, so the error is small);
//! everything else is classical RK4.
//!
//! Signals: `pressure` (P, Pa abs), `theta` (rad), `tof` (l, m), `volume`
//! (m^3), `p_reg` (Pa abs), `theta_eq` (rad), `torque` (N m).

use crate::config::{check_closed, check_pos_max, check_range};
use crate::error::SimConfigError;
use crate::metrics::Stat;
use crate::metrics::{MetricSignal, MetricSpec, Sampling, Source};
use crate::plant::{command, non_positive_pressure, OutsideDomain, PlantModel};
use crate::rk4::{rk4_step, Diverged, Rk4, System};
use pneu_core::chamber::{Adiabatic, AdiabaticConfig, GasStream};
use pneu_core::consts::{P_ATM, T_REF};
use pneu_core::hysteresis::{Mpi, MpiInverse, MpiParams};
use pneu_core::num::clamp_or;
use pneu_core::valve::{PwmValve, PwmValveConfig};
use pneu_core::volume::{K_L0_SOFT, K_L1_SOFT};
use serde::{Deserialize, Serialize};

/// State index: chamber pressure [Pa abs].
pub const P: usize = 0;
/// State index: rotation \[rad\].
pub const THETA: usize = 1;
/// State size.
pub const STATES: usize = 2;

const STATE_NAMES: [&str; STATES] = ["pressure", "theta"];
const SIGNALS: [&str; 7] = [
    "pressure", "theta", "tof", "volume", "p_reg", "theta_eq", "torque",
];
/// The largest load torque magnitude, `load` and a `load_step` value
/// \[N m\].
pub const LOAD_MAX_NM: f64 = 100.0;
const DEG: f64 = std::f64::consts::PI / 180.0;

/// The plant's parameters, as `[plant]` with `kind = "soft_rotary"`;
/// [`SoftRotaryPlantConfig::default_true`] gives the scenario's values. Every
/// key is required in a file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoftRotaryPlantConfig {
    /// Atmospheric (exhaust) pressure [Pa abs], in (0, 2e5].
    pub p_atm: f64,
    /// Regulator pressure [Pa abs], in (p_atm, 1e6] (supply
    /// `regulator`).
    pub p_reg: f64,
    /// Gas temperature T \[K\], in [200, 400].
    pub temperature: f64,
    /// TRUE valve slope `K_c1` [l/(s bar)], in (0, 10].
    pub k_c1_l_per_s_bar: f64,
    /// TRUE valve offset `K_c0` [l/(s bar)], in [0, k_c1).
    pub k_c0_l_per_s_bar: f64,
    /// Critical pressure ratio b of the valves, in (0, 1).
    pub b: f64,
    /// Start of the laminar region of the valves, in (b, 1].
    pub laminar_ratio: f64,
    /// `K_l1` of eq. 10 [m^2], in (0, 1].
    pub k_l1: f64,
    /// `K_l0` of eq. 10 [m^3], in [-1, 1].
    pub k_l0: f64,
    /// ToF distance at theta = 0, `l_0` \[m\], in (0, 1].
    pub tof_at_zero: f64,
    /// ToF distance per rotation `k_l` [m/rad], in [0, 1].
    pub tof_per_rad: f64,
    /// ToF distance per gauge pressure `k_b` (wall ballooning) [m/Pa], in
    /// [0, 1e-5]; optional in TOML (default 0: no ballooning).
    #[serde(default)]
    pub tof_per_pa: f64,
    /// Scale of Table II's play weights `w_h` (true / nominal), in (0, 10].
    pub w_h_scale: f64,
    /// Scale of Table II's deadzone weights `w_d`, in (0, 10].
    pub w_d_scale: f64,
    /// Scale of Table II's thresholds `r_h` and `d`, in (0, 10].
    pub threshold_scale: f64,
    /// Rotation lag `tau_r` \[s\], in (0, 10]; must be at least 4 RK4 steps.
    pub rotation_lag: f64,
    /// Torsional stiffness against the load `k_t` [N m/rad], in (0, 1e4].
    pub load_stiffness: f64,
    /// Nominal load torque [N m], in [-100, 100] (load `torque`).
    pub load: f64,
    /// Initial rotation \[deg\] on the virgin loading curve (the pressure is
    /// the one that holds it unloaded), in [0, 180].
    pub initial_rotation_deg: f64,
}

impl SoftRotaryPlantConfig {
    /// The scenario's TRUE plant: SOFT's actuator with documented
    /// mismatch against the controller's nominal model:
    /// - regulator 200 kPa abs (about 100 kPa gauge, above Table II's 80 kPa
    ///   fit range), atmosphere 101 325 Pa, 293.15 K;
    /// - valves `K_c1 = 0.5720`, `K_c0 = 0.0560` l/(s bar) (controller's
    ///   initial estimate: the midpoints 0.57055, 0.03785), b = 0.35,
    ///   laminar above 0.995;
    /// - volume: the paper's `K_l1`, `K_l0` (the controller's ToF model is
    ///   exact; its fixed-volume mode is not), `l = 85 mm + 60 mm/120 deg
    ///   theta + 7.5e-8 m/Pa (P - P_atm)` (ballooning: 6 mm at 80 kPa
    ///   gauge, our assumption; SOFT's eq. 10 fit gives no pressure term);
    /// - hysteresis: Table II with `w_h` +8 %, `w_d` -3 %, thresholds +5 %
    ///   (loading slope +4.8 %, shifted corners);
    /// - rotation lag 50 ms; stiffness 6 N m/rad (0.5 N m takes 4.8 deg off
    ///   the rotation, 0.9 N m 8.6 deg); no load; start at 20 deg.
    pub fn default_true() -> Self {
        Self {
            p_atm: P_ATM,
            p_reg: 2.0e5,
            temperature: T_REF,
            k_c1_l_per_s_bar: 0.5720,
            k_c0_l_per_s_bar: 0.0560,
            b: 0.35,
            laminar_ratio: 0.995,
            k_l1: K_L1_SOFT,
            k_l0: K_L0_SOFT,
            tof_at_zero: 0.085,
            tof_per_rad: 0.060 / (120.0 * DEG),
            tof_per_pa: 7.5e-8,
            w_h_scale: 1.08,
            w_d_scale: 0.97,
            threshold_scale: 1.05,
            rotation_lag: 0.05,
            load_stiffness: 6.0,
            load: 0.0,
            initial_rotation_deg: 20.0,
        }
    }

    /// Checks every key (names relative to `[plant]`) with the ranges in
    /// the field docs, and that the volume is positive over [0, 180] deg.
    pub fn validate(&self) -> Result<(), SimConfigError> {
        let pa = check_pos_max("p_atm", self.p_atm, 2e5)?;
        check_range("p_reg", self.p_reg, pa, false, 1e6, true)?;
        check_closed("temperature", self.temperature, 200.0, 400.0)?;
        let k1 = check_pos_max("k_c1_l_per_s_bar", self.k_c1_l_per_s_bar, 10.0)?;
        check_range(
            "k_c0_l_per_s_bar",
            self.k_c0_l_per_s_bar,
            0.0,
            true,
            k1,
            false,
        )?;
        let b = check_range("b", self.b, 0.0, false, 1.0, false)?;
        check_range("laminar_ratio", self.laminar_ratio, b, false, 1.0, true)?;
        check_pos_max("k_l1", self.k_l1, 1.0)?;
        check_closed("k_l0", self.k_l0, -1.0, 1.0)?;
        check_pos_max("tof_at_zero", self.tof_at_zero, 1.0)?;
        check_closed("tof_per_rad", self.tof_per_rad, 0.0, 1.0)?;
        check_closed("tof_per_pa", self.tof_per_pa, 0.0, 1e-5)?;
        check_pos_max("w_h_scale", self.w_h_scale, 10.0)?;
        check_pos_max("w_d_scale", self.w_d_scale, 10.0)?;
        check_pos_max("threshold_scale", self.threshold_scale, 10.0)?;
        check_pos_max("rotation_lag", self.rotation_lag, 10.0)?;
        check_pos_max("load_stiffness", self.load_stiffness, 1e4)?;
        check_closed("load", self.load, -LOAD_MAX_NM, LOAD_MAX_NM)?;
        check_closed(
            "initial_rotation_deg",
            self.initial_rotation_deg,
            0.0,
            180.0,
        )?;
        // The volume grows with theta and P (both coefficients >= 0), so
        // its least value is at theta = 0 and P = P_atm.
        for theta in [0.0, 180.0 * DEG] {
            let v = self.k_l1 * (self.tof_at_zero + self.tof_per_rad * theta) + self.k_l0;
            if v.is_nan() || v <= 0.0 {
                return Err(SimConfigError::new(
                    "k_l0",
                    format!(
                        "the volume K_l1 l + K_l0 must be > 0 for rotations in [0, 180] deg, got {} m^3",
                        crate::error::Num(v)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The TRUE hysteresis parameters: Table II (SI) with the scales.
    pub fn hysteresis(&self) -> MpiParams<f64, 10, 10> {
        let mut p = MpiParams::<f64, 10, 10>::soft_table2_si();
        p.w_h *= self.w_h_scale;
        p.w_d *= self.w_d_scale;
        p.r_h *= self.threshold_scale;
        p.d *= self.threshold_scale;
        p
    }
}

/// What is held over one RK4 substep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftRotaryInput {
    /// Charging duty in [0, 1] (NaN: 0).
    pub u1: f64,
    /// Exhausting duty in [0, 1] (NaN: 0).
    pub u2: f64,
    /// Loaded equilibrium rotation of this substep \[rad\].
    pub theta_eq: f64,
}

/// The right-hand side (module doc); the hysteresis lives in
/// [`SoftRotaryPlant`].
#[derive(Debug, Clone, Copy)]
pub struct SoftRotaryModel {
    config: SoftRotaryPlantConfig,
    valve: PwmValve<f64>,
    gas: Adiabatic<f64>,
    regulator: f64,
}

impl SoftRotaryModel {
    /// ToF distance \[m\] at rotation `theta` \[rad\] and chamber pressure
    /// `p` [Pa abs] (pressures below the atmosphere do not shrink it).
    pub fn distance(&self, theta: f64, p: f64) -> f64 {
        let c = &self.config;
        let gauge = (p - c.p_atm).max(0.0);
        c.tof_at_zero + c.tof_per_rad * theta + c.tof_per_pa * gauge
    }

    /// Chamber volume [m^3] at rotation `theta` and pressure `p` (eq. 10).
    pub fn volume(&self, theta: f64, p: f64) -> f64 {
        self.config.k_l1 * self.distance(theta, p) + self.config.k_l0
    }
}

impl System<STATES> for SoftRotaryModel {
    type Input = SoftRotaryInput;

    fn derivative(&self, _t: f64, x: &[f64; STATES], u: &SoftRotaryInput) -> [f64; STATES] {
        let c = &self.config;
        let (p, theta) = (x[P], x[THETA]);
        let rate = (u.theta_eq - theta) / c.rotation_lag;
        let v = self.volume(theta, p);
        let v_rate = c.k_l1 * c.tof_per_rad * rate;
        let t = c.temperature;
        let q1 = self.valve.charge_flow(u.u1, self.regulator, p, t);
        let q2 = self.valve.exhaust_flow(u.u2, p, c.p_atm, t);
        let dp = self.gas.pressure_rate(
            p,
            GasStream {
                mass_flow: q1,
                temperature: t,
            },
            GasStream {
                mass_flow: q2,
                temperature: t,
            },
            v,
            v_rate,
        );
        // The ballooning wall's capacitance (module doc); none below P_atm.
        let balloon = if p > c.p_atm {
            self.gas.config().heat_ratio * p * c.k_l1 * c.tof_per_pa
        } else {
            0.0
        };
        [dp * v / (v + balloon), rate]
    }
}

/// The soft rotary plant (module doc).
#[derive(Debug, Clone)]
pub struct SoftRotaryPlant {
    model: SoftRotaryModel,
    mpi: Mpi<f64, 10, 10>,
    state: [f64; STATES],
    load: f64,
    theta_eq: f64,
}

impl SoftRotaryPlant {
    /// Validates `config` and starts at rest at `initial_rotation_deg` on
    /// the virgin loading curve of the TRUE model (unloaded).
    pub fn new(config: &SoftRotaryPlantConfig) -> Result<Self, SimConfigError> {
        config.validate()?;
        let params = config.hysteresis();
        let mut mpi = Mpi::new(params)?;
        let p_gauge = MpiInverse::new(params)?.inverse(config.initial_rotation_deg * DEG);
        let theta0 = mpi.forward(p_gauge);
        let valve = PwmValve::new(
            PwmValveConfig::with_coefficients_l_per_s_bar(
                config.k_c1_l_per_s_bar,
                config.k_c0_l_per_s_bar,
                config.b,
            )
            .with_laminar_ratio(config.laminar_ratio),
        )?;
        let gas = Adiabatic::new(AdiabaticConfig::air())?;
        Ok(Self {
            model: SoftRotaryModel {
                config: *config,
                valve,
                gas,
                regulator: config.p_reg,
            },
            mpi,
            state: [config.p_atm + p_gauge, theta0],
            load: config.load,
            theta_eq: theta0,
        })
    }

    /// The state `[P, theta]`.
    pub fn state(&self) -> [f64; STATES] {
        self.state
    }

    /// The model (volume and distance maps).
    pub fn model(&self) -> &SoftRotaryModel {
        &self.model
    }

    /// Loaded equilibrium at pressure `p` (advances the MPI memory):
    /// `max(Psi(p - P_atm) - tau_L / k_t, 0)`; NaN propagates.
    fn equilibrium(&mut self, p: f64) -> f64 {
        let c = &self.model.config;
        let free = self.mpi.forward(p - c.p_atm);
        let loaded = free - self.load / c.load_stiffness;
        if loaded < 0.0 {
            0.0
        } else {
            loaded
        }
    }
}

impl PlantModel for SoftRotaryPlant {
    fn signal_names(&self) -> &[&'static str] {
        &SIGNALS
    }

    fn read_signals(&self, out: &mut [f64]) {
        let [p, theta] = self.state;
        let values = [
            p,
            theta,
            self.model.distance(theta, p),
            self.model.volume(theta, p),
            self.model.regulator,
            self.theta_eq,
            self.load,
        ];
        for (o, v) in out.iter_mut().zip(values) {
            *o = v;
        }
    }

    fn command_names(&self) -> &[&'static str] {
        &["u1", "u2"]
    }

    fn load_names(&self) -> &[&'static str] {
        &["torque"]
    }

    fn nominal_loads(&self) -> Vec<f64> {
        vec![self.model.config.load]
    }

    fn supply_names(&self) -> &[&'static str] {
        &["regulator"]
    }

    fn nominal_supplies(&self) -> Vec<f64> {
        vec![self.model.config.p_reg]
    }

    fn atmosphere(&self) -> f64 {
        self.model.config.p_atm
    }

    fn set_boundary(&mut self, loads: &[f64], supplies: &[f64]) {
        self.load = loads.first().copied().unwrap_or(self.model.config.load);
        self.model.regulator = supplies.first().copied().unwrap_or(self.model.config.p_reg);
    }

    /// `u1`, `u2`: PWM duties in [0, 1].
    fn command_ranges(&self) -> Vec<[f64; 2]> {
        vec![[0.0, 1.0]; 2]
    }

    /// `torque`: the range of `load`.
    fn load_ranges(&self) -> Vec<[f64; 2]> {
        vec![[-LOAD_MAX_NM, LOAD_MAX_NM]]
    }

    /// `pressure` must stay above 0 Pa absolute.
    fn outside_domain(&self) -> Option<OutsideDomain> {
        non_positive_pressure(&self.state, &[P])
    }

    fn state_names(&self) -> &[&'static str] {
        &STATE_NAMES
    }

    /// `pressure_min_abs_kpa`, `pressure_max_abs_kpa`: the lowest and
    /// highest chamber pressure over the ticks (kPa abs; the physical band
    /// is [atmosphere, regulator]).
    fn metrics(&self) -> Vec<MetricSpec> {
        let s = |stat, key: &str| MetricSpec {
            signal: MetricSignal::Value(Source::Plant("pressure".into())),
            sampling: Sampling::EveryTick,
            outputs: vec![(stat, key.to_owned())],
            scale: 1e-3,
        };
        vec![
            s(Stat::Min, "pressure_min_abs_kpa"),
            s(Stat::Max, "pressure_max_abs_kpa"),
        ]
    }

    fn check_step(&self, h: f64) -> Result<(), SimConfigError> {
        let tau = self.model.config.rotation_lag;
        if h * 4.0 > tau {
            return Err(SimConfigError::new(
                "rotation_lag",
                format!(
                    "must be at least 4 RK4 steps ({} s), got {}",
                    crate::error::Num(4.0 * h),
                    crate::error::Num(tau)
                ),
            ));
        }
        Ok(())
    }

    /// One control period: per RK4 substep, `theta_eq` from the MPI at the
    /// substep's start pressure (module doc), then one RK4 step with the
    /// duties (clamped to [0, 1], NaN: closed) held.
    fn advance(&mut self, rk: &Rk4, t0: f64, commands: &[f64]) -> Result<(), Diverged> {
        let u1 = clamp_or(command(commands, 0), 0.0, 1.0, 0.0);
        let u2 = clamp_or(command(commands, 1), 0.0, 1.0, 0.0);
        let h = rk.step_size();
        for j in 0..rk.substeps() {
            let t = t0 + f64::from(j) * h;
            self.theta_eq = self.equilibrium(self.state[P]);
            let input = SoftRotaryInput {
                u1,
                u2,
                theta_eq: self.theta_eq,
            };
            let next = rk4_step(&self.model, t, &self.state, &input, h);
            if let Some(component) = next.iter().position(|v| !v.is_finite()) {
                return Err(Diverged { t, component });
            }
            self.state = next;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
