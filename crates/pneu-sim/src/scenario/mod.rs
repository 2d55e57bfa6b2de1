//! Scenarios: a TOML file that names a plant, its sensors, faults, a
//! controller and a reference, and the run loop that plays it.
//!
//! # File format
//!
//! ```toml
//! name = "reference-cylinder"        # [A-Za-z0-9_-], 1 to 64 characters
//! description = "..."
//! duration_s = 1.0                   # (0, 1e6], a whole number of ticks
//! seed = 1                           # master seed of every noise source
//!
//! [rk4]                              # crate::rk4::Rk4Config
//! control_rate_hz = 1000.0
//! substeps = 10
//!
//! [plant]                            # PlantConfig: kind + the plant's keys
//! kind = "reference_cylinder"
//! ...
//!
//! [sensors.x]                        # crate::sensor::SensorConfig, one per
//! noise_std = 0.0                    # measured plant signal (absent: ideal)
//!
//! [[faults]]                         # crate::fault::FaultEventConfig
//! ...
//!
//! [controller]                       # ControllerConfig: kind + its keys
//! kind = "reference_pd"
//! ...
//!
//! [reference]                        # ReferenceConfig: kind + its keys
//! kind = "sine"
//! ...
//! ```
//!
//! A scenario may also list **cases** (sub-runs):
//!
//! ```toml
//! [cases."a1.fixed"]                 # name: [A-Za-z0-9_.-], 1 to 32 characters
//! controller = { volume_mode = "fixed" }
//!
//! [cases."b2.variable"]
//! plant = { load = 0.5 }
//! faults = [{ kind = "load_step", target = "torque", start_s = 4.0, value = 0.9 }]
//! ```
//!
//! Each case is the scenario with its patch table deep-merged ([`deep_merge`]:
//! tables merge key by key, anything else, arrays included, replaces);
//! [`run_cases`] plays them in name order and merges their summaries, each
//! metric key prefixed with the case name (`a1.fixed.rotation_rmse_deg`);
//! the command writes one log per case (`soft-rotary.a1.fixed.mcap`).
//! `--set` overrides apply to the base before expansion (a case's patch
//! wins over them for the keys it sets; dotted case names cannot be
//! reached by `--set` paths).
//!
//! Every table rejects unknown keys; errors name the dotted key path
//! (`plant.friction.f_d`, `faults[0].end_s`) and the allowed range. The
//! built-in scenarios are the files under `scenarios/` at the repository
//! root, embedded in the binary ([`builtin`]).
//!
//! # Extension points (for the sync-step, vertical-poly and soft-rotary
//! scenarios)
//!
//! - a plant: a variant of [`PlantConfig`] whose `build` returns a
//!   `Box<dyn` [`crate::plant::PlantModel`]`>`;
//! - a controller: a variant of [`ControllerConfig`] whose `build` returns a
//!   `Box<dyn` [`Controller`]`>`; the controller names the measurements it
//!   reads, its estimates and diagnostics, and the figures of merit
//!   ([`MetricSpec`]) that go into `summary.json`;
//! - a reference: a variant of [`ReferenceConfig`] returning a
//!   `Box<dyn` [`Reference`]`>`.
//!
//! The loop itself ([`Simulation`]) needs no change for a new kind.

pub mod builtin;
pub mod controller;
pub mod reference;
pub mod run;

pub use crate::config::deep_merge;
pub use crate::metrics::{MetricSignal, MetricSpec, Sampling, Source};
pub use controller::fsbasmc::{FsbasmcController, FsbasmcControllerConfig};
pub use controller::reference_pd::{ReferencePd, ReferencePdConfig};
pub use controller::replay::{ReplayController, ReplayControllerConfig};
pub use controller::soft_rotary::{SoftRotaryController, SoftRotaryControllerConfig};
pub use controller::sync_pair::{SyncPairController, SyncPairControllerConfig};
pub use controller::{ControlBuffers, ControlInput, ControlOutput, Controller, ControllerContext};
pub use reference::{
    Reference, ReferenceConfig, Sine, SineConfig, SmoothStepRef, SmoothStepRefConfig,
};
pub use run::{
    case_log_path, run_cases, RunError, RunOptions, RunSummary, Simulation, FAULTS_ACTIVE_FIELD,
};

use crate::config::{self, check_pos_max, Override};
use crate::error::SimConfigError;
use crate::fault::FaultEventConfig;
use crate::plant::cylinder::{CylinderPlant, CylinderPlantConfig};
use crate::plant::pair::{CylinderPairConfig, CylinderPairPlant};
use crate::plant::reference::{ReferenceCylinderConfig, ReferenceCylinderPlant};
use crate::plant::soft_rotary::{SoftRotaryPlant, SoftRotaryPlantConfig};
use crate::plant::PlantModel;
use crate::rk4::Rk4Config;
use crate::sensor::SensorConfig;
use crate::text::excerpt;
use serde::{Deserialize, Deserializer, Serialize};
use std::collections::BTreeMap;
use std::fmt;

/// Longest duration a scenario may ask for (s).
pub const MAX_DURATION_S: f64 = crate::fault::MAX_TIME_S;

/// A scenario file (module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioConfig {
    /// The scenario's name: 1 to 64 characters of `[A-Za-z0-9_-]` (it names
    /// the default output files).
    pub name: String,
    /// Free text.
    pub description: String,
    /// Simulated time (s), in (0, 1e6]; rounded to a whole number of control
    /// periods (at least one).
    pub duration_s: f64,
    /// Master seed: each sensor's noise and each fault's spikes draw from
    /// their own stream derived from it.
    pub seed: u64,
    /// Control rate and RK4 substeps.
    pub rk4: Rk4Config,
    /// The plant.
    pub plant: PlantConfig,
    /// Sensor models by measured plant signal (`[sensors.x]`); a signal the
    /// controller reads without an entry gets an ideal sensor.
    #[serde(default)]
    pub sensors: BTreeMap<String, SensorConfig>,
    /// Injected faults.
    #[serde(default)]
    pub faults: Vec<FaultEventConfig>,
    /// The controller.
    pub controller: ControllerConfig,
    /// The reference trajectory.
    pub reference: ReferenceConfig,
    /// Sub-runs (`[cases.NAME]`, see [`ScenarioConfig::expand_cases`]):
    /// each is a patch table deep-merged into this scenario; the runner
    /// plays every case and prefixes its metric keys with `NAME.` (empty:
    /// one plain run).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub cases: BTreeMap<String, toml::Table>,
}

/// A scenario that could not be read.
#[derive(Debug, Clone, PartialEq)]
pub enum ScenarioError {
    /// Not valid TOML (the message has the line and column).
    Parse(String),
    /// A key is missing, unknown, of the wrong type or out of range.
    Invalid(SimConfigError),
    /// No built-in scenario has that name.
    Unknown {
        /// The name asked for.
        name: String,
    },
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScenarioError::Parse(m) => write!(f, "the scenario is not valid TOML: {m}"),
            ScenarioError::Invalid(e) => e.fmt(f),
            ScenarioError::Unknown { name } => {
                let names: Vec<&str> = builtin::BUILTIN.iter().map(|b| b.name).collect();
                write!(
                    f,
                    "no built-in scenario `{}` (built in: {}); a file name must end in .toml",
                    excerpt(name),
                    names.join(", ")
                )
            }
        }
    }
}

impl std::error::Error for ScenarioError {}

impl From<SimConfigError> for ScenarioError {
    fn from(e: SimConfigError) -> Self {
        ScenarioError::Invalid(e)
    }
}

impl ScenarioConfig {
    /// Parses a scenario from TOML text, applies the `--set` overrides to
    /// the parsed tree (before any type or range check), deserialises it and
    /// checks the top-level keys ([`validate`](Self::validate)). The plant,
    /// sensors, faults, controller and reference are checked in full by
    /// [`Simulation::new`].
    pub fn from_toml(text: &str, overrides: &[Override]) -> Result<Self, ScenarioError> {
        let mut table: toml::Table =
            toml::from_str(text).map_err(|e| ScenarioError::Parse(e.to_string()))?;
        for o in overrides {
            o.apply(&mut table)?;
        }
        let config: Self = config::deserialize(table)?;
        config.validate()?;
        Ok(config)
    }

    /// The configuration as TOML (what the log's metadata records: the file
    /// with every override applied).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# not serialisable: {e}\n"))
    }

    /// Checks the top-level keys: `name`, `duration_s` and the `[rk4]`
    /// section, and that the duration holds at least one tick.
    pub fn validate(&self) -> Result<(), SimConfigError> {
        let ok = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
        if self.name.is_empty() || self.name.len() > 64 || !self.name.chars().all(ok) {
            return Err(SimConfigError::new(
                "name",
                format!(
                    "must be 1 to 64 characters of [A-Za-z0-9_-], got `{}`",
                    excerpt(&self.name)
                ),
            ));
        }
        check_pos_max("duration_s", self.duration_s, MAX_DURATION_S)?;
        self.rk4.validate().map_err(|e| e.prefixed("rk4"))?;
        if self.ticks() == 0 {
            return Err(SimConfigError::new(
                "duration_s",
                format!(
                    "must hold at least one control period (1 / {} s), got {}",
                    crate::error::Num(self.rk4.control_rate_hz),
                    crate::error::Num(self.duration_s)
                ),
            ));
        }
        Ok(())
    }

    /// The runs this scenario stands for: itself (name `""`) when it has no
    /// `cases`, else one config per case, in name order: this scenario
    /// without `cases`, with the case's patch table deep-merged
    /// ([`deep_merge`]), validated ([`validate`](Self::validate)). A case
    /// name is 1 to 32 characters of `[A-Za-z0-9_.-]` (it prefixes metric
    /// keys: `a1.fixed` gives `a1.fixed.rotation_rmse_deg`); errors in a
    /// patch name `cases.NAME.key`.
    pub fn expand_cases(&self) -> Result<Vec<(String, ScenarioConfig)>, SimConfigError> {
        if self.cases.is_empty() {
            return Ok(vec![(String::new(), self.clone())]);
        }
        let mut base_cfg = self.clone();
        base_cfg.cases.clear();
        let base = toml::Table::try_from(&base_cfg)
            .map_err(|e| SimConfigError::new("cases", format!("cannot expand: {e}")))?;
        let ok = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.';
        let mut out = Vec::with_capacity(self.cases.len());
        for (name, patch) in &self.cases {
            let key = format!("cases.{name}");
            if name.is_empty() || name.len() > 32 || !name.chars().all(ok) {
                return Err(SimConfigError::new(
                    "cases",
                    format!(
                        "a case name must be 1 to 32 characters of [A-Za-z0-9_.-], got `{}`",
                        excerpt(name)
                    ),
                ));
            }
            if patch.contains_key("cases") || patch.contains_key("name") {
                return Err(SimConfigError::new(
                    key,
                    "a case may not set `cases` or `name`",
                ));
            }
            let mut t = base.clone();
            deep_merge(&mut t, patch);
            let c: ScenarioConfig = config::deserialize(t).map_err(|e| e.prefixed(&key))?;
            c.validate().map_err(|e| e.prefixed(&key))?;
            out.push((name.clone(), c));
        }
        Ok(out)
    }

    /// Number of control ticks: `round(duration_s * control_rate_hz)`.
    pub fn ticks(&self) -> u64 {
        let n = (self.duration_s * self.rk4.control_rate_hz).round();
        if n.is_finite() && n >= 0.0 {
            n as u64
        } else {
            0
        }
    }
}

/// The plant of a scenario, as `[plant]` with `kind = "..."`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PlantConfig {
    /// Rodless cylinder with its valve stage ([`crate::plant::cylinder`]).
    Cylinder(CylinderPlantConfig),
    /// The reference-cylinder benchmark model (docs/reference-cylinder.md, [`crate::plant::reference`]).
    ReferenceCylinder(ReferenceCylinderConfig),
    /// The soft rotary actuator of SOFT ([`crate::plant::soft_rotary`]).
    SoftRotary(SoftRotaryPlantConfig),
    /// Two cylinders of SYNC ([`crate::plant::pair`]).
    CylinderPair(Box<CylinderPairConfig>),
}

impl PlantConfig {
    /// The TOML spellings of the kinds.
    pub const KINDS: &'static [&'static str] = &[
        "cylinder",
        "reference_cylinder",
        "soft_rotary",
        "cylinder_pair",
    ];

    /// The kind's TOML spelling (`"cylinder"`).
    pub fn kind(&self) -> &'static str {
        match self {
            PlantConfig::Cylinder(_) => "cylinder",
            PlantConfig::ReferenceCylinder(_) => "reference_cylinder",
            PlantConfig::SoftRotary(_) => "soft_rotary",
            PlantConfig::CylinderPair(_) => "cylinder_pair",
        }
    }

    /// Validates the section (keys relative to `[plant]`) and builds the plant.
    pub fn build(&self) -> Result<Box<dyn PlantModel>, SimConfigError> {
        Ok(match self {
            PlantConfig::Cylinder(c) => Box::new(CylinderPlant::new(c)?),
            PlantConfig::ReferenceCylinder(c) => Box::new(ReferenceCylinderPlant::new(c)?),
            PlantConfig::SoftRotary(c) => Box::new(SoftRotaryPlant::new(c)?),
            PlantConfig::CylinderPair(c) => Box::new(CylinderPairPlant::new(c)?),
        })
    }
}

impl<'de> Deserialize<'de> for PlantConfig {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        config::deserialize_tagged(d, Self::KINDS, |kind, rest| match kind {
            "cylinder" => config::variant(rest).map(PlantConfig::Cylinder),
            "soft_rotary" => config::variant(rest).map(PlantConfig::SoftRotary),
            "cylinder_pair" => {
                config::variant(rest).map(|c| PlantConfig::CylinderPair(Box::new(c)))
            }
            _ => config::variant(rest).map(PlantConfig::ReferenceCylinder),
        })
    }
}

/// The controller of a scenario, as `[controller]` with `kind = "..."`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ControllerConfig {
    /// The PD of the reference-cylinder benchmark.
    ReferencePd(ReferencePdConfig),
    /// FSBASMC + H-infinity of VERT ([`controller::fsbasmc`]).
    Fsbasmc(FsbasmcControllerConfig),
    /// The soft-rotary ARC of SOFT ([`controller::soft_rotary`]).
    SoftRotary(Box<SoftRotaryControllerConfig>),
    /// SYNC's two ARC controllers with synchronisation
    /// ([`controller::sync_pair`]).
    SyncPair(Box<SyncPairControllerConfig>),
    /// Open-loop replay of recorded commands ([`controller::replay`]).
    Replay(ReplayControllerConfig),
}

impl ControllerConfig {
    /// The TOML spellings of the kinds.
    pub const KINDS: &'static [&'static str] = &[
        "reference_pd",
        "fsbasmc",
        "soft_rotary",
        "sync_pair",
        "replay",
    ];

    /// Validates the section (keys relative to `[controller]`) and builds the
    /// controller for the scenario described by `ctx`.
    pub fn build(
        &self,
        ctx: &ControllerContext<'_>,
    ) -> Result<Box<dyn Controller>, SimConfigError> {
        Ok(match self {
            ControllerConfig::ReferencePd(c) => Box::new(ReferencePd::new(c, ctx)?),
            ControllerConfig::Fsbasmc(c) => Box::new(FsbasmcController::new(c, ctx)?),
            ControllerConfig::SoftRotary(c) => Box::new(SoftRotaryController::new(c, ctx)?),
            ControllerConfig::SyncPair(c) => Box::new(SyncPairController::new(c, ctx)?),
            ControllerConfig::Replay(c) => Box::new(ReplayController::new(c, ctx)?),
        })
    }
}

impl<'de> Deserialize<'de> for ControllerConfig {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        config::deserialize_tagged(d, Self::KINDS, |kind, rest| match kind {
            "fsbasmc" => FsbasmcControllerConfig::from_table(rest).map(ControllerConfig::Fsbasmc),
            "soft_rotary" => SoftRotaryControllerConfig::from_table(rest)
                .map(|c| ControllerConfig::SoftRotary(Box::new(c))),
            "sync_pair" => SyncPairControllerConfig::from_table(rest)
                .map(|c| ControllerConfig::SyncPair(Box::new(c))),
            "replay" => config::variant(rest).map(ControllerConfig::Replay),
            _ => config::variant(rest).map(ControllerConfig::ReferencePd),
        })
    }
}

#[cfg(test)]
mod tests;
