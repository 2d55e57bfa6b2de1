"""pneu.calibrate: known parameters recovered from recordings that pneu-sim
made with a perturbed plant and another noise seed, the twin validated on a
second, different recording; a trade-off that the diagnostics name instead
of a confident wrong value; a joint fit that pins what neither recording
pins alone; open-loop replay through pneu.simulate; bad recordings refused
with named errors and nothing written.

Tolerances: a fitted value must lie within 4 standard errors of the truth
(the Gauss-Newton standard error of a fit to white noise: 4 sigma fails by
chance with probability 6e-5 per parameter) and within the stated percentage
(what the issue's target asks of the vertical cylinder, 3 %). Validation: the
RMS misfit of the calibrated twin on the held-out recording, in units of the
recording's own noise level, stays under a stated factor (1 = pure noise;
in closed loop, for the position, a factor of the misfit of the true plant
itself, whose loop reacts to another noise realisation).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pneu

COULOMB = tuple(f"plant.friction.coulomb_levels[{i}][1]" for i in range(3))
NOMINAL_COULOMB = (28.0, 24.0, 27.0)
#: The Coulomb factor must keep the levels below the static ones (35 / 24 N).
COULOMB_BOUNDS = {"coulomb": (0.5, 1.45)}


def vertical_truth(mass: float, coulomb: float, conductance: float, seed: int, **extra: float) -> dict[str, float]:
    o: dict[str, float] = {"plant.mass": mass, "plant.valve.conductance_l_per_s_bar": conductance, "seed": seed}
    o.update({k: v * coulomb for k, v in zip(COULOMB, NOMINAL_COULOMB)})
    o.update(extra)
    return o


def within(result: pneu.CalibrationResult, truth: dict[str, float], percent: float, stderr: bool = True) -> None:
    for name, true in truth.items():
        got, se = result.params[name], result.stderr[name]
        if stderr:
            assert abs(got - true) <= 4 * se, (name, got, true, se)
        assert abs(got - true) <= percent / 100 * abs(true), (name, got, true, se)


@pytest.fixture(scope="module")
def vertical_recordings(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """Two recordings of the perturbed vertical cylinder (mass +40 %, Coulomb
    x1.2, conductance -20 %, encoder and pressure noise, seed 17): the
    scenario's 3 s move, and a different one (to 0.25 m in 1.5 s, 2 s long,
    seed 23) held out."""
    d = tmp_path_factory.mktemp("vertical")
    fit, held = d / "move.mcap", d / "other.mcap"
    pneu.simulate("vertical-poly", vertical_truth(3.5, 1.2, 0.288, 17), out=fit, signals=False)
    other = vertical_truth(3.5, 1.2, 0.288, 23, **{"reference.end": 0.25, "reference.duration_s": 1.5})
    pneu.simulate("vertical-poly", other, duration=2.0, out=held, signals=False)
    return fit, held


def test_vertical_poly_recovers_mass_coulomb_and_conductance(vertical_recordings: tuple[Path, Path]) -> None:
    fit, held = vertical_recordings
    truth = {"plant.mass": 3.5, "coulomb": 1.2, "plant.valve.conductance_l_per_s_bar": 0.288}
    params = ["plant.mass", pneu.Param("coulomb", COULOMB), "plant.valve.conductance_l_per_s_bar"]
    r = pneu.calibrate("vertical-poly", fit, params, bounds=COULOMB_BOUNDS, validation=held, progress=False)
    assert r.experiments[0].mode == "open", "a recording with its commands is replayed open loop"
    within(r, truth, 3.0)
    assert r.identifiable, r.report()
    # The twin on the held-out move, replayed: within 1.5 noise levels per signal.
    for sig, rms in r.validation["other"].items():
        assert rms < 1.5, (sig, rms, r.report())
    # The calibrated scenario is a valid scenario with the fitted values.
    toml = r.to_toml()
    assert pneu.simulate(toml, duration=0.01).ticks == 10
    assert f"mass = {r.params['plant.mass']!r}" in toml


def test_vertical_poly_closed_loop_within_three_percent(vertical_recordings: tuple[Path, Path]) -> None:
    """Closed loop (the recording's own controller and reference on the
    nominal plant): within the issue's 3 %, but not within its standard
    errors, which assume a white misfit (module doc of pneu.calibrate)."""
    fit, held = vertical_recordings
    truth = {"plant.mass": 3.5, "coulomb": 1.2, "plant.valve.conductance_l_per_s_bar": 0.288}
    params = ["plant.mass", pneu.Param("coulomb", COULOMB), "plant.valve.conductance_l_per_s_bar"]
    r = pneu.calibrate("vertical-poly", fit, params, bounds=COULOMB_BOUNDS, mode="closed", validation=held, progress=False)
    assert r.experiments[0].mode == "closed"
    within(r, truth, 3.0, stderr=False)
    # Pressures within 2 noise levels. The position: a closed loop reacts
    # to its own encoder noise, so even the true plant run with the twin's
    # noise seed misses the recorded x by several noise levels (the floor,
    # measured here); the twin stays within 4 times that floor.
    val = r.validation["other"]
    assert val["p_a"] < 2.0 and val["p_b"] < 2.0, r.report()
    other = vertical_truth(3.5, 1.2, 0.288, 2, **{"reference.end": 0.25, "reference.duration_s": 1.5})
    exact = pneu.simulate("vertical-poly", other, duration=2.0)
    x_rec = pneu.read_recording(held).column("measurement.x")
    floor = np.sqrt(np.mean((exact.signals["plant.x"] - x_rec) ** 2)) / r.validation_experiments[0].scales["x"]
    assert 1.0 < floor and val["x"] < 4 * floor, (floor, r.report())


#: Flat friction, static = Coulomb = 26 N over the stroke: no stiction peak
#: and no position dependence that would tell friction from a load.
FLAT_FRICTION = {
    "plant.friction.static_levels": [[0.0, 26.0], [0.25, 26.0], [0.5, 26.0]],
    "plant.friction.coulomb_levels": [[0.0, 26.0], [0.25, 26.0], [0.5, 26.0]],
}
FRICTION = pneu.Param(
    "friction", tuple(f"plant.friction.{t}_levels[{i}][1]" for t in ("static", "coulomb") for i in range(3))
)


def test_a_trade_off_is_named_and_a_joint_fit_pins_it(tmp_path: Path) -> None:
    """Friction and a constant load both oppose an upward move: a recording
    of one pins only their sum. A downward move pins their difference; the
    two together pin both."""
    up, down = tmp_path / "up.mcap", tmp_path / "down.mcap"
    truth = {**FLAT_FRICTION, "plant.friction.static_levels": [[x, 26.0 * 1.2] for x in (0.0, 0.25, 0.5)],
             "plant.friction.coulomb_levels": [[x, 26.0 * 1.2] for x in (0.0, 0.25, 0.5)], "plant.load": 4.0, "seed": 5}
    pneu.simulate("vertical-poly", truth, duration=1.5, out=up, signals=False)
    down_moves = {"plant.initial.x": 0.3, "reference.start": 0.3, "reference.end": 0.1}
    pneu.simulate("vertical-poly", {**truth, **down_moves, "seed": 6}, duration=1.5, out=down, signals=False)
    nominal = pneu._pneu._resolve_scenario("vertical-poly", {**FLAT_FRICTION, "duration_s": 1.5})[0]
    params = [FRICTION, "plant.load"]
    bounds = {"plant.load": (-20.0, 20.0), "friction": (0.5, 2.0)}
    alone = pneu.calibrate(nominal, up, params, bounds=bounds, progress=False)
    assert alone.experiments[0].mode == "open"
    kinds = {d.kind for d in alone.diagnostics if set(d.params) == {"friction", "plant.load"}}
    assert kinds & {"flat", "correlated"}, alone.report()
    assert not alone.identifiable
    # Not a confident wrong value: where the fit lands off the truth, its
    # standard error says so.
    for name, true in (("friction", 1.2), ("plant.load", 4.0)):
        assert abs(alone.params[name] - true) <= 4 * alone.stderr[name], alone.report()
    nominal_down = pneu._pneu._resolve_scenario(nominal, {"plant.initial.x": 0.3})[0]
    joint = pneu.calibrate([nominal, nominal_down], [up, down], params, bounds=bounds, progress=False)
    assert not [d for d in joint.diagnostics if d.kind in ("flat", "correlated")], joint.report()
    assert abs(joint.params["friction"] - 1.2) <= 0.03 * 1.2, joint.report()
    assert abs(joint.params["plant.load"] - 4.0) <= 1.0, joint.report()
    for name in ("friction", "plant.load"):
        assert joint.stderr[name] < alone.stderr[name] / 3, joint.report()


def test_reference_cylinder_open_loop_recovers_mass_and_conductance(tmp_path: Path) -> None:
    """An open-loop test (commands of a recording replayed): a log of the
    replay controller is re-simulated open loop by default."""
    driver = tmp_path / "driver.mcap"
    pneu.simulate("reference-cylinder", duration=0.8, out=driver, signals=False)
    replay = {"controller": {"kind": "replay", "file": str(driver)}}
    rig = tmp_path / "rig.mcap"
    noise = {"sensors.x.noise_std": 2e-6, "sensors.v.noise_std": 1e-3, "seed": 4}
    truth = {"plant.mass": 1.4, "plant.conductance": 0.8e-8, "plant.friction.f_d": 25.0}
    pneu.simulate("reference-cylinder", {**replay, **truth, **noise}, duration=0.8, out=rig, signals=False)
    nominal = pneu._pneu._resolve_scenario("reference-cylinder", {**replay, "duration_s": 0.8})[0]
    # f_d stays below the static level f_s = 30 N.
    bounds = {"plant.friction.f_d": (5.0, 29.0)}
    r = pneu.calibrate(nominal, rig, list(truth), bounds=bounds, signals=["x"], progress=False)
    assert r.experiments[0].mode == "open"
    within(r, truth, 2.0)
    assert r.residuals_noise["rig"]["x"] < 1.3, r.report()


def test_soft_rotary_recovers_the_hysteresis_scale_and_valve_k_c1(tmp_path: Path) -> None:
    """One case of the multi-case soft-rotary scenario (4 s of a1.variable):
    hysteresis weight scale +20 %, valve K_c1 -10 %, another noise seed."""
    nominal = pneu._pneu._resolve_scenario("soft-rotary", {"duration_s": 4.0}, case="a1.variable")[0]
    truth = {"plant.w_h_scale": 1.08 * 1.2, "plant.k_c1_l_per_s_bar": 0.572 * 0.9}
    rec = tmp_path / "soft.mcap"
    pneu.simulate(nominal, {**truth, "seed": 9}, out=rec, signals=False)
    r = pneu.calibrate(nominal, rec, list(truth), signals=["theta", "pressure"], progress=False)
    within(r, truth, 1.0)
    assert r.identifiable, r.report()


def test_sync_step_recovers_a_mass_and_a_conductance_of_the_pair(tmp_path: Path) -> None:
    """The cylinder pair (1.5 s): cylinder 1's mass +40 %, cylinder 2's valve
    conductance -20 %, every measured signal compared."""
    truth = {"plant.cyl1.mass": 2.3 * 1.4, "plant.cyl2.valve.conductance_l_per_s_bar": 2.2 * 0.8}
    rec = tmp_path / "sync.mcap"
    pneu.simulate("sync-step", {**truth, "seed": 9}, duration=1.5, out=rec, signals=False)
    r = pneu.calibrate("sync-step", rec, list(truth), progress=False)
    within(r, truth, 1.0)
    assert r.identifiable, r.report()


def test_replay_through_simulate_reproduces_the_recorded_plant(tmp_path: Path) -> None:
    rec = tmp_path / "rec.mcap"
    a = pneu.simulate("sync-step", duration=0.3, out=rec)
    b = pneu.simulate("sync-step", {"controller": {"kind": "replay", "file": str(rec)}}, duration=0.3)
    for k, v in a.signals.items():
        if k.startswith("plant."):
            np.testing.assert_array_equal(b.signals[k], v, err_msg=k)
    csv = tmp_path / "rec.csv"
    a.to_pandas().to_csv(csv)
    c = pneu.simulate("sync-step", {"controller": {"kind": "replay", "file": str(csv)}}, duration=0.3)
    np.testing.assert_array_equal(c.signals["plant.cyl1_x"], a.signals["plant.cyl1_x"])


def _files(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir())


def test_bad_recordings_are_refused_naming_the_problem(tmp_path: Path) -> None:
    rec = tmp_path / "ref.mcap"
    pneu.simulate("reference-cylinder", duration=0.2, out=rec, signals=False)
    before = _files(tmp_path)
    # A recording of another plant kind.
    with pytest.raises(pneu.RecordingError, match="plant of kind `reference_cylinder`, the scenario's plant is `cylinder`"):
        pneu.calibrate("vertical-poly", rec, ["plant.mass"], progress=False)
    # A missing signal.
    with pytest.raises(pneu.RecordingError, match=r"has no signal `measurement.q`") as e:
        pneu.calibrate("reference-cylinder", rec, ["plant.mass"], signals=["q"], progress=False)
    assert e.value.signal == "measurement.q" and isinstance(e.value, ValueError)
    # A NaN stretch and time going backwards, in CSV.
    t = np.arange(200) * 1e-3
    x = 0.1 + 0 * t
    x[50:60] = np.nan
    bad = tmp_path / "nan.csv"
    bad.write_text("t,measurement.x\n" + "".join(f"{a},{b}\n" for a, b in zip(t, x)))
    with pytest.raises(pneu.RecordingError, match=r"signal `measurement.x`.*from t = 0.05 s \(sample 50\) for 10 samples") as e:
        pneu.calibrate("reference-cylinder", bad, ["plant.mass"], progress=False)
    assert e.value.t_s == 0.05
    back = tmp_path / "back.csv"
    t2 = t.copy()
    t2[100] = 0.01
    back.write_text("t,measurement.x\n" + "".join(f"{a},0.1\n" for a in t2))
    with pytest.raises(pneu.RecordingError, match="does not increase at sample 100"):
        pneu.calibrate("reference-cylinder", back, ["plant.mass"], progress=False)
    # A truncated log.
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(rec.read_bytes()[: rec.stat().st_size // 2])
    with pytest.raises(pneu.RecordingError, match="cut.mcap"):
        pneu.calibrate("reference-cylinder", cut, ["plant.mass"], progress=False)
    assert _files(tmp_path) == sorted(before + ["nan.csv", "back.csv", "cut.mcap"]), "nothing is written"


def test_bad_arguments_are_refused_naming_them(tmp_path: Path) -> None:
    rec = tmp_path / "ref.mcap"
    pneu.simulate("reference-cylinder", {"sensors.x.noise_std": 1e-6}, duration=0.1, out=rec, signals=False)
    call = lambda **kw: pneu.calibrate(**{"scenario": "reference-cylinder", "recording": rec, "params": ["plant.mass"], "progress": False, **kw})     # noqa: E731
    with pytest.raises(pneu.ConfigError, match="plant.mass_kgg") as e:
        call(params=["plant.mass_kgg"])
    assert e.value.key == "plant.mass_kgg"
    with pytest.raises(pneu.ConfigError) as e:
        call(params=["plant.initial.v"])
    assert e.value.key == "plant.initial.v" and "bounds" in str(e.value)
    with pytest.raises(ValueError, match="`loss`"):
        call(loss="l2")
    with pytest.raises(ValueError, match="`mode`"):
        call(mode="half")
    with pytest.raises(ValueError, match=r"`bounds\['plant.mass'\]`"):
        call(bounds={"plant.mass": (2.0, 1.0)})
    with pytest.raises(ValueError, match="not a fitted parameter"):
        call(bounds={"plant.other": (0.0, 1.0)})
    with pytest.raises(ValueError, match="start value"):
        call(x0={"plant.mass": 100.0})
    with pytest.raises(TypeError, match="`params`"):
        call(params="plant.mass")
    with pytest.raises(pneu.ConfigError, match="`signals`") as e:
        call(signals={"nope": "measurement.x"})
    assert e.value.key == "signals"
    with pytest.raises(FileNotFoundError):
        call(recording=tmp_path / "absent.mcap")
    with pytest.raises(pneu.ScenarioNotFound):
        call(scenario="no-such-scenario")


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    bounds=st.one_of(
        st.tuples(st.floats(allow_nan=True, allow_infinity=True), st.floats(allow_nan=True, allow_infinity=True)),
        st.just(("a", "b")),
        st.just((1.0,)),
        st.none(),
    ),
    diff_step=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-3, 0), st.booleans()),
    max_nfev=st.one_of(st.integers(-5, 0), st.floats(allow_nan=True), st.booleans(), st.text(max_size=3)),
)
def test_hostile_options_raise_named_errors_never_run(
    tmp_path: Path, bounds: object, diff_step: object, max_nfev: object
) -> None:
    """Any hostile bound pair, step or evaluation budget is refused with a
    ValueError / TypeError naming the argument, before any simulation."""
    rec = tmp_path / "r.mcap"
    if not rec.exists():
        pneu.simulate("reference-cylinder", {"sensors.x.noise_std": 1e-6}, duration=0.05, out=rec, signals=False)
    kw: dict[str, object] = {"diff_step": diff_step, "max_nfev": max_nfev}
    if bounds is not None:
        kw["bounds"] = {"plant.mass": bounds}
    with pytest.raises((ValueError, TypeError)) as e:
        pneu.calibrate("reference-cylinder", rec, ["plant.mass"], progress=False, **kw)     # type: ignore[arg-type]
    assert any(w in str(e.value) for w in ("diff_step", "max_nfev", "bounds")), e.value


def test_calibrate_command_writes_the_calibrated_scenario(tmp_path: Path) -> None:
    from pneu.__main__ import main

    rec = tmp_path / "rig.mcap"
    pneu.simulate("reference-cylinder", {"plant.mass": 1.2, "sensors.x.noise_std": 1e-6, "seed": 3}, duration=0.5, out=rec, signals=False)
    out = tmp_path / "rig.toml"
    code = main(["calibrate", "reference-cylinder", str(rec), "--param", "plant.mass", "--signal", "x", "-o", str(out), "-q"])
    assert code == 0
    r = pneu.simulate(out, duration=0.01)
    assert r.ticks == 10
    assert main(["calibrate", "reference-cylinder", str(tmp_path / "absent.mcap"), "--param", "plant.mass", "-o", str(tmp_path / "x.toml"), "-q"]) == 2
    assert not (tmp_path / "x.toml").exists()
