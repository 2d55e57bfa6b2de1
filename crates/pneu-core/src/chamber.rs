//! Cylinder chamber geometry and chamber pressure dynamics.
//!
//! Two parts:
//! - [`Cylinder`]: the chamber volumes of a double-acting (rodless) cylinder,
//!   `V_a = A (x + dead)` and `V_b = A (L - x + dead)` (seed 002 eq. 16-17),
//!   and their rates.
//! - The pressure rate of one chamber of volume `V` changing at `V'`:
//!   [`Polytropic`] (seed 000 eq. 3-4, Richer and Hurmuzlu's form with
//!   separate in/out coefficients) and [`Adiabatic`] (seed 001 eq. 3, seed 002
//!   eq. 12-13). Both take the volume and its rate explicitly, so the same
//!   code serves a cylinder chamber (`V`, `V'` from [`Cylinder`]) and the soft
//!   actuator of seed 001 (`V`, `V'` from the volume estimator).
//!
//! Units: Pa absolute, m, m^2, m^3, m/s, m^3/s, kg/s, K, Pa/s.
//!
//! Disturbance terms (`d_pa(t)` of seed 000 eq. 3) are not arguments: they
//! are additive, and the caller adds them to the returned rate.
//!
//! Volume guard: every pressure rate divides by `max(V, min_volume)` where
//! `min_volume > 0` is a config field. A zero, negative or denormal volume
//! (for example a cylinder with zero dead length at the end of its stroke)
//! therefore gives a large but finite rate instead of an infinity or a sign
//! flip; a NaN volume propagates NaN (a NaN state is an upstream fault that
//! must stay visible).

use crate::consts::{GAMMA_AIR, R_AIR, T_REF};
use crate::error::{non_negative, positive, ConfigError};
use crate::num::Real;

/// Default volume guard [m^3]: 1 mm^3, far below any real chamber (the dead
/// volume of a 25 mm bore with 5 mm dead length is 2.5e-6 m^3).
pub const DEFAULT_MIN_VOLUME: f64 = 1.0e-9;

/// Geometry of a double-acting cylinder with equal piston areas on both
/// sides (rodless cylinder), seed 002 eq. 16-17.
///
/// The dead length `dead_length` is seed 002's equivalent extra length
/// `Delta`; it lumps end-cap volume and tubing. The dead volume is
/// `area * dead_length`; [`CylinderConfig::from_dead_volume`] builds the config
/// from a dead volume instead.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylinderConfig<T> {
    /// Piston area A [m^2], > 0 (same on both sides).
    pub area: T,
    /// Stroke L \[m\], > 0. The piston position x runs over [0, L].
    pub stroke: T,
    /// Dead length Delta \[m\], >= 0: volume at the end of stroke divided by A.
    pub dead_length: T,
}

impl<T: Real> CylinderConfig<T> {
    /// A DGPIL-25-500 / DGC-25-500 class rodless cylinder (DESIGN.md):
    /// 25 mm bore (A = 4.909e-4 m^2), 0.5 m stroke, 10 mm dead length (the
    /// middle of the 5-20 mm catalogue range; add tubing as needed).
    pub fn dgpil_25_500() -> Self {
        Self {
            area: T::of(4.909e-4),
            stroke: T::of(0.5),
            dead_length: T::of(0.010),
        }
    }

    /// Builds the config from a dead volume V0 [m^3] per side instead of a
    /// dead length (`dead_length = dead_volume / area`). Fails with the field
    /// `"area"`, `"stroke"` or `"dead_volume"` (NaN/inf, `area <= 0`,
    /// `stroke <= 0`, `dead_volume < 0`).
    pub fn from_dead_volume(area: T, stroke: T, dead_volume: T) -> Result<Self, ConfigError> {
        positive("area", area)?;
        positive("stroke", stroke)?;
        non_negative("dead_volume", dead_volume)?;
        let config = Self {
            area,
            stroke,
            dead_length: dead_volume / area,
        };
        config.validate()?;
        Ok(config)
    }

    /// Checks every field: `area > 0`, `stroke > 0`, `dead_length >= 0`, all
    /// finite.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("area", self.area)?;
        positive("stroke", self.stroke)?;
        non_negative("dead_length", self.dead_length)?;
        Ok(())
    }
}

/// Volumes of both chambers and their rates at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChamberVolumes<T> {
    /// V_a [m^3].
    pub volume_a: T,
    /// V_b [m^3].
    pub volume_b: T,
    /// dV_a/dt [m^3/s].
    pub volume_rate_a: T,
    /// dV_b/dt [m^3/s].
    pub volume_rate_b: T,
}

/// Chamber volumes of a validated [`CylinderConfig`] (seed 002 eq. 16-17).
///
/// Position clamp: the volumes use the position clamped to `[0, L]`, so
/// `V_a, V_b >= A * dead_length` (the dead volume) for every non-NaN
/// position, including positions beyond the stroke that a plant with
/// spring end stops visits. The volume rates are the matching directional
/// derivatives of the clamped volumes (zero while the piston is outside the
/// stroke or pushes into an end), so `p V^alpha` stays consistent there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cylinder<T> {
    config: CylinderConfig<T>,
    dead_volume: T,
}

impl<T: Real> Cylinder<T> {
    /// Validates `config` (see [`CylinderConfig::validate`]).
    pub fn new(config: CylinderConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            dead_volume: config.area * config.dead_length,
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &CylinderConfig<T> {
        &self.config
    }

    /// Dead volume `A * dead_length` [m^3], the smallest chamber volume.
    pub fn dead_volume(&self) -> T {
        self.dead_volume
    }

    /// Position clamped to `[0, L]` \[m\]. NaN gives NaN; +-inf give L / 0.
    pub fn clamp_position(&self, x: T) -> T {
        if x.is_nan() {
            x
        } else {
            crate::num::clamp_or(x, T::zero(), self.config.stroke, T::zero())
        }
    }

    /// V_a = A (clamp(x, 0, L) + dead_length) [m^3], seed 002 eq. 16.
    /// NaN x gives NaN; any other x gives a value in `[V0, A (L + dead)]`.
    pub fn volume_a(&self, x: T) -> T {
        let c = &self.config;
        c.area * (self.clamp_position(x) + c.dead_length)
    }

    /// V_b = A (L - clamp(x, 0, L) + dead_length) [m^3], seed 002 eq. 17.
    /// NaN x gives NaN; any other x gives a value in `[V0, A (L + dead)]`.
    pub fn volume_b(&self, x: T) -> T {
        let c = &self.config;
        // L - xc >= 0 exactly in floating point because xc <= L, so the
        // result never drops below A * dead_length (= dead_volume).
        c.area * ((c.stroke - self.clamp_position(x)) + c.dead_length)
    }

    /// True when a piston at `x` moving at `v` changes the clamped volumes:
    /// strictly inside the stroke, or on an end and moving inwards.
    fn moving_inside(&self, x: T, v: T) -> bool {
        let l = self.config.stroke;
        let above_start = x > T::zero() || (x == T::zero() && v > T::zero());
        let below_end = x < l || (x == l && v < T::zero());
        above_start && below_end
    }

    /// dV_a/dt = A x' inside the stroke, 0 outside it or when pushing into an
    /// end [m^3/s]. NaN x or v gives NaN; infinite v gives +-inf inside.
    pub fn volume_rate_a(&self, x: T, v: T) -> T {
        if x.is_nan() || v.is_nan() {
            return x + v;
        }
        if self.moving_inside(x, v) {
            self.config.area * v
        } else {
            T::zero()
        }
    }

    /// dV_b/dt = -A x' inside the stroke, 0 outside it or when pushing into
    /// an end [m^3/s] (always `-volume_rate_a`). NaN x or v gives NaN.
    pub fn volume_rate_b(&self, x: T, v: T) -> T {
        -self.volume_rate_a(x, v)
    }

    /// All four at once (same rules as the single functions).
    pub fn volumes(&self, x: T, v: T) -> ChamberVolumes<T> {
        let rate_a = self.volume_rate_a(x, v);
        ChamberVolumes {
            volume_a: self.volume_a(x),
            volume_b: self.volume_b(x),
            volume_rate_a: rate_a,
            volume_rate_b: -rate_a,
        }
    }
}

/// `max(volume, min_volume)`, NaN stays NaN (see the module docs).
#[inline]
fn guard_volume<T: Real>(volume: T, min_volume: T) -> T {
    if volume.is_nan() || volume >= min_volume {
        volume
    } else {
        min_volume
    }
}

/// Coefficients of the polytropic chamber model of seed 000 eq. 3-4
/// (Richer and Hurmuzlu).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolytropicConfig<T> {
    /// Polytropic coefficient of charging alpha_in [-], > 0 (seed 000: 1.4).
    pub alpha_in: T,
    /// Polytropic coefficient of discharging alpha_out [-], > 0 (seed 000: 1.0).
    pub alpha_out: T,
    /// Polytropic coefficient of the volume work alpha [-], > 0 (seed 000: 1.2).
    pub alpha: T,
    /// Specific gas constant R [J/(kg K)], > 0.
    pub gas_constant: T,
    /// Supply (upstream) temperature T_s \[K\], > 0.
    pub temperature: T,
    /// Volume guard [m^3], > 0 (module docs).
    pub min_volume: T,
}

impl<T: Real> PolytropicConfig<T> {
    /// Seed 000's values: alpha_in = 1.4, alpha_out = 1.0, alpha = 1.2,
    /// R = 287 J/(kg K), T_s = 293.15 K, min_volume = [`DEFAULT_MIN_VOLUME`].
    pub fn richer_hurmuzlu() -> Self {
        Self {
            alpha_in: T::of(1.4),
            alpha_out: T::of(1.0),
            alpha: T::of(1.2),
            gas_constant: T::of(R_AIR),
            temperature: T::of(T_REF),
            min_volume: T::of(DEFAULT_MIN_VOLUME),
        }
    }

    /// Checks that every field is finite and > 0. The coefficients are not
    /// restricted to `[1, k]` so that other gases and fitted values can be
    /// used.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("alpha_in", self.alpha_in)?;
        positive("alpha_out", self.alpha_out)?;
        positive("alpha", self.alpha)?;
        positive("gas_constant", self.gas_constant)?;
        positive("temperature", self.temperature)?;
        positive("min_volume", self.min_volume)?;
        Ok(())
    }
}

/// Chamber pressure rate with polytropic in/out coefficients, seed 000
/// eq. 3-4:
///
/// `dp/dt = (R T_s / V) (alpha_in q_in - alpha_out q_out) - alpha p V' / V`
///
/// With `V' = A x'` (chamber a) this is eq. 3; with `V' = -A x'` (chamber b)
/// it is eq. 4. `V` is guarded by `min_volume` (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Polytropic<T> {
    config: PolytropicConfig<T>,
    rt: T,
    rt_in: T,
    rt_out: T,
}

impl<T: Real> Polytropic<T> {
    /// Validates `config` (see [`PolytropicConfig::validate`]).
    pub fn new(config: PolytropicConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        let rt = config.gas_constant * config.temperature;
        Ok(Self {
            config,
            rt,
            rt_in: rt * config.alpha_in,
            rt_out: rt * config.alpha_out,
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &PolytropicConfig<T> {
        &self.config
    }

    /// dp/dt [Pa/s] for pressure `p` [Pa abs], mass flows in `q_in` and out
    /// `q_out` [kg/s] (magnitudes, normally >= 0; used as given, so a
    /// negative value acts linearly with the coefficient of its own port),
    /// chamber volume `volume` [m^3] and its rate `volume_rate` [m^3/s].
    ///
    /// NaN in any argument gives NaN. A volume below `min_volume` (zero,
    /// negative) is replaced by `min_volume`. Finite for finite arguments as
    /// long as the products do not overflow (|q| < 1e6 kg/s, |p| < 1e12 Pa,
    /// |V'| < 1e3 m^3/s are safe in `f64`; in `f32` divide those by 1e3).
    pub fn pressure_rate(&self, p: T, q_in: T, q_out: T, volume: T, volume_rate: T) -> T {
        let v = guard_volume(volume, self.config.min_volume);
        (self.rt_in * q_in - self.rt_out * q_out - self.config.alpha * p * volume_rate) / v
    }

    /// Same as [`pressure_rate`](Self::pressure_rate) with one signed net
    /// mass flow `q` [kg/s] (positive into the chamber): `q > 0` is charged
    /// with alpha_in, `q < 0` discharged with alpha_out. NaN `q` gives NaN.
    pub fn pressure_rate_net(&self, p: T, q: T, volume: T, volume_rate: T) -> T {
        let (q_in, q_out) = split_flow(q);
        self.pressure_rate(p, q_in, q_out, volume, volume_rate)
    }

    /// The inverse of [`pressure_rate_net`](Self::pressure_rate_net): the
    /// signed net mass flow `q` [kg/s] that gives the pressure rate `p_rate`
    /// [Pa/s] at `p`, `volume`, `volume_rate`. From seed 000 eq. 22-24 (the
    /// model part of `q_md`): the virtual flow
    /// `q_m = alpha_in q_in - alpha_out q_out = (V p_rate + alpha p V') / (R T_s)`
    /// is divided by alpha_in when positive, by alpha_out when negative.
    /// NaN in any argument gives NaN; the volume is guarded as above.
    pub fn net_flow_for_rate(&self, p: T, p_rate: T, volume: T, volume_rate: T) -> T {
        let v = guard_volume(volume, self.config.min_volume);
        let q_m = (v * p_rate + self.config.alpha * p * volume_rate) / self.rt;
        if q_m > T::zero() {
            q_m / self.config.alpha_in
        } else {
            // q_m <= 0 or NaN (NaN / alpha_out stays NaN).
            q_m / self.config.alpha_out
        }
    }
}

/// Splits a signed net flow into (in, out) magnitudes; NaN gives (NaN, NaN).
#[inline]
fn split_flow<T: Real>(q: T) -> (T, T) {
    if q.is_nan() {
        (q, q)
    } else if q > T::zero() {
        (q, T::zero())
    } else {
        (T::zero(), -q)
    }
}

/// Coefficients of the adiabatic chamber model, seed 001 eq. 3 and seed 002
/// eq. 12-13.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdiabaticConfig<T> {
    /// Ratio of specific heats k [-], > 0 (air: 1.4).
    pub heat_ratio: T,
    /// Specific gas constant R [J/(kg K)], > 0.
    pub gas_constant: T,
    /// Volume guard [m^3], > 0 (module docs).
    pub min_volume: T,
}

impl<T: Real> AdiabaticConfig<T> {
    /// Air: k = 1.4, R = 287 J/(kg K), min_volume = [`DEFAULT_MIN_VOLUME`].
    pub fn air() -> Self {
        Self {
            heat_ratio: T::of(GAMMA_AIR),
            gas_constant: T::of(R_AIR),
            min_volume: T::of(DEFAULT_MIN_VOLUME),
        }
    }

    /// Checks that every field is finite and > 0.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("heat_ratio", self.heat_ratio)?;
        positive("gas_constant", self.gas_constant)?;
        positive("min_volume", self.min_volume)?;
        Ok(())
    }
}

/// A mass flow through a port and the stagnation temperature it carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GasStream<T> {
    /// Mass flow magnitude [kg/s], normally >= 0.
    pub mass_flow: T,
    /// Temperature of the gas crossing the port \[K\] (supply temperature for
    /// inflow, chamber temperature for outflow).
    pub temperature: T,
}

/// Adiabatic chamber with a time-varying volume, seed 001 eq. 3:
///
/// `dP/dt = k R / V (Q_1 T_in - Q_2 T_out) - k P V' / V`
///
/// and, with one temperature T_s for both directions and a signed net flow,
/// seed 002 eq. 12-13 `dP/dt = (k R T_s m' - k P V') / V`.
/// `V` is guarded by `min_volume` (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adiabatic<T> {
    config: AdiabaticConfig<T>,
    kr: T,
}

impl<T: Real> Adiabatic<T> {
    /// Validates `config` (see [`AdiabaticConfig::validate`]).
    pub fn new(config: AdiabaticConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            kr: config.heat_ratio * config.gas_constant,
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &AdiabaticConfig<T> {
        &self.config
    }

    /// dP/dt [Pa/s], seed 001 eq. 3, for pressure `p` [Pa abs], the inflow
    /// and outflow streams, the volume [m^3] and its rate [m^3/s].
    ///
    /// NaN in any argument gives NaN; a volume below `min_volume` is replaced
    /// by `min_volume`; flows are used as given (no clamping). Finite for
    /// finite arguments whose products do not overflow (ranges as in
    /// [`Polytropic::pressure_rate`]).
    pub fn pressure_rate(
        &self,
        p: T,
        inflow: GasStream<T>,
        outflow: GasStream<T>,
        volume: T,
        volume_rate: T,
    ) -> T {
        let v = guard_volume(volume, self.config.min_volume);
        let heat = inflow.mass_flow * inflow.temperature - outflow.mass_flow * outflow.temperature;
        (self.kr * heat - self.config.heat_ratio * p * volume_rate) / v
    }

    /// dP/dt [Pa/s], seed 002 eq. 12-13, for a signed net mass flow `q`
    /// [kg/s] (positive into the chamber) at one temperature `temperature`
    /// \[K\] in both directions. Same NaN / guard rules as
    /// [`pressure_rate`](Self::pressure_rate).
    pub fn pressure_rate_net(&self, p: T, q: T, temperature: T, volume: T, volume_rate: T) -> T {
        let v = guard_volume(volume, self.config.min_volume);
        (self.kr * temperature * q - self.config.heat_ratio * p * volume_rate) / v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::ErrorKind;
    use proptest::prelude::*;

    fn cyl() -> Cylinder<f64> {
        Cylinder::new(CylinderConfig::dgpil_25_500()).unwrap()
    }

    fn poly() -> Polytropic<f64> {
        Polytropic::new(PolytropicConfig::richer_hurmuzlu()).unwrap()
    }

    fn adia() -> Adiabatic<f64> {
        Adiabatic::new(AdiabaticConfig::air()).unwrap()
    }

    fn err(field: &'static str, kind: ErrorKind) -> ConfigError {
        ConfigError::new(field, kind)
    }

    #[test]
    fn cylinder_config_names_the_field() {
        let ok = CylinderConfig::<f64>::dgpil_25_500();
        assert!(ok.validate().is_ok());
        let c = CylinderConfig { area: 0.0, ..ok };
        assert_eq!(Cylinder::new(c), Err(err("area", ErrorKind::NotPositive)));
        let c = CylinderConfig { area: -1e-4, ..ok };
        assert_eq!(Cylinder::new(c), Err(err("area", ErrorKind::NotPositive)));
        let c = CylinderConfig {
            stroke: f64::NAN,
            ..ok
        };
        assert_eq!(Cylinder::new(c), Err(err("stroke", ErrorKind::NotFinite)));
        let c = CylinderConfig { stroke: 0.0, ..ok };
        assert_eq!(Cylinder::new(c), Err(err("stroke", ErrorKind::NotPositive)));
        let c = CylinderConfig {
            dead_length: -1e-3,
            ..ok
        };
        assert_eq!(
            Cylinder::new(c),
            Err(err("dead_length", ErrorKind::Negative))
        );
        let c = CylinderConfig {
            dead_length: f64::INFINITY,
            ..ok
        };
        assert_eq!(
            Cylinder::new(c),
            Err(err("dead_length", ErrorKind::NotFinite))
        );
        // Zero dead length is allowed.
        assert!(Cylinder::new(CylinderConfig {
            dead_length: 0.0,
            ..ok
        })
        .is_ok());
    }

    #[test]
    fn from_dead_volume_matches_dead_length() {
        // The reference-cylinder benchmark of DESIGN.md: V0 = 1e-5 m^3.
        let c = CylinderConfig::<f64>::from_dead_volume(4.91e-4, 0.2, 1e-5).unwrap();
        assert_eq!(c.dead_length, 1e-5 / 4.91e-4);
        let cy = Cylinder::new(c).unwrap();
        assert!((cy.dead_volume() - 1e-5).abs() < 1e-20);
        for x in [0.0, 0.05, 0.1, 0.2] {
            let va = 1e-5 + 4.91e-4 * x;
            let vb = 1e-5 + 4.91e-4 * (0.2 - x);
            assert!((cy.volume_a(x) - va).abs() <= 1e-15 * va);
            assert!((cy.volume_b(x) - vb).abs() <= 1e-15 * vb);
        }
        assert_eq!(
            CylinderConfig::from_dead_volume(4.91e-4, 0.2, -1e-6),
            Err(err("dead_volume", ErrorKind::Negative))
        );
        assert_eq!(
            CylinderConfig::from_dead_volume(4.91e-4, 0.2, f64::NAN),
            Err(err("dead_volume", ErrorKind::NotFinite))
        );
        assert_eq!(
            CylinderConfig::from_dead_volume(0.0, 0.2, 1e-6),
            Err(err("area", ErrorKind::NotPositive))
        );
        assert_eq!(
            CylinderConfig::from_dead_volume(1e-4, -0.2, 1e-6),
            Err(err("stroke", ErrorKind::NotPositive))
        );
    }

    #[test]
    fn volumes_follow_seed_002_eq_16_17() {
        let cy = cyl();
        let (a, l, d) = (4.909e-4, 0.5, 0.010);
        for x in [0.0, 0.01, 0.125, 0.25, 0.3333, 0.49, 0.5] {
            let va = a * (x + d);
            let vb = a * (l - x + d);
            assert!((cy.volume_a(x) - va).abs() <= 1e-15 * va, "x = {x}");
            assert!((cy.volume_b(x) - vb).abs() <= 1e-15 * vb, "x = {x}");
            // Total volume is constant.
            let tot = a * (l + 2.0 * d);
            assert!((cy.volume_a(x) + cy.volume_b(x) - tot).abs() <= 1e-15 * tot);
        }
        // Outside the stroke the volumes are held at the ends.
        assert_eq!(cy.volume_a(-0.1), cy.volume_a(0.0));
        assert_eq!(cy.volume_b(-0.1), cy.volume_b(0.0));
        assert_eq!(cy.volume_a(0.7), cy.volume_a(0.5));
        assert_eq!(cy.volume_b(0.7), cy.volume_b(0.5));
        assert_eq!(cy.volume_a(f64::NEG_INFINITY), cy.dead_volume());
        assert_eq!(cy.volume_b(f64::INFINITY), cy.dead_volume());
        assert!(cy.volume_a(f64::NAN).is_nan());
        assert!(cy.volume_b(f64::NAN).is_nan());
        assert!(cy.clamp_position(f64::NAN).is_nan());
        // Exactly the dead volume at the ends.
        assert_eq!(cy.volume_a(0.0), cy.dead_volume());
        assert_eq!(cy.volume_b(0.5), cy.dead_volume());
    }

    #[test]
    fn volume_rates_are_the_derivatives_of_the_clamped_volumes() {
        let cy = cyl();
        let a = 4.909e-4;
        for (x, v) in [(0.1, 0.3), (0.25, -0.2), (0.49, 1.0), (0.01, -0.05)] {
            assert_eq!(cy.volume_rate_a(x, v), a * v);
            assert_eq!(cy.volume_rate_b(x, v), -a * v);
            // Central finite difference of the volume along the motion.
            let h = 1e-7;
            let fd_a = (cy.volume_a(x + v * h) - cy.volume_a(x - v * h)) / (2.0 * h);
            let fd_b = (cy.volume_b(x + v * h) - cy.volume_b(x - v * h)) / (2.0 * h);
            assert!((fd_a - a * v).abs() <= 1e-6 * (a * v).abs());
            assert!((fd_b + a * v).abs() <= 1e-6 * (a * v).abs());
        }
        // At the ends: only motion into the stroke changes the volumes.
        assert_eq!(cy.volume_rate_a(0.0, 0.2), a * 0.2);
        assert_eq!(cy.volume_rate_a(0.0, -0.2), 0.0);
        assert_eq!(cy.volume_rate_a(0.5, -0.2), -a * 0.2);
        assert_eq!(cy.volume_rate_a(0.5, 0.2), 0.0);
        // Outside: held.
        assert_eq!(cy.volume_rate_a(-0.01, 0.2), 0.0);
        assert_eq!(cy.volume_rate_b(0.51, -0.2), 0.0);
        // NaN propagates, infinity inside gives infinity.
        assert!(cy.volume_rate_a(f64::NAN, 0.1).is_nan());
        assert!(cy.volume_rate_a(0.1, f64::NAN).is_nan());
        assert!(cy.volume_rate_b(0.1, f64::NAN).is_nan());
        assert_eq!(cy.volume_rate_a(0.1, f64::INFINITY), f64::INFINITY);
        let all = cy.volumes(0.2, 0.1);
        assert_eq!(all.volume_a, cy.volume_a(0.2));
        assert_eq!(all.volume_b, cy.volume_b(0.2));
        assert_eq!(all.volume_rate_a, cy.volume_rate_a(0.2, 0.1));
        assert_eq!(all.volume_rate_b, cy.volume_rate_b(0.2, 0.1));
    }

    proptest! {
        #[test]
        fn volumes_never_below_the_dead_volume(
            x in proptest::num::f64::ANY,
            area in 1e-6f64..1e-2,
            stroke in 1e-3f64..2.0,
            dead in 0.0f64..0.05,
        ) {
            let cy = Cylinder::new(CylinderConfig { area, stroke, dead_length: dead }).unwrap();
            let v0 = cy.dead_volume();
            let vmax = area * (stroke + dead);
            if x.is_nan() {
                prop_assert!(cy.volume_a(x).is_nan() && cy.volume_b(x).is_nan());
            } else {
                let (va, vb) = (cy.volume_a(x), cy.volume_b(x));
                prop_assert!(va >= v0 && vb >= v0, "va {va} vb {vb} v0 {v0}");
                prop_assert!(va <= vmax * (1.0 + 1e-15) && vb <= vmax * (1.0 + 1e-15));
            }
        }

        #[test]
        fn volumes_never_below_the_dead_volume_f32(x in proptest::num::f32::ANY) {
            let cy = Cylinder::new(CylinderConfig::<f32>::dgpil_25_500()).unwrap();
            if !x.is_nan() {
                prop_assert!(cy.volume_a(x) >= cy.dead_volume());
                prop_assert!(cy.volume_b(x) >= cy.dead_volume());
            }
        }
    }

    #[test]
    fn polytropic_config_names_the_field() {
        let ok = PolytropicConfig::<f64>::richer_hurmuzlu();
        let cases: [(PolytropicConfig<f64>, &str, ErrorKind); 7] = [
            (
                PolytropicConfig {
                    alpha_in: 0.0,
                    ..ok
                },
                "alpha_in",
                ErrorKind::NotPositive,
            ),
            (
                PolytropicConfig {
                    alpha_out: -1.0,
                    ..ok
                },
                "alpha_out",
                ErrorKind::NotPositive,
            ),
            (
                PolytropicConfig {
                    alpha: f64::NAN,
                    ..ok
                },
                "alpha",
                ErrorKind::NotFinite,
            ),
            (
                PolytropicConfig {
                    gas_constant: 0.0,
                    ..ok
                },
                "gas_constant",
                ErrorKind::NotPositive,
            ),
            (
                PolytropicConfig {
                    temperature: -293.0,
                    ..ok
                },
                "temperature",
                ErrorKind::NotPositive,
            ),
            (
                PolytropicConfig {
                    min_volume: 0.0,
                    ..ok
                },
                "min_volume",
                ErrorKind::NotPositive,
            ),
            (
                PolytropicConfig {
                    min_volume: f64::INFINITY,
                    ..ok
                },
                "min_volume",
                ErrorKind::NotFinite,
            ),
        ];
        for (c, field, kind) in cases {
            assert_eq!(Polytropic::new(c), Err(err(field, kind)));
        }
        let ok = AdiabaticConfig::<f64>::air();
        assert_eq!(
            Adiabatic::new(AdiabaticConfig {
                heat_ratio: 0.0,
                ..ok
            }),
            Err(err("heat_ratio", ErrorKind::NotPositive))
        );
        assert_eq!(
            Adiabatic::new(AdiabaticConfig {
                gas_constant: f64::NAN,
                ..ok
            }),
            Err(err("gas_constant", ErrorKind::NotFinite))
        );
        assert_eq!(
            Adiabatic::new(AdiabaticConfig {
                min_volume: -1.0,
                ..ok
            }),
            Err(err("min_volume", ErrorKind::NotPositive))
        );
    }

    /// Seed 000 eq. 3 written out in the test.
    fn eq3(p: f64, q_in: f64, q_out: f64, v: f64, dv: f64) -> f64 {
        let (r, ts) = (287.0, 293.15);
        r * ts / v * (1.4 * q_in - 1.0 * q_out) - 1.2 * p * dv / v
    }

    #[test]
    fn polytropic_reference_values() {
        let m = poly();
        let cy = cyl();
        let a = 4.909e-4;
        // (p, q_in, q_out, x, xdot)
        let points = [
            (3.0e5, 1.0e-3, 0.0, 0.1, 0.0),
            (5.0e5, 0.0, 2.0e-3, 0.25, 0.3),
            (2.0e5, 5.0e-4, 1.0e-4, 0.4, -0.5),
            (1.2e5, 0.0, 0.0, 0.05, 0.2),
            (6.0e5, 3.0e-3, 0.0, 0.45, -1.0),
        ];
        for (p, qi, qo, x, xd) in points {
            // Chamber a: eq. 3 with A_a x'.
            let va = a * (x + 0.010);
            let want = eq3(p, qi, qo, va, a * xd);
            let got = m.pressure_rate(p, qi, qo, cy.volume_a(x), cy.volume_rate_a(x, xd));
            assert!(
                (got - want).abs() <= 1e-12 * want.abs().max(1.0),
                "{got} vs {want}"
            );
            // Chamber b: eq. 4, + alpha p_b A_b x' / V_b.
            let vb = a * (0.5 - x + 0.010);
            let want_b = 287.0 * 293.15 / vb * (1.4 * qi - qo) + 1.2 * p * a * xd / vb;
            let got_b = m.pressure_rate(p, qi, qo, cy.volume_b(x), cy.volume_rate_b(x, xd));
            assert!((got_b - want_b).abs() <= 1e-12 * want_b.abs().max(1.0));
        }
    }

    #[test]
    fn pressure_rate_is_zero_without_flow_and_motion_and_has_the_sign_of_the_flow() {
        let m = poly();
        let ad = adia();
        for p in [1.0e5, 3.0e5, 7.0e5] {
            for v in [1e-6, 1e-5, 2.5e-4] {
                assert_eq!(m.pressure_rate(p, 0.0, 0.0, v, 0.0), 0.0);
                assert_eq!(m.pressure_rate_net(p, 0.0, v, 0.0), 0.0);
                let none = GasStream {
                    mass_flow: 0.0,
                    temperature: 293.15,
                };
                assert_eq!(ad.pressure_rate(p, none, none, v, 0.0), 0.0);
                assert_eq!(ad.pressure_rate_net(p, 0.0, 293.15, v, 0.0), 0.0);
                for q in [1e-6, 1e-4, 1e-2] {
                    assert!(m.pressure_rate(p, q, 0.0, v, 0.0) > 0.0);
                    assert!(m.pressure_rate(p, 0.0, q, v, 0.0) < 0.0);
                    assert!(m.pressure_rate_net(p, q, v, 0.0) > 0.0);
                    assert!(m.pressure_rate_net(p, -q, v, 0.0) < 0.0);
                    assert!(ad.pressure_rate_net(p, q, 293.15, v, 0.0) > 0.0);
                    assert!(ad.pressure_rate_net(p, -q, 293.15, v, 0.0) < 0.0);
                }
            }
        }
        // Compression raises, expansion lowers the pressure.
        assert!(m.pressure_rate(3e5, 0.0, 0.0, 1e-4, -1e-5) > 0.0);
        assert!(m.pressure_rate(3e5, 0.0, 0.0, 1e-4, 1e-5) < 0.0);
    }

    #[test]
    fn net_flow_uses_alpha_in_for_charging_and_alpha_out_for_discharging() {
        let m = poly();
        let (p, v, dv) = (4e5, 1e-4, 2e-5);
        assert_eq!(
            m.pressure_rate_net(p, 2e-3, v, dv),
            m.pressure_rate(p, 2e-3, 0.0, v, dv)
        );
        assert_eq!(
            m.pressure_rate_net(p, -2e-3, v, dv),
            m.pressure_rate(p, 0.0, 2e-3, v, dv)
        );
        // Inverse round trip, both flow directions and with motion.
        for (p_rate, dv) in [
            (1e6, 0.0),
            (-1e6, 0.0),
            (2e5, 3e-5),
            (-3e5, -2e-5),
            (0.0, 1e-5),
        ] {
            let q = m.net_flow_for_rate(p, p_rate, v, dv);
            let back = m.pressure_rate_net(p, q, v, dv);
            assert!(
                (back - p_rate).abs() <= 1e-9 * p_rate.abs().max(1.0),
                "{back} vs {p_rate}"
            );
        }
        assert!(m.net_flow_for_rate(f64::NAN, 0.0, v, 0.0).is_nan());
        assert!(m.net_flow_for_rate(p, f64::NAN, v, 0.0).is_nan());
        assert!(m.net_flow_for_rate(p, 0.0, f64::NAN, 0.0).is_nan());
        assert!(m.net_flow_for_rate(p, 0.0, v, f64::NAN).is_nan());
        // Volume guard in the inverse too.
        assert_eq!(
            m.net_flow_for_rate(p, 1e5, -1.0, 0.0),
            m.net_flow_for_rate(p, 1e5, DEFAULT_MIN_VOLUME, 0.0)
        );
    }

    #[test]
    fn nan_and_volume_guard() {
        let m = poly();
        let ad = adia();
        let s = GasStream {
            mass_flow: 1e-3,
            temperature: 293.15,
        };
        let nan = f64::NAN;
        assert!(m.pressure_rate(nan, 1e-3, 0.0, 1e-4, 0.0).is_nan());
        assert!(m.pressure_rate(3e5, nan, 0.0, 1e-4, 0.0).is_nan());
        assert!(m.pressure_rate(3e5, 0.0, nan, 1e-4, 0.0).is_nan());
        assert!(m.pressure_rate(3e5, 0.0, 0.0, nan, 0.0).is_nan());
        assert!(m.pressure_rate(3e5, 0.0, 0.0, 1e-4, nan).is_nan());
        assert!(m.pressure_rate_net(3e5, nan, 1e-4, 0.0).is_nan());
        assert!(ad.pressure_rate(nan, s, s, 1e-4, 0.0).is_nan());
        assert!(ad.pressure_rate(3e5, s, s, nan, 0.0).is_nan());
        let bad = GasStream {
            mass_flow: 1e-3,
            temperature: nan,
        };
        assert!(ad.pressure_rate(3e5, bad, s, 1e-4, 0.0).is_nan());
        assert!(ad.pressure_rate_net(3e5, nan, 293.0, 1e-4, 0.0).is_nan());
        assert!(ad.pressure_rate_net(3e5, 1e-3, 293.0, 1e-4, nan).is_nan());
        // V <= 0 and tiny V use the guard: finite, equal to the rate at min_volume.
        let at_min = m.pressure_rate(3e5, 1e-3, 0.0, DEFAULT_MIN_VOLUME, 0.0);
        assert!(at_min.is_finite() && at_min > 0.0);
        for v in [0.0, -0.0, -1.0, 1e-300, f64::NEG_INFINITY] {
            assert_eq!(m.pressure_rate(3e5, 1e-3, 0.0, v, 0.0), at_min);
            let ad_min = ad.pressure_rate_net(3e5, 1e-3, 293.15, DEFAULT_MIN_VOLUME, 0.0);
            assert_eq!(ad.pressure_rate_net(3e5, 1e-3, 293.15, v, 0.0), ad_min);
        }
        // Infinite volume: no rate.
        assert_eq!(m.pressure_rate(3e5, 1e-3, 0.0, f64::INFINITY, 1e-5), 0.0);
    }

    #[test]
    fn adiabatic_reference_values_and_consistency() {
        let ad = adia();
        let (k, r) = (1.4, 287.0);
        for (p, q1, t1, q2, t2, v, dv) in [
            (2e5, 1e-4, 293.15, 0.0, 300.0, 3e-5, 0.0),
            (3e5, 0.0, 293.15, 2e-4, 310.0, 5e-5, 1e-5),
            (1.5e5, 5e-5, 280.0, 1e-5, 290.0, 4e-5, -2e-5),
        ] {
            // Seed 001 eq. 3.
            let want = k * r / v * (q1 * t1 - q2 * t2) - k * p * dv / v;
            let got = ad.pressure_rate(
                p,
                GasStream {
                    mass_flow: q1,
                    temperature: t1,
                },
                GasStream {
                    mass_flow: q2,
                    temperature: t2,
                },
                v,
                dv,
            );
            assert!((got - want).abs() <= 1e-12 * want.abs().max(1.0));
            // Seed 002 eq. 12 with the net flow at T_s = 293.
            let q = q1 - q2;
            let want = (k * r * 293.0 * q - k * p * dv) / v;
            let got = ad.pressure_rate_net(p, q, 293.0, v, dv);
            assert!((got - want).abs() <= 1e-12 * want.abs().max(1.0));
        }
        // Polytropic with every coefficient equal to k is the adiabatic model.
        let pk = Polytropic::new(PolytropicConfig {
            alpha_in: 1.4,
            alpha_out: 1.4,
            alpha: 1.4,
            ..PolytropicConfig::richer_hurmuzlu()
        })
        .unwrap();
        for (p, q, v, dv) in [(3e5, 1e-3, 1e-4, 2e-5), (2e5, -4e-4, 6e-5, -1e-5)] {
            let a = ad.pressure_rate_net(p, q, 293.15, v, dv);
            let b = pk.pressure_rate_net(p, q, v, dv);
            assert!((a - b).abs() <= 1e-12 * a.abs());
        }
    }

    /// RK4 for a scalar ODE p' = f(t, p).
    fn rk4(p0: f64, t0: f64, t1: f64, n: usize, f: impl Fn(f64, f64) -> f64) -> f64 {
        let h = (t1 - t0) / n as f64;
        let mut p = p0;
        for i in 0..n {
            let t = t0 + h * i as f64;
            let k1 = f(t, p);
            let k2 = f(t + 0.5 * h, p + 0.5 * h * k1);
            let k3 = f(t + 0.5 * h, p + 0.5 * h * k2);
            let k4 = f(t + h, p + h * k3);
            p += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        p
    }

    #[test]
    fn closed_chamber_compression_follows_the_polytropic_law() {
        // Chamber a compressed: x from 0.4 to 0.02 m, x' = -0.38 m/s for 1 s
        // (V_a shrinks by a factor 13.7); chamber b expands at the same time.
        let m = poly();
        let cy = cyl();
        let (x0, xd) = (0.4, -0.38);
        let p0 = 3.0e5;
        let x_at = |t: f64| x0 + xd * t;
        let pa = rk4(p0, 0.0, 1.0, 20_000, |t, p| {
            let x = x_at(t);
            m.pressure_rate(p, 0.0, 0.0, cy.volume_a(x), cy.volume_rate_a(x, xd))
        });
        let pb = rk4(p0, 0.0, 1.0, 20_000, |t, p| {
            let x = x_at(t);
            m.pressure_rate(p, 0.0, 0.0, cy.volume_b(x), cy.volume_rate_b(x, xd))
        });
        let alpha = 1.2;
        let ca0 = p0 * cy.volume_a(x0).powf(alpha);
        let ca1 = pa * cy.volume_a(x_at(1.0)).powf(alpha);
        let cb0 = p0 * cy.volume_b(x0).powf(alpha);
        let cb1 = pb * cy.volume_b(x_at(1.0)).powf(alpha);
        assert!(pa > 10.0 * p0, "compressed: {pa}");
        assert!(pb < p0, "expanded: {pb}");
        assert!(
            ((ca1 - ca0) / ca0).abs() < 1e-10,
            "a: {}",
            (ca1 - ca0) / ca0
        );
        assert!(
            ((cb1 - cb0) / cb0).abs() < 1e-10,
            "b: {}",
            (cb1 - cb0) / cb0
        );

        // The adiabatic model with an isolated chamber follows p V^k, here
        // with a non-uniform V(t) as a soft actuator would have.
        let ad = adia();
        let vol = |t: f64| 4e-5 * (1.0 + 0.4 * (3.0 * t).sin());
        let dvol = |t: f64| 4e-5 * 1.2 * (3.0 * t).cos();
        let p1 = rk4(2e5, 0.0, 1.0, 20_000, |t, p| {
            ad.pressure_rate_net(p, 0.0, 293.15, vol(t), dvol(t))
        });
        let c0 = 2e5 * vol(0.0).powf(1.4);
        let c1 = p1 * vol(1.0).powf(1.4);
        assert!(
            ((c1 - c0) / c0).abs() < 1e-10,
            "adiabatic: {}",
            (c1 - c0) / c0
        );
    }

    #[test]
    fn f32_and_f64_agree_over_the_operating_range() {
        let c64 = cyl();
        let c32 = Cylinder::new(CylinderConfig::<f32>::dgpil_25_500()).unwrap();
        let m64 = poly();
        let m32 = Polytropic::new(PolytropicConfig::<f32>::richer_hurmuzlu()).unwrap();
        let a64 = adia();
        let a32 = Adiabatic::new(AdiabaticConfig::<f32>::air()).unwrap();
        let rel = |a: f32, b: f64, scale: f64| (a as f64 - b).abs() / scale.max(f64::MIN_POSITIVE);
        let mut worst = 0.0f64;
        for i in 0..=20 {
            let x = 0.5 * i as f64 / 20.0;
            for xd in [-1.0, -0.1, 0.0, 0.05, 0.8] {
                for p in [1.0e5, 2.5e5, 4.0e5, 7.0e5] {
                    for q in [-5e-3, -1e-4, 0.0, 2e-4, 4e-3] {
                        let va = c64.volume_a(x);
                        let dva = c64.volume_rate_a(x, xd);
                        let va32 = c32.volume_a(x as f32);
                        let dva32 = c32.volume_rate_a(x as f32, xd as f32);
                        worst = worst.max(rel(va32, va, va));
                        worst = worst.max(rel(
                            c32.volume_b(x as f32),
                            c64.volume_b(x),
                            c64.volume_b(x),
                        ));
                        let r64 = m64.pressure_rate_net(p, q, va, dva);
                        let r32 = m32.pressure_rate_net(p as f32, q as f32, va32, dva32);
                        // Scale: the larger of the two terms (their difference may cancel).
                        let scale = (287.0 * 293.15 * 1.4 * q.abs() + 1.2 * p * dva.abs()) / va;
                        worst = worst.max(rel(r32, r64, scale.max(r64.abs())));
                        let s64 = a64.pressure_rate_net(p, q, 293.15, va, dva);
                        let s32 = a32.pressure_rate_net(p as f32, q as f32, 293.15, va32, dva32);
                        let scale = 1.4 * (287.0 * 293.15 * q.abs() + p * dva.abs()) / va;
                        worst = worst.max(rel(s32, s64, scale.max(s64.abs())));
                    }
                }
            }
        }
        assert!(worst < 1e-5, "worst relative difference {worst}");
    }

    proptest! {
        #[test]
        fn pressure_rates_are_finite_in_the_documented_range(
            p in 0.0f64..1e12,
            q_in in 0.0f64..1e6,
            q_out in 0.0f64..1e6,
            volume in -1.0f64..10.0,
            volume_rate in -1e3f64..1e3,
            t in 1.0f64..2000.0,
        ) {
            let m = poly();
            let ad = adia();
            prop_assert!(m.pressure_rate(p, q_in, q_out, volume, volume_rate).is_finite());
            prop_assert!(m.pressure_rate_net(p, q_in - q_out, volume, volume_rate).is_finite());
            prop_assert!(m.net_flow_for_rate(p, q_in, volume, volume_rate).is_finite());
            let i = GasStream { mass_flow: q_in, temperature: t };
            let o = GasStream { mass_flow: q_out, temperature: t };
            prop_assert!(ad.pressure_rate(p, i, o, volume, volume_rate).is_finite());
            prop_assert!(ad.pressure_rate_net(p, q_in, t, volume, volume_rate).is_finite());
        }

        #[test]
        fn pressure_rates_are_finite_in_the_documented_range_f32(
            p in 0.0f32..1e9,
            q in -1e3f32..1e3,
            volume in -1.0f32..10.0,
            volume_rate in -1.0f32..1.0,
        ) {
            let m = Polytropic::new(PolytropicConfig::<f32>::richer_hurmuzlu()).unwrap();
            prop_assert!(m.pressure_rate_net(p, q, volume, volume_rate).is_finite());
            prop_assert!(m.net_flow_for_rate(p, q, volume, volume_rate).is_finite());
        }
    }
}
