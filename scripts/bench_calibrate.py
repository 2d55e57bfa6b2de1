#!/usr/bin/env python3
"""Calibration benchmark (not a timed test): record the vertical-poly
scenario (3 s, its own sensor noise, another noise seed) with a perturbed
plant (mass +40 %, Coulomb friction x1.2, valve conductance -20 %), calibrate
those three from the nominal scenario with ``pneu.calibrate``, and report the
recovery errors, the standard errors, the runs and the wall time (median
of ``--repeat`` fits). Rewrites its own section of BENCHMARKS.md (between
the ``bench_calibrate`` markers) unless ``--no-write``.

Run (with the wheel installed, e.g. in target/pyenv):
    target/pyenv/bin/python scripts/bench_calibrate.py [--repeat 3] [--mode auto] [--no-write]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
from pathlib import Path

import pneu

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- bench_calibrate:start -->", "<!-- bench_calibrate:end -->"

COULOMB = [f"plant.friction.coulomb_levels[{i}][1]" for i in range(3)]
NOMINAL_COULOMB = [28.0, 24.0, 27.0]
TRUTH = {"plant.mass": 2.5 * 1.4, "coulomb": 1.2, "plant.valve.conductance_l_per_s_bar": 0.36 * 0.8}


def perturbed() -> dict[str, float]:
    o = {"plant.mass": TRUTH["plant.mass"], "plant.valve.conductance_l_per_s_bar": TRUTH["plant.valve.conductance_l_per_s_bar"]}
    o.update({k: v * TRUTH["coulomb"] for k, v in zip(COULOMB, NOMINAL_COULOMB)})
    o["seed"] = 17
    return o


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--mode", default="auto")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        rec = Path(tmp) / "rig.mcap"
        pneu.simulate("vertical-poly", perturbed(), out=rec, signals=False)
        params = ["plant.mass", pneu.Param("coulomb", tuple(COULOMB)), "plant.valve.conductance_l_per_s_bar"]
        # The Coulomb factor stays below the static levels (35 / 24 N at 0.25 m).
        bounds = {"coulomb": (0.5, 1.45)}
        results = [
            pneu.calibrate("vertical-poly", rec, params, bounds=bounds, mode=args.mode, progress=False)
            for _ in range(args.repeat)
        ]
    r = results[0]
    wall = statistics.median(x.wall_time_s for x in results)
    rows = []
    for n in r.names:
        err = (r.params[n] - TRUTH[n]) / TRUTH[n] * 100
        rows.append(f"| `{n}` | {TRUTH[n]:.4g} | {r.params[n]:.6g} | {err:+.3f} % | {r.stderr[n]:.2g} |")
    text = "\n".join(
        [
            START,
            f"Calibration of vertical-poly (3 s recording, mode {r.experiments[0].mode}, signals "
            f"{', '.join(r.experiments[0].signals)}; `scripts/bench_calibrate.py`, {os.cpu_count()} cores, "
            f"median of {args.repeat}): {r.runs} runs, {wall:.1f} s wall time, sigma {r.sigma:.3g} noise units, "
            f"diagnostics: {', '.join(d.kind for d in r.diagnostics) or 'none'}.",
            "",
            "| parameter | true | fitted | error | standard error |",
            "|---|---|---|---|---|",
            *rows,
            END,
        ]
    )
    print(text)
    if not args.no_write:
        path = ROOT / "BENCHMARKS.md"
        doc = path.read_text()
        if START in doc:
            head, rest = doc.split(START, 1)
            doc = head + text + rest.split(END, 1)[1]
        else:
            doc = doc.rstrip("\n") + "\n\n## Calibration\n\n" + text + "\n"
        path.write_text(doc)


if __name__ == "__main__":
    main()
