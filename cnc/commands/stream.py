"""``cnc stream PROGRAM``: post a program and stream its setpoints over CAN to servo drives, verified to the count.

Order: options and machine file; the whole program read, parsed and cut into spans (nothing is sent yet);
the bus opened and its load checked; then planning, interpolation and streaming run together. A program
that fails the check moves nothing. Exit statuses: see ``EXITS`` and ``cnc stream --help``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import can

from cnc.commands import METHODS, NO_MOTION, add_machine_argument, add_tool_table_argument, machine as load_machine
from cnc.config import Machine
from cnc.errors import (EXIT_BUS, EXIT_FAILED, EXIT_FAULT, EXIT_INPUT, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE,
                        BusUnavailable, InputError)

HELP = "stream a program's per-period increments over CAN to (simulated) servo drives and verify the final counts"
DESCRIPTION = (
    "Stream a program's per-period axis increments over a CAN bus to servo drives (by default simulated "
    "ones in this process) and check that every drive ends exactly at the planned counts.\n\n"
    "Order: (1) the options and the machine file are checked; (2) the whole program is read, parsed and "
    "cut into spans -- nothing is sent yet, so a program with an error anywhere moves nothing; (3) the bus "
    "is opened and its load checked; (4) the drives are enabled, and planning, interpolation and "
    "streaming run together. A program without motion is accepted with a warning and nothing is sent.")
EXITS = (EXIT_OK, EXIT_INPUT, EXIT_USAGE, EXIT_FAULT, EXIT_FAILED, EXIT_BUS, EXIT_INTERRUPTED)
EXIT_NOTES = {EXIT_OK: "every drive reports exactly the planned final counts, no fault",
              EXIT_INPUT: "bad input (program, machine file, --json/--log path), bus overload, increments "
                          "that do not fit their field, no admissible motion; nothing moved"}
LOG_SUFFIXES = (".log", ".asc", ".blf")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("program", metavar="PROGRAM", help="G-code program (.nc, .ngc, ...)")
    add_bus_arguments(parser)
    parser.add_argument("--bitrate", type=int, default=None, metavar="BIT_S",
                        help="bit rate, bit/s (default: [bus] bitrate = 1000000)")
    parser.add_argument("--fd", action="store_true", help="CAN FD setpoint frames (int32 increments)")
    parser.add_argument("--realtime", action="store_true",
                        help="pace one period per Ts against absolute deadlines; report lateness")
    parser.add_argument("--log", default=None, metavar="FILE",
                        help="record the traffic (python-can logger by suffix: .log candump, .asc, .blf)")
    add_machine_argument(parser)
    add_tool_table_argument(parser)
    parser.add_argument("--method", default="exact", choices=METHODS, metavar="METHOD",
                        help="scheduler of cnc post: exact (default), he2023, du2015, naive")
    parser.add_argument("--lenient", action="store_true", help="unknown M codes become warnings")
    parser.add_argument("--no-servo", action="store_true",
                        help="do not start the in-process simulated drives (cnc servo-sim or real drives)")
    parser.add_argument("--inject", default=None, metavar="SPEC",
                        help="fault injection per setpoint frame: drop=P,corrupt=P,duplicate=P,delay=P[,seed=N]")
    parser.add_argument("--json", default=None, metavar="FILE",
                        help="where to write the figures (default: stream.json beside PROGRAM)")


def add_bus_arguments(parser: argparse.ArgumentParser) -> None:
    """``--interface NAME`` and ``--channel CHANNEL`` (shared with ``cnc servo-sim``)."""
    parser.add_argument("--interface", default="virtual", metavar="NAME",
                        help="python-can interface: virtual (default), socketcan, remote, ...")
    parser.add_argument("--channel", default="vcan0", metavar="CHANNEL",
                        help="python-can channel, e.g. vcan0 or ws://127.0.0.1:PORT/ (default: vcan0)")


def _usage(parser_prog: str, msg: str) -> int:
    print(f"{parser_prog}: error: {msg}", file=sys.stderr)
    return 2


def _machine(args: argparse.Namespace) -> Machine:
    machine = load_machine(args.machine, args.tool_table)
    bus = dict(machine.extra.get("bus", {}))
    if args.bitrate is not None:
        bus["bitrate"] = args.bitrate
    if args.fd:
        bus["fd"] = True
    return dataclasses.replace(machine, extra={**machine.extra, "bus": bus})


def open_bus(interface: str, channel: str, bitrate: int | None, fd: bool) -> can.BusABC:
    """``can.Bus`` with the interface and channel unchanged (bitrate only for hardware interfaces)."""
    import can          # here, not at the top: every `cnc` command builds this module's argument parser
    kwargs: dict[str, Any] = {"interface": interface, "channel": channel}
    if fd:
        kwargs["fd"] = True
    if bitrate is not None and interface not in ("virtual", "remote", "socketcan"):
        kwargs["bitrate"] = bitrate
    try:
        return can.Bus(**kwargs)
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        raise BusUnavailable(f"cannot open the CAN bus: {_bus_reason(interface, exc)}",
                             file=f"{interface}:{channel}") from None


def _bus_reason(interface: str, exc: BaseException) -> str:
    """Why ``can.Bus`` failed, in words (with the likely cause where the error alone does not say it)."""
    text = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
    if isinstance(exc, OSError) and exc.errno == 97 and interface == "socketcan":   # EAFNOSUPPORT
        return f"{text}: this kernel has no SocketCAN (use --interface virtual)"
    if isinstance(exc, ConnectionRefusedError):
        return f"{text}: no server listens at this address"
    return text


def check_output_file(path: str | None, option: str, keep: tuple[str | None, ...] = (),
                      replaces=lambda p: True) -> None:
    """InputError unless ``path`` (of ``option``) can be written: its directory exists, it is neither a
    directory nor one of the ``keep`` files (the program, the machine file), and an existing file is one
    that ``replaces(path)`` accepts."""
    if path is None:
        return
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{option}: is a directory, not a file", file=path)
    if not p.parent.is_dir():
        raise InputError(f"{option}: directory {p.parent} does not exist", file=path)
    if not os.access(p.parent, os.W_OK):
        raise InputError(f"{option}: directory {p.parent} is not writable", file=path)
    if any(k is not None and p.resolve() == Path(k).resolve() for k in keep):
        raise InputError(f"{option}: is an input of this command, never overwritten", file=path)
    if p.exists() and not replaces(p):
        raise InputError(f"{option}: the file exists and is not the figures of a cnc stream; choose "
                         "another --json FILE", file=path)


def is_stream_json(path: Path) -> bool:
    """True if ``path`` holds the figures a ``cnc stream`` wrote (so it may be replaced)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(data, dict) and {"drives", "bus_load", "program"} <= set(data)


def check_whole(program: str, machine: Machine, lenient: bool) -> int:
    """Read, parse and cut the whole program, keeping nothing (InputError at the first bad line): the
    number of items that move or wait (0: no motion)."""
    from cnc.gcode import Diagnostics, iter_items, read_lines
    from cnc.geometry import Stop
    from cnc.post import check_program
    from cnc.spans import iter_spans
    check_program(program)
    moving = 0

    def counted(items):
        nonlocal moving
        for it in items:
            moving += not isinstance(it, Stop)
            yield it
    items = iter_items(read_lines(program), machine, file=program, lenient=lenient, diagnostics=Diagnostics())
    for _ in iter_spans(counted(items), machine, []):
        pass
    return moving


def _usage_error(args: argparse.Namespace) -> str | None:
    """What is wrong with the option values (None: nothing), as argparse would say it."""
    from cnc.bus import Injection
    from cnc.bus.config import RANGES as BUS_RANGES
    from cnc.config import range_text
    if args.inject is not None:
        try:
            Injection.parse(args.inject)
        except ValueError as exc:
            return str(exc)
    if args.log is not None and Path(args.log).suffix.lower() not in LOG_SUFFIXES:
        return f"--log FILE must end in {', '.join(LOG_SUFFIXES)}, got {args.log!r}"
    lo, hi, unit = BUS_RANGES["bus"]["bitrate"]
    if args.bitrate is not None and not lo <= args.bitrate <= hi:
        return f"--bitrate must lie in {range_text(lo, hi, unit)}, got {args.bitrate}"
    return None


def run(args: argparse.Namespace) -> int:
    from cnc.bus.config import bus_config, servo_config

    problem = _usage_error(args)
    if problem is not None:
        return _usage("cnc stream", problem)
    machine = _machine(args)
    bus_config(machine)
    servo_config(machine)                      # every setting checked before a bus is opened
    out = Path(args.json) if args.json else Path(args.program).parent / "stream.json"
    check_output_file(args.log, "--log", (args.program, args.machine))
    check_output_file(str(out), "--json", (args.program, args.machine), is_stream_json)
    if not check_whole(args.program, machine, args.lenient):       # before anything is sent
        print(f"cnc: {args.program}: {NO_MOTION}; nothing streamed", file=sys.stderr)
        return EXIT_OK
    result, in_process = _stream(args, machine)
    data = result.to_dict()
    data.update(program=str(args.program), interface=args.interface, channel=args.channel,
                in_process_servo=in_process, log=args.log)
    _write_json(out, data)
    print(summary(result, args))
    print(f"figures: {out}")
    if result.ok:
        return 0
    return EXIT_FAULT if result.first_fault is not None else EXIT_FAILED


def _stream(args: argparse.Namespace, machine: Machine) -> tuple[Any, bool]:
    """Open the bus (and the in-process drives), check its load, stream: (StreamResult, drives in process).
    Every bus is shut down on the way out; errors become one-line ``InputError``/``BusUnavailable``."""
    import can
    from cnc.bus import BusLoadError, BusLoadWarning, Controller, FieldOverflow, Injection, ServoNode, StreamError
    from cnc.bus.config import bus_config
    from cnc.lookahead import PlanError
    from cnc.post import iter_setpoints

    injection = Injection.parse(args.inject) if args.inject is not None else None
    header, chunks = iter_setpoints(args.program, machine, method=args.method, lenient=args.lenient)
    axes = tuple(header.axes)                   # X, Y, Z and the extra axes the program moves
    bcfg = bus_config(machine, axes)
    where = f"--bitrate {args.bitrate}" if args.bitrate is not None else machine.source
    bus = open_bus(args.interface, args.channel, bcfg.bitrate, bcfg.fd)
    node = None
    try:
        if not args.no_servo:
            node = ServoNode(open_bus(args.interface, args.channel, bcfg.bitrate, bcfg.fd), machine,
                             posted=axes).start(
                bcfg.realtime_priority if args.realtime else 0)
        controller = Controller(bus, machine, realtime=args.realtime, injection=injection, log_file=args.log,
                                axes=axes)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", BusLoadWarning)
            try:
                controller.preflight(header)            # before any frame: the machine cannot be streamed
            except BusLoadError as exc:
                raise InputError(str(exc), file=where, rule="bus load") from None
            except (FieldOverflow, StreamError) as exc:
                raise InputError(str(exc), file=machine.source, rule="setpoint field width") from None
            try:
                result = controller.stream(header, chunks)
            except FieldOverflow as exc:                # a period of this program does not fit
                raise InputError(str(exc), file=args.program, rule="setpoint field width") from None
            except PlanError as exc:
                raise InputError(f"planning failed: {exc}", file=args.program) from None
            except can.CanError as exc:                 # the drives were shut down as far as the bus allowed
                raise BusUnavailable(f"the CAN bus failed while streaming: {exc}",
                                     file=f"{args.interface}:{args.channel}") from None
        for text in dict.fromkeys(str(w.message) for w in caught):
            print(f"cnc: {where}: warning: {text}", file=sys.stderr)
    finally:
        if node is not None:
            node.stop()
            node.bus.shutdown()
        bus.shutdown()
    return result, node is not None


def _write_json(path: Path, data: dict[str, Any]) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        tmp.write_text(json.dumps(data, indent=2) + "\n")
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise InputError(f"--json: cannot write: {exc.strerror or exc}", file=str(path)) from None


def summary(result: Any, args: argparse.Namespace) -> str:
    """Human-readable figures of a StreamResult."""
    load = result.bus_load
    t = result.timing
    lines = [
        f"stream: {args.program} -> {args.interface}:{args.channel}"
        + ("" if args.no_servo else " (in-process drives)"),
        f"bus: {load['frames_per_period']:.3g} frames, {load['bits_per_period']:.1f} bits per "
        f"{load['period_s'] * 1e3:g} ms period at {load['bitrate'] / 1e6:g} Mbit/s: {100 * load['load']:.1f} % load",
        f"periods: {'n/a (not all planned)' if result.program_periods is None else result.program_periods} program + "
        f"{result.settle_periods} settle, {result.periods_sent} sent; frames: "
        f"{result.frames_sent} sent, {result.frames_received} received",
    ]
    if t:
        lines.append(f"timing: {t['elapsed_s']:.3f} s, {t['periods_per_s']:.0f} periods/s"
                     + (" (realtime)" if t["realtime"] else " (flow-controlled)"))
        if "lateness_median_us" in t:
            lines.append(f"lateness: median {t['lateness_median_us']:.0f} us, p99 {t['lateness_p99_us']:.0f} us, "
                         f"max {t['lateness_max_us']:.0f} us; missed periods {t['missed_periods']} "
                         f"(scheduler {t['scheduler']})")
    if result.drives:                           # none when the drives could not be enabled
        lines.append("axis node   planned   reported  f.error  last period  state               fault")
    for d in result.drives:
        planned = "n/a" if d.planned_final is None else d.planned_final
        lines.append(f"{d.axis:<4} {d.node_id:>4} {planned:>9} {d.actual:>10} {d.following_error:>8} "
                     f"{d.last_period:>12}  {d.state:<19} {d.fault}" + ("  exact" if d.exact else ""))
    if result.keep_alives:
        lines.append(f"planner behind: {result.keep_alives} life signs sent to the drives while waiting")
    if result.injected:
        kinds: dict[str, int] = {}
        for _, kind in result.injected:
            kinds[kind] = kinds.get(kind, 0) + 1
        first = result.injected[0]
        lines.append(f"injected: {kinds} (first: {first[1]} at period {first[0]})")
    if result.first_fault is not None:
        f = result.first_fault
        lines.append(f"FAULT: drive {f['axis']} (node {f['node_id']}) {f['name']} (code {f['code']}) after "
                     f"period {f['period']}; streaming stopped at period {f['periods_sent']}")
    if result.error:
        lines.append(f"ERROR: {result.error}")
    lines.append("result: OK, every drive at the planned final counts, no fault" if result.ok
                 else "result: FAILED")
    return "\n".join(lines)
