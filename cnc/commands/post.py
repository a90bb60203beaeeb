"""``cnc post PROGRAM [PROGRAM ...]``: the programs' exact per-period setpoints, report and plots.

One program goes to OUTDIR (default ``<program>.post/``); several go to one directory each, named
``<program>.post``, under the directory given with ``-o`` (default: beside each program). ``--jobs N``
posts them in N worker processes, ``--cluster ADDRESS`` on a dask.distributed cluster (``cnc.jobs``).
A program that fails is reported in one line and the others still post; the exit status is 1 then.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from cnc.commands import METHODS

HELP = "plan and interpolate programs: setpoints.npz, report.json (+ csv, plots) in OUTDIR"


def _positive(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}")
    return n


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("programs", nargs="+", metavar="PROGRAM", help="G-code program(s) (.nc, .ngc, ...)")
    parser.add_argument("-o", "--outdir", default=None,
                        help="output directory (one program; default: <program>.post/), or the directory "
                             "that receives one <program>.post/ per program (several)")
    parser.add_argument("--machine", default=None, help="machine TOML (default: Table 1 of the seed paper)")
    parser.add_argument("--method", default="exact", choices=METHODS,
                        help="scheduler: exact (default), he2023, du2015, naive")
    parser.add_argument("--plot", action="store_true", help="also write profile.png and path.png (matplotlib)")
    parser.add_argument("--csv", action="store_true", help="also write setpoints.csv (k, t, s, axes in mm)")
    parser.add_argument("--lenient", action="store_true", help="unknown M codes become warnings")
    parser.add_argument("--jobs", type=_positive, default=1, metavar="N",
                        help="programs posted at the same time, in N worker processes (default 1: "
                             "one after the other, in this process)")
    parser.add_argument("--cluster", default=None, metavar="ADDRESS",
                        help="post on the dask.distributed cluster at ADDRESS (e.g. tcp://host:8786; "
                             "needs the extra cnc[cluster])")


def outdirs(programs: list[str], outdir: str | None) -> list[Path | None]:
    """Each program's output directory: ``outdir`` for one program; for several, ``outdir/<name>.post``
    (None: ``<program>.post`` beside it). Raises ValueError when two programs would share one."""
    if len(programs) == 1:
        return [Path(outdir) if outdir is not None else None]
    dirs = [Path(outdir) / (Path(p).name + ".post") if outdir is not None else None for p in programs]
    seen: dict[str, str] = {}
    for p, d in zip(programs, dirs):
        key = os.path.abspath(d if d is not None else p + ".post")
        if key in seen:
            raise ValueError(f"{seen[key]} and {p} would both be written to {key}")
        seen[key] = p
    return dirs


def post_one(program: str, outdir: Path | None, machine, method: str, plot: bool, csv: bool,
             lenient: bool, progress: bool) -> tuple[bool, str]:
    """Post one program: (True, the report's summary) or (False, a one-line ``cnc: ...`` error).

    The job of ``cnc.jobs`` (a module-level function of picklable arguments; it never raises for bad
    input, so a worker's error needs no traceback to be reported)."""
    from cnc.errors import InputError
    from cnc.lookahead import PlanError
    from cnc.post import post_program
    try:
        report = post_program(program, outdir, machine, method=method, plot=plot, csv=csv, lenient=lenient,
                              progress=progress)
    except InputError as exc:
        return False, f"cnc: {exc}"
    except PlanError as exc:          # not bad input: the planner found no admissible motion (no output)
        return False, f"cnc: {program}: planning failed: {exc}"
    except FileNotFoundError as exc:
        return False, f"cnc: {exc.filename}: no such file"
    except OSError as exc:
        return False, f"cnc: {exc.filename or program}: {exc.strerror or exc}"
    return True, report.summary()


def run(args: argparse.Namespace) -> int:
    from cnc.config import load_machine
    machine = load_machine(args.machine)
    if args.plot:
        from cnc import plots
        try:
            plots.require()
        except plots.PlotUnavailable as exc:
            print(f"cnc: {exc}", file=sys.stderr)
            return 1
    try:
        dirs = outdirs(args.programs, args.outdir)
    except ValueError as exc:
        print(f"cnc: {exc}", file=sys.stderr)
        return 2
    one = len(args.programs) == 1
    jobs = [(p, d, machine, args.method, args.plot, args.csv, args.lenient, one) for p, d in
            zip(args.programs, dirs)]
    if one and not args.cluster:
        return _print(*post_one(*jobs[0]))
    from cnc.jobs import ClusterUnavailable, run_jobs
    failed = 0
    try:
        for i, result in run_jobs(post_one, jobs, jobs=args.jobs, cluster=args.cluster):
            if isinstance(result, BaseException):     # the worker itself died (or a bug): still one line
                result = (False, f"cnc: {args.programs[i]}: {type(result).__name__}: {result}")
            failed += _print(*result)
    except ClusterUnavailable as exc:
        print(f"cnc: {exc}", file=sys.stderr)
        return 1
    if failed and not one:
        print(f"cnc: {failed} of {len(jobs)} programs failed", file=sys.stderr)
    return 1 if failed else 0


def _print(ok: bool, text: str) -> int:
    """Print a job's summary (stdout) or error line (stderr); 1 for an error."""
    print(text, file=sys.stdout if ok else sys.stderr, flush=True)
    return 0 if ok else 1
