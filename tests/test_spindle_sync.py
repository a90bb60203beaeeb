"""G33, G33.1 and G76 canonical calls against LinuxCNC's regression output and closed forms."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from cnc.gcode.cycles import Move
from cnc.gcode.fault import Fault
from cnc.gcode.spindle_sync import REFUSAL, SpeedFeedSync, expand_g33, expand_g33_1, expand_g76

INTERP = Path(__file__).resolve().parent.parent / ".." / "shared" / "lcnc_interp"


def _text(ev) -> str:
    if isinstance(ev, Move):
        name = "STRAIGHT_TRAVERSE" if ev.kind == "traverse" else "STRAIGHT_FEED"
        return f"{name}({', '.join(f'{v:.4f}' for v in ev.end)})"
    return ev.text


def _expected(case: str) -> list[str]:
    path = INTERP / case / "expected"
    if not path.is_file():
        pytest.skip(f"{path} absent")
    return [ln.split(None, 1)[1] if ln.lstrip().startswith("N") else ln.strip()
            for ln in path.read_text().splitlines() if ln.strip()]


def test_g76_matches_linuxcnc():
    """g76 case: g0 z.2 x.2, then g76 p.05 z-.5 i-.075 j.008 k.045 h3 r2.0 q29.5 e.05 l2."""
    lines = _expected("g76")
    start = lines.index("STRAIGHT_TRAVERSE(0.2000, 0.0000, 0.2000, 0.0000, 0.0000, 0.0000)") + 1
    start = next(n for n in range(start, len(lines)) if not lines[n].startswith("COMMENT("))
    end = lines.index("STRAIGHT_TRAVERSE(0.5000, 0.0000, -0.5000, 0.0000, 0.0000, 0.0000)")
    words = {"P": 0.05, "Z": -0.5, "I": -0.075, "J": 0.008, "K": 0.045, "H": 3.0, "R": 2.0,
             "Q": 29.5, "E": 0.05, "L": 2.0}
    pos = (0.2, 0.0, 0.2, 0.0, 0.0, 0.0)
    events = expand_g76(words, pos, (0.2, 0.0, -0.5, 0.0, 0.0, 0.0))
    assert [_text(e) for e in events] == lines[start:end]


def test_g76_depths_reach_the_thread_depth():
    """Every pass starts and ends on the safe line; the deepest cut is I + K from the drive line,
    the first J + I, and the final pass is repeated H + 1 times."""
    words = {"P": 1.5, "I": -1.0, "J": 0.2, "K": 1.0, "H": 2.0}
    events = expand_g76(words, (10.0, 0.0, 5.0), (10.0, 0.0, -20.0))
    feeds = [e.end[0] for e in events if isinstance(e, Move) and e.kind == "feed"]
    assert feeds[0] == pytest.approx(10.0 - 1.2) and min(feeds) == pytest.approx(10.0 - 2.0)
    assert feeds.count(min(feeds)) == 3
    assert events[-1] == Move("traverse", (10.0, 0.0, -20.0))


def test_g33_and_g33_1_match_linuxcnc():
    lines = _expected("g33.1")
    n = lines.index("START_SPEED_FEED_SYNC(0.100000,0)")
    got = [_text(e) for e in expand_g33_1((0.0, 0.0, -1.2), 0.1)]
    assert got == lines[n:n + 3]
    assert expand_g33((1.0, 0.0, -2.0), 1.25) == [SpeedFeedSync(1.25), Move("feed", (1.0, 0.0, -2.0)),
                                                  SpeedFeedSync(None)]


@pytest.mark.parametrize("words,kw,message", [
    ({"I": -1.0, "J": 0.1, "K": 1.0}, {}, "P word missing with G76"),
    ({"P": 1.0, "I": -1.0, "K": 1.0}, {}, "I J or K words missing with G76"),
    ({"P": 1.0, "I": 0.0, "J": 0.1, "K": 1.0}, {}, "In G76, I must not be 0"),
    ({"P": 1.0, "I": -1.0, "J": 0.0, "K": 1.0}, {}, "In G76, J must be greater than 0"),
    ({"P": 1.0, "I": -1.0, "J": 1.0, "K": 1.0}, {}, "In G76, K must be greater than J"),
    ({"P": 1.0, "I": -1.0, "J": 0.1, "K": 1.0}, {"spindle_direction": "off"},
     "Chosen spindle (0) not turning in G76"),
])
def test_g76_errors(words, kw, message):
    with pytest.raises(Fault) as err:
        expand_g76(words, (1.0, 0.0, 0.0), (1.0, 0.0, -5.0), **kw)
    assert err.value.message == message


def test_refusal_message():
    assert REFUSAL.format(code="G76").startswith("G76: spindle-synchronized motion")
    with pytest.raises(Fault, match="Spindle not turning in G33"):
        expand_g33((0.0, 0.0, 1.0), 1.0, spindle_direction="off")
