"""The setpoint frame layout is the machine's: drives set up once for every machine axis (as
``cnc servo-sim --axes X,Y,Z,A,B,C,U,V,W``) receive a program that moves only some of them."""

from __future__ import annotations

import json
import uuid
from pathlib import Path

import can
import numpy as np
import pytest

from cnc.bus import ServoNode
from cnc.bus.config import setpoint_frames
from cnc.cli import main
from cnc.config import Machine

EVERY = ("X", "Y", "Z", "A", "B", "C", "U", "V", "W")

# The program's end positions by hand: X, Y, Z, U, V, W in counts of 1e-4 mm, A, B, C of 1e-3 deg.
PROGRAMS = {
    "b": ("G21 G90\nG1 X5 B30 F600\nG1 X2 B-15\nM2\n", {"X": 20000, "Y": 0, "Z": 0, "B": -15000}),
    "w": ("G21 G90\nG1 X1 W2 F600\nG1 Y-3 W0.5\nM2\n", {"X": 10000, "Y": -30000, "Z": 0, "W": 5000}),
    "a_u": ("G21 G90\nG1 A10 U1 F600\nG1 Z-1 A5\nM2\n", {"X": 0, "Y": 0, "Z": -10000, "A": 5000, "U": 10000}),
}


def test_frames_follow_the_machine_axes():
    # classic frame = 3 int16 fields; COB-ID 0x200 + node id of the frame's first machine axis (X 1, A 4, U 7)
    assert setpoint_frames(Machine(), ("X", "Y", "Z"), False) == [(0x201, ((0, 0), (1, 1), (2, 2)))]
    assert setpoint_frames(Machine(), ("X", "Y", "Z", "B"), False) == [
        (0x201, ((0, 0), (1, 1), (2, 2))), (0x204, ((1, 3),))]
    assert setpoint_frames(Machine(), ("X", "Y", "Z", "W"), False) == [
        (0x201, ((0, 0), (1, 1), (2, 2))), (0x207, ((2, 3),))]
    # CAN FD: 7 int32 fields, X..V in the first frame (0x401), W in field 1 of the second (first axis V, node 8)
    assert setpoint_frames(Machine(), ("X", "Y", "Z", "C", "W"), True) == [
        (0x401, ((0, 0), (1, 1), (2, 2), (5, 3))), (0x408, ((1, 4),))]


@pytest.mark.parametrize("name", sorted(PROGRAMS))
def test_program_on_some_axes_reaches_drives_of_all_axes(tmp_path: Path, name: str, capsys):
    text, final = PROGRAMS[name]
    prog = tmp_path / f"{name}.nc"
    prog.write_text(text)
    channel = f"layout-{uuid.uuid4().hex}"
    node = ServoNode(can.Bus(interface="virtual", channel=channel), Machine(), axes=EVERY).start()
    try:
        out = tmp_path / "s.json"
        rc = main(["stream", str(prog), "--no-servo", "--channel", channel, "--json", str(out)])
    finally:
        node.stop()
        node.bus.shutdown()
    assert rc == 0, capsys.readouterr()
    data = json.loads(out.read_text())
    assert data["ok"]
    assert {d["axis"]: d["actual"] for d in data["drives"]} == final
    # the drives themselves: the moved ones at the program's end, every other one untouched and not faulted
    for a, d in node.drives.items():
        assert (d.actual, d.following_error, d.fault.name) == (final.get(a, 0), 0, "NONE"), a
    post = tmp_path / f"{name}.post"
    assert main(["post", str(prog), "-o", str(post)]) == 0
    with np.load(post / "setpoints.npz") as z:
        assert dict(zip(z["axes"], z["counts"][-1].tolist())) == final
