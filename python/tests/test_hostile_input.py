"""Hostile input, one test per family of failure: each input gives a clean
exception naming the argument or key (an ``Exception`` subclass, never a
crash, a ``PanicException`` or a silently wrong result), or the correct
result. The riskiest inputs (those that once crashed the interpreter) run in
a subprocess."""

from __future__ import annotations

import itertools
import random
import signal
import subprocess
import sys
import threading
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pneu


def run_isolated(code: str) -> subprocess.CompletedProcess[str]:
    """Runs ``code`` in a fresh interpreter (a crash fails the test, not the run)."""
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=600
    )


# -- 1. cyclic and deeply nested overrides -----------------------------------


def test_cyclic_and_deep_overrides_raise_value_error_naming_the_key() -> None:
    p = run_isolated(
        """
        import pneu
        l = []; l.append(l)
        d = {}; d["a"] = d
        import numpy as np
        selfish = np.empty((), dtype=object)
        selfish[()] = selfish
        deep = 1.0
        for _ in range(100_000):
            deep = [deep]
        cases = [
            (lambda: pneu.simulate("reference-cylinder", {"faults": l}), "faults"),
            (lambda: pneu.SyncPairController({"pair": d}), "pair"),
            (lambda: pneu.simulate("reference-cylinder", {"plant": d}), "plant"),
            (lambda: pneu.simulate("reference-cylinder", {"faults": deep}), "faults"),
            (lambda: pneu.Controller("sync-step", {"pair": deep}), "pair"),
            (lambda: pneu.sweep([("reference-cylinder", {"faults": l})] * 4, progress=False), "faults"),
            (lambda: pneu.simulate("reference-cylinder", {"faults": range(10**12)}), "faults"),
            (lambda: pneu.simulate("reference-cylinder", {"faults": selfish}), "faults"),
        ]
        for call, key in cases:
            try:
                call()
            except ValueError as e:
                assert key in str(e), str(e)
                print("ok", type(e).__name__, str(e))
            else:
                raise SystemExit(f"no error for {key}")
        """
    )
    assert p.returncode == 0, p.stdout + p.stderr
    assert p.stdout.count("ok ") == 8, p.stdout
    assert "contains itself" in p.stdout and "nest more than 32" in p.stdout and "more than the 1000000" in p.stdout


# -- 2. pandas Series / Index are arrays --------------------------------------


def test_pandas_series_and_index_are_arrays() -> None:
    pd = pytest.importorskip("pandas")
    v = [-0.1, 0.0, 0.1]
    s = pneu.Stribeck.reference_cylinder()
    want = s.force(np.array(v))
    for arg in (pd.Series(v), pd.Index(v), pd.Series(v, index=[5, 6, 7])):
        got = s.force(arg)
        assert isinstance(got, np.ndarray) and got.shape == (3,)
        assert np.array_equal(got, want)
    empty = s.force(pd.Series([], dtype=float))
    assert isinstance(empty, np.ndarray) and empty.shape == (0,)
    valve = pneu.ProportionalValve.mpye_5_1_8_hf()
    u = pd.Series([2.0, 8.0])
    f = valve.flows(u, 7e5, 1.013e5, 3e5, 3e5)
    assert f["into_a"].shape == (2,)
    assert np.array_equal(f["into_a"], valve.flows(u.to_numpy(), 7e5, 1.013e5, 3e5, 3e5)["into_a"])
    cmd, sat = valve.command_for_flow_a(pd.Series(f["into_a"]), 7e5, 1.013e5, 3e5)
    assert cmd.shape == (2,) and sat.shape == (2,)
    pwm = pneu.PwmValve.soft_paper()
    duty, sat = pwm.duty_for_charge(pd.Index([1e-4, 2e-4]), 2e5, 1.2e5)
    assert duty.shape == (2,) and sat.shape == (2,)
    # A one-element Series is an array (shape (1,)), not a scalar.
    assert s.force(pd.Series([0.1])).shape == (1,)
    # Object / nullable / datetime Series are refused naming the argument.
    for bad in (pd.Series(["0.1"]), pd.Series([1.0, None], dtype=object), pd.Series(pd.to_datetime(["2020-01-01"]))):
        with pytest.raises(TypeError, match="`v`"):
            s.force(bad)


# -- 3. long runs: the recording limit and the progress callback ---------------


def test_long_recorded_run_is_refused_before_it_starts(tmp_path: Path) -> None:
    with pytest.raises(MemoryError) as info:
        pneu.simulate("reference-cylinder", duration=1e5, out=tmp_path / "run.mcap")
    assert "signals=False" in str(info.value) and "2 GiB" in str(info.value)
    assert list(tmp_path.iterdir()) == []  # refused before any file is made
    with pytest.raises(MemoryError):
        pneu.simulate("soft-rotary", duration=1e5)
    calls: list[tuple[int, int]] = []
    raw = pneu._pneu._simulate("reference-cylinder", duration=3.0, record=False, progress=lambda d, t: calls.append((d, t)))
    assert raw["ticks"] == 3000
    assert calls and all(t == 3000 and 0 < d <= t for d, t in calls)
    assert [d for d, _ in calls] == sorted(d for d, _ in calls)
    # A failing progress callback stops the run with its exception.
    def boom(done: int, total: int) -> None:
        raise ZeroDivisionError("from the callback")

    with pytest.raises(ZeroDivisionError):
        pneu._pneu._simulate("reference-cylinder", duration=3.0, record=False, progress=boom)


# -- 4. one merge rule for dict overrides --------------------------------------


def test_dict_override_merges_into_the_table() -> None:
    nested = pneu.simulate("sync-step", {"sensors.cyl1_x": {"noise_std": 1e-5}}, duration=0.2, signals=False)
    dotted = pneu.simulate("sync-step", {"sensors.cyl1_x.noise_std": 1e-5}, duration=0.2, signals=False)
    assert nested.metrics == dotted.metrics
    # The whole table as a dict equals the dotted form too, and a deeper
    # dict merges at every level.
    deeper = pneu.simulate("sync-step", {"sensors": {"cyl1_x": {"noise_std": 1e-5}}}, duration=0.2, signals=False)
    assert deeper.metrics == dotted.metrics
    # Controller overrides follow the same rule.
    base = pneu.SyncPairController().config()
    c = pneu.SyncPairController({"pair": {"sync_gain": 2.0}} if "sync_gain" in base.get("pair", {}) else {})
    assert set(c.config()) == set(base)
    # A dict at a key that is not a table is refused naming it.
    with pytest.raises(pneu.ConfigError) as info:
        pneu.simulate("reference-cylinder", {"plant.mass": {"a": 1.0}}, duration=0.01)
    assert "plant.mass" in str(info.value)


# -- 5. unbounded work is refused before it starts -----------------------------


def test_unbounded_work_is_refused_before_it_starts() -> None:
    x = np.linspace(0.0, 1.0, 50)
    with pytest.raises(ValueError, match="`rounds`"):
        pneu.Mpi.fit(x, x, [0.0, 0.5], [0.0], rounds=10**12)
    with pytest.raises(ValueError, match="`max_iter`"):
        pneu.Mpi.fit(x, x, [0.0, 0.5], [0.0], max_iter=10**12)
    with pytest.raises(ValueError, match="`grid`"):
        pneu.fit_stribeck(x, x, grid=10**12)
    c = pneu.SyncPairController()
    with pytest.raises(TypeError, match="`measurements`"):
        c.update(itertools.count(), [0.0] * 4)
    with pytest.raises(TypeError, match="`reference`"):
        c.update([0.0] * 10, (float(i) for i in itertools.count()))
    assert c.ticks == 0
    with pytest.raises(ValueError, match="`configs`"):
        pneu.sweep(itertools.repeat("reference-cylinder"), progress=False)


def test_ctrl_c_stops_a_sweep_and_keeps_the_finished_runs() -> None:
    """Ctrl-C while the main thread waits: queued runs are cancelled and the
    running ones stopped (each would take minutes), so the call returns."""
    configs: list[Any] = ["reference-cylinder"] + [("reference-cylinder", {"plant.mass": 1.0 + i}) for i in range(6)]

    def interrupt_later() -> None:
        # Sent once the first (short) run is done and long ones are running.
        while not done.is_set():
            done.wait(0.05)
        signal.pthread_kill(threading.main_thread().ident or 0, signal.SIGINT)

    done = threading.Event()
    original = pneu.sim._run_one

    def run_one(scenario: str, overrides: Any, duration: Any, signals: bool, stop: Any = None) -> Any:
        if overrides is None:
            r = original(scenario, overrides, 0.01, signals, stop)
            done.set()
            return r
        return original(scenario, overrides, 5000.0, signals, stop)

    pneu.sim._run_one = run_one  # type: ignore[assignment]
    t = threading.Thread(target=interrupt_later)
    t.start()
    try:
        with pytest.raises(KeyboardInterrupt) as info:
            pneu.sweep(configs, progress=False, max_workers=2)
    finally:
        pneu.sim._run_one = original  # type: ignore[assignment]
        t.join()
    results = info.value.sweep_results  # type: ignore[attr-defined]
    assert len(results) == len(configs)
    assert results[0] is not None and results[0].ticks == 10
    assert all(r is None for r in results[1:])


# -- 6. Controller from scenario text: control_rate_hz --------------------------


@pytest.mark.parametrize("rate", ["0.0", "-5.0", "nan", "inf"])
def test_controller_from_text_refuses_a_bad_control_rate(rate: str) -> None:
    text = pneu.scenario_toml("reference-cylinder").replace("control_rate_hz = 1000.0", f"control_rate_hz = {rate}")
    assert f"control_rate_hz = {rate}" in text
    with pytest.raises(pneu.ConfigError) as info:
        pneu.Controller(text)
    assert info.value.key == "rk4.control_rate_hz"
    with pytest.raises(pneu.ConfigError) as info:
        pneu.simulate(text, duration=0.01)
    assert info.value.key == "rk4.control_rate_hz"


# -- 7. damaged logs ---------------------------------------------------------------


@pytest.fixture(scope="module")
def small_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[bytes, pneu.McapLog]:
    pytest.importorskip("mcap")
    path = tmp_path_factory.mktemp("log") / "run.mcap"
    pneu.simulate("reference-cylinder", duration=0.005, out=path)
    return path.read_bytes(), pneu.read_mcap(path)


def same_log(a: pneu.McapLog, b: pneu.McapLog) -> bool:
    return (
        a.message_counts == b.message_counts
        and set(a.signals) == set(b.signals)
        and all(np.array_equal(a[k], b[k], equal_nan=True) for k in a.signals)
        and a.events == b.events
        and a.metadata == b.metadata
    )


def test_read_mcap_refuses_a_log_cut_at_any_offset(tmp_path: Path, small_log: tuple[bytes, pneu.McapLog]) -> None:
    data, _ = small_log
    path = tmp_path / "cut.mcap"
    for n in range(len(data)):
        path.write_bytes(data[:n])
        with pytest.raises(pneu.LogError):
            pneu.read_mcap(path)


def test_read_mcap_refuses_flipped_bytes_or_reads_the_whole_log(
    tmp_path: Path, small_log: tuple[bytes, pneu.McapLog]
) -> None:
    data, whole = small_log
    rng = random.Random(20260421)
    path = tmp_path / "flipped.mcap"
    refused = 0
    for _ in range(400):
        b = bytearray(data)
        for _ in range(rng.choice([1, 1, 1, 2, 8])):
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
        path.write_bytes(bytes(b))
        try:
            log = pneu.read_mcap(path)
        except pneu.LogError:
            refused += 1
        else:
            # A flip the checks cannot see (in bytes no CRC covers that
            # nothing reads) must leave the whole log as written.
            assert same_log(log, whole)
    assert refused >= 380


def test_plot_command_reports_a_damaged_log(tmp_path: Path, small_log: tuple[bytes, pneu.McapLog]) -> None:
    pytest.importorskip("matplotlib")
    data, _ = small_log
    for i, bad in enumerate([data[:5], data[: len(data) // 2], b"\x89MCAP0\r\n" + bytes(100)]):
        path = tmp_path / f"bad{i}.mcap"
        path.write_bytes(bad)
        p = subprocess.run(
            [sys.executable, "-m", "pneu", "plot", str(path), "-o", str(tmp_path / "f.png")],
            capture_output=True, text=True, timeout=300,
        )
        assert p.returncode == 2, p.stderr
        assert "Traceback" not in p.stderr and str(path) in p.stderr
    assert not (tmp_path / "f.png").exists()


# -- 8. bools, complex numbers and numeric strings are refused -------------------


def test_bools_complex_and_numeric_strings_are_refused() -> None:
    law = pneu.Iso6358(conductance=1e-8, b=0.3)
    for bad in (True, np.True_, 1 + 0j, np.complex128(300 + 1j), "300", None):
        with pytest.raises(TypeError, match="`temp`"):
            law.mass_flow(6e5, 1e5, temp=bad)
    for bad in ([True, False], [0.5 + 1j], ["0.5"], np.array([1, 0], dtype=bool), [1.0, None]):
        with pytest.raises(TypeError, match="`p_up`"):
            law.mass_flow(bad, 1e5)
    for bad in (True, 1j, "1e-8"):
        with pytest.raises(TypeError, match="`conductance`"):
            pneu.Iso6358(conductance=bad, b=0.3)
    with pytest.raises(pneu.ConfigError) as info:
        pneu.simulate("reference-cylinder", {"plant.mass": np.True_}, duration=0.01)
    assert info.value.key == "plant.mass"
    with pytest.raises(TypeError, match="plant.mass"):
        pneu.simulate("reference-cylinder", {"plant.mass": 1.5 + 0j}, duration=0.01)
    with pytest.raises(TypeError, match="plant.mass"):
        pneu.simulate("reference-cylinder", {"plant.mass": np.complex64(1.5)}, duration=0.01)
    c = pneu.SyncPairController()
    with pytest.raises(TypeError, match=r"`measurements\[0\]`"):
        c.update([True] + [0.0] * 9, [0.0] * 4)
    with pytest.raises(TypeError, match="`period`"):
        pneu.SyncPairController(period=True)  # type: ignore[arg-type]
    # numpy real scalars and 0-d arrays are numbers, as the rules say.
    assert law.mass_flow(np.float32(6e5), 1e5, temp=np.int64(300)) == law.mass_flow(6e5, 1e5, temp=300.0)
    with pytest.raises(pneu.ConfigError) as info:  # a longdouble is a float (it once recursed without end)
        pneu.simulate("reference-cylinder", {"seed": np.longdouble(1e300)}, duration=0.01)
    assert info.value.key == "seed"
    r = pneu.simulate("reference-cylinder", {"plant.mass": np.array(2.0)}, duration=0.05, signals=False)
    assert r.metrics == pneu.simulate("reference-cylinder", {"plant.mass": 2.0}, duration=0.05, signals=False).metrics


# -- 9. finite input never gives NaN or an infinity -------------------------------


def test_overflow_from_finite_input_is_an_error_and_leaves_the_state() -> None:
    m = pneu.Mpi.table2()
    m.forward([10.0, 40.0])
    state = m.state.copy()
    with pytest.raises(ValueError, match=r"`x` at index 1"):
        m.forward([20.0, 1e308])
    assert np.array_equal(m.state, state)
    with pytest.raises(ValueError, match="`z`"):
        m.inverse([-1e308])
    law = pneu.Iso6358(conductance=1e-8, b=0.3)
    with pytest.raises(ValueError, match="p_up=1.7e308"):
        law.mass_flow([6e5, 1.7e308], 1e5)
    with pytest.raises(ValueError, match="overflows"):
        pneu.ProportionalValve.mpye_5_1_8_hf().flows(8.0, 1.7e308, 1e5, 3e5, 3e5)
    u = np.tile(np.linspace(0.0, 1.0, 11), 2)
    ps = np.repeat([2e5, 3e5], 11)
    valve = pneu.PwmValve.from_l_per_s_bar(0.57, 0.03, 0.35, laminar_ratio=0.995)
    q = np.concatenate([valve.charge_flow(u[:11], p, 1.013e5) for p in (2e5, 3e5)])
    with pytest.raises(pneu.FitError) as info:
        pneu.fit_pwm_valve(u, ps, 1.013e5, q * 1e300, sets=ps)
    assert info.value.kind == "not_finite" and "mass_flow" in str(info.value)
    # NaN in gives NaN out, as documented (not an error).
    assert np.isnan(law.mass_flow(float("nan"), 1e5))


# -- 10. every error names the argument ----------------------------------------------


def test_errors_name_the_argument() -> None:
    law = pneu.Iso6358(conductance=1e-8, b=0.3)
    with pytest.raises(TypeError, match="`temp`"):
        law.mass_flow(6e5, 1e5, temp="x")
    with pytest.raises(ValueError, match="`temp` is too large"):
        law.mass_flow(6e5, 1e5, temp=10**400)
    x = 32.0 + 30.0 * np.sin(np.linspace(0.0, 40.0, 400))
    true = pneu.Mpi.table2()
    try:
        pneu.Mpi.fit(x, true.forward(x), true.r_h, true.d, lower=0.0, rounds=2)
    except pneu.FitError as e:
        assert e.kind == "not_invertible" and "`lower`" in str(e)
    with pytest.raises(ValueError, match="`p0`"):
        pneu.Rls([0.0, 0.0], [-1.0, -1.0], [1.0, 1.0], p0=1e308)
    with pytest.raises(TypeError, match="`configs`"):
        pneu.sweep("reference-cylinder", progress=False)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="`units`"):
        pneu.Mpi.table2(units=3)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="`scenario`"):
        pneu.Controller(3)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="`overrides`"):
        pneu.Controller("sync-step", [1, 2])  # type: ignore[arg-type]


def test_a_failing_sweep_entry_is_named_and_the_other_results_kept() -> None:
    configs: list[Any] = [
        ("reference-cylinder", {"plant.mass": 1.0}),
        ("reference-cylinder", {"plant.mass": -1.0}),
        ("reference-cylinder", {"plant.mass": 2.0}),
    ]
    with pytest.raises(pneu.ConfigError) as info:
        pneu.sweep(configs, duration=0.05, progress=False, max_workers=1)
    e = info.value
    assert e.key == "plant.mass"
    assert e.sweep_index == 1 and e.sweep_config == configs[1]  # type: ignore[attr-defined]
    results = e.sweep_results  # type: ignore[attr-defined]
    assert len(results) == 3 and results[1] is None
    assert results[0] is not None and results[0].ticks == 50
    if sys.version_info >= (3, 11):
        assert any("configs[1]" in n for n in e.__notes__)
    got = pneu.sweep(configs, duration=0.05, progress=False, return_exceptions=True)
    assert isinstance(got[1], pneu.ConfigError)
    assert [r.ticks for r in got if isinstance(r, pneu.SimResult)] == [50, 50]


def test_overlapping_calls_on_one_object_say_so() -> None:
    """A second thread calling a GIL-releasing method of an object that a
    first thread is running gets a RuntimeError saying the object is in use
    (pyo3's own message was "Already borrowed"); the first call completes."""
    m = pneu.Mpi.table2()
    x = 40.0 + 30.0 * np.sin(np.linspace(0.0, 200.0, 4_000_000))
    out: list[Any] = []
    a = threading.Thread(target=lambda: out.append(m.forward(x)))
    errors: list[RuntimeError] = []
    a.start()
    while a.is_alive():
        try:
            m.forward([1.0])
        except RuntimeError as e:
            errors.append(e)
    a.join()
    assert out and out[0].shape == x.shape and np.all(np.isfinite(out[0]))
    assert errors, "the second thread never overlapped the first"
    assert all("in use by another thread" in str(e) and "`Mpi`" in str(e) for e in errors)
