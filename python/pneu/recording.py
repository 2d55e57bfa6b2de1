"""Recordings of a rig (or of a pneu-sim run) read for calibration.

``read_recording(path)`` reads an MCAP log (pneu-sim's, through
:func:`pneu.read_mcap`) or a CSV table with a header row and a time column
``t`` (what ``SimResult.to_pandas().to_csv()`` writes) into a
:class:`Recording`: times and named columns (``"measurement.x"``,
``"command.u_applied"``), and for a pneu-sim log the scenario it was
written from. The checks are those a fit needs: at least two samples, times
finite and increasing; a column's NaN are refused when the column is used
(:meth:`Recording.column`), naming the file, the column and the time.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ._pneu import ConfigError

__all__ = ["Recording", "RecordingError", "read_recording"]

FloatArray = npt.NDArray[np.float64]


class RecordingError(ConfigError):
    """A recording that cannot be used (a ``pneu.ConfigError``, so a
    ``ValueError``). Attributes: ``file``, ``signal`` (the column, or ``""``),
    ``t_s`` (the time at fault, or NaN), and ``key``, ``reason``, ``kind``
    as every ``ConfigError`` (``key`` is ``"recording"``)."""

    def __init__(self, file: str | os.PathLike[str], reason: str, *, signal: str = "", t_s: float = float("nan")):
        where = f"recording {os.fspath(file)}" + (f", signal `{signal}`" if signal else "")
        super().__init__(f"{where}: {reason}")
        self.file = os.fspath(file)
        self.signal = signal
        self.t_s = t_s
        self.key = "recording"
        self.reason = reason
        self.kind = "invalid"


def _toml_kind(toml: str | None, section: str) -> str | None:
    """``kind`` of ``[section]`` in a scenario TOML written by pneu-sim (the
    tag is the table's first key there)."""
    if toml is None:
        return None
    m = re.search(rf'(?m)^\[{re.escape(section)}\]\s*\n\s*kind\s*=\s*"([A-Za-z0-9_]+)"', toml)
    return m.group(1) if m else None


@dataclass
class Recording:
    """One recorded experiment.

    Attributes:
        path: the file.
        t: sample times (s), increasing.
        columns: every column by name (``"measurement.x"``, ``"command.u"``;
            a CSV's own header names).
        scenario_toml: the scenario of a pneu-sim log (its ``pneu.scenario``
            metadata), else None.
    """

    path: Path
    t: FloatArray
    columns: dict[str, FloatArray] = field(repr=False)
    scenario_toml: str | None = field(default=None, repr=False)

    @property
    def plant_kind(self) -> str | None:
        """The plant kind of the scenario the log was written from, if known."""
        return _toml_kind(self.scenario_toml, "plant")

    @property
    def controller_kind(self) -> str | None:
        """The controller kind of the scenario the log was written from, if known."""
        return _toml_kind(self.scenario_toml, "controller")

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample (s)."""
        return float(self.t[-1] - self.t[0])

    def column(self, name: str) -> FloatArray:
        """Column ``name``, all finite; else a :class:`RecordingError` naming
        the column (and the columns there are) or the first non-finite
        sample's time and the length of its stretch."""
        if name not in self.columns:
            known = ", ".join(sorted(self.columns)) or "none"
            raise RecordingError(self.path, f"has no signal `{name}` (signals: {known})", signal=name)
        v = self.columns[name]
        bad = ~np.isfinite(v)
        if bad.any():
            i = int(np.argmax(bad))
            n = int(np.argmin(bad[i:])) if not bad[i:].all() else len(v) - i
            raise RecordingError(
                self.path,
                f"is {v[i]} from t = {self.t[i]} s (sample {i}) for {n} samples; a compared signal must be finite",
                signal=name,
                t_s=float(self.t[i]),
            )
        return v


def _read_csv(path: Path) -> tuple[FloatArray, dict[str, FloatArray]]:
    try:
        text = path.read_text()
    except UnicodeDecodeError as e:
        raise RecordingError(path, f"is not UTF-8 text: {e}") from None
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if not lines:
        raise RecordingError(path, "is empty (a CSV recording needs a header row)")
    names = [c.strip().strip('"') for c in lines[0].split(",")]
    if "t" not in names:
        raise RecordingError(path, f"has no time column `t` (columns: {', '.join(names)})")
    rows: list[list[float]] = []
    for n, ln in enumerate(lines[1:], start=2):
        cells = [c.strip().strip('"') for c in ln.split(",")]
        if len(cells) != len(names):
            raise RecordingError(path, f"line {n} has {len(cells)} cells, the header {len(names)}")
        try:
            rows.append([float(c) if c else float("nan") for c in cells])
        except ValueError:
            raise RecordingError(path, f"line {n} has a cell that is not a number") from None
    if not rows:
        raise RecordingError(path, "has a header but no rows")
    data = np.array(rows, dtype=np.float64)
    cols = {name: np.ascontiguousarray(data[:, i]) for i, name in enumerate(names)}
    return cols.pop("t"), cols


def read_recording(path: str | os.PathLike[str]) -> Recording:
    """Reads an MCAP log or a CSV table (by the extension) as a
    :class:`Recording`.

    Raises:
        pneu.RecordingError: (a ``ValueError``) an unknown extension, an
            unreadable, truncated or malformed file, fewer than two samples,
            a time that is not finite or does not increase.
        FileNotFoundError: the file does not exist.
        TypeError: ``path`` is not a path.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"`recording` must be a path (str or os.PathLike), got {type(path).__name__}")
    p = Path(os.fspath(path))
    if not p.is_file():
        raise FileNotFoundError(f"recording {p}: no such file")
    ext = p.suffix.lower()
    toml: str | None = None
    if ext == ".mcap":
        from . import LogError
        from .logs import read_mcap

        try:
            log = read_mcap(p)
        except (LogError, ValueError, KeyError) as e:
            raise RecordingError(p, f"is not a readable MCAP log: {e}") from None
        if "t" not in log.signals:
            raise RecordingError(p, "has no numeric channel (no pneu-sim signals)")
        t = np.asarray(log.signals["t"], dtype=np.float64)
        cols = {k: np.asarray(v, dtype=np.float64) for k, v in log.signals.items() if k != "t"}
        toml = log.metadata.get("pneu.scenario", {}).get("toml")
    elif ext == ".csv":
        t, cols = _read_csv(p)
    else:
        raise RecordingError(p, "unknown format: the file name must end in .mcap or .csv")
    if len(t) < 2:
        raise RecordingError(p, f"has {len(t)} sample(s); a fit needs at least two")
    bad = ~np.isfinite(t)
    if bad.any():
        i = int(np.argmax(bad))
        raise RecordingError(p, f"the time of sample {i} is {t[i]}, not a finite number", signal="t", t_s=float("nan"))
    back = np.diff(t) <= 0
    if back.any():
        i = int(np.argmax(back)) + 1
        raise RecordingError(
            p, f"the time does not increase at sample {i}: t = {t[i]} s after {t[i - 1]} s", signal="t", t_s=float(t[i])
        )
    return Recording(path=p, t=t, columns=cols, scenario_toml=toml)
