"""CAM polyline fitting (cnc.blend.polyline) against independent truths.

Truths: scipy's B-spline evaluation (de Boor) for the polynomial pieces the deviation check samples; the
deviation check written out plainly (every sample's distance over the whole window, point by point in Python
floats) for its decisions; dense sampling of an accepted fit against the whole polyline (the guarantee the
check gives); and the run rules of the module docstring for the stream (where a run ends, what is left as
lines).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import BSpline, splprep

from cnc.blend import polyline as P
from cnc.geometry import Blend, Line
from geomref import segment_distance


def _polyline_distance(q: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Distance (n,) of points q (n, 3) from the whole polyline pts (m, 3), brute force over its segments."""
    best = np.full(len(q), np.inf)
    for a, b in zip(pts[:-1], pts[1:]):
        d = b - a
        t = np.clip((q - a) @ d / (d @ d), 0.0, 1.0) if d @ d > 0 else np.zeros(len(q))
        best = np.minimum(best, np.linalg.norm(q - (a + t[:, None] * d), axis=1))
    return best


def _gentle_polyline(seed: int, m: int, step: float, turn: float = 0.1) -> np.ndarray:
    """m vertices, segments about ``step`` mm long, heading changing by up to ``turn`` rad at each joint
    (a random walk), 3-D."""
    rng = np.random.default_rng(seed)
    heading = np.cumsum(rng.uniform(-turn, turn, m - 1))
    climb = np.cumsum(rng.uniform(-turn / 2, turn / 2, m - 1))
    length = step * rng.uniform(0.7, 1.3, m - 1)
    d = np.column_stack([np.cos(heading) * np.cos(climb), np.sin(heading) * np.cos(climb), np.sin(climb)])
    start = rng.uniform(-200.0, 200.0, 3)                 # far from the origin: rounding of the position
    return start + np.concatenate([np.zeros((1, 3)), np.cumsum(length[:, None] * d, axis=0)])


def _plain_within(t, ctrl, pts, u, grid, tolerance) -> bool:
    """The deviation check of ``_within``'s docstring written out: every sample's distance over its whole
    window of segments, in Python floats, with scipy's B-spline."""
    m = len(pts)
    spline = BSpline(t, ctrl, P.DEGREE)
    for _ in range(P.REFINE_LEVELS):
        q = spline(grid).tolist()
        seg = np.clip(np.searchsorted(u, grid, side="right") - 1, 0, m - 2).tolist()
        d = [min(segment_distance(q[i], pts[j].tolist(), pts[j + 1].tolist())
                 for j in range(max(0, seg[i] - P.WINDOW), min(m - 2, seg[i] + P.WINDOW) + 1))
             for i in range(len(q))]
        if max(d) > tolerance:
            return False
        over = [i for i in range(len(q) - 1)
                if 0.5 * (d[i] + d[i + 1] + P.ARC_SLACK * math.dist(q[i], q[i + 1])) > tolerance]
        if not over:
            return True
        grid = np.concatenate([np.linspace(grid[i], grid[i + 1], P.REFINE + 1) for i in over])
    return False


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), m=st.integers(9, 24), smooth=st.floats(0.05, 3.0),
       share=st.floats(0.4, 2.5), skew=st.floats(0.8, 1.25))
def test_deviation_check_decides_as_the_plain_check(seed, m, smooth, share, skew):
    # the fit's own-segment bound and lazily computed window distances decide as the window distance at every
    # sample does; the tolerance is set around the fit's deviation so that both answers occur, and the vertex
    # parameters are skewed (u ** skew) so that samples are given to segments other than their nearest
    pts = _gentle_polyline(seed, m, 0.3)
    chord = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    u = (np.concatenate([[0.0], np.cumsum(chord)]) / chord.sum()) ** skew
    (t, c, k), _ = splprep(pts.T, u=u, k=P.DEGREE, s=m * (smooth * 0.01) ** 2)
    u = u ** (1.0 / skew)
    t = np.asarray(t, dtype=np.float64)
    ctrl = np.column_stack([np.asarray(ci)[:len(t) - k - 1] for ci in c])
    ctrl[0], ctrl[-1] = pts[0], pts[-1]
    grid = np.linspace(0.0, 1.0, 4 * m)
    dev = _polyline_distance(BSpline(t, ctrl, k)(np.linspace(0.0, 1.0, 2000)), pts).max()
    tolerance = max(share * dev, 1e-4)
    want = _plain_within(t, ctrl, pts, u, grid, tolerance)
    got = P._within(t, ctrl - pts[0], P._segments(pts - pts[0]), u[1:-1], grid, tolerance)
    assert got == want


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), m=st.integers(9, 120), tolerance=st.sampled_from([0.002, 0.005, 0.02]))
def test_an_accepted_fit_is_within_the_tolerance_everywhere(seed, m, tolerance):
    pts = _gentle_polyline(seed, m, 0.25, turn=0.02)
    fitted = P.fit_run(pts, tolerance)
    if fitted is None:
        return
    knots, ctrl = fitted
    assert np.array_equal(ctrl[0], pts[0]) and np.array_equal(ctrl[-1], pts[-1])     # the ends exactly
    total = np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()
    # five samples per tolerance of length (the check samples about one per tolerance, then refines)
    q = BSpline(knots, ctrl, P.DEGREE)(np.linspace(0.0, 1.0, int(5 * total / tolerance) + 3))
    assert _polyline_distance(q, pts).max() <= tolerance


def _lines(pts, feed=50.0, blend=Blend("G64", 0.01)) -> list[Line]:
    return [Line(a, b, feed=feed, blend=blend, line=i) for i, (a, b) in enumerate(zip(pts[:-1], pts[1:]))]


def _arc(n: int, r: float = 20.0, step: float = 0.4, start: float = 0.0) -> np.ndarray:
    """n + 1 vertices of a circle of radius r, chords ``step`` mm (turn step / r rad per joint)."""
    ang = start + np.arange(n + 1) * step / r
    return np.column_stack([r * np.cos(ang), r * np.sin(ang), 0.01 * np.arange(n + 1)])


def _kinds(out) -> list[tuple[str, int]]:
    """Run-length summary of the stream: (kind, count) for lines, ("nurbs", 1) per fitted curve."""
    summary: list[tuple[str, int]] = []
    for g in out:
        kind = g.kind
        if summary and summary[-1][0] == kind == "line":
            summary[-1] = (kind, summary[-1][1] + 1)
        else:
            summary.append((kind, 1))
    return summary


def test_a_long_run_is_fitted_in_pieces_of_at_most_run_max_lines():
    pts = _arc(P.RUN_MAX_LINES + 40)
    out = list(P.fit_polylines(_lines(pts), 0.01))
    assert _kinds(out) == [("nurbs", 1), ("nurbs", 1)]
    assert np.array_equal(out[0].start, pts[0]) and np.array_equal(out[0].end, pts[P.RUN_MAX_LINES])
    assert np.array_equal(out[1].start, pts[P.RUN_MAX_LINES]) and np.array_equal(out[1].end, pts[-1])


@pytest.mark.parametrize("turn_deg,pieces", [(14.0, [("nurbs", 1)]), (16.0, [("nurbs", 1), ("nurbs", 1)])])
def test_a_turn_over_run_max_turn_ends_the_run(turn_deg, pieces):
    # two arcs meeting at a kink: within RUN_MAX_TURN_RAD (15 degrees) one run, beyond it two (a loose G64 P,
    # so that the one run's fit rounds the kink within it)
    first = _arc(30)
    kink = math.radians(turn_deg) - 0.4 / 20.0          # on top of the arcs' own turn at the joint
    second = _arc(30, start=30 * 0.4 / 20.0 + kink)
    second = second - second[0] + first[-1]
    pts = np.concatenate([first, second[1:]])
    out = list(P.fit_polylines(_lines(pts, blend=Blend("G64", 1.0)), 0.01))
    assert _kinds(out) == pieces


def test_feed_change_zero_length_line_and_short_runs():
    pts = _arc(40)
    lines = _lines(pts[:21]) + _lines(pts[20:], feed=60.0)           # a feed change at vertex 20
    assert _kinds(P.fit_polylines(lines, 0.01)) == [("nurbs", 1), ("nurbs", 1)]
    zero = Line(pts[20], pts[20], feed=50.0, blend=Blend("G64", 0.01))
    lines = _lines(pts[:21]) + [zero] + _lines(pts[20:])
    assert _kinds(P.fit_polylines(lines, 0.01)) == [("nurbs", 1), ("line", 1), ("nurbs", 1)]
    short = _lines(pts[:P.RUN_MIN_LINES])                          # one line fewer than a run
    assert _kinds(P.fit_polylines(short, 0.01)) == [("line", P.RUN_MIN_LINES - 1)]
    rapid = [Line(g.start, g.end, feed=50.0, rapid=True) for g in _lines(pts)]
    assert _kinds(P.fit_polylines(rapid, 0.01)) == [("line", 40)]
    exact = _lines(pts, blend=Blend("G61"))
    assert _kinds(P.fit_polylines(exact, 0.01)) == [("line", 40)]


def test_a_straight_run_stays_lines():
    pts = np.column_stack([np.linspace(0.0, 4.0, 21), np.zeros(21), np.zeros(21)])
    lines = _lines(pts)
    out = list(P.fit_polylines(lines, 0.01))
    assert len(out) == 20 and all(a is b for a, b in zip(out, lines))
