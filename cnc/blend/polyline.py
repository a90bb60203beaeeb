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
from cnc.geometry.nurbs import BSpline, Nurbs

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
CHUNK = 16384                # points per numpy pass of the distance (bounds its temporaries: ~20 MB)
STRAIGHT_RAD = 1e-10         # a run turning by no more than this at every joint is a straight line (not fitted)


@functools.cache
def _splprep():
    from scipy.interpolate import splprep
    return splprep


def _direction(g: Line) -> tuple[float, float, float] | None:
    """Unit direction of line g if it can be in a run (a G64 feed move, 0 < length <= RUN_MAX_LINE_MM),
    else None."""
    la = g.length
    if g.rapid or g.blend.mode != "G64" or not 0 < la <= RUN_MAX_LINE_MM:
        return None
    (x0, y0, z0), (x1, y1, z1) = g.coords
    return (x1 - x0) / la, (y1 - y0) / la, (z1 - z0) / la


def _turn(u: tuple[float, float, float], v: tuple[float, float, float]) -> float:
    """Angle (rad) between the unit vectors u and v."""
    ux, uy, uz = u
    vx, vy, vz = v
    cross = math.sqrt((uy * vz - uz * vy) ** 2 + (uz * vx - ux * vz) ** 2 + (ux * vy - uy * vx) ** 2)
    return math.atan2(cross, ux * vx + uy * vy + uz * vz)


def _segments(pts: np.ndarray) -> np.ndarray:
    """The segments of the polyline pts (m, 3) as rows (7, m - 1 + 2 WINDOW): start x, y, z, direction
    dx, dy, dz (mm), 1 / |d|^2 (1 for a zero-length segment); padded with WINDOW copies of the first and
    last segment, so that column j + off is segment j + off - WINDOW clamped to the polyline, for the
    offsets 0 <= off <= 2 WINDOW (``_WINDOW``) and every segment j."""
    rows = np.empty((7, len(pts) - 1 + 2 * WINDOW))
    a, d = rows[0:3, WINDOW:-WINDOW], rows[3:6, WINDOW:-WINDOW]
    a[...] = pts[:-1].T
    np.subtract(pts[1:].T, a, out=d)
    dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    rows[6, WINDOW:-WINDOW] = 1.0 / np.where(dd > 0, dd, 1.0)
    rows[:, :WINDOW] = rows[:, WINDOW, None]
    rows[:, -WINDOW:] = rows[:, -WINDOW - 1, None]
    return rows


def _nearest2(q: np.ndarray, col: np.ndarray, segs: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Squared distance (n,) mm^2 of points q (3, n) from the nearest of the segments ``segs`` (``_segments``)
    at columns col + off, off in ``offsets`` (k,) (col: each point's own segment); one numpy pass over
    every point and offset, CHUNK points at a time."""
    out = np.empty(len(col))
    for lo in range(0, len(col), CHUNK):
        hi = lo + CHUNK
        ax, ay, az, dx, dy, dz, inv = segs.take(col[lo:hi, None] + offsets, axis=1)      # (n, k) each
        qx, qy, qz = q[:, lo:hi, None]
        wx, wy, wz = qx - ax, qy - ay, qz - az
        t = wx * dx + wy * dy + wz * dz
        t *= inv
        np.maximum(t, 0.0, out=t)
        np.minimum(t, 1.0, out=t)
        wx -= t * dx
        wy -= t * dy
        wz -= t * dz
        wx *= wx
        wy *= wy
        wz *= wz
        wx += wy
        wx += wz
        wx.min(axis=1, out=out[lo:hi])
    return out


def _distance(q: np.ndarray, seg_of: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Distance (n,) of points q (n, 3) from the polyline pts, over the WINDOW segments around seg_of."""
    return np.sqrt(_nearest2(np.ascontiguousarray(q.T), seg_of, _segments(pts), _WINDOW))


_FRAC = np.linspace(0.0, 1.0, REFINE + 1)      # an interval's refinement samples, as fractions of it
_OWN = np.array([WINDOW])                      # a point's own segment, in ``_segments`` columns
_WINDOW = np.arange(2 * WINDOW + 1)            # the WINDOW segments either side of it and its own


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
    segs = _segments(pts - pts[0])        # the check runs relative to the first point: rounding as small as
    inner = u[1:-1]                       # the run, wherever it is
    for _ in range(FIT_TRIES):
        try:
            with warnings.catch_warnings():      # FITPACK's "s too small" notice: the fit is measured below
                warnings.simplefilter("ignore", RuntimeWarning)
                (t, c, k), _ = _splprep()(pts.T, w=w, u=u, k=DEGREE, s=s)
        except Exception:           # FITPACK refuses (too few points for the degree, ...): no fit
            return None
        ctrl = np.column_stack([np.asarray(ci, dtype=np.float64)[:len(t) - k - 1] for ci in c])
        ctrl[0], ctrl[-1] = pts[0], pts[-1]
        t = np.asarray(t, dtype=np.float64)
        if _within(t, ctrl - pts[0], segs, inner, coarse, tolerance):
            return t, ctrl
        s /= 4.0
    return None


def _within(t: np.ndarray, ctrl: np.ndarray, segs: np.ndarray, inner: np.ndarray, grid: np.ndarray,
            tolerance: float) -> bool:
    """True when the spline (knots t, control points ctrl) stays within ``tolerance`` mm of the polyline
    (its ``_segments`` segs, the parameters ``inner`` of its inner vertices), checked on samples at the
    parameters ``grid`` (each taken to belong to the segment its parameter is in) and refined where needed.

    The distance to the polyline is 1-Lipschitz, so between two samples q_i, q_j at distances d_i, d_j it
    is at most (d_i + d_j + l) / 2, l the curve's length between them: bounded by the chord times
    ARC_SLACK (samples closer than a tolerance, on a curve whose radius is many tolerances). Intervals
    whose bound exceeds the tolerance are split REFINE ways, up to REFINE_LEVELS times; a sample outside
    the tolerance, or an interval still over it after the last level, fails the fit.

    Each sample's distance is first taken to its own segment only: an upper bound of the distance over the
    window, which decides every sample and interval it keeps within the tolerance. The window's distance
    is computed only for the samples where that bound does not (over the tolerance, or at an end of an
    interval over it), so the decisions are those of the window's distance at every sample."""
    spline = BSpline(t, np.ascontiguousarray(ctrl.T), DEGREE)
    for _ in range(REFINE_LEVELS):
        q = spline.derivatives(grid, 0, 0)[0]         # (3, n): one contiguous row per axis
        col = inner.searchsorted(grid, side="right")
        d = np.sqrt(_nearest2(q, col, segs, _OWN))   # own segment: at least the window's distance
        step = q[:, 1:] - q[:, :-1]
        step *= step
        arc = ARC_SLACK * np.sqrt(step.sum(axis=0))
        bound = 0.5 * (d[:-1] + d[1:] + arc)
        unsure = d > tolerance
        over = bound > tolerance
        unsure[:-1] |= over
        unsure[1:] |= over
        redo = np.flatnonzero(unsure)
        if redo.size:
            d[redo] = np.sqrt(_nearest2(q[:, redo], col[redo], segs, _WINDOW))
            bound = 0.5 * (d[:-1] + d[1:] + arc)
        if not float(d.max()) <= tolerance:
            return False
        over = np.flatnonzero(bound > tolerance)
        if over.size == 0:
            return True
        lo, hi = grid[over], grid[over + 1]
        grid = (lo[:, None] + (hi - lo)[:, None] * _FRAC).reshape(-1)
    return False


def fit_polylines(items: Iterable, tolerance_default: float) -> Iterator:
    """The item stream with each run of a CAM polyline (module docstring) replaced by its fitted ``Nurbs``
    when the fit is within the run's G64 tolerance (P, else ``tolerance_default``); the rest unchanged.

    Each line is looked at once: its direction is taken when it arrives and compared with the run's last."""
    run: list[Line] = []
    last = None                 # unit direction of run[-1] if another line may follow it in the run
    straight = True             # every joint of the run turns by at most STRAIGHT_RAD
    for item in items:
        if type(item) is Line and item.length > 0:
            v = _direction(item)
            if run:
                turn = _turn(last, v) if last is not None and v is not None else math.inf
                if turn <= RUN_MAX_TURN_RAD and len(run) < RUN_MAX_LINES and _same_motion(run[-1], item):
                    straight = straight and turn <= STRAIGHT_RAD
                else:
                    yield from _flush(run, straight, tolerance_default)
                    run, straight = [], True
            run.append(item)
            last = v
            continue
        yield from _flush(run, straight, tolerance_default)   # a zero-length line (no direction) ends a run
        run, straight = [], True
        yield item
    yield from _flush(run, straight, tolerance_default)


def _same_motion(a: Line, b: Line) -> bool:
    """Lines a and b have the same feed and blend mode (a run's lines do)."""
    return a.feed == b.feed and (a.blend is b.blend or a.blend == b.blend)


def _flush(run: list[Line], straight: bool, tolerance_default: float) -> Iterator:
    """The run's lines, or the Nurbs fitted to them (``straight``: the run does not turn)."""
    if len(run) < RUN_MIN_LINES or straight:    # straight: a line cut into pieces, taken as one span
        yield from run
        return
    a = run[0]
    tol = tolerance_default if a.blend.p is None else a.blend.p
    if not tol > 0:
        yield from run
        return
    pts = np.array([run[0].coords[0]] + [g.coords[1] for g in run], dtype=np.float64)
    fitted = fit_run(pts, FIT_SHARE * tol)
    if fitted is None:
        yield from run
        return
    knots, ctrl = fitted
    curve = Nurbs(DEGREE, ctrl, np.ones(len(ctrl)), knots, feed=a.feed, blend=a.blend, line=a.line)
    curve.fitted = True             # the junctions at its ends take the other share of the tolerance
    yield curve
