"""``cnc audit OUTDIR``: recompute a post's per-axis and path limits from its setpoints.npz alone."""

from __future__ import annotations

import argparse
from pathlib import Path

from cnc.errors import InputError

HELP = ("check a post: per-axis velocity, acceleration, jerk and the path limits at every period, "
        "from OUTDIR/setpoints.npz (exit 3 if any limit is broken)")
BROKEN = 3          # exit status when the audit finds a limit broken (1: bad input, 2: usage)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("outdir", help="output directory of `cnc post` (or a setpoints.npz file)")


def run(args: argparse.Namespace) -> int:
    from cnc.audit import AuditError, audit_npz         # numpy: imported when run, not for --help
    path = Path(args.outdir)
    if not path.exists():
        raise InputError("no such output directory or file", file=str(path), rule="audit input")
    try:
        result = audit_npz(path)
    except AuditError as exc:
        raise InputError(str(exc), file=str(path), rule="audit input") from None
    print("\n".join(result.lines()))
    return 0 if result.held else BROKEN
