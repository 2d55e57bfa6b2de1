//! The built-in scenarios: the files under `scenarios/` at the repository
//! root, embedded in the binary.

use crate::config::Override;
use crate::scenario::{ScenarioConfig, ScenarioError};

/// The scenario `pneu-sim run` runs without arguments.
pub const DEFAULT_SCENARIO: &str = "sync-step";

/// One built-in scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Builtin {
    /// Its name (the file's `name` key).
    pub name: &'static str,
    /// The file, as shipped (with its comments).
    pub toml: &'static str,
}

/// `Builtin`s of the files `scenarios/NAME.toml`, one per name given.
macro_rules! builtins {
    ($($name:literal),* $(,)?) => {
        &[$(Builtin {
            name: $name,
            toml: include_str!(concat!("../../../../scenarios/", $name, ".toml")),
        }),*]
    };
}

/// Every built-in scenario, in the order `pneu-sim list` prints them.
pub const BUILTIN: &[Builtin] = builtins!(
    "reference-cylinder",
    "vertical-poly",
    "soft-rotary",
    "sync-step",
);

/// The built-in scenario called `name`.
pub fn builtin(name: &str) -> Option<&'static Builtin> {
    BUILTIN.iter().find(|b| b.name == name)
}

/// Reads the built-in scenario `name` with `overrides` applied.
pub fn load_builtin(name: &str, overrides: &[Override]) -> Result<ScenarioConfig, ScenarioError> {
    let b = builtin(name).ok_or_else(|| ScenarioError::Unknown {
        name: name.to_owned(),
    })?;
    ScenarioConfig::from_toml(b.toml, overrides)
}
