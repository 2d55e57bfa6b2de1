"""Calibration: fit a scenario's plant parameters so that its simulated runs
reproduce recordings of a rig, and validate the twin on a held-out one.

``pneu.calibrate(scenario, recording, params=[...])`` re-simulates each
recorded experiment with trial parameters and minimises the misfit of the
compared signals with ``scipy.optimize.least_squares`` (trust-region
reflective, with bounds). The Jacobian is taken by forward differences
through :func:`pneu.simulate`, the ``n`` perturbed runs of each step (times
the experiments) in parallel through :func:`pneu.sweep` and its executor.

**Re-simulation: open or closed loop.** ``mode="open"`` replays the
recorded commands (``[controller] kind = "replay"``, the log's
``/command`` channel) through the plant; ``mode="closed"`` runs the
recording's own controller and reference (a pneu-sim log's scenario, on the
nominal plant and noise seed; else the given scenario) and compares the
outputs. The default (``"auto"``) is open loop for a recording that has its
commands (``command.*`` signals, or ``replay`` options given) and closed
loop for one that has none. The reason, measured on vertical-poly (3 s,
mass +40 %, Coulomb x1.2, conductance -20 %, another noise seed): open
loop compares the plant alone with the data, so at the truth the misfit is
the sensor noise, the fit lands on the truth (0.00 %) and its standard
errors and diagnostics are honest; closed loop adds the twin's own loop
response to its own sensor noise (the rig's noise realisation is unknown),
which biased the mass by -2.25 %, 360 of its standard errors (misfit 8.3
noise levels: the white-noise standard errors no longer hold). The price of open loop is drift: a position
servo's piston integrates every force error, so a plant with dynamics the
scenario does not model drifts from the recorded position (with spool lag
+67 % and viscous friction +40 % left unfitted: 0.70 mm RMS on a held-out
move, against 42 um in closed loop; the three parameters off by +2.3 /
+11.8 / +1.7 % open loop, -13.1 / -3.7 / -6.1 % closed loop); choose ``mode="closed"`` when the
twin's closed-loop position matters more than its parameters, or when the
recording is too long to replay without hitting the end stops.

**Residuals.** For experiment ``e`` and compared plant signal ``s``, the
residual at each recorded sample is ``(simulated plant.s - recorded) /
scale_s``: the simulated signal is the twin's true ``plant.s`` (at the
recording's times), the recorded one ``measurement.s`` (else ``plant.s``,
else a CSV column ``s``). ``scale_s`` defaults to the recording's noise
level, estimated from its second differences (``1.4826 * MAD / sqrt(6)``,
exact for white noise on a signal smooth at the sampling rate; at least a
millionth of the signal's range), so that
residuals are in noise units: an RMS near 1 is a fit to the noise, and the
Gauss-Newton standard errors (:mod:`pneu.identifiability`) are those of
the noise model. A trial point whose plant diverges scores ``DIVERGED``
noise units per sample.
"""

from __future__ import annotations

import math
import os
import time
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence, Union

import numpy as np
import numpy.typing as npt

from . import _pneu
from ._pneu import ConfigError, SimulationError
from .identifiability import Diagnostic, Uncertainty, diagnose
from .recording import Recording, RecordingError, read_recording
from .sim import Scenario, SimResult, sweep

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = ["CalibrationResult", "Experiment", "Param", "calibrate", "MODES", "LOSSES"]

FloatArray = npt.NDArray[np.float64]

#: Re-simulation modes (module doc).
MODES = ("auto", "open", "closed")
#: The robust losses of ``scipy.optimize.least_squares``.
LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")
#: Residual per sample (noise units) of a trial point whose plant diverges.
DIVERGED = 1e3
#: The least noise level assumed, as a fraction of a signal's range.
NOISE_FLOOR = 1e-6
#: Default bound factor: a parameter of nominal value p0 is fitted in
#: [p0 / BOUND_FACTOR, p0 * BOUND_FACTOR] unless bounds are given.
BOUND_FACTOR = 4.0


@dataclass(frozen=True)
class Param:
    """A fitted parameter.

    ``Param("plant.mass")`` (or the string alone) fits the value at that
    dotted key of the scenario, in its units. ``Param("coulomb", paths=[...])``
    fits a factor (nominal 1) that multiplies the nominal value at every
    path, so that several entries (a position-dependent friction table) move
    together.
    """

    name: str
    paths: tuple[str, ...] = ()

    @property
    def is_factor(self) -> bool:
        return bool(self.paths)


ParamSpec = Union[str, Param]


@dataclass
class Experiment:
    """One recording as it is re-simulated.

    Attributes:
        name: the recording's file stem (with an index when two share one).
        recording: the data.
        scenario_toml: the nominal scenario of this experiment (one run, no
            cases), TOML.
        mode: ``"open"`` or ``"closed"``.
        signals: the compared plant signals and the recorded column of each.
        scales: the residual scale of each compared signal (its unit).
        duration_s: simulated time (s): the recording's span plus a tick.
    """

    name: str
    recording: Recording
    scenario_toml: str
    mode: str
    signals: dict[str, str]
    scales: dict[str, float]
    duration_s: float
    base_overrides: dict[str, Any] = field(repr=False, default_factory=dict)
    rate_hz: float = 0.0

    def overrides(self, params: Mapping[str, Any]) -> dict[str, Any]:
        """The overrides of one run: the replay (open loop), the parameters,
        the duration."""
        return {**self.base_overrides, **params, "duration_s": self.duration_s}

    def residuals(self, result: SimResult) -> dict[str, FloatArray]:
        """Per compared signal, ``(simulated - recorded) / scale`` at the
        recorded samples."""
        t_sim = result.signals["t"]
        t_rec = self.recording.t - self.recording.t[0]
        out = {}
        for s, col in self.signals.items():
            sim = np.interp(t_rec, t_sim, result.signals[f"plant.{s}"])
            out[s] = (sim - self.recording.columns[col]) / self.scales[s]
        return out


def noise_scale(v: FloatArray) -> float:
    """The noise level of a recorded signal (module doc): ``1.4826 *
    MAD(second differences) / sqrt(6)``, else their standard deviation, at
    least ``NOISE_FLOOR`` of the signal's range (a quantised or noise-free
    signal, whose second differences are mostly zero, would otherwise weigh
    millions of times more than the others), and 1e-9 of its magnitude for a
    constant noise-free signal."""
    d2 = np.diff(v, 2)
    est = 0.0
    if len(d2):
        mad = float(np.median(np.abs(d2 - np.median(d2))))
        est = 1.4826 * mad / math.sqrt(6.0) if mad > 0 else float(np.std(d2)) / math.sqrt(6.0)
    floor = NOISE_FLOOR * float(np.ptp(v))
    if floor == 0.0:
        floor = 1e-9 * max(float(np.max(np.abs(v))), 1e-300)
    return max(est, floor)


def _get(tree: Any, key: str) -> Any:
    """The value at dotted key ``key`` (``a.b[0][1]``) of a scenario dict."""
    here: Any = tree
    for part in key.replace("]", "").split("."):
        name, *idx = part.split("[")
        if name:
            if not isinstance(here, Mapping) or name not in here:
                raise KeyError(name)
            here = here[name]
        for i in idx:
            if not isinstance(here, list) or not i.isdigit() or int(i) >= len(here):
                raise KeyError(f"[{i}]")
            here = here[int(i)]
    return here


def _number(tree: Any, key: str, what: str) -> float:
    try:
        v = _get(tree, key)
    except KeyError:
        raise _config_error(key, f"{what} names no value of the scenario") from None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise _config_error(key, f"{what} must name a finite number of the scenario, found {v!r}")
    return float(v)


def _config_error(key: str, reason: str) -> ConfigError:
    e = ConfigError(f"invalid `{key}`: {reason}")
    e.key, e.reason, e.kind = key, reason, "invalid"
    return e


def _as_list(x: Any, what: str) -> list[Any]:
    if isinstance(x, (str, os.PathLike)):
        return [x]
    if isinstance(x, Sequence):
        if not x:
            raise ValueError(f"`{what}` is empty")
        return list(x)
    raise TypeError(f"`{what}` must be a path or a list of paths, got {type(x).__name__}")


def _params(params: Any) -> list[Param]:
    if isinstance(params, (str, Param)) or not isinstance(params, Sequence) or not params:
        raise TypeError("`params` must be a non-empty list of dotted keys or pneu.Param")
    out: list[Param] = []
    for i, p in enumerate(params):
        if isinstance(p, str):
            p = Param(p)
        if not isinstance(p, Param) or not isinstance(p.name, str) or not p.name:
            raise TypeError(f"params[{i}] must be a dotted key string or a pneu.Param, got {p!r}")
        if any(not isinstance(x, str) or not x for x in p.paths):
            raise TypeError(f"params[{i}].paths must be dotted key strings")
        if p.name in {q.name for q in out}:
            raise ValueError(f"params[{i}]: `{p.name}` is given twice")
        out.append(Param(p.name, tuple(p.paths)))
    return out


class _Problem:
    """The experiments, the parameters and the batched residual function."""

    def __init__(
        self,
        experiments: list[Experiment],
        params: list[Param],
        nominal: list[dict[str, float]],
        executor: Executor | None,
        max_workers: int | None,
        bar: Any,
    ) -> None:
        self.experiments = experiments
        self.params = params
        self.nominal = nominal  # per parameter: path -> nominal value
        self.executor = executor
        self.max_workers = max_workers
        self.bar = bar
        self.runs = 0
        self.cache: dict[bytes, FloatArray] = {}

    def values_overrides(self, p: FloatArray) -> dict[str, float]:
        out: dict[str, float] = {}
        for par, nom, x in zip(self.params, self.nominal, p):
            if par.is_factor:
                out.update({k: v * float(x) for k, v in nom.items()})
            else:
                out[par.name] = float(x)
        return out

    def simulate(self, points: list[FloatArray], experiments: list[Experiment] | None = None) -> list[list[SimResult | None]]:
        exps = experiments if experiments is not None else self.experiments
        configs = [(e.scenario_toml, e.overrides(self.values_overrides(p))) for p in points for e in exps]
        try:
            flat: list[SimResult | None] = list(
                sweep(configs, executor=self.executor, progress=False, signals=True, max_workers=self.max_workers)
            )
        except SimulationError:
            flat = []
            for c in configs:
                try:
                    flat.append(sweep([c], executor=self.executor, progress=False, signals=True)[0])
                except SimulationError:
                    flat.append(None)
        self.runs += len(configs)
        if self.bar is not None:
            self.bar.update(len(configs))
        k = len(exps)
        return [flat[i * k : (i + 1) * k] for i in range(len(points))]

    def stack(self, results: list[SimResult | None], experiments: list[Experiment] | None = None) -> FloatArray:
        exps = experiments if experiments is not None else self.experiments
        parts: list[FloatArray] = []
        for e, r in zip(exps, results):
            if r is None:
                parts.extend(np.full(len(e.recording.t), DIVERGED) for _ in e.signals)
            else:
                parts.extend(e.residuals(r).values())
        return np.concatenate(parts)

    def residuals(self, points: list[FloatArray]) -> list[FloatArray]:
        todo = [p for p in points if p.tobytes() not in self.cache]
        for p, rs in zip(todo, self.simulate(todo) if todo else []):
            self.cache[p.tobytes()] = self.stack(rs)
        return [self.cache[p.tobytes()] for p in points]


@dataclass
class CalibrationResult:
    """What :func:`pneu.calibrate` found.

    Attributes:
        params: fitted value per parameter (physical units; a factor
            parameter's factor).
        initial: the starting values.
        bounds: ``(lower, upper)`` per parameter.
        stderr: standard error per parameter (Gauss-Newton, from the
            Jacobian at the optimum; inf along a direction the data do not
            move).
        correlation: the parameters' correlation matrix (order of
            :attr:`names`).
        diagnostics: the identifiability problems
            (:mod:`pneu.identifiability`); empty when every parameter is
            pinned.
        residuals: per experiment and compared signal, the RMS of
            simulated minus recorded, in the signal's units.
        residuals_noise: the same in noise units (1: a fit to the noise).
        validation: the same two, in noise units and in units, for the
            held-out recordings (``{}`` without ``validation``).
        experiments: the fitted experiments; ``validation_experiments``
            the held-out ones.
        sigma: RMS residual over all samples (noise units) at the optimum.
        runs: simulations run; wall_time_s: wall-clock time of the fit (s).
        success, message, nfev: from ``least_squares``.
        curves: per experiment name (validation ones too), per signal,
            ``(t, recorded, simulated)`` at the optimum (the plot's data).
    """

    names: list[str]
    params: dict[str, float]
    initial: dict[str, float]
    bounds: dict[str, tuple[float, float]]
    stderr: dict[str, float]
    correlation: FloatArray
    diagnostics: list[Diagnostic]
    residuals: dict[str, dict[str, float]]
    residuals_noise: dict[str, dict[str, float]]
    validation: dict[str, dict[str, float]]
    validation_units: dict[str, dict[str, float]]
    experiments: list[Experiment]
    validation_experiments: list[Experiment]
    sigma: float
    runs: int
    wall_time_s: float
    success: bool
    message: str
    nfev: int
    curves: dict[str, dict[str, tuple[FloatArray, FloatArray, FloatArray]]] = field(repr=False)
    overrides: dict[str, float] = field(repr=False)
    uncertainty: Uncertainty | None = field(default=None, repr=False)

    @property
    def identifiable(self) -> bool:
        """True when no diagnostic was raised."""
        return not self.diagnostics

    def to_toml(self, experiment: int = 0) -> str:
        """The calibrated scenario as TOML: experiment ``experiment``'s
        nominal scenario (its own controller and reference) with the fitted
        values written in (comments are not kept)."""
        e = self.experiments[experiment]
        text, _ = _pneu._resolve_scenario(e.scenario_toml, self.overrides)
        return text

    def report(self) -> str:
        """A plain-text table of the values, errors, diagnostics and residuals."""
        lines = [f"calibrated {len(self.names)} parameter(s) on {len(self.experiments)} recording(s): "
                 f"{self.runs} runs, {self.wall_time_s:.1f} s, sigma {self.sigma:.3g} (noise units)"]
        for n in self.names:
            lo, hi = self.bounds[n]
            lines.append(f"  {n:40s} {self.params[n]:.6g} +- {self.stderr[n]:.3g}  (from {self.initial[n]:.6g}, bounds [{lo:.4g}, {hi:.4g}])")
        for d in self.diagnostics:
            lines.append(f"  ! {d}")
        for title, table in (("fit", self.residuals_noise), ("validation", self.validation)):
            for exp, sig in table.items():
                lines.append(f"  {title} {exp}: " + ", ".join(f"{s} {v:.3g}" for s, v in sig.items()) + " (RMS, noise units)")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.report()

    def plot(self, path: str | os.PathLike[str] | None = None) -> Figure:
        """Recorded against simulated, one panel per experiment and signal
        (the held-out recordings marked), at the fitted values; saved to
        ``path`` when given (needs matplotlib)."""
        import matplotlib.pyplot as plt

        panels = [(e, s) for e, sig in self.curves.items() for s in sig]
        fig, axes = plt.subplots(len(panels), 1, figsize=(8, 2.2 * len(panels)), squeeze=False, sharex=False)
        held = {e.name for e in self.validation_experiments}
        for ax, (e, s) in zip(axes[:, 0], panels):
            t, rec, sim = self.curves[e][s]
            ax.plot(t, rec, ".", ms=2, color="0.5", label="recorded")
            ax.plot(t, sim, "-", lw=1.2, color="C0", label="simulated")
            ax.set_ylabel(s)
            ax.set_title(f"{e}{' (validation)' if e in held else ''}", fontsize=9)
            ax.legend(loc="best", fontsize=8)
        axes[-1, 0].set_xlabel("t [s]")
        fig.tight_layout()
        if path is not None:
            from .plot import save_figure

            save_figure(fig, path, 150)
        return fig


def _experiments(
    scenarios: list[Any],
    recordings: list[Any],
    modes: list[str],
    signals: Any,
    scales: Mapping[str, float] | None,
    replay: Mapping[str, Any] | None,
    case: str | None,
    tag: str,
) -> list[Experiment]:
    if len(scenarios) == 1 and len(recordings) > 1:
        scenarios = scenarios * len(recordings)
    if len(modes) == 1 and len(recordings) > 1:
        modes = modes * len(recordings)
    if len(scenarios) != len(recordings) or len(modes) != len(recordings):
        raise ValueError(f"`{tag}`: give one scenario (and mode) for all recordings or one per recording")
    out: list[Experiment] = []
    for i, (sc, path, mode) in enumerate(zip(scenarios, recordings, modes)):
        if mode not in MODES:
            raise ValueError(f"`mode` must be one of {', '.join(MODES)}, got {mode!r}")
        rec = read_recording(path)
        toml, tree = _pneu._resolve_scenario(os.fspath(sc) if isinstance(sc, os.PathLike) else sc, case=case)
        kind = tree["plant"]["kind"]
        if rec.plant_kind is not None and rec.plant_kind != kind:
            raise RecordingError(
                rec.path,
                f"was recorded with a plant of kind `{rec.plant_kind}`, the scenario's plant is `{kind}`",
            )
        if mode == "auto":
            has_commands = replay is not None or any(k.startswith("command.") for k in rec.columns)
            mode = "open" if has_commands else "closed"
        if mode == "closed" and rec.scenario_toml is not None and rec.controller_kind != "replay":
            # The recording's own controller, reference, sensors and faults,
            # on the nominal plant and noise seed.
            own = {"plant": tree["plant"], "seed": tree["seed"], "name": tree["name"]}
            toml, tree = _pneu._resolve_scenario(rec.scenario_toml, own)
        rate = float(tree["rk4"]["control_rate_hz"])
        base: dict[str, Any] = {}
        if mode == "open":
            table = {"kind": "replay", "file": str(rec.path.resolve()), "start_s": float(rec.t[0])}
            table.update(dict(replay or {}))
            base["controller"] = table
        wanted = signals
        if wanted is None:
            wanted = sorted(k.split(".", 1)[1] for k in rec.columns if k.startswith("measurement."))
            if not wanted:
                raise RecordingError(rec.path, "has no `measurement.*` signals: name the compared ones with `signals`")
        if isinstance(wanted, str) or not isinstance(wanted, (Sequence, Mapping)):
            raise TypeError("`signals` must be a list of plant signal names or a dict {plant signal: recorded column}")
        pairs: dict[str, str] = {}
        for s in wanted:
            if not isinstance(s, str):
                raise TypeError(f"`signals` entries must be strings, got {s!r}")
            if isinstance(wanted, Mapping):
                col = wanted[s]
            else:
                col = next((c for c in (f"measurement.{s}", f"plant.{s}", s) if c in rec.columns), f"measurement.{s}")
            rec.column(col)  # present and finite
            pairs[s] = col
        sc_map: dict[str, float] = {}
        for s, col in pairs.items():
            given = None if scales is None else scales.get(s)
            if given is not None and (isinstance(given, bool) or not math.isfinite(float(given)) or float(given) <= 0):
                raise ValueError(f"`scales[{s!r}]` must be a finite number > 0, got {given!r}")
            sc_map[s] = float(given) if given is not None else noise_scale(rec.columns[col])
        ticks = round(rec.duration_s * rate) + 1
        name = rec.path.stem if rec.path.stem not in {e.name for e in out} else f"{rec.path.stem}.{i}"
        out.append(
            Experiment(
                name=name,
                recording=rec,
                scenario_toml=toml,
                mode=mode,
                signals=pairs,
                scales=sc_map,
                duration_s=ticks / rate,
                base_overrides=base,
                rate_hz=rate,
            )
        )
    return out


def _check_plant_signals(problem: _Problem, exps: list[Experiment], p0: FloatArray) -> None:
    """Runs each experiment once at the start values: everything is
    validated (the replay's recording too) and every compared signal is a
    plant signal, before the fit starts."""
    runs = problem.simulate([p0], exps)[0]
    for e, r in zip(exps, runs):
        if r is None:
            raise SimulationError(f"experiment {e.name}: the plant diverges at the start values")
        for s in e.signals:
            if f"plant.{s}" not in r.signals:
                known = ", ".join(sorted(k[6:] for k in r.signals if k.startswith("plant.")))
                raise _config_error("signals", f"`{s}` is not a plant signal of experiment {e.name} (plant signals: {known})")


def _rms_tables(
    problem: _Problem, exps: list[Experiment], results: list[SimResult | None]
) -> tuple[dict[str, dict[str, float]], dict[str, dict[str, float]], dict[str, dict[str, tuple[FloatArray, FloatArray, FloatArray]]]]:
    units: dict[str, dict[str, float]] = {}
    noise: dict[str, dict[str, float]] = {}
    curves: dict[str, dict[str, tuple[FloatArray, FloatArray, FloatArray]]] = {}
    for e, r in zip(exps, results):
        if r is None:
            units[e.name] = {s: math.inf for s in e.signals}
            noise[e.name] = dict(units[e.name])
            continue
        res = e.residuals(r)
        noise[e.name] = {s: float(np.sqrt(np.mean(v**2))) for s, v in res.items()}
        units[e.name] = {s: noise[e.name][s] * e.scales[s] for s in res}
        t = e.recording.t - e.recording.t[0]
        curves[e.name] = {
            s: (t, e.recording.columns[c], np.interp(t, r.signals["t"], r.signals[f"plant.{s}"])) for s, c in e.signals.items()
        }
    return units, noise, curves


def calibrate(
    scenario: Scenario | Sequence[Scenario],
    recording: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
    params: Sequence[ParamSpec],
    *,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    x0: Mapping[str, float] | None = None,
    loss: str = "linear",
    f_scale: float = 1.0,
    signals: Sequence[str] | Mapping[str, str] | None = None,
    scales: Mapping[str, float] | None = None,
    mode: str | Sequence[str] = "auto",
    validation: str | os.PathLike[str] | Sequence[str | os.PathLike[str]] | None = None,
    validation_scenario: Scenario | Sequence[Scenario] | None = None,
    replay: Mapping[str, Any] | None = None,
    case: str | None = None,
    diff_step: float = 1e-3,
    max_nfev: int = 40,
    executor: Executor | None = None,
    max_workers: int | None = None,
    progress: bool = True,
) -> CalibrationResult:
    """Fits plant parameters of ``scenario`` to ``recording`` (module doc).

    Args:
        scenario: the nominal scenario (built-in name, TOML path or text), or
            one per recording (experiments fitted jointly, each with its own).
        recording: an MCAP log or CSV table, or a list of them.
        params: dotted keys (``"plant.mass"``) or :class:`Param`.
        bounds: ``{name: (lower, upper)}``; default ``[p0 / 4, p0 * 4]``
            (sign-aware) around the nominal value ``p0``; required for a
            parameter whose nominal value is 0.
        x0: start values (default: the nominal ones; a factor: 1).
        loss, f_scale: ``least_squares``' robust loss and its scale (noise
            units).
        signals: the compared plant signals (default: every ``measurement.*``
            of the recording), or ``{plant signal: recorded column}``.
        scales: the residual unit per signal (default: the recording's
            noise level, module doc).
        mode: ``"auto"``, ``"open"`` or ``"closed"`` (module doc), or one per
            recording.
        validation: held-out recording(s), evaluated at the fitted values
            (not fitted); ``validation_scenario`` their scenario (default:
            the first experiment's).
        replay: extra keys of the open-loop replay's ``[controller]``
            (``{"channel": "", "fields": {"u": "valve_v"}}`` for a rig CSV).
        case: the case of a multi-case scenario to use.
        diff_step: forward-difference step, relative to each parameter's
            scale.
        max_nfev: most residual evaluations of the optimiser.
        executor, max_workers: passed to :func:`pneu.sweep`.
        progress: show a tqdm bar of the runs (when tqdm is installed).

    Raises:
        pneu.RecordingError: a recording that cannot be used (missing
            signal, NaN stretch, time going backwards, another plant kind).
        pneu.ConfigError: a bad scenario, a parameter that is not a number of
            it, bad bounds; ``key`` names it.
        ValueError, TypeError: other bad arguments, naming them.
        ImportError: scipy is not installed.

    Nothing is written: the replay reads the recordings where they are.
    """
    from scipy.optimize import least_squares  # type: ignore[import-untyped]  # scipy ships no types

    par = _params(params)
    if loss not in LOSSES:
        raise ValueError(f"`loss` must be one of {', '.join(LOSSES)}, got {loss!r}")
    for nm, v in (("diff_step", diff_step), ("f_scale", f_scale)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (0 < v < math.inf):
            raise ValueError(f"`{nm}` must be a finite number > 0, got {v!r}")
    if isinstance(max_nfev, bool) or not isinstance(max_nfev, int) or max_nfev < 1:
        raise ValueError(f"`max_nfev` must be an int >= 1, got {max_nfev!r}")
    for nm, m in (("bounds", bounds), ("x0", x0), ("scales", scales), ("replay", replay)):
        if m is not None and not isinstance(m, Mapping):
            raise TypeError(f"`{nm}` must be a dict or None, got {type(m).__name__}")
    known = {p.name for p in par}
    for nm, m in (("bounds", bounds), ("x0", x0)):
        for k in m or {}:
            if k not in known:
                raise ValueError(f"`{nm}` names `{k}`, which is not a fitted parameter ({', '.join(sorted(known))})")
    scen = [scenario] if isinstance(scenario, (str, os.PathLike)) else list(scenario)
    modes = [mode] if isinstance(mode, str) else list(mode)
    exps = _experiments(scen, _as_list(recording, "recording"), modes, signals, scales, replay, case, "recording")
    held: list[Experiment] = []
    if validation is not None:
        vs = validation_scenario if validation_scenario is not None else [exps[0].scenario_toml]
        vs_list = [vs] if isinstance(vs, (str, os.PathLike)) else list(vs)
        held = _experiments(vs_list, _as_list(validation, "validation"), modes[:1], signals, scales, replay, case, "validation")
    tree = _pneu._resolve_scenario(exps[0].scenario_toml)[1]
    nominal: list[dict[str, float]] = []
    p0, lo, hi, scale = [], [], [], []
    for p in par:
        if p.is_factor:
            nominal.append({k: _number(tree, k, f"`{p.name}`'s path") for k in p.paths})
            v0 = 1.0
        else:
            v0 = _number(tree, p.name, "a fitted parameter")
            nominal.append({p.name: v0})
        b = (bounds or {}).get(p.name)
        if b is None:
            if v0 == 0.0:
                raise _config_error(p.name, "has the nominal value 0: give its `bounds`")
            b = (v0 / BOUND_FACTOR, v0 * BOUND_FACTOR) if v0 > 0 else (v0 * BOUND_FACTOR, v0 / BOUND_FACTOR)
        try:
            bl, bh = (float(b[0]), float(b[1]))
            if len(b) != 2:
                raise TypeError
        except (TypeError, ValueError, IndexError):
            raise TypeError(f"`bounds[{p.name!r}]` must be a (lower, upper) pair of numbers, got {b!r}") from None
        if not (math.isfinite(bl) and math.isfinite(bh) and bl < bh):
            raise ValueError(f"`bounds[{p.name!r}]` must be finite with lower < upper, got {b!r}")
        start = (x0 or {}).get(p.name, v0)
        if isinstance(start, bool) or not isinstance(start, (int, float)) or not (bl <= start <= bh):
            raise ValueError(f"the start value of `{p.name}` ({start!r}) must be a number inside its bounds [{bl}, {bh}]")
        p0.append(float(start))
        lo.append(bl)
        hi.append(bh)
        scale.append(abs(v0) if v0 != 0 else bh - bl)
    s = np.array(scale)
    lo_a, hi_a, p0_a = np.array(lo), np.array(hi), np.array(p0)
    bar = _bar(progress)
    problem = _Problem(exps, par, nominal, executor, max_workers, bar)
    start = time.perf_counter()
    try:
        _check_plant_signals(problem, exps + held, p0_a)

        def fun(z: FloatArray) -> FloatArray:
            return problem.residuals([z * s])[0]

        def jac(z: FloatArray) -> FloatArray:
            f0 = fun(z)
            steps = diff_step * np.maximum(np.abs(z), 1.0)
            steps = np.where(z + steps > hi_a / s, -steps, steps)
            points = []
            for i in range(len(z)):
                zi = z.copy()
                zi[i] += steps[i]
                points.append(zi * s)
            fs = problem.residuals(points)
            return np.column_stack([(f - f0) / h for f, h in zip(fs, steps)])

        fit = least_squares(
            fun, p0_a / s, jac=jac, bounds=(lo_a / s, hi_a / s), loss=loss, f_scale=f_scale, max_nfev=max_nfev, x_scale=1.0
        )
        best = fit.x * s
        jz = jac(fit.x)
        r = fun(fit.x)
        unc = diagnose([p.name for p in par], jz, r, s, best, lo_a, hi_a, fit.active_mask)
        final = problem.simulate([best], exps + held)[0]
    finally:
        if bar is not None:
            bar.close()
    units, noise, curves = _rms_tables(problem, exps, final[: len(exps)])
    v_units, v_noise, v_curves = _rms_tables(problem, held, final[len(exps) :])
    curves.update(v_curves)
    names = [p.name for p in par]
    return CalibrationResult(
        names=names,
        params=dict(zip(names, map(float, best))),
        initial=dict(zip(names, p0)),
        bounds={n: (a, b) for n, a, b in zip(names, lo, hi)},
        stderr=dict(zip(names, map(float, unc.stderr))),
        correlation=unc.correlation,
        diagnostics=unc.diagnostics,
        residuals=units,
        residuals_noise=noise,
        validation=v_noise,
        validation_units=v_units,
        experiments=exps,
        validation_experiments=held,
        sigma=unc.sigma,
        runs=problem.runs,
        wall_time_s=time.perf_counter() - start,
        success=bool(fit.success),
        message=str(fit.message),
        nfev=int(fit.nfev),
        curves=curves,
        overrides=problem.values_overrides(best),
        uncertainty=unc,
    )


def _bar(progress: bool) -> Any:
    if not progress:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    return tqdm(desc="pneu.calibrate", unit="run")
