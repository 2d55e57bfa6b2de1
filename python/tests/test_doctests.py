"""The runnable examples in the docstrings of every public module."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import numpy as np
import pytest

import pneu

MODULES = sorted(
    m.name for m in pkgutil.iter_modules(pneu.__path__, "pneu.") if m.name not in ("pneu._pneu", "pneu.__main__")
) + ["pneu"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    module = importlib.import_module(name)
    result = doctest.testmod(module, extraglobs={"pneu": pneu, "np": np}, optionflags=doctest.ELLIPSIS, verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"
    if name in ("pneu.sim", "pneu.logs", "pneu.plot", "pneu"):
        assert result.attempted > 0, name
