"""The ``cnc`` sub-commands (one module each) and what they share: the ``--machine FILE`` option.

A command module imports the pipeline inside ``run``: building the argument parser (``cnc --help``,
``cnc post --help``) imports every command module, and it stays light (no numpy, no scipy).
"""

from __future__ import annotations

import argparse
import sys

from cnc.config import Machine, config_warnings, load_machine

MACHINE_HELP = ("machine configuration TOML (default: built-in: 1 ms period, 100 mm/s, 1000 mm/s², "
                "30000 mm/s³, 1 um chord tolerance, 10000 counts/mm)")
#: The schedulers (``cnc.plan.schedule.METHODS``), named here without importing the planner.
METHODS = ("exact", "he2023", "du2015", "naive")
NO_MOTION = "warning: the program has no motion (no move or dwell: empty, or only comments and settings)"


def add_machine_argument(parser: argparse.ArgumentParser, help: str = MACHINE_HELP) -> None:
    """``--machine FILE``, the same in every command."""
    parser.add_argument("--machine", metavar="FILE", default=None, help=help)


def machine(path: str | None) -> Machine:
    """The machine of ``--machine`` (InputError naming the file); its warnings printed to stderr."""
    m = load_machine(path)
    for text in config_warnings(m):
        print(f"cnc: {m.source}: warning: {text}", file=sys.stderr)
    return m


def positive_int(text: str) -> int:
    """argparse ``type`` for a count such as ``--jobs N``: a whole number >= 1."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}")
    return n
