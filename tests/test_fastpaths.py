"""The post's one path per stage meets an independent truth.

- span cutter: the spans of lines follow the junction model evaluated here (numpy norm of the tangent
  change), across forced MAX_PIECES breaks, clamped feeds, G61, rapids, zero-length moves, holds and arcs;
- spans built from arrays (line geometry from the cutter) evaluate exactly as spans built from pieces;
- the possessive PLAIN_RE matches exactly what the plain greedy pattern matches (fuzzed), and lexes as
  ``lex_line``; a ``Line`` of float tuples is the ``Line`` of validated points; plain lines equal the
  general path's lines;
- ``read_lines`` (block decoding) gives the lines of a per-line decode and reports a bad byte far into
  the file at its line and column;
- ``StreamStats`` equals whole-array finite differences exactly; the chord error of a line-only program
  equals the chord deviation computed here from the polyline.
"""

from __future__ import annotations

import math
import random
import re

import numpy as np
import pytest

import cnc.spans.cut as spans_mod
from cnc.blend import blend_segments, default_tolerance
from cnc.config import Machine
from cnc.errors import InputError
from cnc.gcode import iter_items, read_lines
from cnc.gcode.lexer import PLAIN_RE, lex_line
from cnc.geometry import Blend, Dwell, Line, Stop
from cnc.geometry.arc import Arc
from cnc.post import Pipeline, post_stats
from cnc.report import StreamStats
from cnc.setpoints import SetpointChunk
from cnc.spans import MAX_PIECES, Span, iter_spans, junction_velocity
from cnc.spans.cut import _junction
from cnc.spans.limits import TURN_MERGE

M = Machine()
MO = M.motion
AN_TS = MO.normal_acceleration_mm_s2 * MO.period_s


# -- span cutter ------------------------------------------------------------------------------------------

def random_items(seed: int, n: int = 700) -> list:
    """Lines (tangent runs, small and sharp turns, collinear steps, zero-length moves), feeds equal, equal to
    1e-13, different or above the machine maximum, rapids, G61 runs, dwells, stops, some arcs."""
    rng = random.Random(seed)
    g64, g61 = Blend(), Blend("G61")
    items, p = [], (0.0, 0.0, 0.0)
    direction = np.array([1.0, 0.0, 0.0])
    feed, blend = 50.0, g64
    for i in range(n):
        r = rng.random()
        if r < 0.01:
            items.append(Dwell(rng.choice([0.0, 0.0015, 0.1]), i))
            continue
        if r < 0.015:
            items.append(Stop(rng.choice(["M0", "M1", "M6"]), i))
            continue
        if r < 0.03:                                        # an arc in G17, centre on the chord's bisector
            dx, dy = rng.uniform(1, 5), rng.uniform(1, 5)
            end = (p[0] + dx, p[1] + dy, p[2])
            centre = (p[0] + dx / 2 - 0.7 * dy, p[1] + dy / 2 + 0.7 * dx, p[2])
            items.append(Arc(p, end, centre, plane=2, clockwise=rng.random() < 0.5, feed=feed, line=i))
            p = tuple(float(v) for v in items[-1].end)
            continue
        if rng.random() < 0.05:
            feed = rng.choice([20.0, 50.0, 50.0 * (1 + 1e-13), 100.0, 250.0])
        if rng.random() < 0.03:
            blend = g61 if blend is g64 else g64
        turn = rng.choice([0.0, 0.0, 0.0, 0.0, 1e-12, 1e-4, 5e-3, 0.3, 2.0])
        direction = direction + turn * np.array([rng.gauss(0, 1), rng.gauss(0, 1), rng.gauss(0, 0.2)])
        direction /= np.linalg.norm(direction)
        step = rng.choice([0.0, 1e-10, 0.2, 0.2, 1.0, 3.0])
        q = tuple(float(v) for v in np.asarray(p) + step * direction)
        rapid = rng.random() < 0.03
        items.append(Line.of_floats(p, q, 1000.0 if rapid else feed, rapid, blend, i))
        p = q
    return items


def unit(g) -> np.ndarray:
    d = np.asarray(g.end, float) - np.asarray(g.start, float)
    return d / np.linalg.norm(d)


@pytest.mark.parametrize("seed, max_pieces", [(4, MAX_PIECES), (5, MAX_PIECES), (6, 5)])
def test_cut_line_spans_follow_the_junction_model(seed, max_pieces, monkeypatch):
    """Independent check: between two line spans the break limit is min(feeds) where the lines are tangent
    (|t2 - t1| <= TURN_MERGE), else 0 (a corner; and after G61), or a forced break of a full span; inside a
    span every junction is tangent (the same feed and rapid flag); every line of positive length is in one
    span, in order; with the arcs, dwells and stops left in, the same holds between lines."""
    monkeypatch.setattr(spans_mod, "MAX_PIECES", max_pieces)
    items = random_items(seed)
    vmax = MO.max_feed_mm_s
    warnings: list[str] = []
    clamp = spans_mod.FeedClamp(M, warnings)
    out = list(spans_mod._cut(iter(items), M, clamp))             # before short spans merge
    clamp.flush()
    raw = [x for x in out if isinstance(x, Span)]
    moving = [g for g in items if not isinstance(g, (Dwell, Stop)) and g.length > 1e-9]
    assert [id(g) for s in raw for g in s.segments] == [id(g) for g in moving]
    assert len(raw) > 20 and warnings                             # feeds above the maximum were clamped
    assert max(len(s.segments) for s in raw) == max_pieces or max_pieces == MAX_PIECES
    follows = {id(a): b for a, b in zip(moving, moving[1:])}
    after_hold, last = set(), None                                 # the moves a dwell or stop follows
    for g in items:
        if isinstance(g, (Dwell, Stop)):
            after_hold.add(id(last))
        elif g.length > 1e-9:
            last = g
    for s in raw:
        assert len(s.segments) <= max_pieces
        assert s.lines_only == all(isinstance(g, Line) for g in s.segments)
        for a, b in zip(s.segments, s.segments[1:]):
            assert not a.blend.exact_stop and a.rapid == b.rapid
            va, vb = min(a.feed, vmax), min(b.feed, vmax)
            assert va == pytest.approx(vb, rel=1e-12)
            if isinstance(a, Line) and isinstance(b, Line):
                assert np.linalg.norm(unit(b) - unit(a)) <= TURN_MERGE
    for s, nxt in zip(raw, raw[1:]):
        a, b = s.segments[-1], nxt.segments[0]
        if not (isinstance(a, Line) and isinstance(b, Line)) or id(a) in after_hold or follows[id(a)] is not b:
            continue
        va, vb = min(a.feed, vmax), min(b.feed, vmax)
        if a.blend.exact_stop:
            assert s.end_limit == 0.0
            continue
        dv = np.linalg.norm(unit(b) - unit(a))
        expect = min(va, vb) if dv <= TURN_MERGE else 0.0
        assert s.end_limit == pytest.approx(expect, rel=1e-12)
        if s.end_limit > 0.0 and len(s.segments) < max_pieces:    # a tangent break: the feeds differ
            assert a.rapid != b.rapid or va != pytest.approx(vb, rel=1e-12)


def test_line_junction_equals_the_junction_model():
    rng = np.random.default_rng(7)
    n = 400
    t = rng.normal(size=(n, 3))
    t /= np.linalg.norm(t, axis=1)[:, None]
    t[10:20] = t[10]                                        # parallel runs: no limit from the junction
    t[30] = -t[29]                                          # reversal
    t[50:60] = t[50] + 1e-10 * rng.normal(size=(10, 3))     # nearly tangent
    t[70:80] = t[70] + 1e-8 * rng.normal(size=(10, 3))      # corners of 1e-8
    feeds = rng.choice([10.0, 50.0, 50.0 * (1 + 1e-13), 100.0], n)
    rapid = rng.random(n) < 0.1
    exact = rng.random(n) < 0.05
    g61, g64 = Blend("G61"), Blend()
    for i in range(n - 1):
        a = Line([0, 0, 0], [1, 0, 0], feed=feeds[i], rapid=bool(rapid[i]), blend=g61 if exact[i] else g64)
        b = Line([1, 0, 0], [2, 0, 0], feed=feeds[i + 1], rapid=bool(rapid[i + 1]))
        t1, t2 = tuple(t[i].tolist()), tuple(t[i + 1].tolist())
        brk, limit = _junction((t1, (0.0, 0.0, 0.0), math.inf), (t2, (0.0, 0.0, 0.0), math.inf), a,
                               float(feeds[i]), b, float(feeds[i + 1]))
        tangent = np.linalg.norm(t[i + 1] - t[i]) <= TURN_MERGE
        same = rapid[i] == rapid[i + 1] and abs(feeds[i] - feeds[i + 1]) <= 1e-12 * max(feeds[i], feeds[i + 1])
        assert brk == (bool(exact[i]) or not tangent or not same)
        assert limit == (0.0 if exact[i] else min(junction_velocity(t[i], t[i + 1], MO), feeds[i], feeds[i + 1]))


def test_span_from_arrays_evaluates_as_span_from_pieces():
    items = [x for x in random_items(8, 300) if isinstance(x, Line)]
    for s in iter_spans(iter(items), M, []):
        if not isinstance(s, Span):
            continue
        again = Span(s.pieces, s.v_max, s.end_limit, s.rapid, s.line)        # geometry from the segments
        u = np.concatenate([np.linspace(0, s.length, 101), [0.0, s.length, -1.0, s.length + 1.0]])
        assert np.array_equal(s.point(u), again.point(u))
        # and the closed form: start + t * (end - start) on the piece holding each s
        for si, p in zip(u, s.point(u)):
            i = int(np.clip(np.searchsorted(s.cum, si, side="right") - 1, 0, len(s.segments) - 1))
            g = s.segments[i]
            local = min(max(si - s.cum[i], 0.0), g.length)
            q = np.asarray(g.start) + (np.asarray(g.end) - np.asarray(g.start)) * (local / g.length)
            assert np.abs(p - q).max() <= 1e-12 * (1 + np.abs(q).max())


# -- parser -------------------------------------------------------------------------------------------------

_NUM = r"([+-]?(?:\d{1,16}(?:\.\d{0,16})?|\.\d{1,16}))"
GREEDY = re.compile(r"(?:G0?([01]))?" + "".join(rf"(?: ?{a}{_NUM})?" for a in "XYZF") + r"\r?\n?", re.ASCII)


def fuzz_lines(seed: int, n: int):
    rng = random.Random(seed)
    alphabet = list("GXYZF0123456789.+- \r\nx(") + ["G0", "G1", "G01", "G00", "X", "Y1.", "0" * 17, ".5", "G2"]

    def num():
        return rng.choice(["", "+", "-"]) + rng.choice([
            str(rng.randint(0, 10 ** rng.randint(1, 18))), f"{rng.randint(0, 999)}.{rng.randint(0, 10 ** 17)}",
            f".{rng.randint(0, 10 ** rng.randint(0, 17))}", f"{rng.randint(0, 99)}."])
    for _ in range(n):
        if rng.random() < 0.5:
            yield "".join(rng.choice(alphabet) for _ in range(rng.randint(0, 12)))
        else:
            words = [rng.choice(["G0", "G1", "G00", "G01", "G2", "G001"])] if rng.random() < 0.5 else []
            words += [a + num() for a in "XYZF" if rng.random() < 0.6]
            if rng.random() < 0.1:
                rng.shuffle(words)
            yield rng.choice(["", " ", "  "]).join(words) + rng.choice(["", "\n", "\r\n", "\r", " \n"])


def test_possessive_plain_pattern_matches_the_greedy_pattern():
    matched = 0
    for line in fuzz_lines(11, 60000):
        a, b = GREEDY.fullmatch(line), PLAIN_RE.fullmatch(line)
        assert (a and a.groups()) == (b and b.groups()), line
        if b is not None and b.lastindex is not None:
            matched += 1
            words, messages, deleted = lex_line(line, "<t>", 1)
            g, *nums = b.groups()
            gw = [w for w in words if w[0] == "G"]
            assert (not gw) if g is None else (len(gw) == 1 and gw[0][1] in ("0", "00", "1", "01")
                                               and int(gw[0][1]) == int(g))
            assert [w for w in words if w[0] != "G"] == [(a_, v) for a_, v in zip("XYZF", nums) if v is not None]
            assert not messages and not deleted
    assert matched > 5000


def test_line_of_float_tuples_equals_line_of_validated_points():
    # the tuples kept as they are give the line that numpy arrays and lists (validated, copied) give; anything
    # that is not three finite numbers is refused whatever its type
    rng = random.Random(3)
    blend = Blend()
    for _ in range(200):
        p0 = tuple(rng.uniform(-100, 100) for _ in range(3))
        p1 = tuple(rng.uniform(-100, 100) for _ in range(3))
        a = Line(p0, p1, feed=12.5, rapid=True, blend=blend, line=9)
        b = Line(np.array(p0), list(p1), feed=np.float64(12.5), rapid=1, blend=blend, line=np.int64(9))
        assert a.coords[0] is p0 and a.coords[1] is p1
        assert (a.coords, a.length, a.feed, a.rapid, a.blend, a.line) == (b.coords, b.length, b.feed, b.rapid,
                                                                           b.blend, b.line)
        assert (type(b.feed), type(b.rapid), type(b.line)) == (float, bool, int)
        assert a.length == pytest.approx(math.sqrt(sum((x - y) ** 2 for x, y in zip(p0, p1))), rel=1e-15)
    for bad in ((math.inf, 0.0, 0.0), (0.0, math.nan, 0.0), (0.0, 0.0), (1.0, 2.0, "x"), [0.0, -math.inf, 1.0]):
        for start, end in ((bad, (0.0, 0.0, 0.0)), ((0.0, 0.0, 0.0), bad)):
            with pytest.raises(ValueError):
                Line(start, end, feed=1.0)
    c = Line((0.0, 0.0, 0.0), (np.float64(3.0), 4, 0.0), feed=1.0)
    assert c.coords[1] == (3.0, 4.0, 0.0) and all(type(v) is float for v in c.coords[1]) and c.length == 5.0


def test_plain_lines_equal_general_path_lines():
    rng = random.Random(5)
    body = []
    for i in range(300):
        x, y, z = (f"{rng.uniform(-50, 50):.4f}" for _ in range(3))
        g = rng.choice(["", "G1 ", "G0 "])
        f = f" F{rng.choice([600, 1200, 6000])}" if rng.random() < 0.2 else ""
        body.append(f"{g}X{x} Y{y} Z{z}{f}")
    head = ["G21 G90 G1 F1000"]
    plain = list(iter_items(head + body + ["M2"], M))
    general = list(iter_items(head + [f"G90 {b}" for b in body] + ["M2"], M))   # G90: the full block path
    lines = [(g.coords, g.length, g.feed, g.rapid, g.line) for g in plain if isinstance(g, Line)]
    assert lines == [(g.coords, g.length, g.feed, g.rapid, g.line) for g in general if isinstance(g, Line)]
    assert len(lines) == 300


def test_read_lines_blocks_equal_per_line_decoding_and_late_bad_byte(tmp_path):
    good = [f"G1 X{i} Y{i % 7}.5 (é {i})\r\n" for i in range(4000)] + ["\ufeffnot a BOM here\n", "last"]
    f = tmp_path / "p.nc"
    f.write_bytes(("\ufeff" + "".join(good)).encode())
    expect = [raw.decode("utf-8") for raw in f.read_bytes().split(b"\n")]
    expect = [t + "\n" for t in expect[:-1]] + [expect[-1]]
    expect[0] = expect[0][1:]                                # the BOM of line 1 only
    assert list(read_lines(f)) == expect
    bad = tmp_path / "bad.nc"
    bad.write_bytes("".join(good[:3000]).encode() + b"G1 X\xe91\n" + "".join(good[3000:3005]).encode())
    seen = []
    with pytest.raises(InputError) as e:
        for line in read_lines(bad):
            seen.append(line)
    assert (e.value.line, e.value.col) == (3001, 5) and "0xe9" in e.value.message
    assert seen == good[:3000]


# -- report and interpolator ------------------------------------------------------------------------------

def test_stream_stats_equal_whole_array_differences_exactly():
    rng = np.random.default_rng(9)
    n, ts = 3000, 1e-3
    s = np.cumsum(rng.uniform(-0.01, 0.1, n))
    pos = np.cumsum(rng.normal(size=(n, 3)), axis=0)
    cuts = np.sort(rng.choice(np.arange(1, n), 25, replace=False))
    st = StreamStats(ts, 3)
    for a, b in zip(np.r_[0, cuts], np.r_[cuts, n]):
        st.update(SetpointChunk(int(a), np.arange(a, b) * ts, s[a:b], pos[a:b], np.zeros((b - a, 3), np.int64)))
    v, pv = np.diff(s) / ts, np.diff(pos, axis=0) / ts
    a, pa = np.diff(v) / ts, np.diff(pv, axis=0) / ts
    j, pj = np.diff(a) / ts, np.diff(pa, axis=0) / ts
    assert (st.v_max, st.v_min, st.a_max, st.j_max) == (v.max(), v.min(), np.abs(a).max(), np.abs(j).max())
    assert np.array_equal(st.axis_v, np.abs(pv).max(axis=0)) and np.array_equal(st.axis_a, np.abs(pa).max(axis=0))
    assert np.array_equal(st.axis_j, np.abs(pj).max(axis=0))
    assert st.rows == n and np.array_equal(st.last_position, pos[-1])


def chain_point(items: list, s: float) -> np.ndarray:
    """The point at arc length s (mm) of a chain of moving segments."""
    lengths = np.array([g.length for g in items])
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    i = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(items) - 1))
    return items[i].point(min(max(s - cum[i], 0.0), lengths[i]))[0]


def test_chord_error_of_a_line_program_is_the_deviation_from_its_path():
    # a fine zigzag, turns of 0.23 deg (fitted by a spline as a CAM polyline: one span at 100 mm/s), so
    # chords cut its curve; the path followed is the blend stage's output
    pts = np.array([[0.2 * i, 0.0004 * (i % 2), 0.0] for i in range(120)])
    lines = ["G21 G90 G1 F6000"] + [f"X{x:.4f} Y{y:.4f} Z{z:.4f}" for x, y, z in pts[1:]] + ["M2"]
    path = [g for g in blend_segments(iter_items(lines, M), default_tolerance(M)) if hasattr(g, "length")]
    pipe = Pipeline(lines, M)
    chunks = list(pipe.chunks())
    s = np.concatenate([c.s for c in chunks])
    pos = np.concatenate([c.position for c in chunks])
    worst = 0.0
    for k in range(len(s) - 1):
        m = chain_point(path, 0.5 * (s[k] + s[k + 1]))
        d = pos[k + 1] - pos[k]
        t = np.clip(np.dot(m - pos[k], d) / np.dot(d, d), 0, 1) if np.dot(d, d) > 0 else 0.0
        worst = max(worst, float(np.linalg.norm(m - pos[k] - t * d)))
    assert worst > 1e-9 and len(pipe.interpolator.span_end) <= 3
    assert pipe.interpolator.max_chord_error_mm == pytest.approx(worst, rel=1e-6, abs=1e-12)


# -- interpolator: runs of single-line spans --------------------------------------------------------------
