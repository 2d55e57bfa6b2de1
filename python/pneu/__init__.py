"""pneu: pneumatic servo control from Python, on the Rust code of the firmware loop.

The scenarios of the simulator (``pneu.scenarios()``, ``pneu.simulate``,
``pneu.sweep``), its MCAP logs (``pneu.read_mcap``), paper-style plots
(``pneu.plot_log``, ``python -m pneu plot run.mcap -o figure.png``) and the
models (flows, valves, friction, hysteresis, estimators, controllers,
identification) of ``pneu.models``.

>>> import pneu
>>> "sync-step" in pneu.scenarios()
True
"""

from __future__ import annotations

from ._pneu import (
    ConfigError,
    FitError,
    LogError,
    PneuError,
    ScenarioNotFound,
    ScenarioParseError,
    SimulationError,
    __version__,
    scenario_toml,
    scenarios,
)
from .models import *  # noqa: F403
from .models import __all__ as _models_all

__all__ = [
    "ConfigError",
    "FitError",
    "LogError",
    "PneuError",
    "ScenarioNotFound",
    "ScenarioParseError",
    "SimulationError",
    "__version__",
    "scenario_toml",
    "scenarios",
    *_models_all,
]
