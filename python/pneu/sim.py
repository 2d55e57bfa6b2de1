"""Simulation from Python: ``simulate`` one scenario, ``sweep`` many.

Both run pneu-sim's own run loop (the code behind ``pneu-sim run``) in Rust
with the GIL released, so ``SimResult.metrics`` are the command's
``summary.json`` metrics bit for bit and threads run in parallel.
"""

from __future__ import annotations

import itertools
import math
import os
import time
from concurrent.futures import Executor, Future, ThreadPoolExecutor, as_completed, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Literal, Mapping, Sequence, Union, overload

import numpy as np
import numpy.typing as npt

from . import _pneu

if TYPE_CHECKING:  # pragma: no cover
    from typing import TypedDict

    import pandas
    from matplotlib.figure import Figure
    from typing_extensions import Unpack

    class _SweepOptions(TypedDict, total=False):
        """The keywords of ``sweep`` besides ``return_exceptions`` (which
        picks the overload), declared once for both overloads."""

        executor: Executor | None
        progress: bool
        duration: float | None
        signals: bool
        max_workers: int | None

__all__ = ["SimResult", "simulate", "sweep", "Scenario", "SweepConfig", "MAX_RECORDING_BYTES", "MAX_SWEEP_ENTRIES"]

#: Most bytes ``simulate`` records in memory (8 bytes per logged field per
#: tick, all cases together): a longer recorded run raises ``MemoryError``
#: before it starts (run it with ``signals=False``, and ``out=`` to keep
#: the signals on disk).
MAX_RECORDING_BYTES: int = _pneu.MAX_RECORDING_BYTES
#: Most entries of one ``sweep`` (``configs`` is read up to one more).
MAX_SWEEP_ENTRIES: int = 1_000_000
#: ``simulate`` shows a progress bar (tqdm, when installed) once a run has
#: taken this long (s).
PROGRESS_AFTER_S: float = 2.0

#: A scenario: a built-in name (``"sync-step"``), a TOML file path or TOML text.
Scenario = Union[str, "os.PathLike[str]"]
#: One entry of a sweep: a scenario, or a ``(scenario, overrides)`` pair.
SweepConfig = Union[Scenario, tuple[Scenario, Union[Mapping[str, Any], None]]]

FloatArray = npt.NDArray[np.float64]


@dataclass
class SimResult:
    """The outcome of one simulated scenario (plain data: it pickles).

    Attributes:
        scenario: the scenario's name.
        metrics: the figures of merit, flat dotted keys, exactly the
            ``metrics`` of the ``summary.json`` that ``pneu-sim run`` writes
            for the same configuration (NaN where the JSON has ``null``);
            multi-case scenarios prefix each key with the case
            (``a1.fixed.rotation_rmse_deg``).
        signals: every logged signal as a float64 array: ``"t"`` (s) and
            ``"<channel>.<field>"`` such as ``"plant.x"``, ``"reference.x_ref"``,
            ``"measurement.x"`` (NaN where a reading is missing),
            ``"command.u"`` and ``"command.u_applied"``; the names of the MCAP
            log's fields. A multi-case scenario (``soft-rotary``) prefixes
            every name with its case, each case with its own time:
            ``"a1.fixed.t"``, ``"a1.fixed.plant.theta"``; :meth:`case` gives
            one case's signals without the prefix. Empty when the run was not
            recorded (``sweep`` without ``signals=True``).
        faults: the fault transitions, as in ``summary.json``.
        wall_time_s: wall-clock time of the run loops (s), with finishing
            the log of a logged run, as in ``summary.json``.
        duration_s: simulated time (s), all cases together.
        control_rate_hz: the control rate (Hz).
        ticks: control ticks run, all cases together.
        interrupted: the run was stopped early.
        final_state: the true plant signals at the end, by name (SI).
        cases: the case names in run order (``[""]`` without cases).
        events: event messages ``(case, topic, t_s, message)``.
        logs: the MCAP files written (``out=``), one per case.
    """

    scenario: str
    metrics: dict[str, float]
    signals: dict[str, FloatArray] = field(default_factory=dict, repr=False)
    faults: list[dict[str, Any]] = field(default_factory=list)
    wall_time_s: float = 0.0
    duration_s: float = 0.0
    control_rate_hz: float = 0.0
    ticks: int = 0
    interrupted: bool = False
    final_state: dict[str, float] = field(default_factory=dict, repr=False)
    cases: list[str] = field(default_factory=list)
    events: list[tuple[str, str, float, dict[str, Any]]] = field(default_factory=list, repr=False)
    logs: list[str] = field(default_factory=list)

    @classmethod
    def _from_raw(cls, raw: Mapping[str, Any]) -> SimResult:
        return cls(
            scenario=raw["scenario"],
            metrics=dict(raw["metrics"]),
            signals=dict(raw["signals"]),
            faults=list(raw["faults"]),
            wall_time_s=float(raw["wall_time_s"]),
            duration_s=float(raw["duration_s"]),
            control_rate_hz=float(raw["control_rate_hz"]),
            ticks=int(raw["ticks"]),
            interrupted=bool(raw["interrupted"]),
            final_state=dict(raw["final_state"]),
            cases=list(raw["cases"]),
            events=[(str(c), str(tp), float(t), dict(m)) for c, tp, t, m in raw["events"]],
            logs=list(raw["logs"]),
        )

    @property
    def multi_case(self) -> bool:
        """True for a scenario with cases (signal names carry a case prefix)."""
        return self.cases != [""]

    def case(self, name: str) -> dict[str, FloatArray]:
        """The signals of case ``name`` without its prefix (``"t"``,
        ``"plant.theta"``, ...); for a scenario without cases, ``name`` must be
        ``""`` and this is :attr:`signals`.

        >>> r = pneu.simulate("soft-rotary", duration=0.01)
        >>> r.cases[:2]
        ['a1.fixed', 'a1.variable']
        >>> len(r.case("a1.fixed")["t"])
        10
        """
        if name not in self.cases:
            raise KeyError(f"no case {name!r} (cases: {', '.join(self.cases)})")
        if name == "":
            return dict(self.signals)
        prefix = name + "."
        return {k[len(prefix):]: v for k, v in self.signals.items() if k.startswith(prefix)}

    def summary(self) -> dict[str, Any]:
        """The ``summary.json`` dict of the command (NaN metrics as ``None``)."""

        def nan_none(d: Mapping[str, float]) -> dict[str, float | None]:
            return {k: (None if math.isnan(v) else v) for k, v in d.items()}

        return {
            "scenario": self.scenario,
            "duration_s": self.duration_s,
            "control_rate_hz": self.control_rate_hz,
            "wall_time_s": self.wall_time_s,
            "metrics": nan_none(self.metrics),
            "faults": self.faults,
            "ticks": self.ticks,
            "interrupted": self.interrupted,
            "final_state": nan_none(self.final_state),
        }

    def to_pandas(self, case: str | None = None) -> pandas.DataFrame:
        """The signals as a ``pandas.DataFrame`` indexed by ``t`` (needs pandas).

        For a multi-case scenario, ``case`` picks one case; without it the
        cases are stacked with a ``case`` column.

        >>> df = pneu.simulate("reference-cylinder", duration=0.01).to_pandas()
        >>> df.index.name, len(df), "plant.x" in df.columns
        ('t', 10, True)
        """
        import pandas as pd

        if not self.signals:
            raise ValueError("this result has no signals (run with signals=True)")
        if not self.multi_case or case is not None:
            sig = self.case(case if case is not None else "")
            return pd.DataFrame({k: v for k, v in sig.items() if k != "t"}, index=pd.Index(sig["t"], name="t"))
        frames = []
        for c in self.cases:
            df = self.to_pandas(c)
            df.insert(0, "case", c)
            frames.append(df)
        return pd.concat(frames)

    def plot(self, case: str | None = None, path: str | os.PathLike[str] | None = None) -> Figure:
        """Paper-style figure of the run (tracking, errors, pressures, inputs;
        needs matplotlib); a multi-case scenario plots ``case`` (default: the
        first). Written to ``path`` when given.

        >>> fig = pneu.simulate("reference-cylinder", duration=0.05).plot()
        >>> [ax.get_title() for ax in fig.axes][:2]
        ['tracking', 'tracking error']
        """
        from .plot import plot_signals

        name = case if case is not None else self.cases[0]
        title = self.scenario if name == "" else f"{self.scenario} {name}"
        fig = plot_signals(self.case(name), title=title)
        if path is not None:
            fig.savefig(path, dpi=150)
        return fig


def simulate(
    scenario: Scenario,
    overrides: Mapping[str, Any] | None = None,
    *,
    duration: float | None = None,
    out: str | os.PathLike[str] | None = None,
    signals: bool = True,
    progress: bool = True,
) -> SimResult:
    """Runs a scenario and returns its metrics and signals.

    Args:
        scenario: a built-in name (see :func:`pneu.scenarios`), a path to a
            TOML scenario file (``os.PathLike``, or a string ending in
            ``.toml``), or TOML text.
        overrides: dotted keys to values, applied before validation like the
            command's ``--set`` (``{"plant.mass": 1.5, "faults[0].end_s":
            2.0}``); values are bool, int, float, str, numpy scalars and
            arrays, or lists / dicts of them. A dict value merges into the
            table at its key (``{"sensors.cyl1_x": {"noise_std": 1e-5}}``
            changes only ``noise_std``), as ``pneu.Controller`` overrides
            do, except that a dict with a ``kind`` key selects a variant and
            replaces the table whole (``{"controller": {"kind": "replay",
            "file": "rig.mcap"}}``); any other value replaces. The command's
            ``--set`` follows the same rule for an inline table
            (``--set 'sensors.cyl1_x={noise_std=1e-5}'``). Containers nest
            at most 32 deep, hold at most 1,000,000 entries and must not
            contain themselves (``ValueError`` naming the key); a key path
            (merged dict keys included) has at most 64 dotted parts and
            indices (``pneu.ConfigError`` naming it).
        duration: simulated time (s), like ``--duration``.
        out: write the MCAP log there too (one file per case for a multi-case
            scenario: ``run.a1.fixed.mcap``).
        signals: record the signals in memory (``SimResult.signals``); at
            most :data:`MAX_RECORDING_BYTES` (2 GiB) of them, else
            ``MemoryError`` before the run starts.
        progress: show a progress bar (tqdm, when installed) once the run
            has taken more than :data:`PROGRESS_AFTER_S` seconds.

    Raises:
        pneu.ScenarioNotFound: (a ``KeyError``) no built-in scenario of that
            name; the message lists the built-in names.
        pneu.ConfigError: (a ``ValueError``) an unknown key, a value of the
            wrong type, out of range or not finite; ``.key`` names it.
        pneu.ScenarioParseError: the text is not TOML.
        pneu.SimulationError: the plant diverged.
        pneu.LogError: ``out`` cannot be written.
        FileNotFoundError: a scenario file that does not exist.
        TypeError: an argument of the wrong type.
        MemoryError: the signals to record exceed ``MAX_RECORDING_BYTES``.

    The GIL is released while the scenario runs; Ctrl-C stops it
    (``KeyboardInterrupt``, the log finished).

    >>> r = pneu.simulate("sync-step", {"plant.cyl2.mass": 1.2}, duration=0.2)
    >>> r.ticks, float(r.signals["t"][-1])
    (200, 0.199)
    >>> sorted(k for k in r.metrics if k.startswith("sync."))
    ['sync.max_abs_error_m', 'sync.mean_abs_error_m', 'sync.rms_error_m']
    """
    if isinstance(scenario, os.PathLike):
        scenario = os.fspath(scenario)
        if not isinstance(scenario, str):
            raise TypeError("`scenario` path must be a text path")
        scenario_arg: Any = Path(scenario)
    else:
        scenario_arg = scenario
    bar = _RunProgress(str(scenario_arg)) if progress else None
    try:
        raw = _pneu._simulate(scenario_arg, overrides, duration=duration, out=out, record=signals, progress=bar)
    finally:
        if bar is not None:
            bar.close()
    return SimResult._from_raw(raw)


class _RunProgress:
    """The progress callback of one ``simulate`` call: a tqdm bar per case,
    opened once the run has taken ``PROGRESS_AFTER_S``."""

    def __init__(self, name: str) -> None:
        self.name = name if "\n" not in name else "scenario"
        self.start = time.monotonic()
        self.bar: Any = None
        self.last = 0

    def __call__(self, done: int, total: int) -> None:
        if done < self.last:  # the next case
            self.close()
        self.last = done
        if self.bar is None:
            if time.monotonic() - self.start < PROGRESS_AFTER_S:
                return
            try:
                from tqdm.auto import tqdm
            except ImportError:
                return
            self.bar = tqdm(total=total, desc=f"pneu.simulate {self.name}", unit="tick")
        self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _normalise(config: Any, index: int) -> tuple[str, dict[str, Any] | None]:
    """A sweep entry as plain picklable data: (scenario name or TOML text,
    overrides). A file is read here, so remote workers need no shared disk."""
    overrides: Any = None
    if isinstance(config, tuple):
        if len(config) != 2:
            raise TypeError(f"configs[{index}]: a tuple must be (scenario, overrides)")
        config, overrides = config
    if overrides is not None and not isinstance(overrides, Mapping):
        raise TypeError(f"configs[{index}]: overrides must be a dict or None, got {type(overrides).__name__}")
    if isinstance(config, os.PathLike) or (isinstance(config, str) and config.endswith(".toml") and "\n" not in config):
        config = Path(os.fspath(config)).read_text()
    if not isinstance(config, str):
        raise TypeError(
            f"configs[{index}]: expected a scenario name, TOML path or text, or a (scenario, overrides) pair, "
            f"got {type(config).__name__}"
        )
    return config, (dict(overrides) if overrides is not None else None)


def _run_one(
    scenario: str, overrides: dict[str, Any] | None, duration: float | None, signals: bool, stop: Any = None
) -> SimResult:
    """One sweep task (module level, so executors can pickle it); ``stop``
    (a ``StopToken``, local threads only) stops the run when set."""
    raw = _pneu._simulate(scenario, overrides, duration=duration, record=signals, stop=stop)
    return SimResult._from_raw(raw)


def _entries(configs: Iterable[SweepConfig]) -> list[Any]:
    """The entries of ``configs``, at most ``MAX_SWEEP_ENTRIES``."""
    if isinstance(configs, (str, bytes, os.PathLike, Mapping)):
        raise TypeError(
            f"`configs` must be an iterable of sweep entries (scenarios or (scenario, overrides) pairs), "
            f"not a single `{type(configs).__name__}`: wrap one entry in a list"
        )
    try:
        it = iter(configs)
    except TypeError:
        raise TypeError(f"`configs` must be an iterable of sweep entries, got `{type(configs).__name__}`") from None
    entries = list(itertools.islice(it, MAX_SWEEP_ENTRIES + 1))
    if len(entries) > MAX_SWEEP_ENTRIES:
        raise ValueError(f"`configs` has more than {MAX_SWEEP_ENTRIES} entries (an endless iterable?)")
    return entries


def _worker_count(max_workers: Any, own: bool) -> int:
    """``sweep``'s ``max_workers`` checked: ``None`` (the CPU count) or an
    integer of at least 1 (not a bool, NaN or float, which the thread pool
    would take: NaN starts no thread and waits forever, 0 would be taken as
    unset); with an ``executor`` of the caller's it must be ``None``, since
    it would have no effect."""
    if max_workers is None:
        return os.cpu_count() or 1
    if not own:
        raise ValueError("`max_workers` sizes the local threads; with `executor` it must be None")
    if isinstance(max_workers, bool) or not isinstance(max_workers, (int, np.integer)):
        raise TypeError(f"`max_workers` must be an int or None, got `{type(max_workers).__name__}`")
    if max_workers < 1:
        raise ValueError(f"`max_workers` must be at least 1, got {int(max_workers)}")
    return int(max_workers)


def _annotate(e: BaseException, index: int | None, entry: Any, results: list[SimResult | None]) -> None:
    """Marks the exception raised out of a sweep with the failing entry
    (``sweep_index``, ``sweep_config``; None for an interrupt) and the
    results of the runs that finished (``sweep_results``, one per entry,
    None where a run failed, was cancelled or stopped); a note names the
    entry."""
    e.sweep_index = index  # type: ignore[attr-defined]
    e.sweep_config = entry  # type: ignore[attr-defined]
    e.sweep_results = results  # type: ignore[attr-defined]
    if hasattr(e, "add_note"):
        done = sum(r is not None for r in results)
        where = f"configs[{index}] = {entry!r}" if index is not None else "interrupted"
        e.add_note(f"pneu.sweep: {where}; {done} of {len(results)} runs finished (in .sweep_results)")


@overload
def sweep(
    configs: Iterable[SweepConfig],
    *,
    return_exceptions: Literal[False] = ...,
    **options: Unpack[_SweepOptions],
) -> list[SimResult]: ...


@overload
def sweep(
    configs: Iterable[SweepConfig],
    *,
    return_exceptions: Literal[True],
    **options: Unpack[_SweepOptions],
) -> list[SimResult | Exception]: ...


def sweep(
    configs: Iterable[SweepConfig],
    *,
    executor: Executor | None = None,
    progress: bool = True,
    duration: float | None = None,
    signals: bool = False,
    max_workers: int | None = None,
    return_exceptions: bool = False,
) -> list[SimResult] | list[SimResult | Exception]:
    """Runs many configurations in parallel; results in the order given.

    Args:
        configs: an iterable (a list, not a single string) of entries, each
            a scenario (name, TOML path or text) or a ``(scenario,
            overrides)`` pair; at most :data:`MAX_SWEEP_ENTRIES`. Files are
            read before submission, so tasks are plain picklable data (name
            or TOML text, dict).
        executor: any ``concurrent.futures.Executor``: a process pool, a Dask
            cluster's ``client.get_executor()``, Ray's; the workers need
            ``pneu`` installed. Default: local threads (``max_workers``,
            default the CPU count), which run in parallel because the
            simulation releases the GIL.
        progress: show a tqdm progress bar when tqdm is installed.
        duration: simulated time (s) for every run.
        signals: also return every run's signals (memory grows with
            runs x ticks); default: metrics, faults and summary only.
        max_workers: the number of local threads, an int of at least 1
            (``TypeError`` / ``ValueError`` naming it otherwise); only
            without ``executor``.
        return_exceptions: put a failing run's exception in its place in
            the list instead of raising it (every run is run).

    A failing run's own exception is raised (``pneu.ConfigError`` naming
    the key, ...) once the runs already started have finished; queued runs
    are cancelled. It carries ``sweep_index`` and ``sweep_config`` (the
    failing entry, also in a note) and ``sweep_results`` (one per entry:
    the ``SimResult`` of every run that finished, else None). Ctrl-C
    (``KeyboardInterrupt``) cancels the queued runs and stops the running
    ones within 1000 ticks (local threads; another executor's running tasks
    finish), with ``sweep_results`` likewise.

    >>> rs = pneu.sweep([("reference-cylinder", {"plant.mass": m}) for m in (1.0, 2.0)],
    ...                 duration=0.1, progress=False)
    >>> len(rs), rs[0].ticks
    (2, 100)
    >>> rs[1].metrics == pneu.simulate("reference-cylinder", {"plant.mass": 2.0}, duration=0.1).metrics
    True
    """
    entries = _entries(configs)
    tasks = [_normalise(c, i) for i, c in enumerate(entries)]
    own = executor is None
    workers = _worker_count(max_workers, own)
    stop = _pneu.StopToken() if own else None
    pool: Executor = ThreadPoolExecutor(max_workers=workers) if own else executor  # type: ignore[assignment]
    results: list[SimResult | None] = [None] * len(tasks)
    failures: dict[int, Exception] = {}
    futures: list[Future[SimResult]] = []
    bar = None

    def collect(f: Future[SimResult], i: int) -> None:
        if f.cancelled():
            return
        e = f.exception()
        if e is None:
            results[i] = f.result()
        elif isinstance(e, Exception):
            failures.setdefault(i, e)
        else:
            raise e

    try:
        for s, o in tasks:  # a loop: an interrupt here knows what was submitted
            futures.append(pool.submit(_run_one, s, o, duration, signals, stop))
        index = {f: i for i, f in enumerate(futures)}
        bar = _progress_bar(len(futures)) if progress else None
        for f in as_completed(futures):
            if bar is not None:
                bar.update(1)
            collect(f, index[f])
            if failures and not return_exceptions:
                for g in futures:
                    g.cancel()
                wait(futures)
                for g in futures:
                    if results[index[g]] is None:
                        collect(g, index[g])
                first = min(failures)
                _annotate(failures[first], first, entries[first], results)
                raise failures[first]
    except KeyboardInterrupt as e:
        for g in futures:
            g.cancel()
        if stop is not None:
            stop.set()
        wait(futures)
        for i, g in enumerate(futures):
            if not g.cancelled() and g.exception() is None and not g.result().interrupted:
                results[i] = g.result()
        _annotate(e, None, None, results)
        raise
    finally:
        if bar is not None:
            bar.close()
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
    if return_exceptions:
        out: list[SimResult | Exception] = []
        for i, r in enumerate(results):
            if i in failures:
                out.append(failures[i])
            elif r is not None:
                out.append(r)
        return out
    return [r for r in results if r is not None]


def _progress_bar(total: int) -> Any:
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc="pneu.sweep", unit="run")


def metrics_table(results: Sequence[SimResult], keys: Sequence[str]) -> FloatArray:
    """The metrics ``keys`` of each result as a (runs x keys) array."""
    return np.array([[r.metrics[k] for k in keys] for r in results], dtype=np.float64)
