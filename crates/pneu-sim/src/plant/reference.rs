//! The reference-cylinder benchmark model (docs/reference-cylinder.md, "The
//! reference-cylinder benchmark model"), exactly, for comparing speed with
//! other tools (scipy, numba) on identical work.
//!
//! State `[x, v, p_a, p_b]` (m, m/s, Pa abs, Pa abs), command `u` in [-1, 1]:
//!
//! - valve: conductance `C = c |u|` with `c = 1e-8 m^3/(s Pa)`; `u >= 0`
//!   connects supply -> a and b -> exhaust, `u < 0` supply -> b and
//!   a -> exhaust; each connection meters by ISO 6358 with b = 0.3, subsonic
//!   exponent 0.5 and no laminar region ([`Iso6358`]):
//!   `q = C rho0 sqrt(T0/T) p_up` for `p_down/p_up <= b`, times
//!   `sqrt(1 - ((r - b)/(1 - b))^2)` above, with rho0 = 1.185 kg/m^3,
//!   T = T0 = 293.15 K;
//! - chambers ([`Polytropic`]): `dp_a/dt = (R T / V_a)(1.4 q_a,in -
//!   q_a,out) - 1.2 p_a A v / V_a`, `dp_b/dt = (R T / V_b)(1.4 q_b,in -
//!   q_b,out) + 1.2 p_b A v / V_b`, R = 287 J/(kg K), `V_a = V0 + A x`,
//!   `V_b = V0 + A (L - x)` (not clamped: the formula as written),
//!   A = 4.91e-4 m^2, L = 0.2 m, V0 = 1e-5 m^3;
//! - motion: `M v' = A (p_a - p_b) - F_f(v) + F_stop(x)`, M = 1 kg,
//!   `F_f = (20 + 10 exp(-(v/0.01)^2)) tanh(v/1e-3) + 50 v` ([`Stribeck`],
//!   see [`ReferenceCylinder::friction_force`]),
//!   `F_stop = -k x` for `x < 0`, `-k (x - L)` for `x > L`, k = 1e6 N/m;
//! - supply 6.0e5 Pa abs, exhaust 1.013e5 Pa abs (absolute, as the benchmark
//!   gives them).
//!
//! Where the benchmark is silent: the flow through a connection is signed
//! (bidirectional ISO 6358, as in pneu-core); a connection whose downstream
//! pressure exceeds its upstream one flows backwards and counts as an
//! outflow (`q_a,out`) of the chamber it would have filled (or an inflow of
//! the one it would have emptied). In the benchmark run this never happens
//! (checked by the tests), so the benchmark's numbers do not depend on it.
//!
//! The benchmark run (scenario `reference-cylinder`): PD `u = clamp(100
//! (x_ref - x) - 2 v, -1, 1)` at 1 kHz, held between ticks, `x_ref = 0.1 +
//! 0.05 sin(2 pi t)`, RK4 with h = 1e-4 s (10 substeps), start `x = 0.1, v =
//! 0, p_a = p_b = 3e5`, 1 s. Tick `k` (t_k = k / 1000 s, k = 0..999) computes
//! `e_k = x_ref(t_k) - x(t_k)` and u from the state at t_k, then integrates
//! to t_(k+1); the RMS tracking error is `sqrt(sum e_k^2 / 1000)`, the final
//! state the one at t = 1 s. Measured with this code, and reproduced to
//! 7.9e-15 (relative) by the independent plain-Python RK4 of
//! `benches/peers/reference_cylinder.py` (`--check-plain`, a step of
//! `scripts/test.sh`):
//!
//! | quantity | value |
//! |---|---|
//! | x(1 s) | 0.09170096255687547 m |
//! | v(1 s) | 0.34336406512824835 m/s |
//! | p_a(1 s) | 534072.9904551215 Pa |
//! | p_b(1 s) | 450581.57938029035 Pa |
//! | RMS tracking error | 0.0055662530319584 m |

use crate::config::{check_closed, check_pos_max, check_range};
use crate::error::SimConfigError;
use crate::plant::cylinder::{ChamberParams, InitialState, StribeckParams};
use crate::plant::{command, non_positive_pressure, OutsideDomain, PlantModel};
use crate::rk4::{Diverged, Rk4, System};
use pneu_core::chamber::{over_volume, Polytropic, PolytropicConfig};
use pneu_core::flow::{Iso6358, Iso6358Config};
use pneu_core::friction::Stribeck;
use pneu_core::num::clamp_or;
use serde::{Deserialize, Serialize};

/// State index: position \[m\].
pub const X: usize = 0;
/// State index: velocity [m/s].
pub const V: usize = 1;
/// State index: chamber a pressure [Pa abs].
pub const PA: usize = 2;
/// State index: chamber b pressure [Pa abs].
pub const PB: usize = 3;
/// State size.
pub const STATES: usize = 4;

const NAMES: [&str; STATES] = ["x", "v", "p_a", "p_b"];

/// The benchmark model's parameters, as a `[plant]` section with `kind =
/// "reference_cylinder"`. [`ReferenceCylinderConfig::design`] gives
/// The benchmark's values; every key is required in a file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceCylinderConfig {
    /// Gas constant R [J/(kg K)], in (0, 1e4].
    pub gas_constant: f64,
    /// Gas temperature T \[K\], in [200, 400].
    pub temperature: f64,
    /// ISO 6358 reference temperature T0 \[K\], in [200, 400].
    pub t_ref: f64,
    /// ISO 6358 reference density rho0 [kg/m^3], in (0, 10].
    pub rho_ref: f64,
    /// Supply pressure [Pa abs], in (p_exhaust, 2e6] (fault target
    /// `supply`).
    pub p_s: f64,
    /// Exhaust pressure [Pa abs], in (0, 2e5].
    pub p_exhaust: f64,
    /// Valve conductance at |u| = 1 [m^3/(s Pa)], in (0, 1e-6].
    pub conductance: f64,
    /// Critical pressure ratio b, in (0, 1).
    pub b: f64,
    /// Subsonic exponent, in (0, 1].
    pub m: f64,
    /// Piston area A [m^2], in (0, 0.1].
    pub area: f64,
    /// Stroke L \[m\], in (0, 10].
    pub stroke: f64,
    /// Dead volume V0 per side [m^3], in (0, 1].
    pub dead_volume: f64,
    /// Moving mass M \[kg\], in (0, 1000].
    pub mass: f64,
    /// End-stop spring stiffness k outside [0, L] [N/m], in (0, 1e9].
    pub end_stop_stiffness: f64,
    /// Chamber coefficients (1.4, 1.0, 1.2 in the benchmark).
    pub chamber: ChamberParams,
    /// Friction (20, 30, 0.01, 1e-3, 50 in the benchmark).
    pub friction: StribeckParams,
    /// Initial state (0.1 m, 0, 3e5 Pa, 3e5 Pa in the benchmark).
    pub initial: InitialState,
}

impl ReferenceCylinderConfig {
    /// The benchmark's values.
    pub fn design() -> Self {
        Self {
            gas_constant: 287.0,
            temperature: 293.15,
            t_ref: 293.15,
            rho_ref: 1.185,
            p_s: 6.0e5,
            p_exhaust: 1.013e5,
            conductance: 1.0e-8,
            b: 0.3,
            m: 0.5,
            area: 4.91e-4,
            stroke: 0.2,
            dead_volume: 1.0e-5,
            mass: 1.0,
            end_stop_stiffness: 1.0e6,
            chamber: ChamberParams::SYNC_PAPER,
            friction: StribeckParams {
                f_d: 20.0,
                f_s: 30.0,
                v_s: 0.01,
                eta: 1.0e-3,
                f_v: 50.0,
            },
            initial: InitialState {
                x: 0.1,
                v: 0.0,
                p_a: 3.0e5,
                p_b: 3.0e5,
            },
        }
    }

    /// Checks every key (names relative to `[plant]`) with the ranges in
    /// the field docs; the initial pressures must lie in
    /// `[p_exhaust, p_s]` and the position in `[0, L]`.
    pub fn validate(&self) -> Result<(), SimConfigError> {
        check_pos_max("gas_constant", self.gas_constant, 1e4)?;
        check_closed("temperature", self.temperature, 200.0, 400.0)?;
        check_closed("t_ref", self.t_ref, 200.0, 400.0)?;
        check_pos_max("rho_ref", self.rho_ref, 10.0)?;
        let pe = check_pos_max("p_exhaust", self.p_exhaust, 2e5)?;
        let ps = check_range("p_s", self.p_s, pe, false, 2e6, true)?;
        check_pos_max("conductance", self.conductance, 1e-6)?;
        check_range("b", self.b, 0.0, false, 1.0, false)?;
        check_pos_max("m", self.m, 1.0)?;
        check_pos_max("area", self.area, 0.1)?;
        let l = check_pos_max("stroke", self.stroke, 10.0)?;
        check_pos_max("dead_volume", self.dead_volume, 1.0)?;
        check_pos_max("mass", self.mass, 1000.0)?;
        check_pos_max("end_stop_stiffness", self.end_stop_stiffness, 1e9)?;
        self.chamber.validate().map_err(|e| e.prefixed("chamber"))?;
        self.friction
            .validate()
            .map_err(|e| e.prefixed("friction"))?;
        let i = &self.initial;
        let pre = |e: SimConfigError| e.prefixed("initial");
        check_closed("x", i.x, 0.0, l).map_err(pre)?;
        check_closed("v", i.v, -100.0, 100.0).map_err(pre)?;
        check_closed("p_a", i.p_a, pe, ps).map_err(pre)?;
        check_closed("p_b", i.p_b, pe, ps).map_err(pre)?;
        Ok(())
    }
}

/// The input held over a control period: the command clamped to [-1, 1]
/// (NaN: 0, valve closed), its conductance `c |u|` and the flow scale
/// derived from it, computed once per period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceInput {
    /// Clamped command.
    pub u: f64,
    /// Conductance of the open connections [m^3/(s Pa)].
    pub conductance: f64,
    /// `conductance * rho0 sqrt(T0 / T)` [kg/(s Pa)]: the flow per unit of
    /// upstream pressure when choked.
    pub flow_scale: f64,
}

/// The benchmark model (module doc).
#[derive(Debug, Clone, Copy)]
pub struct ReferenceCylinder {
    config: ReferenceCylinderConfig,
    iso: Iso6358<f64>,
    friction: Stribeck<f64>,
    supply: f64,
    /// `1 / (1 - b)`.
    inv_one_minus_b: f64,
    /// `1 / v_s`, `1 / eta`, `F_s - F_d` of the friction.
    inv_v_s: f64,
    inv_eta: f64,
    stribeck_excess: f64,
    stribeck_cutoff: f64,
    /// Exponent 0.5, no laminar region: the division-free form applies.
    ellipse_fast: bool,
    /// `R T alpha_in`, `R T alpha_out`, `alpha` and the volume guard of
    /// the chamber law, as [`Polytropic::pressure_rate`] computes them (the
    /// same products), for [`ReferenceCylinder::pressure_rates`].
    rt_in: f64,
    rt_out: f64,
    /// `-(R T alpha_out)`.
    neg_rt_out: f64,
    alpha: f64,
    min_volume: f64,
    /// `1 / M` when `M` is a power of two whose reciprocal is a normal
    /// number: then `F / M` and `F * (1 / M)` round the same exact value
    /// and are equal bit for bit (the benchmark's M = 1 kg), and the
    /// acceleration takes a product instead of a division.
    inv_mass_exact: Option<f64>,
}

/// See [`ReferenceCylinder::stribeck_cutoff`].
fn stribeck_cutoff(f_d: f64, f_s: f64) -> f64 {
    let excess = f_s - f_d;
    if excess <= 0.0 {
        0.0
    } else if f_d <= 0.0 {
        f64::INFINITY
    } else {
        (excess / f_d).ln() + 54.0 * core::f64::consts::LN_2 + 1.0
    }
}

/// `x` if positive or NaN, else 0.
/// `tanh(z)`, without the libm call where the result is exactly +-1: for
/// |z| >= 22, `1 - tanh(z) = 2 exp(-2z) / (1 + exp(-2z)) < 1.6e-19`, below
/// half an ulp of 1 (`2^-54 = 5.6e-17`), so the correctly rounded value is
/// +-1, which is also what glibc's `tanh` returns there (its own cut at 22).
/// Bit for bit equal to `z.tanh()` for every `z` (NaN included: it fails
/// both comparisons and goes to `tanh`).
#[inline(always)]
fn saturating_tanh(z: f64) -> f64 {
    if z >= 22.0 {
        1.0
    } else if z <= -22.0 {
        -1.0
    } else {
        z.tanh()
    }
}

/// `1 / m` if `m` is a power of two with a normal reciprocal (then `f / m
/// == f * (1 / m)` bit for bit for every `f`: both round `f 2^-k` once),
/// else `None`.
fn exact_reciprocal(m: f64) -> Option<f64> {
    let r = 1.0 / m;
    let power_of_two = m.is_normal() && m.to_bits() & ((1u64 << 52) - 1) == 0;
    (power_of_two && r.is_normal()).then_some(r)
}

#[inline]
fn pos(x: f64) -> f64 {
    if x > 0.0 || x.is_nan() {
        x
    } else {
        0.0
    }
}

/// The polytropic chamber law of `config`: its heat-transfer exponents, gas
/// constant and temperature, the rest from `richer_hurmuzlu`.
fn chamber_config(config: &ReferenceCylinderConfig) -> PolytropicConfig<f64> {
    PolytropicConfig {
        alpha_in: config.chamber.alpha_in,
        alpha_out: config.chamber.alpha_out,
        alpha: config.chamber.alpha,
        gas_constant: config.gas_constant,
        temperature: config.temperature,
        ..PolytropicConfig::richer_hurmuzlu()
    }
}

impl ReferenceCylinder {
    /// Validates `config` and precomputes the model's constants.
    pub fn new(config: &ReferenceCylinderConfig) -> Result<Self, SimConfigError> {
        config.validate()?;
        let iso = Iso6358::new(Iso6358Config {
            conductance: config.conductance,
            b: config.b,
            m: config.m,
            laminar_ratio: 1.0,
            t_ref: config.t_ref,
            rho_ref: config.rho_ref,
        })?;
        let chamber_config = chamber_config(config);
        // Validated by the chamber law; the rates are evaluated here
        // (`Self::filled_numerator`) with its products.
        Polytropic::new(chamber_config)?;
        // As `Polytropic::new` computes them.
        let rt = chamber_config.gas_constant * chamber_config.temperature;
        Ok(Self {
            config: *config,
            iso,
            friction: Stribeck::new(config.friction.to_core())?,
            supply: config.p_s,
            inv_one_minus_b: 1.0 / (1.0 - config.b),
            inv_v_s: 1.0 / config.friction.v_s,
            inv_eta: 1.0 / config.friction.eta,
            stribeck_excess: config.friction.f_s - config.friction.f_d,
            stribeck_cutoff: stribeck_cutoff(config.friction.f_d, config.friction.f_s),
            ellipse_fast: config.m == 0.5,
            rt_in: rt * chamber_config.alpha_in,
            rt_out: rt * chamber_config.alpha_out,
            neg_rt_out: -(rt * chamber_config.alpha_out),
            alpha: chamber_config.alpha,
            min_volume: chamber_config.min_volume,
            inv_mass_exact: exact_reciprocal(config.mass),
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &ReferenceCylinderConfig {
        &self.config
    }

    /// The configured initial state.
    pub fn initial_state(&self) -> [f64; STATES] {
        let i = &self.config.initial;
        [i.x, i.v, i.p_a, i.p_b]
    }

    /// Sets the supply pressure [Pa abs].
    pub fn set_supply(&mut self, supply_abs: f64) {
        self.supply = supply_abs;
    }

    /// The input for command `u`: clamped to [-1, 1], NaN gives 0.
    pub fn input(&self, u: f64) -> ReferenceInput {
        let u = clamp_or(u, -1.0, 1.0, 0.0);
        let conductance = self.config.conductance * u.abs();
        ReferenceInput {
            u,
            conductance,
            flow_scale: conductance * self.iso.temperature_factor(self.config.temperature),
        }
    }

    /// Signed ISO 6358 mass flow [kg/s] from `p1` to `p2` (back flow when
    /// `p2 > p1`), `k p_up f(p_down / p_up)` with `k = C rho0 sqrt(T0/T)`
    /// computed once per control period ([`ReferenceInput::flow_scale`]).
    /// Zero when the upstream pressure is not positive; NaN propagates.
    #[inline(always)]
    fn flow(&self, k: f64, p1: f64, p2: f64) -> f64 {
        if p1 >= p2 {
            k * self.pressure_term(p1, p2)
        } else if p2 > p1 {
            -(k * self.pressure_term(p2, p1))
        } else {
            f64::NAN // a NaN pressure
        }
    }

    /// `p_up f(p_down / p_up)` [Pa] for `p_up >= p_down`.
    ///
    /// For the benchmark's subsonic exponent 0.5 without a laminar region
    /// this is evaluated without a division: with `D = (p_up - p_down) / (1 -
    /// b)`, `p_up f = p_up` when `D >= p_up` (choked, ratio <= b) and `p_up
    /// sqrt(1 - ((r - b)/(1 - b))^2) = sqrt(D (2 p_up - D))` otherwise (the
    /// same ellipse, multiplied out; the tests check it against
    /// [`Iso6358::flow_function`] to 1e-13). Other exponents use
    /// [`Iso6358::flow_function`] directly.
    #[inline(always)]
    fn pressure_term(&self, up: f64, down: f64) -> f64 {
        if up <= 0.0 {
            return 0.0;
        }
        if self.ellipse_fast {
            let d = (up - down) * self.inv_one_minus_b;
            if d >= up {
                up
            } else {
                (d * (2.0 * up - d)).sqrt()
            }
        } else {
            up * self.iso.flow_function(down / up)
        }
    }

    /// The mass flows `[q_a,in, q_a,out, q_b,in, q_b,out]` [kg/s] at the
    /// chamber pressures for input `u`.
    #[inline(always)]
    pub fn chamber_flows(&self, p_a: f64, p_b: f64, u: &ReferenceInput) -> [f64; 4] {
        let (ps, pe, k) = (self.supply, self.config.p_exhaust, u.flow_scale);
        if u.u >= 0.0 {
            let s_a = self.flow(k, ps, p_a);
            let b_e = self.flow(k, p_b, pe);
            [pos(s_a), pos(-s_a), pos(-b_e), pos(b_e)]
        } else {
            let s_b = self.flow(k, ps, p_b);
            let a_e = self.flow(k, p_a, pe);
            [pos(-a_e), pos(a_e), pos(s_b), pos(-s_b)]
        }
    }

    /// The friction force \[N\] at velocity `v`: [`Stribeck::force`]
    /// (`[F_d + (F_s - F_d) exp(-(v/v_s)^2)] tanh(v/eta) + f_v v`), with the
    /// same operations in the same order, except that the exponential is
    /// not evaluated where `(v/v_s)^2` exceeds [`Self::stribeck_cutoff`]:
    /// there `(F_s - F_d) exp(-(v/v_s)^2)` is below a quarter of an ulp of
    /// `F_d`, so adding it changes nothing in `f64`. The result is bit for
    /// bit that of [`Stribeck::force`] (tested over a dense sweep of
    /// velocities), and the benchmark skips one `exp` per evaluation at
    /// |v| > 0.061 m/s (it was a fifth of the run time), and the `tanh` call
    /// where it is exactly +-1 (`saturating_tanh`). A non-finite `v`
    /// goes to [`Stribeck::force`] itself.
    #[inline(always)]
    pub fn friction_force(&self, v: f64) -> f64 {
        if !v.is_finite() {
            return self.friction.force(v);
        }
        let f = &self.config.friction;
        let r = v * self.inv_v_s;
        let rr = r * r;
        let level = if rr < self.stribeck_cutoff {
            f.f_d + self.stribeck_excess * (-rr).exp()
        } else {
            f.f_d
        };
        let viscous = if f.f_v == 0.0 { 0.0 } else { f.f_v * v };
        level * saturating_tanh(v * self.inv_eta) + viscous
    }

    /// The value of `(v/v_s)^2` above which the Stribeck term is dropped:
    /// `ln((F_s - F_d) / F_d) + 54 ln 2 + 1` (the term is then below
    /// `F_d 2^-54 / e`, less than half an ulp of `F_d`); infinite when `F_d =
    /// 0` (no value can absorb the term), zero when `F_s = F_d` (no term).
    pub fn stribeck_cutoff(&self) -> f64 {
        self.stribeck_cutoff
    }

    /// End-stop force \[N\]: `-k x` below 0, `-k (x - L)` above L, else 0.
    #[inline]
    pub fn end_stop_force(&self, x: f64) -> f64 {
        let k = self.config.end_stop_stiffness;
        if x < 0.0 {
            -k * x
        } else if x > self.config.stroke {
            -k * (x - self.config.stroke)
        } else {
            0.0
        }
    }
}

impl ReferenceCylinder {
    /// `max(V, min_volume)`, NaN kept: the chamber law's volume guard.
    #[inline(always)]
    fn guard_volume(&self, volume: f64) -> f64 {
        if volume.is_nan() || volume >= self.min_volume {
            volume
        } else {
            self.min_volume
        }
    }

    /// The numerator `R T (alpha_in q_in - alpha_out q_out) - alpha p V'` of
    /// [`Polytropic::pressure_rate`] (`apv = alpha p V'`) for a chamber
    /// filled through an edge whose signed flow is `s`: `q_in = pos(s)`,
    /// `q_out = pos(-s)`. For `s > 0` the outflow term is `R T alpha_out *
    /// 0 = +0` (the factor is finite and positive) and `a - (+0) = a`, so
    /// it is left out: the same value, bit for bit, with the sign test off
    /// the chain from `s` to the rate.
    #[inline(always)]
    fn filled_numerator(&self, s: f64, apv: f64) -> f64 {
        if s > 0.0 {
            self.rt_in * s - apv
        } else {
            self.rt_in * pos(s) - self.rt_out * pos(-s) - apv
        }
    }

    /// As [`Self::filled_numerator`] for a chamber emptied through an edge
    /// whose signed flow is `s`: `q_in = pos(-s)`, `q_out = pos(s)`. For `s >
    /// 0` the inflow term is `+0` and `+0 - R T alpha_out s` is `(-R T
    /// alpha_out) s` exactly (negation is exact), one operation less after
    /// the flow; the two differ only in the sign of a zero, where `R T
    /// alpha_out s` underflows to 0 (then `+0 - 0` is `+0` and `-R T
    /// alpha_out * s` is `-0`), which changes the numerator only when
    /// `alpha p V'` is `+0` as well.
    #[inline(always)]
    fn emptied_numerator(&self, s: f64, apv: f64) -> f64 {
        if s > 0.0 {
            self.neg_rt_out * s - apv
        } else {
            self.rt_in * pos(-s) - self.rt_out * pos(s) - apv
        }
    }

    /// The right-hand side for a valve position known at compile time
    /// (`FORWARD`: `u >= 0`, supply -> a and b -> exhaust; else supply -> b
    /// and a -> exhaust): the operations of [`System::derivative`] as
    /// the benchmark writes them ([`Self::chamber_flows`],
    /// [`Polytropic::pressure_rate`], `force / M`), with the same values
    /// bit for bit ([`Self::filled_numerator`], [`exact_reciprocal`]).
    /// [`ReferenceCylinderPlant`] picks the direction once per control
    /// period.
    #[inline(always)]
    fn rhs<const FORWARD: bool>(&self, s: &[f64; STATES], u: &ReferenceInput) -> [f64; STATES] {
        let c = &self.config;
        let (x, v, pa, pb) = (s[X], s[V], s[PA], s[PB]);
        let (ps, pe, k) = (self.supply, c.p_exhaust, u.flow_scale);
        let av = c.area * v;
        let va = self.guard_volume(c.dead_volume + c.area * x);
        let vb = self.guard_volume(c.dead_volume + c.area * (c.stroke - x));
        let apv_a = self.alpha * pa * av;
        let apv_b = self.alpha * pb * -av;
        let (na, nb) = if FORWARD {
            let s_a = self.flow(k, ps, pa);
            let b_e = self.flow(k, pb, pe);
            (
                self.filled_numerator(s_a, apv_a),
                self.emptied_numerator(b_e, apv_b),
            )
        } else {
            let s_b = self.flow(k, ps, pb);
            let a_e = self.flow(k, pa, pe);
            (
                self.emptied_numerator(a_e, apv_a),
                self.filled_numerator(s_b, apv_b),
            )
        };
        let force = c.area * (pa - pb) - self.friction_force(v) + self.end_stop_force(x);
        let accel = match self.inv_mass_exact {
            Some(r) => force * r,
            None => force / c.mass,
        };
        [v, accel, over_volume(na, va), over_volume(nb, vb)]
    }
}

/// The model with the valve direction fixed for one control period (see
/// [`ReferenceCylinder::rhs`]).
struct Directed<'a, const FORWARD: bool>(&'a ReferenceCylinder);

impl<const FORWARD: bool> System<STATES> for Directed<'_, FORWARD> {
    type Input = ReferenceInput;

    #[inline(always)]
    fn derivative(&self, _t: f64, s: &[f64; STATES], u: &ReferenceInput) -> [f64; STATES] {
        self.0.rhs::<FORWARD>(s, u)
    }
}

impl System<STATES> for ReferenceCylinder {
    type Input = ReferenceInput;

    /// The benchmark's right-hand side (module doc). NaN in the state
    /// propagates.
    #[inline(always)]
    fn derivative(&self, _t: f64, s: &[f64; STATES], u: &ReferenceInput) -> [f64; STATES] {
        if u.u >= 0.0 {
            self.rhs::<true>(s, u)
        } else {
            self.rhs::<false>(s, u)
        }
    }
}

/// The benchmark model with its state: the [`PlantModel`] of the
/// `reference-cylinder` scenario. Command `u` in [-1, 1]; no load; one
/// supply (`supply`), which drops towards the exhaust pressure.
#[derive(Debug, Clone, Copy)]
pub struct ReferenceCylinderPlant {
    model: ReferenceCylinder,
    state: [f64; STATES],
}

impl ReferenceCylinderPlant {
    /// Validates `config` and starts from its initial state.
    pub fn new(config: &ReferenceCylinderConfig) -> Result<Self, SimConfigError> {
        let model = ReferenceCylinder::new(config)?;
        Ok(Self {
            state: model.initial_state(),
            model,
        })
    }

    /// The model.
    pub fn model(&self) -> &ReferenceCylinder {
        &self.model
    }

    /// The state `[x, v, p_a, p_b]`.
    pub fn state(&self) -> &[f64; STATES] {
        &self.state
    }
}

impl PlantModel for ReferenceCylinderPlant {
    fn signal_names(&self) -> &[&'static str] {
        &NAMES
    }

    fn read_signals(&self, out: &mut [f64]) {
        for (o, v) in out.iter_mut().zip(self.state) {
            *o = v;
        }
    }

    fn command_names(&self) -> &[&'static str] {
        &["u"]
    }

    fn load_names(&self) -> &[&'static str] {
        &[]
    }

    fn nominal_loads(&self) -> Vec<f64> {
        Vec::new()
    }

    fn supply_names(&self) -> &[&'static str] {
        &["supply"]
    }

    fn nominal_supplies(&self) -> Vec<f64> {
        vec![self.model.config.p_s]
    }

    fn atmosphere(&self) -> f64 {
        self.model.config.p_exhaust
    }

    fn set_boundary(&mut self, _loads: &[f64], supplies: &[f64]) {
        let s = supplies.first().copied().unwrap_or(self.model.config.p_s);
        self.model.set_supply(s);
    }

    /// `u` in [-1, 1].
    fn command_ranges(&self) -> Vec<[f64; 2]> {
        vec![[-1.0, 1.0]]
    }

    /// No loads.
    fn load_ranges(&self) -> Vec<[f64; 2]> {
        Vec::new()
    }

    /// `x`: the stroke; `v`: no bound of its own; `p_a`, `p_b`: 0 to the
    /// supply `p_s` (Pa abs).
    fn signal_spans(&self) -> Vec<Option<f64>> {
        let c = &self.model.config;
        vec![Some(c.stroke), None, Some(c.p_s), Some(c.p_s)]
    }

    /// `p_a` and `p_b` must stay above 0 Pa absolute.
    fn outside_domain(&self) -> Option<OutsideDomain> {
        non_positive_pressure(&self.state, &[2, 3])
    }

    fn state_names(&self) -> &[&'static str] {
        &NAMES
    }

    fn advance(&mut self, rk: &Rk4, t0: f64, commands: &[f64]) -> Result<(), Diverged> {
        let u = self.model.input(command(commands, 0));
        // The valve direction is held over the period: one branch here
        // instead of one per evaluation of the right-hand side.
        if u.u >= 0.0 {
            rk.advance(&mut Directed::<true>(&self.model), t0, &mut self.state, &u)
        } else {
            rk.advance(&mut Directed::<false>(&self.model), t0, &mut self.state, &u)
        }
    }
}

#[cfg(test)]
mod tests;
