"""End to end on the python-can virtual bus: controller + in-process drives, exact final counts, every fault kind,
--log replay, bus-load and field-width refusals. Every bus wait in the code under test has a timeout."""

from __future__ import annotations

import json
import re
import time
import uuid
from pathlib import Path

import can
import numpy as np
import pytest

from bus_synthetic import circle_stream, header, quintic_stream
from cnc.bus import Controller, Controlword, Fault, FieldOverflow, ServoNode, State
from cnc.bus.codec import (CONTROL_BASE, STATUS_BASE, SYNC_ID, decode_setpoint, decode_status,
                           encode_control, encode_setpoint, setpoint_id)
from cnc.cli import main
from cnc.config import Machine, machine_from_dict
from cnc.setpoints import SetpointChunk
from bus_sniffer import Sniffer

ROOT = Path(__file__).resolve().parents[1]
BUTTERFLY = ROOT / "gcode_samples" / "butterfly.nc"

# lines, arcs in G17 both ways, a helix, rapids; ends at X12.3456 Y-4.5 Z2 (counts 123456, -45000, 20000)
MIXED = """\
(mixed line / arc / helix program for the bus tests)
G21 G90 G17
G1 X10 Y0 F1200
G2 X20 Y0 I5 J0
G3 X20 Y10 I0 J5
G1 X5 Y10 Z-1
G2 X10 Y5 I0 J-5 Z-3
G0 Z2
G0 X12.3456 Y-4.5
M2
"""
MIXED_FINAL = [123456, -45000, 20000]


def chan() -> str:
    return f"test-{uuid.uuid4().hex}"


def run_cli(*argv: str) -> int:
    return main(["stream", *argv])


@pytest.fixture
def mixed(tmp_path: Path) -> Path:
    path = tmp_path / "mixed.nc"
    path.write_text(MIXED)
    return path


def stream_in_process(machine: Machine, hdr, chunks, **kw):
    c = chan()
    ctrl_bus = can.Bus(interface="virtual", channel=c)
    node = ServoNode(can.Bus(interface="virtual", channel=c), machine).start()
    try:
        return Controller(ctrl_bus, machine, **kw).stream(hdr, chunks), node
    finally:
        node.stop()
        node.bus.shutdown()
        ctrl_bus.shutdown()


def assert_exact(result, final, start=(0, 0, 0)):
    assert result.ok, result
    assert result.first_fault is None and not result.error
    for d, f, s in zip(result.drives, final, start):
        assert (d.actual, d.following_error, d.fault, d.exact) == (f, 0, "NONE", True)
        assert d.increment_sum == f - s                       # sum of streamed increments = final - initial
        assert d.last_period >= result.program_periods


# --- synthetic closed-form motions (the bus alone) ----------------------------------------------------------------
@pytest.mark.parametrize("chunk", [1, 37, 1000, 5000])
def test_quintic_point_to_point_exact(chunk):
    hdr, chunks = quintic_stream(1500, (25.0, -12.3457, 3.21), chunk=chunk)
    result, node = stream_in_process(Machine(), hdr, chunks)
    assert_exact(result, [250000, -123457, 32100])
    assert result.program_periods == 1500
    assert all(d.state is State.READY_TO_SWITCH_ON for d in node.drives.values())


def test_circle_exact_with_start_offset():
    machine = machine_from_dict({"axes": {"start_mm": [1.5, -2.0, 0.25]}})
    hdr0, chunks = circle_stream(2400, 20.0, z_mm=-4.0)
    start = np.array([15000, -20000, 2500])
    hdr = header((1.5, -2.0, 0.25))
    shifted = (SetpointChunk(c.k0, c.t, c.s, c.position, c.counts + start) for c in chunks)
    result, _ = stream_in_process(machine, hdr, shifted)
    assert_exact(result, list(start + [0, 0, -40000]), start)


def test_increment_overflow_refused_before_it_is_streamed():
    hdr = header()
    counts = np.zeros((40, 3), dtype=np.int64)
    counts[25:, 1] = 40000                                 # period 25: +40000 counts on Y, beyond int16
    chunk = SetpointChunk(0, np.arange(40) * 1e-3, np.zeros(40), counts / 1e4, counts)
    with pytest.raises(FieldOverflow, match="period 25: axis Y increment 40000"):
        stream_in_process(Machine(), hdr, iter([chunk]))


def test_planner_error_leaves_drives_ready_not_faulted():
    from cnc.errors import InputError

    c = chan()
    ctrl_bus = can.Bus(interface="virtual", channel=c)
    node = ServoNode(can.Bus(interface="virtual", channel=c), Machine()).start()
    hdr, chunks = quintic_stream(3000, (10.0, 0.0, 0.0), chunk=500)

    def failing():
        for i, ch in enumerate(chunks):
            if i == 3:
                time.sleep(0.2)        # the planner is slow here: the drives are enabled and streaming
                raise InputError("bad block", file="p.nc", line=7, col=1)
            yield ch

    try:
        with pytest.raises(InputError):
            Controller(ctrl_bus, machine_from_dict({"bus": {"prefill_periods": 0}})).stream(hdr, failing())
        states = [(d.state, d.fault) for d in node.drives.values()]
        assert states == [(State.READY_TO_SWITCH_ON, Fault.NONE)] * 3
        assert all(d.periods > 1000 for d in node.drives.values())     # they were streaming when it failed
    finally:
        node.stop()
        node.bus.shutdown()
        ctrl_bus.shutdown()


@pytest.mark.parametrize("break_it, message", [
    (lambda cs: [cs[0], cs[2]], "does not continue the stream"),
    (lambda cs: [SetpointChunk(0, c.t, c.s, c.position, c.counts + 1) for c in cs[:1]], "differs from the header"),
])
def test_broken_setpoint_stream_is_an_error(break_it, message):
    hdr, chunks = quintic_stream(300, (1.0, 1.0, 1.0), chunk=100)
    result, node = stream_in_process(Machine(), hdr, iter(break_it(list(chunks))))
    assert not result.ok and message in result.error
    assert all(d.fault is Fault.NONE for d in node.drives.values())


def test_drive_not_at_start_is_refused():
    hdr, chunks = quintic_stream(100, (1.0, 1.0, 1.0), start_mm=(1.0, 0.0, 0.0))
    result, _ = stream_in_process(Machine(), hdr, chunks)
    assert not result.ok and "drive X stands at 0 counts, the program starts at 10000" in result.error


def test_realtime_pacing_reports_lateness():
    # this shared 2-core VM stalls for milliseconds: the 3-period watchdog would (rightly) trip, so it is
    # relaxed here; this test is about the pacing and its statistics (tools/bench_stream.py measures them)
    machine = machine_from_dict({"servo": {"watchdog_periods": 2000}})
    hdr, chunks = quintic_stream(300, (2.0, 1.0, 0.0))
    result, _ = stream_in_process(machine, hdr, chunks, realtime=True)
    assert_exact(result, [20000, 10000, 0])
    t = result.timing
    assert t["realtime"] and t["lateness_median_us"] <= t["lateness_p99_us"] <= t["lateness_max_us"]
    assert t["elapsed_s"] >= (result.periods_sent - 1) * 1e-3     # never ahead of the absolute deadlines


def test_fd_frames_exact():
    machine = machine_from_dict({"bus": {"fd": True}})
    hdr, chunks = quintic_stream(800, (4.0, 5.0, -6.0))
    result, _ = stream_in_process(machine, hdr, chunks)
    assert_exact(result, [40000, 50000, -60000])


# --- the real pipeline through the command line --------------------------------------------------------------------
def _json(path: Path) -> dict:
    return json.loads(path.read_text())


def test_butterfly_streams_exact(tmp_path, capsys):
    if not BUTTERFLY.exists():
        pytest.skip("gcode_samples/butterfly.nc not written yet")
    out = tmp_path / "stream.json"
    assert run_cli(str(BUTTERFLY), "--channel", chan(), "--json", str(out)) == 0
    last = [line for line in BUTTERFLY.read_text().splitlines() if " X" in line][-1]
    x, y = (float(v) for v in re.findall(r"[XY](-?[\d.]+)", last))
    expect = [round(x * 1e4), round(y * 1e4), 0]          # clamped NURBS ends at its last control point
    data = _json(out)
    assert data["ok"] and data["first_fault"] is None
    assert [d["actual"] for d in data["drives"]] == expect
    assert [d["increment_sum"] for d in data["drives"]] == expect
    assert "result: OK" in capsys.readouterr().out


ROTARY = "G21 G90\nG1 X10 A90 F600\nG1 A-45 F3000\nG0 C12.5\nG3 X0 Y0 I-5 J0 C-30 F600\nM2\n"
# X, Y, Z in counts of 1e-4 mm; A, C in counts of 1e-3 deg: the program's end angles by hand
ROTARY_FINAL = {"X": 0, "Y": 0, "Z": 0, "A": -45000, "C": -30000}


@pytest.mark.parametrize("fd", [False, True])
def test_rotary_program_streams_one_drive_per_posted_axis(tmp_path, fd):
    prog = tmp_path / "rot.nc"
    prog.write_text(ROTARY)
    out = tmp_path / "s.json"
    assert run_cli(str(prog), "--channel", chan(), "--json", str(out), *(["--fd"] if fd else [])) == 0
    data = _json(out)
    assert data["ok"]
    drives = {d["axis"]: d for d in data["drives"]}
    assert {a: d["actual"] for a, d in drives.items()} == ROTARY_FINAL
    assert {a: d["increment_sum"] for a, d in drives.items()} == ROTARY_FINAL
    assert [drives[a]["node_id"] for a in "XYZAC"] == [1, 2, 3, 4, 6]      # A, B, C default to nodes 4, 5, 6
    post = tmp_path / "rot.post"
    assert main(["post", str(prog), "-o", str(post)]) == 0
    with np.load(post / "setpoints.npz") as z:                          # the servos end at the setpoints
        assert dict(zip(z["axes"], z["counts"][-1].tolist())) == ROTARY_FINAL


def test_servo_node_for_posted_rotary_axes():
    bus = can.Bus(interface="virtual", channel=chan())
    try:
        node = ServoNode(bus, Machine(), axes=("X", "Y", "Z", "C"))          # as cnc servo-sim --axes X,Y,Z,C
        assert {a: d.node_id for a, d in node.drives.items()} == {"X": 1, "Y": 2, "Z": 3, "C": 6}
        node = ServoNode(bus, machine_from_dict({"bus": {"node_ids": [7, 8, 9, 10, 11, 12]}}), axes=("B",),
                         posted=("X", "Y", "Z", "B"))
        assert node.drives["B"].node_id == 11
    finally:
        bus.shutdown()


def test_rotary_axis_without_a_node_id_is_refused(tmp_path, capsys):
    prog = tmp_path / "rot.nc"
    prog.write_text(ROTARY)
    toml = tmp_path / "m.toml"
    toml.write_text("[bus]\nnode_ids = [1, 2, 3]\n")
    assert run_cli(str(prog), "--channel", chan(), "--machine", str(toml), "--json", str(tmp_path / "s.json")) == 1
    assert "node_ids has no id for the rotary axis A" in capsys.readouterr().err


def test_mixed_program_streams_exact(mixed, tmp_path):
    out = tmp_path / "s.json"
    assert run_cli(str(mixed), "--channel", chan(), "--json", str(out)) == 0
    data = _json(out)
    assert data["ok"]
    assert [d["actual"] for d in data["drives"]] == MIXED_FINAL
    assert [d["following_error"] for d in data["drives"]] == [0, 0, 0]
    assert [d["increment_sum"] for d in data["drives"]] == MIXED_FINAL


def test_realtime_cli(tmp_path, capsys):
    program = tmp_path / "short.nc"
    program.write_text("G21 G90\nG1 X2 Y-1 F3000\nM2\n")
    cfg = tmp_path / "m.toml"        # relaxed watchdog: a virtual machine may stall (see test_realtime_pacing_reports_lateness)
    cfg.write_text("[servo]\nwatchdog_periods = 2000\n")
    out = tmp_path / "rt.json"
    assert run_cli(str(program), "--channel", chan(), "--realtime", "--machine", str(cfg), "--json", str(out)) == 0
    data = _json(out)
    assert data["ok"] and [d["actual"] for d in data["drives"]] == [20000, -10000, 0]
    assert data["timing"]["realtime"] and data["timing"]["missed_periods"] >= 0
    assert "lateness: median" in capsys.readouterr().out


def test_stream_json_default_beside_program(mixed):
    assert run_cli(str(mixed), "--channel", chan()) == 0
    assert _json(mixed.parent / "stream.json")["ok"]


@pytest.mark.parametrize("spec, fault", [
    ("drop=0.01,seed=3", Fault.SEQUENCE_GAP),
    ("corrupt=0.01,seed=4", Fault.CRC),
    ("duplicate=0.01,seed=5", Fault.SEQUENCE_DUPLICATE),
    ("delay=0.002,seed=6", Fault.SYNC_TIMEOUT),
])
def test_injected_fault_detected_with_its_code(mixed, tmp_path, spec, fault, capsys):
    out = tmp_path / "f.json"
    assert run_cli(str(mixed), "--channel", chan(), "--inject", spec, "--json", str(out)) == 3
    data = _json(out)
    first_period, kind = data["injected"][0]
    assert kind == spec.split("=")[0]
    assert not data["ok"] and data["first_fault"]["name"] == fault.name
    assert data["first_fault"]["code"] == int(fault)
    # the fault is the injected one: the drives applied every period before the injected frame
    assert first_period - 2 <= data["first_fault"]["period"] < first_period
    assert data["periods_sent"] <= first_period + 64                               # stopped at once
    assert data["program_periods"] is None or data["periods_sent"] < data["program_periods"]
    assert all(d["fault"] == fault.name for d in data["drives"])
    assert f"FAULT: drive X (node 1) {fault.name}" in capsys.readouterr().out


def test_no_drives_answering_exit_4(mixed, tmp_path, capsys):
    cfg = tmp_path / "m.toml"
    cfg.write_text("[bus]\nenable_timeout_s = 0.3\n")
    t0 = time.monotonic()
    assert run_cli(str(mixed), "--channel", chan(), "--no-servo", "--machine", str(cfg),
                   "--json", str(tmp_path / "s.json")) == 4
    assert time.monotonic() - t0 < 10
    out = capsys.readouterr().out
    assert "did not answer controlword 0x06 with READY_TO_SWITCH_ON within 0.3 s" in out
    assert "axis node" not in out                 # no drive table without a drive to list


def test_following_error_fault(mixed, tmp_path):
    cfg = tmp_path / "m.toml"
    cfg.write_text("[servo]\nfollowing_error_limit_mm = 0.01\nvelocity_feedforward = 0.0\n")
    out = tmp_path / "f.json"
    assert run_cli(str(mixed), "--channel", chan(), "--machine", str(cfg), "--json", str(out)) == 3
    assert _json(out)["first_fault"]["name"] == "FOLLOWING_ERROR"


# --- drive faults provoked with raw frames ---------------------------------------------------------------------------
class Raw:
    """A bare bus next to a ServoNode, to send frames by hand and read STATUS answers (with timeouts)."""

    def __init__(self) -> None:
        c = chan()
        self.bus = can.Bus(interface="virtual", channel=c)
        self.node = ServoNode(can.Bus(interface="virtual", channel=c), Machine()).start()

    def send(self, cob: int, data: bytes = b"") -> None:
        self.bus.send(can.Message(arbitration_id=cob, data=data, is_extended_id=False))

    def status(self, node: int = 1, timeout: float = 2.0) -> tuple:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            m = self.bus.recv(0.05)
            if m is not None and m.arbitration_id == STATUS_BASE + node:
                return decode_status(m.data)
        raise AssertionError("no STATUS within timeout")

    def enable(self) -> None:
        for cw in (Controlword.SHUTDOWN, Controlword.SWITCH_ON, Controlword.ENABLE_OPERATION):
            for n in (1, 2, 3):
                self.send(CONTROL_BASE + n, encode_control(cw))
        for _ in range(9):                                  # one STATUS answer per CONTROL frame
            assert self.bus.recv(2.0) is not None

    def close(self) -> None:
        self.node.stop()
        self.node.bus.shutdown()
        self.bus.shutdown()


def test_sync_without_setpoint_over_the_bus():
    raw = Raw()
    try:
        raw.enable()
        raw.send(SYNC_ID)
        state, fault, *_ = raw.status()
        assert (state, fault) == (State.FAULT, Fault.SYNC_WITHOUT_SETPOINT)
    finally:
        raw.close()


def test_sync_timeout_when_the_controller_falls_silent():
    raw = Raw()
    try:
        raw.enable()
        sp = setpoint_id(1)
        raw.send(sp, encode_setpoint([5, 0, 0], 1))
        raw.send(sp, encode_setpoint([5, 0, 0], 2))
        raw.send(SYNC_ID)
        state, fault, seq, pos, ferr = raw.status()         # default watchdog: 3 periods of 1 ms
        assert (state, fault, seq, pos + ferr) == (State.FAULT, Fault.SYNC_TIMEOUT, 1, 5)
    finally:
        raw.close()


# --- --log and replay ------------------------------------------------------------------------------------------------
def _by_id(frames) -> dict[int, list[bytes]]:
    out: dict[int, list[bytes]] = {}
    for m in frames:
        out.setdefault(m.arbitration_id, []).append(bytes(m.data))
    return out


@pytest.mark.parametrize("suffix", [".log", ".asc", ".blf"])
def test_log_replays_to_the_same_frames(mixed, tmp_path, suffix):
    c = chan()
    log = tmp_path / f"traffic{suffix}"
    sniffer = Sniffer(c)
    assert run_cli(str(mixed), "--channel", c, "--log", str(log), "--json", str(tmp_path / "s.json")) == 0
    seen = sniffer.stop()
    replayed = list(can.LogReader(str(log)))
    assert len(replayed) == len(seen) > 7000
    assert _by_id(replayed) == _by_id(seen)
    # the increments on the wire (all setpoint frames; the settle ones are zero) sum to the final counts
    total = np.zeros(3, dtype=np.int64)
    for data in _by_id(replayed)[setpoint_id(1)]:
        incs, _, ok = decode_setpoint(data)
        assert ok
        total += incs
    assert total.tolist() == MIXED_FINAL


# --- refusals and usage errors --------------------------------------------------------------------------------------
def test_bus_overload_refused(mixed, capsys):
    assert run_cli(str(mixed), "--channel", chan(), "--bitrate", "125000") == 1
    assert "bus overloaded" in capsys.readouterr().err


def test_bus_load_warning(mixed, tmp_path, capsys):
    assert run_cli(str(mixed), "--channel", chan(), "--bitrate", "250000", "--json", str(tmp_path / "s.json")) == 0
    assert "warning: high bus load" in capsys.readouterr().err


def test_high_resolution_needs_fd(mixed, tmp_path, capsys):
    cfg = tmp_path / "fine.toml"
    cfg.write_text("[axes]\ncounts_per_mm = [1000000, 1000000, 1000000]\n"
                   "[servo]\nfollowing_error_limit_mm = 0.032\n")
    assert run_cli(str(mixed), "--channel", chan(), "--machine", str(cfg)) == 1
    assert "use --fd" in capsys.readouterr().err
    out = tmp_path / "fd.json"
    assert run_cli(str(mixed), "--channel", chan(), "--machine", str(cfg), "--fd", "--json", str(out)) == 0
    assert [d["actual"] for d in _json(out)["drives"]] == [v * 100 for v in MIXED_FINAL]


@pytest.mark.parametrize("toml, message", [
    ("[bus]\nbitrat = 500000\n", "unknown key(s) in [bus]: bitrat"),
    ("[bus]\nwindow = 200\n", "window = 200 is outside its valid range 2 .. 127"),
    ("[bus]\nwindow = 12\n", "window must lie in 2 x status_every .. 127"),
    ("[bus]\nnode_ids = [1, 1, 2]\n", "node_ids must be distinct"),
    ("[servo]\nfollowing_error_limit_mm = 5.0\n", "fit the int16 following-error field"),
    ("[servo]\nwatchdog_periods = 2.5\n", "watchdog_periods must be int"),
])
def test_bad_bus_config_is_input_error(mixed, tmp_path, capsys, toml, message):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(toml)
    assert run_cli(str(mixed), "--channel", chan(), "--machine", str(cfg)) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"cnc: {cfg}:") and message in err


@pytest.mark.parametrize("argv", [["--inject", "drop=2"], ["--inject", "bogus=0.1"], ["--log", "x.txt"],
                                  ["--inject", "drop=0.1,drop=0.2"],
                                  ["--bitrate", "abc"]])
def test_usage_errors_exit_2(mixed, argv):
    try:
        rc = run_cli(str(mixed), "--channel", chan(), *argv)
    except SystemExit as exc:                     # argparse type errors
        rc = exc.code
    assert rc == 2
