"""Smoke test of python/examples with short durations: they run and write
their figures."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run(script: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, str(EXAMPLES / script), *args], capture_output=True, text=True, timeout=900
    )


def test_paper_figures(tmp_path: Path) -> None:
    p = run("paper_figures.py", "--out", str(tmp_path), "--duration", "0.5")
    assert p.returncode == 0, p.stderr
    names = sorted(f.name for f in tmp_path.iterdir())
    assert names == [
        "soft_paper_table1.png",
        "soft_paper_tracking.png",
        "sync_paper_sync_step.png",
        "vert_paper_vertical_poly.png",
    ]
    for f in tmp_path.iterdir():
        assert f.stat().st_size > 20_000, f


def test_monte_carlo(tmp_path: Path) -> None:
    out = tmp_path / "mc.png"
    p = run("monte_carlo.py", "--runs", "8", "--duration", "0.5", "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert out.stat().st_size > 20_000
    assert p.stdout.startswith("8 runs;")


def test_calibrate_rig(tmp_path: Path) -> None:
    out = tmp_path / "calib.png"
    p = run("calibrate_rig.py", "--duration", "1.0", "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert out.stat().st_size > 20_000
    assert "on the twin: a1 =" in p.stdout


def test_volume_study(tmp_path: Path) -> None:
    p = run("volume_study.py", "--quick", "--duration", "1.0", "--out", str(tmp_path))
    assert p.returncode == 0, p.stderr
    names = sorted(f.name for f in tmp_path.iterdir())
    assert names == ["volume_study_pwm_rms.png", "volume_study_rotation_rmse.png"]
    for f in tmp_path.iterdir():
        assert f.stat().st_size > 20_000, f
    # Quick grid: 2 frequencies x 2 ToF rates per ratio table (3 tables),
    # each cell "fused ; tof" over 2 noises; 3 fixed volumes.
    ratio_rows = [line for line in p.stdout.splitlines() if line.startswith("| ") and " Hz | " in line and ";" in line]
    assert len(ratio_rows) == 3 * 2 * 2
    ratios = [float(x) for row in ratio_rows for cell in row.split("|")[3:-1] for x in cell.split(";")]
    assert len(ratios) == 12 * 2 * 2
    assert all(math.isfinite(x) and x > 0 for x in ratios), ratios
    volume_rows = [line for line in p.stdout.splitlines() if line.startswith("| ") and line.split("|")[1].strip()[0].isdigit() and "Hz" not in line]
    assert len(volume_rows) == 3
    rmse = [float(x) for row in volume_rows for x in row.split("|")[2:-1]]
    assert all(math.isfinite(x) and x > 0 for x in rmse), rmse
