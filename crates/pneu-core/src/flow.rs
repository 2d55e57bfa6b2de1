//! Compressible gas flow through a restriction.
//!
//! Three models, all in SI units (Pa **absolute**, K, m, m^2, kg/s):
//!
//! - [`Iso6358`]: the ISO 6358 sonic-conductance law (seed 001 eq. 1a-1b)
//!   with a subsonic exponent `m` and an optional linear (laminar) region
//!   next to pressure ratio 1.
//! - [`Orifice`]: flow through an effective area with a flow coefficient
//!   (seed 000 eq. 5-6, with the erratum of DESIGN.md no. 3 applied).
//! - [`Isentropic`]: the classic isentropic nozzle form of seed 002 eq. 2-3
//!   with `C_r = 0.528`, `C_k = 3.864` (erratum 1: exponent `2/k`).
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
use crate::error::{finite, in_open, positive, ConfigError, ErrorKind};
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

/// Configuration of the ISO 6358 flow law (seed 001 eq. 1a-1b).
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
        positive("conductance", self.conductance)?;
        in_open("b", self.b, T::zero(), T::one())?;
        positive("m", self.m)?;
        check_laminar("laminar_ratio", self.laminar_ratio, self.b)?;
        positive("t_ref", self.t_ref)?;
        positive("rho_ref", self.rho_ref)?;
        Ok(())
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

/// ISO 6358 sonic-conductance mass flow (seed 001 eq. 1a-1b):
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
        Ok(Self {
            config,
            shape: Shape::new(config.b, config.m, config.laminar_ratio),
            k_temp: config.rho_ref * config.t_ref.sqrt(),
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &Iso6358Config<T> {
        &self.config
    }

    /// The dimensionless flow function `f(ratio)` in [0, 1] (seed 001 eq. 1b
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
// Orifice (seed 000 eq. 5-6)
// ---------------------------------------------------------------------------

/// Configuration of the orifice flow law of seed 000 eq. 5-6.
///
/// Units: `a_e` in m^2, `r_gas` in J/(kg K); the others are dimensionless.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrificeConfig<T> {
    /// Effective (orifice) area A_e [m^2], > 0.
    pub a_e: T,
    /// Flow coefficient C_q [-], > 0 (seed 000 estimates it on line).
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
        positive("a_e", self.a_e)?;
        positive("c_q", self.c_q)?;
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
/// [sqrt(K) s/m] (the choked branch of seed 000 eq. 6; the mass flow
/// parameter C_0 of seed 002 eq. 2); 0.040418 for air.
pub fn sonic_flow_parameter<T: Real>(gamma: T, r_gas: T) -> T {
    let one = T::one();
    let base = T::of(2.0) / (gamma + one);
    (gamma / r_gas * base.powf((gamma + one) / (gamma - one))).sqrt()
}

/// Orifice mass flow of seed 000 eq. 5-6: `q = A_e C_q C_m(r) p_up / sqrt(T_up)`.
///
/// `C_m = C_sonic = sqrt(gamma/R (2/(gamma+1))^((gamma+1)/(gamma-1)))` for
/// `r <= b`, `C_m = C_t sqrt(2 gamma/(R (gamma-1))) sqrt(1 - ((r-b)/(1-b))^2)`
/// for `b < r <= lambda`, and a laminar branch for `r > lambda`.
///
/// Erratum (DESIGN.md no. 3): the printed eq. 6 is garbled (the case list is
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
// Isentropic nozzle form (seed 002 eq. 2-3)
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

/// Configuration of the isentropic spool-valve flow of seed 002 eq. 2-3.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsentropicConfig<T> {
    /// Discharge coefficient C_d [-], > 0 (seed 002: 0.8).
    pub c_d: T,
    /// Mass flow parameter C_0 [sqrt(K) s/m], > 0 (see [`sonic_flow_parameter`]).
    pub c_0: T,
    /// Port width w \[m\], > 0: the open area is `w X`.
    pub w: T,
    /// Ratio of specific heats k [-], > 1.
    pub k: T,
    /// Critical pressure ratio C_r, in (0, 1) (seed 002: 0.528).
    pub c_r: T,
    /// Subsonic scale C_k, > 0 (seed 002: 3.864).
    pub c_k: T,
}

impl<T: Real> IsentropicConfig<T> {
    /// The constants of seed 002 for air: `C_d = 0.8`, `C_0` from k = 1.4
    /// and R = 287 J/(kg K) (0.040418), `C_r = 0.528`, `C_k = 3.864` as
    /// printed, and port width `w` \[m\].
    pub fn seed_002(w: T) -> Self {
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
        positive("c_d", self.c_d)?;
        positive("c_0", self.c_0)?;
        positive("w", self.w)?;
        finite("k", self.k)?;
        if self.k <= T::one() {
            return Err(ConfigError::new("k", ErrorKind::OutOfRange));
        }
        in_open("c_r", self.c_r, T::zero(), T::one())?;
        positive("c_k", self.c_k)?;
        Ok(())
    }
}

/// Isentropic spool-valve mass flow, seed 002 eq. 2-3:
/// `q = C_d C_0 w X p_up f(r) / sqrt(T_up)` with `f = 1` for `r <= C_r` and
/// `f = min(1, C_k [r^(2/k) - r^((k+1)/k)]^(1/2))` for `C_r < r < 1`.
///
/// Erratum (DESIGN.md no. 1): the seed prints the exponent `1/k` in the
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
mod tests {
    extern crate std;
    use super::*;
    use proptest::prelude::*;
    use std::vec::Vec;

    const P_S: f64 = 6.0e5;

    fn iso(c_lsb: f64, b: f64, m: f64, l: f64) -> Iso6358<f64> {
        Iso6358::new(
            Iso6358Config::with_conductance_l_per_s_bar(c_lsb, b)
                .with_exponent(m)
                .with_laminar_ratio(l),
        )
        .unwrap()
    }

    /// The textbook ISO 6358 law written directly from seed 001 eq. 1a-1b
    /// plus the documented laminar line (independent of the implementation's
    /// `y (2 - y)` rewriting).
    fn iso_ref(c: f64, b: f64, m: f64, l: f64, p_up: f64, p_down: f64, t: f64) -> f64 {
        let ell = |r: f64| (1.0 - ((r - b) / (1.0 - b)).powi(2)).powf(m);
        let r = p_down / p_up;
        let f = if r <= b {
            1.0
        } else if r <= l {
            ell(r)
        } else if r < 1.0 {
            ell(l) * (1.0 - r) / (1.0 - l)
        } else {
            0.0
        };
        RHO_REF * c * (T_REF / t).sqrt() * p_up * f
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
    }

    fn configs() -> Vec<(f64, f64, f64)> {
        // (b, m, laminar_ratio)
        std::vec![
            (0.3, 0.5, 1.0),
            (0.3, 0.5, 0.99),
            (0.45, 0.5, 0.995),
            (0.2, 0.35, 0.98),
            (0.528, 0.7, 0.999),
        ]
    }

    #[test]
    fn iso_reference_values() {
        let c = 2.5;
        for (b, m, l) in configs() {
            let v = iso(c, b, m, l);
            for &(p_up, p_down, t) in &[
                (6.0e5, 1.013e5, 293.15), // choked
                (6.0e5, 3.0e5, 300.0),    // subsonic
                (4.0e5, 3.9e5, 280.0),    // near ratio 1, still subsonic
                (2.0e5, 1.999e5, 293.15), // laminar for every l < 0.9995
                (7.0e5, 6.0e5, 350.0),    // catalogue nominal point
            ] {
                let q = v.mass_flow(p_up, p_down, t);
                let q_ref = iso_ref(c * L_PER_S_BAR, b, m, l, p_up, p_down, t);
                assert!(
                    rel(q, q_ref) < 1e-12,
                    "{b} {m} {l} {p_up} {p_down}: {q} {q_ref}"
                );
            }
        }
        // A value worked by hand: C = 1e-8, b = 0.3, m = 0.5, 6 bar -> 3 bar:
        // r = 0.5, ((0.5-0.3)/0.7)^2 = 0.081632..., f = sqrt(0.918367...).
        let v = iso(1.0, 0.3, 0.5, 1.0);
        let q = v.mass_flow(6.0e5, 3.0e5, 293.15);
        let hand = 1.185 * 1.0e-8 * 6.0e5 * (1.0f64 - 0.04 / 0.49).sqrt();
        assert!(rel(q, hand) < 1e-12);
    }

    #[test]
    fn iso_continuity_at_b_and_laminar_threshold() {
        for (b, m, l) in configs() {
            let v = iso(2.0, b, m, l);
            let eps = 1e-13;
            let lo = v.flow_function(b * (1.0 - eps));
            let hi = v.flow_function(b * (1.0 + eps));
            assert!(rel(lo, hi) < 1e-9, "b: {lo} {hi}");
            assert_eq!(lo, 1.0);
            if l < 1.0 {
                let lo = v.flow_function(l * (1.0 - eps));
                let hi = v.flow_function(l * (1.0 + eps));
                assert!(rel(lo, hi) < 1e-9, "l = {l}: {lo} {hi}");
                // In pressures, across the threshold at fixed p_up.
                let pd = P_S * l;
                let lo = v.mass_flow(P_S, pd * (1.0 - eps), 293.15);
                let hi = v.mass_flow(P_S, pd * (1.0 + eps), 293.15);
                assert!(rel(lo, hi) < 1e-9, "l = {l}: {lo} {hi}");
            }
        }
    }

    #[test]
    fn iso_laminar_branch_has_finite_slope_and_is_linear_in_dp() {
        let v = iso(2.0, 0.3, 0.5, 0.99);
        let s = v.laminar_slope();
        let f_l = (1.0f64 - ((0.99 - 0.3) / 0.7f64).powi(2)).sqrt();
        assert!(rel(s, f_l / 0.01) < 1e-12);
        // Difference quotient at ratio 1 equals the slope (finite).
        for &d in &[1e-3, 1e-6, 1e-9] {
            let q = v.flow_function(1.0 - d) / d;
            assert!(rel(q, s) < 1e-6, "{d}: {q} {s}");
        }
        // Linear in p_up - p_down at fixed temperature: q / dp is constant.
        let k = v.mass_flow(5.0e5, 4.99e5, 293.15) / 1.0e3;
        let k2 = v.mass_flow(5.0e5, 4.999e5, 293.15) / 1.0e2;
        assert!(rel(k, k2) < 1e-9);
        // Without the laminar region the slope near 1 blows up like d^-1/2.
        let pure = iso(2.0, 0.3, 0.5, 1.0);
        assert_eq!(pure.laminar_slope(), 0.0);
        assert!(pure.flow_function(1.0 - 1e-8) / 1e-8 > 1e3);
    }

    #[test]
    fn iso_monotone_in_upstream_pressure_and_ratio() {
        for (b, m, l) in configs() {
            let v = iso(2.0, b, m, l);
            let p_down = 1.5e5;
            let mut last = -1.0;
            for i in 0..4000 {
                let p_up = 1.0e5 + 250.0 * i as f64;
                let q = v.mass_flow(p_up, p_down, 293.15);
                assert!(q >= last, "{p_up}: {q} < {last}");
                last = q;
            }
            assert!(last > 0.0);
            let mut last = 2.0;
            for i in 0..=10_000 {
                let r = -0.1 + 1.2 * i as f64 / 10_000.0;
                let f = v.flow_function(r);
                assert!((0.0..=1.0).contains(&f));
                assert!(f <= last, "{r}: {f} > {last}");
                last = f;
            }
        }
    }

    #[test]
    fn iso_zero_flow_at_equal_pressures_and_antisymmetry() {
        for (b, m, l) in configs() {
            let v = iso(2.0, b, m, l);
            for &p in &[0.0, 1.0, 1.013e5, 6.0e5, 1.0e7] {
                assert_eq!(v.mass_flow_bidir(p, p, 293.15), 0.0);
                assert_eq!(v.mass_flow(p, p, 293.15), 0.0);
            }
            for &(p1, p2) in &[
                (6.0e5, 1.0e5),
                (3.0e5, 2.9e5),
                (2.0e5, 1.9999e5),
                (1.0, 0.5),
            ] {
                let q12 = v.mass_flow_bidir(p1, p2, 300.0);
                let q21 = v.mass_flow_bidir(p2, p1, 300.0);
                assert!(q12 > 0.0);
                assert_eq!(q12, -q21);
                assert_eq!(v.mass_flow(p2, p1, 300.0), 0.0);
                assert_eq!(v.mass_flow(p1, p2, 300.0), q12);
            }
        }
    }

    #[test]
    fn iso_choked_flow_is_independent_of_downstream_pressure() {
        for (b, m, l) in configs() {
            let v = iso(2.0, b, m, l);
            let q0 = v.mass_flow(P_S, 0.0, 293.15);
            let expect = RHO_REF * 2.0 * L_PER_S_BAR * P_S;
            assert!(rel(q0, expect) < 1e-12);
            for i in 0..=100 {
                let pd = P_S * b * i as f64 / 100.0;
                assert_eq!(v.mass_flow(P_S, pd, 293.15), q0);
            }
            assert!(v.mass_flow(P_S, P_S * b * 1.01, 293.15) < q0);
        }
    }

    #[test]
    fn iso_temperature_correction() {
        let v = iso(2.0, 0.3, 0.5, 1.0);
        let q0 = v.mass_flow(P_S, 1.0e5, T_REF);
        let q1 = v.mass_flow(P_S, 1.0e5, 4.0 * T_REF);
        assert!(rel(q1, 0.5 * q0) < 1e-12);
        assert!(rel(v.temperature_factor(T_REF), RHO_REF) < 1e-15);
    }

    #[test]
    fn iso_out_of_range_and_nan() {
        let v = iso(2.0, 0.3, 0.5, 0.99);
        let n = f64::NAN;
        assert!(v.mass_flow(n, 1e5, 293.0).is_nan());
        assert!(v.mass_flow(6e5, n, 293.0).is_nan());
        assert!(v.mass_flow(6e5, 1e5, n).is_nan());
        assert!(v.mass_flow_bidir(n, 1e5, 293.0).is_nan());
        assert!(v.mass_flow_bidir(1e5, n, 293.0).is_nan());
        assert!(v.mass_flow_with_conductance(n, 6e5, 1e5, 293.0).is_nan());
        assert!(v.flow_per_conductance(6e5, 1e5, n).is_nan());
        assert!(v.flow_function(n).is_nan());
        // p_up <= 0: no flow in either direction.
        assert_eq!(v.mass_flow(0.0, -1e5, 293.0), 0.0);
        assert_eq!(v.mass_flow_bidir(-2e5, -1e5, 293.0), 0.0);
        // negative downstream pressure = vacuum = choked.
        assert_eq!(v.mass_flow(6e5, -3e5, 293.0), v.mass_flow(6e5, 0.0, 293.0));
        // temperature floor.
        let q_min = v.mass_flow(6e5, 1e5, T_MIN);
        assert_eq!(v.mass_flow(6e5, 1e5, 0.0), q_min);
        assert_eq!(v.mass_flow(6e5, 1e5, -50.0), q_min);
        assert!(q_min.is_finite());
        assert_eq!(v.mass_flow(6e5, 1e5, f64::INFINITY), 0.0);
        // negative conductance = closed.
        assert_eq!(v.mass_flow_with_conductance(-1e-8, 6e5, 1e5, 293.0), 0.0);
        // flow function saturates outside [0, 1].
        assert_eq!(v.flow_function(-3.0), 1.0);
        assert_eq!(v.flow_function(1.5), 0.0);
        assert_eq!(v.flow_function(f64::INFINITY), 0.0);
        assert_eq!(v.flow_function(f64::NEG_INFINITY), 1.0);
    }

    #[test]
    fn iso_flow_per_conductance_scales_linearly() {
        let v = iso(2.0, 0.3, 0.5, 0.99);
        for &(p1, p2) in &[(6e5, 1e5), (3e5, 5e5), (2e5, 1.999e5)] {
            let g = v.flow_per_conductance(p1, p2, 310.0);
            assert!(rel(v.mass_flow_bidir(p1, p2, 310.0), 2.0 * L_PER_S_BAR * g) < 1e-15);
            let c = 0.7 * L_PER_S_BAR;
            assert!(rel(v.mass_flow_with_conductance(c, p1, p2, 310.0), c * g) < 1e-15);
        }
    }

    #[test]
    fn iso_f32_agrees_with_f64() {
        for (b, m, l) in configs() {
            let v32 = Iso6358::<f32>::new(
                Iso6358Config::with_conductance_l_per_s_bar(2.0f32, b as f32)
                    .with_exponent(m as f32)
                    .with_laminar_ratio(l as f32),
            )
            .unwrap();
            // Compare with the f64 law at the f32 inputs and f32 parameters.
            let v64b = Iso6358::<f64>::new(Iso6358Config {
                conductance: v32.config().conductance as f64,
                b: b as f32 as f64,
                m: m as f32 as f64,
                laminar_ratio: l as f32 as f64,
                t_ref: T_REF as f32 as f64,
                rho_ref: RHO_REF as f32 as f64,
            })
            .unwrap();
            let mut worst = 0.0f64;
            for i in 0..=60 {
                for j in 0..=200 {
                    let p_up = 1.0e5 + 1.0e4 * i as f64;
                    let r = j as f64 / 200.0 * 0.99999;
                    let (pu, pd, t) = (p_up as f32, (p_up * r) as f32, 250.0f32 + i as f32);
                    let q32 = v32.mass_flow(pu, pd, t) as f64;
                    let q64 = v64b.mass_flow(pu as f64, pd as f64, t as f64);
                    worst = worst.max(rel(q32, q64));
                    let g32 = v32.mass_flow_bidir(pd, pu, t) as f64;
                    let g64 = v64b.mass_flow_bidir(pd as f64, pu as f64, t as f64);
                    worst = worst.max(rel(g32, g64));
                }
            }
            assert!(worst < 1e-5, "{b} {m} {l}: {worst}");
        }
    }

    #[test]
    fn iso_config_validation_names_fields() {
        let ok = Iso6358Config::with_conductance(1e-8f64, 0.3).with_laminar_ratio(0.99);
        assert!(Iso6358::new(ok).is_ok());
        let e = |c: Iso6358Config<f64>| Iso6358::new(c).unwrap_err();
        let nf = |f| ConfigError::new(f, ErrorKind::NotFinite);
        assert_eq!(
            e(Iso6358Config {
                conductance: 0.0,
                ..ok
            }),
            ConfigError::new("conductance", ErrorKind::NotPositive)
        );
        assert_eq!(
            e(Iso6358Config {
                conductance: f64::NAN,
                ..ok
            }),
            nf("conductance")
        );
        for b in [0.0, 1.0, -0.1, 1.2] {
            assert_eq!(
                e(Iso6358Config { b, ..ok }),
                ConfigError::new("b", ErrorKind::OutOfRange)
            );
        }
        assert_eq!(
            e(Iso6358Config {
                b: f64::INFINITY,
                ..ok
            }),
            nf("b")
        );
        assert_eq!(
            e(Iso6358Config { m: 0.0, ..ok }),
            ConfigError::new("m", ErrorKind::NotPositive)
        );
        for l in [0.3, 0.2, 1.0001] {
            assert_eq!(
                e(Iso6358Config {
                    laminar_ratio: l,
                    ..ok
                }),
                ConfigError::new("laminar_ratio", ErrorKind::OutOfRange)
            );
        }
        assert_eq!(
            e(Iso6358Config {
                laminar_ratio: f64::NAN,
                ..ok
            }),
            nf("laminar_ratio")
        );
        assert!(Iso6358::new(Iso6358Config {
            laminar_ratio: 1.0,
            ..ok
        })
        .is_ok());
        assert_eq!(
            e(Iso6358Config { t_ref: -1.0, ..ok }),
            ConfigError::new("t_ref", ErrorKind::NotPositive)
        );
        assert_eq!(
            e(Iso6358Config { rho_ref: 0.0, ..ok }),
            ConfigError::new("rho_ref", ErrorKind::NotPositive)
        );
    }

    // --- orifice -----------------------------------------------------------

    fn orifice(b: f64, lambda: f64) -> Orifice<f64> {
        Orifice::new(OrificeConfig::air(2.0e-6, 0.7, b).with_lambda(lambda)).unwrap()
    }

    /// Seed 000 eq. 5-6 written out, with C_t from the continuity condition.
    fn orifice_ref(b: f64, lambda: f64, p_up: f64, p_down: f64, t: f64) -> f64 {
        let (g, r_gas) = (1.4f64, 287.0f64);
        let c_sonic = (g / r_gas * (2.0 / (g + 1.0)).powf((g + 1.0) / (g - 1.0))).sqrt();
        let c2 = (2.0 * g / (r_gas * (g - 1.0))).sqrt();
        let c_t = c_sonic / c2;
        let sub = |r: f64| c_t * c2 * (1.0 - ((r - b) / (1.0 - b)).powi(2)).sqrt();
        let r = p_down / p_up;
        let c_m = if r <= b {
            c_sonic
        } else if r <= lambda {
            sub(r)
        } else if r < 1.0 {
            sub(lambda) * (1.0 - r) / (1.0 - lambda)
        } else {
            0.0
        };
        2.0e-6 * 0.7 * c_m * p_up / t.sqrt()
    }

    #[test]
    fn orifice_reference_values_and_c_t() {
        for &(b, lambda) in &[(0.3, 1.0), (0.3, 0.95), (0.45, 0.99)] {
            let o = orifice(b, lambda);
            // C_t for air is sqrt(0.2 (2/2.4)^6) = 0.258804...
            assert!(rel(o.c_t(), (0.2f64 * (2.0f64 / 2.4).powi(6)).sqrt()) < 1e-14);
            assert!(rel(o.sonic_parameter(), 0.0404184) < 1e-6);
            for &(pu, pd, t) in &[
                (6e5, 1e5, 293.15),
                (6e5, 3.5e5, 300.0),
                (5e5, 4.9e5, 293.15),
                (5e5, 4.99e5, 280.0),
            ] {
                let q = o.mass_flow(pu, pd, t);
                let q_ref = orifice_ref(b, lambda, pu, pd, t);
                assert!(rel(q, q_ref) < 1e-12, "{b} {lambda} {pu} {pd}: {q} {q_ref}");
            }
        }
    }

    #[test]
    fn orifice_continuity_monotonicity_symmetry_choking() {
        for &(b, lambda) in &[(0.3, 1.0), (0.3, 0.95), (0.45, 0.99)] {
            let o = orifice(b, lambda);
            let eps = 1e-13;
            let (lo, hi) = (
                o.flow_parameter(b * (1.0 - eps)),
                o.flow_parameter(b * (1.0 + eps)),
            );
            assert!(rel(lo, hi) < 1e-9);
            if lambda < 1.0 {
                let (lo, hi) = (
                    o.flow_parameter(lambda * (1.0 - eps)),
                    o.flow_parameter(lambda * (1.0 + eps)),
                );
                assert!(rel(lo, hi) < 1e-9, "{lo} {hi}");
            }
            let mut last = f64::INFINITY;
            for i in 0..=5000 {
                let c = o.flow_parameter(i as f64 / 5000.0);
                assert!(c <= last);
                last = c;
            }
            assert_eq!(last, 0.0);
            let mut last = -1.0;
            for i in 0..2000 {
                let q = o.mass_flow(1.0e5 + 300.0 * i as f64, 1.2e5, 293.15);
                assert!(q >= last);
                last = q;
            }
            let q0 = o.mass_flow(6e5, 0.0, 293.15);
            for i in 0..=50 {
                assert_eq!(o.mass_flow(6e5, 6e5 * b * i as f64 / 50.0, 293.15), q0);
            }
            for &(p1, p2) in &[(6e5, 1e5), (2e5, 1.99e5)] {
                assert_eq!(
                    o.mass_flow_bidir(p1, p2, 293.0),
                    -o.mass_flow_bidir(p2, p1, 293.0)
                );
                assert_eq!(o.mass_flow_bidir(p1, p1, 293.0), 0.0);
            }
        }
    }

    #[test]
    fn orifice_equals_iso6358_with_equivalent_conductance() {
        for &(b, lambda) in &[(0.3, 1.0), (0.4, 0.97)] {
            let o = orifice(b, lambda);
            let c = o.equivalent_conductance(RHO_REF, T_REF);
            let v = Iso6358::new(Iso6358Config::with_conductance(c, b).with_laminar_ratio(lambda))
                .unwrap();
            for i in 0..=100 {
                let pd = 6e5 * i as f64 / 100.0;
                let (qo, qi) = (o.mass_flow(6e5, pd, 320.0), v.mass_flow(6e5, pd, 320.0));
                assert!(
                    rel(qo, qi) < 1e-12 || (qo == 0.0 && qi == 0.0),
                    "{pd}: {qo} {qi}"
                );
            }
        }
    }

    #[test]
    fn orifice_area_variant_nan_and_validation() {
        let o = orifice(0.3, 0.95);
        let q = o.mass_flow_bidir(6e5, 2e5, 293.0);
        assert!(rel(o.mass_flow_with_area(1.0e-6, 6e5, 2e5, 293.0), 0.5 * q) < 1e-15);
        assert_eq!(o.mass_flow_with_area(-1.0, 6e5, 2e5, 293.0), 0.0);
        assert!(o.mass_flow_with_area(f64::NAN, 6e5, 2e5, 293.0).is_nan());
        assert!(o.mass_flow(f64::NAN, 1e5, 293.0).is_nan());
        assert!(o.mass_flow_bidir(6e5, 1e5, f64::NAN).is_nan());
        assert!(o.flow_parameter(f64::NAN).is_nan());
        assert_eq!(o.mass_flow(-1.0, -2.0, 293.0), 0.0);
        assert_eq!(o.mass_flow(6e5, 1e5, -4.0), o.mass_flow(6e5, 1e5, T_MIN));
        let ok = OrificeConfig::air(1e-6f64, 0.8, 0.3).with_lambda(0.9);
        let e = |c: OrificeConfig<f64>| Orifice::new(c).unwrap_err();
        assert_eq!(e(OrificeConfig { a_e: -1.0, ..ok }).field, "a_e");
        assert_eq!(e(OrificeConfig { c_q: 0.0, ..ok }).field, "c_q");
        assert_eq!(e(OrificeConfig { b: 1.0, ..ok }).field, "b");
        assert_eq!(
            e(OrificeConfig { lambda: 0.3, ..ok }),
            ConfigError::new("lambda", ErrorKind::OutOfRange)
        );
        assert_eq!(
            e(OrificeConfig { gamma: 1.0, ..ok }),
            ConfigError::new("gamma", ErrorKind::OutOfRange)
        );
        assert_eq!(
            e(OrificeConfig {
                r_gas: f64::NAN,
                ..ok
            })
            .field,
            "r_gas"
        );
    }

    #[test]
    fn orifice_f32_agrees_with_f64() {
        let o32 =
            Orifice::<f32>::new(OrificeConfig::air(2.0e-6, 0.7, 0.3).with_lambda(0.99)).unwrap();
        let c = o32.config();
        let o64 = Orifice::<f64>::new(OrificeConfig {
            a_e: c.a_e as f64,
            c_q: c.c_q as f64,
            b: c.b as f64,
            lambda: c.lambda as f64,
            gamma: c.gamma as f64,
            r_gas: c.r_gas as f64,
        })
        .unwrap();
        let mut worst = 0.0f64;
        for i in 0..=50 {
            for j in 0..=200 {
                let pu = (1.0e5 + 1.0e4 * i as f64) as f32;
                let pd = (pu as f64 * j as f64 / 200.0 * 0.99999) as f32;
                let q32 = o32.mass_flow(pu, pd, 293.15) as f64;
                let q64 = o64.mass_flow(pu as f64, pd as f64, 293.15f32 as f64);
                worst = worst.max(rel(q32, q64));
            }
        }
        assert!(worst < 1e-5, "{worst}");
    }

    // --- isentropic (seed 002) --------------------------------------------

    fn seed002() -> Isentropic<f64> {
        Isentropic::new(IsentropicConfig::seed_002(2.0e-3)).unwrap()
    }

    #[test]
    fn isentropic_equals_one_at_c_r_erratum() {
        let s = seed002();
        let k = 1.4f64;
        let cr = 0.528f64;
        // The corrected exponent 2/k gives ~1 at C_r with the printed constants;
        // the printed 1/k gives 2.11.
        let fixed = 3.864 * (cr.powf(2.0 / k) - cr.powf((k + 1.0) / k)).sqrt();
        let typo = 3.864 * (cr.powf(1.0 / k) - cr.powf((k + 1.0) / k)).sqrt();
        assert!((fixed - 1.0).abs() < 2e-5, "{fixed}");
        assert!((typo - 2.113).abs() < 1e-3, "{typo}");
        assert!((s.subsonic_raw(1.0 - cr) - fixed).abs() < 1e-12);
        assert_eq!(s.flow_function(cr), 1.0);
        // Exact constants: the branch is 1 at the critical ratio to 1e-12.
        let e = Isentropic::new(IsentropicConfig::seed_002(2.0e-3).with_exact_constants()).unwrap();
        let c = e.config();
        assert!(rel(c.c_r, 0.528282) < 1e-6 && rel(c.c_k, 3.863925) < 1e-6);
        assert!((e.subsonic_raw(1.0 - c.c_r) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn isentropic_reference_values() {
        let s = seed002();
        let k = 1.4f64;
        let c0 = (k / 287.0 * (2.0f64 / 2.4).powf(2.4 / 0.4)).sqrt();
        let f = |r: f64| {
            if r <= 0.528 {
                1.0
            } else if r < 1.0 {
                (3.864 * (r.powf(2.0 / k) - r.powf((k + 1.0) / k)).sqrt()).min(1.0)
            } else {
                0.0
            }
        };
        for &(x, pu, pd, t) in &[
            (1e-4, 6e5, 1e5, 293.0),
            (5e-4, 6e5, 4e5, 293.0),
            (2e-4, 5e5, 4.95e5, 300.0),
            (1e-3, 2e5, 1.05e5, 293.0),
        ] {
            let q = s.mass_flow(x, pu, pd, t);
            let q_ref = 0.8 * c0 * 2.0e-3 * x * pu * f(pd / pu) / t.sqrt();
            assert!(rel(q, q_ref) < 1e-12, "{x} {pu} {pd}: {q} {q_ref}");
        }
    }

    #[test]
    fn isentropic_continuity_monotone_symmetry_choking() {
        for s in [
            seed002(),
            Isentropic::new(IsentropicConfig::seed_002(2.0e-3).with_exact_constants()).unwrap(),
        ] {
            let cr = s.config().c_r;
            let eps = 1e-13;
            let (lo, hi) = (
                s.flow_function(cr * (1.0 - eps)),
                s.flow_function(cr * (1.0 + eps)),
            );
            assert!(rel(lo, hi) < 1e-9, "{lo} {hi}");
            let mut last = f64::INFINITY;
            for i in 0..=20_000 {
                let f = s.flow_function(i as f64 / 20_000.0);
                assert!(f <= last && (0.0..=1.0).contains(&f));
                last = f;
            }
            let mut last = -1.0;
            for i in 0..2000 {
                let q = s.mass_flow(1e-4, 1.0e5 + 300.0 * i as f64, 1.2e5, 293.0);
                assert!(q >= last);
                last = q;
            }
            let q0 = s.mass_flow(1e-4, 5e5, 0.0, 293.0);
            for i in 0..=50 {
                assert_eq!(
                    s.mass_flow(1e-4, 5e5, 5e5 * cr * i as f64 / 50.0, 293.0),
                    q0
                );
            }
            for &(p1, p2) in &[(6e5, 1e5), (2e5, 1.99e5)] {
                assert_eq!(
                    s.mass_flow_bidir(1e-4, p1, p2, 293.0),
                    -s.mass_flow_bidir(1e-4, p2, p1, 293.0)
                );
                assert_eq!(s.mass_flow_bidir(1e-4, p1, p1, 293.0), 0.0);
            }
        }
    }

    #[test]
    fn isentropic_nan_out_of_range_validation() {
        let s = seed002();
        assert!(s.mass_flow(f64::NAN, 6e5, 1e5, 293.0).is_nan());
        assert!(s.mass_flow(1e-4, f64::NAN, 1e5, 293.0).is_nan());
        assert!(s.mass_flow_bidir(1e-4, 6e5, 1e5, f64::NAN).is_nan());
        assert!(s.flow_function(f64::NAN).is_nan());
        assert_eq!(s.mass_flow(-1e-4, 6e5, 1e5, 293.0), 0.0);
        assert_eq!(s.mass_flow(1e-4, -6e5, -7e5, 293.0), 0.0);
        assert_eq!(
            s.mass_flow(1e-4, 6e5, -1.0, 293.0),
            s.mass_flow(1e-4, 6e5, 0.0, 293.0)
        );
        let ok = IsentropicConfig::seed_002(1e-3f64);
        let e = |c: IsentropicConfig<f64>| Isentropic::new(c).unwrap_err().field;
        assert_eq!(e(IsentropicConfig { c_d: 0.0, ..ok }), "c_d");
        assert_eq!(e(IsentropicConfig { c_0: -1.0, ..ok }), "c_0");
        assert_eq!(e(IsentropicConfig { w: f64::NAN, ..ok }), "w");
        assert_eq!(e(IsentropicConfig { k: 0.9, ..ok }), "k");
        assert_eq!(e(IsentropicConfig { c_r: 1.0, ..ok }), "c_r");
        assert_eq!(e(IsentropicConfig { c_k: 0.0, ..ok }), "c_k");
    }

    #[test]
    fn isentropic_f32_agrees_with_f64() {
        let s32 = Isentropic::<f32>::new(IsentropicConfig::seed_002(2.0e-3)).unwrap();
        let c = s32.config();
        let s64 = Isentropic::<f64>::new(IsentropicConfig {
            c_d: c.c_d as f64,
            c_0: c.c_0 as f64,
            w: c.w as f64,
            k: c.k as f64,
            c_r: c.c_r as f64,
            c_k: c.c_k as f64,
        })
        .unwrap();
        let mut worst = 0.0f64;
        for i in 0..=50 {
            for j in 0..=200 {
                let pu = (1.0e5 + 1.0e4 * i as f64) as f32;
                let pd = (pu as f64 * j as f64 / 200.0 * 0.99999) as f32;
                let q32 = s32.mass_flow(1e-4, pu, pd, 293.15) as f64;
                let q64 = s64.mass_flow(1e-4f32 as f64, pu as f64, pd as f64, 293.15f32 as f64);
                worst = worst.max(rel(q32, q64));
            }
        }
        assert!(worst < 1e-5, "{worst}");
    }

    // --- property tests ----------------------------------------------------

    fn p_range() -> impl Strategy<Value = f64> {
        prop_oneof![-1.0e6..1.0e7f64, 0.0..2.0e6f64, Just(0.0), Just(1.0e5)]
    }

    proptest! {
        #[test]
        fn prop_iso_finite_bounded_antisymmetric(
            p1 in p_range(), p2 in p_range(), t in -100.0..2000.0f64,
            b in 0.05..0.95f64, m in 0.1..2.0f64, lf in 0.0..1.0f64, c in -1e-7..1e-7f64,
        ) {
            let l = if lf < 0.2 { 1.0 } else { b + (1.0 - b) * (0.05 + 0.9 * lf) };
            let v = Iso6358::new(Iso6358Config::with_conductance(1e-8, b)
                .with_exponent(m).with_laminar_ratio(l)).unwrap();
            let q = v.mass_flow_bidir(p1, p2, t);
            prop_assert!(q.is_finite());
            prop_assert_eq!(q, -v.mass_flow_bidir(p2, p1, t));
            prop_assert!(v.mass_flow(p1, p2, t) >= 0.0);
            prop_assert!(v.mass_flow_with_conductance(c, p1, p2, t).is_finite());
            let f = v.flow_function(p2 / p1);
            prop_assert!(f.is_nan() == (p1 == 0.0 && p2 == 0.0));
            if !f.is_nan() { prop_assert!((0.0..=1.0).contains(&f)); }
            // f32 path: finite too.
            let v32 = Iso6358::new(Iso6358Config::with_conductance(1e-8f32, b as f32)
                .with_exponent(m as f32).with_laminar_ratio(l as f32));
            if let Ok(v32) = v32 {
                prop_assert!(v32.mass_flow_bidir(p1 as f32, p2 as f32, t as f32).is_finite());
            }
        }

        #[test]
        fn prop_orifice_and_isentropic_finite(
            p1 in p_range(), p2 in p_range(), t in -100.0..2000.0f64,
            x in -1e-3..1e-3f64, a in -1e-5..1e-5f64,
        ) {
            let o = Orifice::new(OrificeConfig::air(1e-6, 0.8, 0.35).with_lambda(0.98)).unwrap();
            prop_assert!(o.mass_flow_bidir(p1, p2, t).is_finite());
            prop_assert!(o.mass_flow_with_area(a, p1, p2, t).is_finite());
            prop_assert!(o.mass_flow(p1, p2, t) >= 0.0);
            let s = seed002();
            let q = s.mass_flow_bidir(x, p1, p2, t);
            prop_assert!(q.is_finite());
            prop_assert_eq!(q, -s.mass_flow_bidir(x, p2, p1, t));
            let s32 = Isentropic::new(IsentropicConfig::seed_002(2e-3f32)).unwrap();
            prop_assert!(s32.mass_flow_bidir(x as f32, p1 as f32, p2 as f32, t as f32).is_finite());
            let o32 = Orifice::new(OrificeConfig::air(1e-6f32, 0.8, 0.35)).unwrap();
            prop_assert!(o32.mass_flow_bidir(p1 as f32, p2 as f32, t as f32).is_finite());
        }
    }
}
