//! The configuration of [`super::SoftRotary`]: the chamber model
//! ([`VolumeMode`]), the outer-loop and ARC gains, the valve and hysteresis
//! models, the limits and the fault policy, with SOFT's values
//! ([`SoftRotaryConfig::soft_paper`]).

use super::GAMMA_SCALE;
use crate::adapt::ProjectionConfig;
use crate::chamber::AdiabaticConfig;
use crate::consts::{L_PER_S_BAR, P_ATM, T_REF};
use crate::control::fault::FaultConfig;
use crate::error::{check, check_clauses, Checks, ConfigError, ErrorKind};
use crate::filter::StateVariableFilterConfig;
use crate::flow::Iso6358Config;
use crate::hysteresis::MpiParams;
use crate::num::{At, Real};
use crate::valve::PwmValveConfig;
use crate::volume::{FusedVolumeConfig, VolumeEstimatorConfig, K_L1_SOFT};

/// How the controller obtains the chamber volume and its rate.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VolumeMode<T> {
    /// Variable volume: `V`, `V'` from the ToF volume estimator with this
    /// configuration (SOFT eq. 10-11, Fig. 3).
    Variable(VolumeEstimatorConfig<T>),
    /// Fixed volume (the paper's baseline): constant `volume` [m^3], > 0,
    /// `V' = 0`.
    Fixed {
        /// The constant chamber volume [m^3], > 0.
        volume: T,
    },
    /// Variable volume from the encoder + ToF estimator
    /// ([`crate::volume::FusedVolumeEstimator`]): the learnt map `l(theta)`, `V' = K_l1 g
    /// theta'` with the controller's filtered rate.
    Fused(FusedVolumeConfig<T>),
}

/// Configuration of [`super::SoftRotary`] (SI units, see the module doc).
///
/// Safe command: **both valves closed**, `u_1 = u_2 = 0` (output once a
/// fault latches, see the module doc).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftRotaryConfig<T: Real, const N: usize = 10, const M: usize = 10> {
    /// Forward MPI hysteresis model, **gauge pressure \[Pa\] -> rotation
    /// \[rad\]** (SOFT eq. 9a); its inverse is the feedforward. Checked by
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
    /// Rotation lag `tau` of the chamber \[s\], >= 0: the feedforward inverts
    /// `theta + tau theta' = Psi(P)` (viscoelastic lag), `P_ff =
    /// Psi^-1(theta_d + tau theta_d')` (correction C17); 0 is the static map
    /// of SOFT eq. 16.
    pub rotation_lag: T,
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
    /// Gas temperature in and out of the chamber \[K\], > 0 (the paper's `T0`).
    pub temperature: T,
    /// Atmospheric (exhaust) pressure [Pa abs], > 0; also the zero of the
    /// hysteresis model's gauge pressure.
    pub p_atm: T,
    /// Bound on the volume-rate error `delta_V_max = K_l1 delta_l,max`
    /// [m^3/s], >= 0 (eq. 11, 19).
    pub delta_v_max: T,
    /// Hysteresis band of the valve selection [Pa/s], >= 0 (derivation:
    /// docs/derivations.md, section "SOFT: the soft rotary controller").
    pub switch_band: T,
    /// Largest PWM duty, in (0, 1] (the paper's "maximum PWM input").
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
    /// SOFT's controller (appendix D) on its actuator, in SI. The paper's
    /// values and how they are read:
    /// - hysteresis: Table II, kPa gauge -> deg, converted to Pa -> rad
    ///   ([`MpiParams::soft_table2_si`]);
    /// - `K_p = 1.5`, `K_i = 1.5` read as kPa/deg and kPa/(deg s) (the
    ///   units of Table I and Table II): `k_p = 1500 * 180/pi =
    ///   85 943.7 Pa/rad`, `k_i = 85 943.7 Pa/(rad s)`;
    /// - `K = K_s = 15` [1/s] (no unit to convert);
    /// - `Gamma = 10` read as (l/(s bar))^2 per MPa^2 (gamma in l/(s bar),
    ///   `psi` in MPa/s per l/(s bar), `S` in MPa: the reading under which 10
    ///   moves `^gamma_2` across its range in about half a second for a
    ///   1 kPa pressure error on this actuator), i.e. `1e-27` in SI;
    /// - bounds `gamma_1 in [0.5661, 0.5750]`, `gamma_2 in [0.0073, 0.0684]`
    ///   l/(s bar) (correction C16), converted to m^3/(s Pa); initial estimate at their
    ///   midpoints ([`PwmValveConfig::soft_paper`], b = 0.35);
    /// - maximum PWM input 1.0.
    ///
    /// Not in the paper, our choices: `eps = 1e9 Pa^2/s` (over the actuator's
    /// range, 13-41 cm^3 and 120-200 kPa abs, `h` is 0.3-1.2e6 Pa/s, so the
    /// robust gain `h^2/(4 eps)` is 20-360 1/s and the discrete-time
    /// condition `(K + h^2/(4 eps)) dt <= 1` holds at 1 kHz with margin; the
    /// guaranteed ultimate bound `sqrt(eps/K)` is 8 kPa, actual errors are
    /// far smaller); `delta_l,max = 20 mm/s` (`delta_v_max = K_l1 * 0.02`);
    /// integral limit 30 kPa; rate filter pole 20 Hz; switching band
    /// 10 kPa/s (`K S` of 0.7 kPa); `P_d` in `[P_atm, P_atm + 80 kPa]` (the range of Table II's
    /// fit); variable volume with [`VolumeEstimatorConfig::soft_paper`];
    /// plausible rotations `[-90, 270]` deg, pressures `[20 kPa, 1.1 MPa]`
    /// abs; `T = 293.15 K`, `P_atm = 101 325 Pa`; default fault policy
    /// (the fault latches after 3 bad ticks in a row, 3 ms at 1 kHz; 20-tick
    /// recovery ramp).
    /// The paper's "inverse hysteresis model's gain K_c = 20" is not used:
    /// the paper does not say what it multiplies.
    pub fn soft_paper() -> Self {
        let per_deg = 180.0 / core::f64::consts::PI;
        Self {
            hysteresis: MpiParams::soft_table2_si(),
            k_p: T::of(1.5e3 * per_deg),
            k_i: T::of(1.5e3 * per_deg),
            integral_limit: T::of(30.0e3),
            rate_filter_hz: T::of(20.0),
            rotation_lag: T::zero(),
            k: T::of(15.0),
            epsilon: T::of(1.0e9),
            adaptation_gain: [T::of(10.0 / GAMMA_SCALE); 2],
            gamma_min: [T::of(0.5661 * L_PER_S_BAR), T::of(0.0073 * L_PER_S_BAR)],
            gamma_max: [T::of(0.5750 * L_PER_S_BAR), T::of(0.0684 * L_PER_S_BAR)],
            valve: PwmValveConfig::soft_paper(),
            chamber: AdiabaticConfig::air(),
            temperature: T::of(T_REF),
            p_atm: T::of(P_ATM),
            delta_v_max: T::of(K_L1_SOFT * 0.02),
            switch_band: T::of(1.0e4),
            duty_max: T::one(),
            p_d_min: T::of(P_ATM),
            p_d_max: T::of(P_ATM + 80.0e3),
            volume: VolumeMode::Variable(VolumeEstimatorConfig::soft_paper()),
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
        let mut c = Checks::new();
        check_clauses!(c, self;
            sections: hysteresis;
            non_negative: k_p, k_i, integral_limit;
            positive: rate_filter_hz;
        );
        c.positive("rate_filter_hz", self.rate_filter_hz * T::two_pi());
        check_clauses!(c, self; non_negative: rotation_lag; positive: k, epsilon);
        for g in self.adaptation_gain {
            c.positive("adaptation_gain", g);
            c.positive("adaptation_gain", g * T::of(GAMMA_SCALE));
        }
        for j in 0..2 {
            c.bounds(
                "gamma_min",
                self.gamma_min.at(j),
                "gamma_max",
                self.gamma_max.at(j),
            );
            c.finite("gamma_min", self.gamma_min.at(j) / T::of(L_PER_S_BAR));
            c.finite("gamma_max", self.gamma_max.at(j) / T::of(L_PER_S_BAR));
        }
        c.positive("gamma_min", self.gamma_min[0]);
        c.non_negative("gamma_min", self.gamma_min[1]);
        c.refuse(
            self.gamma_max[1] >= self.gamma_min[0],
            "gamma_max",
            ErrorKind::NotInvertible,
        );
        c.section("valve", self.valve.validate());
        let valve = &self.valve;
        c.section(
            "valve",
            check(|c| {
                c.in_closed("k_c1", valve.k_c1, self.gamma_min[0], self.gamma_max[0]);
                c.in_closed("k_c0", valve.k_c0, self.gamma_min[1], self.gamma_max[1]);
            }),
        );
        check_clauses!(c, self;
            sections: chamber;
            positive: temperature, p_atm;
            non_negative: delta_v_max, switch_band;
            positive: duty_max;
        );
        c.in_closed("duty_max", self.duty_max, T::zero(), T::one());
        check_clauses!(c, self; positive: p_d_min; bounds: p_d_min..p_d_max);
        c.section(
            "volume",
            match self.volume {
                VolumeMode::Variable(v) => v.validate(),
                VolumeMode::Fused(v) => v.validate(),
                VolumeMode::Fixed { volume } => check(|c| c.positive("volume", volume)),
            },
        );
        check_clauses!(c, self;
            bounds: theta_min..theta_max;
            positive: pressure_min;
            bounds: pressure_min..pressure_max;
        );
        c.record(self.fault.validate());
        c.done()
    }

    pub(super) fn projection(&self) -> ProjectionConfig<T, 2> {
        let s = T::of(1.0 / L_PER_S_BAR);
        let g = T::of(GAMMA_SCALE);
        ProjectionConfig::diagonal(
            [self.adaptation_gain[0] * g, self.adaptation_gain[1] * g],
            [self.gamma_min[0] * s, self.gamma_min[1] * s],
            [self.gamma_max[0] * s, self.gamma_max[1] * s],
            [self.valve.k_c1 * s, self.valve.k_c0 * s],
        )
    }

    pub(super) fn iso(&self) -> Iso6358Config<T> {
        Iso6358Config {
            conductance: self.valve.k_c1,
            b: self.valve.b,
            m: self.valve.m,
            laminar_ratio: self.valve.laminar_ratio,
            t_ref: self.valve.t_ref,
            rho_ref: self.valve.rho_ref,
        }
    }

    pub(super) fn rate_filter(&self) -> StateVariableFilterConfig<T> {
        StateVariableFilterConfig {
            pole_hz: self.rate_filter_hz,
        }
    }
}
