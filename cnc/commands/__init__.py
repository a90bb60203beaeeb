"""The ``cnc`` sub-commands (one module each) and what they share: the ``--machine FILE`` option.

A command module imports the pipeline inside ``run``: building the argument parser (``cnc --help``,
``cnc post --help``) imports every command module, and it stays light (no numpy, no scipy).
"""

from __future__ import annotations

import argparse
import sys

from cnc.config import Machine, config_warnings, load_machine, with_tool_table

MACHINE_HELP = ("machine configuration TOML (default: built-in: 1 ms period, 100 mm/s, 1000 mm/s², "
                "30000 mm/s³, 1 um chord tolerance, 10000 counts/mm)")
#: The schedulers (``cnc.plan.schedule.METHODS``), named here without importing the planner.
METHODS = ("exact", "he2023", "du2015", "naive")
NO_MOTION = "warning: the program has no motion (no move or dwell: empty, or only comments and settings)"


def add_machine_argument(parser: argparse.ArgumentParser, help: str = MACHINE_HELP) -> None:
    """``--machine FILE``, the same in every command."""
    parser.add_argument("--machine", metavar="FILE", default=None, help=help)


def add_tool_table_argument(parser: argparse.ArgumentParser) -> None:
    """``--tool-table FILE``, the same in every command that reads programs."""
    parser.add_argument("--tool-table", metavar="FILE", default=None,
                        help="LinuxCNC tool table (T1 P1 D6.35 Z10 ;comment), lengths in mm, for G41/G42 D, "
                             "G43 and G10 L1/L10/L11 (default: [program] tool_table of the machine config)")


def machine(path: str | None, tool_table: str | None = None) -> Machine:
    """The machine of ``--machine`` with the ``--tool-table`` file if given (InputError naming a bad
    file; the table is read once here so that a bad one is one error); warnings printed to stderr."""
    m = with_tool_table(load_machine(path), tool_table)
    if m.program.tool_table is not None:
        from cnc.gcode.tooltable import load_tool_table
        load_tool_table(m.program.tool_table)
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
