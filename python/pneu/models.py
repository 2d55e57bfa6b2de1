"""Model bindings: flows, valve maps, friction, hysteresis, RLS, projection, controllers and identification.

Every class and function here runs the Rust code of ``pneu-core`` (and, for
the controllers, the simulator's controller adapters): the same numbers as in
the firmware loop and in ``pneu.simulate``. Array arguments follow one rule
set: any real dtype or sequence of numbers is converted to float64 (other
dtypes raise ``TypeError`` naming the argument), arrays are 1-D and
broadcast (length 1 or n, else ``ValueError``), bad configuration values
raise ``pneu.ConfigError`` naming the field.

>>> import numpy as np, pneu
>>> s = pneu.Stribeck.reference_cylinder()
>>> fit = pneu.fit_stribeck(np.linspace(0.001, 0.5, 60), s.force(np.linspace(0.001, 0.5, 60)))
>>> round(fit.f_d, 6), round(fit.f_s, 6), round(fit.v_s, 6), round(fit.f_v, 6)
(20.0, 30.0, 0.01, 50.0)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _pneu
from ._pneu import (
    Controller,
    ControlStep,
    Iso6358,
    Mpi,
    Orifice,
    Projection,
    ProportionalValve,
    PwmValve,
    Rls,
    Stribeck,
)

__all__ = [
    "ControlStep",
    "Controller",
    "FsbasmcController",
    "Iso6358",
    "Mpi",
    "Orifice",
    "Projection",
    "ProportionalValve",
    "PwmValve",
    "PwmValveFit",
    "Rls",
    "SoftRotaryController",
    "Stribeck",
    "StribeckFit",
    "SyncPairController",
    "fit_mpi",
    "fit_pwm_valve",
    "fit_stribeck",
]

ArrayLike = npt.ArrayLike


class SyncPairController(Controller):
    """SYNC's controller pair (two ARC motion + ARC pressure controllers
    with synchronisation) from the ``sync-step`` scenario's ``[controller]``
    section, with ``overrides`` merged into it (see ``pneu.Controller``).

    >>> import pneu
    >>> c = pneu.SyncPairController({"counter_pressure_gauge_pa": 1.5e5})
    >>> c.config()["counter_pressure_gauge_pa"]
    150000.0
    """

    def __new__(cls, overrides: dict[str, Any] | None = None, *, period: float | None = None) -> SyncPairController:
        return super().__new__(cls, "sync-step", overrides, period=period)


class SoftRotaryController(Controller):
    """SOFT's soft-rotary ARC (MPI inverse feedforward, PI, ARC pressure
    loop with projection, volume estimate) from the ``soft-rotary``
    scenario's ``[controller]`` section, with ``overrides``.

    >>> import pneu
    >>> c = pneu.SoftRotaryController({"volume_mode": "fixed"})
    >>> c.measurement_names
    ('theta', 'pressure', 'p_reg', 'tof')
    """

    def __new__(cls, overrides: dict[str, Any] | None = None, *, period: float | None = None) -> SoftRotaryController:
        return super().__new__(cls, "soft-rotary", overrides, period=period)


class FsbasmcController(Controller):
    """VERT's FSBASMC + H-infinity controller from the ``vertical-poly``
    scenario's ``[controller]`` section, with ``overrides`` (the law's keys,
    pneu-core's ``FsbasmcConfig``, under ``law``: ``{"law": {"eta_f": 0.0}}``;
    ``law.basis_period_s`` is the Fourier basis period, ``period`` the
    control period).

    >>> import pneu
    >>> c = pneu.FsbasmcController()
    >>> c.command_names
    ('u',)
    """

    def __new__(cls, overrides: dict[str, Any] | None = None, *, period: float | None = None) -> FsbasmcController:
        return super().__new__(cls, "vertical-poly", overrides, period=period)


def _toml_value(x: object) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float):
        return repr(x)
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in x) + "]"
    return repr(x)


@dataclass(frozen=True)
class PwmValveFit:
    """The conductance line C(u) = max(K_c1 u - K_c0, 0) of an on/off valve
    fitted to flow data (SOFT eq. 2, Fig. 4), with the bounds of
    gamma = [K_c1, K_c0] over the supply-pressure sets (SOFT eq. 12).
    Conductances in m^3/(s Pa) (``*_l_per_s_bar``: in l/(s bar)); ``rmse``
    in m^3/(s Pa) (conductance residual), ``rmse_flow`` in kg/s."""

    k_c1: float
    k_c0: float
    k_c1_l_per_s_bar: float
    k_c0_l_per_s_bar: float
    gamma_min: tuple[float, float]
    gamma_max: tuple[float, float]
    gamma_min_l_per_s_bar: tuple[float, float]
    gamma_max_l_per_s_bar: tuple[float, float]
    rmse: float
    rmse_flow: float
    samples: int
    sets: int
    set_labels: tuple[float, ...]
    b: float
    m: float
    laminar_ratio: float
    temp: float

    def valve(self) -> PwmValve:
        """The fitted valve as a ``pneu.PwmValve``."""
        return PwmValve(self.k_c1, self.k_c0, self.b, m=self.m, laminar_ratio=self.laminar_ratio)

    def to_toml(self) -> str:
        """The fit as lines for a scenario's soft-rotary ``[plant]`` section
        (the keys of ``scenarios/soft-rotary.toml``), with the gamma bounds and
        the RMSE as comments."""
        lo, hi = self.gamma_min_l_per_s_bar, self.gamma_max_l_per_s_bar
        return (
            f"k_c1_l_per_s_bar = {self.k_c1_l_per_s_bar!r}   # fitted K_c1 (bounds {lo[0]!r} .. {hi[0]!r})\n"
            f"k_c0_l_per_s_bar = {self.k_c0_l_per_s_bar!r}   # fitted K_c0 (bounds {lo[1]!r} .. {hi[1]!r})\n"
            f"b = {self.b!r}\n"
            f"laminar_ratio = {self.laminar_ratio!r}\n"
            f"# fit: {self.samples} samples in {self.sets} set(s), RMSE {self.rmse!r} m^3/(s Pa), "
            f"{self.rmse_flow!r} kg/s\n"
        )


@dataclass(frozen=True)
class StribeckFit:
    """Stribeck friction parameters fitted to constant-velocity data (SYNC
    eq. 2, even exponent): f_d, f_s [N], v_s, eta [m/s], f_v [N s/m];
    ``rmse`` in N."""

    f_d: float
    f_s: float
    v_s: float
    eta: float
    f_v: float
    rmse: float
    samples: int
    extra: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    def model(self) -> Stribeck:
        """The fitted law as a ``pneu.Stribeck``."""
        return Stribeck(self.f_d, self.f_s, self.v_s, self.eta, self.f_v)

    def to_toml(self) -> str:
        """The fit as a scenario's ``[plant.friction]`` lines (keys of
        ``scenarios/reference-cylinder.toml``)."""
        return (
            f"f_d = {self.f_d!r}                # N, Coulomb\n"
            f"f_s = {self.f_s!r}                # N, static\n"
            f"v_s = {self.v_s!r}                # m/s, Stribeck velocity\n"
            f"eta = {self.eta!r}                # m/s, tanh smoothing (not fitted)\n"
            f"f_v = {self.f_v!r}                # N s/m, viscous\n"
            f"# fit: {self.samples} samples, RMSE {self.rmse!r} N\n"
        )


def fit_pwm_valve(
    duty: ArrayLike,
    p_up: ArrayLike,
    p_down: ArrayLike,
    mass_flow: ArrayLike,
    *,
    sets: ArrayLike | None = None,
    temp: float = 293.15,
    b: float = 0.35,
    m: float = 0.5,
    laminar_ratio: float = 0.995,
) -> PwmValveFit:
    """Fits the on/off valve's conductance line to flow-versus-PWM data.

    Each sample: PWM duty in [0, 1], upstream and downstream pressure [Pa
    abs, p_down < p_up], measured mass flow [kg/s]. ``sets`` labels the
    supply-pressure set of each sample (for example the nominal regulator
    pressure); each set gets its own line, and the componentwise extremes of
    those lines are the bounds ``gamma_min``, ``gamma_max`` of SOFT
    eq. 12; the returned K_c1, K_c0 are the line fitted to all samples. The
    flows are turned into conductances with the ISO 6358 law (``b``, ``m``,
    ``laminar_ratio``, temperature ``temp`` [K]) and the hinge
    max(K_c1 u - K_c0, 0) is fitted exactly by least squares.

    Errors: ``TypeError`` / ``ValueError`` naming the argument (dtype, shape,
    length mismatch, NaN, duty outside [0, 1], p_down >= p_up, fewer than 3
    samples in a set); ``pneu.FitError`` (kind ``degenerate``) when the data
    cannot determine the line (all flows zero, a single duty);
    ``pneu.ConfigError`` for ``temp``, ``b``, ``m``, ``laminar_ratio``.

    >>> import numpy as np, pneu
    >>> u = np.tile(np.linspace(0.0, 1.0, 11), 2)
    >>> ps = np.repeat([2e5, 3e5], 11)
    >>> true = [pneu.PwmValve.from_l_per_s_bar(k1, k0, 0.35, laminar_ratio=0.995) for k1, k0 in [(0.57, 0.03), (0.575, 0.06)]]
    >>> q = np.concatenate([v.charge_flow(u[:11], p, 1.013e5) for v, p in zip(true, [2e5, 3e5])])
    >>> fit = pneu.fit_pwm_valve(u, ps, 1.013e5, q, sets=ps)
    >>> [round(g, 9) for g in fit.gamma_min_l_per_s_bar], [round(g, 9) for g in fit.gamma_max_l_per_s_bar]
    ([0.57, 0.03], [0.575, 0.06])
    """
    d = _pneu._fit_pwm_valve(
        duty, p_up, p_down, mass_flow, sets=sets, temp=temp, b=b, m=m, laminar_ratio=laminar_ratio
    )
    return PwmValveFit(
        k_c1=d["k_c1"],
        k_c0=d["k_c0"],
        k_c1_l_per_s_bar=d["k_c1_l_per_s_bar"],
        k_c0_l_per_s_bar=d["k_c0_l_per_s_bar"],
        gamma_min=tuple(d["gamma_min"]),
        gamma_max=tuple(d["gamma_max"]),
        gamma_min_l_per_s_bar=tuple(d["gamma_min_l_per_s_bar"]),
        gamma_max_l_per_s_bar=tuple(d["gamma_max_l_per_s_bar"]),
        rmse=d["rmse"],
        rmse_flow=d["rmse_flow"],
        samples=d["samples"],
        sets=d["sets"],
        set_labels=tuple(d["set_labels"]),
        b=d["b"],
        m=d["m"],
        laminar_ratio=d["laminar_ratio"],
        temp=d["temp"],
    )


def fit_stribeck(
    v: ArrayLike,
    force: ArrayLike,
    *,
    eta: float = 1e-3,
    v_s_min: float = 1e-4,
    v_s_max: float = 1.0,
    grid: int = 81,
) -> StribeckFit:
    """Fits the Stribeck friction F(v) = [f_d + (f_s - f_d) exp(-(v/v_s)^2)]
    tanh(v/eta) + f_v v (SYNC eq. 2, even exponent) to constant-velocity
    data: velocities ``v`` [m/s] (both signs allowed) and the measured steady
    forces ``force`` [N].

    f_d, f_s - f_d and f_v come from non-negative least squares (so
    f_d >= 0, f_s >= f_d, f_v >= 0) for each trial v_s; v_s is searched on a
    log grid over [v_s_min, v_s_max] then refined by golden section. ``eta``
    is kept (not identifiable from data with |v| >> eta).

    Errors: ``TypeError`` / ``ValueError`` naming the argument (dtype,
    shape, length mismatch, NaN, fewer than 5 samples); ``pneu.FitError``
    (kind ``degenerate``) for fewer than three distinct non-zero speeds;
    ``pneu.ConfigError`` for the options.

    >>> import numpy as np, pneu
    >>> v = np.linspace(-0.3, 0.3, 61)
    >>> fit = pneu.fit_stribeck(v, pneu.Stribeck(25.0, 40.0, 0.02, 1e-3, 60.0).force(v))
    >>> round(fit.f_s, 6), round(fit.v_s, 6)
    (40.0, 0.02)
    """
    d = _pneu._fit_stribeck(v, force, eta=eta, v_s_min=v_s_min, v_s_max=v_s_max, grid=grid)
    return StribeckFit(
        f_d=d["f_d"], f_s=d["f_s"], v_s=d["v_s"], eta=d["eta"], f_v=d["f_v"], rmse=d["rmse"], samples=d["samples"]
    )


def fit_mpi(
    x: ArrayLike,
    z: ArrayLike,
    r_h: ArrayLike,
    d: ArrayLike,
    **options: Any,
) -> tuple[Mpi, float]:
    """Fits the MPI weights for the thresholds ``r_h`` (plays) and ``d``
    (deadzones) to the input/output time series (x, z); returns the model
    and its output RMSE in z units. The options are those of
    ``pneu.Mpi.fit`` (``w_d``, ``y0``, ``rounds``, ``constraint``, ``lower``,
    ``ridge``, ``max_iter``).

    >>> import numpy as np, pneu
    >>> true = pneu.Mpi.table2()
    >>> x = 32.0 + 30.0 * np.sin(np.linspace(0.0, 40.0, 4000)) * np.linspace(1.0, 0.1, 4000)
    >>> model, rmse = pneu.fit_mpi(x, true.forward(x), true.r_h, true.d, w_d=true.w_d, rounds=1)
    >>> bool(rmse < 1e-6)
    True
    """
    return Mpi.fit(x, z, r_h, d, **options)


def _as_array(x: ArrayLike) -> npt.NDArray[np.float64]:
    return np.asarray(x, dtype=np.float64)
