"""Exact NURBS segment (G06.2, G5.2): rational B-spline evaluated in homogeneous coordinates (mm).

One B-spline carries the 4 coefficient rows [w*x, w*y, w*z, w] (``BSpline``: polynomial pieces in the
power basis, evaluated by Horner's rule, numpy only); the curve and its rational derivatives follow from
the quotient rule (A = homogeneous xyz part, w = weight part):

    C   = A / w
    C'  = (A'  - w' C) / w
    C'' = (A'' - 2 w' C' - w'' C) / w
    C''' = (A''' - 3 w' C'' - 3 w'' C' - w''' C) / w          (for d kappa / du)

With all weights 1 (a polynomial B-spline, e.g. a fitted CAM polyline) w = 1 and w' = w'' = 0: the spline
carries the 3 rows [x, y, z] and C^(k) = A^(k) directly.

curvature kappa = |C' x C''| / |C'|^3 (1/mm). Arc length and the arc-length-to-parameter map come from
an adaptive Gauss-Legendre table over the knot spans plus Newton refinement (cnc.geometry.arclength).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from cnc.geometry.arclength import ArcLengthTable, clip_lengths
from cnc.geometry.base import Blend
from cnc.geometry.parametric import ArcLengthCurve

_DS_MAX = 2.0               # mm, longest table interval
_GRID_PER_SPAN = 64         # samples of d kappa / du per knot span when bracketing curvature maxima
_CHUNK = 2048               # parameters per pass of BSpline.derivatives (its temporaries stay in cache)


ROOT_STEPS = 40             # regula falsi steps refining the curvature maxima (all of a curve's at once)


def horner(coef: np.ndarray, x: np.ndarray) -> np.ndarray:
    """sum_q coef[q] x^q by Horner's rule, elementwise: ``coef`` (K, ...) holds the power-basis coefficients
    on its first axis (each coef[q] broadcast against ``x``). The kernel of every polynomial evaluation of
    the path: B-spline pieces (``BSpline``) and corner quintics (``cnc.blend.quintic``)."""
    if len(coef) == 1:
        return coef[0] + np.zeros_like(x)
    out = coef[-1] * x
    out += coef[-2]
    for c in coef[-3::-1]:
        out *= x
        out += c
    return out


def _basis_polynomials(knots: np.ndarray, ls: np.ndarray, k: int) -> np.ndarray:
    """(k + 1, k + 1, P) power-basis coefficients in x = u - t[l] of the basis functions N_{l-k+r,k}
    (r = 0 .. k, first axis; powers second) on each non-empty knot interval l of ``ls`` (P,).

    Cox-de Boor's recurrence N_{i,j} = (u - t_i) / (t_{i+j} - t_i) N_{i,j-1}
    + (t_{i+j+1} - u) / (t_{i+j+1} - t_{i+1}) N_{i+1,j-1} applied to polynomials: u - t_i = x + (t_l - t_i)
    and t_{i+j+1} - u = (t_{i+j+1} - t_l) - x, so each step is a product by a linear factor (a shift of the
    powers), all intervals at once. The denominators are positive on a non-empty interval."""
    size = k + 1
    t = knots[ls + np.arange(1 - k, k + 1)[:, None]] - knots[ls]     # row q: t[l + 1 - k + q] - t[l]
    n = np.zeros((size, size, ls.size))
    n[0, 0] = 1.0
    for j in range(1, size):
        right, left = t[k:k + j, None], t[k - j:k, None]              # t[l + 1 + r] - t[l], t[l - j + 1 + r] - t[l]
        temp = n[:j] / (right - left)                                 # N_{l-j+1+r, j-1} / (t[l+1+r] - t[l-j+1+r])
        np.multiply(right, temp, out=n[:j])                           # function r: (t[l+1+r] - t[l] - x) temp[r]
        n[j] = 0.0
        n[:j, 1:] -= temp[:, :-1]
        n[1:j + 1] -= left * temp                                     # function r + 1: (x + t[l] - t[l-j+1+r]) temp[r]
        n[1:j + 1, 1:] += temp[:, :-1]                                # (power k of degree j - 1 is zero: dropped)
    return n


@functools.cache
def _derivative_map(k: int) -> tuple[np.ndarray, np.ndarray]:
    """(power, factor), (k + 1, k + 1) and (k + 1, k + 1, 1, 1): the nu-th derivative of sum_p a_p x^p has
    the coefficient a[power[nu, q]] factor[nu, q] = a_{q+nu} (q+nu)! / q! at x^q (0 where q + nu > k)."""
    nu, q = np.indices((k + 1, k + 1))
    factor = np.where(q + nu <= k, [[math.perm(b + a, a) for b in range(k + 1)] for a in range(k + 1)], 0.0)
    return np.minimum(q + nu, k), factor[:, :, None, None].astype(np.float64)


class BSpline:
    """The B-spline sum_i c_i N_i(u) of ``degree`` k on clamped ``knots`` with (dim, n) ``coefficients``
    (c_i is column i), as polynomial pieces: on each non-empty knot interval [t_l, t_l+1) the Taylor
    polynomial sum_q a_q x^q in the local parameter x = u - t_l, evaluated with its derivatives by Horner's
    rule (``derivatives``).

    The conversion at construction is closed-form (``_basis_polynomials``: Cox-de Boor's recurrence on
    polynomials, then a_q = sum_r (c_{l-k+r} - c_{l-k}) N_r[q], plus c_{l-k} for q = 0: relative to a
    control point of the interval, so the rounding is of the curve's local size, not of its coordinates).
    The power basis about the interval's start is well conditioned for these degrees with x local
    (0 <= x <= t_l+1 - t_l). The table holds, per interval, the coefficients of every derivative order nu =
    0 .. k, a_{q+nu} (q+nu)! / q! for the powers q, zero-padded to k + 1 powers, so that an evaluation of the
    consecutive orders first .. last is one searchsorted, one take of a contiguous block of table rows and
    one stacked Horner pass whatever the orders. Each u is taken on its interval t[l] <= u < t[l+1] (at and
    beyond the end of the range, the last one; before the start, the first): a derivative at a knot is the
    right-hand one, as scipy.interpolate.BSpline's.
    """

    def __init__(self, knots: np.ndarray, coefficients: np.ndarray, degree: int) -> None:
        k = degree
        dim, n = coefficients.shape
        self.knots, self.degree, self.dim = knots, k, dim
        ls = np.flatnonzero(knots[k:n] < knots[k + 1:n + 1]) + k      # the non-empty intervals l
        self._starts = np.ascontiguousarray(knots[ls])
        self._inner = self._starts[1:]                                # interval = number of these <= u
        basis = _basis_polynomials(knots, ls, k)                      # (r, q, P)
        ctrl = coefficients[:, ls - k + np.arange(k + 1)[:, None]]    # (dim, r, P): c_{l-k+r}
        origin = ctrl[:, :1]
        a = np.matmul(basis.T, (ctrl - origin).T).transpose(1, 2, 0)   # (q, dim, P): sum over r
        a[0] += origin[:, 0]
        power, factor = _derivative_map(k)
        table = a.take(power, axis=0) * factor                        # [nu, q]: the nu-th derivative's
        self._table = table.reshape((k + 1) ** 2 * dim, ls.size)

    def derivatives(self, u: np.ndarray, first: int, last: int) -> np.ndarray:
        """d^nu/du^nu at the parameters ``u`` (m,) for nu = first .. last (0 is the value): (last - first + 1,
        dim, m), C-ordered (one contiguous row per coordinate). Long ``u`` go _CHUNK parameters at a time,
        so that the temporaries stay small; orders above the degree are zero."""
        k, dim = self.degree, self.dim
        out_orders = last - first + 1
        top = min(last, k)
        if u.size > _CHUNK or top < last or first > k:
            out = np.zeros((out_orders, dim, u.size))
            if first <= k:
                for i in range(0, u.size, _CHUNK):
                    out[:top - first + 1, :, i:i + _CHUNK] = self._pieces(u[i:i + _CHUNK], first, top)
            return out
        return self._pieces(u, first, last)

    def _pieces(self, u: np.ndarray, first: int, last: int) -> np.ndarray:
        """``derivatives`` for 0 <= first <= last <= degree."""
        size, dim = self.degree + 1, self.dim
        block = size * dim
        i = self._inner.searchsorted(u, side="right")
        x = u - self._starts.take(i)
        g = self._table[first * block:(last + 1) * block].take(i, axis=1)
        g = g.reshape(last - first + 1, size, dim, u.size)[:, :size - first]   # powers above k - first: zero
        return horner(g.transpose(1, 0, 2, 3), x)


def _row_norms(d: np.ndarray) -> np.ndarray:
    """Euclidean norms (m,) of the columns of d (3, m)."""
    return np.sqrt(np.einsum("ij,ij->j", d, d))


def falling_roots(f, lo: np.ndarray, hi: np.ndarray, f_lo: np.ndarray, f_hi: np.ndarray,
                  xtol: float) -> np.ndarray:
    """Roots of the vectorized ``f`` in the brackets [lo, hi] (f_lo > 0 > f_hi), all refined together:
    regula falsi with the Illinois rule (an end kept twice in a row has its value halved), until every
    bracket is narrower than ``xtol`` or after ROOT_STEPS steps; one call of f per step for all brackets."""
    lo, hi, f_lo, f_hi = (np.array(x, dtype=np.float64) for x in (lo, hi, f_lo, f_hi))
    moved_lo = np.zeros(lo.size, dtype=bool)           # the last step moved lo (else hi)
    for step in range(ROOT_STEPS):
        x = hi - f_hi * (hi - lo) / (f_hi - f_lo)
        x = np.where((x > lo) & (x < hi), x, 0.5 * (lo + hi))
        fx = f(x)
        up, down = fx > 0, fx < 0                      # the root lies above x / below x
        if step:
            f_hi = np.where(up & moved_lo, 0.5 * f_hi, f_hi)
            f_lo = np.where(down & ~moved_lo, 0.5 * f_lo, f_lo)
        lo, f_lo = np.where(up, x, lo), np.where(up, fx, f_lo)
        hi, f_hi = np.where(down, x, hi), np.where(down, fx, f_hi)
        hit = ~(up | down)                             # f(x) = 0: the root itself
        lo, hi = np.where(hit, x, lo), np.where(hit, x, hi)
        moved_lo = up
        if np.all(hi - lo <= xtol):
            break
    return 0.5 * (lo + hi)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products (n, 3) of a, b (n, 3): np.cross's formula without its per-call overhead."""
    out = np.empty_like(a)
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    out[:, 0] = a1 * b2 - a2 * b1
    out[:, 1] = a2 * b0 - a0 * b2
    out[:, 2] = a0 * b1 - a1 * b0
    return out


def curvature_of(d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """Curvature |C' x C''| / |C'|^3 (n,) 1/mm from the parametric derivatives C', C'' (n, 3) (inf where
    C' = 0)."""
    v = np.linalg.norm(d1, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.linalg.norm(cross(d1, d2), axis=1) / v ** 3
    return np.where(v > 0, k, np.inf)


def dcurvature_of(d1: np.ndarray, d2: np.ndarray, d3: np.ndarray) -> np.ndarray:
    """d kappa / du (n,) from C', C'', C''' (n, 3): d|X|/du / |C'|^3 - 3 |X| (C'.C'') / |C'|^5 with
    X = C' x C'', X' = C' x C'''."""
    x = cross(d1, d2)
    nx = np.linalg.norm(x, axis=1)
    v = np.linalg.norm(d1, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        dnx = np.einsum("ij,ij->i", x, cross(d1, d3)) / nx
        g = dnx / v ** 3 - 3 * nx * np.einsum("ij,ij->i", d1, d2) / v ** 5
    return np.where((nx > 0) & (v > 0), g, 0.0)


def find_curvature_maxima(dcurvature, curvature, arclength, breaks: np.ndarray) -> np.ndarray:
    """Arc lengths (mm, increasing) of the interior local curvature maxima of a curve given by its vectorized
    ``dcurvature(u)``, ``curvature(u)`` and ``arclength(u)`` on the smooth pieces between ``breaks``.

    d kappa / du is sampled on _GRID_PER_SPAN points per piece; each change from + to - (values below a noise
    floor count as zero, so a circle has none) is refined by ``falling_roots``.
    """
    grid = np.unique(np.concatenate([np.linspace(a, b, _GRID_PER_SPAN + 1)
                                     for a, b in zip(breaks[:-1], breaks[1:])]))
    g = dcurvature(grid)
    kappa = curvature(grid)
    width = breaks[-1] - breaks[0]
    floor = 1e-9 * np.max(kappa[np.isfinite(kappa)], initial=0.0) / width
    sign = np.where(g > floor, 1, np.where(g < -floor, -1, 0))
    nz = np.flatnonzero(sign)
    i, j = nz[:-1], nz[1:]
    fall = (sign[i] > 0) & (sign[j] < 0)
    if not fall.any():
        return np.empty(0)
    i, j = i[fall], j[fall]
    roots = falling_roots(dcurvature, grid[i], grid[j], g[i], g[j], 1e-10 * width)
    return arclength(roots)


def _validate(degree: int, points: np.ndarray, weights: np.ndarray, knots: np.ndarray) -> None:
    """Raise ValueError naming the first NURBS rule that the data break."""
    n = len(points)
    if int(degree) != degree or degree < 1:
        raise ValueError(f"NURBS degree must be a whole number >= 1, got {degree!r}")
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"NURBS control points must be an (n, 3) array (X, Y, Z in mm), got shape {points.shape}")
    if n < degree + 1:
        raise ValueError(f"NURBS of degree {degree} needs at least {degree + 1} control points, got {n}")
    if weights.shape != (n,):
        raise ValueError(f"NURBS needs one weight per control point: {n} points, {weights.size} weights")
    if knots.shape != (n + degree + 1,):
        raise ValueError(f"NURBS needs control points + degree + 1 = {n + degree + 1} knots, got {knots.size}")
    if not (np.all(np.isfinite(points)) and np.all(np.isfinite(weights)) and np.all(np.isfinite(knots))):
        raise ValueError("NURBS control points, weights and knots must be finite numbers")
    if np.any(weights <= 0):
        raise ValueError(f"NURBS weights must be > 0, got {weights[weights <= 0][0]:g}")
    if np.any(np.diff(knots) < 0):
        i = int(np.argmax(np.diff(knots) < 0))
        raise ValueError(f"NURBS knots must be non-decreasing: knot {i + 2} ({knots[i + 1]:g}) "
                         f"< knot {i + 1} ({knots[i]:g})")
    k = degree + 1
    if np.any(knots[:k] != knots[0]) or np.any(knots[-k:] != knots[-1]):
        raise ValueError(f"NURBS knots must be clamped: the first and last {k} knots (degree + 1) must be equal")
    if knots[-1] <= knots[0]:
        raise ValueError("NURBS knot vector spans no parameter range (first knot == last knot)")
    if knots[k] == knots[0] or knots[-k - 1] == knots[-1]:
        raise ValueError(f"NURBS first and last knots repeated more than degree + 1 ({k}) times: the curve "
                         "would not start and end at its first and last control points")
    _, counts = np.unique(knots[k:-k], return_counts=True)
    if counts.size and counts.max() > degree:
        raise ValueError(f"NURBS interior knot repeated more than degree ({degree}) times: the curve would break")


class Nurbs(ArcLengthCurve):
    """Rational B-spline of ``degree`` with (n, 3) ``control_points`` (mm), n ``weights`` and clamped ``knots``.

    ``feed`` is mm/s; ``tolerance`` (mm) is the arc-length accuracy target (Table 1: 1e-6 mm).
    """

    kind = "nurbs"
    rapid = False

    def __init__(self, degree: int, control_points, weights, knots, *, feed: float,
                 blend: Blend = Blend(), line: int = 0, tolerance: float = 1e-6) -> None:
        points = np.array(control_points, dtype=np.float64)
        weights = np.array(weights, dtype=np.float64).reshape(-1)
        knots = np.array(knots, dtype=np.float64).reshape(-1)
        _validate(degree, points, weights, knots)
        if not tolerance > 0:
            raise ValueError(f"NURBS arc-length tolerance must be > 0 mm, got {tolerance!r}")
        self.degree, self.control_points, self.weights, self.knots = int(degree), points, weights, knots
        self.feed, self.blend, self.line, self.tolerance = float(feed), blend, int(line), float(tolerance)
        self.start, self.end = points[0].copy(), points[-1].copy()     # clamped: the curve ends there
        self._rational = bool(np.any(weights != 1.0))
        coefficients = np.vstack([points.T * weights, weights]) if self._rational else points.T
        self._spline = BSpline(knots, coefficients, self.degree)    # rows [x, y, z] or [w x, w y, w z, w]
        self.domain = (float(knots[0]), float(knots[-1]))
        self._table = ArcLengthTable.build(self.speed, np.unique(knots), self.tolerance, _DS_MAX)
        if not self._table.length > 0:
            raise ValueError("NURBS has zero length (all control points coincide)")
        self._maxima: np.ndarray | None = None
        self._last_param: tuple[np.ndarray, np.ndarray] | None = None      # (s, u) of the last ``param``

    # -- parameter space ---------------------------------------------------------------------------

    def _rows(self, u: np.ndarray, first: int, last: int) -> np.ndarray:
        """C^(nu) for nu = first .. last, (last - first + 1, 3, n): from order 0 for a rational spline (the
        quotient rule needs the lower orders), from any order for a polynomial one."""
        hs = self._spline.derivatives(u, first, last)
        if not self._rational:
            return hs
        w = hs[:, 3]
        out = hs[:, :3] / w[0]                  # A^(k) / w
        ws = w[1:] / w[0]                       # w^(i) / w, i = 1 .. last
        for k in range(1, last + 1):            # Leibniz rule on A = w C, solved for C^(k)
            for i in range(1, k + 1):
                out[k] -= math.comb(k, i) * ws[i - 1] * out[k - i]
        return out

    def _points(self, u: np.ndarray | float, first: int, last: int) -> tuple[np.ndarray, ...]:
        """C^(nu) (n, 3) for nu = first .. last at parameters ``u`` (clipped to the knot range): views of one
        C-ordered (orders, n, 3) array."""
        rows = self._rows(self._u(u), 0 if self._rational else first, last)[-(last - first + 1):]
        return tuple(np.ascontiguousarray(rows.transpose(0, 2, 1)))

    def _u(self, u: np.ndarray | float) -> np.ndarray:
        return np.clip(np.asarray(u, dtype=np.float64).reshape(-1), *self.domain)

    def evaluate(self, u: np.ndarray | float) -> np.ndarray:
        """Curve points C(u) (n, 3) mm at parameters ``u`` (clipped to the knot range)."""
        return self._points(u, 0, 0)[0]

    def derivatives(self, u: np.ndarray | float, order: int = 2) -> tuple[np.ndarray, ...]:
        """(C, C', ..., C^(order)) at parameters ``u``, each (n, 3): mm, mm/u, mm/u^2, mm/u^3 (order <= 3)."""
        return self._points(u, 0, order)

    def parametric_derivatives(self, u: np.ndarray | float, order: int) -> tuple[np.ndarray, ...]:
        """(C', ..., C^(order)) at parameters ``u``: a polynomial spline does not evaluate C for them."""
        return self._points(u, 1, order)

    def speed(self, u: np.ndarray) -> np.ndarray:
        """|C'(u)| (n,), mm per unit parameter."""
        if not self._rational:
            return _row_norms(self._spline.derivatives(u, 1, 1)[0])
        h, h1 = self._spline.derivatives(u, 0, 1)
        w = h[3]
        d = h1[:3] * w - h1[3] * h[:3]                          # C' = (A' w - w' A) / w^2
        return _row_norms(d) / (w * w)

    def curvature_at(self, u: np.ndarray | float) -> np.ndarray:
        """Curvature |C' x C''| / |C'|^3 (n,) 1/mm at parameters ``u`` (inf where C' = 0)."""
        return curvature_of(*self.parametric_derivatives(u, 2))

    def _dcurvature(self, u: np.ndarray | float) -> np.ndarray:
        """d kappa / du (n,) at parameters ``u`` (``dcurvature_of``)."""
        return dcurvature_of(*self.parametric_derivatives(u, 3))

    def arclength(self, u: np.ndarray | float) -> np.ndarray:
        """Arc length S(u) (n,) mm from the start of the curve to parameter ``u``."""
        return self._table.length_at(self._u(u), self.speed)

    def param(self, s: np.ndarray | float) -> np.ndarray:
        """Parameter u (n,) at arc lengths ``s`` (mm, clipped to [0, length]).

        Hermite first guess on the table (within ~1e-7 mm) and one Newton step: S(param(s)) = s to
        rounding level, well inside ``tolerance``. The ends map to the ends of the knot range exactly (so end
        tangents and curvatures are the curve's own there). The last call's map is kept: points, curvatures
        and Frenet derivatives asked at the same arc lengths in a row map them once.
        """
        s = clip_lengths(s, self.length)
        last = self._last_param
        if last is not None and last[0].shape == s.shape and np.array_equal(last[0], s):
            return last[1].copy()
        u = self._table.param(s, self.speed, newton_steps=1)
        u[s <= 0.0] = self.domain[0]
        u[s >= self.length] = self.domain[1]
        self._last_param = (s, u.copy())
        return u

    # -- the Segment contract ----------------------------------------------------------------------

    @property
    def length(self) -> float:
        """Arc length, mm (adaptive Gauss-Legendre, error well below ``tolerance``)."""
        return self._table.length

    def curvature_maxima(self) -> np.ndarray:
        """Arc lengths (mm, increasing) of the interior local maxima of curvature.

        d kappa / du is sampled on a fine grid per knot span; each change from + to - (values below a
        noise floor count as zero, so a circle has none) is refined by ``falling_roots``.
        """
        if self._maxima is None:
            self._maxima = self._find_maxima()
        return self._maxima.copy()

    def _find_maxima(self) -> np.ndarray:
        return find_curvature_maxima(self._dcurvature, self.curvature_at, self.arclength, np.unique(self.knots))

    def __repr__(self) -> str:
        return (f"Nurbs(degree={self.degree}, {len(self.control_points)} control points, "
                f"length={self.length:.6g} mm, feed={self.feed:g} mm/s, line={self.line})")
