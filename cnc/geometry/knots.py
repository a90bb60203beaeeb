"""Knot insertion, and a B-spline cut into the curves it is made of where it is not curvature-continuous.

A B-spline of degree p is C^(p - m) at an interior knot of multiplicity m. Where p - m <= 1 (every interior
knot of a degree-1 or degree-2 curve, a double knot of a cubic) its curvature may jump there, and where
p - m = 0 its tangent too. The motion has to take such a knot as a joint between two curves (blended or
stopped at, like any other), not as the inside of one smooth span: crossed at speed, a curvature jump
changes the normal acceleration v^2 |delta kappa| within one period, far above the jerk limit.

``split_nonsmooth`` cuts a ``Nurbs`` at those knots into clamped pieces that trace the same curve:
Boehm's knot insertion (in homogeneous coordinates, so rational curves too) raises the knot's
multiplicity to p + 1, where the B-spline falls apart into two clamped ones.
"""

from __future__ import annotations

import numpy as np

from cnc.geometry.nurbs import Nurbs


def insert_knot(knots: np.ndarray, ctrl: np.ndarray, degree: int, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """(knots, control points) of the same B-spline with the knot ``tau`` inserted once.

    ``ctrl`` is (n, d): homogeneous rows [w x, w y, w z, w] for a rational curve. With t_k <= tau < t_(k+1),
    Q_i = a_i P_i + (1 - a_i) P_(i-1), a_i = (tau - t_i) / (t_(i+p) - t_i), for k - p < i <= k; the control
    points before keep their place and the ones after move up by one (Boehm)."""
    p = degree
    k = int(np.searchsorted(knots, tau, side="right")) - 1
    if not (p <= k < len(ctrl)):
        raise ValueError(f"knot {tau!r} is not inside the B-spline's parameter range")
    i = np.arange(k - p + 1, k + 1)
    a = ((tau - knots[i]) / (knots[i + p] - knots[i]))[:, None]
    new = np.empty((len(ctrl) + 1, ctrl.shape[1]))
    new[:k - p + 1] = ctrl[:k - p + 1]
    new[k - p + 1:k + 1] = a * ctrl[i] + (1.0 - a) * ctrl[i - 1]
    new[k + 1:] = ctrl[k:]
    return np.insert(knots, k + 1, tau), new


def nonsmooth_knots(knots: np.ndarray, degree: int) -> np.ndarray:
    """The interior knots (increasing) where a B-spline of ``degree`` on ``knots`` is at most C1."""
    inner = knots[degree + 1:len(knots) - degree - 1]
    values, counts = np.unique(inner, return_counts=True)
    return values[degree - counts <= 1]


def split_nonsmooth(curve: Nurbs) -> list[Nurbs]:
    """``curve`` cut at its ``nonsmooth_knots`` into Nurbs of the same degree, feed, blend mode, line and
    arc-length tolerance, in order; each piece is the original curve on its knot interval. Pieces that do
    not move (all control points equal) are left out. A curve that is C2 everywhere comes back alone."""
    p = curve.degree
    cuts = nonsmooth_knots(curve.knots, p)
    if cuts.size == 0:
        return [curve]
    w = curve.weights[:, None]
    knots, ctrl = curve.knots, np.hstack([curve.control_points * w, w])
    pieces = []
    for tau in cuts:
        while np.count_nonzero(knots == tau) < p + 1:
            knots, ctrl = insert_knot(knots, ctrl, p, float(tau))
        first = int(np.searchsorted(knots, tau, side="left"))
        pieces.append((knots[:first + p + 1], ctrl[:first]))
        knots, ctrl = knots[first:], ctrl[first:]
    pieces.append((knots, ctrl))
    out = []
    for n, (t, c) in enumerate(pieces):
        pts, wts = c[:, :3] / c[:, 3:], c[:, 3]
        if n == 0:                              # the curve's own ends, not w x / w rounded
            pts[0] = curve.control_points[0]
        if n == len(pieces) - 1:
            pts[-1] = curve.control_points[-1]
        if np.all(pts == pts[0]):
            continue
        out.append(Nurbs(p, pts, wts, t, feed=curve.feed, blend=curve.blend, line=curve.line,
                         tolerance=curve.tolerance))
    return out
