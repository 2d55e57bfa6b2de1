"""Paper-style figures of a run: tracking, tracking error, pressures, inputs.

Works on any signal mapping with the simulator's names (``SimResult.signals``
or :func:`pneu.read_mcap`): each reference signal (``reference.x_ref``,
``reference.x1_ref``, ``reference.theta_ref``; derivatives ``*_dot`` are
skipped) is paired with the plant signal of the same base name
(``plant.x``, ``plant.x1``, ``plant.theta``), positions are shown in mm,
angles in degrees, pressures in kPa (absolute), commands as logged.
Needs matplotlib; uses the Agg backend when no display backend was chosen.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = ["plot_log", "plot_signals", "tracking_pairs"]

FloatArray = npt.NDArray[np.float64]

_DERIV = re.compile(r"_(dot|ddot|dddot|rate)$|_d+ot_")


def _base(ref: str) -> str:
    for suffix in ("_ref", "_des", "_d", "_r"):
        if ref.endswith(suffix):
            return ref[: -len(suffix)]
    if ref.startswith("ref_"):
        return ref[4:]
    return ref


def _unit(name: str) -> tuple[float, str]:
    """Display scale and unit of a signal from its name (the last dotted
    part): angles (``theta``, ``cyl1_theta``, ``theta_eq``) in degrees,
    pressures (``p_a``, ``cyl1_p_b``, ``pressure``, ``p_reg``) in kPa,
    positions (``x``, ``x1``, ``cyl2_x``) in mm."""
    n = name.split(".")[-1]
    if re.search(r"(^|_)(theta|phi|angle)(_|$)", n):
        return 180.0 / np.pi, "deg"
    if n == "pressure" or re.search(r"(^|_)p(_[a-z]+)?$", n):
        return 1e-3, "kPa"
    if re.search(r"(^|_)(x|y|z)\d*$", n):
        return 1e3, "mm"
    return 1.0, ""


def tracking_pairs(signals: Mapping[str, FloatArray]) -> list[tuple[str, str]]:
    """``(reference key, plant key)`` pairs that the figure plots as tracking:
    each reference without a derivative suffix, with the plant signal of
    its base name, or every plant signal ending in ``_<base>`` (the
    cylinders ``cyl1_x``, ``cyl2_x`` of a pair following one ``x_ref``).

    >>> z = np.zeros(1)
    >>> tracking_pairs({"t": z, "reference.x_ref": z, "reference.x_ref_dot": z, "plant.x": z})
    [('reference.x_ref', 'plant.x')]
    >>> tracking_pairs({"t": z, "reference.x_ref": z, "plant.cyl1_x": z, "plant.cyl2_x": z, "plant.cyl1_v": z})
    [('reference.x_ref', 'plant.cyl1_x'), ('reference.x_ref', 'plant.cyl2_x')]
    """
    out = []
    for k in signals:
        if not k.startswith("reference."):
            continue
        r = k[len("reference.") :]
        if _DERIV.search(r):
            continue
        base = _base(r)
        if f"plant.{base}" in signals:
            out.append((k, f"plant.{base}"))
            continue
        out.extend((k, p) for p in signals if p.startswith("plant.") and p.endswith(f"_{base}"))
    return out


def _matplotlib() -> Any:
    import matplotlib

    if "MPLBACKEND" not in os.environ and matplotlib.get_backend().lower() not in ("agg", "pdf", "svg"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_signals(signals: Mapping[str, FloatArray], *, title: str = "") -> Figure:
    """The four-panel figure (tracking, tracking error, pressures, inputs) of
    one run's signals; panels without signals say so.

    >>> r = pneu.simulate("vertical-poly", duration=0.1)
    >>> fig = plot_signals(r.signals, title="vertical-poly")
    >>> [ax.get_title() for ax in fig.axes]
    ['tracking', 'tracking error', 'pressures', 'inputs']
    """
    plt = _matplotlib()
    if "t" not in signals:
        raise ValueError("the signals have no time column `t`")
    t = np.asarray(signals["t"])
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(7.0, 9.0), constrained_layout=True)
    ax_track, ax_err, ax_p, ax_u = axes
    pairs = tracking_pairs(signals)
    for ref, plant in pairs:
        scale, unit = _unit(plant)
        name = plant.split(".", 1)[1]
        (line,) = ax_track.plot(t, scale * np.asarray(signals[plant]), label=f"{name}")
        ax_track.plot(t, scale * np.asarray(signals[ref]), "--", color=line.get_color(), label=f"{name} desired")
        ax_err.plot(
            t,
            scale * (np.asarray(signals[plant]) - np.asarray(signals[ref])),
            color=line.get_color(),
            label=f"e_{name} [{unit}]",
        )
    units = sorted({_unit(p)[1] for _, p in pairs})
    ax_track.set_title("tracking")
    ax_track.set_ylabel(" / ".join(u for u in units if u) or "value")
    ax_err.set_title("tracking error")
    ax_err.set_ylabel(" / ".join(u for u in units if u) or "error")
    # Synchronisation error of a pair following one reference (SYNC).
    same_ref = [p for r, p in pairs if r == pairs[0][0]] if pairs else []
    if len(same_ref) >= 2:
        a, b = same_ref[0], same_ref[1]
        scale, unit = _unit(a)
        na, nb = a.split(".", 1)[1], b.split(".", 1)[1]
        ax_err.plot(
            t, scale * (np.asarray(signals[a]) - np.asarray(signals[b])), "k:", label=f"{na} - {nb} [{unit}]"
        )
    pressures = [k for k in signals if k.startswith("plant.") and _unit(k)[1] == "kPa"]
    for k in pressures:
        ax_p.plot(t, 1e-3 * np.asarray(signals[k]), label=k.split(".", 1)[1])
    # Desired pressures: pressure references and the controllers' desired
    # pressures (diagnostics `p_d`, `cyl1_p_ad`).
    for k in signals:
        desired_ref = k.startswith("reference.") and _unit(k)[1] == "kPa" and not _DERIV.search(k)
        desired_diag = k.startswith("diagnostics.") and re.search(r"(^|_)p_a?d$", k.split(".", 1)[1])
        if desired_ref or desired_diag:
            ax_p.plot(t, 1e-3 * np.asarray(signals[k]), "--", label=k.split(".", 1)[1])
    ax_p.set_title("pressures")
    ax_p.set_ylabel("kPa (abs)")
    commands = [k for k in signals if k.startswith("command.") and not k.endswith("_applied")]
    for k in commands:
        ax_u.plot(t, np.asarray(signals[k]), label=k.split(".", 1)[1], linewidth=0.8)
    ax_u.set_title("inputs")
    ax_u.set_ylabel("command")
    ax_u.set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize="small", ncol=2)
        else:
            ax.text(0.5, 0.5, "no signals", transform=ax.transAxes, ha="center", va="center", color="gray")
    if title:
        fig.suptitle(title)
    figure: Figure = fig
    return figure


def save_figure(fig: Figure, out: str | os.PathLike[str], dpi: int) -> None:
    """Writes ``fig`` to ``out`` in the format its extension names: rendered
    in memory first, then written with every write error raised
    (``OSError``): matplotlib's own ``savefig`` to a path drops the error
    of a full device (``/dev/full``) and returns as if the figure were
    written."""
    import io

    fmt = os.path.splitext(os.fspath(out))[1][1:].lower() or None
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi)
    with open(out, "wb") as f:
        f.write(buf.getvalue())


def plot_log(
    log: str | os.PathLike[str] | Mapping[str, FloatArray],
    out: str | os.PathLike[str] | None = None,
    *,
    title: str | None = None,
    dpi: int = 150,
) -> Figure:
    """The figure of an MCAP log (a path, read with :func:`pneu.read_mcap`)
    or of a signal mapping, saved to ``out`` when given.

    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = pneu.simulate("reference-cylinder", duration=0.05, out=d / "run.mcap")
    >>> _ = plot_log(d / "run.mcap", d / "run.png")
    >>> (d / "run.png").stat().st_size > 10_000
    True
    """
    from .logs import read_mcap

    name = ""
    if isinstance(log, (str, os.PathLike)):
        decoded = read_mcap(log)
        scenario = decoded.metadata.get("pneu.scenario", {}).get("scenario", "")
        file = os.path.basename(os.fspath(log))
        name = f"{scenario} ({file})" if scenario else file
        signals: Mapping[str, FloatArray] = decoded
    else:
        signals = log
    fig = plot_signals(signals, title=title if title is not None else name)
    if out is not None:
        save_figure(fig, out, dpi)
    return fig
