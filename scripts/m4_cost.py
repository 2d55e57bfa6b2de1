#!/usr/bin/env python3
"""Instructions per tick of every pneu-core controller on the Cortex-M4.

Builds the firmware's `pneu-cost` binary (firmware/, release, f32) and runs
it on QEMU's mps2-an386 with `-icount shift=0`: the virtual clock advances
one nanosecond per executed instruction and the SysTick counter counts the
25 MHz processor clock, so one count is 40 instructions. The binary reads
SysTick around every tick of every controller over the recorded trace
(firmware/trace.bin, 2000 ticks) and prints the summed and the peak counts.

A second run executes one instruction per translation block and logs only
the VDIV.F32 / VSQRT.F32 instructions, the entries of libm's functions and a
phase marker between controllers (`-d exec -dfilter`), which gives the
divisions, square roots and libm calls per tick of each controller.

Usage:
  python3 scripts/m4_cost.py            # print the table
  python3 scripts/m4_cost.py --write    # and rewrite its section of BENCHMARKS.md
  python3 scripts/m4_cost.py --json F   # and write the numbers as JSON
Exit status 0, 1 when a step fails (with the reason on stderr).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FIRMWARE = ROOT / "firmware"
ELF = FIRMWARE / "target" / "thumbv7em-none-eabihf" / "release" / "pneu-cost"
QEMU = [
    "qemu-system-arm", "-machine", "mps2-an386", "-cpu", "cortex-m4",
    "-semihosting-config", "enable=on,target=native", "-nographic", "-icount", "shift=0",
]
#: Instructions per SysTick count: 1 ns per instruction (icount shift 0)
#: against mps2-an386's 25 MHz processor clock.
INSTR_PER_COUNT = 40
CONTROLLERS = ["arc_pressure", "arc_motion", "sync_pair", "soft_rotary", "fsbasmc", "pid_position"]
LABELS = {
    "arc_pressure": "ARC pressure (SYNC)",
    "arc_motion": "ARC motion (SYNC)",
    "sync_pair": "SyncPair (2 x motion + pressure, sync PID)",
    "soft_rotary": "soft rotary ARC (SOFT, variable volume)",
    "fsbasmc": "FSBASMC, 5 harmonics (VERT)",
    "pid_position": "position PID",
}
BEGIN = "<!-- BEGIN GENERATED: scripts/m4_cost.py -->"
END = "<!-- END GENERATED: scripts/m4_cost.py -->"


def fail(msg: str) -> None:
    print(f"m4_cost: {msg}", file=sys.stderr)
    sys.exit(1)


def firmware_env() -> dict[str, str]:
    env = dict(os.environ)
    for v in ["RUSTFLAGS", "CARGO_ENCODED_RUSTFLAGS", "CARGO_TARGET_DIR", "CARGO_BUILD_TARGET"]:
        env.pop(v, None)
    return env


def build() -> None:
    r = subprocess.run(
        ["cargo", "build", "--release", "-q", "--bin", "pneu-cost"], cwd=FIRMWARE, env=firmware_env()
    )
    if r.returncode != 0:
        fail("cargo build --release --bin pneu-cost (in firmware/) failed")


def run_cost() -> tuple[dict[str, dict[str, int]], int, int]:
    r = subprocess.run(QEMU + ["-kernel", str(ELF)], capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        fail(f"QEMU run failed ({r.returncode}): {r.stderr.strip()[:500]}")
    costs: dict[str, dict[str, int]] = {}
    overhead = total = -1
    for line in r.stdout.splitlines():
        if m := re.fullmatch(r"cost (\w+) ticks=(\d+) sum=(\d+) peak=(\d+)", line):
            costs[m[1]] = {"ticks": int(m[2]), "sum": int(m[3]), "peak": int(m[4])}
        elif m := re.fullmatch(r"overhead=(\d+)", line):
            overhead = int(m[1])
        elif m := re.fullmatch(r"total=(\d+)", line):
            total = int(m[1])
    if sorted(costs) != sorted(CONTROLLERS) or overhead < 0 or total < 0:
        fail(f"unexpected output: {r.stdout[:500]!r}")
    return costs, overhead, total


def symbols() -> tuple[int, dict[int, str]]:
    out = subprocess.run(["llvm-nm", "--demangle", str(ELF)], capture_output=True, text=True, check=True).stdout
    marker = None
    libm: dict[int, str] = {}
    for line in out.splitlines():
        parts = line.split(maxsplit=2)
        if len(parts) != 3 or parts[1].lower() != "t":
            continue
        addr, name = int(parts[0], 16) & ~1, parts[2]
        if name.startswith("pneu_fw_replay::cost::phase_marker"):
            marker = addr
        elif m := re.match(r"libm::math::(?:[\w:]+::)?(\w+)::h[0-9a-f]+$", name):
            libm[addr] = m[1]
    if marker is None:
        fail("phase_marker not found in the ELF")
    return marker, libm


def fpu_sites() -> dict[int, str]:
    out = subprocess.run(["llvm-objdump", "-d", str(ELF)], capture_output=True, text=True, check=True).stdout
    sites = {}
    for line in out.splitlines():
        if m := re.match(r"\s*([0-9a-f]+):\s+(?:[0-9a-f]{2} )+\s*(vdiv|vsqrt)\.f32", line):
            sites[int(m[1], 16)] = m[2].upper()
    return sites


def run_trace(marker: int, libm: dict[int, str], sites: dict[int, str]) -> dict[str, dict[str, float]]:
    """Counts per tick of VDIV, VSQRT and libm calls, per controller."""
    watched = {marker: "marker", **{a: f"libm {n}" for a, n in libm.items()}, **sites}
    ranges = ",".join(f"0x{a:x}+0x2" for a in sorted(watched))
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "exec.log"
        cmd = QEMU + ["-singlestep", "-d", "exec,nochain", "-dfilter", ranges, "-D", str(log), "-kernel", str(ELF)]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
        if r.returncode != 0:
            fail(f"QEMU trace run failed ({r.returncode}): {r.stderr.strip()[:500]}")
        phase = -1
        counts: list[dict[str, int]] = [dict() for _ in CONTROLLERS]
        for line in log.read_text().splitlines():
            m = re.search(r"\[[0-9a-f]+/([0-9a-f]+)/", line)
            if not m:
                continue
            what = watched.get(int(m[1], 16))
            if what == "marker":
                phase += 1
            elif what is not None and 0 <= phase < len(CONTROLLERS):
                counts[phase][what] = counts[phase].get(what, 0) + 1
    if phase != len(CONTROLLERS) - 1:
        fail(f"saw {phase + 1} phase markers, expected {len(CONTROLLERS)}")
    return {name: c for name, c in zip(CONTROLLERS, counts)}


def table(costs, per_call, ticks, overhead, total) -> str:
    lines = [
        "| controller (f32) | instructions/tick, mean | peak | VDIV/tick | VSQRT/tick | libm calls/tick |",
        "|---|---:|---:|---:|---:|---|",
    ]
    for name in CONTROLLERS:
        c = costs[name]
        mean = c["sum"] * INSTR_PER_COUNT / c["ticks"]
        calls = per_call[name]
        libm = ", ".join(
            f"{k.split()[1]} {v / ticks:.2f}" for k, v in sorted(calls.items()) if k.startswith("libm")
        ) or "none"
        lines.append(
            f"| {LABELS[name]} | {mean:,.0f} | {c['peak'] * INSTR_PER_COUNT:,} | "
            f"{calls.get('VDIV', 0) / ticks:.2f} | {calls.get('VSQRT', 0) / ticks:.2f} | {libm} |"
        )
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--write", action="store_true", help="rewrite the section of BENCHMARKS.md")
    ap.add_argument("--json", type=Path, help="write the numbers as JSON to this file")
    args = ap.parse_args()
    build()
    costs, overhead, total = run_cost()
    marker, libm = symbols()
    sites = fpu_sites()
    per_call = run_trace(marker, libm, sites)
    ticks = costs[CONTROLLERS[0]]["ticks"]
    body = table(costs, per_call, ticks, overhead, total)
    print(body)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"instr_per_count": INSTR_PER_COUNT, "overhead_counts": overhead,
                                         "total_counts": total, "costs": costs, "per_tick_calls": per_call}, indent=2))
    if args.write:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                text=True).stdout.strip()
        qemu = subprocess.run(["qemu-system-arm", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
        when = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        section = "\n".join([
            BEGIN, "",
            f"Measured {when} at commit `{commit}`; {qemu}. Command: `python3 scripts/m4_cost.py --write`.",
            f"Each controller alone over the {ticks} ticks of `firmware/trace.bin`, release build of `firmware/` "
            f"(`pneu-cost`, f32, thumbv7em-none-eabihf). SysTick read around every tick under `-icount shift=0`: "
            f"one count is {INSTR_PER_COUNT} instructions, so the mean is exact to about 0.1 % and the peak "
            f"to {INSTR_PER_COUNT} instructions; reading SysTick costs {overhead} counts (subtracted).",
            "",
            body, "",
            "What this does not model: instruction timing. QEMU counts instructions, not cycles: flash wait "
            "states, the pipeline, load/store and branch costs and the FPU's latencies (VDIV.F32 and VSQRT.F32 "
            "take 14 cycles each on a Cortex-M4F, most other FPU instructions 1) are not in it; the VDIV and "
            "VSQRT columns count them per tick from the emulator's execution trace, so a cycle estimate can "
            "add 13 cycles for each. libm's `sqrtf` is a software routine on this target (no VSQRT).",
            "", END,
        ])
        path = ROOT / "BENCHMARKS.md"
        text = path.read_text()
        pat = re.compile(re.escape(BEGIN) + ".*?" + re.escape(END), re.S)
        text = pat.sub(lambda _: section, text) if pat.search(text) else text.rstrip("\n") + "\n\n" + section + "\n"
        path.write_text(text)
        print("BENCHMARKS.md: Cortex-M4 section rewritten")
    return 0


if __name__ == "__main__":
    sys.exit(main())
