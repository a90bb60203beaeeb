"""A clamped NURBS of degree >= 2 cut where its curvature may jump: at every interior knot of multiplicity
m > degree - 2 (a degree-1 curve, a polyline, is left whole: its knots are corners the span stage stops or
blends at already).

A B-spline of degree p is C^(p-m) at a knot of multiplicity m, so a quadratic one (Fanuc ``G06.2 P3``,
LinuxCNC ``G5.1``) is only C1 at each simple knot and a cubic one at a double knot: the curvature jumps
there, and a path crossed at speed v through a curvature jump dk changes its normal acceleration by
v^2 dk in one instant, which no jerk limit allows. Cut there, each piece is C2 inside, and the jump becomes
a junction between two segments, which the blending stage treats like any curvature jump (a transition
within the G64 tolerance, or a stop): :func:`split_curves` cuts the item stream as it enters that stage.

The cut is exact: Boehm's knot insertion (in homogeneous coordinates for a rational curve) raises the
knot to multiplicity p, where the curve passes through one control point; the two halves are then
clamped B-splines of the same degree with the original knot values. Units: control points mm, knots and
weights unitless.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

import numpy as np

from cnc.geometry.nurbs import Nurbs


def _insert(p: int, knots: np.ndarray, h: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
    """Knot ``u`` inserted once (Boehm): the new knot vector and (n + 1, d) homogeneous control points."""
    k = int(np.searchsorted(knots, u, side="right")) - 1          # knots[k] <= u < knots[k + 1]
    out = np.empty((len(h) + 1, h.shape[1]))
    out[:k - p + 1] = h[:k - p + 1]
    out[k + 1:] = h[k:]
    i = np.arange(k - p + 1, k + 1)
    a = ((u - knots[i]) / (knots[i + p] - knots[i]))[:, None]
    out[k - p + 1:k + 1] = a * h[i] + (1.0 - a) * h[i - 1]
    return np.insert(knots, k + 1, u), out


def split_below_c2(degree: int, points, weights, knots) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(control points (n, 3) mm, weights (n,), knots) of each piece of a clamped NURBS cut at its interior
    knots of multiplicity > degree - 2; one piece (the input) where there is none or the degree is 1.
    Pieces whose control points all coincide (no length) are left out."""
    points = np.asarray(points, dtype=np.float64)
    weights = np.asarray(weights, dtype=np.float64).reshape(-1)
    knots = np.asarray(knots, dtype=np.float64).reshape(-1)
    p = int(degree)
    values, counts = np.unique(knots[p + 1:len(knots) - p - 1], return_counts=True)
    cuts = [float(u) for u, m in zip(values, counts) if m > p - 2] if p >= 2 else []
    if not cuts:
        return [(points, weights, knots)]
    h = np.hstack([points * weights[:, None], weights[:, None]])
    pieces = []
    for u in cuts:
        for _ in range(p - int(np.count_nonzero(knots == u))):
            knots, h = _insert(p, knots, h, u)
        j = int(np.searchsorted(knots, u, side="left"))             # knots[j .. j + p - 1] == u
        pieces.append((h[:j], np.append(knots[:j + p], u)))
        h, knots = h[j - 1:], np.insert(knots[j:], 0, u)
    pieces.append((h, knots))
    out = []
    for hp, kp in pieces:
        w = hp[:, -1]
        pts = hp[:, :-1] / w[:, None]
        if np.ptp(pts, axis=0).max() > 0.0:
            out.append((pts, w, kp))
    return out


def split_curves(items: Iterable) -> Iterator:
    """The item stream with each NURBS segment replaced by its :func:`split_below_c2` pieces (same feed,
    blend mode and source line); other items, and corner transitions, pass unchanged."""
    for item in items:
        if getattr(item, "kind", None) == "nurbs" and not getattr(item, "deviation", 0.0) and item.degree >= 2:
            pieces = split_below_c2(item.degree, item.control_points, item.weights, item.knots)
            if len(pieces) > 1:
                for p, w, k in pieces:
                    yield Nurbs(item.degree, p, w, k, feed=item.feed, blend=item.blend, line=item.line,
                                tolerance=item.tolerance)
                continue
        yield item
