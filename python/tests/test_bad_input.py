"""Bad input to simulate / scenario_toml: the documented exception, whose
message names the argument or key; no file left behind."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

import pneu


def test_unknown_scenario_is_a_key_error_naming_it() -> None:
    with pytest.raises(pneu.ScenarioNotFound) as info:
        pneu.simulate("sync-stepp")
    assert isinstance(info.value, KeyError)
    assert info.value.name == "sync-stepp"
    assert "sync-stepp" in str(info.value) and "sync-step" in str(info.value)
    with pytest.raises(KeyError):
        pneu.scenario_toml("")


@pytest.mark.parametrize(
    "overrides,key,words",
    [
        ({"plant.mass_kgg": 2.0}, "plant.mass_kgg", "not a known key"),
        ({"plant.mass": "heavy"}, "plant.mass", ""),
        ({"plant.mass": -1.0}, "plant.mass", ""),
        ({"plant.mass": float("nan")}, "plant.mass", "finite"),
        ({"rk4.substeps": 0}, "rk4.substeps", ""),
        ({"rk4.substeps": 2.5}, "rk4.substeps", ""),
        ({"faults[0].end_s": 1.0}, "faults[0]", "index out of range"),
        ({"plant..x": 1.0}, "plant..x", "key path"),
        ({"plant.mass": 2**70}, "plant.mass", "64 bits"),
    ],
    ids=["unknown-key", "wrong-type", "out-of-range", "nan", "zero-substeps", "float-for-int", "bad-index", "bad-path", "big-int"],
)
def test_bad_overrides_raise_config_error_naming_the_key(overrides: dict[str, Any], key: str, words: str) -> None:
    with pytest.raises(pneu.ConfigError) as info:
        pneu.simulate("reference-cylinder", overrides, duration=0.01)
    e = info.value
    assert isinstance(e, ValueError)
    assert e.key == key, (e.key, str(e))
    assert f"`{key}`" in str(e)
    assert words.lower() in str(e).lower()
    assert e.reason and e.kind == "invalid"


def test_bad_duration() -> None:
    for d in (float("nan"), -1.0, 0.0):
        with pytest.raises(pneu.ConfigError) as info:
            pneu.simulate("reference-cylinder", duration=d)
        assert info.value.key == "duration_s"
    with pytest.raises(TypeError, match="duration"):
        pneu.simulate("reference-cylinder", duration="1.0")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="duration"):
        pneu.simulate("reference-cylinder", duration=True)


@pytest.mark.parametrize(
    ("overrides", "duration", "shown"),
    [
        ({"plant.mass": 1e300}, 0.01, "1e300"),
        ({"plant.mass": -1e-300}, 0.01, "-1e-300"),
        (None, 1e-300, "1e-300"),
        ({"plant.mass": 1000.1}, 0.01, "1000.1"),
        ({"plant.mass": float("nan")}, 0.01, "NaN"),
        ({"plant.mass": float("-inf")}, 0.01, "-inf"),
    ],
    ids=["huge", "tiny-negative", "tiny-duration", "plain", "nan", "minus-inf"],
)
def test_error_numbers_are_short_and_read_back(overrides: dict[str, Any] | None, duration: float, shown: str) -> None:
    """The value found is quoted in the shortest text that reads back as the
    same float, not with every digit of its decimal expansion."""
    with pytest.raises(pneu.ConfigError) as info:
        pneu.simulate("reference-cylinder", overrides, duration=duration)
    message = str(info.value)
    assert message.endswith(f"got {shown}"), message
    value = duration if overrides is None else overrides["plant.mass"]
    back = float(shown)
    assert back == value or (back != back and value != value)


def test_array_errors_quote_the_value_short() -> None:
    with pytest.raises(ValueError, match=r"`d` must be finite, got inf at index 1$"):
        pneu.Mpi([0.0], [1.0], [0.0, float("inf")], [1.0, 1.0])


def test_not_toml_is_a_parse_error() -> None:
    with pytest.raises(pneu.ScenarioParseError) as info:
        pneu.simulate("name = \n[[[")
    assert isinstance(info.value, pneu.ConfigError) and info.value.kind == "parse"
    assert "TOML" in str(info.value)


@pytest.mark.parametrize(
    "kwargs,name",
    [
        ({"scenario": 42}, "scenario"),
        ({"scenario": "reference-cylinder", "overrides": [("plant.mass", 1.0)]}, "overrides"),
        ({"scenario": "reference-cylinder", "overrides": {1: 2.0}}, "overrides"),
        ({"scenario": "reference-cylinder", "overrides": {"plant.mass": object()}}, "plant.mass"),
        ({"scenario": "reference-cylinder", "overrides": {"plant.mass": None}}, "plant.mass"),
        ({"scenario": "reference-cylinder", "out": 3}, "out"),
    ],
    ids=["scenario-int", "overrides-list", "key-int", "value-object", "value-none", "out-int"],
)
def test_wrong_argument_types_raise_type_error_naming_it(kwargs: dict[str, Any], name: str) -> None:
    with pytest.raises(TypeError) as info:
        pneu.simulate(**kwargs)
    assert name in str(info.value)


def test_missing_file_and_output_folder_leave_nothing(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        pneu.simulate(tmp_path / "nope.toml")
    with pytest.raises(FileNotFoundError):
        pneu.simulate(str(tmp_path / "nope.toml"))
    out = tmp_path / "missing" / "run.mcap"
    with pytest.raises(pneu.LogError) as info:
        pneu.simulate("reference-cylinder", duration=0.01, out=out)
    assert "does not exist" in str(info.value)
    with pytest.raises(pneu.LogError):
        pneu.simulate("reference-cylinder", duration=0.01, out=tmp_path)
    # A bad key is found before any file is created.
    log = tmp_path / "bad.mcap"
    with pytest.raises(pneu.ConfigError):
        pneu.simulate("reference-cylinder", {"plant.mass": -1.0}, out=log)
    assert list(tmp_path.iterdir()) == []
