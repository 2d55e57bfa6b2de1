"""pneu.simulate / scenarios / scenario_toml against the pneu-sim command and
against the documented behaviour of the run loop."""

from __future__ import annotations

import json
import math
import pickle
import subprocess
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pneu


def run_cli(bin: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(bin), *args], capture_output=True, text=True, timeout=600)


def cli_summary(bin: Path, tmp: Path, scenario: str, sets: dict[str, str], duration: float | None) -> dict[str, Any]:
    summary = tmp / "summary.json"
    args = ["run", scenario, "--summary", str(summary), "--no-log"]
    for k, v in sets.items():
        args += ["--set", f"{k}={v}"]
    if duration is not None:
        args += ["--duration", repr(duration)]
    p = run_cli(bin, *args)
    assert p.returncode == 0, p.stderr
    data: dict[str, Any] = json.loads(summary.read_text())
    return data


def same_float(a: float | None, b: float) -> bool:
    """JSON null is NaN; otherwise the bits must be equal."""
    if a is None:
        return math.isnan(b)
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


def test_scenarios_and_toml_match_the_command(pneu_sim_bin: Path) -> None:
    listed = [line.split()[0] for line in run_cli(pneu_sim_bin, "list").stdout.splitlines() if line.strip()]
    assert pneu.scenarios() == listed
    for name in listed:
        shown = run_cli(pneu_sim_bin, "show", name).stdout
        assert pneu.scenario_toml(name).rstrip() + "\n" == shown


# (scenario, overrides as Python values, the same as --set text, duration)
CASES = [
    ("reference-cylinder", {}, {}, None),
    ("sync-step", {"plant.cyl2.mass": 1.3, "seed": 7}, {"plant.cyl2.mass": "1.3", "seed": "7"}, 1.5),
    ("vertical-poly", {"controller.law.rho": 0.25, "plant.friction.viscous": 60}, {"controller.law.rho": "0.25", "plant.friction.viscous": "60"}, 1.0),
    ("soft-rotary", {}, {}, 1.0),
]


@pytest.mark.parametrize("scenario,overrides,sets,duration", CASES, ids=[c[0] for c in CASES])
def test_metrics_equal_the_cli_summary_bit_for_bit(
    pneu_sim_bin: Path,
    tmp_path: Path,
    scenario: str,
    overrides: dict[str, Any],
    sets: dict[str, str],
    duration: float | None,
) -> None:
    want = cli_summary(pneu_sim_bin, tmp_path, scenario, sets, duration)
    got = pneu.simulate(scenario, overrides, duration=duration)
    assert set(got.metrics) == set(want["metrics"])
    bad = {k: (want["metrics"][k], v) for k, v in got.metrics.items() if not same_float(want["metrics"][k], v)}
    assert not bad, bad
    for k, v in got.final_state.items():
        assert same_float(want["final_state"][k], v), k
    assert got.faults == want["faults"]
    assert got.ticks == want["ticks"]
    assert got.duration_s == want["duration_s"]
    assert got.control_rate_hz == want["control_rate_hz"]
    assert got.interrupted is False and want["interrupted"] is False
    assert got.summary()["metrics"] == want["metrics"]


def test_signals_share_the_tick_time_and_reproduce_the_metrics() -> None:
    r = pneu.simulate("reference-cylinder", duration=0.5)
    n = r.ticks
    assert n == 500
    assert r.cases == [""] and not r.multi_case
    t = r.signals["t"]
    assert t.dtype == np.float64 and t.flags.c_contiguous
    # Tick k is at k / control_rate_hz (the run loop's k * period).
    np.testing.assert_array_equal(t, np.arange(n) * (1.0 / r.control_rate_hz))
    for k, v in r.signals.items():
        assert v.shape == (n,), k
    for k in ("plant.x", "plant.v", "plant.p_a", "plant.p_b", "reference.x_ref", "command.u", "command.u_applied"):
        assert k in r.signals, k
    # The metrics, recomputed from the recorded signals (error = x - x_ref).
    e = r.signals["plant.x"] - r.signals["reference.x_ref"]
    assert np.max(np.abs(e)) == r.metrics["max_abs_error_m"]
    assert math.isclose(float(np.sqrt(np.mean(e**2))), r.metrics["rms_error_m"], rel_tol=1e-12)
    assert math.isclose(float(np.mean(np.abs(e))), r.metrics["mean_abs_error_m"], rel_tol=1e-12)
    u = r.signals["command.u"]
    assert math.isclose(float(np.sum(np.abs(np.diff(u)))), r.metrics["u_total_variation"], rel_tol=1e-12)
    # No valve fault: the applied command is the command.
    np.testing.assert_array_equal(u, r.signals["command.u_applied"])
    # Without recording: the same metrics, no signals.
    plain = pneu.simulate("reference-cylinder", duration=0.5, signals=False)
    assert plain.metrics == r.metrics and plain.signals == {}


def test_multi_case_signals_are_prefixed_per_case() -> None:
    r = pneu.simulate("soft-rotary", duration=0.05)
    assert r.multi_case
    assert r.cases == sorted(r.cases) and len(r.cases) == 8
    for case in r.cases:
        sig = r.case(case)
        assert len(sig["t"]) == 50
        np.testing.assert_array_equal(sig["t"], r.signals[f"{case}.t"])
        assert f"{case}.rotation_rmse_deg" in r.metrics
    assert sum(len(r.case(c)) for c in r.cases) == len(r.signals)
    with pytest.raises(KeyError):
        r.case("nope")
    df = r.to_pandas()
    assert sorted(set(df["case"])) == r.cases and len(df) == 8 * 50
    one = r.to_pandas("a1.fixed")
    np.testing.assert_array_equal(one.index.to_numpy(), r.case("a1.fixed")["t"])


def test_scenario_from_file_text_and_path_give_the_same_run(tmp_path: Path) -> None:
    text = pneu.scenario_toml("reference-cylinder")
    f = tmp_path / "mine.toml"
    f.write_text(text)
    a = pneu.simulate("reference-cylinder", duration=0.2)
    b = pneu.simulate(f, duration=0.2)
    c = pneu.simulate(str(f), duration=0.2)
    d = pneu.simulate(text, duration=0.2)
    assert a.metrics == b.metrics == c.metrics == d.metrics


def test_overrides_change_the_run_like_set() -> None:
    base = pneu.simulate("reference-cylinder", duration=0.3)
    heavier = pneu.simulate("reference-cylinder", {"plant.mass": 3.0}, duration=0.3)
    assert heavier.metrics != base.metrics
    # Nested dict values and lists go through TOML like --set values.
    faults = [{"kind": "dropout", "target": "x", "start_s": 0.1, "end_s": 0.2}]
    r = pneu.simulate("reference-cylinder", {"faults": faults}, duration=0.3)
    assert [f["edge"] for f in r.faults] == ["start", "end"]
    assert [f["t_s"] for f in r.faults] == [0.1, 0.2]
    x = r.signals["measurement.x"]
    t = r.signals["t"]
    assert np.isnan(x[(t >= 0.1) & (t < 0.2)]).all()
    assert np.isfinite(x[t < 0.1]).all() and np.isfinite(x[t >= 0.2]).all()


def test_simresult_pickles() -> None:
    r = pneu.simulate("reference-cylinder", duration=0.1)
    back = pickle.loads(pickle.dumps(r))
    assert back.metrics == r.metrics
    np.testing.assert_array_equal(back.signals["plant.x"], r.signals["plant.x"])


def test_simulate_releases_the_gil() -> None:
    """While a simulation runs in another thread, this thread keeps running
    Python: with the GIL held for the whole call it could not."""
    pneu.simulate("sync-step", duration=0.05)  # warm up
    done = threading.Event()

    def work() -> None:
        pneu.simulate("sync-step", duration=2.0, signals=False)
        done.set()

    th = threading.Thread(target=work)
    spins = 0
    th.start()
    time.sleep(0.0)
    while not done.is_set():
        spins += 1
    th.join()
    assert spins > 1000, spins


def test_diverging_plant_raises_simulation_error() -> None:
    sets = {"plant.end_stop_stiffness": 1e9, "reference.amplitude": 0.2, "rk4.substeps": 1}
    with pytest.raises(pneu.SimulationError) as info:
        pneu.simulate("reference-cylinder", sets)
    e = info.value
    assert isinstance(e, RuntimeError)
    assert e.ticks > 0 and e.component != "" and math.isfinite(e.t_s)
    assert "diverged" in str(e)


def test_ctrl_c_stops_the_run_and_finishes_the_log(tmp_path: Path) -> None:
    import signal
    import sys

    log = tmp_path / "long.mcap"
    code = (
        "import sys, pneu\n"
        "print('start', flush=True)\n"
        "try:\n"
        "    pneu.simulate('reference-cylinder', duration=100000.0, out=sys.argv[1], signals=False)\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', flush=True)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", code, str(log)], stdout=subprocess.PIPE, text=True)
    assert p.stdout is not None
    assert p.stdout.readline().strip() == "start"
    # The log is written under a temporary name (`.long.mcap.*`) and
    # renamed into place when finished: wait until that file has grown.
    def writing() -> int:
        return max((f.stat().st_size for f in tmp_path.glob(".long.mcap.*")), default=0)

    deadline = time.monotonic() + 120
    while writing() < 100_000 and time.monotonic() < deadline:
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=120)
    assert p.returncode == 0 and out.strip() == "interrupted"
    counts = pneu.read_mcap(log).message_counts
    # Closed and indexed, every channel up to the same last tick.
    assert len(set(counts.values())) == 1 and 0 < counts["/plant"] < 100_000_000
