"""Cutter radius compensation against LinuxCNC's regression output, closed forms and its errors."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

from cnc.gcode.cutter_comp import Arc, CutterComp, Line
from cnc.gcode.fault import Fault

SHARED = Path(__file__).resolve().parent.parent / ".." / "shared"
INTERP = SHARED / "lcnc_interp"
PRINTED = 0.5e-4 + 1e-9  # rs274 prints 4 decimals: the printed value is within half a unit
WORD = re.compile(r"([A-Z])\s*(#\d+|[-+]?[\d.]+)")
PLANE_IDX = {"G17": (0, 1), "G18": (2, 0)}  # plane (first, second) axes


def _text(rec, plane: str) -> str:
    """A record as rs274 -g prints it (ARC_FEED in the plane's axis order)."""
    if isinstance(rec, str):
        return rec
    nums = ", ".join(f"{v:.4f}" for v in rec.end[:6])
    if isinstance(rec, Line):
        return f"{'STRAIGHT_TRAVERSE' if rec.rapid else 'STRAIGHT_FEED'}({nums})"
    i, j = PLANE_IDX[plane]
    k = 3 - i - j
    e = rec.end
    fields = [f"{e[i]:.4f}", f"{e[j]:.4f}", f"{rec.center[0]:.4f}", f"{rec.center[1]:.4f}",
              str(rec.turn), f"{e[k]:.4f}"] + [f"{v:.4f}" for v in e[3:6]]
    return f"ARC_FEED({', '.join(fields)})"


class _Run:
    """A tiny driver for the regression programs' plain subset (the interpreter's job, by hand):
    G0/G1/G2/G3 with X Y Z and I J K offsets, F, G17/G18, G41.1/G42.1 D, G40, subroutines called
    with one parameter, and ``O if [#n NE 0]`` around the G41.1."""

    def __init__(self, units: str, diameters: dict[int, float] | None = None,
                 orientations: dict[int, int] | None = None) -> None:
        self.diameters = diameters or {}
        self.orientations = orientations or {}
        self.tool = self.selected = 0
        self.pos = (0.0,) * 6
        self.plane = "G17"
        self.comp = CutterComp(self.pos, units=units)
        self.motion = "G0"
        self.params: dict[int, float] = {}
        self.out: list[str] = []

    def emit(self, recs) -> None:
        self.out.extend(_text(rec, self.plane) for rec in recs)

    def value(self, text: str) -> float:
        return self.params[int(text[1:])] if text.startswith("#") else float(text)

    def block(self, line: str) -> None:
        line = line.split(";")[0].upper()
        line = re.sub(r"\(.*?\)", "", line)
        words = [(a, self.value(v)) for a, v in WORD.findall(line)]
        g = [v for a, v in words if a == "G"]
        vals = {a: v for a, v in words if a != "G"}
        for code in g:
            if code in (17, 18):
                self.plane = f"G{int(code)}"
                self.comp.select_plane(self.plane)
        if "F" in vals:
            self.emit(self.comp.other(f"SET_FEED_RATE({vals['F']:.4f})"))
        if 40 in g:
            self.emit(self.comp.off())
        if "T" in vals:
            self.selected = int(vals["T"])
        if vals.get("M") == 6:
            self.tool = self.selected
        for code in g:
            if code in (41.1, 42.1):
                self.emit(self.comp.on("left" if code == 41.1 else "right", vals["D"]))
            if code in (41, 42):  # D names a tool; without it, the tool in the spindle
                tool = int(vals["D"]) if "D" in vals else self.tool
                self.emit(self.comp.on("left" if code == 41 else "right",
                                       self.diameters.get(tool, 0.0), self.orientations.get(tool, 0)))
        for code in g:
            if code in (0, 1, 2, 3):
                self.motion = f"G{int(code)}"
        if not any(a in vals for a in ("XYZ" if self.motion in ("G0", "G1") else "XYZIJK")):
            return
        end = list(self.pos)
        for n, a in enumerate("XYZ"):
            if a in vals:
                end[n] = vals[a]
        end = tuple(end)
        if self.motion in ("G0", "G1"):
            self.emit(self.comp.line(end, rapid=self.motion == "G0"))
        else:
            i, j = PLANE_IDX[self.plane]
            off = {"G17": ("I", "J"), "G18": ("K", "I")}[self.plane]
            if "R" in vals:
                center = _r_centre(self.pos[i], self.pos[j], end[i], end[j], vals["R"],
                                   self.motion == "G2")
            else:
                center = (self.pos[i] + vals.get(off[0], 0.0), self.pos[j] + vals.get(off[1], 0.0))
            self.emit(self.comp.arc(end, center, 1 if self.motion == "G3" else -1))
        self.pos = end

    def program(self, text: str) -> list[str]:
        subs: dict[str, list[str]] = {}
        top: list[str] = []
        current = None
        for raw in text.splitlines():
            line = raw.strip()
            m = re.match(r"(?i)o(\d+)\s+(sub|endsub)", line)
            if m:
                current = m.group(1) if m.group(2).lower() == "sub" else None
                subs.setdefault(m.group(1), []) if current else None
                continue
            (subs[current] if current else top).append(line)
        self.run(top, subs)
        self.emit(self.comp.flush())
        return self.out

    def run(self, lines: list[str], subs) -> None:
        skipping = False
        for line in lines:
            m = re.match(r"(?i)o(\d+)\s+call\s*(?:\[([-+.\d]+)\])?", line)
            if m:
                if m.group(2) is not None:
                    self.params[1] = float(m.group(2))
                self.run(subs[m.group(1)], subs)
                continue
            m = re.match(r"#(\d+)\s*=\s*([-+.\d]+)", line)
            if m:
                self.params[int(m.group(1))] = float(m.group(2))
                continue
            m = re.match(r"(?i)o\d+\s+if\s*\[#(\d+)\s+NE\s+0\]", line)
            if m:
                skipping = self.params[int(m.group(1))] == 0
                continue
            if re.match(r"(?i)o\d+\s+endif", line):
                skipping = False
                continue
            if not skipping and line:
                self.block(line)


def _r_centre(x0, y0, x1, y1, radius, clockwise):
    """The centre of an R-format arc (the smaller arc for R > 0, the larger for R < 0)."""
    half = math.hypot(x1 - x0, y1 - y0) / 2
    half = min(half, abs(radius))
    side = -1.0 if clockwise == (radius > 0) else 1.0
    theta = math.atan2(y1 - y0, x1 - x0) + side * math.pi / 2
    offset = abs(radius) * math.cos(math.asin(half / abs(radius)))
    return (x0 + x1) / 2 + offset * math.cos(theta), (y0 + y1) / 2 + offset * math.sin(theta)


def _calls(lines):
    """(name, numbers) of the motion and feed-rate calls, from the first motion to the last."""
    keep = ("STRAIGHT_TRAVERSE", "STRAIGHT_FEED", "ARC_FEED", "SET_FEED_RATE")
    parsed = []
    for ln in lines:
        m = re.match(r"\s*(?:N\.+\s+)?([A-Z_]+)\((.*)\)\s*$", ln)
        if m and m.group(1) in keep:
            parsed.append((m.group(1), [float(v) for v in re.findall(r"-?\d+(?:\.\d+)?", m.group(2))]))
    first = next(n for n, c in enumerate(parsed) if c[0] != "SET_FEED_RATE")
    last = max(n for n, c in enumerate(parsed) if c[0] != "SET_FEED_RATE")
    return parsed[first:last + 1]


def _compare(mine, theirs):
    assert [c[0] for c in mine] == [c[0] for c in theirs]
    for n, ((name, a), (_, b)) in enumerate(zip(mine, theirs)):
        assert len(a) == len(b), (n, name)
        for u, v in zip(a, b):
            assert abs(u - v) <= PRINTED, (n, name, a, b)


@pytest.mark.parametrize("case,units", [("crazy-paths", "mm"), ("inside-corners", "in")])
def test_matches_linuxcnc_canon_output(case, units):
    folder = INTERP / case
    if not folder.is_dir():
        pytest.skip(f"{folder} absent")
    mine = _Run(units).program((folder / "test.ngc").read_text())
    _compare(_calls(mine), _calls((folder / "expected").read_text().splitlines()))


def test_gmoccapy_circles_offset_by_the_tool_radius():
    """lcnc_gmoccapy_comp.ngc (corpus): two full circles of radius 20 and 15 about (50, 50) cut
    with G41 (tool inside) by tools of diameter 6 and 2: compensated radii 17 and 14."""
    path = SHARED / "gcode_corpus" / "lcnc_gmoccapy_comp.ngc"
    if not path.is_file():
        pytest.skip("../shared absent")
    run = _Run("mm", diameters={3: 6.0, 1: 2.0})
    run.program(path.read_text())
    circles = []
    for ln in run.out:
        m = re.match(r"ARC_FEED\((.*)\)", ln)
        if m:
            e1, e2, c1, c2, turn = [float(v) for v in m.group(1).split(", ")[:5]]
            if (c1, c2) == (50.0, 50.0):
                circles.append(round(math.hypot(e1 - c1, e2 - c2), 4))
    assert circles == [17.0, 14.0]


def test_lcnc_bad_arc_exit():
    """bad/ccomp-arcexit.ngc: the move after G40 must be straight; LinuxCNC's message is line 1."""
    path = INTERP / "bad" / "ccomp-arcexit.ngc"
    if not path.is_file():
        pytest.skip("../shared absent")
    text = path.read_text().splitlines()
    message = text[0].lstrip(";").strip()
    run = _Run("mm")
    with pytest.raises(Fault) as err:
        for line in text[1:]:
            run.block(line)
    assert err.value.message == message


# ---- closed forms ---------------------------------------------------------------------------

def _square(comp_side, r, size=10.0, start=(0.0, -5.0)):
    """A square (counter-clockwise) cut with compensation; returns the emitted records."""
    comp = CutterComp((*start, 0.0))
    out = comp.on(comp_side, 2 * r)
    corners = [(0.0, 0.0), (size, 0.0), (size, size), (0.0, size), (0.0, 0.0), (size, 0.0)]
    for x, y in corners:
        out += comp.line((x, y, 0.0))
    out += comp.off()
    out += comp.line((size / 2, -5.0, 0.0))
    return out


def test_square_outside_corners_are_arcs_of_the_tool_radius():
    """G42 on a CCW square: the tool is outside; every corner is an arc of radius r about the
    corner, every straight cut lies at distance r from its edge."""
    r, size = 0.75, 10.0
    recs = _square("right", r, size)
    arcs = [a for a in recs if isinstance(a, Arc)]
    assert len(arcs) == 4
    for a in arcs:
        assert a.center in [(size, 0.0), (size, size), (0.0, size), (0.0, 0.0)]
        assert math.hypot(a.end[0] - a.center[0], a.end[1] - a.center[1]) == pytest.approx(r)
        assert a.turn == 1  # G42 goes around an outside corner the programmed way (CCW here)
    lines = [ln for ln in recs if isinstance(ln, Line)]
    # the cuts along the bottom edge run at y = -r, along the right edge at x = size + r, ...
    ends = {(round(ln.end[0], 9), round(ln.end[1], 9)) for ln in lines}
    assert (size, -r) in ends and (size + r, size) in ends and (0.0, size + r) in ends


def test_square_inside_corners_meet_at_the_offset_intersection():
    """G41 on a CCW square: the tool is inside; corners are the intersections of the offset
    edges, (r, r) from each corner, with no arcs."""
    r, size = 0.75, 10.0
    recs = _square("left", r, size, start=(5.0, 3.0))
    assert not [a for a in recs if isinstance(a, Arc)]
    ends = [(ln.end[0], ln.end[1]) for ln in recs]
    for corner in [(size - r, r), (size - r, size - r), (r, size - r), (r, r)]:
        assert any(math.dist(corner, e) < 1e-12 for e in ends), corner


def test_arc_offset_radius():
    """A full semicircle of radius R cut with the tool inside (G41, CCW) and outside (G42):
    the compensated arc keeps the centre with radius R - r and R + r."""
    R, r = 5.0, 1.0
    for side, expect in (("left", R - r), ("right", R + r)):
        comp = CutterComp((R, -3.0, 0.0))
        comp.on(side, 2 * r)
        recs = comp.line((R, 0.0, 0.0))  # entry along +Y, tangent to the circle at (R, 0)
        recs += comp.arc((-R, 0.0, 0.0), (0.0, 0.0), 1)
        recs += comp.line((-R, -3.0, 0.0))
        recs += comp.off() + comp.line((0.0, -6.0, 0.0))
        arcs = [a for a in recs if isinstance(a, Arc) and a.center == (0.0, 0.0)]
        assert len(arcs) == 1
        assert math.hypot(*arcs[0].end[:2]) == pytest.approx(expect)


def test_zero_diameter_and_negative_diameter():
    comp = CutterComp((0.0, 0.0, 0.0))
    comp.on("left", 0.0)
    assert comp.line((5.0, 0.0, 0.0)) == [Line((5.0, 0.0, 0.0))]  # no radius: as programmed
    comp.off()
    neg = CutterComp((0.0, -5.0, 0.0))
    neg.on("left", -1.0)  # a negative diameter compensates on the other side
    neg.line((0.0, 0.0, 0.0))
    assert neg.current[:2] == pytest.approx((0.5, 0.0))


@pytest.mark.parametrize("steps,message", [
    ([("on", "left", 1.0), ("line", (0.3, -5.0, 0.0))],
     "Length of cutter compensation entry move is not greater than the tool radius"),
    ([("on", "left", 1.0), ("on", "left", 1.0)], "Cannot turn cutter radius comp on when on"),
    ([("on", "left", 4.0), ("line", (0.0, 10.0, 0.0)), ("arc", (2.0, 10.0, 0.0), (1.0, 10.0), 1),
      ("line", (2.0, 0.0, 0.0))],
     "Tool radius not less than arc radius with comp"),
    ([("on", "left", 2.0), ("line", (10.0, 0.0, 0.0)), ("line", (10.0, 5.0, 0.0)),
      ("line", (9.5, 5.0, 0.0)), ("line", (9.5, 0.0, 0.0))],
     "Straight feed in concave corner cannot be reached by the tool without gouging"),
    ([("plane", "G19"), ("on", "left", 1.0)], "Cutter radius compensation allowed only in XY, XZ planes"),
    ([("on", "left", 1.0), ("plane", "G18")], "Cannot change planes with cutter radius compensation on"),
])
def test_linuxcnc_errors(steps, message):
    comp = CutterComp((0.0, -5.0, 0.0))
    with pytest.raises(Fault) as err:
        for op, *args in steps:
            {"on": comp.on, "line": comp.line, "arc": comp.arc, "plane": comp.select_plane}[op](*args)
    assert err.value.message == message


def test_held_move_delays_other_calls():
    """A feed-rate change behind a held move comes out after it, as LinuxCNC queues it."""
    comp = CutterComp((0.0, -5.0, 0.0))
    comp.on("left", 1.0)
    assert comp.line((0.0, 0.0, 0.0)) == []
    assert comp.other("F") == []
    out = comp.line((5.0, 0.0, 0.0))  # a right turn with the tool on the left: outside corner
    assert isinstance(out[0], Line) and out[1] == "F" and isinstance(out[2], Arc)
    assert comp.flush()[0].end[:2] == pytest.approx((5.0, 0.5))


def _distance_to_polygon(p, poly):
    best = math.inf
    for a, b in zip(poly, poly[1:] + poly[:1]):
        ax, ay = b[0] - a[0], b[1] - a[1]
        t = max(0.0, min(1.0, ((p[0] - a[0]) * ax + (p[1] - a[1]) * ay) / (ax * ax + ay * ay)))
        best = min(best, math.hypot(p[0] - a[0] - t * ax, p[1] - a[1] - t * ay))
    return best


@settings(max_examples=60, deadline=None)
@given(n=st.integers(4, 8), jitter=st.lists(st.floats(-0.2, 0.2), min_size=8, max_size=8),
       r=st.floats(0.05, 1.0), side=st.sampled_from(["left", "right"]))
def test_convex_polygon_offset_is_at_the_tool_radius(n, jitter, r, side):
    """A convex CCW polygon cut with G41 (inside) or G42 (outside): after the entry move, every
    compensated end point lies at exactly r from the polygon; outside corners are arcs of radius r
    about the vertices, inside corners need none."""
    step = 2 * math.pi / n
    poly = [(20 * math.cos(step * (k + jitter[k])), 20 * math.sin(step * (k + jitter[k])))
            for k in range(n)]
    start = (0.0, 0.0, 0.0) if side == "left" else (poly[0][0] * 1.5, poly[0][1] * 1.5, 0.0)
    comp = CutterComp(start)
    recs = comp.on(side, 2 * r)
    for x, y in poly + poly[:2]:  # enter at vertex 0, once round, on to vertex 1
        recs += comp.line((x, y, 0.0))
    recs += comp.off()
    # the entry move ends wherever the first corner puts it; the last, flushed by G40, ends at the
    # plain offset of its programmed end: r from vertex 1, perpendicular to the last edge
    body, last = recs[1:-1], recs[-1]
    assert math.dist(last.end[:2], poly[1]) == pytest.approx(r, abs=1e-12)
    edge = (poly[1][0] - poly[0][0], poly[1][1] - poly[0][1])
    assert abs((last.end[0] - poly[1][0]) * edge[0] + (last.end[1] - poly[1][1]) * edge[1]) < 1e-9
    for rec in body:
        assert abs(_distance_to_polygon(rec.end[:2], poly) - r) < 1e-9
    arcs = [rec for rec in body if isinstance(rec, Arc)]
    if side == "left":
        assert not arcs
    else:
        assert len(arcs) == n and all(a.center in poly for a in arcs)
        assert all(math.dist(a.end[:2], a.center) == pytest.approx(r, abs=1e-12) for a in arcs)


@settings(max_examples=300, deadline=None)
@given(moves=st.lists(st.tuples(st.sampled_from(["G0", "G1", "G2", "G3", "Z"]),
                                st.integers(-20, 20), st.integers(-20, 20), st.integers(-30, 30)),
                      min_size=1, max_size=12),
       diameter=st.sampled_from([0.5, 2.0, 5.0, -3.0]), side=st.sampled_from(["left", "right"]),
       plane=st.sampled_from(["G17", "G18"]))
def test_random_paths_fail_only_with_faults(moves, diameter, side, plane):
    """Whatever the path, compensation either succeeds or raises a Fault (LinuxCNC's refusal),
    never another exception, and every emitted record is finite."""
    comp = CutterComp((0.0, 0.0, 0.0), plane=plane)
    i, j = PLANE_IDX[plane]
    pos = [0.0, 0.0, 0.0]
    out = comp.on(side, diameter)
    try:
        for kind, u, v, t in moves:
            end = list(pos)
            if kind == "Z":
                end[3 - i - j] += 1.0
                out += comp.line(tuple(end))
            else:
                end[i], end[j] = float(u), float(v)
                if kind in ("G0", "G1"):
                    out += comp.line(tuple(end), rapid=kind == "G0")
                elif (end[i], end[j]) != (pos[i], pos[j]):
                    # centre on the chord's perpendicular bisector, t/10 chords from the middle
                    du, dv = end[i] - pos[i], end[j] - pos[j]
                    centre = ((pos[i] + end[i]) / 2 - dv * t / 10, (pos[j] + end[j]) / 2 + du * t / 10)
                    out += comp.arc(tuple(end), centre, 1 if kind == "G3" else -1)
                else:
                    continue
            pos = end
        out += comp.off() + comp.flush()
    except Fault:
        return
    assert all(math.isfinite(v) for rec in out for v in rec.end)


def test_lathe_orientation_shifts_to_the_tool_tip():
    """G18 with an oriented lathe tool (tool table Q): every compensated point and centre is the
    nose-centre path shifted by the nose radius, per LinuxCNC's orientation table (Q2: -r in Z
    and X, Q8: +r in X only); an entry arc is preceded by a move of the tool origin."""
    r = 0.05
    path = [("line", (0.1, 0.0, 0.0)), ("arc", (0.0, 0.0, 0.1), (0.1, 0.1), 1),
            ("line", (0.0, 0.0, 1.0))]

    def run(q, start=(0.3, 0.0, 0.0), steps=path):
        comp = CutterComp(start, plane="G18", units="in")
        out = comp.on("left", 2 * r, orientation=q)
        for op, *args in steps:
            out += comp.line(*args) if op == "line" else comp.arc(*args)
        return out + comp.off()

    def assert_shifted(base, shifted, dz, dx):
        assert len(shifted) == len(base)
        for a, b in zip(base, shifted):
            assert (b.end[2] - a.end[2], b.end[0] - a.end[0]) == pytest.approx((dz, dx), abs=1e-12)
            if isinstance(a, Arc):
                assert (b.center[0] - a.center[0], b.center[1] - a.center[1]) == pytest.approx((dz, dx))

    for q, (dz, dx) in ((2, (-r, -r)), (8, (0.0, r))):
        assert_shifted(run(0), run(q), dz, dx)
    arc_entry = dict(start=(0.3, 0.0, 0.2), steps=[("arc", (0.1, 0.0, 0.0), (0.2, 0.2), 1),
                                                   ("line", (0.0, 0.0, -1.0))])
    plain, oriented = run(0, **arc_entry), run(2, **arc_entry)
    assert isinstance(oriented[0], Line) and oriented[0].end[1] == 0.0
    assert_shifted(plain, oriented[1:], -r, -r)
    with pytest.raises(Fault, match="G41 with lathe tool, but plane is not G18"):
        CutterComp((0.0, 0.0, 0.0)).on("left", 0.1, orientation=2)
