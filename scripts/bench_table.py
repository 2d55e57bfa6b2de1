"""Rewrites the generated section of BENCHMARKS.md from target/criterion.

Reads every `target/criterion/**/new/{benchmark,estimates}.json` written by
the last `cargo bench` run and prints one row per benchmark: the median time
per iteration and the 95 % confidence interval of the median.

Simulation benchmarks (ids starting with `sim`) that declare
`Throughput::Elements(n)` simulate `n` microseconds per iteration
(benches/sim_scenarios.rs); they get a "sim-s per wall-s" column
(`n * 1e-6 / median`, with the range from the confidence interval) and a
table of their own. If the peer comparison (benches/peers/
reference_cylinder.py, run by scripts/bench.sh) left
`target/peers/reference_cylinder.json`, its table follows.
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
        name = meta.get("full_id") or meta["title"]
        tp = meta.get("throughput") or {}
        sim_us = tp.get("Elements") if name.startswith("sim") else None
        out.append(
            (
                name,
                med["point_estimate"],
                med["confidence_interval"]["lower_bound"],
                med["confidence_interval"]["upper_bound"],
                sim_us,
            )
        )
    return out


def rate(sim_us, ns: float) -> float:
    """Simulated seconds per wall second."""
    return sim_us * 1e-6 / (ns * 1e-9)


def sim_rate_cell(sim_us, med, lo, hi) -> str:
    if not sim_us:
        return ""
    return f"{rate(sim_us, med):.0f}x ({rate(sim_us, hi):.0f} .. {rate(sim_us, lo):.0f})"


def peer_lines():
    path = ROOT / "target" / "peers" / "reference_cylinder.json"
    if not path.exists():
        return []
    d = json.loads(path.read_text())
    lines = [
        "",
        "### reference-cylinder against the tools users would pick instead",
        "",
        f"Command: `{d['command']}`; {d['runs']} runs each, median and range of the wall time of"
        f" {d['duration_s']:g} simulated second(s) (setup and numba compilation not timed). {d['check']}",
        "",
        "| implementation | median | range | ratio to Rust unlogged | trajectory check |",
        "|---|---:|---|---:|---|",
    ]
    for r in d["rows"]:
        if r.get("skipped"):
            lines.append(f"| {r['name']} | skipped | | | {r['skipped']} |")
            continue
        lines.append(
            f"| {r['name']} | {fmt_ns(r['median_s'] * 1e9)} | {fmt_ns(r['min_s'] * 1e9)} .. {fmt_ns(r['max_s'] * 1e9)}"
            f" | {r['ratio_to_rust']:.3g} | {r['check']} |"
        )
    for t in d.get("targets", []):
        lines.append("")
        lines.append(f"- {t}")
    return lines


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
        "| benchmark | median | 95 % CI of the median | sim-s per wall-s |",
        "|---|---:|---|---|",
    ]
    all_rows = rows()
    for name, med, lo, hi, sim_us in all_rows:
        lines.append(f"| `{name}` | {fmt_ns(med)} | {fmt_ns(lo)} .. {fmt_ns(hi)} | {sim_rate_cell(sim_us, med, lo, hi)} |")
    sims = [r for r in all_rows if r[4]]
    if sims:
        lines += [
            "",
            "### Simulated seconds per wall second",
            "",
            "| benchmark | simulated | median wall time | sim-s per wall-s (95 % CI) |",
            "|---|---:|---:|---|",
        ]
        for name, med, lo, hi, sim_us in sims:
            lines.append(f"| `{name}` | {sim_us * 1e-6:g} s | {fmt_ns(med)} | {sim_rate_cell(sim_us, med, lo, hi)} |")
    lines += peer_lines()
    lines += ["", END]
    block = "\n".join(lines)
    path = ROOT / "BENCHMARKS.md"
    text = path.read_text() if path.exists() else "# Benchmarks\n\n" + BEGIN + "\n" + END + "\n"
    if BEGIN in text and END in text:
        a = text.index(BEGIN)
        b = text.index(END, a) + len(END)
        text = text[:a] + block + text[b:]
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    path.write_text(text)
    print(block)


if __name__ == "__main__":
    main(sys.argv[1:])
