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


def _hermite(s: np.ndarray, s0: np.ndarray, ds: np.ndarray, u0: np.ndarray, du: np.ndarray,
             f0: np.ndarray, f1: np.ndarray) -> np.ndarray:
    """Cubic Hermite interpolation of the inverse map u(s) on one interval (du/ds = 1/speed at the ends).

    Falls back to linear where the cubic would not be monotone (Fritsch-Carlson: both end slopes within
    3x the secant) or a speed is zero; the result is clipped to [u0, u0 + du].
    """
    m0, m1 = _hermite_slopes(ds, du, f0, f1)
    return _hermite_at(s, s0, ds, u0, du, m0, m1, u0 + du)


def _hermite_slopes(ds: np.ndarray, du: np.ndarray, f0: np.ndarray, f1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The end slopes (m0, m1) of ``_hermite`` on intervals of lengths ``ds`` (mm), parameter widths ``du``
    and end speeds f0, f1 (mm per unit parameter): du over the interval from each end's slope, or the
    secant ``du`` where the cubic would not be monotone or a speed is zero."""
    with np.errstate(divide="ignore", invalid="ignore"):
        m0, m1 = ds / f0, ds / f1                      # du over the interval, from the end slopes
    du3 = 3.0 * du
    ok = (f0 > 0) & (f1 > 0) & (m0 <= du3) & (m1 <= du3)
    return np.where(ok, m0, du), np.where(ok, m1, du)


def _hermite_at(s: np.ndarray, s0: np.ndarray, ds: np.ndarray, u0: np.ndarray, du: np.ndarray,
                m0: np.ndarray, m1: np.ndarray, u1: np.ndarray) -> np.ndarray:
    """``_hermite`` at arc lengths ``s`` with its end slopes m0, m1 (``_hermite_slopes``), clipped to
    [u0, u1], u1 = u0 + du."""
    t = np.divide(s - s0, ds, out=np.full_like(s, 0.5), where=ds > 0)
    t2 = t * t
    t3 = t2 * t
    u = u0 + (t3 - 2 * t2 + t) * m0 + (-2 * t3 + 3 * t2) * du + (t3 - t2) * m1
    np.maximum(u, u0, out=u)
    return np.minimum(u, u1, out=u)


def _level(speed: Speed, a: np.ndarray, m: np.ndarray, b: np.ndarray,
           known: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, ...]:
    """(integral over [a, b], over [a, m], over [m, b], speed at a, at m, at b) of every interval of one
    refinement level, from ONE vectorized call of ``speed`` (the Gauss-Legendre nodes of the rules and the
    points). ``known``: (integral over [a, b], speed at a, at b), already computed for these intervals (the
    halves of the level above), so only the two halves and the midpoints are evaluated."""
    x, w = _RULES[_GL_ORDER]
    k = a.size
    if known is None:
        lo, hi, points = np.concatenate([a, a, m]), np.concatenate([b, m, b]), (a, m, b)
    else:
        lo, hi, points = np.concatenate([a, m]), np.concatenate([m, b]), (m,)
    h = hi - lo
    nodes = lo[:, None] + h[:, None] * x[None, :]
    f = speed(np.concatenate([nodes.reshape(-1), *points]))
    quad = h * (f[:nodes.size].reshape(nodes.shape) @ w)
    ends = f[nodes.size:]
    if known is None:
        return quad[:k], quad[k:2 * k], quad[2 * k:], ends[:k], ends[k:2 * k], ends[2 * k:]
    coarse, fa, fb = known
    return coarse, quad[:k], quad[k:], fa, ends, fb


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
        a, b = breaks[:-1], breaks[1:]
        scale = max(abs(breaks[0]), abs(breaks[-1]), breaks[-1] - breaks[0])
        levels: list[tuple[np.ndarray, ...]] = []   # each level's intervals, with which of them are leaves
        known = None                               # (integral, speed at a, at b) of the level's intervals
        for level in range(_MAX_LEVELS + 1):
            if a.size == 0:
                break
            m = 0.5 * (a + b)
            coarse, left, right, fa, fm, fb = _level(speed, a, m, b, known)
            fine = left + right
            width = b - a
            done = (np.abs(coarse - fine) <= tolerance / 100.0) & (fine <= ds_max)
            # the Hermite inverse over [a, b] checked at the midpoint m: its arc-length error there
            guess = _hermite(left, 0.0, fine, a, width, fa, fb)
            done &= np.abs(guess - m) * fm <= tolerance / 10.0
            done |= width <= 1e-14 * scale
            if level == _MAX_LEVELS or a.size > _MAX_ACTIVE or done.all():
                levels.append((np.ones(a.size, dtype=bool), a, m, left, right, fa, fm, fb))
                break
            levels.append((done, a, m, left, right, fa, fm, fb))
            rest = ~done
            a, b = np.concatenate([a[rest], m[rest]]), np.concatenate([m[rest], b[rest]])
            known = (np.concatenate([left[rest], right[rest]]), np.concatenate([fa[rest], fm[rest]]),
                     np.concatenate([fm[rest], fb[rest]]))
        if len(levels) == 1:                       # one level: its intervals are the breaks', in order
            la, lm, ll, lr, fa, fm, fb = levels[0][1:]
        else:                                      # the leaves of every level, in order of their starts
            done, la, lm, ll, lr, fa, fm, fb = (np.concatenate(col) for col in zip(*levels))
            pick = np.flatnonzero(done)
            pick = pick[np.argsort(la[pick])]
            la, lm, ll, lr, fa, fm, fb = (x[pick] for x in (la, lm, ll, lr, fa, fm, fb))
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
        of ``_hermite`` (``_hermite_slopes``) and the ends ``param`` clips to, made once for all its calls and
        gathered in one step (mm, units of u)."""
        ds, du = self.s[1:] - self.s[:-1], self.u[1:] - self.u[:-1]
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
