"""Cross-process: ``cnc servo-sim`` and ``cnc stream --no-servo`` in two processes, bridged by python-can-remote
bound to 127.0.0.1; the result must be the same exact counts as the in-process stream. Every wait has a timeout."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("can_remote")

from netutil import free_port, wait_listening  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PROGRAM = """\
G21 G90 G17
G1 X8 Y0 F1500
G2 X16 Y0 I4 J0
G3 X16 Y8 I0 J4 Z-2
G0 X-3.2109 Y7.5 Z1
M2
"""
FINAL = [-32109, 75000, 10000]


def test_servo_sim_and_stream_in_two_processes(tmp_path):
    program = tmp_path / "p.nc"
    program.write_text(PROGRAM)
    port = free_port()
    url = f"ws://127.0.0.1:{port}/"
    server = subprocess.Popen([sys.executable, "-m", "can_remote", "-i", "virtual", "-c", f"remote{port}",
                               "-H", "127.0.0.1", "-p", str(port)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    sim = None
    try:
        wait_listening(port, 15.0)
        sim = subprocess.Popen([sys.executable, "-m", "cnc", "servo-sim", "--interface", "remote",
                                "--channel", url, "--axes", "X,Y,Z", "--timeout", "30"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
        line = sim.stdout.readline()                  # "servo-sim: drives ..." once the bus is open
        assert line.startswith("servo-sim: drives X (node 1), Y (node 2), Z (node 3)"), line
        remote_json = tmp_path / "remote.json"
        stream = subprocess.run([sys.executable, "-m", "cnc", "stream", str(program), "--no-servo",
                                 "--interface", "remote", "--channel", url, "--json", str(remote_json)],
                                capture_output=True, text=True, timeout=60, cwd=ROOT)
        assert stream.returncode == 0, stream.stdout + stream.stderr
        sim.send_signal(signal.SIGINT)               # Ctrl-C: the simulator prints its final positions
        out, err = sim.communicate(timeout=30)
        assert sim.returncode == 0, err
    finally:
        for p in (sim, server):
            if p is not None and p.poll() is None:
                p.terminate()
                p.wait(10)
    remote = json.loads(remote_json.read_text())
    assert remote["ok"] and [d["actual"] for d in remote["drives"]] == FINAL
    # the drive process's own view: the same final counts, state changes printed
    for axis, counts in zip("XYZ", FINAL):
        assert f"{axis} node {'XYZ'.index(axis) + 1}: final position {counts} counts" in out
    assert "X node 1: SWITCHED_ON -> OPERATION_ENABLED" in out
    # same exact result as the in-process stream of the same program
    local_json = tmp_path / "local.json"
    from cnc.cli import main
    assert main(["stream", str(program), "--channel", f"local{port}", "--json", str(local_json)]) == 0
    local_data = json.loads(local_json.read_text())
    keys = ("actual", "following_error", "planned_final", "increment_sum")
    assert [[d[k] for k in keys] for d in local_data["drives"]] == [[d[k] for k in keys] for d in remote["drives"]]
    assert local_data["program_periods"] == remote["program_periods"]
