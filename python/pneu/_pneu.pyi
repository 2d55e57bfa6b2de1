# Hand-written stub of the extension module pneu._pneu (crates/pneu-py),
# checked against the compiled module by `python -m mypy.stubtest pneu._pneu`
# in scripts/test.sh. Sections: errors, simulation (crates/pneu-py/src/
# errors.rs, sim.rs), then the models (crates/pneu-py/src/models/).

import os
from collections.abc import Mapping
from typing import Any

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
def _simulate(
    scenario: str | os.PathLike[str],
    overrides: Mapping[str, Any] | None = None,
    *,
    duration: float | None = None,
    out: str | os.PathLike[str] | None = None,
    record: bool = True,
) -> dict[str, Any]: ...

# --- models (models/) ---

from typing import Any, Literal, final

import numpy as np
import numpy.typing as npt
from typing_extensions import Self, disjoint_base

# pyo3 keeps the module's `__all__`: every name added to the module, in
# the order errors.rs, sim.rs, models/ add them (stubtest compares it).
__all__ = [
    "__version__",
    "PneuError",
    "ConfigError",
    "ScenarioParseError",
    "ScenarioNotFound",
    "SimulationError",
    "LogError",
    "FitError",
    "scenarios",
    "scenario_toml",
    "_simulate",
    "Iso6358",
    "Orifice",
    "ProportionalValve",
    "PwmValve",
    "Stribeck",
    "Mpi",
    "Rls",
    "Projection",
    "_fit_pwm_valve",
    "_fit_stribeck",
    "Controller",
    "ControlStep",
]

_Arr = npt.NDArray[np.float64]
_In = npt.ArrayLike
_Out = Any  # float for scalar arguments, else a float64 array
_Flag = Any  # bool for scalar arguments, else a bool array
_Measurements = list[float | None] | tuple[float | None, ...]
_Reference = list[float] | tuple[float, ...]

@final
class Iso6358:
    def __new__(
        cls,
        conductance: float,
        b: float,
        *,
        m: float = 0.5,
        laminar_ratio: float = 1.0,
        t_ref: float = 293.15,
        rho_ref: float = 1.185,
    ) -> Iso6358: ...
    @property
    def conductance(self) -> float: ...
    @property
    def b(self) -> float: ...
    @property
    def m(self) -> float: ...
    @property
    def laminar_ratio(self) -> float: ...
    @property
    def t_ref(self) -> float: ...
    @property
    def rho_ref(self) -> float: ...
    def flow_function(self, ratio: _In) -> _Out: ...
    def mass_flow(self, p_up: _In, p_down: _In, temp: float = 293.15) -> _Out: ...
    def mass_flow_bidir(self, p1: _In, p2: _In, temp: float = 293.15) -> _Out: ...

@final
class Orifice:
    def __new__(
        cls, a_e: float, c_q: float, b: float, *, lam: float = 1.0, gamma: float = 1.4, r_gas: float = 287.0
    ) -> Orifice: ...
    @property
    def sonic_parameter(self) -> float: ...
    @property
    def c_t(self) -> float: ...
    def equivalent_conductance(self, rho_ref: float = 1.185, t_ref: float = 293.15) -> float: ...
    def flow_parameter(self, ratio: _In) -> _Out: ...
    def mass_flow(self, p_up: _In, p_down: _In, temp: float = 293.15) -> _Out: ...
    def mass_flow_bidir(self, p1: _In, p2: _In, temp: float = 293.15) -> _Out: ...

@final
class ProportionalValve:
    def __new__(
        cls,
        conductance: float,
        b: float,
        *,
        m: float = 0.5,
        laminar_ratio: float = 1.0,
        leak_conductance: float = 0.0,
        k_v: float = 2.0e-4,
        u_neutral: float = 5.0,
        u_min: float = 0.0,
        u_max: float = 10.0,
        x_max: float = 1.0e-3,
        tau: float = 0.0,
    ) -> ProportionalValve: ...
    @staticmethod
    def mpye_5_1_8_hf() -> ProportionalValve: ...
    @staticmethod
    def mpye_5_m5() -> ProportionalValve: ...
    def config(self) -> dict[str, float]: ...
    def spool(self, u: _In) -> _Out: ...
    def flows(
        self, u: _In, p_s: _In, p_e: _In, p_a: _In, p_b: _In, temp: float = 293.15
    ) -> dict[str, _Out]: ...
    def command_for_flow_a(
        self, q_a: _In, p_s: _In, p_e: _In, p_a: _In, temp: float = 293.15
    ) -> tuple[_Out, _Flag]: ...
    def command_for_flow_b(
        self, q_b: _In, p_s: _In, p_e: _In, p_b: _In, temp: float = 293.15
    ) -> tuple[_Out, _Flag]: ...
    def chamber_flow(self, u: _In, p_s: _In, p_e: _In, p: _In, temp: float = 293.15) -> _Out: ...
    def command_for_chamber_flow(
        self, q: _In, p_s: _In, p_e: _In, p: _In, temp: float = 293.15
    ) -> tuple[_Out, _Flag]: ...

@final
class PwmValve:
    def __new__(
        cls,
        k_c1: float,
        k_c0: float,
        b: float,
        *,
        m: float = 0.5,
        laminar_ratio: float = 1.0,
        t_ref: float = 293.15,
        rho_ref: float = 1.185,
    ) -> PwmValve: ...
    @staticmethod
    def from_l_per_s_bar(k_c1: float, k_c0: float, b: float, *, laminar_ratio: float = 1.0) -> PwmValve: ...
    @staticmethod
    def seed_001() -> PwmValve: ...
    def config(self) -> dict[str, float]: ...
    @property
    def dead_duty(self) -> float: ...
    def conductance(self, u: _In) -> _Out: ...
    def charge_flow(self, u: _In, p_supply: _In, p: _In, temp: float = 293.15) -> _Out: ...
    def exhaust_flow(self, u: _In, p: _In, p_atm: float = 101325.0, temp: float = 293.15) -> _Out: ...
    def duty_for_charge(self, q: _In, p_supply: _In, p: _In, temp: float = 293.15) -> tuple[_Out, _Flag]: ...
    def duty_for_exhaust(
        self, q: _In, p: _In, p_atm: float = 101325.0, temp: float = 293.15
    ) -> tuple[_Out, _Flag]: ...

@final
class Stribeck:
    def __new__(cls, f_d: float, f_s: float, v_s: float, eta: float, f_v: float) -> Stribeck: ...
    @staticmethod
    def reference_cylinder() -> Stribeck: ...
    def force(self, v: _In) -> _Out: ...
    def config(self) -> dict[str, float]: ...
    @property
    def f_d(self) -> float: ...
    @property
    def f_s(self) -> float: ...
    @property
    def v_s(self) -> float: ...
    @property
    def eta(self) -> float: ...
    @property
    def f_v(self) -> float: ...

@final
class Mpi:
    def __new__(cls, r_h: _In, w_h: _In, d: _In, w_d: _In, *, y0: _In | None = None) -> Mpi: ...
    @staticmethod
    def table2(units: Literal["kpa_deg", "si"] = "kpa_deg") -> Mpi: ...
    @property
    def r_h(self) -> _Arr: ...
    @property
    def w_h(self) -> _Arr: ...
    @property
    def y0(self) -> _Arr: ...
    @property
    def d(self) -> _Arr: ...
    @property
    def w_d(self) -> _Arr: ...
    @property
    def state(self) -> _Arr: ...
    def params(self) -> dict[str, list[float]]: ...
    def inverse_params(self) -> dict[str, list[float]]: ...
    def forward(self, x: _In) -> _Arr: ...
    def inverse(self, z: _In) -> _Arr: ...
    def reset(self) -> None: ...
    def sync_inverse(self) -> None: ...
    @staticmethod
    def fit(
        x: _In,
        z: _In,
        r_h: _In,
        d: _In,
        *,
        w_d: _In | None = None,
        y0: _In | None = None,
        rounds: int = 30,
        constraint: Literal["cumulative", "non_negative"] = "cumulative",
        lower: float = 1e-6,
        ridge: float = 0.0,
        max_iter: int = 200,
    ) -> tuple[Mpi, float]: ...

@final
class Rls:
    def __new__(
        cls,
        theta0: _In,
        theta_min: _In,
        theta_max: _In,
        *,
        p0: _In | None = None,
        p_max: float | None = None,
        lambda_: float = 1.0,
        alpha: float = 0.0,
        nu: float = 0.0,
        q: float = 0.0,
    ) -> Rls: ...
    @property
    def n(self) -> int: ...
    @property
    def estimate(self) -> _Arr: ...
    @property
    def covariance(self) -> _Arr: ...
    @property
    def resets(self) -> int: ...
    def predict(self, phi: _In) -> float: ...
    def update(self, phi: _In, y: float) -> dict[str, Any]: ...
    def update_continuous(self, phi: _In, y: float, dt: float) -> dict[str, Any]: ...
    def run(self, phi: _In, y: _In, dt: float | None = None) -> _Arr: ...
    def reset(self) -> None: ...

@final
class Projection:
    def __new__(cls, gamma: _In, min: _In, max: _In, initial: _In) -> Projection: ...
    @property
    def n(self) -> int: ...
    @property
    def estimate(self) -> _Arr: ...
    def update(self, tau: _In, dt: float) -> dict[str, Any]: ...
    def run(self, tau: _In, dt: float) -> _Arr: ...
    def set_estimate(self, theta: _In) -> None: ...
    def reset(self) -> None: ...

@disjoint_base
class Controller:
    def __new__(
        cls, scenario: str, overrides: dict[str, Any] | None = None, *, period: float | None = None
    ) -> Self: ...
    @property
    def kind(self) -> str: ...
    @property
    def period(self) -> float: ...
    @property
    def ticks(self) -> int: ...
    @property
    def measurement_names(self) -> tuple[str, ...]: ...
    @property
    def reference_names(self) -> tuple[str, ...]: ...
    @property
    def command_names(self) -> tuple[str, ...]: ...
    @property
    def estimate_names(self) -> tuple[str, ...]: ...
    @property
    def diagnostic_names(self) -> tuple[str, ...]: ...
    def config(self) -> dict[str, Any]: ...
    def update(self, measurements: _Measurements, reference: _Reference) -> ControlStep: ...
    def step(self, measurements: _Measurements, reference: _Reference) -> tuple[float, ...]: ...
    def reset(self) -> None: ...

@final
class ControlStep:
    @property
    def commands(self) -> tuple[float, ...]: ...
    @property
    def estimates(self) -> dict[str, float]: ...
    @property
    def diagnostics(self) -> dict[str, float]: ...
    def as_dict(self) -> dict[str, float]: ...

def _fit_pwm_valve(
    duty: _In,
    p_up: _In,
    p_down: _In,
    mass_flow: _In,
    *,
    sets: _In | None = None,
    temp: float = 293.15,
    b: float = 0.35,
    m: float = 0.5,
    laminar_ratio: float = 0.995,
) -> dict[str, Any]: ...
def _fit_stribeck(
    v: _In,
    force: _In,
    *,
    eta: float = 1e-3,
    v_s_min: float = 1e-4,
    v_s_max: float = 1.0,
    grid: int = 81,
) -> dict[str, Any]: ...
