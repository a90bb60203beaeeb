"""``cnc stream PROGRAM``: post a program and stream its setpoints over CAN to servo drives, verified to the count.

Exit status: 0 every drive reports exactly the planned final counts and no fault; 1 bad input (program, machine
config, bus overload, increments that do not fit); 2 usage error; 3 a drive fault was detected; 4 the stream
failed otherwise (drive not responding, not at the start position, not settled, counts differ).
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

from cnc.commands import METHODS
from cnc.config import Machine, load_machine
from cnc.errors import InputError

HELP = "stream a program's per-period increments over CAN to (simulated) servo drives and verify the final counts"

EXIT_FAULT = 3
EXIT_FAILED = 4
LOG_SUFFIXES = (".log", ".asc", ".blf")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("program", help="G-code program (.nc, .ngc, ...)")
    parser.add_argument("--interface", default="virtual", help="python-can interface (default: virtual)")
    parser.add_argument("--channel", default="vcan0", help="python-can channel (default: vcan0)")
    parser.add_argument("--bitrate", type=int, default=None,
                        help="bit rate, bit/s (default: [bus] bitrate = 1000000)")
    parser.add_argument("--fd", action="store_true", help="CAN FD setpoint frames (int32 increments)")
    parser.add_argument("--realtime", action="store_true",
                        help="pace one period per Ts against absolute deadlines; report lateness")
    parser.add_argument("--log", default=None, metavar="FILE",
                        help="record the traffic (python-can logger by suffix: .log candump, .asc, .blf)")
    parser.add_argument("--machine", default=None, help="machine TOML (default: Table 1 of the seed paper)")
    parser.add_argument("--method", default="exact", choices=METHODS, help="scheduler of cnc post (default: exact)")
    parser.add_argument("--lenient", action="store_true", help="unknown M codes become warnings")
    parser.add_argument("--no-servo", action="store_true",
                        help="do not start the in-process simulated drives (cnc servo-sim or real drives)")
    parser.add_argument("--inject", default=None, metavar="SPEC",
                        help="fault injection per setpoint frame: drop=P,corrupt=P,duplicate=P,delay=P[,seed=N]")
    parser.add_argument("--json", default=None, metavar="FILE",
                        help="where to write the figures (default: stream.json beside PROGRAM)")


def _usage(parser_prog: str, msg: str) -> int:
    print(f"{parser_prog}: error: {msg}", file=sys.stderr)
    return 2


def _machine(args: argparse.Namespace) -> Machine:
    machine = load_machine(args.machine)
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
    return can.Bus(**kwargs)


def run(args: argparse.Namespace) -> int:
    from cnc.bus import BusLoadError, BusLoadWarning, Controller, FieldOverflow, Injection, ServoNode, StreamError
    from cnc.bus.config import bus_config

    prog = "cnc stream"
    injection = None
    if args.inject is not None:
        try:
            injection = Injection.parse(args.inject)
        except ValueError as exc:
            return _usage(prog, str(exc))
    if args.log is not None and Path(args.log).suffix.lower() not in LOG_SUFFIXES:
        return _usage(prog, f"--log FILE must end in {', '.join(LOG_SUFFIXES)}, got {args.log!r}")
    if args.bitrate is not None and args.bitrate <= 0:
        return _usage(prog, "--bitrate must be positive")
    machine = _machine(args)
    bcfg = bus_config(machine)
    from cnc.post import iter_setpoints
    header, chunks = iter_setpoints(args.program, machine, method=args.method, lenient=args.lenient)
    bus = open_bus(args.interface, args.channel, bcfg.bitrate, bcfg.fd)
    node = None
    try:
        if not args.no_servo:
            node = ServoNode(open_bus(args.interface, args.channel, bcfg.bitrate, bcfg.fd), machine).start(
                bcfg.realtime_priority if args.realtime else 0)
        controller = Controller(bus, machine, realtime=args.realtime, injection=injection, log_file=args.log)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", BusLoadWarning)
            try:
                controller.preflight(header)
            except BusLoadError as exc:
                raise InputError(str(exc), file=machine.source, rule="bus load") from None
            except (FieldOverflow, StreamError) as exc:
                raise InputError(str(exc), file=machine.source, rule="setpoint field width") from None
            try:
                result = controller.stream(header, chunks)
            except BusLoadError as exc:
                raise InputError(str(exc), file=machine.source, rule="bus load") from None
            except FieldOverflow as exc:
                raise InputError(str(exc), file=args.program, rule="setpoint field width") from None
        for text in dict.fromkeys(str(w.message) for w in caught):
            print(f"cnc stream: warning: {text}", file=sys.stderr)
    finally:
        if node is not None:
            node.stop()
            node.bus.shutdown()
        bus.shutdown()
    data = result.to_dict()
    data.update(program=str(args.program), interface=args.interface, channel=args.channel,
                in_process_servo=node is not None, log=args.log)
    out = Path(args.json) if args.json else Path(args.program).parent / "stream.json"
    _write_json(out, data)
    print(summary(result, args))
    print(f"figures: {out}")
    if result.ok:
        return 0
    return EXIT_FAULT if result.first_fault is not None else EXIT_FAILED


def _write_json(path: Path, data: dict[str, Any]) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    os.replace(tmp, path)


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
    lines.append("axis node   planned   reported  f.error  last period  state               fault")
    for d in result.drives:
        planned = "n/a" if d.planned_final is None else d.planned_final
        lines.append(f"{d.axis:<4} {d.node_id:>4} {planned:>9} {d.actual:>10} {d.following_error:>8} "
                     f"{d.last_period:>12}  {d.state:<19} {d.fault}" + ("  exact" if d.exact else ""))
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
