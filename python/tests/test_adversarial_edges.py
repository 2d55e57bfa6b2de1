"""Generated hostile input at the package's edges: override dicts and the
command's ``--set`` inline tables (one merge rule, the same resolved
scenario), hostile values of every type at every key, key paths deep enough
to exhaust a stack, ``sweep``'s ``max_workers``, figures written to a full
device and ``python -m pneu calibrate`` outputs that name an input. The
promise on every input: a clean exception naming the argument or key, or
the correct result; never a crash, a hang or a file lost unseen."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pneu
from pneu import _pneu

SCENARIO = "reference-cylinder"
BASE: dict[str, Any] = tomllib.loads(pneu.scenario_toml(SCENARIO))


def tables(node: dict[str, Any], prefix: str = "") -> list[str]:
    """The dotted paths of every table of ``node`` (``plant``, ``plant.valve``)."""
    out = []
    for k, v in node.items():
        if isinstance(v, dict):
            here = f"{prefix}{k}"
            out.append(here)
            out.extend(tables(v, here + "."))
    return out


def at(path: str) -> dict[str, Any]:
    node: Any = BASE
    for part in path.split("."):
        node = node[part]
    assert isinstance(node, dict)
    return node


TABLES = tables(BASE)


def inline(value: Any) -> str:
    """``value`` as a TOML inline value (tables nested inline)."""
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {inline(v)}" for k, v in value.items()) + " }"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (int, str)):
        return str(value) if isinstance(value, int) else '"' + value + '"'
    if isinstance(value, list):
        return "[" + ", ".join(inline(v) for v in value) + "]"
    raise AssertionError(value)


@st.composite
def table_patches(draw: st.DrawFn) -> tuple[str, dict[str, Any]]:
    """A table of reference-cylinder and a patch of it: some of its numbers
    scaled by 0.9-1.1, some sub-tables patched likewise; a table with
    ``kind`` given whole (every key, so the replacement is valid)."""
    path = draw(st.sampled_from(TABLES))

    def patch(node: dict[str, Any], depth: int) -> dict[str, Any]:
        if "kind" in node and depth > 0 and draw(st.booleans()):
            whole = dict(node)
            numbers = [k for k, v in node.items() if isinstance(v, float)]
            if numbers:
                k = draw(st.sampled_from(numbers))
                whole[k] = node[k] * draw(st.floats(0.9, 1.1))
            return whole
        out: dict[str, Any] = {}
        for k, v in node.items():
            if not draw(st.booleans()):
                continue
            if isinstance(v, float) and v != 0.0:
                out[k] = v * draw(st.floats(0.9, 1.1))
            elif isinstance(v, dict):
                sub = patch(v, depth + 1)
                if sub:
                    out[k] = sub
        return out

    return path, patch(at(path), 1)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(patches=st.lists(table_patches(), min_size=1, max_size=3))
def test_set_inline_tables_and_dict_overrides_resolve_alike(pneu_sim_bin: Path, patches: list[tuple[str, dict[str, Any]]]) -> None:
    """``--set 'TABLE={...}'`` and ``{"TABLE": {...}}`` give the same
    resolved scenario (the log's ``pneu.scenario`` TOML against
    ``_resolve_scenario``): a table merges key by key, one with ``kind``
    replaces, an empty one changes nothing; or both refuse it."""
    overrides: dict[str, Any] = {}
    args = []
    for path, p in patches:
        overrides[path] = p  # a later patch of the same table replaces (dict keys)
    for path, p in overrides.items():
        args += ["--set", f"{path}={inline(p)}"]
    with tempfile.TemporaryDirectory() as d:
        run = subprocess.run(
            [str(pneu_sim_bin), "run", SCENARIO, "--duration", "0.002", "--out", "l.mcap", "--summary", "s.json", *args],
            cwd=d,
            capture_output=True,
            text=True,
            timeout=120,
        )
        try:
            text, _ = _pneu._resolve_scenario(SCENARIO, {**overrides, "duration_s": 0.002})
        except pneu.ConfigError as e:
            assert run.returncode == 2, run.stderr
            assert f"`{e.key}`" in run.stderr, (e.key, run.stderr)
            return
        assert run.returncode == 0, (args, run.stderr)
        logged = pneu.read_mcap(Path(d) / "l.mcap").metadata["pneu.scenario"]["toml"]
    assert tomllib.loads(logged) == tomllib.loads(text)


class Raises:
    """An object whose conversions raise."""

    def __float__(self) -> float:
        raise ZeroDivisionError("__float__")

    def __index__(self) -> int:
        raise ZeroDivisionError("__index__")

    def __len__(self) -> int:
        raise ZeroDivisionError("__len__")


class LyingLength(list[float]):
    def __len__(self) -> int:
        return 10**12


HOSTILE = st.one_of(
    st.sampled_from(
        [
            None, True, 2**64, -(2**70), math.nan, math.inf, -0.0, 5e-324, 1e308, "1.5", b"1", bytearray(b"1"),
            complex(1, 1), {}, {"kind": 1}, {"a": {"b": {}}}, [], [math.nan], [[[]]], Raises(), LyingLength([1.0]),
            np.float16(1.5), np.float32(math.nan), np.int64(2**62), np.uint64(2**64 - 1), np.bool_(True),
            np.array(1.5), np.zeros((2, 2)), np.arange(6.0)[::2], np.array([1, "a"], dtype=object),
            np.array(["x"]), np.datetime64("2020-01-01"), {1: 2}, {"x": Raises()}, range(10**12), frozenset([1]),
        ]
    ),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**80), max_value=2**80),
    st.text(max_size=20),
)


@settings(max_examples=200, deadline=None)
@given(key=st.sampled_from(TABLES + ["duration_s", "seed", "plant.mass", "faults", "faults[0]", "name", "rk4.substeps"]), value=HOSTILE)
def test_hostile_override_values_resolve_or_raise_naming_the_key(key: str, value: Any) -> None:
    """Any value at any key (a table, a leaf, an array entry): the scenario
    resolves with finite numbers where it had them, or a clean error names
    the key; nothing else escapes (no ``SystemError``, ``RuntimeError`` or
    panic)."""
    try:
        _text, config = _pneu._resolve_scenario(SCENARIO, {key: value})
    except pneu.ConfigError as e:
        assert e.key.split(".")[0].split("[")[0] == key.split(".")[0].split("[")[0], (e.key, key)
        return
    except (TypeError, ValueError, OverflowError) as e:
        assert f"`{key}" in str(e) or key in str(e), (key, str(e))
        return
    except ZeroDivisionError:
        return  # the value's own conversion raised, passed through unchanged
    assert config["duration_s"] > 0 and math.isfinite(config["duration_s"])


@settings(max_examples=30, deadline=None)
@given(parts=st.integers(min_value=65, max_value=60_000), nested=st.booleans())
def test_deep_key_paths_are_config_errors_not_crashes(parts: int, nested: bool) -> None:
    """A key path of more than 64 parts (dotted, or through nested dicts),
    which once overflowed the stack (a segfault), is a ``ConfigError``
    naming the key."""
    if nested:
        value: Any = 1.0
        for _ in range(min(parts, 31)):
            value = {"a": value}
        key = "plant" + ".a" * max(parts - 31, 40)
    else:
        key, value = "plant" + ".a" * parts, 1.0
    with pytest.raises(pneu.ConfigError, match="more than 64 dotted parts") as e:
        _pneu._resolve_scenario(SCENARIO, {key: value})
    assert e.value.key.startswith("plant.a.a")


@settings(max_examples=60, deadline=None)
@given(
    workers=st.one_of(
        st.sampled_from([0, -1, math.nan, math.inf, 1.5, True, "2", np.float64(2.0), -5]),
        st.floats(allow_nan=True),
        st.integers(min_value=-(2**70), max_value=0),
    )
)
def test_sweep_refuses_max_workers_that_are_not_a_positive_int(workers: Any) -> None:
    """``max_workers`` that is not an int of at least 1 (NaN once started
    no thread and waited forever; 0 was taken as unset) raises naming it;
    a valid one runs."""
    with pytest.raises((TypeError, ValueError), match="max_workers"):
        pneu.sweep([SCENARIO], duration=0.002, progress=False, max_workers=workers)


def test_sweep_takes_max_workers_only_without_an_executor() -> None:
    from concurrent.futures import ThreadPoolExecutor

    one: Any = np.int64(1)
    (r,) = pneu.sweep([SCENARIO], duration=0.002, progress=False, max_workers=one)
    assert r.ticks == 2
    with ThreadPoolExecutor(1) as pool, pytest.raises(ValueError, match="max_workers"):
        pneu.sweep([SCENARIO], duration=0.002, progress=False, executor=pool, max_workers=2)


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("rec")
    pneu.simulate(SCENARIO, duration=0.05, out=d / "r.mcap", progress=False)
    return d / "r.mcap"


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_a_figure_on_a_full_device_is_an_error(recording: Path) -> None:
    """``plot_log`` to ``/dev/full`` raises ``OSError`` (matplotlib's own
    ``savefig`` returned as if written); ``python -m pneu plot`` exits 2."""
    pytest.importorskip("matplotlib")
    with pytest.raises(OSError):
        pneu.plot_log(recording, "/dev/full")
    run = subprocess.run(
        [sys.executable, "-m", "pneu", "plot", str(recording), "-o", "/dev/full"],
        capture_output=True, text=True, timeout=300, env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert run.returncode == 2 and "No space left" in run.stderr, run.stderr


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(spelling=st.sampled_from(["same", "dot", "parent", "symlink", "hardlink", "plot"]))
def test_calibrate_outputs_never_overwrite_an_input(recording: Path, spelling: str) -> None:
    """``python -m pneu calibrate ... -o X`` (or ``--plot X``) where X names
    the recording (however spelt: ``./``, ``sub/..``, a symbolic or hard
    link) exits 2 before fitting and leaves the recording byte for byte."""
    before = recording.read_bytes()
    d = recording.parent
    (d / "sub").mkdir(exist_ok=True)
    name = {"same": "r.mcap", "dot": "./r.mcap", "parent": "sub/../r.mcap", "plot": "c.toml"}.get(spelling, f"{spelling}.mcap")
    if spelling in ("symlink", "hardlink") and not (d / name).exists():
        (os.symlink if spelling == "symlink" else os.link)(recording, d / name)
    args = ["-o", name] if spelling != "plot" else ["-o", "c.toml", "--plot", "r.mcap"]
    run = subprocess.run(
        [sys.executable, "-m", "pneu", "calibrate", SCENARIO, "r.mcap", "--param", "plant.mass", "-q", *args],
        cwd=d, capture_output=True, text=True, timeout=300,
    )
    assert run.returncode == 2 and "is the same file as" in run.stderr, run.stderr
    assert recording.read_bytes() == before
    assert not (d / "c.toml").exists()


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.floats(0.0, 1.0), flips=st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(1, 255)), max_size=3))
def test_a_damaged_recording_to_replay_is_refused_or_replays_unchanged(recording: Path, cut: float, flips: list[tuple[float, int]]) -> None:
    """A recording cut or with bytes flipped (a chunk size field among them,
    which once aborted the interpreter allocating 3.7e18 bytes), replayed
    through ``simulate``: ``ConfigError`` naming ``controller.file``, or the
    run the intact recording gives."""
    data = bytearray(recording.read_bytes())
    for at_, x in flips:
        data[int((len(data) - 1) * at_)] ^= x
    if cut < 0.999:
        del data[int(len(data) * cut):]
    with tempfile.TemporaryDirectory() as d:
        bad = Path(d) / "bad.mcap"
        bad.write_bytes(bytes(data))
        replay = {"controller": {"kind": "replay", "file": str(bad)}}
        try:
            r = pneu.simulate(SCENARIO, replay, duration=0.05, progress=False)
        except pneu.ConfigError as e:
            assert e.key == "controller.file", e
            return
    intact = pneu.simulate(SCENARIO, {"controller": {"kind": "replay", "file": str(recording)}}, duration=0.05, progress=False)
    assert r.summary()["final_state"] == intact.summary()["final_state"]
