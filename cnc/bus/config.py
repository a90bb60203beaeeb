"""``[bus]`` and ``[servo]`` tables of the machine TOML (passed through in ``Machine.extra``).

Defaults (every key optional; unknown keys and values outside ``RANGES`` are errors)::

    [bus]
    bitrate = 1000000          # bit/s, classic CAN nominal bit rate (also the FD arbitration rate)
    data_bitrate = 2000000     # bit/s, CAN FD data phase (used with --fd)
    fd = false                 # use the 32-byte CAN FD setpoint frame (int32 increments, up to 7 axes)
    node_ids = [1, 2, 3]       # CANopen node id per axis (1..127), axis order of [axes] names, then
                               # (optionally) of [rotary] and [uvw] names; default: 1, 2, 3, then 4, 5, 6
                               # for A, B, C and 7, 8, 9 for U, V, W
    status_every = 8           # drives send STATUS every N periods (and at once on a state change/fault)
    window = 64                # flow control: periods the controller may run ahead of the slowest ack
    ack_timeout_s = 1.0        # s, no feedback for this long -> "drive not responding"
    enable_timeout_s = 2.0     # s, time allowed for the CiA 402 enable sequence
    settle_periods = 2000      # zero-increment periods allowed for the loop to settle at the end
    prefill_periods = 500      # setpoint periods buffered before the drives are enabled
    low_water_periods = 200    # fewer buffered (planner still running): pace at real time
    flow_watchdog_s = 0.5      # s, SYNC watchdog the controller sets when not --realtime (no time base)
    realtime_priority = 10     # --realtime: SCHED_FIFO priority of the streaming (and drive) thread, 0 = off

    [servo]
    natural_frequency_hz = 40.0      # Hz, position loop natural frequency f_n (omega_n = 2 pi f_n)
    damping = 1.0                    # zeta of the second-order loop (1 = critically damped)
    velocity_feedforward = 1.0       # 0..1, fraction of the commanded velocity fed forward
    following_error_limit_mm = 1.0   # mm, |commanded - actual| above this -> FOLLOWING_ERROR fault
    watchdog_periods = 3             # SYNC timeout after this many periods without SYNC (--realtime)
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from ..config import Machine
from ..config import check_range, check_table
from ..config import config_error as _err
from .codec import AXES_PER_FD_FRAME, AXES_PER_FRAME, FERR16_MAX, setpoint_id


@dataclass(frozen=True)
class BusConfig:
    """Bus-side settings (see module docstring for units and defaults)."""

    bitrate: int = 1_000_000
    data_bitrate: int = 2_000_000
    fd: bool = False
    node_ids: tuple[int, ...] = (1, 2, 3)
    status_every: int = 8
    window: int = 64
    ack_timeout_s: float = 1.0
    enable_timeout_s: float = 2.0
    settle_periods: int = 2000
    prefill_periods: int = 500
    low_water_periods: int = 200
    flow_watchdog_s: float = 0.5
    realtime_priority: int = 10


@dataclass(frozen=True)
class ServoConfig:
    """Simulated drive settings (see module docstring for units and defaults)."""

    natural_frequency_hz: float = 40.0
    damping: float = 1.0
    velocity_feedforward: float = 1.0
    following_error_limit_mm: float = 1.0
    watchdog_periods: int = 3


def _number(source: str, where: str, value: Any, kind: type) -> Any:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    if kind is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    if kind is bool:
        ok = isinstance(value, bool)
    if not ok:
        raise _err(source, f"{where} must be {kind.__name__}, got {value!r}")
    return kind(value)


def _table(source: str, name: str, table: Any, cls: type) -> dict[str, Any]:
    check_table(source, name, table, {f.name for f in fields(cls)})
    values: dict[str, Any] = {}
    for key, value in table.items():
        default = getattr(cls(), key)
        where = f"[{name}] {key}"
        if isinstance(default, tuple):
            if not isinstance(value, list) or not value:
                raise _err(source, f"{where} must be a non-empty list, got {value!r}")
            values[key] = tuple(_number(source, where, v, int) for v in value)
        else:
            values[key] = _number(source, where, value, type(default))
    return values


# Valid range (closed) of every number of [bus] and [servo], with the unit shown in the message.
# Bit rates: classic CAN runs 10 kbit/s .. 1 Mbit/s (ISO 11898), the FD data phase up to 8 Mbit/s.
# window <= 127: the 8-bit sequence counter must tell ahead from behind. Timeouts 1 ms .. 60 s.
# realtime_priority: the SCHED_FIFO priorities 1..99 (0 = off). The servo loop is a second-order
# loop of 0.1 Hz .. 1 kHz, damping 0.05 .. 10 (below: it rings for ever; above: it barely moves).
RANGES: dict[str, dict[str, tuple[float, float, str]]] = {
    "bus": {
        "bitrate": (10_000, 1_000_000, "bit/s"),
        "data_bitrate": (10_000, 8_000_000, "bit/s"),
        "node_ids": (1, 127, ""),
        "status_every": (1, 63, "periods"),
        "window": (2, 127, "periods"),
        "ack_timeout_s": (1e-3, 60.0, "s"),
        "enable_timeout_s": (1e-3, 60.0, "s"),
        "settle_periods": (0, 10_000_000, "periods"),
        "prefill_periods": (0, 10_000_000, "periods"),
        "low_water_periods": (0, 10_000_000, "periods"),
        "flow_watchdog_s": (1e-3, 60.0, "s"),
        "realtime_priority": (0, 99, ""),
    },
    "servo": {
        "natural_frequency_hz": (0.1, 1000.0, "Hz"),
        "damping": (0.05, 10.0, ""),
        "velocity_feedforward": (0.0, 1.0, ""),
        "following_error_limit_mm": (1e-6, 1000.0, "mm"),
        "watchdog_periods": (1, 1_000_000, "periods"),
    },
}


def _checked(src: str, name: str, table: dict[str, Any], cls: type) -> dict[str, Any]:
    values = _table(src, name, table, cls)
    for key, value in values.items():
        check_range(src, name, key, value, RANGES)
    return values


def machine_axes(machine: Machine) -> tuple[str, ...]:
    """Every axis a drive may move: the [axes] names, then the [rotary] and [uvw] names."""
    return tuple(machine.axes.names) + tuple(machine.rotary.names) + tuple(machine.uvw.names)


def bus_axes(machine: Machine, axes: tuple[str, ...] | None = None) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(counts per unit, start position in units) of ``axes`` (default the linear ones): counts/mm and mm
    for X, Y, Z and U, V, W, counts/deg and deg for a rotary axis."""
    lin, rot, uvw = machine.axes, machine.rotary, machine.uvw
    counts, start = [], []
    for a in axes or lin.names:
        if a in lin.names:
            i = lin.names.index(a)
            counts.append(lin.counts_per_mm[i])
            start.append(lin.start_mm[i])
        elif a in uvw.names:
            i = uvw.names.index(a)
            counts.append(uvw.counts_per_mm[i])
            start.append(uvw.start_mm[i])
        else:
            i = rot.names.index(a)
            counts.append(rot.counts_per_deg[i])
            start.append(rot.start_deg[i])
    return tuple(counts), tuple(start)


def bus_config(machine: Machine, axes: tuple[str, ...] | None = None) -> BusConfig:
    """Parse and validate ``[bus]`` (InputError naming the machine file on a bad value) for the drives of
    ``axes`` (the posted axes: the linear ones, then the rotary ones a program turns; default the linear
    ones): ``node_ids`` holds theirs, picked from the configured list by each axis's place in
    ``machine_axes``."""
    src = machine.source
    cfg = BusConfig(**_checked(src, "bus", machine.extra.get("bus", {}), BusConfig))
    every = machine_axes(machine)
    n, lin = len(every), len(machine.axes.names)
    if "node_ids" not in machine.extra.get("bus", {}):
        cfg = BusConfig(**{**cfg.__dict__, "node_ids": tuple(range(1, n + 1))})
    elif len(cfg.node_ids) not in (lin, lin + len(machine.rotary.names), n):
        raise _err(src, f"[bus] node_ids needs one id per axis ({lin}, {lin + len(machine.rotary.names)} with "
                        f"the rotary axes, or {n} with the rotary and U, V, W axes), "
                        f"got {list(cfg.node_ids)}")
    if len(set(cfg.node_ids)) != len(cfg.node_ids):
        raise _err(src, f"[bus] node_ids must be distinct CANopen node ids 1..127, got {list(cfg.node_ids)}")
    axes = tuple(axes or machine.axes.names)
    missing = [a for a in axes if a not in every[:len(cfg.node_ids)]]
    if missing:
        raise _err(src, f"[bus] node_ids has no id for the {'rotary' if missing[0] in 'ABC' else 'secondary linear'} axis {missing[0]} (give one per axis of "
                        f"{list(every)})")
    cfg = BusConfig(**{**cfg.__dict__, "node_ids": tuple(cfg.node_ids[every.index(a)] for a in axes)})
    if not 2 * cfg.status_every <= cfg.window:
        raise _err(src, f"[bus] window must lie in 2 x status_every .. 127 periods (8-bit sequence "
                        f"counter), got window={cfg.window}, status_every={cfg.status_every}")
    if cfg.fd and cfg.data_bitrate < cfg.bitrate:
        raise _err(src, f"[bus] data_bitrate ({cfg.data_bitrate}) must not be below bitrate ({cfg.bitrate})")
    return cfg


def setpoint_frames(machine: Machine, axes: tuple[str, ...], fd: bool) -> list[tuple[int, tuple[tuple[int, int], ...]]]:
    """The setpoint frames that carry ``axes``: one ``(COB-ID, ((field, index in axes), ...))`` per frame.

    The layout is the machine's, not the program's, so drives set up once for the machine (real ones,
    ``cnc servo-sim --axes``) receive every program: machine axis p (``machine_axes`` order, those with a
    node id) travels in frame p // 3 (FD: p // 7), field p % 3 (p % 7); the frame's COB-ID is 0x200 (FD
    0x400) + the node id of its first machine axis. Only frames that carry one of ``axes`` are sent; the
    fields of the other machine axes hold 0.
    """
    every = machine_axes(machine)
    given = machine.extra.get("bus", {}).get("node_ids")
    on_bus = every[:len(given)] if isinstance(given, list) else every
    node_ids = bus_config(machine, on_bus).node_ids
    per = AXES_PER_FD_FRAME if fd else AXES_PER_FRAME
    frames: dict[int, list[tuple[int, int]]] = {}
    for i, a in enumerate(axes):
        p = on_bus.index(a)
        frames.setdefault(p // per, []).append((p % per, i))
    return [(setpoint_id(node_ids[g * per], fd), tuple(sorted(members))) for g, members in sorted(frames.items())]


def servo_config(machine: Machine) -> ServoConfig:
    """Parse and validate ``[servo]``; the following-error limit must fit the int16 STATUS field."""
    src = machine.source
    cfg = ServoConfig(**_checked(src, "servo", machine.extra.get("servo", {}), ServoConfig))
    limit = cfg.following_error_limit_mm * max(machine.axes.counts_per_mm + machine.rotary.counts_per_deg
                                                  + machine.uvw.counts_per_mm)
    if not 0 < limit <= FERR16_MAX:
        raise _err(src, f"[servo] following_error_limit_mm = {cfg.following_error_limit_mm} is "
                        f"{limit:.0f} counts; it must be positive and fit the int16 following-error "
                        f"field (<= {FERR16_MAX} counts)")
    return cfg
