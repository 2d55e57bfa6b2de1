"""`python -m pneu plot run.mcap -o figure.png` and SimResult.plot."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pneu


def check_png(path: Path) -> None:
    import matplotlib.image

    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(data) > 20_000, len(data)
    img = matplotlib.image.imread(str(path))
    assert img.shape[0] > 500 and img.shape[1] > 500
    # Not a blank canvas: many distinct colours (lines, text, legends).
    assert len(np.unique(img.reshape(-1, img.shape[-1]), axis=0)) > 50


@pytest.mark.parametrize("scenario", ["sync-step", "vertical-poly", "reference-cylinder"])
def test_plot_command_renders_the_figure(tmp_path: Path, scenario: str) -> None:
    log = tmp_path / "run.mcap"
    pneu.simulate(scenario, duration=0.3, out=log, signals=False)
    fig = tmp_path / "figure.png"
    p = subprocess.run(
        [sys.executable, "-m", "pneu", "plot", str(log), "-o", str(fig)],
        capture_output=True, text=True, timeout=300,
    )
    assert p.returncode == 0, p.stderr
    check_png(fig)


def test_plot_command_bad_input(tmp_path: Path) -> None:
    p = subprocess.run(
        [sys.executable, "-m", "pneu", "plot", str(tmp_path / "missing.mcap"), "-o", str(tmp_path / "f.png")],
        capture_output=True, text=True, timeout=300,
    )
    assert p.returncode == 2 and "missing.mcap" in p.stderr
    assert not (tmp_path / "f.png").exists()


def test_figure_panels_hold_the_signals() -> None:
    r = pneu.simulate("sync-step", duration=0.5)
    fig = r.plot()
    titles = [ax.get_title() for ax in fig.axes]
    assert titles == ["tracking", "tracking error", "pressures", "inputs"]
    track = fig.axes[0]
    # Both cylinders and their references, in mm.
    assert len(track.get_lines()) == 4
    (x1,) = [ln for ln in track.get_lines() if ln.get_label() == "cyl1_x"]
    np.testing.assert_allclose(np.asarray(x1.get_ydata()), 1e3 * r.signals["plant.cyl1_x"])
    assert pneu.plot.tracking_pairs(r.signals) == [
        ("reference.x_ref", "plant.cyl1_x"),
        ("reference.x_ref", "plant.cyl2_x"),
    ]
    # Errors: one per cylinder and the synchronisation error.
    assert [ln.get_label() for ln in fig.axes[1].get_lines()] == [
        "e_cyl1_x [mm]", "e_cyl2_x [mm]", "cyl1_x - cyl2_x [mm]"
    ]
    assert len(fig.axes[3].get_lines()) == sum(
        1 for k in r.signals if k.startswith("command.") and not k.endswith("_applied")
    )


def test_soft_rotary_case_plot(tmp_path: Path) -> None:
    r = pneu.simulate("soft-rotary", duration=0.2)
    r.plot("b2.variable", path=tmp_path / "b2.png")
    check_png(tmp_path / "b2.png")
