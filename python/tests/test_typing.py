"""The hand-written stub matches the compiled module (mypy stubtest), and
the package type-checks under mypy --strict."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pneu


def test_stubtest_matches_the_extension_module() -> None:
    p = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "pneu._pneu", "--concise"],
        capture_output=True, text=True, timeout=600,
    )
    assert p.returncode == 0, p.stdout + p.stderr


def test_package_passes_mypy_strict() -> None:
    pkg = Path(pneu.__file__).parent
    p = subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "--no-incremental", "-p", "pneu"],
        capture_output=True, text=True, timeout=600, cwd=pkg.parent,
    )
    assert p.returncode == 0, p.stdout + p.stderr
