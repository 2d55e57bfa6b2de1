"""Monte Carlo robustness of the VERT FSBASMC (vertical-poly) under plant
parameter uncertainty, run with pneu.sweep.

Each run draws the true plant's payload mass, valve conductance, viscous
friction and Coulomb/static friction scale around the scenario's values
(the controller's nominal model stays as it is), runs vertical-poly and
collects the maximum and RMS tracking errors. The figure shows the error
distribution and the error against each drawn parameter.

Run:  python python/examples/monte_carlo.py --runs 64 --out monte_carlo.png
      [--duration S] [--seed N] [--dask]   (--dask: a local Dask cluster)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import pneu

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SCENARIO = "vertical-poly"


def draw(n: int, seed: int) -> list[dict[str, Any]]:
    """n override dicts: +-20 % mass (uniform), conductance -30..+10 %,
    viscous friction x0.5..x2 (log-uniform), static/Coulomb levels x0.7..x1.3."""
    base = tomllib.loads(pneu.scenario_toml(SCENARIO))["plant"]
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        k_f = float(np.exp(rng.uniform(np.log(0.5), np.log(2.0))))
        s = float(rng.uniform(0.7, 1.3))
        out.append(
            {
                "plant.mass": base["mass"] * float(rng.uniform(0.8, 1.2)),
                "plant.valve.conductance_l_per_s_bar": base["valve"]["conductance_l_per_s_bar"]
                * float(rng.uniform(0.7, 1.1)),
                "plant.friction.viscous": base["friction"]["viscous"] * k_f,
                "plant.friction.static_levels": [[x, f * s] for x, f in base["friction"]["static_levels"]],
                "plant.friction.coulomb_levels": [[x, f * s] for x, f in base["friction"]["coulomb_levels"]],
            }
        )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=64)
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path("monte_carlo.png"))
    ap.add_argument("--dask", action="store_true", help="run on a local dask.distributed cluster")
    args = ap.parse_args()

    draws = draw(args.runs, args.seed)
    configs = [(SCENARIO, d) for d in draws]
    if args.dask:
        from distributed import Client, LocalCluster

        with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster, Client(cluster) as client:
            results = pneu.sweep(configs, executor=client.get_executor(), duration=args.duration)
    else:
        results = pneu.sweep(configs, duration=args.duration)
    nominal = pneu.simulate(SCENARIO, duration=args.duration, signals=False)

    emax = np.array([1e3 * r.metrics["max_abs_error_m"] for r in results])
    erms = np.array([1e3 * r.metrics["rms_error_m"] for r in results])
    params = {
        "mass [kg]": [d["plant.mass"] for d in draws],
        "conductance [l/(s bar)]": [d["plant.valve.conductance_l_per_s_bar"] for d in draws],
        "viscous [N s/m]": [d["plant.friction.viscous"] for d in draws],
    }
    fig, ax = plt.subplots(2, 2, figsize=(9, 7), constrained_layout=True)
    ax[0, 0].hist(emax, bins=max(5, args.runs // 4), color="tab:blue", alpha=0.8)
    ax[0, 0].axvline(1e3 * nominal.metrics["max_abs_error_m"], color="k", linestyle="--", label="nominal plant")
    ax[0, 0].set_xlabel("max |e| [mm]")
    ax[0, 0].set_ylabel("runs")
    ax[0, 0].legend(fontsize="small")
    for a, (name, values) in zip([ax[0, 1], ax[1, 0], ax[1, 1]], params.items()):
        a.scatter(values, emax, s=12, label="max |e|")
        a.scatter(values, erms, s=12, label="RMS e")
        a.set_xlabel(name)
        a.set_ylabel("error [mm]")
        a.grid(alpha=0.3)
        a.legend(fontsize="small")
    fig.suptitle(
        f"{SCENARIO}: {len(results)} plants, max |e| median {np.median(emax):.3f} mm, "
        f"95th percentile {np.percentile(emax, 95):.3f} mm"
    )
    fig.savefig(args.out, dpi=150)
    print(f"{len(results)} runs; max |e| [mm]: median {np.median(emax):.4f}, max {emax.max():.4f}; figure: {args.out}")


if __name__ == "__main__":
    main()
