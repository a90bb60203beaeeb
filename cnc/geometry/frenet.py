"""Arc-length derivatives of a path: r'(s) = T, r''(s) = kappa N, r'''(s) = -kappa^2 T + kappa' N + kappa tau B.

Along a path r(s) traversed with path velocity v = ds/dt, a = d2s/dt2, j = d3s/dt3 the axes see

    velocity     v r'
    acceleration a r' + v^2 r''
    jerk         j r' + 3 v a r'' + v^3 r'''

(the Frenet frame in arc length), so r', r'' and r''' bound every axis component (cnc.spans.limits).
``frenet(seg, s)`` returns them for any segment: the segment's own ``frenet(s)`` (closed form for lines and
arcs, the NURBS's parametric derivatives), else finite differences of its tangents. Units: 1, 1/mm, 1/mm^2.
"""

from __future__ import annotations

import math

import numpy as np


def vector_norm(v: np.ndarray) -> float:
    """Euclidean length of the vector ``v`` (k,): ``np.linalg.norm(v)``'s own arithmetic (the root of
    v . v), without its per-call dispatch."""
    return math.sqrt(v @ v)


def row_norms(x: np.ndarray) -> np.ndarray:
    """Euclidean lengths (n,) of the rows of ``x`` (n, k): ``np.linalg.norm(x, axis=1)``'s own arithmetic
    (the row sums of x * x, then the square root), without its per-call dispatch."""
    return np.sqrt(np.add.reduce(x * x, axis=1))


def from_parametric(d1: np.ndarray, d2: np.ndarray, d3: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(r', r'', r''') (each (n, 3)) from the derivatives C', C'', C''' (n, 3) of a curve C(u) in any
    parameter u with |C'| > 0. With sigma = |C'|, T = C'/sigma, sigma' = T.C'':

        r''  = (C'' - T sigma') / sigma^2
        r''' = (C''' - sigma sigma' r'' - T sigma'') / sigma^3 - 2 sigma' r'' / sigma^2,
        sigma'' = sigma r''.C'' + T.C''' (the derivative of sigma' = T.C'').
    """
    sigma = np.sqrt(np.einsum("ij,ij->i", d1, d1))[:, None]
    t = d1 / sigma
    ds = np.einsum("ij,ij->i", t, d2)[:, None]
    s2 = sigma * sigma
    r2 = (d2 - t * ds) / s2
    dds = sigma * np.einsum("ij,ij->i", r2, d2)[:, None] + np.einsum("ij,ij->i", t, d3)[:, None]
    r3 = (d3 - sigma * ds * r2 - t * dds) / sigma ** 3 - 2.0 * ds * r2 / s2
    return t, r2, r3


def frenet(seg, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(r', r'', r''') (n, 3) of ``seg`` at its arc lengths ``s`` (mm)."""
    s = np.atleast_1d(np.asarray(s, dtype=np.float64))
    own = getattr(seg, "frenet", None)
    if own is not None:
        return own(s)
    # any other segment: central differences of the unit tangent (h = 1e-4 of its length, at least 1e-6 mm)
    length = seg.length
    h = max(1e-4 * length, 1e-6)
    lo, hi = np.clip(s - h, 0.0, length), np.clip(s + h, 0.0, length)
    lo2, hi2 = np.clip(s - 2 * h, 0.0, length), np.clip(s + 2 * h, 0.0, length)
    t = seg.tangent(s)
    w = np.maximum(hi - lo, 1e-300)[:, None]
    r2 = (seg.tangent(hi) - seg.tangent(lo)) / w
    r3 = (seg.tangent(hi2) - 2 * t + seg.tangent(lo2)) / np.maximum(0.25 * (hi2 - lo2) ** 2, 1e-300)[:, None]
    return t, r2, r3
