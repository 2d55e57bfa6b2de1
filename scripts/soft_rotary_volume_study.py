#!/usr/bin/env python3
"""Where the soft rotary actuator's variable-volume model pays off.

Runs the built-in `soft-rotary` scenario (cases a1, a2, b1, b2, each with the
fixed- and the variable-volume law) through `pneu-sim run --set ...` over
ToF update rate x ToF noise x reference frequency, for both volume sources
of the variable-volume law ("fused": encoder + ToF, "tof": ToF only), and
prints Markdown tables of the ratios variable / fixed of the rotation RMSE,
the PWM RMS and the PWM total variation (means over the four cases). The
controller assumes the sensor's noise (`controller.tof_std_m`). Also sweeps
the fixed-volume law's volume.

Usage:
  cargo build --release -p pneu-sim
  python3 scripts/soft_rotary_volume_study.py [--binary PATH] [--quick]

`--quick` runs one point per axis end (for the test suite's smoke run).
The tables in docs/soft-rotary-volume.md are this script's output.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CASES = ["a1", "a2", "b1", "b2"]


_CACHE: dict[tuple[str, ...], dict[str, float]] = {}


def run(binary: Path, sets: list[str]) -> dict[str, float]:
    key = tuple(sets)
    if key not in _CACHE:
        _CACHE[key] = _run(binary, sets)
    return _CACHE[key]


def _run(binary: Path, sets: list[str]) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "summary.json"
        cmd = [str(binary), "run", "soft-rotary", "--no-log", "--summary", str(out)]
        for s in sets:
            cmd += ["--set", s]
        subprocess.run(cmd, stdout=subprocess.DEVNULL, check=True)
        return json.loads(out.read_text())["metrics"]


def mean(m: dict[str, float], model: str, key: str) -> float:
    return sum(m[f"{c}.{model}.{key}"] for c in CASES) / len(CASES)


def ratios(m: dict[str, float]) -> tuple[float, float, float]:
    return tuple(
        mean(m, "variable", k) / mean(m, "fixed", k)
        for k in ("rotation_rmse_deg", "pwm_rms", "pwm_total_variation")
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--binary", type=Path, default=ROOT / "target" / "release" / "pneu-sim")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    if not a.binary.exists():
        print(f"no binary at {a.binary}: cargo build --release -p pneu-sim", file=sys.stderr)
        return 2
    freqs = ["0.25", "1.0"] if a.quick else ["0.25", "0.5", "1.0"]
    rates = [10, 200] if a.quick else [10, 30, 100, 200]
    noises = [0.5e-3, 5e-3] if a.quick else [0.5e-3, 2e-3, 5e-3]
    for src in ["fused", "tof"]:
        for label, idx in [("rotation RMSE", 0), ("PWM RMS", 1), ("PWM total variation", 2)]:
            print(f"\n{label}, variable / fixed, volume_source = \"{src}\"\n")
            print("| reference | ToF rate | " + " | ".join(f"{n * 1e3:g} mm" for n in noises) + " |")
            print("|---|---|" + "---|" * len(noises))
            for f in freqs:
                for r in rates:
                    cells = []
                    for n in noises:
                        m = run(
                            a.binary,
                            [
                                f"reference.frequency_hz={f}",
                                f"sensors.tof.update_rate_hz={r}",
                                f"sensors.tof.noise_std={n}",
                                f"controller.tof_std_m={n}",
                                f"controller.volume_source={src}",
                            ],
                        )
                        cells.append(f"{ratios(m)[idx]:.2f}")
                    print(f"| {f} Hz | {r} Hz | " + " | ".join(cells) + " |")
    print("\nfixed-volume law, mean rotation RMSE over the four cases [deg]\n")
    print("| fixed_volume_m3 | " + " | ".join(f"{f} Hz" for f in freqs) + " |")
    print("|---|" + "---|" * len(freqs))
    volumes = [4e-6, 1.45e-5, 3.1e-5] if a.quick else [2e-6, 4e-6, 8e-6, 1.45e-5, 2.0e-5, 2.35e-5, 3.1e-5]
    for v in volumes:
        cells = []
        for f in freqs:
            m = run(a.binary, [f"controller.fixed_volume_m3={v}", f"reference.frequency_hz={f}"])
            cells.append(f"{mean(m, 'fixed', 'rotation_rmse_deg'):.3f}")
        print(f"| {v:g} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
