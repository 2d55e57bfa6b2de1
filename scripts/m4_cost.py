#!/usr/bin/env python3
"""Instructions per tick of every pneu-core controller on the Cortex-M4.

Builds the firmware's `pneu-cost` binary (firmware/, release, f32) and runs
it on QEMU's mps2-an386 with `-icount shift=0`: the virtual clock advances
one nanosecond per executed instruction and the SysTick counter counts the
25 MHz processor clock, so one count is 40 instructions. The binary reads
SysTick around every tick of every controller over the recorded trace
(firmware/trace.bin, 2000 ticks), once through the full `update` and once
through the commands-only `update_commands`, and prints the summed and the
peak counts.

A second run executes one instruction per translation block and logs only
the VDIV.F32 / VSQRT.F32 instructions, the entries of libm's functions and a
phase marker between measurements (`-d exec -dfilter`), which gives the
divisions, square roots and libm calls per tick of each measurement.

With `--baseline REV` the same measurement is also made, in the same run,
on the tree of commit REV (exported with `git archive` into a temporary
directory and built there), and the two are printed side by side.

Usage:
  python3 scripts/m4_cost.py                 # print the table
  python3 scripts/m4_cost.py --write         # and rewrite its section of BENCHMARKS.md
  python3 scripts/m4_cost.py --json F        # and write the numbers as JSON
  python3 scripts/m4_cost.py --baseline REV  # and compare with commit REV
Exit status 0, 1 when a step fails (with the reason on stderr).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FIRMWARE = ROOT / "firmware"
ELF_PATH = Path("thumbv7em-none-eabihf") / "release" / "pneu-cost"
QEMU = [
    "qemu-system-arm", "-machine", "mps2-an386", "-cpu", "cortex-m4",
    "-semihosting-config", "enable=on,target=native", "-nographic", "-icount", "shift=0",
]
#: Instructions per SysTick count: 1 ns per instruction (icount shift 0)
#: against mps2-an386's 25 MHz processor clock.
INSTR_PER_COUNT = 40
CONTROLLERS = ["arc_pressure", "arc_motion", "sync_pair", "soft_rotary", "fsbasmc", "pid_position"]
#: The two measurements of each controller, in the binary's order.
MODES = ["full", "commands"]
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


def build(firmware: Path, target: Path) -> Path:
    """Builds `pneu-cost` in `firmware` into `target`; returns the ELF."""
    env = firmware_env()
    env["CARGO_TARGET_DIR"] = str(target)
    r = subprocess.run(["cargo", "build", "--release", "-q", "--bin", "pneu-cost"], cwd=firmware, env=env)
    if r.returncode != 0:
        fail(f"cargo build --release --bin pneu-cost (in {firmware}) failed")
    return target / ELF_PATH


def run_cost(elf: Path) -> tuple[dict[str, dict[str, int]], int, int]:
    """The `cost` lines as {"NAME MODE": {ticks, sum, peak}} (a binary
    without modes measures `full` only), the overhead and the total."""
    r = subprocess.run(QEMU + ["-kernel", str(elf)], capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        fail(f"QEMU run failed ({r.returncode}): {r.stderr.strip()[:500]}")
    costs: dict[str, dict[str, int]] = {}
    overhead = total = -1
    for line in r.stdout.splitlines():
        if m := re.fullmatch(r"cost (\w+)(?: (\w+))? ticks=(\d+) sum=(\d+) peak=(\d+)", line):
            costs[f"{m[1]} {m[2] or 'full'}"] = {"ticks": int(m[3]), "sum": int(m[4]), "peak": int(m[5])}
        elif m := re.fullmatch(r"overhead=(\d+)", line):
            overhead = int(m[1])
        elif m := re.fullmatch(r"total=(\d+)", line):
            total = int(m[1])
    names = sorted({k.split()[0] for k in costs})
    if names != sorted(CONTROLLERS) or overhead < 0 or total < 0:
        fail(f"unexpected output: {r.stdout[:500]!r}")
    return costs, overhead, total


def symbols(elf: Path) -> tuple[int, dict[int, str]]:
    out = subprocess.run(["llvm-nm", "--demangle", str(elf)], capture_output=True, text=True, check=True).stdout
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


def fpu_sites(elf: Path) -> dict[int, str]:
    out = subprocess.run(["llvm-objdump", "-d", str(elf)], capture_output=True, text=True, check=True).stdout
    sites = {}
    for line in out.splitlines():
        if m := re.match(r"\s*([0-9a-f]+):\s+(?:[0-9a-f]{2} )+\s*(vdiv|vsqrt)\.f32", line):
            sites[int(m[1], 16)] = m[2].upper()
    return sites


def run_trace(elf: Path, phases: list[str]) -> dict[str, dict[str, int]]:
    """Counts of VDIV, VSQRT and libm calls over the trace, per measurement
    (`phases`: the measurements in the binary's order)."""
    marker, libm = symbols(elf)
    sites = fpu_sites(elf)
    watched = {marker: "marker", **{a: f"libm {n}" for a, n in libm.items()}, **sites}
    ranges = ",".join(f"0x{a:x}+0x2" for a in sorted(watched))
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "exec.log"
        cmd = QEMU + ["-singlestep", "-d", "exec,nochain", "-dfilter", ranges, "-D", str(log), "-kernel", str(elf)]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
        if r.returncode != 0:
            fail(f"QEMU trace run failed ({r.returncode}): {r.stderr.strip()[:500]}")
        phase = -1
        counts: list[dict[str, int]] = [dict() for _ in phases]
        for line in log.read_text().splitlines():
            m = re.search(r"\[[0-9a-f]+/([0-9a-f]+)/", line)
            if not m:
                continue
            what = watched.get(int(m[1], 16))
            if what == "marker":
                phase += 1
            elif what is not None and 0 <= phase < len(phases):
                counts[phase][what] = counts[phase].get(what, 0) + 1
    if phase != len(phases) - 1:
        fail(f"saw {phase + 1} phase markers, expected {len(phases)}")
    return dict(zip(phases, counts))


def measure(firmware: Path, target: Path) -> dict:
    """Builds and measures one tree: costs, overhead, total, per-tick calls."""
    elf = build(firmware, target)
    costs, overhead, total = run_cost(elf)
    phases = [f"{n} {m}" for n in CONTROLLERS for m in MODES if f"{n} {m}" in costs]
    calls = run_trace(elf, phases)
    return {"instr_per_count": INSTR_PER_COUNT, "overhead_counts": overhead, "total_counts": total,
            "costs": costs, "calls": calls}


def mean(c: dict[str, int]) -> float:
    return c["sum"] * INSTR_PER_COUNT / c["ticks"]


def per_tick(calls: dict[str, int], key: str, ticks: int) -> str:
    return f"{calls.get(key, 0) / ticks:.2f}"


def libm_calls(calls: dict[str, int], ticks: int) -> str:
    return ", ".join(f"{k.split()[1]} {v / ticks:.2f}" for k, v in sorted(calls.items())
                     if k.startswith("libm")) or "none"


def table(r: dict) -> str:
    costs, calls = r["costs"], r["calls"]
    lines = [
        "| controller (f32) | full: mean | full: peak | commands-only: mean | commands-only: peak "
        "| commands-only / full (mean) | VDIV/tick | VSQRT/tick | libm calls/tick |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for name in CONTROLLERS:
        full, cmd = costs[f"{name} full"], costs[f"{name} commands"]
        fc, cc = calls[f"{name} full"], calls[f"{name} commands"]
        ticks = full["ticks"]
        fpu = [
            per_tick(fc, k, ticks) if per_tick(fc, k, ticks) == per_tick(cc, k, ticks)
            else f"{per_tick(fc, k, ticks)} / {per_tick(cc, k, ticks)}"
            for k in ["VDIV", "VSQRT"]
        ]
        lm = libm_calls(fc, ticks)
        if libm_calls(cc, ticks) != lm:
            lm = f"{lm} / {libm_calls(cc, ticks)}"
        lines.append(
            f"| {LABELS[name]} | {mean(full):,.0f} | {full['peak'] * INSTR_PER_COUNT:,} | "
            f"{mean(cmd):,.0f} | {cmd['peak'] * INSTR_PER_COUNT:,} | {mean(cmd) / mean(full):.2f} | "
            f"{fpu[0]} | {fpu[1]} | {lm} |"
        )
    return "\n".join(lines)


def comparison(base: dict, head: dict, rev: str) -> str:
    """Mean instructions per tick and VDIV per tick of `base` (commit `rev`)
    and `head` side by side."""
    lines = [
        f"| measurement | {rev}: mean | this tree: mean | ratio | {rev}: VDIV/tick | this tree: VDIV/tick "
        f"| {rev}: libm calls/tick | this tree: libm calls/tick |",
        "|---|---:|---:|---:|---:|---:|---|---|",
    ]
    for key, c in head["costs"].items():
        b = base["costs"].get(key)
        if b is None:
            continue
        ticks = c["ticks"]
        bc, hc = base["calls"].get(key, {}), head["calls"].get(key, {})
        lines.append(
            f"| {key} | {mean(b):,.0f} | {mean(c):,.0f} | {mean(c) / mean(b):.3f} | "
            f"{per_tick(bc, 'VDIV', ticks)} | {per_tick(hc, 'VDIV', ticks)} | "
            f"{libm_calls(bc, ticks)} | {libm_calls(hc, ticks)} |"
        )
    return "\n".join(lines)


def baseline(rev: str) -> dict:
    """Measures commit `rev`: its tree exported into a temporary directory,
    built with its own lock file into firmware/target/baseline."""
    tmp = Path(tempfile.mkdtemp(prefix="pneu-m4-baseline-"))
    try:
        archive = subprocess.run(["git", "archive", rev], cwd=ROOT, capture_output=True, check=False)
        if archive.returncode != 0:
            fail(f"git archive {rev} failed: {archive.stderr.decode()[:300]}")
        subprocess.run(["tar", "-x", "-C", str(tmp)], input=archive.stdout, check=True)
        return measure(tmp / "firmware", FIRMWARE / "target" / "baseline")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--write", action="store_true", help="rewrite the section of BENCHMARKS.md")
    ap.add_argument("--json", type=Path, help="write the numbers as JSON to this file")
    ap.add_argument("--baseline", metavar="REV", help="also measure commit REV and compare")
    args = ap.parse_args()
    head = measure(FIRMWARE, FIRMWARE / "target")
    base = baseline(args.baseline) if args.baseline else None
    ticks = head["costs"][f"{CONTROLLERS[0]} full"]["ticks"]
    body = table(head)
    print(body)
    if base is not None:
        print()
        print(comparison(base, head, args.baseline))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"head": head, "baseline": base, "baseline_rev": args.baseline},
                                        indent=2))
    if args.write:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True).stdout.strip()
        if dirty:
            commit += " (with uncommitted changes)"
        qemu = subprocess.run(["qemu-system-arm", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
        when = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        overhead = head["overhead_counts"]
        section = "\n".join([
            BEGIN, "",
            f"Measured {when} at commit `{commit}`; {qemu}. Command: `python3 scripts/m4_cost.py --write` "
            "(`./scripts/bench.sh m4`).",
            f"Each controller alone over the {ticks} ticks of `firmware/trace.bin`, release build of `firmware/` "
            f"(`pneu-cost`, f32, thumbv7em-none-eabihf), from rest, once through `update` (full: every diagnostic "
            f"computed, the whole output kept) and once through `update_commands` (commands-only: the commands "
            f"and fault flags). Instructions executed per tick on the emulated Cortex-M4: SysTick read around "
            f"every tick under `-icount shift=0`, one count is {INSTR_PER_COUNT} instructions, so the mean is "
            f"exact to about 0.1 % and the peak to {INSTR_PER_COUNT} instructions; reading SysTick costs "
            f"{overhead} counts (subtracted). VDIV, VSQRT and libm calls per tick are counted from the "
            "emulator's execution trace (one line for both modes when they agree, else full / commands-only).",
            "",
            body, "",
            "What this does not model: instruction timing. QEMU counts instructions, not cycles: flash wait "
            "states, the pipeline, load/store and branch costs and the FPU's latencies (VDIV.F32 and VSQRT.F32 "
            "take 14 cycles each on a Cortex-M4F, most other FPU instructions 1) are not in it; the VDIV and "
            "VSQRT columns count them per tick, so a cycle estimate can add 13 cycles for each. A libm call's "
            "instructions are in the counts (a software routine).",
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
