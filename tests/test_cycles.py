"""Canned cycles against LinuxCNC's own regression output, plus invariants and LinuxCNC's errors."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

from cnc.gcode.cycles import (PLANES, Canon, CycleModal, Dwell, Move, PathMode, expand_cycle)
from cnc.gcode.fault import Fault

SHARED = Path(__file__).resolve().parent.parent / ".." / "shared"
INTERP = SHARED / "lcnc_interp"
GOLDEN = SHARED / "gcode_corpus" / "golden"

# The regression programs all share one shape (read off the .ngc files): per plane, the plane axis
# that stays at 1, the one that steps 1, 2, 3, and the drilling axis.
SHAPE = {"G17": ("X", "Y", "Z"), "G19": ("Y", "Z", "X"), "G18": ("X", "Z", "Y")}
CASES = [
    ("G81", "G19", "G98", INTERP / "g81__g19__g98" / "expected"),
    ("G81", "G19", "G99", INTERP / "g81__g19__g99" / "expected"),
    ("G84", "G17", "G98", INTERP / "g84__g17__g98" / "expected"),
    ("G84", "G17", "G99", INTERP / "g84__g17__g99" / "expected"),
    ("G84", "G18", "G98", INTERP / "g84__g18__g98" / "expected"),
    ("G84", "G19", "G98", INTERP / "g84__g19__g98" / "expected"),
    ("G84", "G19", "G99", INTERP / "g84__g19__g99" / "expected"),
    ("G81", "G18", "G98", GOLDEN / "lcnc_g81_g18_g98.rs274-expected.txt"),
]


def _fmt(v: float) -> str:
    return f"{v:.4f}"


def _traverse_text(kind: str, end) -> str:
    name = "STRAIGHT_TRAVERSE" if kind == "traverse" else "STRAIGHT_FEED"
    return f"{name}({', '.join(_fmt(v) for v in end)})"


def _event_text(ev) -> list[str]:
    if isinstance(ev, Move):
        return [_traverse_text(ev.kind, ev.end)]
    if isinstance(ev, Dwell):
        return [f"DWELL({_fmt(ev.seconds)})"]
    if isinstance(ev, Canon):
        return [ev.text]
    if isinstance(ev, PathMode):  # the regression programs run in G64 with no tolerance
        return ["SET_MOTION_CONTROL_MODE(CANON_EXACT_PATH)" if ev.exact
                else "SET_MOTION_CONTROL_MODE(CANON_CONTINUOUS, 0.000000)"]
    raise AssertionError(ev)


def _run_program(code: str, plane: str, retract: str) -> list[str]:
    """Drive expand_cycle through the regression program, as an interpreter would."""
    fixed, step, drill = SHAPE[plane]
    idx = {"X": 0, "Y": 1, "Z": 2}
    pos = (0.0,) * 6
    out: list[str] = []
    modal, previous = CycleModal(), None

    def g0(**axes):
        nonlocal pos, modal, previous
        p = list(pos)
        for k, v in axes.items():
            p[idx[k]] = v
        pos, modal, previous = tuple(p), modal.end_series(), "G0"
        out.append(_traverse_text("traverse", pos))

    def cycle(words, incremental=False):
        nonlocal pos, modal, previous
        res = expand_cycle(code, words, position=pos, plane=plane, retract=retract,
                           incremental=incremental, previous_motion=previous, modal=modal,
                           spindle_direction="cw", feed_rate=10.0)
        for ev in res.events:
            out.extend(_event_text(ev))
        pos, modal, previous = res.position, res.modal, code

    g0(**{fixed: 0.0, step: 0.0, drill: 2.0})
    for n, (bottom, r) in enumerate([(-1.0, 1.0), (0.5, 3.0), (4.0, 5.0)], start=1):
        cycle({fixed: 1.0, step: float(n), drill: bottom, "R": r})
    for n, (bottom, r) in enumerate([(-2.0, -1.0), (-2.5, 1.0), (-1.0, 3.0)], start=1):
        g0(**{fixed: 10.0 * n, step: 0.0, drill: 2.0})
        cycle({fixed: 1.0, step: 1.0, drill: bottom, "R": r, "L": 2.0}, incremental=True)
    return out


def _expected_calls(path: Path) -> list[str]:
    lines = [ln.split(None, 1)[1].strip() if ln.startswith(" N") or ln.startswith("N") else ln.strip()
             for ln in path.read_text().splitlines() if ln.strip()]
    start = next(i for i, ln in enumerate(lines) if ln.startswith("STRAIGHT_TRAVERSE"))
    end = lines.index('COMMENT("done")')
    return [ln for ln in lines[start:end]
            if not ln.startswith(("COMMENT(", "SET_NAIVECAM_TOLERANCE("))]


@pytest.mark.parametrize("code,plane,retract,path", CASES, ids=[c[3].parent.name if c[3].name == "expected"
                                                               else c[3].name for c in CASES])
def test_matches_linuxcnc_canon_output(code, plane, retract, path):
    if not path.is_file():
        pytest.skip(f"{path} absent")
    assert _run_program(code, plane, retract) == _expected_calls(path)


def _moves(res):
    return [ev for ev in res.events if isinstance(ev, Move)]


@settings(max_examples=150, deadline=None)
@given(code=st.sampled_from(["G73", "G81", "G82", "G83", "G85", "G86", "G87", "G89"]),
       plane=st.sampled_from(sorted(PLANES)), retract=st.sampled_from(["G98", "G99"]),
       start=st.tuples(*[st.integers(-20, 20)] * 3), hole=st.tuples(st.integers(-9, 9), st.integers(-9, 9)),
       r=st.integers(-5, 15), depth=st.integers(1, 20), q=st.integers(1, 7), repeats=st.integers(1, 4),
       incremental=st.booleans())
def test_every_hole_ends_at_the_clearance_level(code, plane, retract, start, hole, r, depth, q, repeats,
                                                incremental):
    """Each repeat ends at the retract level (R for G99, max(initial, R) for G98) over its hole;
    incremental repeats advance by the increment; nothing moves the other axes."""
    ia, ib, ic = PLANES[plane]
    letters = "XYZ"
    pos = tuple(float(v) for v in start) + (7.0, 8.0, 9.0)
    words = {letters[ia]: float(hole[0]), letters[ib]: float(hole[1]), "L": float(repeats),
             "P": 0.5, "Q": float(q) / 2, "I": 1.0, "J": -1.0, "K": 1.0}
    if incremental:
        words.update(R=float(r), **{letters[ic]: -float(depth)})
        r_abs = pos[ic] + r
    else:
        words.update(R=float(r), **{letters[ic]: float(r - depth)})
        r_abs = float(r)
    middle = {"G17": "K", "G19": "I", "G18": "J"}[plane]  # G87's back-bore top, above the bottom
    words[middle] = 0.5 if incremental else r_abs - depth + 0.5
    res = expand_cycle(code, words, position=pos, plane=plane, retract=retract,
                       incremental=incremental)
    clear = r_abs if retract == "G99" else max(pos[ic], r_abs)
    bottom = r_abs - depth
    moves = _moves(res)
    assert all(m.end[3:] == (7.0, 8.0, 9.0) for m in moves)
    holes = [(pos[ia] + k * hole[0], pos[ib] + k * hole[1]) if incremental else (hole[0], hole[1])
             for k in range(1, repeats + 1)]
    deepest = min(m.end[ic] for m in moves)
    assert deepest == pytest.approx(bottom)
    assert res.position[ic] == pytest.approx(clear)
    assert (res.position[ia], res.position[ib]) == pytest.approx(holes[-1])
    ends = [m for m in moves if m.end[ic] == pytest.approx(clear)
            and (m.end[ia], m.end[ib]) in [pytest.approx(h) for h in holes]]
    assert ends[-1] == moves[-1]
    if code != "G87":  # G87 bores at the hole but enters and leaves off-centre
        feeds = {(m.end[ia], m.end[ib]) for m in moves if m.kind == "feed"}
        assert feeds == {(float(h[0]), float(h[1])) for h in holes}
    # no move goes below the bottom; every feed is parallel to the drilling axis
    assert all(m.end[ic] >= bottom - 1e-12 for m in moves)
    prev = None
    for m in moves:
        if m.kind == "feed" and prev is not None:
            assert (m.end[ia], m.end[ib]) == (prev.end[ia], prev.end[ib])
        prev = m


def test_peck_depths_g83():
    """G83 Q2 from R=0 to Z-5 with back-off 0.5: feeds to -2, -4, then -5, back to R between."""
    res = expand_cycle("G83", {"X": 0.0, "Y": 0.0, "Z": -5.0, "R": 0.0, "Q": 2.0},
                       position=(0.0, 0.0, 10.0), peck_clearance=0.5)
    zs = [(m.kind, m.end[2]) for m in _moves(res)]
    assert zs == [("traverse", 10.0), ("traverse", 0.0), ("feed", -2.0), ("traverse", 0.0),
                  ("traverse", -1.5), ("feed", -4.0), ("traverse", 0.0), ("traverse", -3.5),
                  ("feed", -5.0), ("traverse", 10.0)]
    g73 = expand_cycle("G73", {"Z": -5.0, "R": 0.0, "Q": 2.0, "D": 0.25},
                       position=(0.0, 0.0, 10.0), peck_clearance=0.5)
    assert [m.end[2] for m in _moves(g73)][2:] == [-2.0, -1.75, -4.0, -3.75, -5.0, 10.0]


def test_modal_values_reused_in_a_series():
    first = expand_cycle("G82", {"X": 1.0, "Z": -1.0, "R": 1.0, "P": 0.3}, position=(0.0, 0.0, 5.0))
    again = expand_cycle("G82", {"X": 2.0}, position=first.position, previous_motion="G82",
                         modal=first.modal)
    assert [m.end for m in _moves(again)] == [(2.0, 0.0, 5.0), (2.0, 0.0, 1.0), (2.0, 0.0, -1.0),
                                              (2.0, 0.0, 5.0)]
    assert Dwell(0.3) in again.events
    # G99 in a series: the second hole starts at R but G98 would still return to the first level
    g99 = expand_cycle("G81", {"X": 1.0, "Z": -1.0, "R": 1.0}, position=(0.0, 0.0, 5.0), retract="G99")
    nxt = expand_cycle("G81", {"X": 2.0}, position=g99.position, previous_motion="G81",
                       modal=g99.modal, retract="G98")
    assert _moves(nxt)[-1].end == (2.0, 0.0, 5.0)


@pytest.mark.parametrize("code,words,kw,message,letter", [
    ("G81", {"X": 0.0, "Y": 0.0, "Z": -1.0, "R": 0.0, "A": 90.0}, {}, "Cannot put an a in canned cycle", "A"),
    ("G81", {"Z": -1.0, "R": 0.0, "B": 1.0}, {}, "Cannot put a b in canned cycle", "B"),
    ("G81", {"Z": -1.0, "R": 0.0, "W": 1.0}, {}, "Cannot put a W in a canned cycle in the XY plane", "W"),
    ("G81", {"Z": -1.0}, {}, "R clearance plane unspecified in cycle", None),
    ("G81", {"R": 1.0}, {}, "Z value unspecified in xy plane canned cycle", None),
    ("G81", {"R": 1.0}, {"plane": "G19"}, "X value unspecified in yz plane canned cycle", None),
    ("G81", {"Z": 2.0, "R": 1.0}, {}, "R less than z in cycle in xy plane", "R"),
    ("G81", {"Y": 2.0, "R": 1.0}, {"plane": "G18"}, "R less than y in cycle in xz plane", "R"),
    ("G81", {"Z": -1.0, "R": 1.0, "L": 0.0}, {}, "Cannot do zero repeats of cycle", "L"),
    ("G81", {"Z": -1.0, "R": 1.0, "L": 1.5}, {}, "Non integer value for integer", "L"),
    ("G81", {"Z": -1.0, "R": 1.0, "L": -2.0}, {}, "Negative l word used", "L"),
    ("G83", {"Z": -1.0, "R": 1.0}, {}, "Q word missing with g83", None),
    ("G73", {"Z": -1.0, "R": 1.0}, {}, "Q word missing with g73", None),
    ("G73", {"Z": -1.0, "R": 1.0, "Q": -1.0}, {}, "Negative or zero q value used", "Q"),
    ("G82", {"Z": -1.0, "R": 1.0}, {}, "Dwell time p word missing with g82", None),
    ("G87", {"Z": -1.0, "R": 1.0, "I": 1.0, "K": 1.0}, {}, "J word missing with g87", None),
    ("G84", {"Z": -1.0, "R": 1.0}, {"spindle_direction": "ccw"}, "Spindle turning counterclockwise in G84", None),
    ("G86", {"Z": -1.0, "R": 1.0, "P": 1.0}, {"spindle_direction": "off"}, "Spindle not turning in g86", None),
    ("G81", {"Z": -1.0, "R": 1.0}, {"feed_rate": 0.0}, "Cannot feed with zero feed rate", None),
    ("G81", {"Z": -1.0, "R": 1.0}, {"cutter_comp": True}, "Cannot use canned cycles with cutter compensation on", None),
    ("G83", {"Z": -1000.0, "R": 1.0, "Q": 0.001}, {"max_moves": 1000}, "more than 1000 moves", "Q"),
])
def test_linuxcnc_errors(code, words, kw, message, letter):
    with pytest.raises(Fault) as err:
        expand_cycle(code, words, position=(0.0, 0.0, 5.0), **kw)
    assert message in err.value.message and err.value.letter == letter


def test_lcnc_bad_case_a_in_canned_cycle():
    """bad/a-in-canned-cycle2.ngc: LinuxCNC's message is the file's first line."""
    path = INTERP / "bad" / "a-in-canned-cycle2.ngc"
    if not path.is_file():
        pytest.skip("../shared absent")
    message = path.read_text().splitlines()[0].lstrip(";").strip()
    with pytest.raises(Fault) as err:
        expand_cycle("G81", {"X": 0.0, "Y": 0.0, "Z": -1.0, "R": 0.0, "A": 90.0},
                     position=(0.0, 0.0, 0.0), feed_rate=12.0)
    assert err.value.message == message


def test_g74_is_g84_with_the_spindle_reversed():
    """Left-hand tapping: the same moves as G84, the spindle directions swapped."""
    words = {"X": 1.0, "Z": -1.0, "R": 1.0, "P": 0.5}
    g84 = expand_cycle("G84", words, position=(0.0, 0.0, 3.0), spindle_direction="cw")
    g74 = expand_cycle("G74", words, position=(0.0, 0.0, 3.0), spindle_direction="ccw")
    swap = {"START_SPINDLE_CLOCKWISE": "START_SPINDLE_COUNTERCLOCKWISE",
            "START_SPINDLE_COUNTERCLOCKWISE": "START_SPINDLE_CLOCKWISE"}
    assert g74.events == tuple(Canon(swap.get(e.name, e.name), e.args) if isinstance(e, Canon) else e
                               for e in g84.events)
    with pytest.raises(Fault, match="Spindle turning clockwise in G74"):
        expand_cycle("G74", words, position=(0.0, 0.0, 3.0), spindle_direction="cw")


def test_g88_and_g87_calls():
    g88 = expand_cycle("G88", {"Z": -1.0, "R": 1.0, "P": 2.0}, position=(0.0, 0.0, 3.0),
                       spindle_direction="ccw", exact_path=True)
    assert [e for e in g88.events if not isinstance(e, Move)] == [
        Dwell(2.0), Canon("STOP_SPINDLE_TURNING", (0,)), Canon("PROGRAM_STOP"),
        Canon("START_SPINDLE_COUNTERCLOCKWISE", (0,))]
    g87 = expand_cycle("G87", {"X": 1.0, "Y": 1.0, "Z": -2.0, "R": 1.0, "I": 0.5, "J": 0.0, "K": -1.0},
                       position=(0.0, 0.0, 3.0))
    assert [m.end for m in _moves(g87)] == [
        (1.0, 1.0, 3.0), (1.0, 1.0, 1.0), (1.5, 1.0, 1.0), (1.5, 1.0, -2.0), (1.0, 1.0, -2.0),
        (1.0, 1.0, -1.0), (1.0, 1.0, -2.0), (1.5, 1.0, -2.0), (1.5, 1.0, 3.0), (1.0, 1.0, 3.0)]
    assert Canon("ORIENT_SPINDLE", (0, 0.0, 2)).text == "ORIENT_SPINDLE(0, 0.0000, 2)"
