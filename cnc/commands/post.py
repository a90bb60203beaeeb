"""``cnc post PROGRAM [PROGRAM ...]``: the programs' exact per-period setpoints, report and plots.

One program goes to OUTDIR (default ``<program>.post/``); several go to one directory each, named
``<program>.post``, under the directory given with ``-o`` (default: beside each program). ``--jobs N``
posts them in N worker processes, ``--cluster ADDRESS`` on a dask.distributed cluster (``cnc.jobs``).
A program that fails is reported in one line and the others still post; the exit status is then 1.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from cnc.commands import (METHODS, NO_MOTION, add_machine_argument, add_tool_table_argument, machine as load_machine,
                          positive_int)
from cnc.errors import EXIT_INPUT, InputError, one_line

HELP = "plan and interpolate programs: setpoints.npz, report.json (+ csv, plots) in OUTDIR"
DESCRIPTION = (
    "Plan and interpolate G-code programs into exact per-period setpoints: OUTDIR/setpoints.npz, "
    "report.json (figures and warnings), and with --csv / --plot setpoints.csv, profile.png, path.png. "
    "OUTDIR is written whole or not at all (a temporary sibling renamed at the end). An existing OUTDIR "
    "is replaced only if it holds nothing but a previous cnc post output (marked by its .cnc-post file); "
    "any other directory only with --force. A file, '.', '/', the home directory and the directories "
    "above the current one are never replaced. A program without motion is posted with a warning. "
    "Several programs are posted one after the other, or N at a time with --jobs N (worker processes) "
    "or --cluster ADDRESS (a dask.distributed cluster); each goes to OUTDIR/PROGRAM.post, a failure is "
    "one line and the others still post.")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("programs", nargs="+", metavar="PROGRAM", help="G-code program(s) (.nc, .ngc, ...)")
    parser.add_argument("-o", "--outdir", metavar="OUTDIR", default=None,
                        help="output directory (default: PROGRAM.post/ beside the program); with several "
                             "programs the directory that receives one PROGRAM.post/ for each")
    parser.add_argument("--force", action="store_true",
                        help="replace OUTDIR even if it is not a previous cnc post output")
    add_machine_argument(parser)
    add_tool_table_argument(parser)
    parser.add_argument("--method", default="exact", choices=METHODS, metavar="METHOD",
                        help="scheduler: exact (default), he2023, du2015, naive")
    parser.add_argument("--plot", action="store_true", help="also write profile.png and path.png (matplotlib)")
    parser.add_argument("--csv", action="store_true", help="also write setpoints.csv (k, t, s, axes in mm)")
    parser.add_argument("--lenient", action="store_true", help="unknown M codes become warnings")
    parser.add_argument("--jobs", type=positive_int, default=1, metavar="N",
                        help="programs posted at the same time, in N worker processes (default 1: one "
                             "after the other, in this process)")
    parser.add_argument("--cluster", default=None, metavar="ADDRESS",
                        help="post on the dask.distributed cluster at ADDRESS (e.g. tcp://host:8786; "
                             "needs the extra cnc[cluster])")


def outdirs(programs: list[str], outdir: str | None) -> list[Path | None]:
    """Each program's output directory: ``outdir`` for one program; for several, ``outdir/<name>.post``
    (None: ``<program>.post`` beside it). InputError when two programs would share one."""
    if len(programs) == 1:
        return [Path(outdir) if outdir is not None else None]
    dirs = [Path(outdir) / (Path(p).name + ".post") if outdir is not None else None for p in programs]
    seen: dict[str, str] = {}
    for p, d in zip(programs, dirs):
        key = os.path.abspath(d if d is not None else p + ".post")
        if key in seen:
            raise InputError(f"{seen[key]} and {p} would both be written to {key}", file=p,
                             rule="one output directory per program")
        seen[key] = p
    return dirs


def _make_root(root: Path) -> None:
    """Create the directory that receives the programs' output directories (its parent must exist)."""
    try:
        root.mkdir(exist_ok=True)
    except FileExistsError:
        raise InputError("output root is not a directory", file=str(root), rule="output directory") from None
    except OSError as exc:
        raise InputError(f"cannot create the output root: {one_line(exc.strerror or exc)}", file=str(root),
                         rule="output directory") from None


def post(program: str, outdir: Path | None, machine, method: str, plot: bool, csv: bool, lenient: bool,
         force: bool, progress: bool) -> str:
    """Post one program; its summary (and the no-motion warning). Raises InputError for bad input."""
    from cnc.lookahead import PlanError
    from cnc.post import post_program
    try:
        report = post_program(program, outdir, machine, method=method, plot=plot, csv=csv, lenient=lenient,
                              progress=progress, force=force)
    except PlanError as exc:          # not bad input: the planner found no admissible motion (no output)
        raise InputError(f"planning failed: {exc}", file=program) from None
    text = report.summary()
    if report["spans"] == 0 and report["periods"] == 0:
        print(f"cnc: {program}: {NO_MOTION}", file=sys.stderr)
    return text


def post_job(*args) -> tuple[int, str]:
    """``post`` as a job of ``cnc.jobs``: (0, the summary) or (exit status, one ``cnc: ...`` line). A
    module-level function of picklable arguments that never raises for bad input, so a worker's error
    is reported without a traceback."""
    try:
        return 0, post(*args)
    except InputError as exc:
        return exc.exit_code, f"cnc: {exc}"
    except OSError as exc:            # a file that cannot be read or written (permissions, disk full)
        return EXIT_INPUT, f"cnc: {exc.filename or args[0]}: {one_line(exc.strerror or exc)}"


def run(args: argparse.Namespace) -> int:
    machine = load_machine(args.machine, args.tool_table)
    if args.plot:
        from cnc import plots
        try:
            plots.require()
        except plots.PlotUnavailable as exc:
            raise InputError(str(exc), file="--plot") from None
    dirs = outdirs(args.programs, args.outdir)
    if len(dirs) > 1 and args.outdir is not None:
        _make_root(Path(args.outdir))
    jobs = [(p, d, machine, args.method, args.plot, args.csv, args.lenient, args.force, len(dirs) == 1)
            for p, d in zip(args.programs, dirs)]
    if len(jobs) == 1 and not args.cluster:
        print(post(*jobs[0]))
        return 0
    from cnc.jobs import run_jobs
    failed = []
    for i, (code, text) in _results(run_jobs(post_job, jobs, jobs=args.jobs, cluster=args.cluster), args.programs):
        print(text, file=sys.stderr if code else sys.stdout, flush=True)
        if code:
            failed.append(code)
    if failed and len(jobs) > 1:
        print(f"cnc: {len(failed)} of {len(jobs)} programs failed", file=sys.stderr)
    return max(failed, default=0)


def _results(results, programs: list[str]):
    """The jobs' (exit status, text); a worker that died (or a bug) is still one line."""
    for i, r in results:
        if isinstance(r, BaseException):
            r = (EXIT_INPUT, f"cnc: {programs[i]}: {type(r).__name__}: {one_line(r)}")
        yield i, r
