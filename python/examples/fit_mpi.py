"""Fit the MPI hysteresis model (SOFT, eq. 5-9) to a synthetic measurement.

The "measurement" is the Table II model scaled like the soft-rotary
scenario's true actuator (play weights x 1.08, deadzone weights x 0.97,
thresholds x 1.05) driven by a decaying sine between 0 and 64 kPa, plus
0.3 deg of Gaussian sensor noise. The fit knows only the thresholds of the
nominal Table II model (a user would choose them on a grid) and alternates
the two linear least-squares problems for the weights
(``pneu.fit_mpi``); the fitted model is then inverted to check that it can
serve as the feedforward compensator (inverse(forward(x)) == x).

Run:  python python/examples/fit_mpi.py [--plot out.png] [--no-plot]
A figure is drawn when matplotlib is installed.
"""

from __future__ import annotations

import argparse

import numpy as np

import pneu


def measurement(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, pneu.Mpi]:
    nominal = pneu.Mpi.table2()
    truth = pneu.Mpi(nominal.r_h * 1.05, nominal.w_h * 1.08, nominal.d * 1.05, nominal.w_d * 0.97)
    t = np.linspace(0.0, 1.0, 6000)
    x = 32.0 + 32.0 * (1.0 - 0.85 * t) * np.sin(2 * np.pi * 12.0 * t)  # kPa gauge
    z = truth.forward(x) + 0.3 * rng.normal(size=x.size)  # deg
    return x, z, truth


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plot", default="fit_mpi.png", help="figure file (default fit_mpi.png)")
    ap.add_argument("--no-plot", action="store_true")
    ap.add_argument("--rounds", type=int, default=30)
    args = ap.parse_args()

    rng = np.random.default_rng(2026)
    x, z, truth = measurement(rng)
    nominal = pneu.Mpi.table2()

    model, rmse = pneu.fit_mpi(x, z, nominal.r_h, nominal.d, rounds=args.rounds)
    # A start from the nominal deadzone weights (prior knowledge).
    model_p, rmse_p = pneu.fit_mpi(x, z, nominal.r_h, nominal.d, w_d=nominal.w_d, rounds=args.rounds)
    best, best_rmse = (model, rmse) if rmse <= rmse_p else (model_p, rmse_p)

    z_true = truth.forward(x)
    z_fit = best.forward(x)
    x_back = best.inverse(z_fit)
    print(f"samples: {x.size}, noise 0.3 deg")
    print(f"fit from the identity deadzone : RMSE {rmse:.4f} deg")
    print(f"fit from Table II's w_d        : RMSE {rmse_p:.4f} deg")
    print(f"best model vs noise-free truth : RMS {np.sqrt(np.mean((z_fit - z_true) ** 2)):.4f} deg")
    print(f"inverse(forward(x)) - x        : max {np.max(np.abs(x_back - x)):.2e} kPa")
    print("fitted weights:")
    print("  w_h =", np.array2string(best.w_h, precision=4))
    print("  w_d =", np.array2string(best.w_d, precision=4))

    if args.no_plot:
        return
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no figure")
        return
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    a.plot(x, z, ".", ms=1, color="0.7", label="measurement")
    a.plot(x, z_fit, lw=0.8, label=f"fitted MPI (RMSE {best_rmse:.3f} deg)")
    a.set_xlabel("pressure [kPa gauge]")
    a.set_ylabel("rotation [deg]")
    a.legend(loc="upper left")
    a.set_title("MPI fit (SOFT, eq. 9a)")
    b.plot(z_fit - z_true, lw=0.6)
    b.set_xlabel("sample")
    b.set_ylabel("fit - truth [deg]")
    b.set_title("model error without noise")
    fig.tight_layout()
    fig.savefig(args.plot, dpi=120)
    print("figure:", args.plot)


if __name__ == "__main__":
    main()
