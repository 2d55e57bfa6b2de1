#!/usr/bin/env python3
"""Compare the built-in scenarios' metrics of the working tree with a revision.

Builds `pneu-sim` (release) for the working tree and for REV (default HEAD,
checked out in a scratch git worktree under target/compare-metrics/), runs
every built-in scenario with both (`run NAME --no-log`), and compares each
summary's "metrics" object key by key. Exit status 0 when every metric of
every scenario agrees within the relative tolerance (0: bit for bit), 1
otherwise, 2 on a usage or build error.

Usage:
  python3 scripts/compare_metrics.py [--rtol 1e-9] [--duration S] [REV]
  python3 scripts/compare_metrics.py --dirs A B   (two folders of summaries)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCRATCH = ROOT / "target" / "compare-metrics"


def build(src: Path, target_dir: Path) -> Path:
    env = dict(os.environ, CARGO_TARGET_DIR=str(target_dir))
    subprocess.run(
        ["cargo", "build", "--release", "-q", "-p", "pneu-sim"], cwd=src, env=env, check=True
    )
    return target_dir / "release" / "pneu-sim"


def scenarios(binary: Path) -> list[str]:
    out = subprocess.run([str(binary), "list"], capture_output=True, text=True, check=True)
    return [line.split()[0] for line in out.stdout.splitlines() if line.strip()]


def run_all(binary: Path, names: list[str], out: Path, duration: float | None) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for name in names:
        cmd = [str(binary), "run", name, "--no-log", "--summary", str(out / f"{name}.summary.json")]
        if duration is not None:
            cmd += ["--duration", repr(duration)]
        subprocess.run(cmd, stdout=subprocess.DEVNULL, check=True)


def close(a: object, b: object, rtol: float) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        if rtol == 0.0:
            return a == b
        return abs(a - b) <= rtol * max(abs(a), abs(b))
    return a == b


def compare(base: Path, new: Path, rtol: float) -> int:
    failures = 0
    for path in sorted(base.glob("*.summary.json")):
        other = new / path.name
        if not other.exists():
            print(f"{path.name}: missing in {new}")
            failures += 1
            continue
        a = json.loads(path.read_text())["metrics"]
        b = json.loads(other.read_text())["metrics"]
        keys = sorted(set(a) | set(b))
        bad = [k for k in keys if not close(a.get(k), b.get(k), rtol)]
        worst = 0.0
        for k in keys:
            x, y = a.get(k), b.get(k)
            if isinstance(x, float) and isinstance(y, float) and x != y and max(abs(x), abs(y)) > 0:
                worst = max(worst, abs(x - y) / max(abs(x), abs(y)))
        status = "ok" if not bad else "DIFFERS"
        print(f"{path.name}: {len(keys)} metrics, {len(bad)} differ, largest relative change {worst:.3g}: {status}")
        for k in bad[:10]:
            print(f"  {k}: {a.get(k)!r} -> {b.get(k)!r}")
        failures += len(bad)
    return 1 if failures else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("rev", nargs="?", default="HEAD", help="revision to compare against (default HEAD)")
    ap.add_argument("--rtol", type=float, default=0.0, help="relative tolerance (default 0: bit for bit)")
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds per run (default: each scenario's)")
    ap.add_argument("--dirs", nargs=2, type=Path, metavar=("BASE", "NEW"), help="compare two folders of summaries")
    args = ap.parse_args()
    if not (args.rtol >= 0.0 and math.isfinite(args.rtol)):
        print("--rtol must be a finite number >= 0", file=sys.stderr)
        return 2
    if args.dirs:
        return compare(args.dirs[0], args.dirs[1], args.rtol)
    try:
        rev = subprocess.run(
            ["git", "rev-parse", "--verify", args.rev + "^{commit}"],
            cwd=ROOT, capture_output=True, text=True, check=True,
        ).stdout.strip()
    except subprocess.CalledProcessError:
        print(f"unknown revision {args.rev!r}", file=sys.stderr)
        return 2
    tree = SCRATCH / "tree"
    if tree.exists():
        subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, check=False)
        shutil.rmtree(tree, ignore_errors=True)
    subprocess.run(["git", "worktree", "add", "-q", "--detach", str(tree), rev], cwd=ROOT, check=True)
    try:
        base_bin = build(tree, SCRATCH / "build")
        new_bin = build(ROOT, ROOT / "target")
        names = scenarios(new_bin)
        run_all(base_bin, names, SCRATCH / "base", args.duration)
        run_all(new_bin, names, SCRATCH / "new", args.duration)
    except subprocess.CalledProcessError as e:
        print(f"failed: {' '.join(map(str, e.cmd))}", file=sys.stderr)
        return 2
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, check=False)
    print(f"working tree against {args.rev} ({rev[:12]}), rtol {args.rtol:g}:")
    return compare(SCRATCH / "base", SCRATCH / "new", args.rtol)


if __name__ == "__main__":
    sys.exit(main())
