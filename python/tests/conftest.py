"""Shared fixtures of the pneu test suite (run against the installed wheel)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

try:
    from hypothesis import HealthCheck, settings
except ImportError:  # pragma: no cover - hypothesis is a test extra
    settings = None  # type: ignore[assignment]

if settings is not None:
    # The profiles of the property-based suite (test_properties.py):
    # "ci" (the default, and what scripts/test.sh runs) is derandomised and
    # bounded, so it is reproducible and takes a few minutes; "long" is for
    # local runs (HYPOTHESIS_PROFILE=long), random and 20x the examples.
    _common = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
    settings.register_profile("ci", max_examples=100, derandomize=True, print_blob=True, **_common)
    settings.register_profile("long", max_examples=800, **_common)
    settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(scope="session")
def pneu_sim_bin() -> Path:
    """The `pneu-sim` command to compare with: $PNEU_SIM_BIN, else the
    release or debug build of this checkout, else `pneu-sim` on PATH."""
    env = os.environ.get("PNEU_SIM_BIN")
    if env:
        return Path(env)
    root = Path(__file__).resolve().parents[2]
    for profile in ("release", "debug"):
        p = root / "target" / profile / "pneu-sim"
        if p.is_file():
            return p
    found = shutil.which("pneu-sim")
    if found is None:
        pytest.fail("no pneu-sim binary: set PNEU_SIM_BIN or run `cargo build --release -p pneu-sim`")
    return Path(found)
