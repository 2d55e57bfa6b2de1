"""Reproduces the three papers' figures from simulation.

- SYNC (sync-step): both cylinders following the 0.3 m step, their
  tracking errors and the synchronisation error (SYNC Figs. 7-8 style);
- SOFT (soft-rotary): rotation tracking of each case with the
  fixed-volume and the variable-volume controller, and the Table I bars
  (rotation and pressure RMSE, PWM RMS and PWM total variation per case
  and model);
- VERT (vertical-poly): the 200 mm polynomial move, its error and the
  input (VERT Figs. 5-6 style).

Prints SOFT Table I from simulation as Markdown (the 0.25 Hz table of
docs/soft-rotary-volume.md) and the paths of the figures.

Run:  python python/examples/paper_figures.py --out figures/ [--duration S]
(`--duration` shortens every scenario, for a quick look or a smoke test.)
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import pneu

DEG = 180.0 / np.pi


def three_panels(scenario: str, duration: float | None):
    """Runs `scenario`; returns the result, its signals, the time, and a
    figure of three panels on one time axis with the reference position
    [mm] drawn in the first."""
    r = pneu.simulate(scenario, duration=duration)
    s, t = r.signals, r.signals["t"]
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(7, 8), constrained_layout=True)
    ax[0].plot(t, 1e3 * s["reference.x_ref"], "k--", label="x_d")
    return r, s, t, fig, ax


def save(fig, path: Path) -> None:
    """Writes `fig` to `path` (150 dpi) and closes it."""
    fig.savefig(path, dpi=150)
    plt.close(fig)


def sync_paper(out: Path, duration: float | None) -> Path:
    r, s, t, fig, ax = three_panels("sync-step", duration)
    ax[0].plot(t, 1e3 * s["plant.cyl1_x"], label="cylinder 1")
    ax[0].plot(t, 1e3 * s["plant.cyl2_x"], label="cylinder 2")
    ax[0].set_ylabel("position [mm]")
    ax[1].plot(t, 1e3 * (s["plant.cyl1_x"] - s["reference.x_ref"]), label="e1")
    ax[1].plot(t, 1e3 * (s["plant.cyl2_x"] - s["reference.x_ref"]), label="e2")
    ax[1].set_ylabel("tracking error [mm]")
    ax[2].plot(t, 1e3 * (s["plant.cyl1_x"] - s["plant.cyl2_x"]), "k", label="x1 - x2")
    ax[2].set_ylabel("synchronisation error [mm]")
    ax[2].set_xlabel("t [s]")
    m = r.metrics
    fig.suptitle(
        "SYNC sync-step: max |e1| %.2f mm, max |e2| %.2f mm, max |x1-x2| %.2f mm"
        % (1e3 * m["cyl1.max_abs_error_m"], 1e3 * m["cyl2.max_abs_error_m"], 1e3 * m["sync.max_abs_error_m"])
    )
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize="small")
    path = out / "sync_paper_sync_step.png"
    save(fig, path)
    return path


# SOFT Table I's columns and the PWM total variation: (metric key, header).
TABLE1 = (
    ("rotation_mae_deg", "rotation MAE"),
    ("rotation_rmse_deg", "rotation RMSE"),
    ("pressure_mae_kpa", "pressure MAE"),
    ("pressure_rmse_kpa", "pressure RMSE"),
    ("pwm_ma", "PWM MA"),
    ("pwm_rms", "PWM RMS"),
    ("pwm_total_variation", "PWM total variation"),
)


def print_table1(metrics: dict[str, float], groups: list[str]) -> None:
    """Prints Table I as Markdown, each cell fixed / variable (rotation in
    deg, pressure in kPa)."""
    print("| case | " + " | ".join(h for _, h in TABLE1) + " |")
    print("|---|" + "---|" * len(TABLE1))
    for g in groups:
        cells = []
        for key, _ in TABLE1:
            f, v = (metrics[f"{g}.{m}.{key}"] for m in ("fixed", "variable"))
            digits = 1 if key == "pwm_total_variation" else 3
            cells.append(f"{f:.{digits}f} / {v:.{digits}f}")
        print(f"| {g} | " + " | ".join(cells) + " |")


def soft_paper(out: Path, duration: float | None) -> list[Path]:
    r = pneu.simulate("soft-rotary", duration=duration)
    groups = sorted({c.split(".")[0] for c in r.cases})
    fig, ax = plt.subplots(len(groups), 1, sharex=True, figsize=(7, 2.2 * len(groups)), constrained_layout=True)
    for a, g in zip(np.atleast_1d(ax), groups):
        for model, style in (("fixed", "-"), ("variable", "-")):
            s = r.case(f"{g}.{model}")
            a.plot(s["t"], DEG * s["plant.theta"], style, label=f"{model} volume", linewidth=0.9)
        a.plot(s["t"], DEG * s["reference.theta_ref"], "k--", label="reference", linewidth=0.8)
        a.set_ylabel(f"{g}: rotation [deg]")
        a.grid(alpha=0.3)
        a.legend(fontsize="x-small", ncol=3)
    np.atleast_1d(ax)[-1].set_xlabel("t [s]")
    fig.suptitle("SOFT soft rotary actuator: fixed vs variable volume model")
    p1 = out / "soft_paper_tracking.png"
    save(fig, p1)

    # Table I: rotation and pressure RMSE, PWM RMS and total variation per
    # case and model.
    panels = (
        ("rotation_rmse_deg", "rotation RMSE [deg]"),
        ("pressure_rmse_kpa", "pressure RMSE [kPa]"),
        ("pwm_rms", "PWM RMS"),
        ("pwm_total_variation", "PWM total variation"),
    )
    fig, ax = plt.subplots(1, len(panels), figsize=(14, 3.5), constrained_layout=True)
    x = np.arange(len(groups))
    for i, model in enumerate(("fixed", "variable")):
        for a, (key, _) in zip(ax, panels):
            a.bar(x + 0.4 * i - 0.2, [r.metrics[f"{g}.{model}.{key}"] for g in groups], 0.4, label=model)
    for a, (_, title) in zip(ax, panels):
        a.set_xticks(x, groups)
        a.set_title(title)
        a.grid(alpha=0.3, axis="y")
    ax[0].legend(fontsize="small", loc="lower left")
    print_table1(r.metrics, groups)
    fig.suptitle("SOFT Table I from simulation")
    p2 = out / "soft_paper_table1.png"
    save(fig, p2)
    return [p1, p2]


def vert_paper(out: Path, duration: float | None) -> Path:
    r, s, t, fig, ax = three_panels("vertical-poly", duration)
    ax[0].plot(t, 1e3 * s["plant.x"], label="x")
    ax[0].set_ylabel("position [mm]")
    ax[1].plot(t, 1e3 * (s["plant.x"] - s["reference.x_ref"]))
    ax[1].set_ylabel("tracking error [mm]")
    ax[2].plot(t, s["command.u"], linewidth=0.8)
    ax[2].set_ylabel("valve input u")
    ax[2].set_xlabel("t [s]")
    fig.suptitle("VERT vertical-poly (FSBASMC): max |e| %.3f mm" % (1e3 * r.metrics["max_abs_error_m"]))
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].legend(fontsize="small")
    path = out / "vert_paper_vertical_poly.png"
    save(fig, path)
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("figures"))
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds per scenario (default: each scenario's own)")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for p in [sync_paper(args.out, args.duration), *soft_paper(args.out, args.duration), vert_paper(args.out, args.duration)]:
        print(p)


if __name__ == "__main__":
    main()
