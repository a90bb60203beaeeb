"""``cnc servo-sim``: the simulated servo drives as their own process on any python-can bus.

Prints every state change and, at exit (idle timeout or Ctrl-C), each drive's final position.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

from cnc.commands import add_machine_argument, machine as load_machine
from cnc.commands.stream import add_bus_arguments
from cnc.errors import EXIT_BUS, EXIT_FAULT, EXIT_INPUT, EXIT_OK, EXIT_USAGE, BusUnavailable

HELP = "run simulated CiA 402 servo drives on a CAN bus; print state changes and final positions"
DESCRIPTION = ("Run simulated CiA 402 servo drives on a CAN bus, as their own process, for 'cnc stream "
               "--no-servo' to drive. Prints every state change and, at exit (--timeout or Ctrl-C), each "
               "drive's final position.")
EXITS = (EXIT_OK, EXIT_INPUT, EXIT_USAGE, EXIT_FAULT, EXIT_BUS)
EXIT_NOTES = {EXIT_OK: "ended (idle timeout or Ctrl-C) with no drive in FAULT",
              EXIT_FAULT: "a drive ended in FAULT", EXIT_INPUT: "bad machine file"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_bus_arguments(parser)
    parser.add_argument("--axes", default=None, metavar="AXES",
                        help="axes to simulate, e.g. X,Y,Z, or X,Y,Z,A,B,C,U,V,W for any program (default: X,Y,Z)")
    add_machine_argument(parser, "machine configuration TOML: [bus], [servo], axes, start position "
                                 "(default: built-in)")
    parser.add_argument("--fd", action="store_true", help="expect CAN FD setpoint frames")
    parser.add_argument("--timeout", type=float, default=None, metavar="S",
                        help="exit after S seconds without any frame (default: run until Ctrl-C)")


def run(args: argparse.Namespace) -> int:
    import can
    from cnc.bus import Fault, ServoNode, State
    from cnc.bus.config import bus_axes, machine_axes
    from cnc.config import axis_unit
    from cnc.commands.stream import open_bus

    machine = load_machine(args.machine)
    if args.fd:
        machine = dataclasses.replace(machine, extra={**machine.extra,
                                                      "bus": {**machine.extra.get("bus", {}), "fd": True}})
    axes = tuple(a.strip().upper() for a in args.axes.split(",")) if args.axes else None
    every = machine_axes(machine)
    bad = [a for a in axes or () if a not in every]
    if bad or (axes is not None and len(set(axes)) != len(axes)):
        print(f"cnc servo-sim: error: --axes must be distinct machine axes {','.join(every)}, "
              f"got {args.axes!r}", file=sys.stderr)
        return 2
    if args.timeout is not None and not args.timeout > 0:
        print("cnc servo-sim: error: --timeout must be positive", file=sys.stderr)
        return 2

    def event(axis: str, drive, old: State, old_fault: Fault) -> None:
        fault = f" ({drive.fault.name}, last seq {drive.last_seq})" if drive.state is State.FAULT else ""
        print(f"{axis} node {drive.node_id}: {old.name} -> {drive.state.name}{fault}", flush=True)

    bus = open_bus(args.interface, args.channel, None, args.fd)
    try:
        node = ServoNode(bus, machine, axes, on_event=event)
        names = ", ".join(f"{a} (node {d.node_id})" for a, d in node.drives.items())
        print(f"servo-sim: drives {names} on {args.interface}:{args.channel}", flush=True)
        try:
            node.run(idle_timeout=args.timeout)
        except KeyboardInterrupt:
            pass
        except can.CanError as exc:
            raise BusUnavailable(f"the CAN bus failed: {exc}", file=f"{args.interface}:{args.channel}") from None
    finally:
        bus.shutdown()
    faulted = False
    counts, _ = bus_axes(machine, tuple(node.drives))
    for (a, d), c in zip(node.drives.items(), counts):
        mm = d.actual / c
        unit = axis_unit(a)
        faulted |= d.state is State.FAULT
        print(f"{a} node {d.node_id}: final position {d.actual} counts ({mm:.4f} {unit}), following error "
              f"{d.following_error}, state {d.state.name}, fault {d.fault.name}, periods {d.periods}", flush=True)
    return EXIT_FAULT if faulted else EXIT_OK
