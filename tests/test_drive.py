"""The simulated drive alone: CiA 402 state machine, every fault kind, the position loop against an ODE solver."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cnc.bus.codec import MODE_CSP, Controlword, Fault, State, decode_status
from cnc.bus.config import ServoConfig
from cnc.bus.drive import Drive

TS = 0.001
CW = Controlword


def make(limit: float = 1e9, **servo) -> Drive:
    return Drive(1, TS, ServoConfig(**servo), limit, position=1000)


def enabled(**kw) -> Drive:
    d = make(**kw)
    for cw in (CW.SHUTDOWN, CW.SWITCH_ON, CW.ENABLE_OPERATION):
        d.control(cw)
    assert d.state is State.OPERATION_ENABLED
    return d


def feed(d: Drive, incs: list[int], t0: float = 0.0) -> float:
    """Stream like the controller: setpoints 1, 2 before SYNC 1, then SYNC k followed by setpoint k+2."""
    incs = list(incs) + [0, 0]
    d.setpoint(1, incs[0], True)
    d.setpoint(2, incs[1], True)
    t = t0
    for k in range(1, len(incs) - 1):
        t += TS
        d.sync(t)
        d.setpoint((k + 2) & 0xFF, incs[k + 1], True)
    return t


# --- state machine (CiA 402 transitions 2, 3, 4, 5, 6, 8, 9, 15) ------------------------------------------------
@pytest.mark.parametrize("words, final", [
    ([CW.SHUTDOWN], State.READY_TO_SWITCH_ON),                                        # 2
    ([CW.SHUTDOWN, CW.SWITCH_ON], State.SWITCHED_ON),                                 # 3
    ([CW.SHUTDOWN, CW.SWITCH_ON, CW.ENABLE_OPERATION], State.OPERATION_ENABLED),      # 4
    ([CW.SHUTDOWN, CW.SWITCH_ON, CW.ENABLE_OPERATION, CW.SWITCH_ON], State.SWITCHED_ON),          # 5
    ([CW.SHUTDOWN, CW.SWITCH_ON, CW.SHUTDOWN], State.READY_TO_SWITCH_ON),             # 6
    ([CW.SHUTDOWN, CW.SWITCH_ON, CW.ENABLE_OPERATION, CW.SHUTDOWN], State.READY_TO_SWITCH_ON),    # 8
    ([CW.SHUTDOWN, CW.SWITCH_ON, CW.ENABLE_OPERATION, CW.DISABLE_VOLTAGE], State.SWITCH_ON_DISABLED),  # 9
    ([CW.SWITCH_ON], State.SWITCH_ON_DISABLED),              # not a transition from SWITCH_ON_DISABLED
    ([CW.ENABLE_OPERATION], State.SWITCH_ON_DISABLED),
    ([CW.SHUTDOWN, CW.ENABLE_OPERATION], State.READY_TO_SWITCH_ON),
])
def test_state_machine(words, final):
    d = make()
    assert d.state is State.SWITCH_ON_DISABLED
    for cw in words:
        d.control(cw)
    assert d.state is final


def test_enable_needs_csp_mode():
    d = make()
    d.control(CW.SHUTDOWN)
    d.control(CW.SWITCH_ON)
    d.control(CW.ENABLE_OPERATION, mode=1)          # profile position: not supported
    assert d.state is State.SWITCHED_ON
    d.control(CW.ENABLE_OPERATION, mode=MODE_CSP)
    assert d.state is State.OPERATION_ENABLED


def test_fault_reset_needs_rising_edge_and_clears():
    d = enabled()
    d.sync(0.0)                                      # no setpoint buffered
    assert (d.state, d.fault) == (State.FAULT, Fault.SYNC_WITHOUT_SETPOINT)
    d.control(CW.SHUTDOWN)                           # ignored in FAULT
    assert d.state is State.FAULT
    d.control(CW.FAULT_RESET)                        # 15: rising edge of bit 7
    assert (d.state, d.fault) == (State.SWITCH_ON_DISABLED, Fault.NONE)
    d2 = enabled()
    d2.control(CW.FAULT_RESET | CW.ENABLE_OPERATION)  # bit 7 set while not faulted: no transition
    d2.sync(0.0)
    d2.control(CW.FAULT_RESET)                       # bit 7 still high: no rising edge
    assert d2.state is State.FAULT


def test_setpoints_ignored_unless_enabled():
    d = make()
    d.setpoint(1, 50, True)
    d.sync(0.0)
    assert d.commanded == 1000 and d.state is State.SWITCH_ON_DISABLED


# --- each fault kind ------------------------------------------------------------------------------------------
def test_sequence_gap():
    d = enabled()
    d.setpoint(1, 5, True)
    d.setpoint(3, 5, True)                           # 2 is missing
    assert d.fault is Fault.SEQUENCE_GAP


@pytest.mark.parametrize("seq", [1, 0, 200])
def test_duplicate_or_out_of_order(seq):
    d = enabled()
    d.setpoint(1, 5, True)
    d.setpoint(2, 5, True)
    d.sync(TS)
    d.setpoint(3, 5, True)
    d.setpoint(seq, 5, True)                         # at or behind the last one (200 = 59 behind mod 256)
    assert d.fault is Fault.SEQUENCE_DUPLICATE


def test_crc_failure():
    d = enabled()
    d.setpoint(1, 5, False)
    assert d.fault is Fault.CRC


def test_sync_without_setpoint():
    d = enabled()
    d.setpoint(1, 5, True)
    d.sync(TS)
    d.sync(2 * TS)
    assert d.fault is Fault.SYNC_WITHOUT_SETPOINT and d.last_seq == 1


def test_sync_timeout_watchdog_three_periods():
    d = enabled()
    d.setpoint(1, 5, True)
    d.setpoint(2, 5, True)
    d.sync(0.0)
    assert not d.watchdog(2.9 * TS)
    assert d.watchdog(3.1 * TS)
    assert d.fault is Fault.SYNC_TIMEOUT
    d2 = enabled()
    d2.setpoint(1, 5, True)
    d2.setpoint(2, 5, True)
    d2.sync(0.0)
    d2.sync(3.5 * TS)                                # a late SYNC is a timeout too
    assert d2.fault is Fault.SYNC_TIMEOUT


def test_watchdog_set_by_controller():
    d = make()
    for cw in (CW.SHUTDOWN, CW.SWITCH_ON):
        d.control(cw)
    d.control(CW.ENABLE_OPERATION, MODE_CSP, 500)
    d.setpoint(1, 0, True)
    d.setpoint(2, 0, True)
    d.sync(0.0)
    assert not d.watchdog(0.4) and d.watchdog(0.51)


def test_setpoint_overrun():
    d = enabled()
    for seq in (1, 2, 3):
        d.setpoint(seq, 1, True)
    assert d.fault is Fault.SETPOINT_OVERRUN


def test_following_error_limit():
    d = enabled(limit=10.0, velocity_feedforward=0.0)
    feed(d, [100] * 50)                              # 0.1 m/s ramp: error 2 zeta v / wn = 796 counts > 10
    assert d.fault is Fault.FOLLOWING_ERROR


def test_position_range():
    d = Drive(1, TS, ServoConfig(), 1e9, position=2**31 - 10)
    for cw in (CW.SHUTDOWN, CW.SWITCH_ON, CW.ENABLE_OPERATION):
        d.control(cw)
    feed(d, [5, 5, 5])
    assert d.fault is Fault.POSITION_RANGE and d.commanded == 2**31 - 10 + 5


def test_faulted_drive_holds():
    d = enabled()
    feed(d, [7] * 10)
    d.setpoint(99, 1, True)                          # gap -> fault
    held = (d.commanded, d.actual, d.following_error, d.last_seq)
    d.setpoint(13, 100, True)
    d.sync(1.0)
    assert d.state is State.FAULT and (d.commanded, d.actual, d.following_error, d.last_seq) == held
    state, fault, seq, pos, ferr = decode_status(d.status())
    assert (state, fault, seq, pos, ferr) == (State.FAULT, Fault.SEQUENCE_GAP, held[3], held[1], held[2])


def test_sequence_wraps_mod_256():
    d = enabled()
    feed(d, [1] * 600)
    assert d.state is State.OPERATION_ENABLED and d.commanded == 1600 and d.last_seq == 600 % 256


# --- position loop ----------------------------------------------------------------------------------------
def _ode_error(incs: np.ndarray, cfg: ServoConfig) -> np.ndarray:
    """Following error at the end of each period from solve_ivp on x'' = wn^2 (c - x) + 2 z wn (f c' - x')."""
    wn = 2 * math.pi * cfg.natural_frequency_hz
    z, f = cfg.damping, cfg.velocity_feedforward
    c0 = 0.0
    x = np.array([0.0, 0.0])
    out = []
    for inc in incs:
        v = inc / TS

        def rhs(t, y, c0=c0, v=v):
            c = c0 + v * t
            return [y[1], wn * wn * (c - y[0]) + 2 * z * wn * (f * v - y[1])]

        sol = solve_ivp(rhs, (0.0, TS), x, rtol=1e-11, atol=1e-9, method="DOP853")
        x = sol.y[:, -1]
        c0 += inc
        out.append(c0 - x[0])
    return np.array(out)


@pytest.mark.parametrize("servo", [dict(), dict(velocity_feedforward=0.0), dict(damping=0.6, natural_frequency_hz=25)])
def test_loop_matches_ode(servo):
    cfg = ServoConfig(**servo)
    k = np.arange(300)
    incs = np.round(40 * np.sin(k / 30.0) ** 2 + 5).astype(int)
    d = Drive(1, TS, cfg, 1e9, 0)
    for cw in (CW.SHUTDOWN, CW.SWITCH_ON, CW.ENABLE_OPERATION):
        d.control(cw)
    errors = []
    d.setpoint(1, int(incs[0]), True)
    d.setpoint(2, int(incs[1]), True)
    for i in range(len(incs)):
        d.sync((i + 1) * TS)
        errors.append(d.e)
        if i + 2 < len(incs):
            d.setpoint((i + 3) & 0xFF, int(incs[i + 2]), True)
    ref = _ode_error(incs, cfg)
    np.testing.assert_allclose(errors, ref, atol=1e-6 * np.abs(ref).max())
    assert d.commanded == incs.sum()
    assert d.actual + d.following_error == d.commanded


def test_ramp_following_error_closed_form():
    """Steady ramp: e = 2 zeta (1 - f) v / wn; with full feed-forward 0."""
    v_counts = 50 / TS
    for f in (0.0, 0.5, 1.0):
        cfg = ServoConfig(velocity_feedforward=f)
        wn = 2 * math.pi * cfg.natural_frequency_hz
        d2 = Drive(1, TS, cfg, 1e9, 0)
        for cw in (CW.SHUTDOWN, CW.SWITCH_ON, CW.ENABLE_OPERATION):
            d2.control(cw)
        d2.setpoint(1, 50, True)
        d2.setpoint(2, 50, True)
        for k in range(1, 1500):
            d2.sync(k * TS)
            d2.setpoint((k + 2) & 0xFF, 50, True)
        assert d2.e == pytest.approx(2 * cfg.damping * (1 - f) * v_counts / wn, abs=1e-6)


def test_settles_to_exact_counts():
    d = enabled()
    feed(d, [30] * 200 + [0] * 200)
    assert d.following_error == 0 and d.actual == d.commanded == 1000 + 30 * 200
