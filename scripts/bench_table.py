"""Rewrites the generated section of BENCHMARKS.md from target/criterion.

Reads every `target/criterion/**/new/{benchmark,estimates}.json` written by
the last `cargo bench` run and prints one row per benchmark: the median time
per iteration and the 95 % confidence interval of the median.
"""
import json
import os
import platform
import subprocess
import sys
import datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BEGIN = "<!-- BEGIN GENERATED: scripts/bench.sh -->"
END = "<!-- END GENERATED -->"


def fmt_ns(x: float) -> str:
    if x < 1e3:
        return f"{x:.1f} ns"
    if x < 1e6:
        return f"{x / 1e3:.2f} us"
    return f"{x / 1e6:.3f} ms"


def rows():
    out = []
    for bench in sorted((ROOT / "target" / "criterion").glob("**/new/benchmark.json")):
        meta = json.loads(bench.read_text())
        est = json.loads((bench.parent / "estimates.json").read_text())
        med = est["median"]
        out.append(
            (
                meta.get("full_id") or meta["title"],
                med["point_estimate"],
                med["confidence_interval"]["lower_bound"],
                med["confidence_interval"]["upper_bound"],
            )
        )
    return out


def machine() -> str:
    cpu = "unknown cpu"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, load average {load:.2f} at the end of the run"


def main(argv):
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    rustc = subprocess.run(["rustc", "--version"], capture_output=True, text=True).stdout.strip()
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        BEGIN,
        "",
        f"Measured {now} at commit `{commit}`{' (with uncommitted changes)' if dirty else ''} on {machine()}; {rustc}.",
        f"Command: `./scripts/bench.sh {' '.join(argv)}`".rstrip() + " (criterion, 1 s warm-up, 3 s measurement per benchmark).",
        "",
        "| benchmark | median | 95 % CI of the median |",
        "|---|---:|---|",
    ]
    for name, med, lo, hi in rows():
        lines.append(f"| `{name}` | {fmt_ns(med)} | {fmt_ns(lo)} .. {fmt_ns(hi)} |")
    lines += ["", END]
    block = "\n".join(lines)
    path = ROOT / "BENCHMARKS.md"
    text = path.read_text() if path.exists() else "# Benchmarks\n\n" + BEGIN + "\n" + END + "\n"
    if BEGIN in text and END in text:
        a = text.index(BEGIN)
        b = text.index(END) + len(END)
        text = text[:a] + block + text[b:]
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    path.write_text(text)
    print(block)


if __name__ == "__main__":
    main(sys.argv[1:])
