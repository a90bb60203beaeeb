"""``cnc regress [DIR ...]``: post every program and compare it with its committed golden."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cnc.commands import METHODS, add_tool_table_argument, machine as load_machine, positive_int
from cnc.errors import EXIT_INPUT, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE

HELP = "post every program in DIR(s) and compare with the committed <program>.golden.json"
DESCRIPTION = ("Post every program (*.nc *.ngc *.gcode *.tap) in each DIR and compare its figures and "
               "setpoint digest with the committed PROGRAM.golden.json beside it; nothing is written "
               "unless --update. --jobs N posts N parts at a time in worker processes, --cluster ADDRESS on a "
               "dask.distributed cluster.")
EXITS = (EXIT_OK, EXIT_INPUT, EXIT_USAGE, EXIT_INTERRUPTED)
EXIT_NOTES = {EXIT_OK: "every part as its golden (or accepted with --update)",
              EXIT_INPUT: "a part differs from its golden, failed or was refused; or a bad DIR, --machine or --cluster"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dirs", nargs="*", type=Path, metavar="DIR",
                        help="directories of programs (*.nc *.ngc *.gcode *.tap); default gcode_samples/")
    parser.add_argument("--update", action="store_true",
                        help="write the goldens of new and changed parts (atomically)")
    parser.add_argument("--method", choices=METHODS, default="exact", metavar="METHOD",
                        help="scheduler: exact (default), he2023, du2015, naive")
    parser.add_argument("--jobs", type=positive_int, default=1, metavar="N",
                        help="parts posted in N worker processes (default 1: in this process)")
    parser.add_argument("--cluster", default=None, metavar="ADDRESS",
                        help="post the parts on the dask.distributed cluster at ADDRESS (extra cnc[cluster])")
    parser.add_argument("--stream", action="store_true",
                        help="also stream each part to the simulated drives; require exact final positions")
    parser.add_argument("--allow-refused", action="store_true",
                        help="programs refused as unsupported are not failures")
    add_tool_table_argument(parser)
    parser.add_argument("--machine", metavar="FILE",
                        help="machine TOML for every part (default: <stem>.machine.toml beside it, "
                             "else the built-in defaults)")


def run(args: argparse.Namespace) -> int:
    from ..regress import regress
    if args.machine is not None or args.tool_table is not None:
        load_machine(args.machine, args.tool_table)     # a bad file is one error, not a failure of every part
    dirs = args.dirs or [Path("gcode_samples")]
    outcome = regress(dirs, update=args.update, method=args.method, jobs=args.jobs, stream=args.stream,
                      allow_refused=args.allow_refused,
                      machine_file=Path(args.machine) if args.machine is not None else None,
                      tool_table=Path(args.tool_table) if args.tool_table is not None else None,
                      cluster=args.cluster)
    print(outcome.table)
    if outcome.exit_code:
        print("cnc regress: differences or failures (see above); "
              "run with --update to accept new/changed goldens", file=sys.stderr)
    return outcome.exit_code
