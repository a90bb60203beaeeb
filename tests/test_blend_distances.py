"""The point-to-polyline distances of the blending stage's deviation checks against a brute-force second method.

``cnc.blend.polyline._distance`` (distance over a window of segments around each point's own) and
``cnc.blend.quintic._distance_to_polyline`` (distance to the two segments at the nearest vertex) are checked
against the plain formula evaluated point by point and segment by segment in Python floats, and the nearest
vertex against scipy's k-d tree.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cnc.blend.polyline import WINDOW, _distance
from cnc.blend.quintic import PATH_SAMPLES, Removed, _distance_to_polyline, _path
from geomref import segment_distance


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
        want = min(segment_distance(q[i].tolist(), pts[j].tolist(), pts[j + 1].tolist()) for j in window)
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
        exact = min(segment_distance(p, pts[j].tolist(), pts[j + 1].tolist()) for j in range(m - 1))
        vertex = min(math.dist(p, v) for v in pts.tolist())
        # never below the distance to the whole polyline, never above the distance to the nearest vertex
        # (one of the two segments taken ends there)
        assert got[i] >= exact * (1 - 1e-12) - 1e-15
        assert got[i] <= vertex * (1 + 1e-12) + 1e-15


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), m=st.integers(3, 60), offset=st.floats(-500.0, 500.0))
def test_nearest_vertex_is_scipys_kd_tree_nearest(seed, m, offset):
    # the second method: scipy's k-d tree finds the same nearest vertex (distinct vertices: no ties), so the
    # bound is the distance to the two segments at it
    from scipy.spatial import cKDTree
    pts = _wiggly_polyline(seed, m)[np.r_[0:m // 2, m // 2 + 1:m]] + offset     # the repeat left out
    rng = np.random.default_rng(seed + 3)
    q = pts[rng.integers(0, len(pts), 50)] + rng.normal(0.0, 0.3, (50, 3))
    got = _distance_to_polyline(q, pts)
    _, nearest = cKDTree(pts).query(q)
    for i in range(len(q)):
        j = int(nearest[i])
        want = min(segment_distance(q[i].tolist(), pts[k].tolist(), pts[k + 1].tolist())
                   for k in (max(j - 1, 0), min(j, len(pts) - 2)))
        assert got[i] == pytest.approx(want, rel=1e-12, abs=1e-15)


def test_a_joint_of_two_removed_parts_is_one_vertex_with_both_parts_segments():
    # a point just past the joint, on the second part: the segments at the joint are both parts' own (a repeated
    # joint vertex would leave it only the first part's last segment and a zero-length one: 1e-3 mm off)
    a = np.column_stack([np.linspace(0.0, 1.0, PATH_SAMPLES), np.zeros(PATH_SAMPLES), np.zeros(PATH_SAMPLES)])
    b = np.column_stack([np.ones(PATH_SAMPLES), np.linspace(0.0, 1.0, PATH_SAMPLES), np.zeros(PATH_SAMPLES)])
    path = _path([Removed(a, 0.0, ()), Removed(b, 0.0, ())])
    assert len(path) == 2 * PATH_SAMPLES - 1
    q = np.array([[1.0 - 1e-4, 1e-3, 0.0]])           # nearest vertex: the joint; on b's side of the bisector
    assert _distance_to_polyline(q, path)[0] == pytest.approx(1e-4, rel=1e-9)
