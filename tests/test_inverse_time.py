"""G93 inverse-time feed: a move with F=f takes 1/f minutes, so its feed is length * f per minute
(closed form); the F word is required on every G1/G2/G3 (LinuxCNC's errors); G94 returns to units
per minute and, as in LinuxCNC, forgets the feed."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cnc.commands.canon import canon_lines
from cnc.config import Machine
from cnc.errors import InputError
from cnc.gcode import parse_text
from cnc.post import iter_setpoints


def test_line_and_arc_feeds_are_length_times_f():
    prog = parse_text("G21 G90\nG0 X0 Y0\nG93\nG1 X30 Y40 F2\nG2 X60 Y10 I30 J0 F1\nG91 G1 Z-5 F12\n")
    line, arc, plunge = prog.items
    assert line.feed == pytest.approx(50.0 * 2 / 60)            # 50 mm in 1/2 min
    # clockwise from 180 deg to 270 deg about (60, 40): three quarters of a 30 mm circle, in 1 min
    assert arc.feed == pytest.approx(30.0 * 1.5 * math.pi / 60)
    assert plunge.feed == pytest.approx(5.0 * 12 / 60)


def test_inch_move_takes_the_same_time():
    # the time does not depend on the units: 2 in at F3 is 2*25.4 mm in 20 s
    (seg,) = parse_text("G20 G93 G1 X2 F3\n").items
    assert seg.length / seg.feed == pytest.approx(20.0)


def test_posted_move_takes_60_over_f_seconds():
    f, length = 2.0, 50.0
    header, chunks = iter_setpoints([f"G21 G93 G1 X{length} F{f}", "M2"], Machine())
    chunks = list(chunks)
    t = np.concatenate([c.t for c in chunks])
    s = np.concatenate([c.s for c in chunks])
    assert s[-1] == pytest.approx(length)
    # at 1.67 mm/s the S-curve ramps cost a few ms; the move itself takes exactly 60/f s at the feed
    assert 60.0 / f <= t[-1] <= 60.0 / f + 0.05


@pytest.mark.parametrize("text, message, line, col", [
    ("G93\nG1 X10 F1\nG1 X20\n", "F word missing with inverse time g1 move", 3, 4),
    ("G93\nG1 X10 F1\nG3 X0 Y10 R10\n", "F word missing with inverse time arc move", 3, 4),
    ("G93\nG81 X1 Y1 Z-1 R1 F10\n", "Cannot use inverse time feed with canned cycles", 2, 1),
])
def test_linuxcnc_errors_name_the_line(text, message, line, col):
    with pytest.raises(InputError) as e:
        parse_text(text)
    assert (e.value.message, e.value.line, e.value.col) == (message, line, col)


def test_g94_forgets_the_feed():
    with pytest.raises(InputError, match="feed rate 0"):
        parse_text("G1 X1 F100\nG94\nG1 X2\n")


def test_canon_prints_the_rate_of_each_move(tmp_path: Path):
    # LinuxCNC: G93 prints SET_FEED_MODE(0, 0); each move's SET_FEED_RATE is length * F; a move of
    # length 0 gets 0.1
    p = tmp_path / "g93.ngc"
    p.write_text("G21\nG93\nG1 X3 Y4 F10\nG1 X3 Y4 F10\nG94\nM2\n")
    calls = [" ".join(c.split()[2:]) for c in canon_lines(p)]
    k = calls.index('COMMENT("interpreter: feed mode set to inverse time")')
    assert calls[k:k + 6] == [
        'COMMENT("interpreter: feed mode set to inverse time")', "SET_FEED_MODE(0, 0)",
        "SET_FEED_RATE(50.0000)", "STRAIGHT_FEED(3.0000, 4.0000, 0.0000, 0.0000, 0.0000, 0.0000)",
        "SET_FEED_RATE(0.1000)", "STRAIGHT_FEED(3.0000, 4.0000, 0.0000, 0.0000, 0.0000, 0.0000)"]
    assert calls[k + 6:k + 9] == ['COMMENT("interpreter: feed mode set to units per minute")',
                                  "SET_FEED_MODE(0, 0)", "SET_FEED_RATE(0.0000)"]
