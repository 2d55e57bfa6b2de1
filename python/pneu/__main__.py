"""``python -m pneu``: command-line tools of the Python package.

``python -m pneu plot run.mcap -o figure.png`` renders the paper-style figure
(tracking, tracking error, pressures, inputs) of a simulator log.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line; returns the exit status (2: bad input)."""
    parser = argparse.ArgumentParser(prog="python -m pneu", description=__doc__.splitlines()[0] if __doc__ else None)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("plot", help="render the figure of an MCAP log")
    p.add_argument("log", help="an MCAP log of pneu-sim run / pneu.simulate(out=...)")
    p.add_argument("-o", "--out", required=True, help="the image to write (.png, .pdf, .svg)")
    p.add_argument("--title", default=None, help="figure title (default: the scenario's name)")
    p.add_argument("--dpi", type=int, default=150)
    args = parser.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    from . import LogError
    from .plot import plot_log

    try:
        plot_log(args.log, args.out, title=args.title, dpi=args.dpi)
    except (OSError, LogError, ValueError) as e:
        print(f"python -m pneu plot: {e}", file=sys.stderr)
        return 2
    print(f"figure: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
