"""The exception hierarchy: classes, bases, attributes, pickling."""

from __future__ import annotations

import pickle

import pytest

import pneu


def test_hierarchy_bases() -> None:
    assert issubclass(pneu.PneuError, Exception)
    assert issubclass(pneu.ConfigError, pneu.PneuError)
    assert issubclass(pneu.ConfigError, ValueError)
    assert issubclass(pneu.ScenarioParseError, pneu.ConfigError)
    assert issubclass(pneu.ScenarioNotFound, pneu.PneuError)
    assert issubclass(pneu.ScenarioNotFound, KeyError)
    assert issubclass(pneu.SimulationError, RuntimeError)
    assert issubclass(pneu.LogError, OSError)
    assert issubclass(pneu.FitError, RuntimeError)
    # Distinct types for distinct Rust errors.
    types = {pneu.ConfigError, pneu.ScenarioParseError, pneu.ScenarioNotFound,
             pneu.SimulationError, pneu.LogError, pneu.FitError}
    assert len(types) == 6
    for t in types:
        assert t.__module__ == "pneu"
        assert getattr(pneu, t.__name__) is t


def test_scenario_not_found_names_the_scenario_and_pickles() -> None:
    with pytest.raises(pneu.ScenarioNotFound) as info:
        pneu.scenario_toml("no-such-scenario")
    e = info.value
    assert e.name == "no-such-scenario"
    # Shown as written (not quoted like a plain KeyError), listing the names.
    assert str(e).startswith("no built-in scenario `no-such-scenario`")
    for name in pneu.scenarios():
        assert name in str(e)
    back = pickle.loads(pickle.dumps(e))
    assert type(back) is pneu.ScenarioNotFound
    assert str(back) == str(e)
