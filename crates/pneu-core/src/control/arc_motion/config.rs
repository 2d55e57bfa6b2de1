//! The configuration of [`super::ArcMotion`]: gains, estimator and filter
//! settings, nominal models and limits, with SYNC's values.

use crate::chamber::{CylinderConfig, PolytropicConfig};
use crate::control::arc_pressure::{MeasurementLimits, ScalarAdaptationConfig};
use crate::control::fault::FaultConfig;
use crate::error::{check_clauses, positive, Checks, ConfigError};
use crate::filter::{RegressorFilterConfig, StateVariableFilterConfig};
use crate::friction::StribeckConfig;
use crate::num::{At, Real};
use crate::rls::{RlsConfig, SVector};
use crate::valve::ProportionalValveConfig;

/// Which counter pressure enters `p_ada` (SYNC eq. 12, correction
/// C5; docs/derivations.md, section "Corrections", C5).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CounterPressure {
    /// The desired counter pressure `p_bd` (SYNC eq. 12 as printed).
    #[default]
    Desired,
    /// The measured `p_b` (SYNC eq. 10).
    Measured,
}

/// The velocity at which the friction compensation of eq. 12 is evaluated
/// (why `Desired` is the preset's choice: docs/derivations.md, section
/// "SYNC: ARC motion controller (backstepping)").
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FrictionVelocity {
    /// The measured velocity x' (SYNC eq. 12 as printed).
    #[default]
    Measured,
    /// The desired velocity x_d' (desired compensation).
    Desired,
}

/// Gains of the ARC motion law (module docs).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArcMotionGains<T> {
    /// k1 [1/s], > 0: `z1` follows `z2` with this rate (eq. 8).
    pub k1: T,
    /// k2 [1/s], > 0 (eq. 14).
    pub k2: T,
    /// k3 [1/s], > 0 (eq. 26).
    pub k3: T,
    /// h2 [m/s^2], >= 0: bound on `|(-d_F0~ + d_F~) / M|` (eq. 15).
    pub h2: T,
    /// eps2 [m^2/s^3], > 0 (eq. 15).
    pub eps2: T,
    /// h3 [Pa/s], >= 0: bound on `|-d_pa0~ + d_pa~ - p_adu'|` (eq. 27).
    pub h3: T,
    /// eps3 [Pa^2/s], > 0 (eq. 27).
    pub eps3: T,
}

impl<T: Real> ArcMotionGains<T> {
    /// Checks every field (`"k1"`, ..., `"eps3"`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut c = Checks::new();
        check_clauses!(c, self;
            positive: k1, k2, k3;
            non_negative: h2;
            positive: eps2;
            non_negative: h3;
            positive: eps3;
        );
        c.finite("h2", self.h2 * self.h2 / (T::of(4.0) * self.eps2));
        c.finite("h3", self.h3 * self.h3 / (T::of(4.0) * self.eps3));
        c.done()
    }

    /// The robust gains `h2^2 / (4 eps2)`, `h3^2 / (4 eps3)` [1/s].
    pub fn robust_gains(&self) -> (T, T) {
        let four = T::of(4.0);
        (
            self.h2 * self.h2 / (four * self.eps2),
            self.h3 * self.h3 / (four * self.eps3),
        )
    }
}

/// On-line estimation of the flow coefficient (SYNC step 3).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowCoefficientConfig<T: Real> {
    /// False: `C_q^` stays at `rls.theta0`.
    pub enabled: bool,
    /// Least squares, sampled form (one update per tick): `lambda` is the
    /// forgetting factor per tick, `nu`, `p0`, `p_max`, `q` are in
    /// `1/(kg/s)^2`, `theta_min`, `theta_max` bound `C_q^` (`theta_min` >
    /// 0), `theta0` is its initial value. `alpha` is not used.
    pub rls: RlsConfig<T, 1>,
    /// Regressor filter `lambda_f / (s + lambda_f)`.
    pub filter: RegressorFilterConfig<T>,
    /// Least `|phi|` [kg/s] for an update ("RLS not excited" below), >= 0.
    pub min_excitation: T,
}

impl<T: Real> FlowCoefficientConfig<T> {
    /// Checks every field (`"rls.p0"`, `"filter.cutoff_hz"`,
    /// `"min_excitation"`, `"rls.theta_min"` must be > 0).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut c = Checks::new();
        c.section("rls", self.rls.validate());
        c.section(
            "rls",
            positive("theta_min", self.rls.theta_min.at(0)).map(drop),
        );
        check_clauses!(c, self; sections: filter; non_negative: min_excitation);
        c.done()
    }
}

/// Configuration of [`ArcMotion`](super::ArcMotion). Physical units; validated by
/// [`ArcMotion::new`](super::ArcMotion::new) (nested fields are named `"gains.k2"`,
/// `"c_q.rls.p0"`, `"valve.flow.b"`, ...).
///
/// Safe command: `safe_command`, output once a fault latches (see
/// [`crate::control::fault`]); for an MPYE the neutral 5 V (chamber A
/// sealed up to the leakage). It is also held before the first good tick.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArcMotionConfig<T: Real> {
    /// Nominal cylinder (area A = A_a = A_b, stroke, dead length).
    pub cylinder: CylinderConfig<T>,
    /// Nominal moving mass M \[kg\], > 0.
    pub mass: T,
    /// Nominal external force F_w \[N\] (against +x), finite.
    pub external_force: T,
    /// Atmospheric (= exhaust) pressure [Pa abs], > 0.
    pub p_atm: T,
    /// Nominal friction (SYNC eq. 2).
    pub friction: StribeckConfig<T>,
    /// Nominal polytropic coefficients, R, T_s (SYNC eq. 3).
    pub gas: PolytropicConfig<T>,
    /// Nominal model of the chamber-A valve.
    pub valve: ProportionalValveConfig<T>,
    /// Gains.
    pub gains: ArcMotionGains<T>,
    /// Adaptation of d_F0 \[N\] (eq. 20; `tau = z2 / M` [m/(s kg)], so
    /// `gamma` is in N kg / m = kg^2/s^2).
    pub d_f0: ScalarAdaptationConfig<T>,
    /// Adaptation of d_pa0 [Pa/s] (eq. 31; `tau = z3` \[Pa\], `gamma` in 1/s^2).
    pub d_pa0: ScalarAdaptationConfig<T>,
    /// Flow-coefficient estimation (step 3).
    pub c_q: FlowCoefficientConfig<T>,
    /// Differentiating filter giving the acceleration from the velocity.
    pub accel_filter: StateVariableFilterConfig<T>,
    /// Counter pressure in eq. 12 (correction C5).
    pub counter_pressure: CounterPressure,
    /// Velocity of the friction compensation in eq. 12.
    pub friction_velocity: FrictionVelocity,
    /// Skip the d_F0 / d_pa0 adaptation on ticks whose previous command was
    /// saturated.
    pub freeze_adaptation_on_saturation: bool,
    /// Measurement plausibility limits.
    pub limits: MeasurementLimits<T>,
    /// Command output once a fault latches \[V\], in `[valve.u_min,
    /// valve.u_max]`.
    pub safe_command: T,
    /// Fault policy.
    pub fault: FaultConfig,
}

impl<T: Real> ArcMotionConfig<T> {
    /// SYNC's motion loop on a DGPIL-25-500 (2 kg moving mass, the
    /// Stribeck friction of [`StribeckConfig`] given here: F_d = 30 N,
    /// F_s = 45 N, x'_s = 0.015 m/s, eta = 5 mm/s, f_v = 60 N s/m) with an
    /// MPYE-5-1/8-HF on chamber A, Richer-Hurmuzlu coefficients, and the
    /// gains the tests of this module run: k1 = 20, k2 = 30, k3 = 60 1/s,
    /// h2 = 4 m/s^2, eps2 = 0.1 m^2/s^3 (robust gain 40 1/s), h3 = 2e5 Pa/s,
    /// eps3 = 2e8 Pa^2/s (50 1/s); d_F0 in [-60, 60] N (Gamma2 = 2e4),
    /// d_pa0 in [-2e5, 2e5] Pa/s (Gamma3 = 1e3); C_q in [0.5, 2] (RLS with
    /// `lambda = 0.9998` per 1 ms tick, i.e. alpha_4 = 0.2 1/s, `p0 = 1e5`,
    /// `p_max = 1e6 (kg/s)^-2`, `nu = 0`; 20 Hz regressor filter, excited
    /// above 0.2 g/s); a 80 Hz acceleration filter; counter pressure
    /// `Desired` and friction at the desired velocity (see
    /// [`FrictionVelocity`]); safe command 5 V.
    pub fn sync_paper() -> Self {
        let valve = ProportionalValveConfig::mpye_5_1_8_hf();
        Self {
            cylinder: CylinderConfig::dgpil_25_500(),
            mass: T::of(2.0),
            external_force: T::zero(),
            p_atm: T::of(crate::consts::P_ATM),
            friction: StribeckConfig {
                f_d: T::of(30.0),
                f_s: T::of(45.0),
                v_s: T::of(0.015),
                eta: T::of(0.005),
                f_v: T::of(60.0),
            },
            gas: PolytropicConfig::richer_hurmuzlu(),
            valve,
            gains: ArcMotionGains {
                k1: T::of(20.0),
                k2: T::of(30.0),
                k3: T::of(60.0),
                h2: T::of(4.0),
                eps2: T::of(0.1),
                h3: T::of(2.0e5),
                eps3: T::of(2.0e8),
            },
            d_f0: ScalarAdaptationConfig::symmetric(T::of(2.0e4), T::of(60.0)),
            d_pa0: ScalarAdaptationConfig::symmetric(T::of(1.0e3), T::of(2.0e5)),
            c_q: FlowCoefficientConfig {
                enabled: true,
                rls: RlsConfig {
                    lambda: T::of(0.9998),
                    alpha: T::zero(),
                    nu: T::zero(),
                    p0: SVector::from([T::of(1.0e5)]),
                    p_max: T::of(1.0e6),
                    q: T::zero(),
                    theta_min: SVector::from([T::of(0.5)]),
                    theta_max: SVector::from([T::of(2.0)]),
                    theta0: SVector::from([T::one()]),
                },
                filter: RegressorFilterConfig {
                    cutoff_hz: T::of(20.0),
                },
                min_excitation: T::of(2.0e-4),
            },
            accel_filter: StateVariableFilterConfig {
                pole_hz: T::of(80.0),
            },
            counter_pressure: CounterPressure::Desired,
            friction_velocity: FrictionVelocity::Desired,
            freeze_adaptation_on_saturation: true,
            limits: MeasurementLimits::sync_paper(),
            safe_command: valve.u_neutral,
            fault: FaultConfig::default(),
        }
    }

    /// Checks every field; the error names it (dotted for nested configs).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut c = Checks::new();
        check_clauses!(c, self;
            sections: cylinder;
            positive: mass;
            finite: external_force;
            positive: p_atm;
            sections: friction, gas, valve, gains, d_f0, d_pa0, c_q, accel_filter, limits;
            in_closed: safe_command in [valve.u_min, valve.u_max];
        );
        c.record(self.fault.validate());
        c.done()
    }
}
