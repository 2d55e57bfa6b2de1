"""``python -m pneu``: command-line tools of the Python package.

``python -m pneu plot run.mcap -o figure.png`` renders the paper-style figure
(tracking, tracking error, pressures, inputs) of a simulator log.

``python -m pneu calibrate scenario.toml recording.mcap --param
plant.mass ... -o rig.toml`` fits the scenario's plant to the recording
(``pneu.calibrate``), prints the values, standard errors, diagnostics and
residuals, and writes the calibrated scenario.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence


def _bound(text: str) -> tuple[str, tuple[float, float]]:
    name, sep, rng = text.partition("=")
    lo, sep2, hi = rng.partition(",")
    if not sep or not sep2:
        raise argparse.ArgumentTypeError(f"a bound must read NAME=LOWER,UPPER, got {text!r}")
    try:
        return name, (float(lo), float(hi))
    except ValueError:
        raise argparse.ArgumentTypeError(f"a bound must read NAME=LOWER,UPPER with numbers, got {text!r}") from None


def _plot(args: argparse.Namespace) -> int:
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


def _same_file(a: str, b: str) -> bool:
    """Whether the paths ``a`` and ``b`` name one regular file (links, ``.``
    and ``..`` resolved; hard links by inode)."""
    import os
    import stat

    # Devices (`/dev/null`) may be named more than once.
    if any(os.path.exists(p) and not stat.S_ISREG(os.stat(p).st_mode) for p in (a, b)):
        return False
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _check_outputs(args: argparse.Namespace) -> None:
    """``ValueError`` unless ``-o`` and ``--plot`` are files in existing
    folders, distinct from each other and from every input (the scenario
    file, the recordings): writing one would destroy an input the fit read."""
    from pathlib import Path

    outputs = [("-o", args.out)] + ([("--plot", args.plot)] if args.plot else [])
    inputs = [("the scenario", args.scenario)] + [("the recording", r) for r in args.recording]
    inputs += [("--validate", v) for v in args.validate or []]
    for i, (option, path) in enumerate(outputs):
        p = Path(path)
        if p.is_dir() or not p.parent.is_dir():
            raise ValueError(f"{option} {path}: not a file in an existing folder")
        for role, other in inputs + outputs[:i]:
            if _same_file(path, other):
                raise ValueError(f"{option} {path}: is the same file as {role} {other}")


def _calibrate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from . import PneuError, SimulationError
    from .calibrate import calibrate

    try:
        _check_outputs(args)
        out = Path(args.out)
        r = calibrate(
            args.scenario,
            args.recording,
            params=args.param,
            bounds=dict(args.bound),
            signals=args.signal or None,
            mode=args.mode,
            validation=args.validate or None,
            case=args.case,
            max_nfev=args.max_nfev,
            progress=not args.quiet,
        )
    except (OSError, PneuError, ValueError, TypeError) as e:
        code = 1 if isinstance(e, SimulationError) else 2
        print(f"python -m pneu calibrate: {e}", file=sys.stderr)
        return code
    print(r.report())
    try:
        out.write_text(r.to_toml())
    except OSError as e:
        print(f"python -m pneu calibrate: cannot write -o {out}: {e}", file=sys.stderr)
        return 1
    print(f"calibrated scenario: {out}")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        try:
            r.plot(args.plot)
        except (OSError, ValueError) as e:
            print(f"python -m pneu calibrate: cannot write --plot {args.plot}: {e}", file=sys.stderr)
            return 1
        print(f"figure: {args.plot}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line; returns the exit status (2: bad input)."""
    parser = argparse.ArgumentParser(prog="python -m pneu", description=__doc__.splitlines()[0] if __doc__ else None)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("plot", help="render the figure of an MCAP log")
    p.add_argument("log", help="an MCAP log of pneu-sim run / pneu.simulate(out=...)")
    p.add_argument("-o", "--out", required=True, help="the image to write (.png, .pdf, .svg)")
    p.add_argument("--title", default=None, help="figure title (default: the scenario's name)")
    p.add_argument("--dpi", type=int, default=150)
    c = sub.add_parser("calibrate", help="fit a scenario's plant to recordings (pneu.calibrate)")
    c.add_argument("scenario", help="the nominal scenario: built-in name or TOML file")
    c.add_argument("recording", nargs="+", help="MCAP logs or CSV tables, fitted jointly")
    c.add_argument("--param", action="append", required=True, help="a dotted key to fit (repeatable)")
    c.add_argument("--bound", action="append", type=_bound, default=[], help="NAME=LOWER,UPPER (repeatable)")
    c.add_argument("--signal", action="append", help="a compared plant signal (repeatable; default: the measured ones)")
    c.add_argument("--mode", choices=["auto", "open", "closed"], default="auto")
    c.add_argument("--validate", action="append", help="a held-out recording (repeatable)")
    c.add_argument("--case", default=None, help="the case of a multi-case scenario")
    c.add_argument("--max-nfev", type=int, default=40)
    c.add_argument("-o", "--out", required=True, help="the calibrated scenario TOML to write")
    c.add_argument("--plot", default=None, help="also write the validation figure there")
    c.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    return _plot(args) if args.command == "plot" else _calibrate(args)


if __name__ == "__main__":
    sys.exit(main())
