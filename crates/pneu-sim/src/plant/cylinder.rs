//! Rodless double-acting cylinder with its valve stage: the plant of SYNC
//! (one proportional valve per chamber, separate meter-in/meter-out) and
//! of VERT (one 5/3 proportional valve, mounted vertically under a
//! gravity load).
//!
//! # Model
//!
//! State `[x, v, p_a, p_b, m_supply, X_a, X_b]` (indices [`X`] .. [`SPOOL_B`]):
//!
//! - motion (SYNC eq. 1, VERT eq. 14 with correction C8, via
//!   [`pneu_core::friction::Piston`]): `M x'' = A (p_a - p_b) - M g - F_w -
//!   F_f`, with `g` the gravity component opposing +x (`gravity_m_s2`: 0
//!   horizontal, 9.80665 vertical with +x up) and `F_w` the external load
//!   (`load_n`, a fault target);
//! - friction `F_f`: [`Stribeck`] (SYNC eq. 2, correction C2) or
//!   [`Karnopp`] stick-slip with position-dependent levels (VERT eq.
//!   14-15), integrated with the two-step protocol of
//!   `pneu_core::friction` (the stick/slip choice and the Coulomb sign are
//!   locked to the velocity at the start of each RK4 step; after the step
//!   `settle` stores exactly zero velocity when the piston must stick), so
//!   the piston sticks under RK4;
//! - chamber pressures (SYNC eq. 3-4, [`Polytropic`]):
//!   `p' = (R T / V)(alpha_in q_in - alpha_out q_out) - alpha p V' / V`,
//!   with the volumes `V_a = A (x + Delta)`, `V_b = A (L - x + Delta)` of
//!   VERT eq. 16-17 ([`Cylinder`]). `alpha_in = 1.4, alpha_out = 1.0,
//!   alpha = 1.2` are SYNC's coefficients; `1.4, 1.4, 1.4` give VERT's
//!   adiabatic eq. 12-13 with one temperature, `1, 1, 1` an isothermal
//!   chamber (in which the chamber air mass is `p V / (R T)`);
//! - valves (ISO 6358 metering, [`pneu_core::valve`]): either two
//!   [`ChamberValve`]s (`topology = "separate"`, commands `u_a`, `u_b`) or one
//!   [`DirectionalValve`] (`topology = "five_three"`, command `u`); each
//!   edge flow is bidirectional (a chamber above supply pressure flows back);
//! - spool lag `tau X' + X = k_v (u - u_n)` (the law of
//!   [`pneu_core::valve::SpoolLag`], integrated here as a state so the
//!   spool moves inside a control period); `tau_s = 0` follows the command
//!   at once (the spool states then stay 0);
//! - `m_supply' = q from the supply` (signed: back flow into the supply
//!   counts negative): the air mass drawn from the supply, reported as the
//!   `air_mass_kg` metric.
//!
//! Pressures: the papers give supply pressures without saying gauge or
//! absolute; Festo catalogues use gauge, so `supply_gauge_pa` is gauge and
//! the model uses `p_s = atmosphere_pa + supply_gauge_pa` [Pa abs]. The
//! exhaust is the atmosphere. Every state pressure is absolute.
//!
//! End stops: inelastic, in [`System::project`] after every substep. A piston
//! that passes an end is put back on it with its velocity into the end set to
//! zero (the end cushions of the DGPIL/DGC absorb the impact); the volumes
//! use the position clamped to `[0, L]` and their rates are zero while the
//! piston pushes into an end, so no volume work is done against the stop.
//! No stiffness is involved: the step size does not depend on the stop, and
//! the piston never leaves `[0, L]` at a substep boundary. (The
//! reference-cylinder benchmark uses a 1e6 N/m spring instead, see
//! [`super::reference`].)
//!
//! Physical band: a chamber is connected only to the supply and the exhaust
//! (through bidirectional ISO 6358 edges), so its pressure stays between the
//! exhaust and the supply pressure except by volume work: a fast piston can
//! compress a chamber above supply or expand one below the exhaust, as in a
//! real cylinder (an air cushion). The pressures are not clipped (that would
//! break the mass balance). Measured under random full-range commands (see
//! the tests): with the piston held, every pressure stays inside the band;
//! moving, up to 6.9 % above the supply and 1.7e-5 below the exhaust for the
//! SYNC preset, 2.8 % above for the VERT preset, the same at a 4x
//! smaller step (physics, not integration error).

use crate::config::{check_pos_max, check_range};
use crate::error::SimConfigError;
use crate::metrics::{MetricSpec, Source};
use crate::plant::{command, PlantModel};
use crate::rk4::{Diverged, Rk4, System};
use pneu_core::chamber::{Cylinder, CylinderConfig, Polytropic, PolytropicConfig};
use pneu_core::consts::{G, L_PER_S_BAR, P_ATM, RHO_REF, R_AIR, T_REF};
use pneu_core::flow::Iso6358Config;
use pneu_core::friction::{
    FrictionModel, Karnopp, KarnoppConfig, Piston, PistonConfig, Stribeck, StribeckConfig,
};
use pneu_core::valve::{ChamberValve, DirectionalValve, ProportionalValveConfig};
use serde::{Deserialize, Deserializer, Serialize};

/// State index: piston position x \[m\], 0 at the a-side end.
pub const X: usize = 0;
/// State index: velocity v [m/s].
pub const V: usize = 1;
/// State index: chamber a pressure [Pa abs].
pub const PA: usize = 2;
/// State index: chamber b pressure [Pa abs].
pub const PB: usize = 3;
/// State index: air mass drawn from the supply since the start \[kg\].
pub const M_SUPPLY: usize = 4;
/// State index: spool position of valve a (or of the 5/3 valve) \[m\].
pub const SPOOL_A: usize = 5;
/// State index: spool position of valve b \[m\] (0 for a 5/3 valve).
pub const SPOOL_B: usize = 6;
/// State size.
pub const STATES: usize = 7;

/// Most breakpoints a Karnopp level table may have.
pub const MAX_LEVELS: usize = 8;

const STATE_NAMES: [&str; STATES] = ["x", "v", "p_a", "p_b", "m_supply", "spool_a", "spool_b"];
const SIGNALS_SEPARATE: [&str; 8] = [
    "x", "v", "p_a", "p_b", "p_s", "m_supply", "spool_a", "spool_b",
];
const SIGNALS_FIVE_THREE: [&str; 7] = ["x", "v", "p_a", "p_b", "p_s", "m_supply", "spool"];
const COMMANDS_SEPARATE: [&str; 2] = ["u_a", "u_b"];
const COMMANDS_FIVE_THREE: [&str; 1] = ["u"];

/// How the valves connect to the chambers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ValveTopology {
    /// One single-chamber proportional valve per chamber (SYNC: separate
    /// meter-in/meter-out); commands `u_a`, `u_b` [V].
    Separate,
    /// One 5/3 proportional valve for both chambers (VERT); command `u` [V].
    FiveThree,
}

/// The proportional valve(s), as `[plant.valve]` (both valves of the
/// separate topology are identical).
///
/// The spool opens fully at `u_min_v` and `u_max_v`, whichever is further
/// from neutral defines full opening (`X / x_max = (u - u_n) / max(u_max -
/// u_n, u_n - u_min)`, saturated).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValveParams {
    /// `"separate"` (SYNC) or `"five_three"` (VERT).
    pub topology: ValveTopology,
    /// Sonic conductance of one metering edge fully open [l/(s bar)], in (0, 100].
    pub conductance_l_per_s_bar: f64,
    /// Critical pressure ratio b, in (0, 1).
    pub b: f64,
    /// Subsonic exponent m, in (0, 1] (0.5: the classic ellipse).
    pub m: f64,
    /// Start of the laminar region: 1 (none) or in (b, 1).
    pub laminar_ratio: f64,
    /// Conductance of a closed edge (leakage) [l/(s bar)], in [0, conductance].
    pub leak_conductance_l_per_s_bar: f64,
    /// Lowest command [V], finite, |u| <= 1000.
    pub u_min_v: f64,
    /// Highest command [V], > u_min_v, |u| <= 1000.
    pub u_max_v: f64,
    /// Neutral command [V], in (u_min_v, u_max_v).
    pub u_neutral_v: f64,
    /// Spool time constant (s), in [0, 1]; 0 = no lag (otherwise at least
    /// the RK4 step).
    pub tau_s: f64,
}

/// Spool stroke used for the core valve models (only `X / x_max` matters
/// for the flows) \[m\].
const X_MAX: f64 = 1.0e-3;

impl ValveParams {
    /// The values of a pneu-core valve preset (conductances converted to
    /// l/(s bar)).
    pub fn from_core(topology: ValveTopology, c: &ProportionalValveConfig<f64>) -> Self {
        Self {
            topology,
            conductance_l_per_s_bar: c.flow.conductance / L_PER_S_BAR,
            b: c.flow.b,
            m: c.flow.m,
            laminar_ratio: c.flow.laminar_ratio,
            leak_conductance_l_per_s_bar: c.leak_conductance / L_PER_S_BAR,
            u_min_v: c.u_min,
            u_max_v: c.u_max,
            u_neutral_v: c.u_neutral,
            tau_s: c.tau,
        }
    }

    /// MPYE-5-1/8-HF class ([`ProportionalValveConfig::mpye_5_1_8_hf`]):
    /// 2.6 l/(s bar) per edge, b = 0.4, m = 0.5, laminar above 0.995, 1 %
    /// leakage, 0-10 V with neutral at 5 V, spool lag 3 ms.
    pub fn mpye_5_1_8_hf(topology: ValveTopology) -> Self {
        Self::from_core(topology, &ProportionalValveConfig::mpye_5_1_8_hf())
    }

    /// MPYE-5-M5 class ([`ProportionalValveConfig::mpye_5_m5`]): 0.4 l/(s bar)
    /// per edge, b = 0.3, otherwise as the HF preset.
    pub fn mpye_5_m5(topology: ValveTopology) -> Self {
        Self::from_core(topology, &ProportionalValveConfig::mpye_5_m5())
    }

    /// Checks every key (names relative to `[plant.valve]`).
    pub fn validate(&self) -> Result<(), SimConfigError> {
        let c = check_pos_max(
            "conductance_l_per_s_bar",
            self.conductance_l_per_s_bar,
            100.0,
        )?;
        let b = check_range("b", self.b, 0.0, false, 1.0, false)?;
        check_pos_max("m", self.m, 1.0)?;
        if self.laminar_ratio != 1.0 {
            check_range("laminar_ratio", self.laminar_ratio, b, false, 1.0, false).map_err(
                |e| {
                    SimConfigError::new(
                        e.key,
                        format!("{} (or exactly 1: no laminar region)", e.reason),
                    )
                },
            )?;
        }
        check_range(
            "leak_conductance_l_per_s_bar",
            self.leak_conductance_l_per_s_bar,
            0.0,
            true,
            c,
            true,
        )?;
        let lo = check_range("u_min_v", self.u_min_v, -1e3, true, 1e3, true)?;
        check_range("u_max_v", self.u_max_v, lo, false, 1e3, true)?;
        check_range(
            "u_neutral_v",
            self.u_neutral_v,
            lo,
            false,
            self.u_max_v,
            false,
        )?;
        check_range("tau_s", self.tau_s, 0.0, true, 1.0, true)?;
        Ok(())
    }

    /// The pneu-core valve config (assumes [`validate`](Self::validate) passed).
    pub fn to_core(&self, temperature_ref: f64) -> ProportionalValveConfig<f64> {
        let half = (self.u_max_v - self.u_neutral_v).max(self.u_neutral_v - self.u_min_v);
        ProportionalValveConfig {
            flow: Iso6358Config {
                conductance: self.conductance_l_per_s_bar * L_PER_S_BAR,
                b: self.b,
                m: self.m,
                laminar_ratio: self.laminar_ratio,
                t_ref: temperature_ref,
                rho_ref: RHO_REF,
            },
            leak_conductance: self.leak_conductance_l_per_s_bar * L_PER_S_BAR,
            k_v: X_MAX / half,
            u_neutral: self.u_neutral_v,
            u_min: self.u_min_v,
            u_max: self.u_max_v,
            x_max: X_MAX,
            tau: self.tau_s,
        }
    }
}

/// The polytropic coefficients of the chamber model, as `[plant.chamber]`
/// (SYNC eq. 3-4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChamberParams {
    /// Charging coefficient alpha_in, in [1, 1.67] (SYNC: 1.4).
    pub alpha_in: f64,
    /// Discharging coefficient alpha_out, in [1, 1.67] (SYNC: 1.0).
    pub alpha_out: f64,
    /// Volume-work coefficient alpha, in [1, 1.67] (SYNC: 1.2).
    pub alpha: f64,
}

impl ChamberParams {
    /// SYNC (Richer and Hurmuzlu): 1.4, 1.0, 1.2.
    pub const SYNC_PAPER: Self = Self {
        alpha_in: 1.4,
        alpha_out: 1.0,
        alpha: 1.2,
    };
    /// VERT eq. 12-13 (adiabatic, one temperature): 1.4, 1.4, 1.4.
    pub const ADIABATIC: Self = Self {
        alpha_in: 1.4,
        alpha_out: 1.4,
        alpha: 1.4,
    };
    /// Isothermal: 1, 1, 1.
    pub const ISOTHERMAL: Self = Self {
        alpha_in: 1.0,
        alpha_out: 1.0,
        alpha: 1.0,
    };

    /// Checks every key (monatomic gas 1.67 is the upper end of any gas).
    pub fn validate(&self) -> Result<(), SimConfigError> {
        check_range("alpha_in", self.alpha_in, 1.0, true, 1.67, true)?;
        check_range("alpha_out", self.alpha_out, 1.0, true, 1.67, true)?;
        check_range("alpha", self.alpha, 1.0, true, 1.67, true)?;
        Ok(())
    }

    fn to_core(self, temperature: f64) -> PolytropicConfig<f64> {
        PolytropicConfig {
            alpha_in: self.alpha_in,
            alpha_out: self.alpha_out,
            alpha: self.alpha,
            gas_constant: R_AIR,
            temperature,
            ..PolytropicConfig::richer_hurmuzlu()
        }
    }
}

/// Stribeck + tanh friction (SYNC eq. 2, exponent squared: correction
/// C2): `F = [F_d + (F_s - F_d) exp(-(v/v_s)^2)] tanh(v/eta) + f_v v`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StribeckParams {
    /// Coulomb friction F_d \[N\], in [0, 1e4].
    pub f_d_n: f64,
    /// Static friction F_s \[N\], in [f_d_n, 1e4].
    pub f_s_n: f64,
    /// Stribeck velocity v_s [m/s], in (0, 10].
    pub v_s_m_s: f64,
    /// tanh smoothing velocity eta [m/s], in (0, 10].
    pub eta_m_s: f64,
    /// Viscous coefficient f_v [N s/m], in [0, 1e5].
    pub f_v_n_s_m: f64,
}

impl StribeckParams {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), SimConfigError> {
        let fd = check_range("f_d_n", self.f_d_n, 0.0, true, 1e4, true)?;
        check_range("f_s_n", self.f_s_n, fd, true, 1e4, true)?;
        check_pos_max("v_s_m_s", self.v_s_m_s, 10.0)?;
        check_pos_max("eta_m_s", self.eta_m_s, 10.0)?;
        check_range("f_v_n_s_m", self.f_v_n_s_m, 0.0, true, 1e5, true)?;
        Ok(())
    }

    /// The pneu-core config.
    pub fn to_core(&self) -> StribeckConfig<f64> {
        StribeckConfig {
            f_d: self.f_d_n,
            f_s: self.f_s_n,
            v_s: self.v_s_m_s,
            eta: self.eta_m_s,
            f_v: self.f_v_n_s_m,
        }
    }
}

/// Karnopp stick-slip friction with position-dependent static and Coulomb
/// levels (VERT eq. 14-15, [`Karnopp`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KarnoppParams {
    /// Velocity below which the piston counts as at rest [m/s], in (0, 1].
    pub deadband_m_s: f64,
    /// Viscous coefficient K_f [N s/m], in [0, 1e5].
    pub viscous_n_s_m: f64,
    /// Static level K_s(x): 1 to 8 `[x_m, force_n]` pairs, positions
    /// non-decreasing, forces in [0, 1e4]; linear in between, constant
    /// outside.
    pub static_levels: Vec<(f64, f64)>,
    /// Coulomb level K_c(x), same form; never above the static level.
    pub coulomb_levels: Vec<(f64, f64)>,
}

fn levels(key: &str, table: &[(f64, f64)]) -> Result<[(f64, f64); MAX_LEVELS], SimConfigError> {
    if table.is_empty() || table.len() > MAX_LEVELS {
        return Err(SimConfigError::new(
            key,
            format!(
                "must have 1 to {MAX_LEVELS} [x_m, force_n] pairs, got {}",
                table.len()
            ),
        ));
    }
    for (i, &(x, f)) in table.iter().enumerate() {
        check_range(&format!("{key}[{i}][0]"), x, -1e3, true, 1e3, true)?;
        check_range(&format!("{key}[{i}][1]"), f, 0.0, true, 1e4, true)?;
        if i > 0 && x < table[i - 1].0 {
            return Err(SimConfigError::new(
                format!("{key}[{i}][0]"),
                format!(
                    "positions must be non-decreasing, got {} after {}",
                    crate::error::Num(x),
                    crate::error::Num(table[i - 1].0)
                ),
            ));
        }
    }
    // Repeating the last pair adds no step (equal breakpoints with equal
    // values), so a short table is padded to the fixed size.
    let last = table[table.len() - 1];
    Ok(core::array::from_fn(|i| {
        table.get(i).copied().unwrap_or(last)
    }))
}

impl KarnoppParams {
    /// Checks every key and builds the core config.
    pub fn to_core(&self) -> Result<KarnoppConfig<f64, MAX_LEVELS>, SimConfigError> {
        check_pos_max("deadband_m_s", self.deadband_m_s, 1.0)?;
        check_range("viscous_n_s_m", self.viscous_n_s_m, 0.0, true, 1e5, true)?;
        let config = KarnoppConfig {
            deadband: self.deadband_m_s,
            viscous: self.viscous_n_s_m,
            static_levels: levels("static_levels", &self.static_levels)?,
            coulomb_levels: levels("coulomb_levels", &self.coulomb_levels)?,
        };
        config.validate().map_err(|e| {
            if e.field == "static_levels" {
                SimConfigError::new(
                    "static_levels",
                    "must be at least coulomb_levels at every breakpoint of both tables",
                )
            } else {
                SimConfigError::from(e)
            }
        })?;
        Ok(config)
    }
}

/// The friction law, as `[plant.friction]` with `kind = "stribeck"` or
/// `kind = "karnopp"`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FrictionParams {
    /// Smooth Stribeck + tanh (SYNC).
    Stribeck(StribeckParams),
    /// Stick-slip with position-dependent levels (VERT).
    Karnopp(KarnoppParams),
}

impl<'de> Deserialize<'de> for FrictionParams {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        crate::config::deserialize_tagged(d, &["stribeck", "karnopp"], |kind, rest| {
            if kind == "stribeck" {
                crate::config::variant(rest).map(FrictionParams::Stribeck)
            } else {
                crate::config::variant(rest).map(FrictionParams::Karnopp)
            }
        })
    }
}

/// Initial state, as `[plant.initial]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialState {
    /// Position \[m\], in [0, stroke_m].
    pub x_m: f64,
    /// Velocity [m/s], in [-100, 100].
    pub v_m_s: f64,
    /// Chamber a pressure [Pa abs], between the exhaust and the supply.
    pub p_a_abs_pa: f64,
    /// Chamber b pressure [Pa abs], between the exhaust and the supply.
    pub p_b_abs_pa: f64,
}

/// The cylinder plant, as a `[plant]` section with `kind = "cylinder"`.
///
/// ```toml
/// [plant]
/// kind = "cylinder"
/// area_m2 = 4.909e-4          # both sides (rodless)
/// stroke_m = 0.5
/// dead_length_m = 0.01        # per side, end cap + tubing, volume / area
/// mass_kg = 2.0
/// gravity_m_s2 = 0.0          # 9.80665: vertical, +x up
/// load_n = 0.0                # external force against +x
/// supply_gauge_pa = 5.0e5
/// atmosphere_pa = 101325.0
/// temperature_k = 293.15
/// [plant.chamber]
/// alpha_in = 1.4
/// alpha_out = 1.0
/// alpha = 1.2
/// [plant.friction]
/// kind = "stribeck"
/// f_d_n = 30.0
/// f_s_n = 45.0
/// v_s_m_s = 0.015
/// eta_m_s = 1.0e-3
/// f_v_n_s_m = 60.0
/// [plant.valve]
/// topology = "separate"
/// conductance_l_per_s_bar = 2.6
/// b = 0.4
/// m = 0.5
/// laminar_ratio = 0.995
/// leak_conductance_l_per_s_bar = 0.026
/// u_min_v = 0.0
/// u_max_v = 10.0
/// u_neutral_v = 5.0
/// tau_s = 0.003
/// [plant.initial]
/// x_m = 0.1
/// v_m_s = 0.0
/// p_a_abs_pa = 301325.0
/// p_b_abs_pa = 301325.0
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderPlantConfig {
    /// Piston area A, both sides [m^2], in (0, 0.1].
    pub area_m2: f64,
    /// Stroke L \[m\], in (0, 10].
    pub stroke_m: f64,
    /// Dead length Delta per side (dead volume / area, tubing included)
    /// \[m\], in (0, 1].
    pub dead_length_m: f64,
    /// Moving mass M (piston, slide, payload) \[kg\], in (0, 1000].
    pub mass_kg: f64,
    /// Gravity component opposing +x [m/s^2], in [-20, 20].
    pub gravity_m_s2: f64,
    /// Nominal external load F_w against +x \[N\], in [-1e5, 1e5] (fault
    /// target `load`).
    pub load_n: f64,
    /// Supply pressure, **gauge** (Pa), in (0, 2e6] (fault target `supply`).
    pub supply_gauge_pa: f64,
    /// Atmosphere = exhaust [Pa abs], in [5e4, 1.2e5].
    pub atmosphere_pa: f64,
    /// Supply (and chamber) temperature T_s \[K\], in [200, 400].
    pub temperature_k: f64,
    /// Chamber model coefficients.
    pub chamber: ChamberParams,
    /// Friction law.
    pub friction: FrictionParams,
    /// Valve stage.
    pub valve: ValveParams,
    /// Initial state.
    pub initial: InitialState,
}

impl CylinderPlantConfig {
    /// SYNC's plant: a DGPIL-25-500 class rodless cylinder, horizontal,
    /// with one MPYE-5-1/8-HF class valve per chamber. Values inside
    /// The DGPIL-25-500 class ranges (docs/parameters.md): A = 4.909e-4 m^2 (25 mm bore), L = 0.5 m, dead
    /// length 10 mm per side (5-20 mm), M = 2.0 kg (1.5-3), Stribeck friction
    /// F_d = 30 N (20-40), F_s = 45 N (1.5 F_d; 1.3-1.8), v_s = 0.015 m/s
    /// (0.01-0.02), f_v = 60 N s/m (20-100), eta = 1 mm/s (not in the
    /// catalogue; as in the reference model); supply 0.5 MPa gauge (SYNC's
    /// experiment), SYNC's chamber coefficients, valves
    /// [`ValveParams::mpye_5_1_8_hf`]. Starts at rest at x = 0.1 m with both
    /// chambers at SYNC's counter pressure, 0.2 MPa gauge.
    pub fn dgpil_25_500() -> Self {
        let geometry = CylinderConfig::<f64>::dgpil_25_500();
        Self {
            area_m2: geometry.area,
            stroke_m: geometry.stroke,
            dead_length_m: geometry.dead_length,
            mass_kg: 2.0,
            gravity_m_s2: 0.0,
            load_n: 0.0,
            supply_gauge_pa: 5.0e5,
            atmosphere_pa: P_ATM,
            temperature_k: T_REF,
            chamber: ChamberParams::SYNC_PAPER,
            friction: FrictionParams::Stribeck(StribeckParams {
                f_d_n: 30.0,
                f_s_n: 45.0,
                v_s_m_s: 0.015,
                eta_m_s: 1.0e-3,
                f_v_n_s_m: 60.0,
            }),
            valve: ValveParams::mpye_5_1_8_hf(ValveTopology::Separate),
            initial: InitialState {
                x_m: 0.1,
                v_m_s: 0.0,
                p_a_abs_pa: P_ATM + 2.0e5,
                p_b_abs_pa: P_ATM + 2.0e5,
            },
        }
    }

    /// VERT's plant: a DGC-25-500 class rodless cylinder mounted
    /// vertically (+x up, g = 9.80665 m/s^2) with one MPYE-5-M5 class 5/3
    /// valve. A, L and the dead length as [`dgpil_25_500`](Self::dgpil_25_500);
    /// M = 2.5 kg (slide and payload, 1.5-3); Karnopp friction with the
    /// Coulomb level 28 / 24 / 27 N at x = 0 / 0.25 / 0.5 m (20-40) and the
    /// static level 1.45-1.5 times it, 42 / 35 / 40 N (1.3-1.8), deadband
    /// 1e-4 m/s, viscous 50 N s/m (20-100); supply 0.5 MPa gauge (VERT);
    /// VERT's adiabatic chamber (eq. 12-13: coefficients 1.4, 1.4, 1.4);
    /// valve [`ValveParams::mpye_5_m5`]. Starts at rest at x = 0.1 m with
    /// p_b = 0.15 MPa gauge and p_a higher by `M g / A`, so the pressures
    /// carry the weight.
    pub fn dgc_25_500_vertical() -> Self {
        let base = Self::dgpil_25_500();
        let mass = 2.5;
        let p_b = P_ATM + 1.5e5;
        Self {
            mass_kg: mass,
            gravity_m_s2: G,
            chamber: ChamberParams::ADIABATIC,
            friction: FrictionParams::Karnopp(KarnoppParams {
                deadband_m_s: 1.0e-4,
                viscous_n_s_m: 50.0,
                static_levels: vec![(0.0, 42.0), (0.25, 35.0), (0.5, 40.0)],
                coulomb_levels: vec![(0.0, 28.0), (0.25, 24.0), (0.5, 27.0)],
            }),
            valve: ValveParams::mpye_5_m5(ValveTopology::FiveThree),
            initial: InitialState {
                x_m: 0.1,
                v_m_s: 0.0,
                p_a_abs_pa: p_b + mass * G / base.area_m2,
                p_b_abs_pa: p_b,
            },
            ..base
        }
    }

    /// Absolute supply pressure `atmosphere_pa + supply_gauge_pa` [Pa abs].
    pub fn supply_abs_pa(&self) -> f64 {
        self.atmosphere_pa + self.supply_gauge_pa
    }

    /// Checks every key; the error names it relative to `[plant]`
    /// (`friction.f_s_n`, `valve.b`) with the allowed range.
    pub fn validate(&self) -> Result<(), SimConfigError> {
        self.build_parts().map(|_| ())
    }

    fn build_parts(&self) -> Result<Parts, SimConfigError> {
        check_pos_max("area_m2", self.area_m2, 0.1)?;
        let l = check_pos_max("stroke_m", self.stroke_m, 10.0)?;
        check_pos_max("dead_length_m", self.dead_length_m, 1.0)?;
        check_pos_max("mass_kg", self.mass_kg, 1000.0)?;
        check_range("gravity_m_s2", self.gravity_m_s2, -20.0, true, 20.0, true)?;
        check_range("load_n", self.load_n, -1e5, true, 1e5, true)?;
        check_pos_max("supply_gauge_pa", self.supply_gauge_pa, 2e6)?;
        let atm = check_range("atmosphere_pa", self.atmosphere_pa, 5e4, true, 1.2e5, true)?;
        let temp = check_range(
            "temperature_k",
            self.temperature_k,
            200.0,
            true,
            400.0,
            true,
        )?;
        let p_s = self.supply_abs_pa();
        self.chamber.validate().map_err(|e| e.prefixed("chamber"))?;
        self.valve.validate().map_err(|e| e.prefixed("valve"))?;
        let init = &self.initial;
        let pre = |e: SimConfigError| e.prefixed("initial");
        check_range("x_m", init.x_m, 0.0, true, l, true).map_err(pre)?;
        check_range("v_m_s", init.v_m_s, -100.0, true, 100.0, true).map_err(pre)?;
        for (key, p) in [
            ("p_a_abs_pa", init.p_a_abs_pa),
            ("p_b_abs_pa", init.p_b_abs_pa),
        ] {
            check_range(key, p, atm, true, p_s, true).map_err(|e| {
                SimConfigError::new(
                    e.key,
                    format!("{} (between the exhaust and the supply, Pa abs)", e.reason),
                )
                .prefixed("initial")
            })?;
        }
        let friction = match &self.friction {
            FrictionParams::Stribeck(s) => {
                s.validate().map_err(|e| e.prefixed("friction"))?;
                Friction::Stribeck(Stribeck::new(s.to_core())?)
            }
            FrictionParams::Karnopp(k) => Friction::Karnopp(Box::new(Karnopp::new(
                k.to_core().map_err(|e| e.prefixed("friction"))?,
            )?)),
        };
        // The core constructors repeat checks already made above with
        // narrower ranges; they cannot fail here.
        let geometry = Cylinder::new(CylinderConfig {
            area: self.area_m2,
            stroke: self.stroke_m,
            dead_length: self.dead_length_m,
        })?;
        let piston = Piston::new(PistonConfig::rodless(
            self.area_m2,
            self.mass_kg,
            self.gravity_m_s2,
        ))?;
        let chamber = Polytropic::new(self.chamber.to_core(temp))?;
        let core_valve = self.valve.to_core(T_REF);
        let valve = match self.valve.topology {
            ValveTopology::Separate => Valves::Separate(
                ChamberValve::new(core_valve)
                    .map_err(|e| SimConfigError::from(e).prefixed("valve"))?,
            ),
            ValveTopology::FiveThree => Valves::FiveThree(
                DirectionalValve::new(core_valve)
                    .map_err(|e| SimConfigError::from(e).prefixed("valve"))?,
            ),
        };
        Ok(Parts {
            geometry,
            piston,
            chamber,
            friction,
            valve,
        })
    }
}

#[derive(Debug, Clone)]
enum Friction {
    Stribeck(Stribeck<f64>),
    Karnopp(Box<Karnopp<f64, MAX_LEVELS>>),
}

#[derive(Debug, Clone, Copy)]
enum Valves {
    Separate(ChamberValve<f64>),
    FiveThree(DirectionalValve<f64>),
}

struct Parts {
    geometry: Cylinder<f64>,
    piston: Piston<f64>,
    chamber: Polytropic<f64>,
    friction: Friction,
    valve: Valves,
}

/// The input held over a control period: the spool position each command
/// asks for \[m\] (`[X_a, X_b]`; `[X, 0]` for a 5/3 valve).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylinderInput {
    /// Spool targets `k_v (u - u_n)` of the saturated commands \[m\].
    pub spool_target: [f64; 2],
}

/// The cylinder model: the right-hand side and the projection (module doc).
#[derive(Debug, Clone)]
pub struct CylinderModel {
    config: CylinderPlantConfig,
    geometry: Cylinder<f64>,
    piston: Piston<f64>,
    chamber: Polytropic<f64>,
    friction: Friction,
    valve: Valves,
    /// `1 / tau`, 0 without spool lag.
    inv_tau: f64,
    temperature: f64,
    /// Present supply pressure [Pa abs] (nominal unless a fault drops it).
    supply: f64,
    exhaust: f64,
    /// Present external load \[N\].
    load: f64,
    /// Velocity at the start of the present RK4 step (the Karnopp lock).
    v_start: f64,
}

impl CylinderModel {
    /// Validates `config` (see [`CylinderPlantConfig::validate`]) and builds
    /// the model with the nominal supply and load.
    pub fn new(config: &CylinderPlantConfig) -> Result<Self, SimConfigError> {
        let parts = config.build_parts()?;
        Ok(Self {
            geometry: parts.geometry,
            piston: parts.piston,
            chamber: parts.chamber,
            friction: parts.friction,
            valve: parts.valve,
            inv_tau: if config.valve.tau_s > 0.0 {
                1.0 / config.valve.tau_s
            } else {
                0.0
            },
            temperature: config.temperature_k,
            supply: config.supply_abs_pa(),
            exhaust: config.atmosphere_pa,
            load: config.load_n,
            v_start: config.initial.v_m_s,
            config: config.clone(),
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &CylinderPlantConfig {
        &self.config
    }

    /// The initial state of the config.
    pub fn initial_state(&self) -> [f64; STATES] {
        let i = &self.config.initial;
        [i.x_m, i.v_m_s, i.p_a_abs_pa, i.p_b_abs_pa, 0.0, 0.0, 0.0]
    }

    /// Sets the supply pressure [Pa abs] and the external load \[N\].
    pub fn set_boundary(&mut self, supply_abs: f64, load: f64) {
        self.supply = supply_abs;
        self.load = load;
    }

    /// The present supply pressure [Pa abs].
    pub fn supply(&self) -> f64 {
        self.supply
    }

    /// The exhaust (atmosphere) pressure [Pa abs].
    pub fn exhaust(&self) -> f64 {
        self.exhaust
    }

    /// Synchronises the Karnopp lock with a state set from outside the
    /// integrator (call before integrating from a new state).
    pub fn sync(&mut self, state: &[f64; STATES]) {
        self.v_start = state[V];
    }

    /// The input for the commands (`[u_a, u_b]` or `[u]`, V): the spool
    /// targets of the saturated commands; a NaN command gives the neutral
    /// spool (pneu-core's NaN policy).
    pub fn input(&self, commands: &[f64]) -> CylinderInput {
        match &self.valve {
            Valves::Separate(v) => CylinderInput {
                spool_target: [v.spool(command(commands, 0)), v.spool(command(commands, 1))],
            },
            Valves::FiveThree(v) => CylinderInput {
                spool_target: [v.spool(command(commands, 0)), 0.0],
            },
        }
    }

    /// Mass flows at a state with spool positions `spool`: `(into a, out of
    /// a, into b, out of b, from the supply)` [kg/s], the first four as the
    /// non-negative in/out parts of SYNC eq. 3-4.
    fn flows(&self, s: &[f64; STATES], spool: [f64; 2]) -> [f64; 5] {
        let (ps, pe, t) = (self.supply, self.exhaust, self.temperature);
        match &self.valve {
            Valves::Separate(v) => {
                let fa = v.flow(spool[0], ps, pe, s[PA], t);
                let fb = v.flow(spool[1], ps, pe, s[PB], t);
                [
                    fa.inflow(),
                    fa.outflow(),
                    fb.inflow(),
                    fb.outflow(),
                    fa.supply_to_chamber + fb.supply_to_chamber,
                ]
            }
            Valves::FiveThree(v) => {
                let f = v.flows(spool[0], ps, pe, s[PA], s[PB], t);
                [
                    f.inflow_a(),
                    f.outflow_a(),
                    f.inflow_b(),
                    f.outflow_b(),
                    f.from_supply(),
                ]
            }
        }
    }

    /// The applied (non-friction) force at a state \[N\].
    pub fn applied_force(&self, s: &[f64; STATES]) -> f64 {
        self.piston.applied_force(s[PA], s[PB], self.load)
    }

    /// Friction force \[N\] and whether the piston is stuck, at a state,
    /// with the Karnopp law locked to the present step's start velocity.
    pub fn friction(&self, s: &[f64; STATES]) -> (f64, bool) {
        let applied = self.applied_force(s);
        let f = match &self.friction {
            Friction::Stribeck(f) => f.friction(s[X], s[V], applied),
            Friction::Karnopp(k) => k.friction_in_step(s[X], s[V], applied, self.v_start),
        };
        (f.force, f.stuck)
    }
}

impl System<STATES> for CylinderModel {
    type Input = CylinderInput;

    /// The right-hand side of the module doc. NaN in the state propagates
    /// into the derivative (the integrator then reports divergence).
    fn derivative(&self, _t: f64, s: &[f64; STATES], u: &CylinderInput) -> [f64; STATES] {
        let lag = self.inv_tau > 0.0;
        let spool = if lag {
            [s[SPOOL_A], s[SPOOL_B]]
        } else {
            u.spool_target
        };
        let [qa_in, qa_out, qb_in, qb_out, q_supply] = self.flows(s, spool);
        let vol = self.geometry.volumes(s[X], s[V]);
        let dpa = self
            .chamber
            .pressure_rate(s[PA], qa_in, qa_out, vol.volume_a, vol.volume_rate_a);
        let dpb = self
            .chamber
            .pressure_rate(s[PB], qb_in, qb_out, vol.volume_b, vol.volume_rate_b);
        let accel = match &self.friction {
            Friction::Stribeck(f) => {
                self.piston
                    .motion(f, s[X], s[V], s[PA], s[PB], self.load)
                    .acceleration
            }
            Friction::Karnopp(k) => {
                self.piston
                    .motion(
                        &k.in_step(self.v_start),
                        s[X],
                        s[V],
                        s[PA],
                        s[PB],
                        self.load,
                    )
                    .acceleration
            }
        };
        let (dxa, dxb) = if lag {
            (
                (u.spool_target[0] - s[SPOOL_A]) * self.inv_tau,
                (u.spool_target[1] - s[SPOOL_B]) * self.inv_tau,
            )
        } else {
            (0.0, 0.0)
        };
        [s[V], accel, dpa, dpb, q_supply, dxa, dxb]
    }

    /// After each substep: Karnopp `settle` (exactly zero velocity when the
    /// piston must stick), then the inelastic end stops, then the lock for
    /// the next step.
    fn project(&mut self, _t: f64, s: &mut [f64; STATES]) {
        if let Friction::Karnopp(k) = &self.friction {
            let applied = self.piston.applied_force(s[PA], s[PB], self.load);
            s[V] = k.settle(s[X], self.v_start, s[V], applied);
        }
        let l = self.config.stroke_m;
        if s[X] < 0.0 {
            s[X] = 0.0;
            s[V] = s[V].max(0.0);
        } else if s[X] > l {
            s[X] = l;
            s[V] = s[V].min(0.0);
        }
        self.v_start = s[V];
    }
}

/// The cylinder model with its state: the [`PlantModel`] the scenarios run.
#[derive(Debug, Clone)]
pub struct CylinderPlant {
    model: CylinderModel,
    state: [f64; STATES],
}

impl CylinderPlant {
    /// Validates `config` and starts from its initial state.
    pub fn new(config: &CylinderPlantConfig) -> Result<Self, SimConfigError> {
        let model = CylinderModel::new(config)?;
        let state = model.initial_state();
        Ok(Self { model, state })
    }

    /// The model.
    pub fn model(&self) -> &CylinderModel {
        &self.model
    }

    /// The state `[x, v, p_a, p_b, m_supply, X_a, X_b]`.
    pub fn state(&self) -> &[f64; STATES] {
        &self.state
    }

    /// Replaces the state (the Karnopp lock follows it).
    pub fn set_state(&mut self, state: [f64; STATES]) {
        self.state = state;
        self.model.sync(&self.state);
    }
}

impl PlantModel for CylinderPlant {
    fn signal_names(&self) -> &[&'static str] {
        match self.model.valve {
            Valves::Separate(_) => &SIGNALS_SEPARATE,
            Valves::FiveThree(_) => &SIGNALS_FIVE_THREE,
        }
    }

    fn read_signals(&self, out: &mut [f64]) {
        let s = &self.state;
        let values = [
            s[X],
            s[V],
            s[PA],
            s[PB],
            self.model.supply,
            s[M_SUPPLY],
            s[SPOOL_A],
            s[SPOOL_B],
        ];
        for (o, v) in out.iter_mut().zip(values) {
            *o = v;
        }
    }

    fn command_names(&self) -> &[&'static str] {
        match self.model.valve {
            Valves::Separate(_) => &COMMANDS_SEPARATE,
            Valves::FiveThree(_) => &COMMANDS_FIVE_THREE,
        }
    }

    fn load_names(&self) -> &[&'static str] {
        &["load"]
    }

    fn nominal_loads(&self) -> Vec<f64> {
        vec![self.model.config.load_n]
    }

    fn supply_names(&self) -> &[&'static str] {
        &["supply"]
    }

    fn nominal_supplies(&self) -> Vec<f64> {
        vec![self.model.config.supply_abs_pa()]
    }

    fn atmosphere(&self) -> f64 {
        self.model.config.atmosphere_pa
    }

    fn set_boundary(&mut self, loads: &[f64], supplies: &[f64]) {
        let load = loads.first().copied().unwrap_or(self.model.config.load_n);
        let supply = supplies
            .first()
            .copied()
            .unwrap_or(self.model.config.supply_abs_pa());
        self.model.set_boundary(supply, load);
    }

    fn state_names(&self) -> &[&'static str] {
        &STATE_NAMES
    }

    fn check_step(&self, h: f64) -> Result<(), SimConfigError> {
        let tau = self.model.config.valve.tau_s;
        if tau > 0.0 && tau < h {
            return Err(SimConfigError::new(
                "valve.tau_s",
                format!(
                    "must be 0 (no lag) or at least the RK4 step {} s for a stable \
                     integration of the spool lag, got {}",
                    crate::error::Num(h),
                    crate::error::Num(tau)
                ),
            ));
        }
        Ok(())
    }

    fn advance(&mut self, rk: &Rk4, t0: f64, commands: &[f64]) -> Result<(), Diverged> {
        let u = self.model.input(commands);
        self.model.sync(&self.state);
        rk.advance(&mut self.model, t0, &mut self.state, &u)
    }

    fn metrics(&self) -> Vec<MetricSpec> {
        vec![MetricSpec::final_value(
            "air_mass_kg",
            Source::Plant("m_supply".into()),
        )]
    }
}

#[cfg(test)]
mod tests;
