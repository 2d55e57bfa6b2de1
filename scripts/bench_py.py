#!/usr/bin/env python3
"""Benchmarks of the Python package (not timed tests): `pneu.simulate`
against the `pneu-sim` command on the same scenario, and `pneu.sweep`
throughput on 1 and 2 worker threads. Rewrites its own section of
BENCHMARKS.md (between the `bench_py` markers).

Run (with the wheel installed, e.g. in target/pyenv):
    target/pyenv/bin/python scripts/bench_py.py [--repeat 5] [--runs 16] [--no-write]
The command is $PNEU_SIM_BIN or target/release/pneu-sim.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import pneu

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- bench_py:start -->", "<!-- bench_py:end -->"


def cli_loop_time(bin: Path, scenario: str, tmp: Path) -> tuple[float, float]:
    """(run-loop wall time from summary.json, whole process wall time)."""
    summary = tmp / "s.json"
    t0 = time.perf_counter()
    subprocess.run([str(bin), "run", scenario, "--no-log", "--summary", str(summary)], check=True, capture_output=True)
    total = time.perf_counter() - t0
    return float(json.loads(summary.read_text())["wall_time_s"]), total


def py_loop_time(scenario: str, signals: bool) -> tuple[float, float]:
    t0 = time.perf_counter()
    r = pneu.simulate(scenario, signals=signals)
    return r.wall_time_s, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    bin = Path(os.environ.get("PNEU_SIM_BIN", ROOT / "target" / "release" / "pneu-sim"))
    load_before = os.getloadavg()[0]
    rows = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for name in pneu.scenarios():
            cli = [cli_loop_time(bin, name, tmp) for _ in range(args.repeat)]
            py = [py_loop_time(name, False) for _ in range(args.repeat)]
            rec = [py_loop_time(name, True) for _ in range(args.repeat)]
            med = lambda xs, i: statistics.median(x[i] for x in xs)  # noqa: E731
            rows.append((name, med(cli, 0), med(cli, 1), med(py, 0), med(py, 1), med(rec, 1)))
    sweep_rows = []
    for scenario in ("vertical-poly", "sync-step"):
        configs = [(scenario, {"seed": i}) for i in range(args.runs)]
        times = {}
        for workers in (1, 2):
            t0 = time.perf_counter()
            pneu.sweep(configs, progress=False, max_workers=workers)
            times[workers] = time.perf_counter() - t0
        sweep_rows.append((scenario, args.runs, times[1], times[2], times[1] / times[2]))

    load_after = os.getloadavg()[0]
    lines = [
        START,
        "## Python package (`scripts/bench_py.py`)",
        "",
        f"Measured {time.strftime('%Y-%m-%d', time.gmtime())} on the shared 2-core development machine "
        f"(1-minute load average {load_before:.1f} before, {load_after:.1f} after, "
        "on 2 cores; a load near 2 or above inflates the timings and hides the 2-thread speed-up); "
        f"median of {args.repeat} runs, release builds (`pneu-sim` from `cargo build --release -p pneu-sim`, "
        "the wheel from `maturin build --release`).",
        "",
        "`simulate` vs the command: run-loop time (`wall_time_s` of the summary, the same code in both) "
        "and the whole call (process start, parsing and output for the command; `simulate(signals=False)` "
        "and `simulate()` with every signal recorded for Python).",
        "",
        "| scenario | CLI loop (s) | CLI process (s) | Python loop (s) | `simulate(signals=False)` (s) | `simulate()` (s) | Python / CLI loop |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for name, cl, cp, pl, pc, pr in rows:
        lines.append(f"| {name} | {cl:.4f} | {cp:.4f} | {pl:.4f} | {pc:.4f} | {pr:.4f} | {pl / cl:.2f} |")
    lines += [
        "",
        "`sweep` throughput, local threads (the GIL is released while each run simulates):",
        "",
        "| scenario | runs | 1 thread (s) | 2 threads (s) | speed-up |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for scenario, n, t1, t2, s in sweep_rows:
        lines.append(f"| {scenario} | {n} | {t1:.3f} | {t2:.3f} | {s:.2f}x |")
    lines.append(END)
    section = "\n".join(lines)
    print(section)
    if args.no_write:
        return
    bench = ROOT / "BENCHMARKS.md"
    text = bench.read_text()
    if START in text and END in text:
        text = text[: text.index(START)] + section + text[text.index(END) + len(END) :]
    else:
        text = text.rstrip() + "\n\n" + section + "\n"
    bench.write_text(text)


if __name__ == "__main__":
    main()
