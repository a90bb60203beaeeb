"""A servo node: one or more simulated ``Drive`` s on a python-can bus, in a thread or its own process.

The node decodes every frame once (``cnc.bus.codec``) and dispatches it: SYNC to all drives, a setpoint frame
to the drives of its axis group, CONTROL to its drive. Each drive answers with a STATUS frame (0x180 + node)
after every CONTROL frame, on every state change or fault, and every ``status_every`` applied periods.
The SYNC watchdog uses the frames' bus timestamps, so a node thread that is briefly starved of the CPU does
not mistake queued SYNCs for a timeout; with no frame at all it fires ``watchdog_periods`` x Ts after the last.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import can

from ..config import Machine
from .codec import CONTROL_BASE, STATUS_BASE, SYNC_ID, Fault, State, decode_control, decode_setpoint
from .config import bus_axes, bus_config, machine_axes, servo_config, setpoint_frames
from .drive import Drive, limit_counts
from .pacing import fifo_priority

Event = Callable[[str, Drive, State, Fault], None]


class ServoNode:
    """Drives for ``axes`` (names from the machine's [axes] and [rotary]; default the ``posted`` ones, the
    stream's columns, default X, Y, Z) listening on ``bus``."""

    def __init__(self, bus: can.BusABC, machine: Machine, axes: tuple[str, ...] | None = None,
                 period_s: float | None = None, on_event: Event | None = None,
                 posted: tuple[str, ...] | None = None) -> None:
        self.bus = bus
        every = machine_axes(machine)
        axes = tuple(a.upper() for a in (axes or posted or machine.axes.names))
        unknown = [a for a in axes if a not in every]
        if unknown:
            raise ValueError(f"axes {unknown} are not machine axes {list(every)}")
        # node ids, counts and the setpoint frames (``setpoint_frames``) follow the machine's axis order,
        # so these drives receive any program, whichever of their axes it moves
        names = tuple(posted or tuple(machine.axes.names) + tuple(a for a in every[len(machine.axes.names):]
                                                                  if a in axes))
        bcfg, scfg = bus_config(machine, names), servo_config(machine)
        counts, start = bus_axes(machine, names)
        self.status_every = bcfg.status_every
        self.fd = bcfg.fd
        ts = period_s or machine.motion.period_s
        self.drives: dict[str, Drive] = {}
        for a in axes:
            i = names.index(a)
            self.drives[a] = Drive(bcfg.node_ids[i], ts, scfg, limit_counts(scfg, counts[i]),
                                   round(start[i] * counts[i]))
        self._by_control = {CONTROL_BASE + d.node_id: d for d in self.drives.values()}
        self._by_setpoint: dict[int, list[tuple[int, Drive]]] = {
            cob: [(f, self.drives[axes[i]]) for f, i in members]
            for cob, members in setpoint_frames(machine, axes, self.fd)}
        self._list = list(self.drives.values())
        self._lead = self._list[0]
        self._names = {id(d): a for a, d in self.drives.items()}
        self._changed: list[Drive] = []
        self._events: list[tuple[str, Drive, State, Fault]] = []
        for d in self._list:
            d.on_change = self._on_change
        self.on_event = on_event
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.frames = 0
        self.last_frame = time.monotonic()

    # --- frame handling -------------------------------------------------------------------------------
    def _on_change(self, drive: Drive, old_state: State, old_fault: Fault) -> None:
        """Drive hook, called before a state/fault change: queue a STATUS and an event."""
        if drive not in self._changed:
            self._changed.append(drive)
        if self.on_event is not None:
            name = self._names[id(drive)]
            self._events.append((name, drive, old_state, old_fault))

    def _send_status(self, drive: Drive) -> None:
        self.bus.send(can.Message(arbitration_id=STATUS_BASE + drive.node_id, data=drive.status(),
                                  is_extended_id=False))

    def _flush(self) -> None:
        """STATUS of every drive that changed, then the events (after the change took effect)."""
        changed, self._changed = self._changed, []
        for d in changed:
            self._send_status(d)
        if self.on_event is not None:
            events, self._events = self._events, []
            for name, d, old_state, old_fault in events:
                self.on_event(name, d, old_state, old_fault)

    def handle(self, msg: can.Message) -> None:
        """Process one received frame (the hot path: SYNC and setpoints)."""
        self.frames += 1
        cob = msg.arbitration_id
        if cob == SYNC_ID:
            t = msg.timestamp
            for d in self._list:
                d.sync(t)
            lead = self._lead
            if lead.periods % self.status_every == 0 and lead.state is State.OPERATION_ENABLED:
                for d in self._list:
                    if d not in self._changed:
                        self._changed.append(d)
            if self._changed:
                self._flush()
            return
        members = self._by_setpoint.get(cob)
        if members is not None:
            incs, seq, ok = decode_setpoint(msg.data, self.fd)
            for j, d in members:
                d.setpoint(seq, incs[j], ok)
            if self._changed:
                self._flush()
            return
        drive = self._by_control.get(cob)
        if drive is not None:
            drive.control(*decode_control(msg.data), t=msg.timestamp)
            if drive not in self._changed:
                self._changed.append(drive)    # CONTROL is always answered
            self._flush()

    def check_watchdog(self, t: float) -> None:
        """Fire the SYNC watchdog of armed drives at wall time t (s, time.time())."""
        for d in self._list:
            d.watchdog(t)
        if self._changed:
            self._flush()

    # --- running --------------------------------------------------------------------------------------
    def run(self, idle_timeout: float | None = None) -> None:
        """Serve until ``stop()`` or until no frame arrived for idle_timeout s."""
        self.last_frame = time.monotonic()
        while not self._stop.is_set():
            msg = self.bus.recv(min(self._list[0].watchdog_s, 0.05))
            if msg is None:
                self.check_watchdog(time.time())
                if idle_timeout is not None and time.monotonic() - self.last_frame > idle_timeout:
                    return
                continue
            self.last_frame = time.monotonic()
            self.handle(msg)
            if msg.arbitration_id != SYNC_ID:
                lead = self._lead
                if lead.last_sync is not None and msg.timestamp - lead.last_sync > lead.watchdog_s:
                    self.check_watchdog(msg.timestamp)

    def start(self, priority: int = 0) -> ServoNode:
        """Run in a daemon thread (under SCHED_FIFO ``priority`` if > 0 and permitted)."""
        def target() -> None:
            with fifo_priority(priority):
                self.run()

        self._thread = threading.Thread(target=target, name="servo-node", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout: float = 2.0) -> None:
        """Stop the thread (waits at most timeout s)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
