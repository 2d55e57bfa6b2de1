"""Shared fixtures of the pneu test suite (run against the installed wheel)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest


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
