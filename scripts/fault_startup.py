#!/usr/bin/env python3
"""Start-up time of `pneu-sim run` against the number of faults in the scenario.

Writes the reference-cylinder scenario with N `dropout` faults on `x` (one
per millisecond, each 0.5 ms long) to a scratch folder and runs it for one
tick (`--duration 0.001`), with the MCAP log and with `--no-log`, the two
interleaved round by round so that the host's load affects both alike.
Prints, per N, the median wall time and the median CPU time (user + system
of the child), which a loaded host inflates less. Start-up should grow
linearly with N: compare the rows for N and 10 N.

Usage:
  python3 scripts/fault_startup.py [--bin target/release/pneu-sim]
                                   [--faults 10000 100000] [--rounds 5]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def scenario(binary: Path, n: int) -> str:
    base = subprocess.run(
        [str(binary), "show", "reference-cylinder"], capture_output=True, text=True, check=True
    ).stdout
    base = re.sub(r"(?m)^faults = \[\].*$", "", base)
    parts = [base]
    for i in range(n):
        parts.append(
            f'\n[[faults]]\nkind = "dropout"\ntarget = "x"\nstart_s = {i * 1e-3:.3f}\nend_s = {i * 1e-3 + 0.5e-3:.4f}\n'
        )
    return "".join(parts)


def timed(cmd: list[str], cwd: Path) -> tuple[float, float]:
    """Wall and CPU (user + system) seconds of one run."""
    t0 = time.perf_counter()
    pid = os.fork()
    if pid == 0:
        os.chdir(cwd)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        try:
            os.execv(cmd[0], cmd)
        finally:
            os._exit(127)
    _, status, usage = os.wait4(pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{' '.join(cmd)}: exit status {os.waitstatus_to_exitcode(status)}")
    return wall, usage.ru_utime + usage.ru_stime


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", type=Path, default=ROOT / "target" / "release" / "pneu-sim")
    ap.add_argument("--faults", type=int, nargs="+", default=[10_000, 100_000])
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    if not args.bin.is_file():
        print(f"{args.bin}: not found (cargo build --release -p pneu-sim)", file=sys.stderr)
        return 2
    binary = args.bin.resolve()
    print("| faults | log | median wall (s) | median CPU (s) |")
    print("|---:|---|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for n in args.faults:
            (work / "faults.toml").write_text(scenario(binary, n))
            run = [str(binary), "run", "faults.toml", "--duration", "0.001", "--summary", "s.json"]
            variants = {"on": run + ["--out", "r.mcap"], "off": run + ["--no-log"]}
            results: dict[str, list[tuple[float, float]]] = {k: [] for k in variants}
            for _ in range(args.rounds):
                for k, cmd in variants.items():
                    results[k].append(timed(cmd, work))
            for k, r in results.items():
                wall = statistics.median(w for w, _ in r)
                cpu = statistics.median(c for _, c in r)
                print(f"| {n} | {k} | {wall:.3f} | {cpu:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
