"""``cnc post PROGRAM``: the program's exact per-period setpoints, report and plots in OUTDIR."""

from __future__ import annotations

import argparse
import sys

from cnc.commands import NO_MOTION, add_machine_argument, machine as load_machine
from cnc.errors import InputError
from cnc.lookahead import PlanError
from cnc.post import METHODS, post_program

HELP = "plan and interpolate a program: setpoints.npz, report.json (+ csv, plots) in OUTDIR"
DESCRIPTION = (
    "Plan and interpolate a G-code program into exact per-period setpoints: OUTDIR/setpoints.npz, "
    "report.json (figures and warnings), and with --csv / --plot setpoints.csv, profile.png, path.png. "
    "OUTDIR is written whole or not at all (a temporary sibling renamed at the end). An existing OUTDIR "
    "is replaced only if it holds nothing but a previous cnc post output (marked by its .cnc-post file); "
    "any other directory only with --force. A file, '.', '/', the home directory and the directories "
    "above the current one are never replaced. A program without motion is posted with a warning.")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("program", metavar="PROGRAM", help="G-code program (.nc, .ngc, ...)")
    parser.add_argument("-o", "--outdir", metavar="OUTDIR", default=None,
                        help="output directory (default: PROGRAM.post/ beside the program)")
    parser.add_argument("--force", action="store_true",
                        help="replace OUTDIR even if it is not a previous cnc post output")
    add_machine_argument(parser)
    parser.add_argument("--method", default="exact", choices=METHODS, metavar="METHOD",
                        help="scheduler: exact (default), he2023, du2015, naive")
    parser.add_argument("--plot", action="store_true", help="also write profile.png and path.png (matplotlib)")
    parser.add_argument("--csv", action="store_true", help="also write setpoints.csv (k, t, s, axes in mm)")
    parser.add_argument("--lenient", action="store_true", help="unknown M codes become warnings")
    parser.add_argument("--jobs", type=int, choices=(1, 2), default=None, metavar="N",
                        help="processes: 1 plans and interpolates in one; 2 runs the look-ahead in a second "
                             "one (default: 2 for programs of 64 KiB to 4 MiB on a machine with 2+ cores)")


def run(args: argparse.Namespace) -> int:
    machine = load_machine(args.machine)
    if args.plot:
        from cnc import plots
        try:
            plots.require()
        except plots.PlotUnavailable as exc:
            raise InputError(str(exc), file="--plot") from None
    try:
        report = post_program(args.program, args.outdir, machine, method=args.method, plot=args.plot,
                              csv=args.csv, lenient=args.lenient, progress=True,
                              jobs=args.jobs, force=args.force)
    except PlanError as exc:          # not bad input: the planner found no admissible motion (no output)
        raise InputError(f"planning failed: {exc}", file=args.program) from None
    print(report.summary())
    if report["spans"] == 0 and report["periods"] == 0:
        print(f"cnc: {args.program}: {NO_MOTION}", file=sys.stderr)
    return 0
