"""``cnc post PROGRAM``: the program's exact per-period setpoints, report and plots in OUTDIR."""

from __future__ import annotations

import argparse
import sys

from cnc.config import load_machine
from cnc.lookahead import PlanError
from cnc.post import METHODS, post_program

HELP = "plan and interpolate a program: setpoints.npz, report.json (+ csv, plots) in OUTDIR"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("program", help="G-code program (.nc, .ngc, ...)")
    parser.add_argument("-o", "--outdir", default=None, help="output directory (default: <program>.post/)")
    parser.add_argument("--machine", default=None, help="machine TOML (default: Table 1 of the seed paper)")
    parser.add_argument("--method", default="exact", choices=METHODS,
                        help="scheduler: exact (default), he2023, du2015, naive")
    parser.add_argument("--plot", action="store_true", help="also write profile.png and path.png (matplotlib)")
    parser.add_argument("--csv", action="store_true", help="also write setpoints.csv (k, t, s, axes in mm)")
    parser.add_argument("--lenient", action="store_true", help="unknown M codes become warnings")
    parser.add_argument("--jobs", type=int, choices=(1, 2), default=None,
                        help="processes: 1 plans and interpolates in one; 2 runs the look-ahead in a second "
                             "one (default: 2 for programs of 64 KiB to 4 MiB on a machine with 2+ cores)")


def run(args: argparse.Namespace) -> int:
    machine = load_machine(args.machine)
    if args.plot:
        from cnc import plots
        try:
            plots.require()
        except plots.PlotUnavailable as exc:
            print(f"cnc: {exc}", file=sys.stderr)
            return 1
    try:
        report = post_program(args.program, args.outdir, machine, method=args.method, plot=args.plot,
                              csv=args.csv, lenient=args.lenient, progress=True,
                              jobs=args.jobs)
    except PlanError as exc:          # not bad input: the planner found no admissible motion (no output)
        print(f"cnc: {args.program}: planning failed: {exc}", file=sys.stderr)
        return 1
    except FileNotFoundError as exc:
        print(f"cnc: {exc.filename}: no such file", file=sys.stderr)
        return 1
    print(report.summary())
    return 0
