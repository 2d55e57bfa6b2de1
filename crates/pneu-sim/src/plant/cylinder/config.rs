//! The cylinder plant's `[plant]` section: geometry, chamber coefficients,
//! friction law, valve stage and initial state, each checked with the key
//! it names, and the pneu-core parts a valid configuration builds.

use crate::config::{check_closed, check_pos_max, check_range};
use crate::error::SimConfigError;
use pneu_core::chamber::{Cylinder, CylinderConfig, Polytropic, PolytropicConfig};
use pneu_core::consts::{G, L_PER_S_BAR, P_ATM, RHO_REF, R_AIR, T_REF};
use pneu_core::flow::Iso6358Config;
use pneu_core::friction::{Karnopp, KarnoppConfig, Piston, PistonConfig, Stribeck, StribeckConfig};
use pneu_core::valve::{ChamberValve, DirectionalValve, ProportionalValveConfig};
use serde::{Deserialize, Deserializer, Serialize};

/// Most breakpoints a Karnopp level table may have.
pub const MAX_LEVELS: usize = 8;

/// How the valves connect to the chambers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ValveTopology {
    /// One single-chamber proportional valve per chamber (SYNC: separate
    /// meter-in/meter-out); commands `u_a`, `u_b` \[V\].
    Separate,
    /// One 5/3 proportional valve for both chambers (VERT); command `u` \[V\].
    FiveThree,
}

/// The proportional valve(s), as `[plant.valve]` (both valves of the
/// separate topology are identical).
///
/// The spool opens fully at `u_min` and `u_max`, whichever is further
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
    /// Lowest command \[V\], finite, |u| <= 1000.
    pub u_min: f64,
    /// Highest command \[V\], > u_min, |u| <= 1000.
    pub u_max: f64,
    /// Neutral command \[V\], in (u_min, u_max).
    pub u_neutral: f64,
    /// Spool time constant (s), in [0, 1]; 0 = no lag (otherwise at least
    /// the RK4 step).
    pub tau: f64,
}

/// The largest load magnitude, `load` and a `load_step` value \[N\].
pub const LOAD_MAX_N: f64 = 1e5;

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
            u_min: c.u_min,
            u_max: c.u_max,
            u_neutral: c.u_neutral,
            tau: c.tau,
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
        check_closed(
            "leak_conductance_l_per_s_bar",
            self.leak_conductance_l_per_s_bar,
            0.0,
            c,
        )?;
        let lo = check_closed("u_min", self.u_min, -1e3, 1e3)?;
        check_range("u_max", self.u_max, lo, false, 1e3, true)?;
        check_range("u_neutral", self.u_neutral, lo, false, self.u_max, false)?;
        check_closed("tau", self.tau, 0.0, 1.0)?;
        Ok(())
    }

    /// The pneu-core valve config (assumes [`validate`](Self::validate) passed).
    pub fn to_core(&self, temperature_ref: f64) -> ProportionalValveConfig<f64> {
        let half = (self.u_max - self.u_neutral).max(self.u_neutral - self.u_min);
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
            u_neutral: self.u_neutral,
            u_min: self.u_min,
            u_max: self.u_max,
            x_max: X_MAX,
            tau: self.tau,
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
        check_closed("alpha_in", self.alpha_in, 1.0, 1.67)?;
        check_closed("alpha_out", self.alpha_out, 1.0, 1.67)?;
        check_closed("alpha", self.alpha, 1.0, 1.67)?;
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
    pub f_d: f64,
    /// Static friction F_s \[N\], in [f_d, 1e4].
    pub f_s: f64,
    /// Stribeck velocity v_s [m/s], in (0, 10].
    pub v_s: f64,
    /// tanh smoothing velocity eta [m/s], in (0, 10].
    pub eta: f64,
    /// Viscous coefficient f_v [N s/m], in [0, 1e5].
    pub f_v: f64,
}

impl StribeckParams {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), SimConfigError> {
        let fd = check_closed("f_d", self.f_d, 0.0, 1e4)?;
        check_closed("f_s", self.f_s, fd, 1e4)?;
        check_pos_max("v_s", self.v_s, 10.0)?;
        check_pos_max("eta", self.eta, 10.0)?;
        check_closed("f_v", self.f_v, 0.0, 1e5)?;
        Ok(())
    }

    /// The pneu-core config.
    pub fn to_core(&self) -> StribeckConfig<f64> {
        StribeckConfig {
            f_d: self.f_d,
            f_s: self.f_s,
            v_s: self.v_s,
            eta: self.eta,
            f_v: self.f_v,
        }
    }
}

/// Karnopp stick-slip friction with position-dependent static and Coulomb
/// levels (VERT eq. 14-15, [`Karnopp`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KarnoppParams {
    /// Velocity below which the piston counts as at rest [m/s], in (0, 1].
    pub deadband: f64,
    /// Viscous coefficient K_f [N s/m], in [0, 1e5].
    pub viscous: f64,
    /// Static level K_s(x): 1 to 8 `[x, force]` pairs (m, N), positions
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
                "must have 1 to {MAX_LEVELS} [x, force] pairs (m, N), got {}",
                table.len()
            ),
        ));
    }
    for (i, &(x, f)) in table.iter().enumerate() {
        check_closed(&format!("{key}[{i}][0]"), x, -1e3, 1e3)?;
        check_closed(&format!("{key}[{i}][1]"), f, 0.0, 1e4)?;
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
        check_pos_max("deadband", self.deadband, 1.0)?;
        check_closed("viscous", self.viscous, 0.0, 1e5)?;
        let config = KarnoppConfig {
            deadband: self.deadband,
            viscous: self.viscous,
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
    /// Position \[m\], in [0, stroke].
    pub x: f64,
    /// Velocity [m/s], in [-100, 100].
    pub v: f64,
    /// Chamber a pressure [Pa abs], between the exhaust and the supply.
    pub p_a: f64,
    /// Chamber b pressure [Pa abs], between the exhaust and the supply.
    pub p_b: f64,
}

/// The cylinder plant, as a `[plant]` section with `kind = "cylinder"`.
///
/// ```toml
/// [plant]
/// kind = "cylinder"
/// area = 4.909e-4             # both sides (rodless)
/// stroke = 0.5
/// dead_length = 0.01          # per side, end cap + tubing, volume / area
/// mass = 2.0
/// gravity = 0.0               # 9.80665: vertical, +x up
/// load = 0.0                  # external force against +x
/// supply_gauge_pa = 5.0e5
/// p_atm = 101325.0
/// temperature = 293.15
/// [plant.chamber]
/// alpha_in = 1.4
/// alpha_out = 1.0
/// alpha = 1.2
/// [plant.friction]
/// kind = "stribeck"
/// f_d = 30.0
/// f_s = 45.0
/// v_s = 0.015
/// eta = 1.0e-3
/// f_v = 60.0
/// [plant.valve]
/// topology = "separate"
/// conductance_l_per_s_bar = 2.6
/// b = 0.4
/// m = 0.5
/// laminar_ratio = 0.995
/// leak_conductance_l_per_s_bar = 0.026
/// u_min = 0.0
/// u_max = 10.0
/// u_neutral = 5.0
/// tau = 0.003
/// [plant.initial]
/// x = 0.1
/// v = 0.0
/// p_a = 301325.0
/// p_b = 301325.0
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderPlantConfig {
    /// Piston area A, both sides [m^2], in (0, 0.1].
    pub area: f64,
    /// Stroke L \[m\], in (0, 10].
    pub stroke: f64,
    /// Dead length Delta per side (dead volume / area, tubing included)
    /// \[m\], in (0, 1].
    pub dead_length: f64,
    /// Moving mass M (piston, slide, payload) \[kg\], in (0, 1000].
    pub mass: f64,
    /// Gravity component opposing +x [m/s^2], in [-20, 20].
    pub gravity: f64,
    /// Nominal external load F_w against +x \[N\], in [-1e5, 1e5] (fault
    /// target `load`).
    pub load: f64,
    /// Supply pressure, **gauge** (Pa), in (0, 2e6] (fault target `supply`).
    pub supply_gauge_pa: f64,
    /// Atmosphere = exhaust [Pa abs], in [5e4, 1.2e5].
    pub p_atm: f64,
    /// Supply (and chamber) temperature T_s \[K\], in [200, 400].
    pub temperature: f64,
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
            area: geometry.area,
            stroke: geometry.stroke,
            dead_length: geometry.dead_length,
            mass: 2.0,
            gravity: 0.0,
            load: 0.0,
            supply_gauge_pa: 5.0e5,
            p_atm: P_ATM,
            temperature: T_REF,
            chamber: ChamberParams::SYNC_PAPER,
            friction: FrictionParams::Stribeck(StribeckParams {
                f_d: 30.0,
                f_s: 45.0,
                v_s: 0.015,
                eta: 1.0e-3,
                f_v: 60.0,
            }),
            valve: ValveParams::mpye_5_1_8_hf(ValveTopology::Separate),
            initial: InitialState {
                x: 0.1,
                v: 0.0,
                p_a: P_ATM + 2.0e5,
                p_b: P_ATM + 2.0e5,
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
            mass,
            gravity: G,
            chamber: ChamberParams::ADIABATIC,
            friction: FrictionParams::Karnopp(KarnoppParams {
                deadband: 1.0e-4,
                viscous: 50.0,
                static_levels: vec![(0.0, 42.0), (0.25, 35.0), (0.5, 40.0)],
                coulomb_levels: vec![(0.0, 28.0), (0.25, 24.0), (0.5, 27.0)],
            }),
            valve: ValveParams::mpye_5_m5(ValveTopology::FiveThree),
            initial: InitialState {
                x: 0.1,
                v: 0.0,
                p_a: p_b + mass * G / base.area,
                p_b,
            },
            ..base
        }
    }

    /// Absolute supply pressure `p_atm + supply_gauge_pa` [Pa abs].
    pub fn supply_abs_pa(&self) -> f64 {
        self.p_atm + self.supply_gauge_pa
    }

    /// Checks every key; the error names it relative to `[plant]`
    /// (`friction.f_s`, `valve.b`) with the allowed range.
    pub fn validate(&self) -> Result<(), SimConfigError> {
        self.build_parts().map(|_| ())
    }

    pub(super) fn build_parts(&self) -> Result<Parts, SimConfigError> {
        check_pos_max("area", self.area, 0.1)?;
        let l = check_pos_max("stroke", self.stroke, 10.0)?;
        check_pos_max("dead_length", self.dead_length, 1.0)?;
        check_pos_max("mass", self.mass, 1000.0)?;
        check_closed("gravity", self.gravity, -20.0, 20.0)?;
        check_closed("load", self.load, -LOAD_MAX_N, LOAD_MAX_N)?;
        check_pos_max("supply_gauge_pa", self.supply_gauge_pa, 2e6)?;
        let atm = check_closed("p_atm", self.p_atm, 5e4, 1.2e5)?;
        let temp = check_closed("temperature", self.temperature, 200.0, 400.0)?;
        let p_s = self.supply_abs_pa();
        self.chamber.validate().map_err(|e| e.prefixed("chamber"))?;
        self.valve.validate().map_err(|e| e.prefixed("valve"))?;
        let init = &self.initial;
        let pre = |e: SimConfigError| e.prefixed("initial");
        check_closed("x", init.x, 0.0, l).map_err(pre)?;
        check_closed("v", init.v, -100.0, 100.0).map_err(pre)?;
        for (key, p) in [("p_a", init.p_a), ("p_b", init.p_b)] {
            check_closed(key, p, atm, p_s).map_err(|e| {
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
            area: self.area,
            stroke: self.stroke,
            dead_length: self.dead_length,
        })?;
        let piston = Piston::new(PistonConfig::rodless(self.area, self.mass, self.gravity))?;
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

/// The friction law a valid `[plant.friction]` builds.
#[derive(Debug, Clone)]
pub(super) enum Friction {
    Stribeck(Stribeck<f64>),
    Karnopp(Box<Karnopp<f64, MAX_LEVELS>>),
}

/// The valve stage a valid `[plant.valve]` builds.
#[derive(Debug, Clone, Copy)]
pub(super) enum Valves {
    Separate(ChamberValve<f64>),
    FiveThree(DirectionalValve<f64>),
}

/// The pneu-core parts of a valid configuration.
pub(super) struct Parts {
    pub(super) geometry: Cylinder<f64>,
    pub(super) piston: Piston<f64>,
    pub(super) chamber: Polytropic<f64>,
    pub(super) friction: Friction,
    pub(super) valve: Valves,
}
