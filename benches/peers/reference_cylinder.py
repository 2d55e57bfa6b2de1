"""The reference-cylinder benchmark (docs/reference-cylinder.md, "The reference-cylinder
benchmark model"; what pneu-sim runs: crates/pneu-sim/src/plant/reference.rs
and scenarios/reference-cylinder.toml) in the tools users would pick instead
of pneu-sim:

  (a) scipy.integrate.solve_ivp, restarted at every control period;
  (b) plain Python RK4 (h = 1e-4 s, 10 substeps per 1 ms period);
  (c) the same RK4 compiled with numba @njit;
  (e) pneu.simulate from Python, when `import pneu` works (hook below);

against (d) pneu-sim from Rust (the `pneu-sim` command, logged and
unlogged; its summary.json's wall_time_s covers the simulation loop and,
logged, finishing the MCAP log, but not the setup).

One model definition (`rhs`, `control`, `run_rk4` below) serves (a), (b)
and (c): it uses only `math` on floats, so the same source runs in CPython
and compiles under numba. First every implementation's trajectory is checked
against pneu-sim's summary.json (final x, v, p_a, p_b and the RMS tracking
error within 1e-6 relative); an implementation that fails the check is not
timed and the script exits with status 1 without writing a result. Then each
is timed (wall time of the whole 1 s simulation, setup and numba compilation
excluded), several runs, median and range.

Usage:
  python reference_cylinder.py --pneu-sim target/release/pneu-sim \
      [--out target/peers/reference_cylinder.json] [--runs N]
  python reference_cylinder.py --pneu-sim PATH --check-plain
      (only the plain-Python check; standard library only: the test command
       runs this one)
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

# ---------------------------------------------------------------------------
# The model (scenarios/reference-cylinder.toml, every value SI, pressures
# absolute). Module-level constants: numba freezes them into the compiled
# code, CPython reads them as globals.
# ---------------------------------------------------------------------------
R = 287.0  # J/(kg K)
T = 293.15  # K, gas and supply
T0 = 293.15  # K, ISO 6358 reference temperature
RHO0 = 1.185  # kg/m^3, ISO 6358 reference density
P_SUPPLY = 6.0e5  # Pa abs
P_EXHAUST = 1.013e5  # Pa abs
C_VALVE = 1.0e-8  # m^3/(s Pa) at |u| = 1
B = 0.3  # critical pressure ratio (subsonic exponent 0.5, no laminar region)
AREA = 4.91e-4  # m^2
STROKE = 0.2  # m
V0 = 1.0e-5  # m^3 dead volume per side
MASS = 1.0  # kg
K_STOP = 1.0e6  # N/m
ALPHA_IN = 1.4
ALPHA_OUT = 1.0
ALPHA = 1.2
F_D = 20.0  # N
F_S = 30.0  # N
V_S = 0.01  # m/s
ETA = 1.0e-3  # m/s
F_V = 50.0  # N s/m
X0, V_0, PA0, PB0 = 0.1, 0.0, 3.0e5, 3.0e5
KP, KD, U_MIN, U_MAX = 100.0, 2.0, -1.0, 1.0
OFFSET, AMPLITUDE, FREQ = 0.1, 0.05, 1.0  # x_ref = 0.1 + 0.05 sin(2 pi t)
RATE_HZ = 1000.0
SUBSTEPS = 10
DURATION_S = 1.0
TICKS = 1000


def pressure_term(up, down):
    """p_up f(p_down / p_up) of ISO 6358 (b = 0.3, exponent 0.5), p_up >= p_down."""
    if up <= 0.0:
        return 0.0
    d = (up - down) / (1.0 - B)
    if d >= up:
        return up  # choked
    return math.sqrt(d * (2.0 * up - d))


def flow(k, p1, p2):
    """Signed mass flow [kg/s] from p1 to p2 (backwards when p2 > p1)."""
    if p1 >= p2:
        return k * pressure_term(p1, p2)
    return -(k * pressure_term(p2, p1))


def rhs(x, v, pa, pb, u, k):
    """d/dt [x, v, p_a, p_b] with the command u held (k = C |u| rho0 sqrt(T0/T))."""
    if u >= 0.0:
        s_a = flow(k, P_SUPPLY, pa)
        b_e = flow(k, pb, P_EXHAUST)
        qa_in, qa_out, qb_in, qb_out = max(s_a, 0.0), max(-s_a, 0.0), max(-b_e, 0.0), max(b_e, 0.0)
    else:
        s_b = flow(k, P_SUPPLY, pb)
        a_e = flow(k, pa, P_EXHAUST)
        qa_in, qa_out, qb_in, qb_out = max(-a_e, 0.0), max(a_e, 0.0), max(s_b, 0.0), max(-s_b, 0.0)
    av = AREA * v
    va = V0 + AREA * x
    vb = V0 + AREA * (STROKE - x)
    rt = R * T
    dpa = (rt * ALPHA_IN * qa_in - rt * ALPHA_OUT * qa_out - ALPHA * pa * av) / va
    dpb = (rt * ALPHA_IN * qb_in - rt * ALPHA_OUT * qb_out + ALPHA * pb * av) / vb
    r = v / V_S
    friction = (F_D + (F_S - F_D) * math.exp(-(r * r))) * math.tanh(v / ETA) + F_V * v
    if x < 0.0:
        stop = -K_STOP * x
    elif x > STROKE:
        stop = -K_STOP * (x - STROKE)
    else:
        stop = 0.0
    return v, (AREA * (pa - pb) - friction + stop) / MASS, dpa, dpb


def control(t, x, v):
    """PD tick at t: (u, x - x_ref, k) with u = clamp(kp (x_ref - x) - kd v)."""
    x_ref = OFFSET + AMPLITUDE * math.sin(2.0 * math.pi * FREQ * t)
    u = KP * (x_ref - x) - KD * v
    u = min(max(u, U_MIN), U_MAX)
    k = C_VALVE * abs(u) * RHO0 * math.sqrt(T0 / T)
    return u, x - x_ref, k


def make_run_rk4(rhs_fn, control_fn):
    """The fixed-step RK4 loop over `rhs_fn`, `control_fn` (plain or njit)."""

    def run_rk4():
        x, v, pa, pb = X0, V_0, PA0, PB0
        h = 1.0 / (RATE_HZ * SUBSTEPS)
        half = 0.5 * h
        sixth = h / 6.0
        sq = 0.0
        for tick in range(TICKS):
            u, e, k = control_fn(tick / RATE_HZ, x, v)
            sq += e * e
            for _ in range(SUBSTEPS):
                a1, b1, c1, d1 = rhs_fn(x, v, pa, pb, u, k)
                a2, b2, c2, d2 = rhs_fn(x + half * a1, v + half * b1, pa + half * c1, pb + half * d1, u, k)
                a3, b3, c3, d3 = rhs_fn(x + half * a2, v + half * b2, pa + half * c2, pb + half * d2, u, k)
                a4, b4, c4, d4 = rhs_fn(x + h * a3, v + h * b3, pa + h * c3, pb + h * d3, u, k)
                x = x + sixth * (a1 + 2.0 * (a2 + a3) + a4)
                v = v + sixth * (b1 + 2.0 * (b2 + b3) + b4)
                pa = pa + sixth * (c1 + 2.0 * (c2 + c3) + c4)
                pb = pb + sixth * (d1 + 2.0 * (d2 + d3) + d4)
        return x, v, pa, pb, math.sqrt(sq / TICKS)

    return run_rk4


run_plain = make_run_rk4(rhs, control)


def make_numba():
    from numba import njit

    fns = {}
    for f in (pressure_term, flow, rhs, control):
        # Recompile each function against the jitted versions of the others
        # (the same source: numba resolves the globals at compile time).
        fns[f.__name__] = njit(cache=False)(f)
    g = globals()
    saved = {n: g[n] for n in fns}
    g.update(fns)  # the jitted callees are what the jitted callers see
    try:
        run = njit(make_run_rk4(fns["rhs"], fns["control"]))
        run()  # compile (not timed)
    finally:
        g.update(saved)
    return run


def make_solve_ivp(rtol, atol, method):
    import numpy as np
    from scipy.integrate import solve_ivp

    def fun(_t, y, u, k):
        return np.array(rhs(y[0], y[1], y[2], y[3], u, k))

    def run():
        y = np.array([X0, V_0, PA0, PB0])
        sq = 0.0
        for tick in range(TICKS):
            t0 = tick / RATE_HZ
            u, e, k = control(t0, y[0], y[1])
            sq += e * e
            sol = solve_ivp(fun, (t0, (tick + 1) / RATE_HZ), y, method=method, rtol=rtol, atol=atol, args=(u, k))
            y = sol.y[:, -1]
        return float(y[0]), float(y[1]), float(y[2]), float(y[3]), math.sqrt(sq / TICKS)

    return run


# ---------------------------------------------------------------------------
# (e) pneu.simulate from Python (the wheel, e.g. target/pyenv from
# scripts/test.sh or `pip install .` in the bench venv). When `import pneu`
# works this runs the built-in scenario without a log or signals and reads the
# same five numbers; otherwise the row is skipped with the reason.
# ---------------------------------------------------------------------------
def make_pneu_py():
    import pneu  # noqa: F401  (ImportError: skipped)

    def run():
        r = pneu.simulate("reference-cylinder", signals=False)
        s, m = r.final_state, r.metrics
        return s["x"], s["v"], s["p_a"], s["p_b"], m["rms_error_m"]

    run()
    return run


# ---------------------------------------------------------------------------
# pneu-sim (Rust) and the check
# ---------------------------------------------------------------------------
def pneu_sim(binary, logged, extra=()):
    with tempfile.TemporaryDirectory() as d:
        args = [binary, "run", "reference-cylinder", "--summary", os.path.join(d, "s.json"), *extra]
        args += ["--out", os.path.join(d, "r.mcap")] if logged else ["--no-log"]
        subprocess.run(args, check=True, stdout=subprocess.DEVNULL)
        with open(os.path.join(d, "s.json")) as f:
            return json.load(f)


# pneu-sim with 100 instead of 10 RK4 substeps (h = 1e-5 s): the converged
# trajectory of the same model, against which the adaptive solve_ivp is
# checked (see main()).
FINE = ("--set", "rk4.substeps=100")


def reference(binary, extra=()):
    s = pneu_sim(binary, False, extra)
    f = s["final_state"]
    return (f["x"], f["v"], f["p_a"], f["p_b"], s["metrics"]["rms_error_m"])


NAMES = ("x", "v", "p_a", "p_b", "rms_error_m")


def check(result, ref, tol=1e-6):
    """(ok, largest relative deviation) against pneu-sim's five numbers."""
    worst = max(abs(a - b) / abs(b) for a, b in zip(result, ref))
    return worst <= tol, worst


def timed(run, runs):
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        run()
        times.append(time.perf_counter() - t)
    return times


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pneu-sim", required=True, help="path of the pneu-sim binary (a release build for timing)")
    ap.add_argument("--out", default=None, help="JSON result for scripts/bench_table.py")
    ap.add_argument("--runs", type=int, default=int(os.environ.get("PEER_RUNS", "7")))
    ap.add_argument("--check-plain", action="store_true", help="only check plain Python RK4 against pneu-sim")
    a = ap.parse_args()

    ref = reference(a.pneu_sim)
    if a.check_plain:
        ok, worst = check(run_plain(), ref)
        print(f"plain Python RK4 vs pneu-sim: largest relative deviation {worst:.2e} (tolerance 1e-6)")
        print(f"test result: {'ok' if ok else 'FAILED'}. {int(ok)} passed; {int(not ok)} failed;")
        return 0 if ok else 1

    # solve_ivp: adaptive RK45 restarted every period. An adaptive method
    # follows the exact solution of the ODE, and the benchmark's fixed-step
    # RK4 at h = 1e-4 s is NOT converged to 1e-6: the friction's
    # tanh(v / 1e-3 m/s) turns within ~1e-5 s at each velocity reversal, and
    # pneu-sim's v(1 s) moves by 1.9e-4 relative when h goes from 1e-4 to
    # 1e-5 s (x 8.9e-6, p_a 2.9e-5, p_b 2.6e-5, RMS 1.2e-5), while h = 1e-5 s
    # and solve_ivp at rtol 1e-10 agree to 2e-10. No tolerance makes
    # solve_ivp reproduce the h = 1e-4 s trajectory to 1e-6, so (a) is
    # checked against pneu-sim's converged run of the same model
    # (`--set rk4.substeps=100`), at the loosest tolerance that passes with
    # a margin (rtol 1e-7: 1e-8 deviation; rtol 1e-6 gives 2e-7). (b), (c)
    # and (e) take the same steps as pneu-sim and are checked against its
    # default run.
    ivp = dict(rtol=1e-7, atol=1e-10, method="RK45")
    ref_fine = reference(a.pneu_sim, FINE)
    coarse_vs_fine = check(ref, ref_fine)[1]
    impls = [
        ("(a) scipy solve_ivp RK45 restarted per period (rtol 1e-7, atol 1e-10)", lambda: make_solve_ivp(**ivp), max(3, a.runs // 2), ref_fine),
        ("(b) plain Python RK4", lambda: run_plain, a.runs, ref),
        ("(c) numba @njit RK4", make_numba, 3 * a.runs, ref),
        ("(e) pneu.simulate from Python", make_pneu_py, 3 * a.runs, ref),
    ]
    rows, failed = [], []
    rust_runs = 3 * a.runs
    rust = {}
    for logged in (False, True):
        ts = [pneu_sim(a.pneu_sim, logged)["wall_time_s"] for _ in range(rust_runs)]
        rust[logged] = ts
    base = statistics.median(rust[False])
    for logged in (False, True):
        ts = rust[logged]
        rows.append(
            dict(
                name=f"(d) pneu-sim (Rust), {'logged (MCAP)' if logged else 'unlogged (--no-log)'}",
                median_s=statistics.median(ts),
                min_s=min(ts),
                max_s=max(ts),
                runs=len(ts),
                ratio_to_rust=statistics.median(ts) / base,
                check="the reference",
            )
        )
    for name, make, runs, want in impls:
        try:
            run = make()
        except ImportError as e:
            rows.append(dict(name=name, skipped=f"not available: {e}"))
            print(f"{name}: skipped ({e})")
            continue
        ok, worst = check(run(), want)
        against = "pneu-sim h = 1e-5 s" if want is ref_fine else "pneu-sim"
        print(f"{name}: largest relative deviation from {against} {worst:.2e}")
        if not ok:
            failed.append(name)
            continue
        ts = timed(run, runs)
        med = statistics.median(ts)
        rows.append(
            dict(
                name=name,
                median_s=med,
                min_s=min(ts),
                max_s=max(ts),
                runs=runs,
                ratio_to_rust=med / base,
                check=f"max rel. dev. {worst:.1e} from {against}",
            )
        )
    # The same converged trajectory as (a), for the like-for-like ratio.
    ts = [pneu_sim(a.pneu_sim, False, FINE)["wall_time_s"] for _ in range(rust_runs)]
    rows.append(
        dict(
            name="(d') pneu-sim (Rust), unlogged, h = 1e-5 s (the trajectory (a) is checked against)",
            median_s=statistics.median(ts),
            min_s=min(ts),
            max_s=max(ts),
            runs=len(ts),
            ratio_to_rust=statistics.median(ts) / base,
            check=f"{coarse_vs_fine:.1e} from (d)",
        )
    )
    for r in rows:
        if not r.get("skipped"):
            print(f"{r['name']}: median {r['median_s'] * 1e3:.3f} ms ({r['runs']} runs), {r['ratio_to_rust']:.3g}x Rust")
    if failed:
        print("trajectory check failed (1e-6 relative), no table written:", ", ".join(failed), file=sys.stderr)
        return 1
    by = {r["name"][:3]: r for r in rows if not r.get("skipped")}
    targets = []
    if "(c)" in by:
        q = base / by["(c)"]["median_s"]
        targets.append(f"Rust unlogged / numba = {q:.3f} (target <= 0.6): {'met' if q <= 0.6 else 'NOT met'}")
    if "(a)" in by:
        q = by["(a)"]["median_s"] / base
        targets.append(f"solve_ivp / Rust unlogged = {q:.0f} (target >= 100): {'met' if q >= 100 else 'NOT met'}")
    logged = [r for r in rows if "logged (MCAP)" in r["name"]][0]
    targets.append(f"Rust logged / unlogged = {logged['ratio_to_rust']:.2f}")
    result = dict(
        command="./scripts/bench.sh (benches/peers/reference_cylinder.py)",
        runs=f"Rust {rust_runs}, numba {3 * a.runs}, plain Python {a.runs}, solve_ivp {max(3, a.runs // 2)}",
        duration_s=DURATION_S,
        check=(
            "Each row reproduces pneu-sim's final x, v, p_a, p_b and RMS tracking error to 1e-6 relative before it is timed:"
            " (b), (c), (e) the default run (RK4, h = 1e-4 s), (a) the converged run of the same model"
            f" (`--set rk4.substeps=100`, h = 1e-5 s), since h = 1e-4 s is itself {coarse_vs_fine:.1e} (relative) away from it"
            " and an adaptive solver follows the converged solution."
        ),
        rows=rows,
        targets=targets,
    )
    for t in targets:
        print(t)
    if a.out:
        os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
        with open(a.out, "w") as f:
            json.dump(result, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
