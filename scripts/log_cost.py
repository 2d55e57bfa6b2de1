#!/usr/bin/env python3
"""Wall time of `pneu-sim run` with its MCAP log, per compression, against --no-log.

Runs `pneu-sim run SCENARIO --duration D` unlogged and with each
`--log-compression` (zstd, lz4, none), the log on disk, interleaved round
by round so that the host's load affects every variant alike. Prints a
Markdown table of the medians, the ratio logged / unlogged and the log
size; with `--write FILE` the table replaces the section between
`<!-- BEGIN GENERATED: scripts/log_cost.py -->` and `<!-- END GENERATED -->`.

Usage:
  python3 scripts/log_cost.py [--bin target/release/pneu-sim] [--scenario reference-cylinder]
                              [--duration 10] [--rounds 10] [--warmup 2] [--write BENCHMARKS.md]
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
COMPRESSIONS = ["zstd", "lz4", "none"]
BEGIN = "<!-- BEGIN GENERATED: scripts/log_cost.py -->"
END = "<!-- END GENERATED -->"


def run_once(cmd: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def measure(args: argparse.Namespace, workdir: Path) -> tuple[dict[str, list[float]], dict[str, int]]:
    base = [args.bin, "run", args.scenario, "--duration", str(args.duration)]
    summary = ["--summary", str(workdir / "s.json")]
    variants: dict[str, list[str]] = {"--no-log": base + ["--no-log"] + summary}
    for c in COMPRESSIONS:
        out = workdir / f"{c}.mcap"
        variants[c] = base + ["--log-compression", c, "--out", str(out)] + summary
    times: dict[str, list[float]] = {k: [] for k in variants}
    for i in range(args.warmup + args.rounds):
        for name, cmd in variants.items():
            t = run_once(cmd)
            if i >= args.warmup:
                times[name].append(t)
    sizes = {c: (workdir / f"{c}.mcap").stat().st_size for c in COMPRESSIONS}
    return times, sizes


def table(args: argparse.Namespace, times: dict[str, list[float]], sizes: dict[str, int]) -> str:
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
    ).stdout.strip()
    load = os.getloadavg()[0]
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    unlogged = statistics.median(times["--no-log"])
    lines = [
        f"Measured {now} at commit `{commit}` on {platform.machine()}, {os.cpu_count()} cores, "
        f"load average {load:.2f} at the end of the run.",
        f"Command: `python3 scripts/log_cost.py --scenario {args.scenario} --duration {args.duration:g} "
        f"--rounds {args.rounds}` ({args.rounds} interleaved rounds after {args.warmup} warm-up rounds; "
        f"medians of the wall time of one `pneu-sim run`, {args.duration:g} simulated s).",
        "",
        "| `--log-compression` | median wall time | range | logged / unlogged | log size |",
        "|---|---:|---|---:|---:|",
        f"| (`--no-log`) | {unlogged * 1e3:.1f} ms | {min(times['--no-log']) * 1e3:.1f} .. "
        f"{max(times['--no-log']) * 1e3:.1f} ms | 1 | |",
    ]
    for c in COMPRESSIONS:
        m = statistics.median(times[c])
        label = f"`{c}`" + (" (default)" if c == "zstd" else "")
        lines.append(
            f"| {label} | {m * 1e3:.1f} ms | {min(times[c]) * 1e3:.1f} .. {max(times[c]) * 1e3:.1f} ms "
            f"| {m / unlogged:.2f} | {sizes[c] / 1e6:.2f} MB |"
        )
    return "\n".join(lines) + "\n"


def write(path: Path, text: str) -> None:
    doc = path.read_text()
    if BEGIN not in doc:
        raise SystemExit(f"{path}: no line {BEGIN!r} to write after")
    head, rest = doc.split(BEGIN, 1)
    if END not in rest:
        raise SystemExit(f"{path}: {BEGIN!r} is not closed by {END!r}")
    tail = rest.split(END, 1)[1]
    path.write_text(f"{head}{BEGIN}\n\n{text}\n{END}{tail}")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bin", default=str(ROOT / "target" / "release" / "pneu-sim"))
    p.add_argument("--scenario", default="reference-cylinder")
    p.add_argument("--duration", type=float, default=10.0)
    p.add_argument("--rounds", type=int, default=10)
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--write", type=Path)
    args = p.parse_args()
    if args.rounds < 1 or args.warmup < 0 or not args.duration > 0:
        p.error("--rounds must be >= 1, --warmup >= 0 and --duration > 0")
    if not Path(args.bin).is_file():
        p.error(f"--bin {args.bin}: no such file (cargo build --release -p pneu-sim)")
    with tempfile.TemporaryDirectory() as d:
        times, sizes = measure(args, Path(d))
    text = table(args, times, sizes)
    sys.stdout.write(text)
    if args.write:
        write(args.write, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
