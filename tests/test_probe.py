"""G38.2-G38.5 against the simulated flat workpiece: the trip point in closed form (line/plane intersection),
LinuxCNC's result parameters #5061-#5066/#5070 and its messages, rest at the trip point in the post, and the
pcb2gcode auto-levelling program."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cnc.commands.canon import canon_lines
from cnc.config import Machine, machine_from_dict
from cnc.errors import InputError
from cnc.gcode import parse_text
from cnc.geometry import Dwell, Line
from cnc.post import iter_setpoints

CORPUS = Path(__file__).resolve().parents[2] / "shared" / "gcode_corpus"
PCB = CORPUS / "pcb2gcode_autolevel_linuxcnc_front.ngc"


def surface(z: float) -> Machine:
    return machine_from_dict({"probe": {"surface_z_mm": z}})


def printed(tmp_path: Path, text: str, machine: Machine | None = None) -> list[float]:
    """The numbers of the program's (PRINT,...) lines under cnc canon."""
    path = tmp_path / "p.ngc"
    path.write_text(text)
    out = canon_lines(path, machine)
    return [float(line.split("=")[1]) for line in out if line.startswith("v=")]


RESULT = "(PRINT,v=#5061)\n(PRINT,v=#5062)\n(PRINT,v=#5063)\n(PRINT,v=#5070)\n"


def test_g38_2_stops_on_the_surface_in_closed_form(tmp_path):
    # from (0, 0, 10) toward (30, 40, -10) with the top at Z 2: t = (10 - 2) / 20 = 0.4 -> (12, 16, 2)
    text = "G21 G90\nG0 X0 Y0 Z10\nG38.2 X30 Y40 Z-10 F300\n"
    items = parse_text(text, surface(2.0)).items
    probe, stop = items[-2:]
    assert isinstance(probe, Line) and isinstance(stop, Dwell) and stop.seconds == 0.0
    assert np.allclose(probe.end, [12.0, 16.0, 2.0], atol=1e-12) and probe.end[2] == 2.0
    assert probe.length == pytest.approx(0.4 * np.sqrt(30 ** 2 + 40 ** 2 + 20 ** 2), rel=1e-12)
    assert printed(tmp_path, text + RESULT, surface(2.0)) == [12.0, 16.0, 2.0, 1.0]


def test_results_in_program_units_and_work_system(tmp_path):
    # G54 at machine (10, 20, -5) mm, G20: the trip point (machine Z = 0.5 mm) read in inches from G54
    m = machine_from_dict({"probe": {"surface_z_mm": 0.5}, "offsets": {"G54": [10.0, 20.0, -5.0]}})
    text = "G20 G90 G54\nG0 X1 Y1 Z1\nG38.3 Z-1 F10\n" + RESULT
    x, y, z, tripped = printed(tmp_path, text, m)
    assert (x, y, tripped) == (1.0, 1.0, 1.0)
    assert z == pytest.approx((0.5 + 5.0) / 25.4, abs=5e-7)          # printed to 6 decimals


def test_g38_3_and_g38_5_without_change_end_at_the_programmed_point(tmp_path):
    text = "G21\nG0 Z10\nG38.3 X5 Z4 F100\n" + RESULT
    assert printed(tmp_path, text) == [5.0, 0.0, 4.0, 0.0]
    items = parse_text(text).items
    assert np.allclose(items[-2].end, [5.0, 0.0, 4.0])
    # G38.5 from below the top moving along it: never leaves contact
    assert printed(tmp_path, "G21\nG0 Z-1\nG38.5 X5 F100\n" + RESULT) == [5.0, 0.0, -1.0, 0.0]


def test_g38_4_leaves_contact_at_the_surface(tmp_path):
    # from 1 mm below the top (Z 0) up to Z 5: contact is lost at Z 0, a fifth of the way up... of 6 mm: 1/6
    text = "G21\nG0 X0 Y0 Z-1\nG38.4 X6 Z5 F100\n" + RESULT
    assert printed(tmp_path, text) == [1.0, 0.0, 0.0, 1.0]
    # G38.5 starting clear trips at once: no motion, the start is the result
    assert printed(tmp_path, "G21\nG0 X2 Z3\nG38.5 Z10 F100\n" + RESULT) == [2.0, 0.0, 3.0, 1.0]


@pytest.mark.parametrize("body, needle", [
    ("G0 Z5\nG38.2 Z1 F100", "G38.2 move finished without making contact."),
    ("G0 Z-1\nG38.4 X5 F100", "G38.4 move finished without breaking contact."),
    ("G0 Z0\nG38.2 Z-5 F100", "Probe is already tripped when starting G38.2 or G38.3 move"),
    ("G0 Z5\nG38.4 Z10 F100", "Probe is already clear when starting G38.4 or G38.5 move"),
    ("G0 Z5\nG38.2 Z5 F100", "Start point too close to probe point"),
    ("G0 Z5\nG38.2 Z-5", "Cannot probe with zero feed rate"),
    ("G0 Z5\nG38.2 F100", "All axes missing with motion code"),
    ("G0 Z5\nG41.1 D2\nG1 X5 F100\nG38.2 Z-5", "Cannot probe with cutter radius comp on"),
    ("G0 Z5\nG93\nG38.2 Z-5", "F word missing with inverse time G38.2 move"),
])
def test_linuxcnc_errors_name_the_line(body, needle):
    text = "G21\n" + body + "\n"
    with pytest.raises(InputError) as e:
        parse_text(text, file="p.ngc")
    assert needle in e.value.message and e.value.line == text.count("\n"), str(e.value)


def test_canon_prints_straight_probe_of_the_programmed_point(tmp_path):
    path = tmp_path / "p.ngc"
    path.write_text("G21\nG0 Z10\nG38.2 X1 Y2 Z-3 F100\nM2\n")
    calls = [line.strip().split(" ", 2)[-1] for line in canon_lines(path)]
    i = calls.index("TURN_PROBE_ON()")
    assert calls[i + 1:i + 3] == ["STRAIGHT_PROBE(1.0000, 2.0000, -3.0000, 0.0000, 0.0000, 0.0000)",
                                  "TURN_PROBE_OFF()"]


def test_post_comes_to_rest_at_the_trip_point():
    text = "G21 G64\nG0 X0 Y0 Z10\nG38.2 X30 Y40 Z-10 F3000\nG1 X50 Y40 Z5\nM2\n"
    m = surface(2.0)
    header, chunks = iter_setpoints(text.splitlines(keepends=True), m)
    pos = np.concatenate([c.position for c in chunks])
    hit = np.flatnonzero(np.all(np.abs(pos - [12.0, 16.0, 2.0]) < 1e-9, axis=1))
    assert hit.size >= 1                                   # the trip point is a setpoint, held exactly
    k = hit[0]
    # at rest there: from rest under the jerk limit J a period moves at most J Ts^3 / 6 along the path (it
    # would move feed * Ts = 0.05 mm if it passed through)
    step = m.motion.tangential_jerk_mm_s3 * m.period ** 3 / 6 * (1 + 1e-9)
    assert np.linalg.norm(pos[k + 1] - pos[k]) <= step and np.linalg.norm(pos[k] - pos[k - 1]) <= step
    assert np.abs(pos[-1] - [50.0, 40.0, 5.0]).max() < 1e-9


def test_config_rejects_bad_probe_keys():
    with pytest.raises(InputError, match="unknown key"):
        machine_from_dict({"probe": {"surface": 1.0}})
    with pytest.raises(InputError, match="outside its valid range"):
        machine_from_dict({"probe": {"surface_z_mm": 1e9}})


@pytest.mark.skipif(not PCB.exists(), reason="../shared/gcode_corpus absent")
def test_pcb2gcode_autolevel_cuts_relative_to_the_probed_surface(tmp_path):
    # the first G38.2 finds the top, 'G10 L20 P0 Z0' zeroes Z there; all 24 grid probes read #5063 = 0,
    # so every cut lies 0.04 in below the top, wherever the top is
    for top in (0.0, -1.5):
        program = parse_text(PCB.read_text(), surface(top), file=str(PCB))
        cut_z = min(min(s.start[2], s.end[2]) for s in program.items if isinstance(s, Line) and not s.rapid)
        assert cut_z == pytest.approx(top - 0.04 * 25.4, abs=1e-9)
        assert sum(isinstance(s, Dwell) and s.seconds == 0 for s in program.items) >= 25
    out = tmp_path / "out"
    run = [sys.executable, "-m", "cnc"]
    assert subprocess.run(run + ["post", str(PCB), "-o", str(out)], capture_output=True).returncode == 0
    assert subprocess.run(run + ["audit", str(out)], capture_output=True).returncode == 0


def test_probe_lifted_off_by_g38_5_slides_clear_along_the_surface(tmp_path):
    """A G38.5 stops where the contact is lost, so the probe then reads clear at the surface: a G38.3
    along the surface makes no contact (#5070 = 0) and a G38.2 down trips at once, on the surface (the
    loop of LinuxCNC's smartprobe.ngc, which never ended when the surface point read as contact)."""
    z, x = "(PRINT,v=#5070)\n(PRINT,v=#5063)\n", "(PRINT,v=#5070)\n(PRINT,v=#5061)\n"
    src = ("G21 F100\nG0 Z5\nG38.2 Z-5\nG38.5 Z5\n" + z + "G38.3 X10\n" + x + "G38.2 Z-5\n" + z
           + "G38.3 X20\n" + x + "M2\n")
    assert printed(tmp_path, src, surface(-2.0)) == [1.0, -2.0, 0.0, 10.0, 1.0, -2.0, 1.0, 10.0]
