# Hand-written stub of the extension module pneu._pneu (crates/pneu-py),
# checked against the compiled module by `python -m mypy.stubtest pneu._pneu`
# in scripts/test.sh. Sections: errors, simulation (crates/pneu-py/src/
# errors.rs, sim.rs), then the models (crates/pneu-py/src/models/).

__version__: str

# --- errors (errors.rs) ---

class PneuError(Exception): ...

class ConfigError(PneuError, ValueError):
    key: str
    reason: str
    kind: str

class ScenarioParseError(ConfigError): ...

class ScenarioNotFound(PneuError, KeyError):
    name: str

class SimulationError(PneuError, RuntimeError):
    t_s: float
    component: str
    ticks: int

class LogError(PneuError, OSError): ...

class FitError(PneuError, RuntimeError):
    kind: str

# --- simulation (sim.rs) ---

def scenarios() -> list[str]: ...
def scenario_toml(name: str) -> str: ...

# --- models (models/) ---
