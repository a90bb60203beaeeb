"""The point-to-polyline distances of the blending stage's deviation checks against a brute-force second method.

``cnc.blend.polyline._distance`` (distance over a window of segments around each point's own) and
``cnc.blend.quintic._distance_to_polyline`` (distance to the two segments at the nearest vertex) are checked
against the plain formula evaluated point by point and segment by segment in Python floats.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cnc.blend.polyline import WINDOW, _distance
from cnc.blend.quintic import _distance_to_polyline


def _segment_distance(p, a, b) -> float:
    """Distance from p to the segment a-b, in Python floats (a point for a zero-length segment)."""
    d = [b[k] - a[k] for k in range(3)]
    w = [p[k] - a[k] for k in range(3)]
    dd = sum(x * x for x in d)
    t = 0.0 if dd == 0 else min(1.0, max(0.0, sum(w[k] * d[k] for k in range(3)) / dd))
    return math.sqrt(sum((w[k] - t * d[k]) ** 2 for k in range(3)))


def _wiggly_polyline(seed: int, m: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    turn = np.cumsum(rng.uniform(-0.3, 0.3, m))
    step = rng.uniform(0.05, 1.0, m)
    pts = np.cumsum(np.column_stack([step * np.cos(turn), step * np.sin(turn), rng.uniform(-0.05, 0.05, m)]),
                    axis=0)
    pts[m // 2] = pts[m // 2 - 1]                          # a repeated vertex: a zero-length segment
    return pts


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), m=st.integers(3, 40))
def test_window_distance_is_the_nearest_of_the_window_segments(seed, m):
    pts = _wiggly_polyline(seed, m)
    rng = np.random.default_rng(seed + 1)
    seg_of = rng.integers(0, m - 1, 60)
    t = rng.uniform(0.0, 1.0, 60)[:, None]
    q = pts[seg_of] + t * (pts[seg_of + 1] - pts[seg_of]) + rng.normal(0.0, 0.2, (60, 3))
    got = _distance(q, seg_of, pts)
    for i in range(len(q)):
        window = range(max(0, seg_of[i] - WINDOW), min(m - 2, seg_of[i] + WINDOW) + 1)   # clamped at the ends
        want = min(_segment_distance(q[i].tolist(), pts[j].tolist(), pts[j + 1].tolist()) for j in window)
        assert got[i] == pytest.approx(want, rel=1e-12, abs=1e-15)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), m=st.integers(3, 60))
def test_nearest_vertex_distance_bounds_the_polyline_distance(seed, m):
    pts = _wiggly_polyline(seed, m)
    rng = np.random.default_rng(seed + 2)
    q = pts[rng.integers(0, m, 80)] + rng.normal(0.0, 0.5, (80, 3))
    got = _distance_to_polyline(q, pts)
    for i in range(len(q)):
        p = q[i].tolist()
        exact = min(_segment_distance(p, pts[j].tolist(), pts[j + 1].tolist()) for j in range(m - 1))
        vertex = min(math.dist(p, v) for v in pts.tolist())
        # never below the distance to the whole polyline, never above the distance to the nearest vertex
        # (one of the two segments taken ends there)
        assert got[i] >= exact * (1 - 1e-12) - 1e-15
        assert got[i] <= vertex * (1 + 1e-12) + 1e-15
