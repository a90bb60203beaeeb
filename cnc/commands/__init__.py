"""The ``cnc`` sub-commands (one module each) and what they share: the ``--machine FILE`` option."""

from __future__ import annotations

import argparse
import sys

from cnc.config import Machine, config_warnings, load_machine

MACHINE_HELP = ("machine configuration TOML (default: built-in: 1 ms period, 100 mm/s, 1000 mm/s², "
                "30000 mm/s³, 1 um chord tolerance, 10000 counts/mm)")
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
