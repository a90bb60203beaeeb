"""``cnc`` command line: one sub-command per module in ``cnc.commands``.

Each command module defines ``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``.
Input errors (``InputError``) are printed as ``file:line:col: message`` with exit status 1;
usage errors exit 2 (argparse).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from .errors import InputError

COMMANDS = ("parse", "post", "stream", "servo_sim", "regress", "audit")
FAST_EXIT = ("post",)     # commands after which the ``cnc`` process ends without the interpreter's teardown
_ended: str | None = None   # the command ``main`` last ran


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cnc", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"cnc.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"cnc.commands.{name}":
                continue  # command not built yet
            raise
        p = sub.add_parser(name.replace("_", "-"), help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    global _ended
    args = build_parser().parse_args(argv)
    _ended = args.command
    try:
        return int(args._run(args) or 0)
    except InputError as exc:
        print(f"cnc: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # e.g. `cnc parse x.nc | head`: the reader left; not an error of ours
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print("cnc: interrupted", file=sys.stderr)
        return 130


def run() -> None:
    """The ``cnc`` command (console script, ``python -m cnc``): ``main``, then the exit status.

    After ``cnc post`` the process ends with ``os._exit`` once stdout and stderr are flushed: its files are
    renamed into place and no thread or child process is left, while freeing the interpreter's objects (the
    cut program, the scheduler's caches) would take 35-40 ms more of a 1.4 s post (LHchips4)."""
    rc = main()
    if _ended in FAST_EXIT:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(rc)
    sys.exit(rc)


if __name__ == "__main__":
    run()
