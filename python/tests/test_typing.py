"""The hand-written stub matches the compiled module (mypy stubtest), and
the package type-checks under mypy --strict."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pneu


def test_stubtest_matches_the_extension_module(tmp_path: Path) -> None:
    allow = Path(__file__).with_name("stubtest-allowlist.txt")
    p = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "pneu._pneu", "--concise", "--allowlist", str(allow)],
        capture_output=True, text=True, timeout=600, cwd=tmp_path,
    )
    assert p.returncode == 0, p.stdout + p.stderr


def test_package_passes_mypy_strict(tmp_path: Path) -> None:
    """The installed package (found through site-packages, PEP 561)."""
    assert (Path(pneu.__file__).parent / "py.typed").is_file()
    p = subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "--no-incremental", "-p", "pneu"],
        capture_output=True, text=True, timeout=600, cwd=tmp_path,
    )
    assert p.returncode == 0, p.stdout + p.stderr
