"""From a rig's recording to a calibrated twin, then a controller tuned on it.

1. Record: the "rig" here is pneu-sim itself with a plant that differs from
   the vertical-poly scenario (mass +40 %, Coulomb friction x1.2, valve
   conductance -20 %, its own noise seed); on real hardware this is your
   logger's MCAP file or a CSV with a time column ``t``.
2. Calibrate the nominal scenario's mass, Coulomb level and conductance to
   the recording (closed loop, since the recording comes from a position
   servo), with the diagnostics and the residuals.
3. Validate the twin on a second, different recording (another move).
4. Retune the controller on the twin (a sweep over one gain) and run the
   chosen gains in closed loop on it.

    python python/examples/calibrate_rig.py [--out calibrate_rig.png] [--duration 3.0]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import pneu

COULOMB = tuple(f"plant.friction.coulomb_levels[{i}][1]" for i in range(3))


def rig(extra: dict[str, float]) -> dict[str, float]:
    """The 'real' plant: what the nominal scenario does not know."""
    o = {"plant.mass": 3.5, "plant.valve.conductance_l_per_s_bar": 0.288, "seed": 17}
    o.update({k: v * 1.2 for k, v in zip(COULOMB, (28.0, 24.0, 27.0))})
    o.update(extra)
    return o


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="calibrate_rig.png", help="the validation figure")
    ap.add_argument("--duration", type=float, default=3.0, help="length of the fitted recording (s)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        fit_rec, held_rec = Path(tmp) / "rig_move.mcap", Path(tmp) / "rig_other.mcap"
        # 1. record
        pneu.simulate("vertical-poly", rig({}), duration=args.duration, out=fit_rec, signals=False)
        other = rig({"seed": 23, "reference.end": 0.25, "reference.duration_s": 1.5})
        pneu.simulate("vertical-poly", other, duration=2.0, out=held_rec, signals=False)
        # 2. calibrate, 3. validate
        params = ["plant.mass", pneu.Param("coulomb", COULOMB), "plant.valve.conductance_l_per_s_bar"]
        # The Coulomb factor keeps the levels below the static ones (35 / 24 N).
        result = pneu.calibrate("vertical-poly", fit_rec, params, bounds={"coulomb": (0.5, 1.45)}, validation=held_rec)
    print(result.report())
    result.plot(args.out)
    twin = result.to_toml()
    # 4. tune on the twin: the FSBASMC sliding gain a1, then run it closed loop.
    gains = [20.0, 40.0, 80.0]
    runs = pneu.sweep([(twin, {"controller.law.a1": a}) for a in gains], progress=False)
    best = min(zip(gains, runs), key=lambda g: g[1].metrics["rms_error_m"])
    final = pneu.simulate(twin, {"controller.law.a1": best[0]})
    swept = ", ".join(f"{r.metrics['rms_error_m'] * 1e3:.3f}" for r in runs)
    print(
        f"on the twin: a1 = {best[0]} gives RMS error {final.metrics['rms_error_m'] * 1e3:.3f} mm "
        f"(a1 = {gains}: {swept} mm)"
    )
    print(f"figure: {args.out}")


if __name__ == "__main__":
    main()
