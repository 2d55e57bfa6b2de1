"""pneu: pneumatic servo control from Python, on the Rust code of the firmware loop.

The scenarios of the simulator (``pneu.scenarios()``, ``pneu.simulate``,
``pneu.sweep``), calibration of a scenario's plant to recordings of a rig
(``pneu.calibrate``), the simulator's MCAP logs (``pneu.read_mcap``), paper-style plots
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
from .logs import McapLog, read_mcap
from .recording import Recording, RecordingError, read_recording
from .calibrate import CalibrationResult, Param, calibrate
from .identifiability import Diagnostic
from . import models as _models
from .models import *  # noqa: F403
from .plot import plot_log, plot_signals
from .sim import SimResult, simulate, sweep

__all__ = [
    "CalibrationResult",
    "ConfigError",
    "Diagnostic",
    "FitError",
    "LogError",
    "McapLog",
    "Param",
    "PneuError",
    "Recording",
    "RecordingError",
    "ScenarioNotFound",
    "ScenarioParseError",
    "SimulationError",
    "SimResult",
    "__version__",
    "calibrate",
    "plot_log",
    "plot_signals",
    "read_mcap",
    "read_recording",
    "scenario_toml",
    "scenarios",
    "simulate",
    "sweep",
    # The model bindings (pneu.models) are re-exported as they list them.
    *getattr(_models, "__all__", []),
]
