"""CAM polylines as the curves they approximate: runs of short, gently turning lines fitted by a quintic spline.

A run is at least RUN_MIN_LINES consecutive G64 feed ``Line`` s of one feed and blend mode, each at most
RUN_MAX_LINE_MM long, turning by at most RUN_MAX_TURN_RAD at each joint. Its vertices are fitted by a
smoothing B-spline of degree 5 (FITPACK ``splprep``, chord-length parameters), clamped to the run's first and
last points exactly, and taken as the project's ``Nurbs`` (unit weights). So the path's curvature is the
curve's (about turn angle / segment length), smooth, with a small curvature derivative, instead of a zero
curvature on every line and a peak at every joint. A run that does not turn at all (STRAIGHT_RAD) is a line
cut into pieces and stays as it is.

The fit is accepted when its deviation from the programmed polyline is within FIT_SHARE of the tolerance
(the transitions joining the run to its neighbours, measured against the fit, get the rest): the largest
distance of samples of the spline, at most SAMPLE_STEP tolerances apart, from the polyline, plus half their
largest spacing (the distance is 1-Lipschitz along the curve). Otherwise the smoothing is reduced (FIT_TRIES
times) and, failing that, the run stays lines (its corners are blended one by one). Units: mm, rad.
"""

from __future__ import annotations

import functools
import math
import warnings
from typing import Iterable, Iterator

import numpy as np

from cnc.geometry.line import Line
from cnc.geometry.nurbs import Nurbs

RUN_MIN_LINES = 8
RUN_MAX_LINES = 250           # a longer run is fitted in pieces (each fit stalls the stream while it runs)
RUN_MAX_LINE_MM = 2.0
RUN_MAX_TURN_RAD = math.radians(15.0)
SMOOTHING = 0.25             # RMS residual of the fit at the vertices, in tolerances (then / 4 per retry)
FIT_TRIES = 4
SAMPLE_STEP = 1.0            # first spacing of the deviation samples, in tolerances (then refined, ``_within``)
REFINE = 8                   # an interval whose bound exceeds the tolerance is split this many ways ...
REFINE_LEVELS = 4            # ... this many times at most
ARC_SLACK = 1.001            # curve length / chord between samples (radius >= 10 tolerances: < 1 + 1e-3)
WINDOW = 4                   # polyline segments either side of a sample's own that its distance is taken to
DEGREE = 5
FIT_SHARE = 0.5              # share of the tolerance for the fit; the transitions at a run's ends get the rest
STRAIGHT_RAD = 1e-10         # a run turning by no more than this at every joint is a straight line (not fitted)


@functools.cache
def _splprep():
    from scipy.interpolate import splprep
    return splprep


def _joinable(a: Line, b: Line) -> bool:
    """Lines a, b can be in one run: same feed, feed moves, the same G64 mode, both short, a gentle turn."""
    if a.rapid or b.rapid or a.feed != b.feed or a.blend != b.blend or a.blend.mode != "G64":
        return False
    if not (0 < a.length <= RUN_MAX_LINE_MM and 0 < b.length <= RUN_MAX_LINE_MM):
        return False
    (p0, p1), (_, p2) = a.coords, b.coords
    la, lb = a.length, b.length
    ux, uy, uz = (p1[0] - p0[0]) / la, (p1[1] - p0[1]) / la, (p1[2] - p0[2]) / la
    vx, vy, vz = (p2[0] - p1[0]) / lb, (p2[1] - p1[1]) / lb, (p2[2] - p1[2]) / lb
    cross = math.sqrt((uy * vz - uz * vy) ** 2 + (uz * vx - ux * vz) ** 2 + (ux * vy - uy * vx) ** 2)
    return math.atan2(cross, ux * vx + uy * vy + uz * vz) <= RUN_MAX_TURN_RAD


def _distance(q: np.ndarray, seg_of: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Distance (n,) of points q (n, 3) from the polyline pts, over the WINDOW segments around seg_of."""
    a_all, d_all = pts[:-1], np.diff(pts, axis=0)
    dd_all = np.einsum("ij,ij->i", d_all, d_all)
    inv_all = 1.0 / np.where(dd_all > 0, dd_all, 1.0)
    # the segments padded with WINDOW copies of the first and last one: row seg + WINDOW + off is segment
    # seg + off clamped to the polyline, for every offset within the window
    pad = np.concatenate([np.zeros(WINDOW, dtype=np.intp), np.arange(len(d_all)), np.full(WINDOW, len(d_all) - 1)])
    a_all, d_all, inv_all = a_all[pad], d_all[pad], inv_all[pad]
    best = np.full(len(q), np.inf)                     # squared distances, the root taken once at the end
    for off in range(2 * WINDOW + 1):
        j = seg_of + off
        d = d_all[j]
        w = q - a_all[j]
        t = np.einsum("ij,ij->i", w, d)
        t *= inv_all[j]
        np.maximum(t, 0.0, out=t)
        np.minimum(t, 1.0, out=t)
        w -= t[:, None] * d
        np.minimum(best, np.einsum("ij,ij->i", w, w), out=best)
    return np.sqrt(best)


def _straight(pts: np.ndarray) -> bool:
    """Every joint of the polyline through pts (m, 3) turns by at most STRAIGHT_RAD."""
    d = np.diff(pts, axis=0)
    u = d / np.linalg.norm(d, axis=1)[:, None]
    cross = np.linalg.norm(np.cross(u[:-1], u[1:]), axis=1)
    dot = np.einsum("ij,ij->i", u[:-1], u[1:])
    return bool(np.all(np.arctan2(cross, dot) <= STRAIGHT_RAD))


def fit_run(pts: np.ndarray, tolerance: float) -> tuple[np.ndarray, np.ndarray] | None:
    """(knots, control points (n, 3)) of a degree-5 spline from pts[0] to pts[-1] within ``tolerance`` (mm)
    of the polyline through ``pts`` (m, 3), or None."""
    chord = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    u = np.concatenate([[0.0], np.cumsum(chord)])
    u /= u[-1]
    m = len(pts)
    w = np.ones(m)
    w[0] = w[-1] = 1e4                                   # the ends: (nearly) interpolated, then exact
    s = m * (SMOOTHING * tolerance) ** 2
    total = float(chord.sum())
    coarse = np.linspace(0.0, 1.0, int(min(200_000, max(4 * m, math.ceil(total / (SAMPLE_STEP * tolerance))))))
    for _ in range(FIT_TRIES):
        try:
            with warnings.catch_warnings():      # FITPACK's "s too small" notice: the fit is measured below
                warnings.simplefilter("ignore", RuntimeWarning)
                (t, c, k), _ = _splprep()(pts.T, w=w, u=u, k=DEGREE, s=s)
        except Exception:           # FITPACK refuses (too few points for the degree, ...): no fit
            return None
        ctrl = np.column_stack([np.asarray(ci, dtype=np.float64)[:len(t) - k - 1] for ci in c])
        ctrl[0], ctrl[-1] = pts[0], pts[-1]
        if _within(np.asarray(t, dtype=np.float64), ctrl, pts, u, coarse, tolerance):
            return np.asarray(t, dtype=np.float64), ctrl
        s /= 4.0
    return None


def _within(t: np.ndarray, ctrl: np.ndarray, pts: np.ndarray, u: np.ndarray, grid: np.ndarray,
            tolerance: float) -> bool:
    """True when the spline (knots t, control points ctrl) stays within ``tolerance`` mm of the polyline pts
    (vertex parameters u), checked on samples at the parameters ``grid`` and refined where needed.

    The distance to the polyline is 1-Lipschitz, so between two samples q_i, q_j at distances d_i, d_j it
    is at most (d_i + d_j + l) / 2, l the curve's length between them: bounded by the chord times
    ARC_SLACK (samples closer than a tolerance, on a curve whose radius is many tolerances). Intervals
    whose bound exceeds the tolerance are split REFINE ways, up to REFINE_LEVELS times; a sample outside
    the tolerance, or an interval still over it after the last level, fails the fit."""
    m = len(pts)
    spline = _bspline()(t, ctrl, DEGREE)
    for _ in range(REFINE_LEVELS):
        q = spline(grid)
        seg = u.searchsorted(grid, side="right") - 1
        np.maximum(seg, 0, out=seg)
        np.minimum(seg, m - 2, out=seg)
        d = _distance(q, seg, pts)
        if not float(d.max()) <= tolerance:
            return False
        step = q[1:] - q[:-1]
        bound = 0.5 * (d[:-1] + d[1:] + ARC_SLACK * np.sqrt(np.einsum("ij,ij->i", step, step)))
        over = np.flatnonzero(bound > tolerance)
        if over.size == 0:
            return True
        lo, hi = grid[over], grid[over + 1]
        frac = np.linspace(0.0, 1.0, REFINE + 1)
        grid = (lo[:, None] + (hi - lo)[:, None] * frac).reshape(-1)
    return False


@functools.cache
def _bspline():
    from scipy.interpolate import BSpline
    return BSpline


def fit_polylines(items: Iterable, tolerance_default: float) -> Iterator:
    """The item stream with each run of a CAM polyline (module docstring) replaced by its fitted ``Nurbs``
    when the fit is within the run's G64 tolerance (P, else ``tolerance_default``); the rest unchanged."""
    run: list[Line] = []
    for item in items:
        if type(item) is Line and item.length > 0:
            if run and (not _joinable(run[-1], item) or len(run) >= RUN_MAX_LINES):
                yield from _flush(run, tolerance_default)
                run = []
            run.append(item)
            continue
        if type(item) is Line:                         # zero length: no direction, not in a run
            yield from _flush(run, tolerance_default)
            run = []
            yield item
            continue
        yield from _flush(run, tolerance_default)
        run = []
        yield item
    yield from _flush(run, tolerance_default)


def _flush(run: list[Line], tolerance_default: float) -> Iterator:
    if len(run) < RUN_MIN_LINES:
        yield from run
        return
    a = run[0]
    tol = tolerance_default if a.blend.p is None else a.blend.p
    if not tol > 0:
        yield from run
        return
    pts = np.array([run[0].coords[0]] + [g.coords[1] for g in run], dtype=np.float64)
    if _straight(pts):              # a line cut into pieces: the cutter takes it as one straight span
        yield from run
        return
    fitted = fit_run(pts, FIT_SHARE * tol)
    if fitted is None:
        yield from run
        return
    knots, ctrl = fitted
    curve = Nurbs(DEGREE, ctrl, np.ones(len(ctrl)), knots, feed=a.feed, blend=a.blend, line=a.line)
    curve.fitted = True             # the junctions at its ends take the other share of the tolerance
    yield curve
