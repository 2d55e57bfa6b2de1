//! Cylinder chamber geometry and chamber pressure dynamics.
//!
//! Two parts:
//! - [`Cylinder`]: the chamber volumes of a double-acting (rodless) cylinder,
//!   `V_a = A (x + dead)` and `V_b = A (L - x + dead)` (VERT eq. 16-17),
//!   and their rates.
//! - The pressure rate of one chamber of volume `V` changing at `V'`:
//!   [`Polytropic`] (SYNC eq. 3-4, Richer and Hurmuzlu's form with
//!   separate in/out coefficients) and [`Adiabatic`] (SOFT eq. 3, VERT
//!   eq. 12-13). Both take the volume and its rate explicitly, so the same
//!   code serves a cylinder chamber (`V`, `V'` from [`Cylinder`]) and the soft
//!   actuator of SOFT (`V`, `V'` from the volume estimator).
//!
//! Units: Pa absolute, m, m^2, m^3, m/s, m^3/s, kg/s, K, Pa/s.
//!
//! Disturbance terms (`d_pa(t)` of SYNC eq. 3) are not arguments: they
//! are additive, and the caller adds them to the returned rate.
//!
//! Volume guard: every pressure rate divides by `max(V, min_volume)` (as a
//! product with its reciprocal, [`over_volume`]) where
//! `min_volume > 0` is a config field. A zero, negative or denormal volume
//! (for example a cylinder with zero dead length at the end of its stroke)
//! therefore gives a large but finite rate instead of an infinity or a sign
//! flip; a NaN volume propagates NaN (a NaN state is an upstream fault that
//! must stay visible).

use crate::consts::{GAMMA_AIR, R_AIR, T_REF};
use crate::error::{check_fields, non_negative, positive, ConfigError};
use crate::num::Real;

/// Default volume guard [m^3]: 1 mm^3, far below any real chamber (the dead
/// volume of a 25 mm bore with 5 mm dead length is 2.5e-6 m^3).
pub const DEFAULT_MIN_VOLUME: f64 = 1.0e-9;

/// Geometry of a double-acting cylinder with equal piston areas on both
/// sides (rodless cylinder), VERT eq. 16-17.
///
/// The dead length `dead_length` is VERT's equivalent extra length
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
    /// A DGPIL-25-500 / DGC-25-500 class rodless cylinder (docs/parameters.md):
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
        check_fields!(self; positive: area, stroke; non_negative: dead_length);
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

/// Chamber volumes of a validated [`CylinderConfig`] (VERT eq. 16-17).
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
        Ok(Self::from_validated(config))
    }

    /// Builds from a config that has passed `validate` (its owner's
    /// `validate` checked it as one of its sections), without checking it
    /// again.
    pub(crate) fn from_validated(config: CylinderConfig<T>) -> Self {
        debug_assert!(config.validate().is_ok());
        Self {
            config,
            dead_volume: config.area * config.dead_length,
        }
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

    /// V_a = A (clamp(x, 0, L) + dead_length) [m^3], VERT eq. 16.
    /// NaN x gives NaN; any other x gives a value in `[V0, A (L + dead)]`.
    pub fn volume_a(&self, x: T) -> T {
        let c = &self.config;
        c.area * (self.clamp_position(x) + c.dead_length)
    }

    /// V_b = A (L - clamp(x, 0, L) + dead_length) [m^3], VERT eq. 17.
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

/// `n / v` for a guarded volume `v` [m^3] (`n` the numerator of a pressure
/// rate, [Pa m^3/s]; the result in Pa/s), as `n * (1 / v)`, the form every
/// pressure rate here uses (a plant that writes the law out calls it to
/// get the same bits). The
/// reciprocal depends on the volume only, so it is computed while the
/// numerator (the flows) still is, and what follows the numerator is a
/// product instead of a division (a fixed-step integrator's stages wait
/// on it in turn). Within one more rounding (an ulp) of the quotient.
/// Where `1 / v` is not finite (a subnormal `min_volume`, a NaN volume)
/// it is the quotient itself, so the guard's promise (finite for finite
/// arguments) holds unchanged.
#[inline(always)]
pub fn over_volume<T: Real>(n: T, v: T) -> T {
    let r = T::one() / v;
    if r.is_finite() {
        n * r
    } else {
        quotient(n, v)
    }
}

/// `n / v`, out of line: a call the compiler does not evaluate
/// speculatively, so [`over_volume`] stays a branch and its common case
/// has no division after the numerator.
#[cold]
#[inline(never)]
fn quotient<T: Real>(n: T, v: T) -> T {
    n / v
}

/// Coefficients of the polytropic chamber model of SYNC eq. 3-4
/// (Richer and Hurmuzlu).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolytropicConfig<T> {
    /// Polytropic coefficient of charging alpha_in [-], > 0 (SYNC: 1.4).
    pub alpha_in: T,
    /// Polytropic coefficient of discharging alpha_out [-], > 0 (SYNC: 1.0).
    pub alpha_out: T,
    /// Polytropic coefficient of the volume work alpha [-], > 0 (SYNC: 1.2).
    pub alpha: T,
    /// Specific gas constant R [J/(kg K)], > 0.
    pub gas_constant: T,
    /// Supply (upstream) temperature T_s \[K\], > 0.
    pub temperature: T,
    /// Volume guard [m^3], > 0 (module docs).
    pub min_volume: T,
}

impl<T: Real> PolytropicConfig<T> {
    /// SYNC's values: alpha_in = 1.4, alpha_out = 1.0, alpha = 1.2,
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
        check_fields!(self;
            positive: alpha_in, alpha_out, alpha, gas_constant, temperature, min_volume;
        );
        Ok(())
    }
}

/// Chamber pressure rate with polytropic in/out coefficients, SYNC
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
        over_volume(
            self.rt_in * q_in - self.rt_out * q_out - self.config.alpha * p * volume_rate,
            v,
        )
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
    /// [Pa/s] at `p`, `volume`, `volume_rate`. From SYNC eq. 22-24 (the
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

/// Coefficients of the adiabatic chamber model, SOFT eq. 3 and VERT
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
        check_fields!(self; positive: heat_ratio, gas_constant, min_volume);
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

/// Adiabatic chamber with a time-varying volume, SOFT eq. 3:
///
/// `dP/dt = k R / V (Q_1 T_in - Q_2 T_out) - k P V' / V`
///
/// and, with one temperature T_s for both directions and a signed net flow,
/// VERT eq. 12-13 `dP/dt = (k R T_s m' - k P V') / V`.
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

    /// dP/dt [Pa/s], SOFT eq. 3, for pressure `p` [Pa abs], the inflow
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
        over_volume(self.kr * heat - self.config.heat_ratio * p * volume_rate, v)
    }

    /// dP/dt [Pa/s], VERT eq. 12-13, for a signed net mass flow `q`
    /// [kg/s] (positive into the chamber) at one temperature `temperature`
    /// \[K\] in both directions. Same NaN / guard rules as
    /// [`pressure_rate`](Self::pressure_rate).
    pub fn pressure_rate_net(&self, p: T, q: T, temperature: T, volume: T, volume_rate: T) -> T {
        let v = guard_volume(volume, self.config.min_volume);
        over_volume(
            self.kr * temperature * q - self.config.heat_ratio * p * volume_rate,
            v,
        )
    }
}

#[cfg(test)]
mod tests;
