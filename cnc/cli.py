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
import os
import sys
import textwrap

from . import errors
from .errors import InputError, one_line

COMMANDS = ("parse", "post", "stream", "servo_sim", "regress", "canon", "audit")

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
    import importlib.metadata        # ~40 ms of imports and a scan of the installed distributions
    try:
        return importlib.metadata.version("cnc")
    except importlib.metadata.PackageNotFoundError:
        from . import __version__
        return __version__


class _VersionAction(argparse.Action):
    """``--version``: prints ``cnc <version>`` and exits; the version is looked up only when asked for."""

    def __init__(self, option_strings: list[str], dest: str = argparse.SUPPRESS, **kwargs) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS,
                         help="show program's version number and exit")

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        print(f"cnc {version()}")
        parser.exit()


def exit_epilog(module) -> str:
    """The ``exit status:`` paragraph of a command's ``--help`` (one code a line, wrapped under its text)."""
    notes = {**EXIT_MEANING, **getattr(module, "EXIT_NOTES", {})}
    codes = getattr(module, "EXITS", DEFAULT_EXITS)
    return "exit status:\n" + "\n".join(
        textwrap.fill(notes[c], 79, initial_indent=f"  {c:<3}  ", subsequent_indent=" " * 7) for c in codes)


class _HelpFormatter(argparse.HelpFormatter):
    """Wraps a description paragraph by paragraph; the exit-status epilog is printed as built."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if text.startswith("exit status:"):
            return text
        return "\n\n".join(textwrap.fill(" ".join(p.split()), width, initial_indent=indent,
                                         subsequent_indent=indent) for p in text.split("\n\n"))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cnc", description=DESCRIPTION,
                                     epilog="Run 'cnc COMMAND --help' for a command's options and exit statuses.")
    parser.add_argument("--version", action=_VersionAction)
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
                           epilog=exit_epilog(module), formatter_class=_HelpFormatter)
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
    args = parse_args(argv)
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
    """The ``cnc`` command (console script, ``python -m cnc``): ``main``, then the exit status."""
    sys.exit(main())


if __name__ == "__main__":
    run()
