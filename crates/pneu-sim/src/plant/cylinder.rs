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
//!   F_f`, with `g` the gravity component opposing +x (`gravity`: 0
//!   horizontal, 9.80665 vertical with +x up) and `F_w` the external load
//!   (`load`, a fault target);
//! - friction `F_f`: [`Stribeck`](pneu_core::friction::Stribeck) (SYNC eq. 2, correction C2) or
//!   [`Karnopp`](pneu_core::friction::Karnopp) stick-slip with position-dependent levels (VERT eq.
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
//!   [`ChamberValve`](pneu_core::valve::ChamberValve)s (`topology = "separate"`, commands `u_a`, `u_b`) or one
//!   [`DirectionalValve`](pneu_core::valve::DirectionalValve) (`topology = "five_three"`, command `u`); each
//!   edge flow is bidirectional (a chamber above supply pressure flows back);
//! - spool lag `tau X' + X = k_v (u - u_n)` (the law of
//!   [`pneu_core::valve::SpoolLag`], integrated here as a state so the
//!   spool moves inside a control period); `tau = 0` follows the command
//!   at once (the spool states then stay 0);
//! - `m_supply' = q from the supply` (signed: back flow into the supply
//!   counts negative): the air mass drawn from the supply, reported as the
//!   `air_mass_kg` metric.
//!
//! Pressures: the papers give supply pressures without saying gauge or
//! absolute; Festo catalogues use gauge, so `supply_gauge_pa` is gauge and
//! the model uses `p_s = p_atm + supply_gauge_pa` [Pa abs]. The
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

use crate::error::SimConfigError;
use crate::metrics::{MetricSpec, Source};
use crate::plant::{command, non_positive_pressure, OutsideDomain, PlantModel};
use crate::rk4::{Diverged, Rk4, System};
use pneu_core::chamber::{Cylinder, Polytropic};
use pneu_core::friction::{FrictionModel, Piston};

mod config;

pub use config::{
    ChamberParams, CylinderPlantConfig, FrictionParams, InitialState, KarnoppParams,
    StribeckParams, ValveParams, ValveTopology, LOAD_MAX_N, MAX_LEVELS,
};
use config::{Friction, Valves};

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

const STATE_NAMES: [&str; STATES] = ["x", "v", "p_a", "p_b", "m_supply", "spool_a", "spool_b"];
const SIGNALS_SEPARATE: [&str; 8] = [
    "x", "v", "p_a", "p_b", "p_s", "m_supply", "spool_a", "spool_b",
];
const SIGNALS_FIVE_THREE: [&str; 7] = ["x", "v", "p_a", "p_b", "p_s", "m_supply", "spool"];
const COMMANDS_SEPARATE: [&str; 2] = ["u_a", "u_b"];
const COMMANDS_FIVE_THREE: [&str; 1] = ["u"];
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
            inv_tau: if config.valve.tau > 0.0 {
                1.0 / config.valve.tau
            } else {
                0.0
            },
            temperature: config.temperature,
            supply: config.supply_abs_pa(),
            exhaust: config.p_atm,
            load: config.load,
            v_start: config.initial.v,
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
        [i.x, i.v, i.p_a, i.p_b, 0.0, 0.0, 0.0]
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
        let l = self.config.stroke;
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
        vec![self.model.config.load]
    }

    fn supply_names(&self) -> &[&'static str] {
        &["supply"]
    }

    fn nominal_supplies(&self) -> Vec<f64> {
        vec![self.model.config.supply_abs_pa()]
    }

    fn atmosphere(&self) -> f64 {
        self.model.config.p_atm
    }

    fn set_boundary(&mut self, loads: &[f64], supplies: &[f64]) {
        let load = loads.first().copied().unwrap_or(self.model.config.load);
        let supply = supplies
            .first()
            .copied()
            .unwrap_or(self.model.config.supply_abs_pa());
        self.model.set_boundary(supply, load);
    }

    fn state_names(&self) -> &[&'static str] {
        &STATE_NAMES
    }

    /// Every command over the valve's `[u_min, u_max]`.
    fn command_ranges(&self) -> Vec<[f64; 2]> {
        let v = &self.model.config.valve;
        vec![[v.u_min, v.u_max]; self.command_names().len()]
    }

    /// `load`: the range of `load`.
    fn load_ranges(&self) -> Vec<[f64; 2]> {
        vec![[-LOAD_MAX_N, LOAD_MAX_N]]
    }

    /// `p_a` and `p_b` must stay above 0 Pa absolute.
    fn outside_domain(&self) -> Option<OutsideDomain> {
        non_positive_pressure(&self.state, &[PA, PB])
    }

    fn check_step(&self, h: f64) -> Result<(), SimConfigError> {
        let tau = self.model.config.valve.tau;
        if tau > 0.0 && tau < h {
            return Err(SimConfigError::new(
                "valve.tau",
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
