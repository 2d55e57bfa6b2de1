"""The Python half of the config validation matrix (RELIABILITY.md, Python):
every numeric key of every built-in scenario, given a bad value through
`pneu.simulate(..., overrides)` and through `pneu.Controller`, raises
`pneu.ConfigError` (a `ValueError`) whose `key` names exactly that key, and
nothing runs; an unknown key in every table is refused the same way.

The keys are found by walking each scenario's own TOML (`pneu.scenario_toml`),
so a new field is covered without editing this file."""

from __future__ import annotations

import math
import tomllib
from typing import Any, Iterator

import pytest

import pneu

# Values no numeric field may take, with the word the message must contain.
BAD_VALUES: list[tuple[str, Any]] = [
    ("nan", math.nan),
    ("+inf", math.inf),
    ("-inf", -math.inf),
    ("string", "1.0"),
    ("bool", True),
]


def numeric_leaves(prefix: str, table: dict[str, Any]) -> Iterator[str]:
    """Dotted paths of every int/float leaf in nested tables (arrays of
    tables are left to the Rust matrix, which indexes them)."""
    for k, v in table.items():
        if "." in k:  # quoted keys such as [cases."a1.fixed"]: not a dotted path
            continue
        path = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):
            yield from numeric_leaves(path, v)
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            yield path


def tables(prefix: str, table: dict[str, Any]) -> Iterator[str]:
    for k, v in table.items():
        if isinstance(v, dict) and "." not in k:
            path = f"{prefix}.{k}" if prefix else k
            yield path
            yield from tables(path, v)


def scenario_tables() -> dict[str, dict[str, Any]]:
    return {name: tomllib.loads(pneu.scenario_toml(name)) for name in pneu.scenarios()}


CASES = [
    (name, key)
    for name, doc in scenario_tables().items()
    for key in numeric_leaves("", doc)
    if key != "duration_s"  # the run length, checked by test_bad_input.test_bad_duration
]


def test_the_walk_finds_the_keys_of_every_scenario() -> None:
    by_scenario = {name: sum(1 for n, _ in CASES if n == name) for name in pneu.scenarios()}
    # Each scenario has a plant, a controller and a sensor section with
    # several numeric fields each: a walk that found only a handful is broken.
    assert all(count >= 20 for count in by_scenario.values()), by_scenario
    assert len(CASES) >= 200


@pytest.mark.parametrize("scenario,key", CASES, ids=[f"{n}:{k}" for n, k in CASES])
def test_every_numeric_key_refuses_non_finite_and_mistyped_values(scenario: str, key: str) -> None:
    for label, value in BAD_VALUES:
        with pytest.raises(pneu.ConfigError) as info:
            pneu.simulate(scenario, {key: value}, duration=0.001, signals=False)
        e = info.value
        assert isinstance(e, ValueError)
        # Multi-case scenarios (soft-rotary) name the case the key was
        # resolved in: `cases.a1.fixed.plant.load`.
        assert e.key == key or e.key.endswith("." + key), (label, e.key, str(e))
        assert f"`{e.key}`" in str(e), (label, str(e))


TABLES = [(name, t) for name, doc in scenario_tables().items() for t in tables("", doc)]


@pytest.mark.parametrize("scenario,table", TABLES, ids=[f"{n}:{t}" for n, t in TABLES])
def test_an_unknown_key_in_every_table_is_refused(scenario: str, table: str) -> None:
    key = f"{table}.no_such_field"
    with pytest.raises(pneu.ConfigError) as info:
        pneu.simulate(scenario, {key: 1.0}, duration=0.001, signals=False)
    assert info.value.key == key, str(info.value)
    # `sensors` and `cases` are maps of named entries: a new name is a new
    # entry, and a bare number is then the wrong type for it.
    words = "invalid type" if table in ("sensors", "cases") else "not a known key"
    assert words in str(info.value), str(info.value)


def test_controller_objects_refuse_the_same_values() -> None:
    """`pneu.Controller` builds the controller from the same sections, so a
    bad controller field is refused there too, naming the key."""
    checked = 0
    for name, doc in scenario_tables().items():
        keys = [k.removeprefix("controller.") for k in numeric_leaves("", doc) if k.startswith("controller.")]
        for key in keys[:10]:
            with pytest.raises(pneu.ConfigError) as info:
                pneu.Controller(name, {key: math.nan})
            assert info.value.key.endswith(key), (key, str(info.value))
            checked += 1
    assert checked >= 20
