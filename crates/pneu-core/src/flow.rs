//! Compressible gas flow through a restriction.
//!
//! Three models, all in SI units (Pa **absolute**, K, m, m^2, kg/s):
//!
//! - [`Iso6358`]: the ISO 6358 sonic-conductance law (SOFT eq. 1a-1b)
//!   with a subsonic exponent `m` and an optional linear (laminar) region
//!   next to pressure ratio 1.
//! - [`Orifice`]: flow through an effective area with a flow coefficient
//!   (SYNC eq. 5-6, with correction C3 applied).
//! - [`Isentropic`]: the classic isentropic nozzle form of VERT eq. 2-3
//!   with `C_r = 0.528`, `C_k = 3.864` (correction C1: exponent `2/k`).
//!
//! # Common conventions
//! - The pressure ratio is `r = p_down / p_up`. Internally the models work
//!   with the relative pressure drop `d = 1 - r = (p_up - p_down) / p_up`
//!   computed from the pressures, so that the flow keeps its relative
//!   accuracy (also in `f32`) when the two pressures are close.
//! - `mass_flow(p_up, p_down, ..)` is one-directional: it is `>= 0` and zero
//!   when `p_down >= p_up`. `mass_flow_bidir(p1, p2, ..)` has the sign of
//!   `p1 - p2` (positive from 1 to 2) and is exactly antisymmetric.
//! - Out-of-range inputs saturate: an upstream pressure `<= 0` gives zero
//!   flow, a negative downstream pressure is treated as vacuum (0 Pa, choked
//!   flow), a temperature below [`T_MIN`] (including zero and negative
//!   values) is raised to [`T_MIN`]. A **NaN** in any argument propagates: the
//!   result is NaN. Infinite pressures give an infinite or NaN result. No
//!   function panics; for finite inputs every function returns a finite
//!   value unless the product of the inputs overflows the float type.

use crate::consts::{GAMMA_AIR, L_PER_S_BAR, RHO_REF, R_AIR, T_REF};
use crate::error::{
    check_clauses, check_fields, finite, in_open, positive, Checks, ConfigError, ErrorKind,
};
use crate::num::Real;

/// Lowest temperature the flow laws use \[K\]: lower (or non-positive)
/// temperatures are raised to this value, so that `sqrt(T0 / T)` stays
/// finite.
pub const T_MIN: f64 = 1.0;

/// `max(t, T_MIN)` for a non-NaN `t`; NaN stays NaN.
#[inline]
fn clamp_temp<T: Real>(t: T) -> T {
    let t_min = T::of(T_MIN);
    if t < t_min {
        t_min
    } else {
        t
    }
}

/// The upstream pressure, the relative drop `d = (p_up - p_down) / p_up` and
/// the sign of the flow for the pair `(p1, p2)`, or `None` for zero flow.
/// Callers check NaN first.
#[inline]
fn orient<T: Real>(p1: T, p2: T) -> Option<(T, T, bool)> {
    let (up, down, forward) = if p1 >= p2 {
        (p1, p2, true)
    } else {
        (p2, p1, false)
    };
    if up <= T::zero() {
        return None;
    }
    let down = if down < T::zero() { T::zero() } else { down };
    if down >= up {
        return None;
    }
    Some((up, (up - down) / up, forward))
}

/// The dimensionless ISO 6358 flow function as a function of the relative
/// pressure drop `d = 1 - r`, with precomputed constants.
///
/// `f = 1` for `r <= b`; `f = [1 - ((r - b)/(1 - b))^2]^m` for
/// `b < r <= l`; `f = f(l) (1 - r)/(1 - l)` for `l < r < 1`; `f = 0` at
/// `r >= 1`. The ellipse is evaluated as `(y (2 - y))^m` with
/// `y = d / (1 - b) = 1 - (r - b)/(1 - b)`, which is the same expression
/// without the cancellation in `1 - x^2` near `r = 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Shape<T> {
    m: T,
    m_is_half: bool,
    inv_one_minus_b: T,
    /// `1 - laminar_ratio`; zero without a laminar region.
    d_lam: T,
    /// `f(l) / (1 - l)`, the slope `df/dd` of the laminar branch.
    lam_slope: T,
}

impl<T: Real> Shape<T> {
    /// `b` in (0, 1), `m > 0`, `l` in (b, 1] (validated by the callers).
    fn new(b: T, m: T, l: T) -> Self {
        let d_lam = T::one() - l;
        let mut s = Self {
            m,
            m_is_half: m == T::of(0.5),
            inv_one_minus_b: T::one() / (T::one() - b),
            d_lam,
            lam_slope: T::zero(),
        };
        if d_lam > T::zero() {
            s.lam_slope = s.ellipse(d_lam) / d_lam;
        }
        s
    }

    #[inline]
    fn ellipse(&self, d: T) -> T {
        let y = d * self.inv_one_minus_b;
        let e = y * (T::of(2.0) - y);
        if self.m_is_half {
            e.sqrt()
        } else {
            e.powf(self.m)
        }
    }

    /// `f` for a relative drop `d`: NaN gives NaN, `d <= 0` gives 0,
    /// `d >= 1 - b` gives 1.
    #[inline]
    pub(crate) fn of_drop(&self, d: T) -> T {
        if d.is_nan() {
            d
        } else if d <= T::zero() {
            T::zero()
        } else if d * self.inv_one_minus_b >= T::one() {
            T::one()
        } else if d < self.d_lam {
            self.lam_slope * d
        } else {
            self.ellipse(d)
        }
    }
}

// ---------------------------------------------------------------------------
// ISO 6358
// ---------------------------------------------------------------------------

/// Configuration of the ISO 6358 flow law (SOFT eq. 1a-1b).
///
/// Units: `conductance` in m^3/(s Pa) (1 l/(s bar) = 1e-8 m^3/(s Pa), see
/// [`L_PER_S_BAR`]); `t_ref` in K; `rho_ref` in kg/m^3 (ISO 8778 reference
/// atmosphere: 293.15 K, 100 kPa, 1.185 kg/m^3).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iso6358Config<T> {
    /// Sonic conductance C [m^3/(s Pa)], > 0.
    pub conductance: T,
    /// Critical pressure ratio b, in (0, 1).
    pub b: T,
    /// Subsonic exponent m, > 0 (ISO 6358-3; 0.5 gives the classic ellipse).
    pub m: T,
    /// Pressure ratio above which the flow is linear in `1 - ratio`, going to
    /// zero at ratio 1: in (b, 1), or exactly 1 for no laminar region.
    pub laminar_ratio: T,
    /// Reference temperature T0 \[K\], > 0.
    pub t_ref: T,
    /// Reference density rho0 at T0 [kg/m^3], > 0.
    pub rho_ref: T,
}

impl<T: Real> Iso6358Config<T> {
    /// Conductance `conductance` [m^3/(s Pa)] and critical ratio `b`, with
    /// `m = 0.5`, no laminar region (`laminar_ratio = 1`) and the ISO 8778
    /// reference atmosphere (293.15 K, 1.185 kg/m^3).
    pub fn with_conductance(conductance: T, b: T) -> Self {
        Self {
            conductance,
            b,
            m: T::of(0.5),
            laminar_ratio: T::one(),
            t_ref: T::of(T_REF),
            rho_ref: T::of(RHO_REF),
        }
    }

    /// As [`with_conductance`](Self::with_conductance) with the conductance
    /// given in the catalogue unit l/(s bar) (converted to m^3/(s Pa)).
    pub fn with_conductance_l_per_s_bar(conductance_l_per_s_bar: T, b: T) -> Self {
        Self::with_conductance(conductance_l_per_s_bar * T::of(L_PER_S_BAR), b)
    }

    /// The same config with the laminar region starting at `laminar_ratio`.
    pub fn with_laminar_ratio(mut self, laminar_ratio: T) -> Self {
        self.laminar_ratio = laminar_ratio;
        self
    }

    /// The same config with the subsonic exponent `m`.
    pub fn with_exponent(mut self, m: T) -> Self {
        self.m = m;
        self
    }

    /// Checks every field; the error names the first offending field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut c = Checks::new();
        c.positive("conductance", self.conductance);
        c.in_open("b", self.b, T::zero(), T::one());
        c.positive("m", self.m);
        c.record(check_laminar("laminar_ratio", self.laminar_ratio, self.b));
        check_clauses!(c, self; positive: t_ref, rho_ref);
        c.done()
    }
}

/// `l` must be exactly 1 or in the open interval (b, 1).
fn check_laminar<T: Real>(field: &'static str, l: T, b: T) -> Result<(), ConfigError> {
    finite(field, l)?;
    if l == T::one() {
        Ok(())
    } else {
        in_open(field, l, b, T::one()).map(|_| ())
    }
}

/// ISO 6358 sonic-conductance mass flow (SOFT eq. 1a-1b):
///
/// `q = rho0 C sqrt(T0 / T) p_up f(r)`, `r = p_down / p_up`, with
/// `f = 1` for `r <= b` (choked), `f = [1 - ((r - b)/(1 - b))^2]^m` for
/// `b < r <= l` and, added here, a laminar branch `f = f(l) (1 - r)/(1 - l)`
/// for `l < r <= 1`.
///
/// The laminar branch is the straight line from the value at `l` to zero at
/// `r = 1`: it is continuous at `l` by construction and has the finite slope
/// `df/dr = -f(l)/(1 - l)` at `r = 1`, where the pure law (`laminar_ratio =
/// 1`) has an infinite slope. In pressures, the laminar flow is
/// `rho0 C sqrt(T0/T) f(l)/(1 - l) (p_up - p_down)`: linear in the pressure
/// difference. `T` is the upstream temperature \[K\]; the result is in kg/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iso6358<T> {
    config: Iso6358Config<T>,
    shape: Shape<T>,
    /// `rho0 sqrt(T0)`.
    k_temp: T,
}

impl<T: Real> Iso6358<T> {
    /// Validates `config` and precomputes the constants of the law.
    pub fn new(config: Iso6358Config<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self::from_validated(config))
    }

    /// Builds from a config that has passed `validate` (its owner's
    /// `validate` checked it as one of its sections), without checking it
    /// again.
    pub(crate) fn from_validated(config: Iso6358Config<T>) -> Self {
        debug_assert!(config.validate().is_ok());
        Self {
            config,
            shape: Shape::new(config.b, config.m, config.laminar_ratio),
            k_temp: config.rho_ref * config.t_ref.sqrt(),
        }
    }

    /// The validated configuration.
    pub fn config(&self) -> &Iso6358Config<T> {
        &self.config
    }

    /// The dimensionless flow function `f(ratio)` in [0, 1] (SOFT eq. 1b
    /// plus the laminar branch). `ratio <= b` (including negative ratios)
    /// gives 1, `ratio >= 1` gives 0, NaN gives NaN.
    pub fn flow_function(&self, ratio: T) -> T {
        self.shape.of_drop(T::one() - ratio)
    }

    /// The slope `-df/dratio` of the laminar branch, `f(l)/(1 - l)`; zero
    /// when there is no laminar region.
    pub fn laminar_slope(&self) -> T {
        self.shape.lam_slope
    }

    /// `rho0 sqrt(T0 / T)` [kg/m^3], the density and temperature factor of
    /// eq. 1a. `temp` below [`T_MIN`] is raised to `T_MIN`; NaN gives NaN;
    /// `+inf` gives 0.
    pub fn temperature_factor(&self, temp: T) -> T {
        self.k_temp / clamp_temp(temp).sqrt()
    }

    /// Signed `p_up f(r)` [Pa] for the pair (p1, p2), without the
    /// conductance and temperature factors. NaN propagates.
    #[inline]
    pub(crate) fn pressure_term(&self, p1: T, p2: T) -> T {
        if p1.is_nan() || p2.is_nan() {
            return p1 + p2;
        }
        match orient(p1, p2) {
            None => T::zero(),
            Some((up, d, forward)) => {
                let v = up * self.shape.of_drop(d);
                if forward {
                    v
                } else {
                    -v
                }
            }
        }
    }

    /// Mass flow per unit conductance [kg/s per m^3/(s Pa)], signed like
    /// `p1 - p2`: `rho0 sqrt(T0/T) p_up f(r)`. The bidirectional flow of any
    /// conductance `C >= 0` is `C` times this value (used by the valve
    /// inverse maps). Zero at `p1 == p2`; NaN in any argument gives NaN;
    /// other out-of-range inputs as in the [module docs](self).
    pub fn flow_per_conductance(&self, p1: T, p2: T, temp: T) -> T {
        self.pressure_term(p1, p2) * self.temperature_factor(temp)
    }

    /// One-directional mass flow [kg/s] from `p_up` to `p_down` at upstream
    /// temperature `temp`, with the configured conductance. `>= 0`: zero
    /// when `p_down >= p_up` or `p_up <= 0`; a negative `p_down` counts as
    /// vacuum (choked); NaN in any argument gives NaN.
    pub fn mass_flow(&self, p_up: T, p_down: T, temp: T) -> T {
        one_way(p_up, p_down, temp, || {
            self.mass_flow_bidir(p_up, p_down, temp)
        })
    }

    /// Bidirectional mass flow [kg/s] with the configured conductance:
    /// positive from 1 to 2 when `p1 > p2`, negative otherwise, exactly
    /// antisymmetric (`q(p1, p2) = -q(p2, p1)`) and zero at `p1 == p2`.
    /// `temp` is the temperature of the gas (taken as the upstream one in
    /// either direction). NaN in any argument gives NaN.
    pub fn mass_flow_bidir(&self, p1: T, p2: T, temp: T) -> T {
        self.config.conductance * self.flow_per_conductance(p1, p2, temp)
    }

    /// As [`mass_flow_bidir`](Self::mass_flow_bidir) with the conductance
    /// `conductance` [m^3/(s Pa)] given per call (valves scale it by their
    /// command); `b`, `m`, the laminar region and the references come from
    /// the config. A negative conductance counts as 0 (closed); NaN in any
    /// argument gives NaN.
    pub fn mass_flow_with_conductance(&self, conductance: T, p1: T, p2: T, temp: T) -> T {
        let c = if conductance < T::zero() {
            T::zero()
        } else {
            conductance
        };
        c * self.flow_per_conductance(p1, p2, temp)
    }
}

// ---------------------------------------------------------------------------
// Orifice (SYNC eq. 5-6)
// ---------------------------------------------------------------------------

/// Configuration of the orifice flow law of SYNC eq. 5-6.
///
/// Units: `a_e` in m^2, `r_gas` in J/(kg K); the others are dimensionless.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrificeConfig<T> {
    /// Effective (orifice) area A_e [m^2], > 0.
    pub a_e: T,
    /// Flow coefficient C_q [-], > 0 (SYNC estimates it on line).
    pub c_q: T,
    /// Experimental critical pressure ratio b (ISO 6358), in (0, 1).
    pub b: T,
    /// Pressure ratio above which the flow is laminar, in (b, 1]; 1 means no
    /// laminar region.
    pub lambda: T,
    /// Ratio of specific heats gamma [-], > 1.
    pub gamma: T,
    /// Specific gas constant R [J/(kg K)], > 0.
    pub r_gas: T,
}

impl<T: Real> OrificeConfig<T> {
    /// Air (gamma = 1.4, R = 287 J/(kg K)) through area `a_e` [m^2] with
    /// flow coefficient `c_q` and critical ratio `b`; no laminar region
    /// (`lambda = 1`).
    pub fn air(a_e: T, c_q: T, b: T) -> Self {
        Self {
            a_e,
            c_q,
            b,
            lambda: T::one(),
            gamma: T::of(GAMMA_AIR),
            r_gas: T::of(R_AIR),
        }
    }

    /// The same config with the laminar region starting at `lambda`.
    pub fn with_lambda(mut self, lambda: T) -> Self {
        self.lambda = lambda;
        self
    }

    /// Checks every field; the error names the first offending field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_fields!(self; positive: a_e, c_q);
        in_open("b", self.b, T::zero(), T::one())?;
        check_laminar("lambda", self.lambda, self.b)?;
        finite("gamma", self.gamma)?;
        if self.gamma <= T::one() {
            return Err(ConfigError::new("gamma", ErrorKind::OutOfRange));
        }
        positive("r_gas", self.r_gas)?;
        Ok(())
    }
}

/// The sonic flow parameter `sqrt(gamma/R (2/(gamma+1))^((gamma+1)/(gamma-1)))`
/// [sqrt(K) s/m] (the choked branch of SYNC eq. 6; the mass flow
/// parameter C_0 of VERT eq. 2); 0.040418 for air.
pub fn sonic_flow_parameter<T: Real>(gamma: T, r_gas: T) -> T {
    let one = T::one();
    let base = T::of(2.0) / (gamma + one);
    (gamma / r_gas * base.powf((gamma + one) / (gamma - one))).sqrt()
}

/// Orifice mass flow of SYNC eq. 5-6: `q = A_e C_q C_m(r) p_up / sqrt(T_up)`.
///
/// `C_m = C_sonic = sqrt(gamma/R (2/(gamma+1))^((gamma+1)/(gamma-1)))` for
/// `r <= b`, `C_m = C_t sqrt(2 gamma/(R (gamma-1))) sqrt(1 - ((r-b)/(1-b))^2)`
/// for `b < r <= lambda`, and a laminar branch for `r > lambda`.
///
/// Correction C3: the printed eq. 6 is garbled (the case list is
/// split, the laminar branch is missing and C_t is left free). Here C_t is
/// **derived from continuity at b**: `C_t sqrt(2 gamma/(R (gamma-1))) =
/// C_sonic`, i.e. `C_t = sqrt((gamma-1)/2 (2/(gamma+1))^((gamma+1)/(gamma-1)))`
/// (0.2588 for air), which turns the subsonic branch into the ISO 6358
/// ellipse `C_sonic sqrt(1 - ((r-b)/(1-b))^2)`. Above `lambda` the flow goes
/// linearly to zero at `r = 1`, continuous at `lambda` (the same laminar
/// branch as [`Iso6358`]). The model is therefore the ISO 6358 law with
/// `m = 0.5` and sonic conductance
/// [`equivalent_conductance`](Self::equivalent_conductance).
///
/// Units: Pa abs, K, m^2; the result in kg/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orifice<T> {
    config: OrificeConfig<T>,
    shape: Shape<T>,
    c_sonic: T,
    c_t: T,
}

impl<T: Real> Orifice<T> {
    /// Validates `config`, derives C_t and precomputes the constants.
    pub fn new(config: OrificeConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        let g = config.gamma;
        let c_sonic = sonic_flow_parameter(g, config.r_gas);
        let c_sub = (T::of(2.0) * g / (config.r_gas * (g - T::one()))).sqrt();
        Ok(Self {
            config,
            shape: Shape::new(config.b, T::of(0.5), config.lambda),
            c_sonic,
            c_t: c_sonic / c_sub,
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &OrificeConfig<T> {
        &self.config
    }

    /// The correction factor C_t derived from continuity at b.
    pub fn c_t(&self) -> T {
        self.c_t
    }

    /// The sonic (choked) value of C_m [sqrt(K) s/m].
    pub fn sonic_parameter(&self) -> T {
        self.c_sonic
    }

    /// The flow parameter `C_m(ratio)` [sqrt(K) s/m] of eq. 6 (with the
    /// laminar branch): `C_sonic` for `ratio <= b` (including negative
    /// ratios), 0 for `ratio >= 1`, NaN for NaN.
    pub fn flow_parameter(&self, ratio: T) -> T {
        self.c_sonic * self.shape.of_drop(T::one() - ratio)
    }

    /// The ISO 6358 sonic conductance [m^3/(s Pa)] that gives the same flow
    /// with reference density `rho_ref` at temperature `t_ref`:
    /// `A_e C_q C_sonic / (rho_ref sqrt(t_ref))`.
    pub fn equivalent_conductance(&self, rho_ref: T, t_ref: T) -> T {
        self.config.a_e * self.config.c_q * self.c_sonic / (rho_ref * t_ref.sqrt())
    }

    /// Bidirectional mass flow per unit effective area [kg/(s m^2)],
    /// `C_q C_m(r) p_up / sqrt(T)` signed like `p1 - p2`. NaN in any
    /// argument gives NaN; out-of-range inputs as in the [module docs](self).
    pub fn flow_per_area(&self, p1: T, p2: T, temp: T) -> T {
        if p1.is_nan() || p2.is_nan() || temp.is_nan() {
            return p1 + p2 + temp;
        }
        match orient(p1, p2) {
            None => T::zero(),
            Some((up, d, forward)) => {
                let v = self.config.c_q * self.c_sonic * up * self.shape.of_drop(d)
                    / clamp_temp(temp).sqrt();
                if forward {
                    v
                } else {
                    -v
                }
            }
        }
    }

    /// One-directional mass flow [kg/s] from `p_up` to `p_down` through the
    /// configured area (eq. 5); `>= 0`, zero when `p_down >= p_up` or
    /// `p_up <= 0`; NaN in any argument gives NaN.
    pub fn mass_flow(&self, p_up: T, p_down: T, temp: T) -> T {
        one_way(p_up, p_down, temp, || {
            self.mass_flow_bidir(p_up, p_down, temp)
        })
    }

    /// Bidirectional mass flow [kg/s] through the configured area, signed
    /// like `p1 - p2`, exactly antisymmetric, zero at `p1 == p2`.
    pub fn mass_flow_bidir(&self, p1: T, p2: T, temp: T) -> T {
        self.config.a_e * self.flow_per_area(p1, p2, temp)
    }

    /// As [`mass_flow_bidir`](Self::mass_flow_bidir) with the effective
    /// area `a_e` [m^2] given per call (a valve opening); a negative area
    /// counts as 0, NaN gives NaN.
    pub fn mass_flow_with_area(&self, a_e: T, p1: T, p2: T, temp: T) -> T {
        let a = if a_e < T::zero() { T::zero() } else { a_e };
        a * self.flow_per_area(p1, p2, temp)
    }
}

// ---------------------------------------------------------------------------
// Isentropic nozzle form (VERT eq. 2-3)
// ---------------------------------------------------------------------------

/// The isentropic critical pressure ratio `(2/(k+1))^(k/(k-1))` (0.528282
/// for k = 1.4).
pub fn isentropic_critical_ratio<T: Real>(k: T) -> T {
    (T::of(2.0) / (k + T::one())).powf(k / (k - T::one()))
}

/// The isentropic subsonic scale `C_k = sqrt(2/(k-1)) / (2/(k+1))^((k+1)/(2(k-1)))`
/// (3.86393 for k = 1.4), which makes `C_k [r^(2/k) - r^((k+1)/k)]^(1/2)`
/// equal 1 at the critical ratio.
pub fn isentropic_ck<T: Real>(k: T) -> T {
    let one = T::one();
    (T::of(2.0) / (k - one)).sqrt()
        / (T::of(2.0) / (k + one)).powf((k + one) / (T::of(2.0) * (k - one)))
}

/// Configuration of the isentropic spool-valve flow of VERT eq. 2-3.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsentropicConfig<T> {
    /// Discharge coefficient C_d [-], > 0 (VERT: 0.8).
    pub c_d: T,
    /// Mass flow parameter C_0 [sqrt(K) s/m], > 0 (see [`sonic_flow_parameter`]).
    pub c_0: T,
    /// Port width w \[m\], > 0: the open area is `w X`.
    pub w: T,
    /// Ratio of specific heats k [-], > 1.
    pub k: T,
    /// Critical pressure ratio C_r, in (0, 1) (VERT: 0.528).
    pub c_r: T,
    /// Subsonic scale C_k, > 0 (VERT: 3.864).
    pub c_k: T,
}

impl<T: Real> IsentropicConfig<T> {
    /// The constants of VERT for air: `C_d = 0.8`, `C_0` from k = 1.4
    /// and R = 287 J/(kg K) (0.040418), `C_r = 0.528`, `C_k = 3.864` as
    /// printed, and port width `w` \[m\].
    pub fn vert_paper(w: T) -> Self {
        let k = T::of(GAMMA_AIR);
        Self {
            c_d: T::of(0.8),
            c_0: sonic_flow_parameter(k, T::of(R_AIR)),
            w,
            k,
            c_r: T::of(0.528),
            c_k: T::of(3.864),
        }
    }

    /// The same config with `c_r` and `c_k` replaced by their exact values
    /// for `k` ([`isentropic_critical_ratio`], [`isentropic_ck`]).
    pub fn with_exact_constants(mut self) -> Self {
        self.c_r = isentropic_critical_ratio(self.k);
        self.c_k = isentropic_ck(self.k);
        self
    }

    /// Checks every field; the error names the first offending field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_fields!(self; positive: c_d, c_0, w; finite: k);
        if self.k <= T::one() {
            return Err(ConfigError::new("k", ErrorKind::OutOfRange));
        }
        in_open("c_r", self.c_r, T::zero(), T::one())?;
        positive("c_k", self.c_k)?;
        Ok(())
    }
}

/// Isentropic spool-valve mass flow, VERT eq. 2-3:
/// `q = C_d C_0 w X p_up f(r) / sqrt(T_up)` with `f = 1` for `r <= C_r` and
/// `f = min(1, C_k [r^(2/k) - r^((k+1)/k)]^(1/2))` for `C_r < r < 1`.
///
/// Correction C1: the paper prints the exponent `1/k` in the
/// subsonic branch; with it `f(C_r) = 2.11` instead of 1 and the function
/// jumps at `C_r`. The isentropic nozzle law has `2/k`, which is used here.
///
/// The `min(1, ..)` guard is an addition: with the printed, rounded
/// constants (`C_r = 0.528` is below the exact 0.528282, `C_k = 3.864` above
/// the exact 3.863925) the subsonic branch is 1.000019 at `C_r` and peaks at
/// 1.000019 at the exact critical ratio, so without the guard the function
/// would jump by 1.9e-5 at `C_r` and rise with the ratio just above it. With
/// the guard it is continuous and non-increasing; with
/// [`IsentropicConfig::with_exact_constants`] the guard changes nothing
/// beyond rounding. The subsonic branch is evaluated from the pressure drop
/// `d` as `r^(2/k) (1 - r^((k-1)/k))` with `ln_1p`/`exp_m1`, which keeps its
/// relative accuracy near `r = 1`. Unlike [`Iso6358`] this form has no
/// laminar region: its slope is infinite at `r = 1`.
///
/// Units: `X` in m, Pa abs, K; the result in kg/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Isentropic<T> {
    config: IsentropicConfig<T>,
    /// `C_d C_0 w`.
    k_flow: T,
    /// `1 - C_r`.
    d_crit: T,
    /// `2/k`.
    e_two: T,
    /// `(k-1)/k`.
    e_diff: T,
}

impl<T: Real> Isentropic<T> {
    /// Validates `config` and precomputes the constants.
    pub fn new(config: IsentropicConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        let k = config.k;
        Ok(Self {
            config,
            k_flow: config.c_d * config.c_0 * config.w,
            d_crit: T::one() - config.c_r,
            e_two: T::of(2.0) / k,
            e_diff: (k - T::one()) / k,
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &IsentropicConfig<T> {
        &self.config
    }

    /// The printed subsonic expression `C_k [r^(2/k) - r^((k+1)/k)]^(1/2)`
    /// as a function of the drop `d = 1 - r`, `0 < d < 1`, without the guard.
    #[inline]
    fn subsonic_raw(&self, d: T) -> T {
        let ln_r = (-d).ln_1p();
        let r_two = (self.e_two * ln_r).exp();
        let one_minus = -(self.e_diff * ln_r).exp_m1();
        self.config.c_k * (r_two * one_minus).sqrt()
    }

    #[inline]
    fn of_drop(&self, d: T) -> T {
        if d.is_nan() {
            d
        } else if d <= T::zero() {
            T::zero()
        } else if d >= self.d_crit {
            T::one()
        } else {
            let f = self.subsonic_raw(d);
            if f > T::one() {
                T::one()
            } else {
                f
            }
        }
    }

    /// The flow function `f(ratio)` of eq. 3 in [0, 1]: 1 for
    /// `ratio <= C_r` (including negative ratios), 0 for `ratio >= 1`, NaN
    /// for NaN.
    pub fn flow_function(&self, ratio: T) -> T {
        self.of_drop(T::one() - ratio)
    }

    /// Bidirectional mass flow [kg/s] through a port opened by `x` \[m\]
    /// (the spool displacement of eq. 1 on the port it opens), signed like
    /// `p1 - p2`, exactly antisymmetric, zero at `p1 == p2`. A negative
    /// opening counts as closed (0); NaN in any argument gives NaN; other
    /// out-of-range inputs as in the [module docs](self).
    pub fn mass_flow_bidir(&self, x: T, p1: T, p2: T, temp: T) -> T {
        if x.is_nan() || p1.is_nan() || p2.is_nan() || temp.is_nan() {
            return x + p1 + p2 + temp;
        }
        let x = if x < T::zero() { T::zero() } else { x };
        match orient(p1, p2) {
            None => T::zero(),
            Some((up, d, forward)) => {
                let v = self.k_flow * x * up * self.of_drop(d) / clamp_temp(temp).sqrt();
                if forward {
                    v
                } else {
                    -v
                }
            }
        }
    }

    /// One-directional mass flow [kg/s] from `p_up` to `p_down` through
    /// opening `x` \[m\] (eq. 2); `>= 0`, zero when `p_down >= p_up`,
    /// `p_up <= 0` or `x <= 0`; NaN in any argument gives NaN.
    pub fn mass_flow(&self, x: T, p_up: T, p_down: T, temp: T) -> T {
        one_way(p_up, p_down, temp, || {
            self.mass_flow_bidir(x, p_up, p_down, temp)
        })
    }
}

/// The one-directional form shared by every flow law: NaN in a pressure
/// or the temperature gives NaN, no flow when `p_down >= p_up`, otherwise
/// the bidirectional law `bidir` (which is then positive).
#[inline(always)]
fn one_way<T: Real>(p_up: T, p_down: T, temp: T, bidir: impl FnOnce() -> T) -> T {
    if p_up.is_nan() || p_down.is_nan() || temp.is_nan() {
        return p_up + p_down + temp;
    }
    if p_down >= p_up {
        return T::zero();
    }
    bidir()
}

#[cfg(test)]
mod tests;
