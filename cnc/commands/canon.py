"""``cnc canon PROGRAM``: the program's canonical machining calls, as LinuxCNC's ``rs274 -g`` prints them."""

from __future__ import annotations

import argparse
from pathlib import Path

from cnc.commands import add_machine_argument
from cnc.config import Axes, Machine, load_machine
from cnc.errors import InputError

HELP = "print the canonical machining calls of a program as LinuxCNC's rs274 -g does (program units)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("program", metavar="PROGRAM", help="G-code file (UTF-8)")
    add_machine_argument(parser)
    parser.add_argument("--tool-table", metavar="FILE", help="LinuxCNC tool table (T1 P1 D6.35 Z10 ;comment)")


def canon_lines(program: str | Path, machine=None, tool_table: str | Path | None = None) -> list[str]:
    """The output lines of ``cnc canon`` for ``program`` (InputError if the program is refused).

    Without ``machine`` this is LinuxCNC's stand-alone ``rs274`` without an INI file: no travel
    limits and an inch machine (the tool table and the offset parameters #5211.., #5221.. are in
    inches, whatever G20/G21 the program uses)."""
    from cnc.gcode.canon import Canon                   # the interpreter: imported when run, not for --help
    from cnc.gcode.interpreter import Interpreter
    from cnc.gcode.program import _collect, read_lines
    from cnc.gcode.tooltable import load_tool_table
    name = str(program)
    if Path(program).is_dir():
        raise InputError("cannot read the program: it is a directory", file=name, rule="readable file")
    out: list[str] = []
    table = load_tool_table(tool_table) if tool_table is not None else None
    interp = Interpreter(machine if machine is not None else unlimited(), file=name, canon=Canon(out.append),
                         tool_table=table, user_unit_mm=25.4 if machine is None else 1.0)
    _collect(interp, read_lines(program))
    return out


def unlimited() -> Machine:
    """The default machine without travel limits: LinuxCNC's stand-alone interpreter checks none."""
    inf = float("inf")
    return Machine(axes=Axes(min_mm=(-inf,) * 3, max_mm=(inf,) * 3))


def run(args: argparse.Namespace) -> int:
    machine = load_machine(args.machine) if args.machine else None
    print("\n".join(canon_lines(args.program, machine, args.tool_table)))
    return 0
