"""Timings of the model bindings from Python:

- a controller `update` / `step` called from Python (target <= 1 us per
  call), for the soft-rotary ARC, FSBASMC and the SyncPair (two cylinders);
- hysteresis `Mpi.forward` over 10^6 samples (target >= 20 M samples/s),
  and `Mpi.inverse` over the same samples.

Each figure is the median of `--repeat` runs, with the fastest and
slowest; the load average is printed with it. Run against an
installed release wheel (`pip install .` or `maturin develop --release`):

    python scripts/bench_models.py [--repeat 7]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

import pneu


def timed(repeat: int, fn, n: int) -> tuple[float, float, float]:
    """(median, fastest, slowest) wall time per call of `fn()` (which does
    `n` calls) over `repeat` runs, seconds."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) / n)
    return statistics.median(times), min(times), max(times)


def us(t: tuple[float, float, float]) -> str:
    return f"{t[0] * 1e6:.2f} us ({t[1] * 1e6:.2f} .. {t[2] * 1e6:.2f})"


def rate(t: tuple[float, float, float], samples: float) -> str:
    return f"{samples / t[0] / 1e6:.1f} M samples/s ({samples / t[2] / 1e6:.1f} .. {samples / t[1] / 1e6:.1f}; {t[0] * 1e3:.1f} ms)"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--calls", type=int, default=100_000)
    args = ap.parse_args()
    print(f"python {platform.python_version()}, numpy {np.__version__}, pneu {pneu.__version__}")
    print(f"load average before: {os.getloadavg()[0]:.2f}")

    rows: list[tuple[str, str, str]] = []
    cases = [
        ("soft_rotary", pneu.SoftRotaryController(), [0.87, 1.4e5, 2e5, 0.11], [0.9, 0.1]),
        ("fsbasmc", pneu.FsbasmcController(), [0.01, 3e5, 3e5], [0.01, 0.0, 0.0, 0.0]),
        ("sync_pair", pneu.SyncPairController(), [0.1, 0.0, 3e5, 3e5, 7e5] * 2, [0.1, 0.0, 0.0, 0.0]),
    ]
    n = args.calls
    for name, c, m, r in cases:
        def run_step(c=c, m=m, r=r) -> None:
            step = c.step
            for _ in range(n):
                step(m, r)

        def run_update(c=c, m=m, r=r) -> None:
            update = c.update
            for _ in range(n):
                update(m, r)

        def run_update_diag(c=c, m=m, r=r) -> None:
            update = c.update
            for _ in range(n // 10):
                update(m, r).diagnostics

        t_step = timed(args.repeat, run_step, n)
        t_upd = timed(args.repeat, run_update, n)
        t_diag = timed(args.repeat, run_update_diag, n // 10)
        rows.append((f"`{name}` `.step(m, r)` (commands tuple)", us(t_step), "<= 1 us"))
        rows.append((f"`{name}` `.update(m, r)` (ControlStep)", us(t_upd), "<= 1 us"))
        rows.append((f"`{name}` `.update(m, r).diagnostics` (dict built)", us(t_diag), "reported"))

    mpi = pneu.Mpi.table2()
    x = 32.0 + 32.0 * np.sin(np.linspace(0.0, 200.0, 1_000_000))
    mpi.forward(x[:1000])
    mpi.reset()
    t_fwd = timed(args.repeat, lambda: mpi.forward(x), 1)
    z = mpi.forward(x)
    t_inv = timed(args.repeat, lambda: mpi.inverse(z), 1)
    rows.append(("`Mpi.table2().forward(x)`, 10^6 samples", rate(t_fwd, 1e6), ">= 20 M/s"))
    rows.append(("`Mpi.table2().inverse(z)`, 10^6 samples", rate(t_inv, 1e6), "reported"))

    print(f"load average after: {os.getloadavg()[0]:.2f}")
    print()
    print("| call | median of %d (range) | target |" % args.repeat)
    print("|---|---:|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]} |")


if __name__ == "__main__":
    main()
