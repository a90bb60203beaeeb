"""The ``cnc`` command line: one sub-command per module in ``cnc.commands``.

Each command module defines ``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``;
optionally ``DESCRIPTION`` (a paragraph for its ``--help``), ``EXITS`` (the exit statuses it can end with)
and ``EXIT_NOTES`` (its own wording of some of them). A user error (``InputError``) is printed as one line
``cnc: <where>: <what>`` and ends the command with its exit status; usage errors exit 2 with the
sub-command's usage.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import os
import sys

from . import errors
from .errors import InputError, one_line

COMMANDS = ("parse", "post", "stream", "servo_sim", "regress", "audit")
FAST_EXIT = ("post",)     # commands after which the ``cnc`` process ends without the interpreter's teardown
_ended: str | None = None   # the command ``main`` last ran

DESCRIPTION = ("Turn G-code programs into exact, jerk-limited motion: per-period axis setpoints written to "
               "files (post) or streamed over a CAN bus to servo drives (stream).")

EXIT_MEANING = {
    errors.EXIT_OK: "success",
    errors.EXIT_INPUT: "bad input (program, machine file, output path) or no admissible motion; "
                       "nothing is written or moved",
    errors.EXIT_USAGE: "bad command line",
    errors.EXIT_FAULT: "a drive reported a fault",
    errors.EXIT_FAILED: "the stream failed otherwise (drive not responding, not at the start position, "
                        "not settled, final counts differ)",
    errors.EXIT_BUS: "the CAN bus cannot be opened (interface, channel, remote server)",
    errors.EXIT_INTERRUPTED: "interrupted (Ctrl-C)",
}
DEFAULT_EXITS = (errors.EXIT_OK, errors.EXIT_INPUT, errors.EXIT_USAGE, errors.EXIT_INTERRUPTED)


def version() -> str:
    """The installed package's version (package metadata), else the source tree's ``cnc.__version__``."""
    try:
        return importlib.metadata.version("cnc")
    except importlib.metadata.PackageNotFoundError:
        from . import __version__
        return __version__


def exit_epilog(module) -> str:
    """The ``exit status:`` paragraph of a command's ``--help``."""
    notes = {**EXIT_MEANING, **getattr(module, "EXIT_NOTES", {})}
    codes = getattr(module, "EXITS", DEFAULT_EXITS)
    return "exit status:\n" + "\n".join(f"  {c:<3}  {notes[c]}" for c in codes)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cnc", description=DESCRIPTION,
                                     epilog="Run 'cnc COMMAND --help' for a command's options and exit statuses.")
    parser.add_argument("--version", action="version", version=f"cnc {version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    parser.subcommands = {}
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"cnc.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"cnc.commands.{name}":
                continue  # command not built yet
            raise
        p = sub.add_parser(name.replace("_", "-"), help=module.HELP,
                           description=getattr(module, "DESCRIPTION", module.HELP[:1].upper() + module.HELP[1:] + "."),
                           epilog=exit_epilog(module), formatter_class=argparse.RawDescriptionHelpFormatter)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
        parser.subcommands[p.prog.split()[-1]] = p
    return parser


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Parsed arguments; an unrecognized argument is reported with the sub-command's usage (exit 2)."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:
        parser.subcommands[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    return args


def main(argv: list[str] | None = None) -> int:
    global _ended
    args = parse_args(argv)
    _ended = args.command
    try:
        return int(args._run(args) or 0)
    except InputError as exc:
        print(f"cnc: {exc}", file=sys.stderr)
        return exc.exit_code
    except BrokenPipeError:  # e.g. `cnc parse x.nc | head`: the reader left; not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:   # a file the user named cannot be read or written (permissions, disk full)
        if exc.filename is None:
            raise
        print(f"cnc: {exc.filename}: {one_line(exc.strerror or exc)}", file=sys.stderr)
        return errors.EXIT_INPUT
    except KeyboardInterrupt:
        print("cnc: interrupted", file=sys.stderr)
        return errors.EXIT_INTERRUPTED


def run() -> None:
    """The ``cnc`` command (console script, ``python -m cnc``): ``main``, then the exit status.

    After ``cnc post`` the process ends with ``os._exit`` once stdout and stderr are flushed: its files are
    renamed into place and no thread or child process is left, so freeing the interpreter's objects (the
    cut program, the scheduler's caches) would only add time."""
    rc = main()
    if _ended in FAST_EXIT:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(rc)
    sys.exit(rc)


if __name__ == "__main__":
    run()
