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


# ``build`` refines two levels per call of ``speed``: each step takes parent intervals [a, b] and integrates
# their halves and quarters at once. Rows of a step's (17, k) array, one column per parent:
#   0 a, 1 q1, 2 m, 3 q3, 4 b        the parent, its midpoint m and its quarter points q1, q3 (units of u)
#   5 .. 9                           the speed at those five points
#   10 over [a, b], 11 over [a, m], 12 over [m, b], 13 .. 16 over the quarters in order (integrals, mm)
_LO, _HI = (0, 2, 0, 1, 2, 3), (2, 4, 1, 2, 3, 4)       # the intervals integrated into rows 11 .. 16
# one refinement level as rows (a, m, b, over [a, m], over [m, b], f(a), f(m), f(b), over [a, b]): the
# parents themselves, then their left and right halves
_PARENT_LEVEL = (0, 2, 4, 11, 12, 5, 7, 9, 10)
_LEFT_LEVEL, _RIGHT_LEVEL = (0, 1, 2, 13, 14, 5, 6, 7, 11), (2, 3, 4, 15, 16, 7, 8, 9, 12)
# the next step's parents as rows (a, b, f(a), f(b), over [a, b]) from a level: its halves
_LEFT_PARENT, _RIGHT_PARENT = (0, 1, 5, 6, 3), (1, 2, 6, 7, 4)


def _step(speed: Speed, parents: np.ndarray, first: bool) -> np.ndarray:
    """The (17, k) rows above for the parent intervals ``parents`` (rows a, b, f(a), f(b), integral over
    [a, b]), from ONE vectorized call of ``speed`` (the Gauss-Legendre nodes of the six intervals and the
    three new points). On the ``first`` step only rows a, b are given, and [a, b] and its ends are
    evaluated in the same call."""
    x, w = _RULES[_GL_ORDER]
    r = np.empty((17, parents.shape[1]))
    r[0], r[4] = parents[0], parents[1]
    np.multiply(np.add(r[0], r[4], out=r[2]), 0.5, out=r[2])
    np.multiply(np.add(r[0], r[2], out=r[1]), 0.5, out=r[1])
    np.multiply(np.add(r[2], r[4], out=r[3]), 0.5, out=r[3])
    lo, hi, points = (_LO + (0,), _HI + (4,), (1, 2, 3, 0, 4)) if first else (_LO, _HI, (1, 2, 3))
    lo = r[lo,]
    h = r[hi,] - lo
    nodes = h[:, :, None] * x
    nodes += lo[:, :, None]
    f = speed(np.concatenate((nodes.reshape(-1), r[points,].reshape(-1))))
    quad = h * (f[:nodes.size].reshape(-1, x.size) @ w).reshape(h.shape)
    ends = f[nodes.size:].reshape(len(points), -1)
    r[11:17], r[6:9] = quad[:6], ends[:3]
    if first:
        r[10], r[5], r[9] = quad[6], ends[3], ends[4]
    else:
        r[5], r[9], r[10] = parents[2], parents[3], parents[4]
    return r


def _accepted(level: np.ndarray, tolerance: float, ds_max: float, width_min: float) -> np.ndarray:
    """Which intervals of a ``level`` (rows as in ``_PARENT_LEVEL``) are leaves (see ``build``)."""
    a, m, b, left, right, fa, fm, fb, coarse = level
    fine = left + right
    width = b - a
    m0, m1 = _hermite_slopes(fine, width, fa, fb)
    guess = _hermite_at(left, 0.0, fine, a, width, m0, m1, a + width)   # the inverse at the midpoint
    return (((np.abs(coarse - fine) <= tolerance / 100.0) & (fine <= ds_max)
             & (np.abs(guess - m) * fm <= tolerance / 10.0)) | (width <= width_min))


def _leaves(speed: Speed, breaks: np.ndarray, tolerance: float, ds_max: float) -> list[np.ndarray]:
    """The leaves of the adaptive refinement of [breaks[i], breaks[i + 1]], level by level (rows as in
    ``_PARENT_LEVEL``). Each step decides two levels, the parents and all their halves, in one
    ``_accepted`` call; a half counts only where its parent was refined."""
    width_min = 1e-14 * max(abs(breaks[0]), abs(breaks[-1]), breaks[-1] - breaks[0])
    leaves: list[np.ndarray] = []
    parents, first, depth = np.stack((breaks[:-1], breaks[1:])), True, 0
    with np.errstate(divide="ignore", invalid="ignore"):
        while True:
            r = _step(speed, parents, first)
            first = False
            k = r.shape[1]
            level = np.concatenate((r[_PARENT_LEVEL,], r[_LEFT_LEVEL,], r[_RIGHT_LEVEL,]), axis=1)
            done = _accepted(level, tolerance, ds_max, width_min)
            if depth == _MAX_LEVELS or k > _MAX_ACTIVE or done[:k].all():
                leaves.append(level[:, :k])
                return leaves
            leaves.append(level[:, :k][:, done[:k]])
            refined = ~done[:k]
            active = np.concatenate((refined, refined))            # the halves of the refined parents
            halves = level[:, k:]
            if depth + 1 == _MAX_LEVELS or 2 * np.count_nonzero(refined) > _MAX_ACTIVE:
                leaves.append(halves[:, active])
                return leaves
            done = done[k:]
            leaves.append(halves[:, active & done])
            rest = halves[:, active & ~done]
            if rest.shape[1] == 0:
                return leaves
            parents = np.concatenate((rest[_LEFT_PARENT,], rest[_RIGHT_PARENT,]), axis=1)
            depth += 2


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
        leaves = _leaves(speed, breaks, tolerance, ds_max)
        rows = leaves[0]                           # one level: its intervals are the breaks', in order
        if len(leaves) > 1:                        # the leaves of every level, in order of their starts
            rows = np.concatenate(leaves, axis=1)
            rows = rows[:, np.argsort(rows[0])]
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
        of the Hermite inverse (``_hermite_slopes``) and the ends ``param`` clips to, made once for all its calls and
        gathered in one step (mm, units of u)."""
        ds, du = self.s[1:] - self.s[:-1], self.u[1:] - self.u[:-1]
        with np.errstate(divide="ignore", invalid="ignore"):
            m0, m1 = _hermite_slopes(ds, du, self.speed[:-1], self.speed[1:])
        return np.column_stack([self.u[:-1], self.u[1:], self.s[:-1], ds, du, m0, m1, self.u[:-1] + du])

    def length_at(self, u: np.ndarray | float, speed: Speed) -> np.ndarray:
        """Arc length S(u) from the start to parameter ``u`` (mm), vectorized."""
        u = np.clip(np.asarray(u, dtype=np.float64).reshape(-1), self.u[0], self.u[-1])
        j = self.u.searchsorted(u, side="right") - 1
        np.maximum(j, 0, out=j)
        np.minimum(j, self.u.size - 2, out=j)
        return self.s[j] + gauss_legendre(speed, self.u[j], u, _GL_ORDER)

    def param(self, s: np.ndarray, speed: Speed, newton_steps: int = 1) -> np.ndarray:
        """Parameter u at arc length ``s`` (mm, already clipped to [0, length]), vectorized."""
        j = self.s.searchsorted(s, side="right")
        j -= 1
        np.maximum(j, 0, out=j)
        np.minimum(j, self.s.size - 2, out=j)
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
