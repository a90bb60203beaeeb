"""The streaming controller: setpoints in, SYNC + setpoint frames out, drive feedback watched.

``Controller.stream(header, chunks)`` consumes exactly ``(SetpointHeader, Iterable[SetpointChunk])`` (so it does
not depend on the planner):

1. a producer thread turns chunks into increments (counts[k] - counts[k-1]), checks that they fit the frame
   field (``FieldOverflow`` names the period and axis; nothing wraps) and packs whole chunks of frames;
2. the drives are brought to OPERATION_ENABLED (CiA 402: [fault reset 0x80], shutdown 0x06, switch on 0x07,
   enable operation 0x0F) and must stand at the program's start counts;
3. per period k: SYNC k, then the setpoint of period k+2 (each drive holds two setpoints at every SYNC).
   Flow control: never more than ``window`` periods ahead of the slowest drive's acknowledged period.
   ``realtime``: SYNC k goes out at the absolute deadline t0 + (k-1) Ts (sleep, then spin the last 0.3 ms);
   lateness = send time - deadline, a missed period = lateness >= Ts. Without it: as fast as the drives
   acknowledge, but at real-time pace while the planner is still running and fewer than ``low_water_periods``
   are buffered (so the drives' SYNC watchdog never starves);
4. after the last period it keeps sending zero increments until every drive reports following error 0
   (at most ``settle_periods``), then sends shutdown 0x06 and verifies each drive's final status: actual
   position equal to the planned final counts exactly, following error 0, no fault.

On a fault (STATUS with state FAULT) it stops at once, shuts the other drives down and reports the fault, the
last period each drive acknowledged and its actual position.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import can
import numpy as np

from ..config import EXTRA_NAMES, Machine, extra_of
from ..setpoints import SetpointChunk, SetpointHeader
from .codec import (CLASSIC_DLC, CONTROL_BASE, FD_DLC, INC16_MAX, INC32_MAX, STATUS_BASE, SYNC_ID,
                    Controlword, Fault, FieldOverflow, State, decode_status, encode_control, encode_setpoint)
from .config import bus_config, servo_config, setpoint_frames
from .inject import Injection, Injector
from .load import BusLoad, bus_load, check_bus_load
from .pacing import fifo_priority, lateness_stats, wait_until
from .producer import Block, Producer, StreamError

LEAD = 2               # setpoint of period k is sent after SYNC k - LEAD
_TARGET = {Controlword.SHUTDOWN: State.READY_TO_SWITCH_ON, Controlword.SWITCH_ON: State.SWITCHED_ON,
           Controlword.ENABLE_OPERATION: State.OPERATION_ENABLED,
           Controlword.FAULT_RESET: State.SWITCH_ON_DISABLED}


def _send(bus: can.BusABC, msg: can.Message, log: Any) -> None:
    if log is not None:
        msg.timestamp = time.time()
        msg.is_rx = False
        log(msg)
    bus.send(msg)


# --- results ------------------------------------------------------------------------------------------
@dataclass
class DriveReport:
    """One drive at the end of the stream (counts)."""

    axis: str
    node_id: int
    state: str
    fault: str
    last_period: int         # last period the drive acknowledged (applied)
    actual: int              # actual position, counts
    following_error: int     # counts
    planned_final: int | None   # counts; None when streaming stopped before the plan was complete
    increment_sum: int       # sum of the program's increments (periods 1..N), counts
    exact: bool


@dataclass
class StreamResult:
    """Figures of one stream (also written to stream.json)."""

    ok: bool = False
    program_periods: int | None = None   # None: not known (stopped before the planner finished)
    settle_periods: int = 0
    periods_sent: int = 0
    frames_sent: int = 0
    frames_received: int = 0
    bus_load: dict[str, Any] = field(default_factory=dict)
    drives: list[DriveReport] = field(default_factory=list)
    first_fault: dict[str, Any] | None = None
    injected: list[tuple[int, str]] = field(default_factory=list)
    keep_alives: int = 0                  # life signs sent to every drive while waiting for the planner
    timing: dict[str, Any] = field(default_factory=dict)
    error: str = ""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


# --- the controller -----------------------------------------------------------------------------------
class Controller:
    """Streams one program's setpoints to the drives on ``bus`` (see module docstring)."""

    def __init__(self, bus: can.BusABC, machine: Machine, *, realtime: bool = False,
                 injection: Injection | None = None, log_file: str | Path | None = None,
                 axes: tuple[str, ...] | None = None) -> None:
        self.bus = bus
        self.machine = machine
        self.axes = tuple(axes or machine.axes.names)       # the stream's columns (``SetpointHeader.axes``)
        self.bcfg = bus_config(machine, self.axes)
        self.scfg = servo_config(machine)
        self.realtime = realtime
        self.injection = injection
        self.log_file = Path(log_file) if log_file is not None else None
        self.fd = self.bcfg.fd
        self.dlc = FD_DLC if self.fd else CLASSIC_DLC
        self.node_ids = self.bcfg.node_ids
        layout = setpoint_frames(machine, self.axes, self.fd)
        self.group_ids = [cob for cob, _ in layout]
        self.group_fields = [members for _, members in layout]
        self._status_index = {STATUS_BASE + n: i for i, n in enumerate(self.node_ids)}
        self._scheduler = "default"

    # --- preflight ------------------------------------------------------------------------------------
    def preflight(self, header: SetpointHeader) -> BusLoad:
        """Refuse before streaming: wrong axes, overload (> 100 %), increments that cannot fit."""
        if tuple(header.axes) != self.axes:
            raise StreamError(f"setpoint axes {list(header.axes)} differ from the drives' {list(self.axes)}")
        load = check_bus_load(bus_load(len(header.axes), header.period_s, self.bcfg.bitrate,
                                       n_setpoint=len(self.group_ids),
                                       status_every=self.bcfg.status_every, fd=self.fd,
                                       data_bitrate=self.bcfg.data_bitrate))
        m, v_extra = self.machine.motion, extra_of(self.machine, "velocity")
        lin = len(self.machine.axes.names)
        worst = math.ceil(max(m.max_feed_mm_s, m.rapid_feed_mm_s) * max(header.counts_per_mm[:lin])
                          * header.period_s) + 1
        for a, c in zip(header.axes[lin:], header.counts_per_mm[lin:]):     # extra: deg/s x counts/deg, mm
            worst = max(worst, math.ceil(v_extra[EXTRA_NAMES.index(a)] * c * header.period_s) + 1)
        limit = INC32_MAX if self.fd else INC16_MAX
        if worst > limit:
            raise FieldOverflow(
                f"feeds up to {max(m.max_feed_mm_s, m.rapid_feed_mm_s)} mm/s at "
                f"{max(header.counts_per_mm[:lin]):g} counts/mm and Ts = {header.period_s} s need up to {worst} "
                f"counts/period; the {'int32' if self.fd else 'int16'} setpoint field carries {limit} "
                f"({limit / max(header.counts_per_mm[:lin]) / header.period_s:g} mm/s)"
                + ("" if self.fd else "; use --fd"))
        return load

    # --- frames ---------------------------------------------------------------------------------------
    def _sp_message(self, g: int, payload: bytes | bytearray) -> can.Message:
        return can.Message(arbitration_id=self.group_ids[g], data=payload, is_fd=self.fd,
                           is_extended_id=False, bitrate_switch=self.fd)

    def _zero_payloads(self, k: int) -> list[bytes]:
        return [encode_setpoint([0] * (m[-1][0] + 1), k & 0xFF, self.fd) for m in self.group_fields]

    def _on_status(self, msg: can.Message) -> None:
        i = self._status_index.get(msg.arbitration_id)
        if i is None:
            return
        state, fault, seq, pos, ferr = decode_status(msg.data)
        ks = self._k_sent
        self._acked[i] = ks - ((ks - seq) & 0xFF)
        self._status[i] = (state, fault, pos, ferr)
        self._fresh[i] = True
        if state == State.FAULT and self._fault is None:
            self._on_status_fault(i)

    def _poll(self, timeout: float = 0.0) -> bool:
        msg = self.bus.recv(timeout)
        if msg is None:
            return False
        self._rx += 1
        if self._log is not None:
            msg.channel = None          # loggers write their own channel (BLF needs an int, candump a name)
            self._log(msg)
        self._on_status(msg)
        return True

    def _control_all(self, controlword: int, timeout: float, watchdog: int = 0) -> None:
        """Send a controlword (and SYNC watchdog, periods) to every drive; wait until each one reports the
        state the command leads to (or FAULT). A periodic STATUS still in flight does not count."""
        target = _TARGET.get(controlword)
        self._fresh = [False] * len(self.node_ids)
        data = encode_control(controlword, watchdog_periods=watchdog)
        for n in self.node_ids:
            _send(self.bus, can.Message(arbitration_id=CONTROL_BASE + n, data=data,
                                        is_extended_id=False), self._log)
            self._tx += 1
        end = time.monotonic() + timeout
        while not all(self._fresh) or (target is not None and any(
                st[0] != target and st[0] != State.FAULT for st in self._status)):
            left = end - time.monotonic()
            if left <= 0:
                missing = [a for a, f, st in zip(self._axes, self._fresh, self._status)
                           if not f or (target is not None and st[0] not in (target, State.FAULT))]
                want = f" with {target.name}" if target is not None else ""
                raise StreamError(f"drive(s) {', '.join(missing)} did not answer controlword "
                                  f"0x{controlword:02X}{want} within {timeout:g} s")
            self._poll(min(left, 0.05))

    def _states(self) -> list[int]:
        return [s[0] if s is not None else -1 for s in self._status]

    def _enable(self, header: SetpointHeader) -> None:
        t = self.bcfg.enable_timeout_s
        self._control_all(Controlword.SHUTDOWN, t)
        if any(s == State.FAULT for s in self._states()):
            self._control_all(Controlword.FAULT_RESET, t)
            self._control_all(Controlword.SHUTDOWN, t)
        self._control_all(Controlword.SWITCH_ON, t)
        self._control_all(Controlword.ENABLE_OPERATION, t, self._watchdog_periods(header.period_s))
        bad = [a for a, s in zip(self._axes, self._states()) if s != State.OPERATION_ENABLED]
        if bad:
            raise StreamError(f"drive(s) {', '.join(bad)} did not reach OPERATION_ENABLED "
                              f"(states {[_name(State, s) for s in self._states()]})")
        start = np.asarray(header.start_counts, dtype=np.int64)
        for i, a in enumerate(self._axes):
            if self._status[i][2] != start[i]:
                raise StreamError(f"drive {a} stands at {self._status[i][2]} counts, the program starts at "
                                  f"{int(start[i])} counts")
        self._fault = None
        self._enabled = True

    def _watchdog_periods(self, ts: float) -> int:
        """SYNC watchdog set in the drives: [servo] watchdog_periods with --realtime, else flow_watchdog_s."""
        if self.realtime:
            return self.scfg.watchdog_periods
        return min(0xFFFF, max(self.scfg.watchdog_periods, math.ceil(self.bcfg.flow_watchdog_s / ts)))

    # --- streaming ------------------------------------------------------------------------------------
    def stream(self, header: SetpointHeader, chunks: Iterable[SetpointChunk]) -> StreamResult:
        """Stream the setpoints; drive faults and StreamError end up in the result, FieldOverflow and
        planner errors (InputError) are raised after the drives were shut down."""
        result = StreamResult()
        result.bus_load = asdict(self.preflight(header))
        self._axes = tuple(header.axes)
        n = len(self._axes)
        self._acked = [0] * n
        self._status: list[Any] = [None] * n
        self._fresh = [False] * n
        self._fault: dict[str, Any] | None = None
        self._k_sent = 0
        self._tx = self._rx = 0
        self._enabled = False                   # True once every drive is in OPERATION_ENABLED
        self._keep_alives = 0
        writer = None
        tmp_log = None
        if self.log_file is not None:
            tmp_log = self.log_file.with_name(f".{self.log_file.stem}.tmp{os.getpid()}{self.log_file.suffix}")
            writer = can.Logger(tmp_log)
        self._log = writer.on_message_received if writer is not None else None
        producer = Producer(header, chunks, self.group_fields, self.fd)
        injector = (Injector(self.injection, (self._watchdog_periods(header.period_s) + 1) * header.period_s)
                    if self.injection is not None else None)
        switch = sys.getswitchinterval()
        producer.start()
        try:
            if self.realtime:
                sys.setswitchinterval(1e-4)     # the drive thread gets the GIL within 0.1 ms
            with fifo_priority(self.bcfg.realtime_priority if self.realtime else 0) as sched:
                self._scheduler = sched
                self._run(header, producer, injector, result)
        except BaseException as exc:            # also Ctrl-C: never leave the drives enabled
            self._safe_shutdown()
            if not isinstance(exc, StreamError):
                raise
            result.error = str(exc)
        finally:
            sys.setswitchinterval(switch)
            producer.stop()
            if writer is not None:
                writer.stop()
                os.replace(tmp_log, self.log_file)
        if injector is not None:
            result.injected = injector.events
        result.frames_sent, result.frames_received = self._tx, self._rx
        result.keep_alives = self._keep_alives
        return result

    def _safe_shutdown(self) -> None:
        if all(s is None for s in self._status):
            return                              # no drive ever answered
        try:
            self._control_all(Controlword.SHUTDOWN, self.bcfg.enable_timeout_s)
        except StreamError:
            pass

    def _run(self, header: SetpointHeader, producer: Producer, injector: Injector | None,
             result: StreamResult) -> None:
        ts = header.period_s
        cfg = self.bcfg
        keep_alive = None if self.realtime else self._keep_alive
        blocks = producer.blocks(keep_alive, self._watchdog_periods(ts) * ts / 4)
        pending: list[Block] = []             # blocks not fully sent yet
        offset = 0                             # next row of pending[0] to send
        inc_sum = np.zeros(len(self._axes), dtype=np.int64)

        def fetch() -> bool:                   # one more block; False when the program is complete
            try:
                block = next(blocks)
            except StopIteration:
                return False
            pending.append(block)
            inc_sum[:] += block.inc_sum
            return True

        while not producer.done or not producer.out.empty():      # prefill
            if producer.produced >= cfg.prefill_periods or not fetch():
                break
        while producer.out.qsize() and fetch():
            pass
        self._enable(header)
        program_done = False
        total = None                           # program periods, known once the producer is done
        dlc = self.dlc
        log = self._log
        bus = self.bus
        sync = can.Message(arbitration_id=SYNC_ID, data=b"", is_extended_id=False)
        send_sp = self._send_setpoints
        lateness: list[float] = []
        window, ack_timeout = cfg.window, cfg.ack_timeout_s
        k_settle_end = None
        t0 = time.perf_counter()
        next_deadline = t0
        # next setpoint to send: period kp; send periods 1..LEAD before the first SYNC
        kp = 1

        def next_payloads() -> list[bytes]:
            nonlocal offset, program_done, total
            while not program_done:
                if pending and offset < pending[0].n:
                    b = pending[0]
                    o = offset * dlc
                    offset += 1
                    return [p[o:o + dlc] for p in b.payloads]
                if pending:
                    pending.pop(0)
                    offset = 0
                    continue
                if not fetch():
                    program_done = True
                    total = kp - 1
                    self._planned_final = producer.final
            return self._zero_payloads(kp)

        for _ in range(LEAD):
            send_sp(next_payloads(), kp, injector)
            kp += 1
        k = 0
        while True:
            k += 1
            # flow control: at most `window` periods ahead of the slowest acknowledgement
            if k - min(self._acked) > window:
                end = time.monotonic() + ack_timeout
                while k - min(self._acked) > window and self._fault is None:
                    if not self._poll(max(0.0, min(end - time.monotonic(), 0.05))) and time.monotonic() > end:
                        raise StreamError(f"no acknowledgement from the drives for {ack_timeout:g} s at "
                                          f"period {k} (acknowledged {self._acked})")
            if self._fault is not None:
                break
            # pacing
            if self.realtime:
                deadline = t0 + (k - 1) * ts
                wait_until(deadline)
            elif not producer.done and producer.produced - k < cfg.low_water_periods:
                wait_until(next_deadline)
            now = time.perf_counter()
            next_deadline = now + ts
            _send(bus, sync, log) if log is not None else bus.send(sync)
            self._tx += 1
            self._k_sent = k
            if self.realtime:
                lateness.append(now - deadline)
            send_sp(next_payloads(), kp, injector)
            kp += 1
            while self._poll():
                pass
            if self._fault is not None:
                break
            if total is not None:
                if k_settle_end is None:
                    k_settle_end = total + cfg.settle_periods
                if self._settled(total):
                    break
                if k >= k_settle_end:
                    result.error = (f"the drives did not settle within {cfg.settle_periods} periods "
                                    f"after the program")
                    break
        elapsed = time.perf_counter() - t0
        self._finish(header, producer, k, total, inc_sum, elapsed, lateness, result)

    def _keep_alive(self) -> None:
        """The planner is behind (flow-controlled stream): no period can be sent, so tell the enabled drives
        the master is alive (enable operation again restarts their SYNC watchdog) instead of letting them
        fault. With --realtime a late planner is an underrun and the drives fault, as real ones would."""
        if not self._enabled or self._fault is not None:
            return
        data = encode_control(Controlword.ENABLE_OPERATION)
        self._keep_alives += 1
        for n in self.node_ids:
            _send(self.bus, can.Message(arbitration_id=CONTROL_BASE + n, data=data, is_extended_id=False),
                  self._log)
            self._tx += 1
        while self._poll():
            pass

    def _send_one(self, msg: can.Message) -> None:
        _send(self.bus, msg, self._log)

    def _send_setpoints(self, payloads: list[bytes], k: int, injector: Injector | None) -> None:
        for g, p in enumerate(payloads):
            msg = self._sp_message(g, p)
            if injector is None:
                _send(self.bus, msg, self._log) if self._log is not None else self.bus.send(msg)
                self._tx += 1
            else:
                self._tx += injector.send(self._send_one, msg, k)

    def _settled(self, total: int) -> bool:
        final = self._planned_final
        for i, st in enumerate(self._status):
            if self._acked[i] < total or st is None or st[3] != 0 or st[2] != final[i]:
                return False
        return True

    def _finish(self, header: SetpointHeader, producer: Producer, k: int, total: int | None,
                inc_sum: np.ndarray, elapsed: float, lateness: list[float], result: StreamResult) -> None:
        try:
            self._control_all(Controlword.SHUTDOWN, self.bcfg.enable_timeout_s)
        except StreamError as exc:
            result.error = result.error or str(exc)
        if self._fault is None and any(s and s[0] == State.FAULT for s in self._status):
            i = next(i for i, s in enumerate(self._status) if s and s[0] == State.FAULT)
            self._on_status_fault(i)
        final = producer.final                        # None: stopped before the whole program was planned
        if total is None and producer.done and producer.error is None:
            total = producer.produced                  # known, though not all streamed (fault)
            result.program_periods = total
            total = None
        else:
            result.program_periods = total
        result.periods_sent = k
        result.settle_periods = max(0, k - (total or k))
        result.first_fault = self._fault
        for i, a in enumerate(self._axes):
            state, fault, pos, ferr = self._status[i] or (State.NOT_READY_TO_SWITCH_ON, 0, 0, 0)
            planned = None if final is None else int(final[i])
            exact = (planned is not None and state != State.FAULT and pos == planned and ferr == 0
                     and int(header.start_counts[i]) + int(inc_sum[i]) == planned)
            result.drives.append(DriveReport(
                a, self.node_ids[i], _name(State, state), _name(Fault, fault), self._acked[i], pos, ferr,
                planned, int(inc_sum[i]), bool(exact)))
        result.ok = (self._fault is None and not result.error and total is not None
                     and all(d.exact for d in result.drives))
        result.timing = _timing(k, elapsed, header.period_s, lateness, self.realtime)
        result.timing["scheduler"] = self._scheduler

    def _on_status_fault(self, i: int) -> None:
        """Record drive i's fault (the first one seen) with its last acknowledged period."""
        fault = self._status[i][1]
        self._fault = {"axis": self._axes[i], "node_id": self.node_ids[i], "code": int(fault),
                       "name": _name(Fault, fault), "period": self._acked[i], "periods_sent": self._k_sent}


def _name(enum: Any, value: int) -> str:
    return enum(value).name if value in enum._value2member_map_ else f"UNKNOWN_{value}"


def _timing(k: int, elapsed: float, ts: float, lateness: list[float], realtime: bool) -> dict[str, Any]:
    out: dict[str, Any] = {"elapsed_s": elapsed, "periods_per_s": k / elapsed if elapsed > 0 else 0.0,
                           "realtime": realtime, "period_s": ts}
    out.update(lateness_stats(lateness, ts))
    return out


__all__ = ["Controller", "Injection", "StreamResult", "DriveReport", "StreamError"]
