"""Symmetric clothoid pair: the curvature-continuous transition that replaces a corner between two lines (mm).

A corner at vertex V turns the direction u1 of the incoming line into u2 by the deflection angle
D = acos(u1 . u2) (0 < D < pi). The pair consists of two clothoids of length L each, mirror images about
the corner's bisector. On the first one (0 <= s <= L, s the arc length from its start P0 = V - d u1)

    kappa(s) = D s / L^2,   theta(s) = D s^2 / (2 L^2)   (tangent angle from u1, towards n),
    P(s) = P0 + a (C(t) u1 + S(t) n),   t = (s / L) sqrt(D / pi),   a = L sqrt(pi / D),

with the Fresnel integrals C(t) = int_0^t cos(pi x^2 / 2) dx, S(t) = int_0^t sin(pi x^2 / 2) dx
(``fresnel_sc``: their power series, t <= 1 here) and n the unit normal of u1 in the corner's plane, towards
u2. The second clothoid is the first one seen backwards from the end P3 = V + d u2 (direction -u2, normal m
towards -u1). So the curvature rises linearly from 0 to D / L at the middle and falls back to 0: kappa' = +-D / L^2 is constant,
tangent and curvature match both lines (kappa = 0) exactly, and s is the exact arc length.

With t1 = sqrt(D / pi) (the middle), the trim distance from V along each line and the deviation from the
programmed corner are, in closed form,

    d = a (C(t1) + S(t1) tan(D / 2)),    deviation = a S(t1).

The deviation is the largest distance of the pair from the two programmed lines: a point of the first half
is at distance y(s) = a S(t) <= a S(t1) from the incoming line (y grows with s), the second half likewise from
the outgoing one, and the middle point is at a S(t1) from both (symmetry).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from cnc.geometry.arclength import clip_lengths
from cnc.geometry.base import Blend
from cnc.geometry.frenet import vector_norm


FRESNEL_MAX_T = 1.0          # fresnel_sc's argument bound: a pair's t never exceeds sqrt(D / pi) < 1
_FRESNEL_TERMS = 13          # terms of each series: the first left out is below 6e-24 at t = 1
# C(t) = t sum_n c_n y^n, S(t) = t^3 sum_n s_n y^n, y = t^4 (highest power first, for Horner's rule)
_C_SERIES = tuple((-1) ** n * (0.5 * math.pi) ** (2 * n) / (math.factorial(2 * n) * (4 * n + 1))
                  for n in reversed(range(_FRESNEL_TERMS)))
_S_SERIES = tuple((-1) ** n * (0.5 * math.pi) ** (2 * n + 1) / (math.factorial(2 * n + 1) * (4 * n + 3))
                  for n in reversed(range(_FRESNEL_TERMS)))


def fresnel_sc(t):
    """(S(t), C(t)): the Fresnel integrals int_0^t sin(pi x^2 / 2) dx and int_0^t cos(pi x^2 / 2) dx of ``t``
    (a float or an array), 0 <= t <= FRESNEL_MAX_T.

    Their power series C(t) = sum_n (-1)^n (pi/2)^(2n) t^(4n+1) / ((2n)! (4n+1)), S(t) = sum_n (-1)^n
    (pi/2)^(2n+1) t^(4n+3) / ((2n+1)! (4n+3)), the first 13 terms by Horner's rule in t^4. The series
    alternate with falling terms for t <= 1, so the truncation error is below the first term left out,
    (pi/2)^26 / (26! 53) < 6e-24 at t = 1; the rounding error of the evaluation is a few units in the last
    place (below 1e-15 relative; the terms' magnitudes sum to at most 1.3 times the result). Floats give
    floats and arrays arrays, by the same arithmetic."""
    t2 = t * t
    y = t2 * t2
    c = s = 0.0
    for cn, sn in zip(_C_SERIES, _S_SERIES):
        c = c * y + cn
        s = s * y + sn
    return s * (t2 * t), c * t


@functools.lru_cache(maxsize=4096)
def shape_ratios(deflection: float) -> tuple[float, float]:
    """(d / L, deviation / L) of a symmetric pair of deflection angle ``deflection`` (rad, 0 < D < pi);
    memoized by the angle (a corner asks for its ratios several times while it is sized)."""
    t1 = math.sqrt(deflection / math.pi)
    s1, c1 = (float(x) for x in fresnel_sc(t1))
    a = math.sqrt(math.pi / deflection)
    return a * (c1 + s1 * math.tan(0.5 * deflection)), a * s1


class Clothoid:
    """The symmetric clothoid pair of half length ``half`` (mm) in the corner at ``vertex`` (mm) turning the
    unit direction ``u1`` into ``u2``; it starts at vertex - d u1 and ends at vertex + d u2 (see the module).

    Offers the Segment contract (``cnc.geometry.base``) plus ``curvature_derivative`` (1/mm^2) and
    ``deviation`` (mm, its largest distance from the programmed corner).
    """

    kind = "clothoid"

    def __init__(self, vertex, u1, u2, half: float, *, feed: float, rapid: bool = False,
                 blend: Blend = Blend(), line: int = 0) -> None:
        v = np.asarray(vertex, dtype=np.float64)
        u1, u2 = np.asarray(u1, dtype=np.float64), np.asarray(u2, dtype=np.float64)
        c = min(max(float(u1 @ u2), -1.0), 1.0)
        n, m = u2 - c * u1, -u1 + c * u2
        n_norm = vector_norm(n)
        self.deflection = math.atan2(n_norm, c)
        if not (0.0 < self.deflection < math.pi) or not half > 0:
            raise ValueError(f"clothoid corner needs 0 < deflection < pi and half length > 0, "
                             f"got {self.deflection!r} rad and {half!r} mm")
        self.half = float(half)
        self.u1, self.u2 = u1, u2
        self.n, self.m = n / n_norm, m / vector_norm(m)
        d_ratio, dev_ratio = shape_ratios(self.deflection)
        self.trim = d_ratio * self.half                 # d, mm
        self.deviation = dev_ratio * self.half          # mm
        self.vertex = v
        self.start, self.end = v - self.trim * u1, v + self.trim * u2
        self._a = self.half * math.sqrt(math.pi / self.deflection)
        self._scale = math.sqrt(self.deflection / math.pi) / self.half      # t per mm of s
        self.feed, self.rapid, self.blend, self.line = float(feed), bool(rapid), blend, int(line)

    @property
    def length(self) -> float:
        """Arc length 2 L, mm (exact: s is the curve's own parameter)."""
        return 2.0 * self.half

    @property
    def peak_curvature(self) -> float:
        """Curvature at the middle, D / L (1/mm): the largest on the pair."""
        return self.deflection / self.half

    def _halves(self, s: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(arc lengths clipped, first-half mask, distance from the nearer end) for ``s`` mm."""
        s = clip_lengths(s, self.length)
        # the nearer end's distance: s itself on the first half (there 2L - s >= L >= s, also when rounded)
        return s, s <= self.half, np.minimum(s, self.length - s)

    def point(self, s: np.ndarray | float) -> np.ndarray:
        """Positions (n, 3) mm at arc lengths ``s``; point(0) is start and point(length) is end exactly."""
        s, first, sigma = self._halves(s)
        fs, fc = fresnel_sc(sigma * self._scale)
        fc, fs = self._a * fc, self._a * fs
        p1 = self.start[:, None] + (self.u1[:, None] * fc + self.n[:, None] * fs)       # (3, n): axis rows
        p2 = self.end[:, None] + (-self.u2[:, None] * fc + self.m[:, None] * fs)
        return _points(np.where(first, p1, p2))

    def tangent(self, s: np.ndarray | float) -> np.ndarray:
        """Unit tangents (n, 3): cos(theta) u1 + sin(theta) n on the first half, cos(theta) u2 - sin(theta) m
        on the second (theta measured from the nearer end)."""
        s, first, sigma = self._halves(s)
        theta = 0.5 * self.deflection * (sigma / self.half) ** 2
        c, sn = np.cos(theta), np.sin(theta)
        return _points(np.where(first, self.u1[:, None] * c + self.n[:, None] * sn,
                                self.u2[:, None] * c - self.m[:, None] * sn))

    def curvature(self, s: np.ndarray | float) -> np.ndarray:
        """Curvature (n,) 1/mm: D sigma / L^2, sigma the distance (mm) from the nearer end."""
        _, _, sigma = self._halves(s)
        return self.deflection * sigma / (self.half * self.half)

    def curvature_derivative(self, s: np.ndarray | float) -> np.ndarray:
        """d kappa / ds (n,) 1/mm^2: +D / L^2 on the first half (the middle included: its left limit, so its
        magnitude there is the sup), -D / L^2 on the second."""
        s, first, _ = self._halves(s)
        k1 = self.deflection / (self.half * self.half)
        return np.where(first, k1, -k1)

    def frenet(self, s: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(r1, r2, r3) (n, 3): the arc-length derivatives T, kappa N and kappa' N - kappa^2 T at ``s`` (a plane
        curve, no torsion); N is the unit normal towards the inside of the corner (the tangent turned by
        +90 degrees in the plane of u1, n)."""
        s, first, sigma = self._halves(s)
        theta = 0.5 * self.deflection * (sigma / self.half) ** 2
        f = first[:, None]
        # each point's half: T = c A + s B, N = sign (c B - s A) with (A, B, sign) = (u1, n, +1) on the first
        # half and (u2, -m, -1) on the second (the same products, negated exactly)
        a, b = np.where(f, self.u1, self.u2), np.where(f, self.n, -self.m)
        c, sn = np.cos(theta)[:, None], np.sin(theta)[:, None]
        t = a * c
        t += b * sn
        normal = b * c
        normal -= a * sn
        k1 = self.deflection / (self.half * self.half)
        k = (self.deflection * sigma / (self.half * self.half))[:, None]        # ``curvature``
        dk = np.where(f, k1, -k1)                                               # ``curvature_derivative``
        np.negative(normal, out=normal, where=~f)
        r3 = dk * normal
        r3 -= (k * k) * t
        return t, k * normal, r3

    def curvature_maxima(self) -> np.ndarray:
        """The one interior curvature maximum: the middle, s = L (mm)."""
        return np.array([self.half])

    def __repr__(self) -> str:
        return (f"Clothoid(corner {self.vertex.tolist()}, deflection={math.degrees(self.deflection):.6g} deg, "
                f"length={self.length:.6g} mm, deviation={self.deviation:.3g} mm, line={self.line})")


def _points(rows: np.ndarray) -> np.ndarray:
    """The (n, 3) C-ordered array of the axis rows ``rows`` (3, n) (the layout the rest of the path reads)."""
    return np.ascontiguousarray(rows.T)


class ClothoidTable:
    """The clothoid pieces of a span as arrays, evaluated together (one Fresnel call for all of them).

    Row i holds segment i's start, end, u1, n, u2, m (each (k, 3)), a, t-per-mm scale, half length and
    deflection (k,); ``point``, ``tangent`` and ``curvature`` take row indices and arc lengths (mm) along the
    rows' segments and compute what each ``Clothoid`` method computes, elementwise.
    """

    __slots__ = ("start", "end", "u1", "n", "u2", "m", "a", "scale", "half", "deflection")

    def __init__(self, pieces: list[Clothoid]) -> None:
        for name in ("start", "end", "u1", "n", "u2", "m"):
            setattr(self, name, np.array([getattr(c, name) for c in pieces], dtype=np.float64).reshape(-1, 3))
        self.a = np.array([c._a for c in pieces], dtype=np.float64)
        self.scale = np.array([c._scale for c in pieces], dtype=np.float64)
        self.half = np.array([c.half for c in pieces], dtype=np.float64)
        self.deflection = np.array([c.deflection for c in pieces], dtype=np.float64)

    def _halves(self, row: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        half = self.half[row]
        s = np.minimum(np.maximum(s, 0.0), 2.0 * half)
        first = s <= half
        return first, np.where(first, s, 2.0 * half - s), half

    def point(self, row: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Positions (n, 3) mm of rows ``row`` at their arc lengths ``s`` (mm)."""
        first, sigma, _ = self._halves(row, s)
        fs, fc = fresnel_sc(sigma * self.scale[row])
        a = self.a[row]
        fc, fs = (a * fc)[:, None], (a * fs)[:, None]
        p1 = self.start[row] + (fc * self.u1[row] + fs * self.n[row])
        p2 = self.end[row] + (fc * -self.u2[row] + fs * self.m[row])
        return np.where(first[:, None], p1, p2)

    def tangent(self, row: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Unit tangents (n, 3) of rows ``row`` at arc lengths ``s`` (mm)."""
        first, sigma, half = self._halves(row, s)
        theta = 0.5 * self.deflection[row] * (sigma / half) ** 2
        c, sn = np.cos(theta)[:, None], np.sin(theta)[:, None]
        return np.where(first[:, None], c * self.u1[row] + sn * self.n[row], c * self.u2[row] - sn * self.m[row])

    def curvature(self, row: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Curvature (n,) 1/mm of rows ``row`` at arc lengths ``s`` (mm)."""
        _, sigma, half = self._halves(row, s)
        return self.deflection[row] * sigma / (half * half)
