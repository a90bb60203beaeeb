"""``cnc regress [DIR ...]``: post every program and compare it with its committed golden."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cnc.commands import METHODS

HELP = "post every program in DIR(s) and compare with the committed <program>.golden.json"


def _jobs(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--jobs must be a positive integer, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"--jobs must be a positive integer, got {text!r}")
    return n


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dirs", nargs="*", type=Path, metavar="DIR",
                        help="directories of programs (*.nc *.ngc *.gcode *.tap); default gcode_samples/")
    parser.add_argument("--update", action="store_true",
                        help="write the goldens of new and changed parts (atomically)")
    parser.add_argument("--method", choices=METHODS, default="exact", help="scheduling method (default exact)")
    parser.add_argument("--jobs", type=_jobs, default=1, metavar="N",
                        help="parts posted in N worker processes (default 1: in this process)")
    parser.add_argument("--cluster", default=None, metavar="ADDRESS",
                        help="post the parts on the dask.distributed cluster at ADDRESS (extra cnc[cluster])")
    parser.add_argument("--stream", action="store_true",
                        help="also stream each part to the simulated drives; require exact final positions")
    parser.add_argument("--allow-refused", action="store_true",
                        help="programs refused as unsupported are not failures")
    parser.add_argument("--machine", type=Path, metavar="FILE",
                        help="machine TOML for every part (default: <stem>.machine.toml beside it, "
                             "else the built-in defaults)")


def run(args: argparse.Namespace) -> int:
    from ..jobs import ClusterUnavailable
    from ..regress import regress
    dirs = args.dirs or [Path("gcode_samples")]
    try:
        outcome = regress(dirs, update=args.update, method=args.method, jobs=args.jobs, stream=args.stream,
                          allow_refused=args.allow_refused, machine_file=args.machine, cluster=args.cluster)
    except ClusterUnavailable as exc:
        print(f"cnc: {exc}", file=sys.stderr)
        return 1
    print(outcome.table)
    if outcome.exit_code:
        print("cnc regress: differences or failures (see above); "
              "run with --update to accept new/changed goldens", file=sys.stderr)
    return outcome.exit_code
