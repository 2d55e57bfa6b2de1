//! Two rodless cylinders side by side (SYNC Fig. 2): two independent
//! [`CylinderPlant`]s, each with its own parameters, valves, supply and
//! load, integrated over the same control periods with the same RK4 grid.
//!
//! The two cylinders are not coupled mechanically (SYNC's slides carry
//! separate loads; only the controller couples them, through the
//! synchronisation term). Each keeps every property of
//! [`crate::plant::cylinder`] (end stops, physical pressure band, supply air
//! mass).
//!
//! Names: every signal, command, load, supply and state component of
//! cylinder `i` is the single-cylinder name prefixed `cyl{i}_`
//! (`cyl1_x`, `cyl2_p_a`, commands `cyl1_valve_a`, `cyl1_valve_b`,
//! `cyl2_valve_a`, `cyl2_valve_b`: the chamber-A and chamber-B valve
//! voltages). The prefix is `cyl1_` and not `cyl1.` because plant signals
//! are log field names (`[A-Za-z_][A-Za-z0-9_]*`, plain Foxglove paths);
//! the summary keys use the dotted `cyl1.` form.
//!
//! Both cylinders must use the separate-valve topology (one valve per
//! chamber, SYNC).

use crate::error::SimConfigError;
use crate::metrics::{MetricSpec, Source};
use crate::plant::cylinder::{CylinderPlant, CylinderPlantConfig, ValveTopology, STATES};
use crate::plant::{OutsideDomain, PlantModel};
use crate::rk4::{Diverged, Rk4};
use serde::{Deserialize, Serialize};

/// The names of both cylinders: each single-cylinder name prefixed
/// `cyl1_`, then each prefixed `cyl2_`.
macro_rules! both {
    ($($name:literal),*) => {
        [$(concat!("cyl1_", $name)),*, $(concat!("cyl2_", $name)),*]
    };
}

const SIGNALS: [&str; 16] = both!("x", "v", "p_a", "p_b", "p_s", "m_supply", "spool_a", "spool_b");
const COMMANDS: [&str; 4] = both!("valve_a", "valve_b");
const LOADS: [&str; 2] = both!("load");
const SUPPLIES: [&str; 2] = both!("supply");
const STATE_NAMES: [&str; 2 * STATES] =
    both!("x", "v", "p_a", "p_b", "m_supply", "spool_a", "spool_b");
/// Signals per cylinder (the single-cylinder separate-valve list).
const PER: usize = 8;

/// The pair, as a `[plant]` section with `kind = "cylinder_pair"` and one
/// [`CylinderPlantConfig`] table per cylinder (`[plant.cyl1]`,
/// `[plant.cyl2]`, each with its `chamber`, `friction`, `valve` and
/// `initial` sub-tables).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderPairConfig {
    /// Cylinder 1's true parameters.
    pub cyl1: CylinderPlantConfig,
    /// Cylinder 2's true parameters.
    pub cyl2: CylinderPlantConfig,
}

impl CylinderPairConfig {
    /// Checks both cylinders (keys `cyl1.friction.f_d`, ...) and that each
    /// has one valve per chamber (`cyl1.valve.topology`).
    pub fn validate(&self) -> Result<(), SimConfigError> {
        for (name, c) in [("cyl1", &self.cyl1), ("cyl2", &self.cyl2)] {
            c.validate().map_err(|e| e.prefixed(name))?;
            if c.valve.topology != ValveTopology::Separate {
                return Err(SimConfigError::new(
                    format!("{name}.valve.topology"),
                    "must be \"separate\" (one valve per chamber, SYNC)",
                ));
            }
        }
        Ok(())
    }
}

/// Two cylinder plants (module doc).
#[derive(Debug, Clone)]
pub struct CylinderPairPlant {
    cylinders: [CylinderPlant; 2],
}

impl CylinderPairPlant {
    /// Validates `config` ([`CylinderPairConfig::validate`]) and starts both
    /// cylinders from their initial states.
    pub fn new(config: &CylinderPairConfig) -> Result<Self, SimConfigError> {
        config.validate()?;
        Ok(Self {
            cylinders: [
                CylinderPlant::new(&config.cyl1).map_err(|e| e.prefixed("cyl1"))?,
                CylinderPlant::new(&config.cyl2).map_err(|e| e.prefixed("cyl2"))?,
            ],
        })
    }

    /// The two cylinders.
    pub fn cylinders(&self) -> &[CylinderPlant; 2] {
        &self.cylinders
    }

    /// `per_cylinder` of cylinder 1, then of cylinder 2.
    fn both(&self, per_cylinder: fn(&CylinderPlant) -> Vec<f64>) -> Vec<f64> {
        self.cylinders.iter().flat_map(per_cylinder).collect()
    }
}

impl PlantModel for CylinderPairPlant {
    fn signal_names(&self) -> &[&'static str] {
        &SIGNALS
    }

    fn read_signals(&self, out: &mut [f64]) {
        let (a, b) = out.split_at_mut(PER.min(out.len()));
        self.cylinders[0].read_signals(a);
        self.cylinders[1].read_signals(b);
    }

    fn command_names(&self) -> &[&'static str] {
        &COMMANDS
    }

    fn load_names(&self) -> &[&'static str] {
        &LOADS
    }

    fn nominal_loads(&self) -> Vec<f64> {
        self.both(PlantModel::nominal_loads)
    }

    fn supply_names(&self) -> &[&'static str] {
        &SUPPLIES
    }

    fn nominal_supplies(&self) -> Vec<f64> {
        self.both(PlantModel::nominal_supplies)
    }

    /// Cylinder 1's atmosphere (a supply drop of either cylinder goes to it).
    fn atmosphere(&self) -> f64 {
        self.cylinders[0].atmosphere()
    }

    fn set_boundary(&mut self, loads: &[f64], supplies: &[f64]) {
        for (i, c) in self.cylinders.iter_mut().enumerate() {
            let l = loads.get(i).map_or(&[][..], std::slice::from_ref);
            let s = supplies.get(i).map_or(&[][..], std::slice::from_ref);
            c.set_boundary(l, s);
        }
    }

    /// Cylinder 1's commands, then cylinder 2's.
    fn command_ranges(&self) -> Vec<[f64; 2]> {
        self.cylinders
            .iter()
            .flat_map(PlantModel::command_ranges)
            .collect()
    }

    /// Cylinder 1's load, then cylinder 2's.
    fn load_ranges(&self) -> Vec<[f64; 2]> {
        self.cylinders
            .iter()
            .flat_map(PlantModel::load_ranges)
            .collect()
    }

    /// Cylinder 1's signals, then cylinder 2's (each padded to its eight
    /// signals, as [`read_signals`](PlantModel::read_signals) lays them out).
    fn signal_spans(&self) -> Vec<Option<f64>> {
        self.cylinders
            .iter()
            .flat_map(|c| {
                let mut spans = c.signal_spans();
                spans.resize(PER, None);
                spans
            })
            .collect()
    }

    /// Cylinder 1's pressures, then cylinder 2's (offset by its seven
    /// states).
    fn outside_domain(&self) -> Option<OutsideDomain> {
        self.cylinders[0].outside_domain().or_else(|| {
            self.cylinders[1].outside_domain().map(|o| OutsideDomain {
                component: o.component + STATES,
                ..o
            })
        })
    }

    fn state_names(&self) -> &[&'static str] {
        &STATE_NAMES
    }

    fn check_step(&self, h: f64) -> Result<(), SimConfigError> {
        self.cylinders[0]
            .check_step(h)
            .map_err(|e| e.prefixed("cyl1"))?;
        self.cylinders[1]
            .check_step(h)
            .map_err(|e| e.prefixed("cyl2"))
    }

    /// Advances cylinder 1, then cylinder 2, over the same period; a
    /// missing command is NaN (that valve goes to its neutral spool). A
    /// divergence of cylinder 2 reports its component index offset by the
    /// seven states of cylinder 1.
    fn advance(&mut self, rk: &Rk4, t0: f64, commands: &[f64]) -> Result<(), Diverged> {
        let pick = |i: usize| crate::plant::command(commands, i);
        self.cylinders[0].advance(rk, t0, &[pick(0), pick(1)])?;
        self.cylinders[1]
            .advance(rk, t0, &[pick(2), pick(3)])
            .map_err(|d| Diverged {
                t: d.t,
                component: d.component + STATES,
            })
    }

    /// `cyl1.air_mass_kg`, `cyl2.air_mass_kg`: the air each cylinder drew
    /// from its supply over the run.
    fn metrics(&self) -> Vec<MetricSpec> {
        vec![
            MetricSpec::final_value("cyl1.air_mass_kg", Source::Plant("cyl1_m_supply".into())),
            MetricSpec::final_value("cyl2.air_mass_kg", Source::Plant("cyl2_m_supply".into())),
        ]
    }
}

#[cfg(test)]
mod tests;
