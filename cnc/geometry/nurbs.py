"""Exact NURBS segment (G06.2, G5.2): rational B-spline evaluated in homogeneous coordinates (mm).

One B-spline carries the 4 coefficient rows [w*x, w*y, w*z, w] (``BSpline``: de Boor's
recurrence, vectorized over the parameters, numpy only); the curve and its rational derivatives follow from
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

import numpy as np

from cnc.geometry.arclength import ArcLengthTable, clip_lengths
from cnc.geometry.base import Blend
from cnc.geometry.parametric import ArcLengthCurve

_DS_MAX = 2.0               # mm, longest table interval
_GRID_PER_SPAN = 64         # samples of d kappa / du per knot span when bracketing curvature maxima
_CHUNK = 2048               # parameters per pass of BSpline.derivatives (its temporaries stay in cache)


ROOT_STEPS = 40             # regula falsi steps refining the curvature maxima (all of a curve's at once)


class BSpline:
    """The B-spline sum_i c_i N_i(u) of ``degree`` on clamped ``knots`` with (dim, n) ``coefficients``
    (c_i is column i), evaluated with its derivatives by ``derivatives``.

    Each u is taken on its knot interval t[l] <= u < t[l+1] (at and beyond the end of the range, the last
    one). Cox-de Boor's recurrence builds the degree + 1 non-zero basis functions there degree by degree, all
    parameters at once; the nu-th derivative applies nu steps of
    N_{i,j}' = j (N_{i,j-1} / (t[i+j] - t[i]) - N_{i+1,j-1} / (t[i+j+1] - t[i+1])) to the basis of degree
    ``degree - nu``. One pass over the degrees j = 1 .. degree serves every order: at degree j the basis and
    each order's derivative rows are divided by the same knot differences in one step. The intervals used
    must not be empty: end knots repeated at most degree + 1 times (``Nurbs`` checks it). The arithmetic is
    scipy's (``_deBoor_D``, then the coefficients summed in order), so the values are
    scipy.interpolate.BSpline's to the bit: the curvature-maximum search and the polyline fits would turn
    last-bit changes into other cuts.
    """

    def __init__(self, knots: np.ndarray, coefficients: np.ndarray, degree: int) -> None:
        k = degree
        dim, n = coefficients.shape
        self.knots, self.degree, self.dim = knots, k, dim
        self._inner = np.ascontiguousarray(knots[k + 1:n])        # interval l = k + (number of these <= u)
        # one column per interval l = k .. n - 1, rows: the knots t[l + 1 - k .. l + k]; the knot
        # differences t[l + i] - t[l + i - j] (i = 1 .. j) of every degree j = 2 .. k; 1 / (t[l + 1] - t[l]);
        # then c[:, l - k .. l]
        ls = np.arange(k, n)
        t = knots[np.arange(1 - k, k + 1)[:, None] + ls]
        widths = [t[k:k + j] - t[k - j:k] for j in range(2, k + 1)]
        with np.errstate(divide="ignore"):                        # empty intervals: never looked up
            inverse = 1.0 / (t[k:k + 1] - t[k - 1:k])
        c = coefficients[:, np.arange(-k, 1)[:, None] + ls].reshape(dim * (k + 1), ls.size)
        self._columns = np.ascontiguousarray(np.vstack([t, *widths, inverse, c]))
        self._widths = [slice(0)] * 2 + [slice(2 * k + (j - 1) * j // 2 - 1, 2 * k + (j + 2) * (j - 1) // 2)
                                         for j in range(2, k + 1)]   # rows of degree j's differences
        self._inverse_row = 2 * k + k * (k + 1) // 2 - 1

    def derivatives(self, u: np.ndarray, orders: tuple[int, ...]) -> list[np.ndarray]:
        """d^nu/du^nu at the parameters ``u`` (m,) for nu in ``orders`` (0 is the value): one (dim, m)
        array each, the transpose of a contiguous (m, dim) one (the points as rows). Long ``u`` go _CHUNK
        parameters at a time, so that the temporaries stay small."""
        if u.size <= _CHUNK:
            return self._derivatives(u, orders)
        out = [np.empty((u.size, self.dim)).T for _ in orders]
        for i in range(0, u.size, _CHUNK):
            for whole, part in zip(out, self._derivatives(u[i:i + _CHUNK], orders)):
                whole[:, i:i + _CHUNK] = part
        return out

    def _derivatives(self, u: np.ndarray, orders: tuple[int, ...]) -> list[np.ndarray]:
        k, dim, m = self.degree, self.dim, u.size
        nus = sorted({nu for nu in orders if 0 < nu <= k}, reverse=True)
        value = 0 in orders
        last = k if value or not nus else k - nus[-1]                 # the highest degree of basis needed
        g = self._columns.take(self._inner.searchsorted(u, side="right"), axis=1, mode="clip")
        right = g[k:k + last] - u                                     # row i - 1: t[l + i] - u
        left = u - g[k - last:k]                                      # row q: u - t[l + 1 - last + q]
        # y[0]: the basis of degree j; y[1 + r]: the derivative of order nus[r] after j - k + nus[r] of its
        # steps (it joins at degree k - nus[r] + 1 with the basis of degree k - nus[r]). w[:, 1 .. j]: their
        # quotients by the knot differences, between zero rows w[:, 0] and w[:, j + 1], so that a derivative
        # step y[i] = w[i - 1] - w[i] (i = 0 .. j) is one subtraction
        y = np.empty((1 + len(nus), k + 1, m))
        w = np.zeros((1 + len(nus), k + 2, m))
        top = 1                                                       # rows in use: the basis and the joined
        widths = self._widths
        for j in range(1, k + 1):
            if top <= len(nus) and nus[top - 1] == k - j + 1:       # j N / (knot differences), N of degree j - 1
                if top > 1:
                    y[1:top, :j] *= j
                if j > 1:
                    np.multiply(y[0, :j], j, out=y[top, :j])
                top += 1
            elif top > 1:
                y[1:top, :j] *= j
            low = 0 if j <= last else 1                               # the basis is still needed
            if j == 1:
                w[low:top, 1] = g[self._inverse_row]                  # 1 / (t[l + 1] - t[l])
            else:
                np.divide(y[low:top, :j], g[widths[j]], out=w[low:top, 1:j + 1])
            if low == 0:                                              # y[0][i] = w[i] right[i] + w[i - 1] left[..]
                b = w[0, 1:j + 1]
                np.multiply(b, right[:j], out=y[0, :j])
                y[0, j] = 0.0
                b *= left[last - j:]
                y[0, 1:j + 1] += b
            if top > 1:
                np.subtract(w[1:top, :j + 1], w[1:top, 1:j + 2], out=y[1:top, :j + 1])
        ctrl = g[self._inverse_row + 1:].reshape(dim, k + 1, m)       # c[:, l - k + a]
        have = ([0] if value else []) + nus                           # the orders in y[1 - value:]
        if not have:
            return [np.zeros((dim, m)) for _ in orders]
        sums = np.empty((len(have), m, dim)).transpose(0, 2, 1)      # stored as (m, dim): callers want rows
        np.add.reduce(ctrl * y[1 - value:, None], axis=2, out=sums)
        return [sums[have.index(nu)] if nu in have else np.zeros((dim, m)) for nu in orders]


def _row_norms(d: np.ndarray) -> np.ndarray:
    """Euclidean norms (m,) of the columns of d (3, m), summed as np.einsum sums an (m, 3) array's rows."""
    d = np.ascontiguousarray(d.T)
    return np.sqrt(np.einsum("ij,ij->i", d, d))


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

    def _homogeneous(self, u: np.ndarray, orders: tuple[int, ...]) -> list[np.ndarray]:
        """A^(nu) (and w^(nu) in row 3 when rational), (3 or 4, n), for nu in ``orders``."""
        return self._spline.derivatives(u, orders)

    def _u(self, u: np.ndarray | float) -> np.ndarray:
        return np.clip(np.asarray(u, dtype=np.float64).reshape(-1), *self.domain)

    def _rows(self, u: np.ndarray, orders: tuple[int, ...]) -> list[np.ndarray]:
        """C^(nu) (3, n) for nu in ``orders``: consecutive, from 0 for a rational spline (the quotient rule
        needs the lower orders), from any order for a polynomial one."""
        hs = self._homogeneous(u, orders)
        if not self._rational:
            return hs
        w = [h[3] for h in hs]
        binom = ((1,), (1, 1), (1, 2, 1), (1, 3, 3, 1))
        out: list[np.ndarray] = []
        for k in orders:                    # Leibniz rule on A = w C, solved for C^(k)
            acc = hs[k][:3].copy()
            for i in range(1, k + 1):
                acc -= binom[k][i] * w[i] * out[k - i]
            acc /= w[0]
            out.append(acc)
        return out

    def evaluate(self, u: np.ndarray | float) -> np.ndarray:
        """Curve points C(u) (n, 3) mm at parameters ``u`` (clipped to the knot range)."""
        return np.ascontiguousarray(self._rows(self._u(u), (0,))[0].T)

    def derivatives(self, u: np.ndarray | float, order: int = 2) -> tuple[np.ndarray, ...]:
        """(C, C', ..., C^(order)) at parameters ``u``, each (n, 3): mm, mm/u, mm/u^2, mm/u^3 (order <= 3)."""
        return tuple(np.ascontiguousarray(r.T) for r in self._rows(self._u(u), tuple(range(order + 1))))

    def parametric_derivatives(self, u: np.ndarray | float, order: int) -> tuple[np.ndarray, ...]:
        """(C', ..., C^(order)) at parameters ``u``: a polynomial spline does not evaluate C for them."""
        orders = tuple(range(1 if not self._rational else 0, order + 1))
        rows = self._rows(self._u(u), orders)
        return tuple(np.ascontiguousarray(r.T) for r in rows[-order:])

    def speed(self, u: np.ndarray) -> np.ndarray:
        """|C'(u)| (n,), mm per unit parameter."""
        if not self._rational:
            d, = self._homogeneous(u, (1,))
            return _row_norms(d)
        h, h1 = self._homogeneous(u, (0, 1))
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
