"""A simulated CiA 402 servo drive in cyclic synchronous position mode (CSP): state, not I/O.

Power state machine (controlword -> transition; other commands leave the state unchanged)::

    SWITCH_ON_DISABLED --Shutdown 0x06--> READY_TO_SWITCH_ON --Switch on 0x07--> SWITCHED_ON
    SWITCHED_ON --Enable operation 0x0F (mode 8 = CSP)--> OPERATION_ENABLED
    OPERATION_ENABLED --0x07--> SWITCHED_ON, --0x06--> READY_TO_SWITCH_ON, --Disable voltage 0x00--> SWITCH_ON_DISABLED
    any --fault--> FAULT --Fault reset 0x80 (rising edge)--> SWITCH_ON_DISABLED

Setpoints: the controller sends the setpoint of period k (sequence number k mod 256, k = 1 the first after
enabling) two periods ahead, right after SYNC k-2 (setpoints 1 and 2 before SYNC 1); the drive keeps them in a
2-slot FIFO (like the CSP interpolation buffer) and applies the head at each SYNC. So a lost frame shows as a
sequence gap at the next frame, before its SYNC comes. Every deviation is a fault (``Fault`` codes), never
absorbed:
a seq ahead of the expected one (SEQUENCE_GAP), at or behind it (SEQUENCE_DUPLICATE), a bad CRC-8 (CRC),
a SYNC with an empty buffer (SYNC_WITHOUT_SETPOINT), SYNCs more than ``watchdog_periods`` x Ts apart
(SYNC_TIMEOUT; the controller may set the watchdog in each CONTROL frame), a third buffered setpoint
(SETPOINT_OVERRUN), |following error| above the limit (FOLLOWING_ERROR), commanded position outside int32
(POSITION_RANGE). A faulted drive stops integrating and holds its commanded and actual position.

Position loop (per axis, counts and s): commanded position c(t) ramps linearly over each period (first-order
hold of the increments), actual x(t) follows

    x'' = wn^2 (c - x) + 2 zeta wn (f c' - x')          (wn = 2 pi f_n, f = velocity feed-forward)

so the following error e = c - x obeys e'' + 2 zeta wn e' + wn^2 e = c'' + 2 zeta wn (1 - f) c'. c' is constant
within a period (v_k = inc_k / Ts) and c'' is an impulse (v_k - v_{k-1}) at the SYNC, so one period is the exact
update  e' += v_k - v_{k-1};  (e, e') <- Phi (e, e') + Gamma 2 zeta wn (1 - f) v_k,  with Phi, Gamma from the
matrix exponential. Steady ramp following error: 2 zeta (1 - f) v / wn; with f = 1 it is a / wn^2 under an
acceleration a. Reported actual = c - round(e) and following error = round(e), so actual + error = c exactly.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable

import numpy as np
from scipy.linalg import expm

from .codec import INC16_MAX, MODE_CSP, POS32_MAX, Controlword, Fault, State, encode_status
from .config import ServoConfig

BUFFER_SLOTS = 2


def loop_matrices(period_s: float, cfg: ServoConfig) -> tuple[float, float, float, float, float, float]:
    """Phi (row-major 2x2) and Gamma (2,) of the exact one-period update of (e, e')."""
    wn = 2.0 * math.pi * cfg.natural_frequency_hz
    a = np.array([[0.0, 1.0, 0.0], [-wn * wn, -2.0 * cfg.damping * wn, 1.0], [0.0, 0.0, 0.0]])
    m = expm(a * period_s)
    return tuple(float(m[i, j]) for i, j in ((0, 0), (0, 1), (1, 0), (1, 1), (0, 2), (1, 2)))  # type: ignore


_OE = State.OPERATION_ENABLED
_FAULT = State.FAULT
_POS_MIN = -POS32_MAX - 1
ChangeHook = Callable[["Drive", State, Fault], None]


class Drive:
    """One axis drive: CiA 402 state, setpoint buffer and position loop (counts, s).

    ``on_change(drive, old_state, old_fault)`` is called before every state or fault change (the node uses it
    to send STATUS at once and to print events).
    """

    def __init__(self, node_id: int, period_s: float, cfg: ServoConfig, limit_counts: float,
                 position: int = 0, on_change: ChangeHook | None = None) -> None:
        self.node_id = node_id
        self.period_s = period_s
        self.cfg = cfg
        self.limit = limit_counts                      # following-error limit, counts
        self.watchdog_s = cfg.watchdog_periods * period_s
        self.on_change = on_change
        self._phi = loop_matrices(period_s, cfg)
        self._inv_ts = 1.0 / period_s
        wn = 2.0 * math.pi * cfg.natural_frequency_hz
        self._drag = 2.0 * cfg.damping * wn * (1.0 - cfg.velocity_feedforward)
        self.state = State.SWITCH_ON_DISABLED
        self.fault = Fault.NONE
        self.commanded = int(position)                 # counts
        self.e = 0.0                                   # following error, counts
        self.de = 0.0                                  # its rate, counts/s
        self.v = 0.0                                   # commanded velocity of the last period, counts/s
        self.buffer: deque[tuple[int, int]] = deque()  # (seq, increment)
        self.expected_seq = 1
        self.last_seq = 0                              # seq of the last applied setpoint
        self.periods = 0                               # SYNCs applied since enabling
        self.last_sync: float | None = None            # time of the last SYNC (watchdog armed), s
        self._controlword = 0

    # --- reported values ------------------------------------------------------------------------------
    @property
    def following_error(self) -> int:
        """round(commanded - actual), counts."""
        return int(round(self.e))

    @property
    def actual(self) -> int:
        """Actual position, counts (commanded - following error)."""
        return self.commanded - self.following_error

    def status(self) -> bytes:
        """STATUS payload of this drive now."""
        return encode_status(self.state, self.fault, self.last_seq, self.actual, self.following_error)

    # --- state machine --------------------------------------------------------------------------------
    def _set(self, state: State, fault: Fault | None = None) -> None:
        if self.on_change is not None:
            self.on_change(self, self.state, self.fault)
        self.state = state
        if fault is not None:
            self.fault = fault

    def set_fault(self, code: Fault) -> None:
        """Enter FAULT with ``code`` (the first fault is kept); integration stops, position holds."""
        if self.state is not _FAULT:
            self.last_sync = None
            self.buffer.clear()
            self._set(_FAULT, code)

    def control(self, controlword: int, mode: int = MODE_CSP, watchdog_periods: int = 0,
                t: float | None = None) -> None:
        """Apply a CiA 402 controlword (device control, simplified to the transitions listed above).

        A non-zero ``watchdog_periods`` sets the SYNC watchdog (the master configures life guarding).
        Enable operation while already enabled, received at time ``t`` (s), is the master's life sign: the
        armed watchdog restarts from t, no period passes (a flow-controlled master waiting for its planner).
        """
        if watchdog_periods:
            self.watchdog_s = watchdog_periods * self.period_s
        if (t is not None and self.state is _OE and self.last_sync is not None
                and controlword & 0x8F == Controlword.ENABLE_OPERATION):
            self.last_sync = max(self.last_sync, t)
        rising_reset = controlword & 0x80 and not self._controlword & 0x80
        self._controlword = controlword
        s = self.state
        if s is _FAULT:
            if rising_reset:
                self._set(State.SWITCH_ON_DISABLED, Fault.NONE)
            return
        if controlword & 0x80:
            return
        if controlword & 0x02 == 0:                  # disable voltage (also quick stop, simplified)
            self._leave(State.SWITCH_ON_DISABLED)
        elif controlword & 0x0F == Controlword.SHUTDOWN:
            self._leave(State.READY_TO_SWITCH_ON)
        elif controlword & 0x0F == Controlword.SWITCH_ON:
            if s is State.READY_TO_SWITCH_ON or s is _OE:
                self._leave(State.SWITCHED_ON)
        elif controlword & 0x0F == Controlword.ENABLE_OPERATION:
            if s is State.SWITCHED_ON and mode == MODE_CSP:
                self._enable()

    def _leave(self, state: State) -> None:
        if self.state is _OE:
            self.buffer.clear()
            self.last_sync = None
        if state is not self.state:
            self._set(state)

    def _enable(self) -> None:
        """SWITCHED_ON -> OPERATION_ENABLED: the commanded position takes the actual one (no jump)."""
        self.commanded = self.actual
        self.e = self.de = self.v = 0.0
        self.buffer.clear()
        self.expected_seq, self.last_seq, self.periods = 1, 0, 0
        self.last_sync = None
        self._set(_OE)

    # --- cyclic traffic -------------------------------------------------------------------------------
    def setpoint(self, seq: int, increment: int, crc_ok: bool) -> None:
        """A setpoint frame for this drive (ignored unless OPERATION_ENABLED)."""
        if self.state is not _OE:
            return
        if not crc_ok:
            self.set_fault(Fault.CRC)
        elif seq != self.expected_seq:
            ahead = (seq - self.expected_seq) & 0xFF
            self.set_fault(Fault.SEQUENCE_GAP if ahead < 128 else Fault.SEQUENCE_DUPLICATE)
        elif len(self.buffer) >= BUFFER_SLOTS:
            self.set_fault(Fault.SETPOINT_OVERRUN)
        else:
            self.buffer.append((seq, increment))
            self.expected_seq = (seq + 1) & 0xFF

    def sync(self, t: float) -> None:
        """SYNC at time t (s): apply the buffered setpoint and run one period of the position loop."""
        if self.state is not _OE:
            return
        last = self.last_sync
        if last is not None and t - last > self.watchdog_s:
            self.set_fault(Fault.SYNC_TIMEOUT)
            return
        self.last_sync = t
        if not self.buffer:
            self.set_fault(Fault.SYNC_WITHOUT_SETPOINT)
            return
        seq, inc = self.buffer.popleft()
        commanded = self.commanded + inc
        if commanded > POS32_MAX or commanded < _POS_MIN:
            self.set_fault(Fault.POSITION_RANGE)
            return
        v = inc * self._inv_ts
        p11, p12, p21, p22, g1, g2 = self._phi
        e = self.e
        de = self.de + (v - self.v)
        b = self._drag * v
        e, self.de = p11 * e + p12 * de + g1 * b, p21 * e + p22 * de + g2 * b
        self.e = e
        self.v = v
        self.commanded = commanded
        self.last_seq = seq
        self.periods += 1
        if e > self.limit or e < -self.limit:
            self.set_fault(Fault.FOLLOWING_ERROR)

    def watchdog(self, t: float) -> bool:
        """Fault with SYNC_TIMEOUT if armed and no SYNC since watchdog_periods x Ts; True if it fired."""
        if self.last_sync is not None and t - self.last_sync > self.watchdog_s:
            self.set_fault(Fault.SYNC_TIMEOUT)
            return True
        return False


def limit_counts(cfg: ServoConfig, counts_per_mm: float) -> float:
    """Following-error limit of an axis in counts."""
    return cfg.following_error_limit_mm * counts_per_mm


__all__ = ["Drive", "loop_matrices", "limit_counts", "BUFFER_SLOTS", "INC16_MAX"]
