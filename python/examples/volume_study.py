"""Where the soft rotary actuator's variable-volume model pays off.

Runs the built-in `soft-rotary` scenario (cases a1, a2, b1, b2, each with the
fixed- and the variable-volume law) through `pneu.sweep` over ToF update
rate x ToF noise x reference frequency, for both volume sources of the
variable-volume law ("fused": encoder + ToF, "tof": ToF only, SOFT eq. 11),
and reports the ratios variable / fixed of the rotation RMSE, the PWM RMS and
the PWM total variation (means over the four cases; below 1 the
variable-volume law is better). The controller assumes the sensor's noise
(`controller.tof_std` = `sensors.tof.noise_std`). Also sweeps the
fixed-volume law's volume.

Writes two heat maps to `--out` (`volume_study_rotation_rmse.png`,
`volume_study_pwm_rms.png`: one panel per volume source and reference
frequency, ToF rate x ToF noise) and prints the ratios and the fixed-volume
sweep as Markdown tables; the tables in docs/soft-rotary-volume.md are this
script's output at the scenario's duration.

Run:  python python/examples/volume_study.py --out figures/ [--duration S] [--quick]
(`--duration` shortens every case; `--quick` runs only the ends of each
axis.)
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import TwoSlopeNorm

import pneu

SCENARIO = "soft-rotary"
CASES = ("a1", "a2", "b1", "b2")
SOURCES = ("fused", "tof")
SOURCE_LABELS = {"fused": "encoder + ToF", "tof": "ToF only"}
# (metric key, label) of the ratios variable / fixed.
METRICS = (
    ("rotation_rmse_deg", "rotation RMSE"),
    ("pwm_total_variation", "PWM total variation"),
    ("pwm_rms", "PWM RMS"),
)
PLOTTED = ("rotation_rmse_deg", "pwm_rms")


@dataclass(frozen=True)
class Grid:
    """The sweep's axes: reference frequencies [Hz], ToF update rates [Hz],
    ToF noise standard deviations [m], and the fixed-volume law's volumes
    [m^3]."""

    frequencies_hz: tuple[float, ...]
    tof_rates_hz: tuple[float, ...]
    tof_noises_m: tuple[float, ...]
    fixed_volumes_m3: tuple[float, ...]


FULL = Grid(
    frequencies_hz=(0.25, 0.5, 1.0),
    tof_rates_hz=(10.0, 30.0, 100.0, 200.0),
    tof_noises_m=(0.5e-3, 2e-3, 5e-3),
    fixed_volumes_m3=(2e-6, 4e-6, 8e-6, 1.45e-5, 2.0e-5, 2.35e-5, 3.1e-5),
)
QUICK = Grid(
    frequencies_hz=(0.25, 1.0),
    tof_rates_hz=(10.0, 200.0),
    tof_noises_m=(0.5e-3, 5e-3),
    fixed_volumes_m3=(4e-6, 1.45e-5, 3.1e-5),
)


def overrides(source: str, frequency_hz: float, rate_hz: float, noise_m: float) -> dict[str, float | str]:
    """The scenario keys of one point of the ToF sweep."""
    return {
        "reference.frequency_hz": frequency_hz,
        "sensors.tof.update_rate_hz": rate_hz,
        "sensors.tof.noise_std": noise_m,
        "controller.tof_std": noise_m,
        "controller.volume_source": source,
    }


def case_mean(metrics: dict[str, float], model: str, key: str) -> float:
    """Mean of `key` over the four cases for `model` ("fixed" or "variable")."""
    return sum(metrics[f"{c}.{model}.{key}"] for c in CASES) / len(CASES)


@dataclass
class Study:
    """The sweep's results. `ratios[source][metric]` has the shape
    (frequency, ToF rate, ToF noise); `fixed_rmse_deg` has the shape
    (fixed volume, frequency), the fixed law's mean rotation RMSE [deg]."""

    grid: Grid
    ratios: dict[str, dict[str, np.ndarray]]
    fixed_rmse_deg: np.ndarray


def run_study(grid: Grid, duration: float | None) -> Study:
    """Runs the ToF sweep and the fixed-volume sweep in one `pneu.sweep`."""
    points = [
        (s, f, r, n) for s in SOURCES for f in grid.frequencies_hz for r in grid.tof_rates_hz for n in grid.tof_noises_m
    ]
    volumes = [(v, f) for v in grid.fixed_volumes_m3 for f in grid.frequencies_hz]
    configs = [(SCENARIO, overrides(*p)) for p in points]
    configs += [(SCENARIO, {"controller.fixed_volume": v, "reference.frequency_hz": f}) for v, f in volumes]
    results = pneu.sweep(configs, duration=duration, progress=False)
    shape = (len(grid.frequencies_hz), len(grid.tof_rates_hz), len(grid.tof_noises_m))
    ratios = {s: {k: np.empty(shape) for k, _ in METRICS} for s in SOURCES}
    for i, (p, r) in enumerate(zip(points, results)):
        index = np.unravel_index(i % int(np.prod(shape)), shape)
        for k, _ in METRICS:
            ratios[p[0]][k][index] = case_mean(r.metrics, "variable", k) / case_mean(r.metrics, "fixed", k)
    fixed = np.array([case_mean(r.metrics, "fixed", "rotation_rmse_deg") for r in results[len(points) :]])
    return Study(grid, ratios, fixed.reshape(len(grid.fixed_volumes_m3), len(grid.frequencies_hz)))


def print_tables(study: Study) -> None:
    """Prints the ratios (each cell: encoder + ToF ; ToF only) and the
    fixed-volume sweep as Markdown tables."""
    g = study.grid
    for key, label in METRICS:
        print(f"\n{label}, variable / fixed (each cell: encoder + ToF ; ToF only)\n")
        print("| reference | ToF rate | " + " | ".join(f"{n * 1e3:g} mm" for n in g.tof_noises_m) + " |")
        print("|---|---|" + "---|" * len(g.tof_noises_m))
        for i, f in enumerate(g.frequencies_hz):
            for j, r in enumerate(g.tof_rates_hz):
                cells = [" ; ".join(f"{study.ratios[s][key][i, j, k]:.2f}" for s in SOURCES) for k in range(len(g.tof_noises_m))]
                print(f"| {f} Hz | {r:g} Hz | " + " | ".join(cells) + " |")
    print("\nfixed-volume law, mean rotation RMSE over the four cases [deg]\n")
    print("| fixed_volume | " + " | ".join(f"{f} Hz" for f in g.frequencies_hz) + " |")
    print("|---|" + "---|" * len(g.frequencies_hz))
    for v, row in zip(g.fixed_volumes_m3, study.fixed_rmse_deg):
        print(f"| {v:g} | " + " | ".join(f"{x:.3f}" for x in row) + " |")


def heat_map(study: Study, key: str, label: str, path: Path) -> Path:
    """Draws the ratio `key` as heat maps (rows: volume sources, columns:
    reference frequencies; ToF rate x ToF noise), a diverging colour scale
    centred on 1, and writes it to `path`."""
    g = study.grid
    values = np.stack([study.ratios[s][key] for s in SOURCES])
    lo, hi = float(values.min()), float(values.max())
    norm = TwoSlopeNorm(vcenter=1.0, vmin=min(lo, 0.99), vmax=max(hi, 1.01))
    fig, ax = plt.subplots(
        len(SOURCES), len(g.frequencies_hz), figsize=(3.2 * len(g.frequencies_hz) + 1, 2.8 * len(SOURCES)),
        constrained_layout=True, squeeze=False,
    )
    for row, s in enumerate(SOURCES):
        for col, f in enumerate(g.frequencies_hz):
            a = ax[row, col]
            data = study.ratios[s][key][col]
            im = a.imshow(data, cmap="RdBu_r", norm=norm, origin="lower", aspect="auto")
            for (j, k), x in np.ndenumerate(data):
                colour = "w" if abs(float(norm(x)) - 0.5) > 0.3 else "k"
                a.text(k, j, f"{x:.2f}", ha="center", va="center", fontsize="small", color=colour)
            a.set_xticks(range(len(g.tof_noises_m)), [f"{n * 1e3:g}" for n in g.tof_noises_m])
            a.set_yticks(range(len(g.tof_rates_hz)), [f"{r:g}" for r in g.tof_rates_hz])
            a.set_title(f"{SOURCE_LABELS[s]}, {f:g} Hz", fontsize="medium")
            if row == len(SOURCES) - 1:
                a.set_xlabel("ToF noise [mm]")
            if col == 0:
                a.set_ylabel("ToF rate [Hz]")
    fig.colorbar(im, ax=ax, label=f"{label}, variable / fixed")
    fig.suptitle(f"SOFT soft rotary: {label}, variable / fixed volume (below 1: variable better)")
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def main() -> Study:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("figures"))
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds per case (default: the scenario's own)")
    ap.add_argument("--quick", action="store_true", help="only the ends of each axis")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    study = run_study(QUICK if args.quick else FULL, args.duration)
    print_tables(study)
    print()
    for key, label in METRICS:
        if key in PLOTTED:
            print(heat_map(study, key, label, args.out / f"volume_study_{key.removesuffix('_deg')}.png"))
    return study


if __name__ == "__main__":
    main()
