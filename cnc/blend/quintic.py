"""G2 quintic transitions for junctions with arcs and NURBS, and the trimmed parts of the segments they join.

At a junction of segments a and b that is not curvature-continuous (a corner, or a tangent joint where the
curvature vector jumps: a line into an arc), a is cut at arc length len_a - d and b at d (mm). Between the
cut points P0 (on a) and P5 (on b), with unit tangents T0, T5 and curvature vectors K0 = kappa0 N0,
K5 = kappa5 N5 there, the quintic Bezier curve with lambda = c |P5 - P0| (c: ``end_speed``, 1 + 0.3 (turn /
90 degrees)^2, so that a sharp corner's turn is spread along the curve) and

    P1 = P0 + lambda/5 T0,   P2 = P0 + 2 lambda/5 T0 + lambda^2/20 K0,
    P4 = P5 - lambda/5 T5,   P3 = P5 - 2 lambda/5 T5 + lambda^2/20 K5

has r'(0) = lambda T0, r''(0) = lambda^2 K0 (and the same at the end), so its tangent and curvature vector
equal the neighbours' at both ends: G2. It is a ``Quintic`` segment: one polynomial span, evaluated in the
power basis (numpy, Horner), with the arc-length table of ``cnc.geometry.arclength`` on its speed, so its
arc length, curvature and Frenet derivatives are those of the degree-5 NURBS of the same control points.

Its deviation from the programmed path is bounded by the largest distance of DENSE samples of it from dense
samples (a polyline) of the two removed parts, plus what the samples miss: the distance of a point between
quintic samples from the nearer one (from bounds on |C'| and |C''|; the distance is 1-Lipschitz) and the sag
kappa h^2 / 8 of the programmed polyline (``deviation``). The cut d shrinks until that total is within the
tolerance.

Units: mm, 1/mm.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from cnc.geometry.arc import Arc
from cnc.geometry.arclength import ArcLengthTable, clip_lengths
from cnc.geometry.base import Blend
from cnc.geometry.frenet import frenet, row_norms, vector_norm
from cnc.geometry.line import Line
from cnc.geometry.nurbs import Nurbs, curvature_of, dcurvature_of, find_curvature_maxima, horner
from cnc.geometry.parametric import ArcLengthCurve

SAMPLES = 384                # quintic samples for the deviation
PATH_SAMPLES = 128           # samples of each removed programmed part
MIN_CUT_MM = 1e-5            # shortest cut: below it the junction is kept
ATTEMPTS = 24                # cuts tried per junction
TIE_MM = 1e-9               # a cut this close to the part already taken starts where that part ends
DS_MAX_MM = 2.0              # longest arc-length table interval, mm (as a NURBS's)
MIN_SPEED = 0.25             # the quintic's parametric speed must stay above this share of lambda (no cusp)
_U = np.linspace(0.0, 1.0, SAMPLES)
_BINOM = np.array([1.0, 5.0, 10.0, 10.0, 5.0, 1.0])


def _bernstein(u: np.ndarray) -> np.ndarray:
    """(n, 6) degree-5 Bernstein basis at ``u``."""
    i = np.arange(6)
    return _BINOM * u[:, None] ** i * (1.0 - u[:, None]) ** (5 - i)


_B = _bernstein(_U)
_B4 = np.array([1.0, 4.0, 6.0, 4.0, 1.0]) * _U[:, None] ** np.arange(5) * (1.0 - _U[:, None]) ** (4 - np.arange(5))


def control_points(p0, t0, k0, p5, t5, k5, c: float = 1.0) -> np.ndarray:
    """The (6, 3) control points of the G2 quintic from P0 (T0, K0) to P5 (T5, K5) (module docstring) with
    end speed |r'| = c lambda (``end_speed``; c = 1: lambda): r'(0) = c lambda T0, r''(0) = (c lambda)^2 K0,
    so the curvature vector at each end is K whatever c > 0."""
    d = p5 - p0
    lam = c * vector_norm(d)
    return np.array([p0, p0 + lam / 5 * t0, p0 + 2 * lam / 5 * t0 + lam * lam / 20 * k0,
                     p5 - 2 * lam / 5 * t5 + lam * lam / 20 * k5, p5 - lam / 5 * t5, p5])


END_SPEED_GAIN = 0.3         # end_speed: c = 1 + END_SPEED_GAIN (turn / 90 degrees)^2


def end_speed(t0: np.ndarray, t5: np.ndarray) -> float:
    """The end speed factor c of the quintic between unit tangents t0 and t5: 1 + 0.3 (turn / (pi/2))^2 for
    the angle it turns (1.3 at 90 degrees, 2.2 at a reversal).

    With c = 1 a sharp corner's quintic crowds its turn into the middle: at a 90 degree line corner within
    0.01 mm its curvature peaks at 38 /mm over 0.051 mm, and the axis jerk limit allows 1.5 mm/s along it
    against 2.6 mm/s with c = 1.3 (the corner's clothoid pair: 2.5); at 135 degrees 0.80 against 1.6 mm/s.
    Faster ends spread the turn along a longer curve within the same deviation. (Larger c, about 2 at 90
    degrees, fits as well but bulges; the speed is not monotone in c, so c stays on its first rise.)"""
    cos = min(max(float(np.dot(t0, t5)), -1.0), 1.0)
    turn = math.acos(cos) / (0.5 * math.pi)
    return 1.0 + END_SPEED_GAIN * turn * turn


def _distance_to_polyline(p: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Upper bound (n,) on the distance of points p (n, 3) from the polyline through pts (m, 3): the distance
    to the two segments at each point's nearest vertex (exact on a dense smooth polyline; never below), both
    candidates in one pass.

    The nearest vertex (the first of equals) by comparing every one: |v|^2 - 2 p . v (|p - v|^2 less |p|^2)
    for all points and vertices in one matrix product, coordinates taken from the first vertex (so the terms
    are of the polyline's size, not of its coordinates: a rounding error near 1e-16 of its square)."""
    n, m = len(p), len(pts)
    o = pts[0]
    v = pts - o
    vt = np.empty((4, m))
    np.multiply(v.T, -2.0, out=vt[:3])
    np.add.reduce(v * v, axis=1, out=vt[3])
    x = np.empty((n, 4))
    np.subtract(p, o, out=x[:, :3])
    x[:, 3] = 1.0
    j = (x @ vt).argmin(axis=1)
    i = np.empty(2 * n, dtype=j.dtype)                  # the segments before and after each nearest vertex
    np.subtract(j, 1, out=i[:n])
    i[n:] = j
    np.clip(i, 0, m - 2, out=i)
    seg = pts[1:] - pts[:-1]                             # each polyline segment once, then the candidates'
    dd = np.einsum("ij,ij->i", seg, seg)
    dd[~(dd > 0)] = 1.0                                  # a repeated vertex (or NaN): no division by 0
    d = seg.take(i, axis=0)
    w = np.empty((2 * n, 3))
    w[:n] = p
    w[n:] = p
    w -= pts.take(i, axis=0)
    t = np.einsum("ij,ij->i", w, d)
    t /= dd.take(i)
    np.clip(t, 0.0, 1.0, out=t)
    d *= t[:, None]
    w -= d
    w *= w
    dist = np.add.reduce(w, axis=1)                      # ``row_norms``, in place
    np.sqrt(dist, out=dist)
    return np.minimum(dist[:n], dist[n:])


def _path(parts) -> np.ndarray:
    """The vertices (m, 3) of the polyline of the removed parts in path order, a joint that ends one part and
    starts the next (the same point) once: the two segments at it are the parts' own."""
    pieces = [parts[0].points]
    for r in parts[1:]:
        pieces.append(r.points[1:] if np.array_equal(r.points[0], pieces[-1][-1]) else r.points)
    return np.concatenate(pieces)


_ARANGE = np.arange(PATH_SAMPLES, dtype=np.float64)


def _samples(s0: float, s1: float) -> np.ndarray:
    """PATH_SAMPLES arc lengths evenly spaced on [s0, s1] mm: ``np.linspace(s0, s1, PATH_SAMPLES)``'s own
    arithmetic (i * step + s0, the last exactly s1) without its per-call overhead."""
    s = _ARANGE * ((s1 - s0) / (PATH_SAMPLES - 1))
    s += s0
    s[-1] = s1
    return s


class Removed(NamedTuple):
    """The samples of a programmed part a transition replaces (``_removed``)."""

    points: np.ndarray          # (PATH_SAMPLES, 3) mm, the first at its start, the last at its end exactly
    sag: float                  # mm, how far the polyline of the points may be from the part
    frame: tuple                # (r', r'', r''') (PATH_SAMPLES, 3) at the points


def _removed(seg, s0: float, s1: float) -> Removed:
    """Dense points of ``seg`` on [s0, s1] mm (the first at s0, the last at s1 exactly), the sag bound (mm)
    of that polyline and the Frenet derivatives (r', r'', r''') there (their first and last rows: the cut
    points' tangent and curvature vector). The sag: kappa_max h^2 / 8 with kappa_max the largest curvature on
    [s0, s1], taken at the samples and at the segment's interior curvature maxima in between (a line's is 0,
    a circle's constant, a spiral's monotone: at an end; a NURBS's at a sample or at one of its maxima)."""
    s = _samples(s0, s1)
    p = seg.point(s)
    with np.errstate(divide="ignore", invalid="ignore"):
        frame = frenet(seg, s)
    k = math.sqrt(float(np.einsum("ij,ij->i", frame[1], frame[1]).max()))    # the root of the largest: the largest
    if k != k:                                  # a sample without a defined curvature: no finite bound
        k = math.inf
    m = seg.curvature_maxima()
    if len(m):
        m = m[(m > s0) & (m < s1)]
        if m.size:
            k = max(k, float(np.max(seg.curvature(m))))
    h = (s1 - s0) / (PATH_SAMPLES - 1)
    return Removed(p, k * h * h / 8.0, frame)


def _speeds(ctrl: np.ndarray) -> np.ndarray:
    """The quintic's parametric speed |C'(u)| (SAMPLES,) at the samples, from its hodograph: the degree-4
    Bezier curve of the control points 5 (P_{i+1} - P_i)."""
    return row_norms(_B4 @ (5.0 * (ctrl[1:] - ctrl[:-1])))


def deviation(ctrl: np.ndarray, *removed: tuple, speeds: np.ndarray | None = None) -> float:
    """Bound (mm) on the largest distance of the quintic ``ctrl`` from the programmed parts it replaces,
    given as their ``_removed`` samples in path order (a[sa:], any segment taken whole, and b[:sb]);
    ``speeds``: its ``_speeds`` when already known.

    Three terms: (1) the largest distance of the quintic's samples C(u_i) from the polyline of the removed
    parts (each at most its distance to the two polyline segments at its nearest vertex); (2) how far a point
    between two samples is from the nearer one: at most half the arc between them (``_between``); (3) the
    largest distance of the polyline from the programmed curve, its sag (``_removed``). The distance to a set
    is 1-Lipschitz, so the sum bounds the distance of every point of the quintic from the programmed path.
    """
    q = _B @ ctrl
    between = _between(ctrl, q, _speeds(ctrl) if speeds is None else speeds)
    return float(_distance_to_polyline(q, _path(removed)).max()) + between + max(r.sag for r in removed)


def _between(ctrl: np.ndarray, q: np.ndarray, speed: np.ndarray) -> float:
    """Half the longest arc (mm) of the quintic between consecutive samples q (SAMPLES, 3), bounded from
    their chords c_i and its sampled speeds ``speed`` (``_speeds``): with du = 1/(SAMPLES - 1), |C''| <= M
    (the largest control point of the second hodograph 20 (P_{i+2} - 2 P_{i+1} + P_i), the convex hull
    property), an arc is at most l = du (max |C'(u_i)| + M du / 2) long and its curvature at most k = M / m^2,
    m = min |C'(u_i)| - M du / 2; by Schur's comparison theorem (k l <= pi) its chord is at least the chord
    2 sin(k l / 2) / k of a circle arc of that length, so arc - chord <= l - 2 sin(k l / 2) / k <= k^2 l^3 / 24."""
    du = 1.0 / (SAMPLES - 1)
    d1 = ctrl[1:] - ctrl[:-1]
    m2 = float(row_norms(20.0 * (d1[1:] - d1[:-1])).max())
    arc = du * (float(speed.max()) + 0.5 * du * m2)            # l: no arc between samples is longer
    low = float(speed.min()) - 0.5 * du * m2
    if low > 0.0:
        k = m2 / (low * low)
        if k * arc <= math.pi:
            chord = math.sqrt(float(np.add.reduce((c := q[1:] - q[:-1]) * c, axis=1).max()))
            arc = min(arc, chord + k * k * arc ** 3 / 24.0)
    return 0.5 * arc


def _speed_ok(ctrl: np.ndarray, speeds: np.ndarray) -> bool:
    """The quintic's parametric speed (``speeds``, ``_speeds``) stays above MIN_SPEED lambda (no cusp or loop
    from a reversal)."""
    lam = vector_norm(ctrl[-1] - ctrl[0])
    return lam > 0 and float(speeds.min()) >= MIN_SPEED * lam


def fit(a, a_from: float, b, tolerance: float, avail_a: float, avail_b: float, tangent: bool, middle=None):
    """(d, control points, deviation) of the G2 quintic replacing the junction of a (whose part before
    ``a_from`` mm is already taken) and b, cutting d mm off each (d <= avail_a, avail_b), within
    ``tolerance`` mm; None if no cut of at least MIN_CUT_MM fits. ``tangent``: the joint is tangent (only
    the curvature jumps), so the deviation falls as d^2, else as d. ``middle``: a segment between a and b
    that the quintic replaces whole (a short arc rounding a corner, ``cnc.blend.stream``); its deviation
    counts like that of the removed parts of a and b."""
    d = min(avail_a, avail_b)
    whole = () if middle is None else (_removed(middle, 0.0, middle.length),)
    for _ in range(ATTEMPTS):
        if not d >= MIN_CUT_MM:
            return None
        sa, sb = a.length - d, d
        if sa < a_from:
            if a_from - sa > TIE_MM:       # the cut would reach into the part the junction before took
                d = 0.5 * d
                continue
            sa = a_from                    # equal but for rounding: the cut starts where that junction ended
        removed_a, removed_b = _removed(a, sa, a.length), _removed(b, 0.0, sb)
        (ta, ka, _), (tb, kb, _) = removed_a.frame, removed_b.frame
        ctrl = control_points(removed_a.points[0], ta[0], ka[0], removed_b.points[-1], tb[-1], kb[-1],
                              end_speed(ta[0], tb[-1]))                      # at a(sa) and b(sb)
        speeds = _speeds(ctrl)
        if np.isfinite(ctrl).all() and _speed_ok(ctrl, speeds):
            dev = deviation(ctrl, removed_a, *whole, removed_b, speeds=speeds)
            if dev <= tolerance:
                return d, ctrl, dev
            ratio = (tolerance / dev) ** (0.5 if tangent else 1.0)
            d *= min(0.9, max(0.05, 0.9 * ratio))
        else:
            d *= 0.5
    return None


class Quintic(ArcLengthCurve):
    """The G2 quintic Bezier transition with (6, 3) control points ``ctrl`` (mm), as a segment.

    A single-span polynomial curve: C(u) = P0 + sum_k a_k u^k (0 <= u <= 1), the power-basis coefficients
    a_k (mm) taken from the control points relative to P0 (so they are of the curve's size, not of its
    coordinates), and its derivatives the same polynomials differentiated. Arc length and the map s -> u are
    the adaptive Gauss-Legendre table of ``cnc.geometry.arclength`` on its speed |C'(u)| (accuracy
    ``tolerance`` mm), as for every NURBS; the Frenet derivatives come from C', C'', C'''
    (``cnc.geometry.frenet.from_parametric``). It has the NURBS kind: a piece of varying curvature that the
    look-ahead checks along the span. ``deviation`` (mm) is its distance bound from the programmed path.
    """

    kind = "nurbs"
    degree = 5
    domain = (0.0, 1.0)

    def __init__(self, ctrl, *, feed: float, rapid: bool = False, blend: Blend = Blend(), line: int = 0,
                 tolerance: float = 1e-6, deviation: float = 0.0) -> None:
        ctrl = np.array(ctrl, dtype=np.float64)
        if ctrl.shape != (6, 3) or not np.all(np.isfinite(ctrl)):
            raise ValueError(f"a quintic transition needs 6 finite control points (X, Y, Z mm), got {ctrl.shape}")
        self.control_points, self.tolerance = ctrl, float(tolerance)
        self.start, self.end = ctrl[0].copy(), ctrl[-1].copy()
        self._origin = self.start[:, None]
        self.feed, self.rapid, self.blend, self.line = float(feed), bool(rapid), blend, int(line)
        self.deviation = float(deviation)
        a = _TO_POWER @ (ctrl - ctrl[0])                      # a_0 .. a_5 (a_0 = 0)
        self._coef = tuple(c[:, :, None] for c in (a, _DIFF[1][:, None] * a[1:], _DIFF[2][:, None] * a[2:],
                                                    _DIFF[3][:, None] * a[3:]))
        self._table = ArcLengthTable.build(self.speed, np.array(self.domain), self.tolerance, DS_MAX_MM)
        if not self._table.length > 0:
            raise ValueError("a quintic transition has zero length (all control points coincide)")
        self._maxima: np.ndarray | None = None

    # -- parameter space ---------------------------------------------------------------------------

    def derivatives(self, u: np.ndarray | float, order: int = 2) -> tuple[np.ndarray, ...]:
        """(C, C', ..., C^(order)) at parameters ``u`` (clipped to [0, 1]), each (n, 3): mm, mm/u, ... (order
        <= 3)."""
        u = np.minimum(np.maximum(np.asarray(u, dtype=np.float64).reshape(-1), 0.0), 1.0)
        return (_horner(self._coef[0], u, self._origin),) + tuple(_horner(self._coef[k], u)
                                                                 for k in range(1, order + 1))

    def evaluate(self, u: np.ndarray | float) -> np.ndarray:
        """Curve points C(u) (n, 3) mm."""
        return self.derivatives(u, order=0)[0]

    def speed(self, u: np.ndarray) -> np.ndarray:
        """|C'(u)| (n,), mm per unit parameter: the root of the sum of the squared axis rows of C' (no
        transposed copy)."""
        x, y, z = horner(self._coef[1], np.asarray(u, dtype=np.float64).reshape(-1))
        x *= x
        y *= y
        z *= z
        x += y
        x += z
        return np.sqrt(x, out=x)

    def curvature_at(self, u: np.ndarray | float) -> np.ndarray:
        """Curvature (n,) 1/mm at parameters ``u``."""
        return curvature_of(*self.derivatives(u)[1:])

    def arclength(self, u: np.ndarray | float) -> np.ndarray:
        """Arc length S(u) (n,) mm from the start to parameter ``u``."""
        return self._table.length_at(np.clip(np.asarray(u, dtype=np.float64).reshape(-1), 0.0, 1.0), self.speed)

    def param(self, s: np.ndarray | float) -> np.ndarray:
        """Parameter u (n,) at arc lengths ``s`` (mm, clipped to [0, length]); the ends map to 0 and 1 exactly."""
        s = clip_lengths(s, self.length)
        u = self._table.param(s, self.speed, newton_steps=1)
        u[s <= 0.0] = 0.0
        u[s >= self.length] = 1.0
        return u

    # -- the Segment contract ----------------------------------------------------------------------

    @property
    def length(self) -> float:
        """Arc length, mm."""
        return self._table.length

    def curvature_maxima(self) -> np.ndarray:
        """Arc lengths (mm, increasing) of the interior local maxima of curvature (``find_curvature_maxima``)."""
        if self._maxima is None:
            dk = lambda u: dcurvature_of(*self.derivatives(u, order=3)[1:])      # noqa: E731
            self._maxima = find_curvature_maxima(dk, self.curvature_at, self.arclength, np.array(self.domain))
        return self._maxima.copy()

    def __repr__(self) -> str:
        return (f"Quintic({self.start.tolist()} -> {self.end.tolist()}, length={self.length:.6g} mm, "
                f"deviation={self.deviation:.3g} mm, feed={self.feed:g} mm/s, line={self.line})")


def _horner(coef: np.ndarray, u: np.ndarray, origin: np.ndarray | None = None) -> np.ndarray:
    """origin + sum_k coef[k] u^k (n, 3) (C-ordered) for the power-basis coefficients ``coef`` (m, 3, 1: one
    column per axis) at parameters ``u`` (n,), by Horner's rule on axis rows (long inner loops); ``origin``
    (3, 1) or None (0)."""
    out = horner(coef, u)
    if origin is not None:
        out += origin
    return np.ascontiguousarray(out.T)


def _power_matrix() -> np.ndarray:
    """(6, 6) M with a_k = sum_i M[k, i] P_i: the degree-5 Bernstein basis in powers of u,
    C(5, i) u^i (1 - u)^(5 - i) = sum_k C(5, k) C(k, i) (-1)^(k - i) u^k."""
    m = np.zeros((6, 6))
    for k in range(6):
        for i in range(k + 1):
            m[k, i] = math.comb(5, k) * math.comb(k, i) * (-1) ** (k - i)
    return m


_TO_POWER = _power_matrix()
# d^m/du^m of u^k is k!/(k-m)! u^(k-m): the factors for k = m .. 5
_DIFF = {m: np.array([math.perm(k, m) for k in range(m, 6)], dtype=np.float64) for m in (1, 2, 3)}


def transition(ctrl: np.ndarray, *, feed: float, rapid: bool, blend, line: int, tolerance: float,
               deviation: float = 0.0) -> Quintic:
    """The quintic as a segment (its arc-length accuracy ``tolerance`` mm); the G2 ends are its own."""
    return Quintic(ctrl, feed=feed, rapid=rapid, blend=blend, line=line, tolerance=tolerance, deviation=deviation)


class NurbsPart:
    """The part s0 .. s1 (mm) of a NURBS, as a segment of its own (arc length from its start)."""

    kind = "nurbs"

    def __init__(self, base: Nurbs, s0: float, s1: float, start=None, end=None) -> None:
        self.base, self.s0, self._length = base, float(s0), float(s1) - float(s0)
        self.start = base.point(s0)[0] if start is None else np.asarray(start, dtype=np.float64)
        self.end = base.point(s1)[0] if end is None else np.asarray(end, dtype=np.float64)
        self.feed, self.rapid, self.blend, self.line = base.feed, base.rapid, base.blend, base.line

    @property
    def length(self) -> float:
        return self._length

    def _s(self, s) -> np.ndarray:
        return np.minimum(np.maximum(np.asarray(s, dtype=np.float64).reshape(-1), 0.0), self._length) + self.s0

    def point(self, s) -> np.ndarray:
        """Positions (n, 3) mm; point(0) is start and point(length) is end exactly."""
        local = np.asarray(s, dtype=np.float64).reshape(-1)
        p = self.base.point(self._s(s))
        p[local <= 0.0] = self.start
        p[local >= self._length] = self.end
        return p

    def tangent(self, s) -> np.ndarray:
        return self.base.tangent(self._s(s))

    def curvature(self, s) -> np.ndarray:
        return self.base.curvature(self._s(s))

    def frenet(self, s):
        return frenet(self.base, self._s(s))

    def curvature_maxima(self) -> np.ndarray:
        m = self.base.curvature_maxima() - self.s0
        return m[(m > 0.0) & (m < self._length)]

    def __repr__(self) -> str:
        return f"NurbsPart({self.base!r}, {self.s0:.6g} .. {self.s0 + self._length:.6g} mm)"


def part(seg, s0: float, s1: float, start: tuple | None, end: tuple | None):
    """The part s0 .. s1 (mm) of a segment as a segment: ``seg`` itself if whole, a Line, a sub-Arc (same
    centre, plane, direction; radius and height linear in the angle, so the same curve) or a ``NurbsPart``.
    ``start`` / ``end``: the exact end points to use (the neighbouring transitions'), None: the segment's."""
    if s0 <= 0.0 and s1 >= seg.length and start is None and end is None:
        return seg
    p0 = seg.start if s0 <= 0.0 and start is None else (np.asarray(start) if start is not None else seg.point(s0)[0])
    p1 = seg.end if s1 >= seg.length and end is None else (np.asarray(end) if end is not None else seg.point(s1)[0])
    kind = getattr(seg, "kind", "line")
    if kind == "line":
        return Line.of_floats(tuple(map(float, p0)), tuple(map(float, p1)), seg.feed, seg.rapid, seg.blend, seg.line)
    if kind == "arc":
        th0, th1 = (float(x) for x in seg.angle(np.array([s0, s1])))
        sweep = th1 - th0
        turns = 1 + max(0, math.floor(sweep / (2 * math.pi) - 1e-9))
        return Arc(p0, p1, seg.center, plane=seg.plane, clockwise=seg.clockwise, turns=turns, feed=seg.feed,
                   rapid=seg.rapid, blend=seg.blend, line=seg.line)
    if isinstance(seg, NurbsPart):
        return NurbsPart(seg.base, seg.s0 + s0, seg.s0 + s1, p0, p1)
    return NurbsPart(seg, s0, s1, p0, p1)
