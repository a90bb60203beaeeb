"""Arc-length parametrization of a smooth curve: adaptive Gauss-Legendre table plus Newton inversion.

A curve with parameter ``u`` and speed ``|dP/du|`` (mm per unit of u) is reparametrized by arc length
``s`` (mm). ``ArcLengthTable`` holds only data (nodes ``u``, cumulative lengths ``s``, speeds at the nodes);
every method takes the vectorized ``speed(u) -> (n,)`` callable, so a table never refers back to its curve.

Accuracy: each leaf of the adaptive quadrature agrees with its two-half refinement to ``tolerance / 100``
(mm), so the total length is accurate to well below ``tolerance``; ``param(s)`` starts from a monotone
cubic Hermite interpolation of the inverse map on the table and refines with Newton steps
``u <- u - (S(u) - s) / |dP/du|``, where ``S(u)`` is the tabulated length plus a Gauss-Legendre integral
from the table node below ``u``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np

Speed = Callable[[np.ndarray], np.ndarray]

_GL_ORDER = 8          # nodes per leaf when building the table
_NEWTON_ORDER = 4      # nodes per partial-leaf integral in a Newton step (the leaf is already short)
_MAX_LEVELS = 48       # bisection depth limit (2^-48 of a knot span is below float resolution)
_MAX_ACTIVE = 1 << 18  # intervals refined at once; beyond this the table is accepted as it is


def clip_lengths(s: np.ndarray | float, length: float) -> np.ndarray:
    """Arc lengths as a flat float64 array clipped to [0, length] (mm); scalars become shape (1,)."""
    s = np.asarray(s, dtype=np.float64).reshape(-1)
    return np.minimum(np.maximum(s, 0.0), length)


def _gl_rule(order: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(order)
    return 0.5 * (x + 1.0), 0.5 * w          # nodes and weights on [0, 1]


_RULES = {n: _gl_rule(n) for n in (_GL_ORDER, _NEWTON_ORDER)}


def gauss_legendre(speed: Speed, a: np.ndarray, b: np.ndarray, order: int = _GL_ORDER) -> np.ndarray:
    """Integral of ``speed`` over each interval [a_i, b_i], one vectorized call (mm)."""
    x, w = _RULES.get(order) or _gl_rule(order)
    a = np.asarray(a, dtype=np.float64)
    h = np.asarray(b, dtype=np.float64) - a
    u = a[:, None] + h[:, None] * x[None, :]
    f = speed(u.reshape(-1)).reshape(u.shape)
    return h * (f @ w)


def _hermite_slopes(ds: np.ndarray, du: np.ndarray, f0: np.ndarray, f1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The end slopes (m0, m1) of the cubic Hermite interpolation of the inverse map u(s) (du/ds = 1/speed
    at the ends) on intervals of lengths ``ds`` (mm), parameter widths ``du`` and end speeds f0, f1 >= 0 (mm
    per unit parameter): du over the interval from each end's slope, or the secant ``du`` (linear) where
    the cubic would not be monotone (Fritsch-Carlson: both end slopes within 3x the secant) or a speed is
    zero (then ds / f is inf or nan and fails the test). Call under
    ``np.errstate(divide="ignore", invalid="ignore")``."""
    m0, m1 = ds / f0, ds / f1                          # du over the interval, from the end slopes
    ok = np.maximum(m0, m1) <= 3.0 * du                # nan (0 / 0) propagates and fails
    return np.where(ok, m0, du), np.where(ok, m1, du)


def _hermite_at(s: np.ndarray, s0: np.ndarray, ds: np.ndarray, u0: np.ndarray, du: np.ndarray,
                m0: np.ndarray, m1: np.ndarray, u1: np.ndarray) -> np.ndarray:
    """The cubic Hermite inverse u(s) at arc lengths ``s`` on intervals starting at (s0, u0) with its end
    slopes m0, m1 (``_hermite_slopes``), clipped to [u0, u1], u1 = u0 + du."""
    t = np.divide(s - s0, ds, out=np.full_like(s, 0.5), where=ds > 0)
    t2 = t * t
    t3 = t2 * t
    u = u0 + (t3 - 2 * t2 + t) * m0 + (-2 * t3 + 3 * t2) * du + (t3 - t2) * m1
    np.maximum(u, u0, out=u)
    return np.minimum(u, u1, out=u)


# ``build`` integrates and decides up to _STEP_LEVELS refinement levels per call of ``speed``, fewer where the
# deepest level would pass _STEP_INTERVALS intervals: below a few open intervals the numpy calls per level
# cost most, beyond them the speed evaluated for the children of early leaves does
_STEP_LEVELS = 3
_STEP_INTERVALS = 64


def _step(speed: Speed, parents: np.ndarray, first: bool) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """The refinement tree of depth 1 to ``_STEP_LEVELS`` below the intervals ``parents`` (rows a, b, f(a),
    f(b), integral over [a, b] in mm), from ONE vectorized call of ``speed`` (the Gauss-Legendre nodes of
    every interval below the parents and the speed at their new midpoints). On the ``first`` step only rows
    a, b are given, and the parents' integrals and end speeds are evaluated in the same call.

    Level l + 1 lists the left halves of level l's intervals, then their right halves. Returns (levels,
    bottom, sizes): levels 0 .. depth - 1 side by side as rows (a, m, b, integral over [a, m], over [m, b],
    f(a), f(m), f(b), over [a, b]); the bottom level as parent rows for the next step; the level sizes.
    """
    x, w = _RULES[_GL_ORDER]
    n = parents.shape[1]
    depth = max(1, min(_STEP_LEVELS, (_STEP_INTERVALS // n).bit_length() - 1))
    sizes = [n << d for d in range(depth + 1)]
    ends = np.cumsum([0] + sizes).tolist()         # level l is columns ends[l] .. ends[l + 1]
    inner = ends[-2]                               # the columns of levels 0 .. depth - 1
    g = np.empty((9, ends[-1]))
    a, m, b, left, right, fa, fm, fb, quad = g
    a[:sizes[0]], b[:sizes[0]] = parents[0], parents[1]
    for size, i, j, k in zip(sizes, ends, ends[1:], ends[2:]):
        np.multiply(np.add(a[i:j], b[i:j], out=m[i:j]), 0.5, out=m[i:j])
        h = j + size                           # the left halves at j .. h, the right ones at h .. k
        a[j:h], a[h:k], b[j:h], b[h:k] = a[i:j], m[i:j], m[i:j], b[i:j]
    skip = 0 if first else sizes[0]                # the parents' integrals are known after the first step
    width = b[skip:] - a[skip:]
    nodes = width[:, None] * x
    nodes += a[skip:, None]
    points = (m[:inner], a[:sizes[0]], b[:sizes[0]]) if first else (m[:inner],)
    f = speed(np.concatenate((nodes.reshape(-1), *points)))
    np.multiply(width, f[:nodes.size].reshape(-1, x.size) @ w, out=quad[skip:])
    fm[:inner] = f[nodes.size:nodes.size + inner]
    if first:
        fa[:sizes[0]], fb[:sizes[0]] = f[f.size - 2 * sizes[0]:f.size - sizes[0]], f[f.size - sizes[0]:]
    else:
        fa[:skip], fb[:skip], quad[:skip] = parents[2], parents[3], parents[4]
    for size, i, j, k in zip(sizes, ends, ends[1:], ends[2:]):
        h = j + size
        fa[j:h], fa[h:k], fb[j:h], fb[h:k] = fa[i:j], fm[i:j], fm[i:j], fb[i:j]
        left[i:j], right[i:j] = quad[j:h], quad[h:k]
    return g[:, :inner], g[(0, 2, 5, 7, 8), inner:], sizes


def _accepted(level: np.ndarray, tolerance: float, ds_max: float, width_min: float) -> np.ndarray:
    """Which intervals of ``level`` (rows as in ``_step``'s levels) are leaves (see ``build``)."""
    a, m, b, left, right, fa, fm, fb, coarse = level
    fine = left + right
    width = b - a
    m0, m1 = _hermite_slopes(fine, width, fa, fb)
    guess = _hermite_at(left, 0.0, fine, a, width, m0, m1, a + width)   # the inverse at the midpoint
    return (((np.abs(coarse - fine) <= tolerance / 100.0) & (fine <= ds_max)
             & (np.abs(guess - m) * fm <= tolerance / 10.0)) | (width <= width_min))


def _leaves(speed: Speed, breaks: np.ndarray, tolerance: float, ds_max: float) -> np.ndarray:
    """The leaves of the adaptive refinement of [breaks[i], breaks[i + 1]] as level rows (``_step``), in no
    particular order. Each step decides all its levels in one ``_accepted`` call; an interval
    counts only where all its ancestors were refined, as when refining one level at a time."""
    width_min = 1e-14 * max(abs(breaks[0]), abs(breaks[-1]), breaks[-1] - breaks[0])
    leaves: list[np.ndarray] = []
    parents, first, depth = np.stack((breaks[:-1], breaks[1:])), True, 0
    with np.errstate(divide="ignore", invalid="ignore"):
        while True:
            levels, bottom, sizes = _step(speed, parents, first)
            first = False
            done = _accepted(levels, tolerance, ds_max, width_min)
            active = np.ones(sizes[0], dtype=bool)          # every ancestor refined
            picks = []
            for n in sizes[:-1]:
                level_done, done = done[:n], done[n:]
                if depth == _MAX_LEVELS or np.count_nonzero(active) > _MAX_ACTIVE:
                    level_done = np.ones(n, dtype=bool)
                picks.append(active & level_done)
                active &= ~level_done
                depth += 1
                if not active.any():
                    break
                active = np.concatenate((active, active))
            picks = np.concatenate(picks)
            leaves.append(levels[:, :picks.size][:, picks])
            if not active.any():
                return leaves[0] if len(leaves) == 1 else np.concatenate(leaves, axis=1)
            parents = bottom[:, active]


@dataclass(frozen=True)
class ArcLengthTable:
    """Cumulative arc length ``s`` (mm) at increasing parameter nodes ``u``; ``speed`` = |dP/du| there."""

    u: np.ndarray
    s: np.ndarray
    speed: np.ndarray

    @property
    def length(self) -> float:
        """Total arc length, mm."""
        return float(self.s[-1])

    @classmethod
    def build(cls, speed: Speed, breaks: np.ndarray, tolerance: float,
              ds_max: float = np.inf) -> ArcLengthTable:
        """Adaptive Gauss-Legendre over the smooth pieces between ``breaks`` (e.g. the knots).

        A leaf is accepted when its coarse and two-half estimates differ by < tolerance/100 mm, the cubic
        Hermite inverse over it misses its midpoint by < tolerance/10 mm (so the first guess of ``param``,
        made on the leaf's halves, is closer still and one Newton step lands at rounding level) and it is at
        most ``ds_max`` mm long.
        """
        breaks = np.unique(np.asarray(breaks, dtype=np.float64))
        rows = _leaves(speed, breaks, tolerance, ds_max)
        rows = rows[:, np.argsort(rows[0])]        # the leaves in order of their starts
        la, lm, _, ll, lr, fa, fm, fb, _ = rows
        u = np.empty(2 * la.size + 1)
        u[0:-1:2], u[1:-1:2], u[-1] = la, lm, breaks[-1]
        f = np.empty(2 * la.size + 1)              # the speeds at the nodes, from the levels' own calls
        f[0:-1:2], f[1:-1:2], f[-1] = fa, fm, fb[-1]
        ds = np.empty(2 * la.size)
        ds[0::2], ds[1::2] = ll, lr
        s = np.concatenate([[0.0], np.cumsum(ds)])
        return cls(u=u, s=s, speed=f)

    @cached_property
    def _intervals(self) -> np.ndarray:
        """(k, 8) rows (u0, u1, s0, ds, du, m0, m1, u0 + du) of the k table intervals: the per-interval part
        of the Hermite inverse (``_hermite_slopes``) and the ends ``param`` clips to, made once for all its
        calls and gathered in one step (mm, units of u)."""
        columns = np.empty((8, self.u.size - 1))
        u0, u1, s0, ds, du, m0, m1, top = columns
        u0[:], u1[:], s0[:] = self.u[:-1], self.u[1:], self.s[:-1]
        np.subtract(self.s[1:], s0, out=ds)
        np.subtract(u1, u0, out=du)
        with np.errstate(divide="ignore", invalid="ignore"):
            m0[:], m1[:] = _hermite_slopes(ds, du, self.speed[:-1], self.speed[1:])
        np.add(u0, du, out=top)
        return columns.T.copy()

    def length_at(self, u: np.ndarray | float, speed: Speed) -> np.ndarray:
        """Arc length S(u) from the start to parameter ``u`` (mm), vectorized."""
        u = np.clip(np.asarray(u, dtype=np.float64).reshape(-1), self.u[0], self.u[-1])
        j = self.u[1:-1].searchsorted(u, side="right")   # the interval of u, 0 .. k - 1
        return self.s[j] + gauss_legendre(speed, self.u[j], u, _GL_ORDER)

    def param(self, s: np.ndarray, speed: Speed, newton_steps: int = 1) -> np.ndarray:
        """Parameter u at arc length ``s`` (mm, already clipped to [0, length]), vectorized."""
        j = self.s[1:-1].searchsorted(s, side="right")   # the interval of s, 0 .. k - 1 also beyond the ends
        u0, u1, s0, ds, du, m0, m1, top = self._intervals[j].T
        u = _hermite_at(s, s0, ds, u0, du, m0, m1, top)    # first guess
        x, w = _RULES[_NEWTON_ORDER]
        n = u.size
        for _ in range(newton_steps):
            h = u - u0
            nodes = np.empty(n * (x.size + 1))
            np.add(u0[:, None], h[:, None] * x[None, :], out=nodes[:-n].reshape(n, x.size))
            nodes[-n:] = u
            f = speed(nodes)
            f_u = f[-n:]
            s_u = s0 + h * (f[:-n].reshape(n, x.size) @ w)
            step = np.divide(s_u - s, f_u, out=np.zeros(n), where=f_u > 0)
            u = u - step
            np.maximum(u, u0, out=u)
            np.minimum(u, u1, out=u)
        return u
