"""Velocity limits: curvature (chord error, normal acceleration and jerk), every axis's velocity,
acceleration and jerk (``Budget``: how they are shared along a curved path) and junctions (a corner is a
stop). Units: mm, s, mm/s, 1/mm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from cnc.config import EXTRA_LIMITS, Motion, extra_of


def curvature_velocity(k: np.ndarray | float, motion: Motion) -> np.ndarray:
    """Largest velocity (mm/s) at curvature ``k`` (1/mm) allowed by chord error, normal acc. and jerk."""
    k = np.atleast_1d(np.asarray(k, dtype=np.float64))
    k = np.where(np.isnan(k), np.inf, k)             # singular point (zero derivative): no speed at all
    out = np.full(k.shape, np.inf)
    pos = k > 0
    rho = 1.0 / k[pos]
    d, ts = motion.chord_tolerance_mm, motion.period_s
    arg = 2.0 * rho * d - d * d
    chord = np.where(arg > 0, (2.0 / ts) * np.sqrt(np.maximum(arg, 0.0)), np.inf)   # 2 rho < delta: no limit
    acc = np.sqrt(motion.normal_acceleration_mm_s2 * rho)
    jerk = np.cbrt(motion.normal_jerk_mm_s3 * rho * rho)
    out[pos] = np.minimum(np.minimum(chord, acc), jerk)
    return out


def curvature_velocity_at(k: float, motion: Motion) -> float:
    """Scalar ``curvature_velocity`` (mm/s) for one curvature k (1/mm), the same float; inf for k = 0, 0 for
    nan or inf. Every bound falls as k rises, so it is also the lowest ``curvature_velocity`` of curvatures
    whose largest is k."""
    if k == 0.0:
        return math.inf
    if not k > 0.0:                                   # nan or inf: singular point
        return 0.0 if k != k or k == math.inf else math.inf
    rho = 1.0 / k
    d, ts = motion.chord_tolerance_mm, motion.period_s
    arg = 2.0 * rho * d - d * d
    chord = (2.0 / ts) * math.sqrt(arg) if arg > 0 else math.inf
    return min(chord, math.sqrt(motion.normal_acceleration_mm_s2 * rho),
               float(np.cbrt(motion.normal_jerk_mm_s3 * rho * rho)))     # numpy's cbrt, as curvature_velocity


def critical_curvature(v: float, motion: Motion) -> float:
    """K_cr (1/mm): curvatures above it limit the velocity below ``v`` (mm/s)."""
    d, ts = motion.chord_tolerance_mm, motion.period_s
    return min(8 * d / ((v * ts) ** 2 + 4 * d * d), motion.normal_acceleration_mm_s2 / v ** 2,
               math.sqrt(motion.normal_jerk_mm_s3 / v ** 3))


def junction_velocity(t1: np.ndarray, t2: np.ndarray, motion: Motion | None = None) -> float:
    """Velocity limit (mm/s) at a junction of unit tangents t1 -> t2: inf where the path is tangent
    (|t2 - t1| <= TURN_MERGE), else 0: a corner is a stop (the velocity vector cannot turn within a period
    without an unbounded axis jerk; see ``Budget``). ``motion`` is unused (kept for callers)."""
    dx, dy, dz = t2[0] - t1[0], t2[1] - t1[1], t2[2] - t1[2]
    dv = math.sqrt(dx * dx + dy * dy + dz * dz)
    return math.inf if dv <= TURN_MERGE else 0.0


# -- per-axis limits --------------------------------------------------------------------------------------

JOINT_SHARE = 1e-3      # share of every axis jerk limit kept for the joints merged inside a span (below)
CURVE_SHARE_A = 0.5     # share of the axis acceleration limit for s'' on a curved span with no share of its own
CURVE_SHARE_J = 0.5     # share of the axis jerk limit for s''' on a curved span with no share of its own
SHARE_SPEED = 0.95      # a curved span's share leaves it this fraction of its curvature-only velocity (below)
# smallest shares: an arc or NURBS has to speed up and slow down along it; a corner's transition is crossed
# at one velocity (its cap, ``cnc.spans.cut.cruise_velocity``), so its share is the one SHARE_SPEED sizes: a
# floor that binds there spends the axis jerk on 3 kappa v a_t (at kappa = 100 /mm and a_t = 100 mm/s^2 that is
# 30000 v) and slows the corner; the transitions' floor only keeps s'' and s''' possible (a_t, j_t > 0)
CURVE_SHARE_MIN = 0.5
QUINTIC_SHARE_MIN = 1e-3
TRANSITION_SHARE_MIN = 1e-3
SHARE_MAX = 0.99        # largest share: the rest of each axis limit is always the curvature's (a curve straight at
#                         its samples still bends between them, and a share of 1 would leave it no jerk at all)
TURN_MERGE = 1e-9       # |t2 - t1| at most this: a joint of two pieces is tangent (merged into one span) ...
KAPPA_MERGE = 1e-9      # ... if their curvature vectors kappa N also differ by at most this (1/mm)
BISECT_STEPS = 32       # bisection steps of ``axis_velocity`` (2^-32 of the bracket: 5e-8 mm/s at 200)


@dataclass(frozen=True)
class Budget:
    """How the axis limits are shared between the path's tangential motion and its curvature.

    Along a path the axes see (cnc.geometry.frenet) velocity v r', acceleration a r' + v^2 r'' and jerk
    j r' + 3 v a r'' + v^3 r''' (v, a, j: the path's ds/dt, d2s/dt2, d3s/dt3; r' = T, r'' = kappa N,
    r''' = -kappa^2 T + kappa' N + kappa tau B). An axis component of a vector is at most its length, so
    axis i holds its limits V_i, A_i, J_i when, with |a| <= a_t and |j| <= j_t (the scheduler's bounds):

        v |T_i| <= V_i
        a_t |T_i| + v^2 |r''_i| <= A_i           or   sqrt(a_t^2 + kappa^2 v^4) <= A_i
        j_t |T_i| + 3 v a_t |r''_i| + v^3 |r'''_i| <= J_i
                                                 or   sqrt((j_t + kappa^2 v^3)^2 + (3 kappa v a_t + |kappa'| v^3)^2
                                                           + (kappa tau v^3)^2) <= J_i

    (left: the triangle inequality per component; right: the length of the vector, T, N, B orthonormal).
    Each side rises with v, so the largest admissible v is found by bisection (``axis_velocity``).

    - Spans of lines only: r'' = r''' = 0, so a_t = min(A_t, A), j_t = min(J_t, J (1 - JOINT_SHARE)) and
      v <= min V (A, J, V: the smallest axis limits; A_t, J_t: the path's tangential limits).
    - Spans with curved pieces: a_t = min(A_t, share_a A), j_t = min(J_t, share_j J); the rest of each axis
      budget is the curvature's, through the bounds above with J_i (1 - JOINT_SHARE). The share is the
      span's own (``share_at``): a sharp corner transition, crossed at a nearly constant velocity, leaves
      almost all of the budget to its curvature, a gentle arc almost all to s'' and s'''. Spans built
      without one take CURVE_SHARE_A, CURVE_SHARE_J.
    - Joints: a corner (|t2 - t1| > TURN_MERGE) or a jump of the curvature vector (> KAPPA_MERGE) is a stop:
      at v = 0 (and a = 0, every profile ends at rest acceleration) nothing jumps. A merged joint changes the
      velocity by v |t2 - t1| and the acceleration by a |t2 - t1| + v^2 |delta kappa N| within a period: the
      third difference of the positions grows by at most v |dt| / Ts^2 + 0.75 (a |dt| + v^2 |dk|) / Ts
      (the derivative of the quadratic B-spline kernel is at most 1 / Ts^2, the kernel 0.75 / Ts), below
      0.12 mm/s^3 a joint at Table 1: JOINT_SHARE (30 mm/s^3) holds for up to 250 merged joints within
      three periods of travel.

    Units: mm/s, mm/s^2, mm/s^3."""

    motion: Motion
    v_axis: np.ndarray           # (A,) V_i
    a_axis: np.ndarray           # (A,) A_i
    j_axis: np.ndarray           # (A,) J_i (1 - JOINT_SHARE)
    a_line: float
    j_line: float
    a_curve: float
    j_curve: float
    v_cap: float                 # min V_i and the machine's max feed: no path velocity above it
    rot_v: np.ndarray = None     # (6,) A, B, C, U, V, W velocity limits, deg/s, mm/s (inf: not configured)
    rot_a: np.ndarray = None     # (6,) deg/s^2, mm/s^2
    rot_j: np.ndarray = None     # (6,) deg/s^3, mm/s^3

    @classmethod
    def of(cls, machine) -> "Budget":
        """The budget of a ``cnc.config.Machine``."""
        m, ax = machine.motion, machine.axes
        v = np.asarray(ax.max_velocity_mm_s, dtype=np.float64)
        a = np.asarray(ax.max_acceleration_mm_s2, dtype=np.float64)
        j = np.asarray(ax.max_jerk_mm_s3, dtype=np.float64) * (1.0 - JOINT_SHARE)
        at, jt = m.tangential_acceleration_mm_s2, m.tangential_jerk_mm_s3
        rv, ra, rj = (np.array(extra_of(machine, key, math.inf), dtype=np.float64) for key in EXTRA_LIMITS)
        return cls(m, v, a, j, min(at, float(a.min())), min(jt, float(j.min())),
                   min(at, CURVE_SHARE_A * float(a.min())), min(jt, CURVE_SHARE_J * float(j.min())),
                   min(float(v.min()), max(m.max_feed_mm_s, m.rapid_feed_mm_s)), rv, ra, rj)

    def rotary_caps(self, rates: tuple[float, float, float]) -> tuple[float, float, float]:
        """(v, a, j) caps on the path's ds/dt, d2s/dt2, d3s/dt3 of a span whose extra axes move at
        |k_i| = ``rates`` (deg or mm per path unit): axis i moves at |k_i| times each, so min_i V_i / |k_i| and
        the same for A_i and J_i (inf where no axis turns)."""
        k = np.asarray(rates, dtype=np.float64)
        on = k > 0.0
        if not on.any():
            return math.inf, math.inf, math.inf
        return (float(np.min(self.rot_v[on] / k[on])), float(np.min(self.rot_a[on] / k[on])),
                float(np.min(self.rot_j[on] / k[on])))

    @cached_property
    def a_min(self) -> float:
        """The smallest axis acceleration limit, mm/s^2 (computed once per budget)."""
        return float(self.a_axis.min())

    @cached_property
    def j_min(self) -> float:
        """The smallest axis jerk limit J_i (1 - JOINT_SHARE), mm/s^3 (computed once per budget)."""
        return float(self.j_axis.min())

    @cached_property
    def v_min(self) -> float:
        """The smallest axis velocity limit, mm/s (computed once per budget)."""
        return float(self.v_axis.min())

    def tangential(self, curved: bool, share: tuple[float, float] | None = None) -> tuple[float, float]:
        """(a_t, j_t): the scheduler's acceleration and jerk bounds on a span without curved pieces, or with
        them and the (acceleration, jerk) ``share`` of the smallest axis limits (None: this budget's own)."""
        if not curved:
            return self.a_line, self.j_line
        if share is None:
            return self.a_curve, self.j_curve
        m = self.motion
        return (min(m.tangential_acceleration_mm_s2, share[0] * self.a_min),
                min(m.tangential_jerk_mm_s3, share[1] * self.j_min))

    def shared(self, share: tuple[float, float] | None) -> "Budget":
        """This budget with the curved spans' bounds of ``share`` (``tangential``); itself for None."""
        if share is None:
            return self
        a, j = self.tangential(True, share)
        if a == self.a_curve and j == self.j_curve:
            return self
        out = object.__new__(Budget)             # ``replace`` without re-running the dataclass machinery:
        out.__dict__.update(self.__dict__)       # the fields (and the cached axis minima, which a, j leave)
        out.__dict__["a_curve"], out.__dict__["j_curve"] = a, j
        return out

    def share_at(self, t: np.ndarray, r2: np.ndarray, r3: np.ndarray, v_max: float,
                 floor: float = TRANSITION_SHARE_MIN) -> tuple[float, float]:
        """The (acceleration, jerk) share, each in [``floor``, SHARE_MAX], of a curved span with r' = t, r'' = r2,
        r''' = r3 (each (n, 3)) at its sample points and velocity cap ``v_max`` (mm/s): the largest shares
        with which the vector-length bounds still hold at v = min(v_max, SHARE_SPEED v_0), v_0 the velocity
        the curvature alone allows (the bounds with a_t = j_t = 0, and the path's curvature limits).

        Closed form at each point, with A, J the smallest axis limits, c1 = kappa^2 v^3, c2 = |kappa'| v^3,
        c3 = kappa tau v^3, b = 3 kappa v A: s_a = s_j = s solves (s J + c1)^2 + (s b + c2)^2 = J^2 - c3^2
        (s_a is also bounded by s_a^2 A^2 + kappa^2 v^4 <= A^2); then s_j is raised to the largest value
        that s_a (at least ``floor``) leaves, (s_j J + c1)^2 = J^2 - c3^2 - (s_a b + c2)^2. The per-axis
        bounds only widen the admissible set, and any share is safe (the span's velocity limits are computed
        with it): the share decides only how fast the span is."""
        A, J = self.a_min, self.j_min
        sqrt = math.sqrt
        # per point, in floats (a handful of points: a corner's transition has one, a curve some 9 to 17)
        rows2, rows3 = r2.tolist(), r3.tolist()
        # a dot product of 3-vectors summed (x0 y0 + x2 y2) + x1 y1: the order ``np.einsum("ij,ij->i")`` sums
        # three columns in on the machines measured, so that these floats give its bits
        k2 = [(x * x + z * z) + y * y for x, y, z in rows2]
        k = [sqrt(x) for x in k2]
        g = [sqrt((x * x + z * z) + y * y) for x, y, z in rows3]  # |r'''|^2 = kappa^4 + kappa'^2 + (kappa tau)^2
        # v_0 and the curvature limits fall as kappa and |r'''| rise: their lowest are at the largest of each
        k_top, g_top = max(k), max(g)
        v0 = 0.0                                            # a singular point (nan): no velocity
        nan_free = sum(k) + sum(g)                          # terms >= 0 (or inf): nan only if one is nan
        if nan_free == nan_free:
            v0 = min(sqrt(A / k_top) if k_top > 0.0 else math.inf,
                     float(np.cbrt(J / g_top)) if g_top > 0.0 else math.inf)
        v = min(float(v_max), SHARE_SPEED * min(v0, curvature_velocity_at(k_top, self.motion)))
        if not v > 0.0:
            return floor, floor
        if not math.isfinite(v):
            return SHARE_MAX, SHARE_MAX
        v3, aa = v ** 3, (v * v / A) ** 2
        jj = J * J
        points = []
        sa = math.inf
        for k2_i, k_i, g_i, (x0, x1, x2), (y0, y1, y2) in zip(k2, k, g, rows3, rows2):
            dk = ((x0 * y0 + x2 * y2) + x1 * y1) / k_i if k_i > 0 else 0.0
            kt2 = g_i * g_i - k2_i * k2_i - dk * dk
            c1, c2, c3 = k2_i * v3, abs(dk) * v3, sqrt(kt2 if kt2 > 0.0 else 0.0) * v3
            b = 3.0 * k_i * v * A
            rest = jj - c3 * c3
            qa, qb, qc = jj + b * b, 2.0 * (J * c1 + b * c2), c1 * c1 + c2 * c2 - rest
            q = qb * qb - 4.0 * qa * qc
            s = (-qb + sqrt(q if q > 0.0 else 0.0)) / (2.0 * qa)
            q = 1.0 - k2_i * aa
            s_acc = sqrt(q if q > 0.0 else 0.0)
            sa = min(sa, s, s_acc)
            points.append((b, c1, c2, rest))
        sa = min(max(sa, floor), SHARE_MAX)
        sj = math.inf
        for b, c1, c2, rest in points:
            q = sa * b + c2
            q = rest - q * q
            sj = min(sj, (sqrt(q if q > 0.0 else 0.0) - c1) / J)
        return sa, min(max(sj, floor), SHARE_MAX)


def _curve_terms(t: np.ndarray, r2: np.ndarray, r3: np.ndarray) -> tuple[np.ndarray, ...]:
    """(kappa^2, kappa, |kappa'|, (kappa tau)^2) (n,) at points with r' = t, r'' = r2, r''' = r3 (each (n, 3)):
    kappa' = r'''.N and kappa tau the rest of r''' beside its T and N components (``Budget``)."""
    return _point_terms(t, r2, r3)[3:]


def _terms_of(t: np.ndarray, r2: np.ndarray, r3: np.ndarray, k2: np.ndarray, k: np.ndarray) -> tuple:
    """(|r'|, |r''|, |r'''| (n, 3), then the four ``_curve_terms`` (n,)) at points whose kappa^2 = r''.r''
    and kappa (n,) are known: what ``_admissible`` and ``_bound_roots`` share, computed once for both."""
    with np.errstate(divide="ignore", invalid="ignore"):
        dk = np.abs(np.where(k > 0, np.einsum("ij,ij->i", r3, r2) / k, 0.0))
        r3t = np.einsum("ij,ij->i", r3, t)
        kt2 = np.maximum(np.einsum("ij,ij->i", r3, r3) - r3t * r3t - dk * dk, 0.0)
    return np.abs(t), np.abs(r2), np.abs(r3), k2, k, dk, kt2


def _point_terms(t: np.ndarray, r2: np.ndarray, r3: np.ndarray) -> tuple:
    """``_terms_of`` at points with r' = t, r'' = r2, r''' = r3 (each (n, 3))."""
    k2 = np.einsum("ij,ij->i", r2, r2)
    return _terms_of(t, r2, r3, k2, np.sqrt(k2))


def _rows(terms: tuple, rows: np.ndarray) -> tuple:
    """The per-point terms of the points ``rows`` (each term is computed point by point)."""
    return tuple(x[rows] for x in terms)


def _admissible(t: np.ndarray, r2: np.ndarray, r3: np.ndarray, budget: Budget, per_axis: bool):
    """The predicate ok(v) -> (n,) bool of ``Budget``'s axis bounds at points (r', r'', r''') = (t, r2, r3)."""
    return _admissible_of(_point_terms(t, r2, r3), budget, per_axis)


def _admissible_of(terms: tuple, budget: Budget, per_axis: bool):
    """``_admissible`` at points of per-point terms ``terms`` (``_terms_of``)."""
    at, jt = budget.a_curve, budget.j_curve
    V, A, J = budget.v_axis, budget.a_axis, budget.j_axis
    ta, a2, a3, k2, k, adk, kt2 = terms
    k3, k2, kt, adk = (3.0 * k)[:, None], k2[:, None], np.sqrt(kt2)[:, None], adk[:, None]
    at2, A2, J2 = at * at, A * A, J * J
    if per_axis:
        ata, jta = at * ta, jt * ta

    def ok(v: np.ndarray) -> np.ndarray:
        v = v[:, None]
        v2, v3 = v * v, v * v * v
        vel = (v * ta if per_axis else v * 1.0) <= V
        acc = at2 + k2 * v2 * v2 <= A2
        jer = (jt + k2 * v3) ** 2 + (k3 * v * at + adk * v3) ** 2 + (kt * v3) ** 2 <= J2
        if per_axis:
            acc |= ata + v2 * a2 <= A
            jer |= jta + 3.0 * v * at * a2 + v3 * a3 <= J
        vel &= acc
        vel &= jer
        return vel.all(axis=1)

    return ok


def axis_velocity(t: np.ndarray, r2: np.ndarray, r3: np.ndarray, budget: Budget,
                  per_axis: bool = True) -> np.ndarray:
    """Largest path velocity (n,) mm/s at which every axis holds its limits (``Budget``'s bounds with the
    curved-span tangential bounds), at points with r' = t, r'' = r2, r''' = r3 (each (n, 3));
    inf where no velocity up to twice ``v_cap`` breaks a bound, 0 at a singular point (nan).
    ``per_axis=False``: the vector-length bounds only (the same at every point of a circle or helix)."""
    return _axis_velocity_of(_point_terms(t, r2, r3), budget, per_axis)


def _axis_velocity_of(terms: tuple, budget: Budget, per_axis: bool) -> np.ndarray:
    """``axis_velocity`` at points of per-point terms ``terms`` (``_terms_of``)."""
    top = 2.0 * budget.v_cap
    v = np.minimum(_bound_roots_of(terms, budget, per_axis), top)
    good = _admissible_of(terms, budget, per_axis)(v)
    if not good.all():                 # Newton not yet within round-off of a root: bisect below it
        rows = np.flatnonzero(~good)
        lo, hi = np.zeros(rows.size), v[rows]
        sub = _admissible_of(_rows(terms, rows), budget, per_axis)
        for _ in range(BISECT_STEPS):
            mid = 0.5 * (lo + hi)
            fine = sub(mid)
            lo, hi = np.where(fine, mid, lo), np.where(fine, hi, mid)
        v[rows] = lo
    return np.where(v >= top, np.inf, v)


NEWTON_STEPS = 16      # Newton steps from above on the jerk bounds (convex: the steps fall to the root)
ROOT_MARGIN = 1e-12    # relative step below a root, so that the bound holds in floats at the result


def _bound_roots(t: np.ndarray, r2: np.ndarray, r3: np.ndarray, budget: Budget, per_axis: bool) -> np.ndarray:
    """Each bound of ``Budget`` solved for v (n,) mm/s, the smallest over bounds and axes.

    Each side of each bound rises with v, so the admissible velocities of one bound are [0, root] and the
    largest admissible v is the smallest root (of a bound's vector-length or per-component form, whichever
    is larger: either suffices). Velocity and acceleration in closed form:

        v <= V_i / |T_i|,   v <= ((A_i^2 - a_t^2) / kappa^2)^(1/4)   or   v <= sqrt((A_i - a_t |T_i|) / |r''_i|)

    Jerk: polynomials with non-negative coefficients but the constant, hence convex and rising for v > 0:
    c6 v^6 + c4 v^4 + c3 v^3 + c2 v^2 + (j_t^2 - J_i^2) (the vector form, expanded) and
    |r'''_i| v^3 + 3 a_t |r''_i| v + (j_t |T_i| - J_i). The first by Newton's steps from an upper bound (where
    the leading term alone reaches the limit), which fall monotonically to the root and stay above it; the
    second, a depressed cubic, in closed form (``cubic_root``). The result is ROOT_MARGIN below
    (``axis_velocity`` checks it and bisects below where it is not yet admissible)."""
    return _bound_roots_of(_point_terms(t, r2, r3), budget, per_axis)


def _bound_roots_of(terms: tuple, budget: Budget, per_axis: bool) -> np.ndarray:
    """``_bound_roots`` at points of per-point terms ``terms`` (``_terms_of``)."""
    at, jt = budget.a_curve, budget.j_curve
    V, A, J = budget.v_axis, budget.a_axis, budget.j_axis
    ta, a2, a3, k2, k, dk, kt2 = terms
    shape = ta.shape
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        vel = V / ta if per_axis else np.broadcast_to(V, shape)
        acc = np.where(k2[:, None] > 0, ((A * A - at * at) / k2[:, None]) ** 0.25, np.inf)   # kappa = 0: none
        c6 = (k2 * k2 + dk * dk + kt2)[:, None]
        c4, c3, c2 = (6.0 * k * at * dk)[:, None], (2.0 * jt * k2)[:, None], (9.0 * k2 * at * at)[:, None]
        c0 = jt * jt - J * J

        # f = ((c6 v^2 + c4) v + c3) v + c2) v^2 + c0 and f' = (6 c6 v^2 + 4 c4) v + 3 c3) v^2 + 2 c2 v share
        # the inner form (x6 v^2 + x4) v + x3: both evaluated at once on the stacked coefficients
        inner6, inner4, inner3 = c6 * _ONE_SIX, c4 * _ONE_FOUR, c3 * _ONE_THREE     # (2, n, 1): f's, f''s
        e2 = 2.0 * c2

        def vec(v):
            v2 = v * v
            g = inner6 * v2
            g += inner4
            g *= v
            g += inner3
            f, d = g
            f *= v
            f += c2
            f *= v2
            f += c0
            d *= v2
            d += e2 * v
            return f, d

        jer = _newton_down(vec, np.cbrt(J / np.sqrt(c6)) + np.zeros(shape))
        if per_axis:
            acc = np.maximum(acc, np.where(a2 > 0, np.sqrt(np.maximum(A - at * ta, 0.0) / a2), np.inf))
            jer = np.maximum(jer, cubic_root(a3, 3.0 * at * a2, np.maximum(J - jt * ta, 0.0)))
        out = np.minimum(np.minimum(vel, acc), jer).min(axis=1)
    return np.where(np.isnan(out), 0.0, out) * (1.0 - ROOT_MARGIN)


def cubic_root(c3: np.ndarray, c1: np.ndarray, c0: np.ndarray) -> np.ndarray:
    """The root v >= 0 of c3 v^3 + c1 v = c0 for c3, c1, c0 >= 0 (elementwise; inf where c3 = c1 = 0 < c0, 0
    where c0 = 0): the per-component jerk bound of ``Budget``, |r'''_i| v^3 + 3 a_t |r''_i| v = J_i - j_t |T_i|.

    The depressed cubic v^3 + p v = q (p = c1 / c3, q = c0 / c3) has one real root, in the hyperbolic form
    v = 2 w sinh(asinh(3 q / (2 p w)) / 3), w = sqrt(p / 3), free of cancellation for every p > 0 (a relative
    error of a few ulp, which one Newton step takes to about one); p = 0 gives cbrt(q), c3 = 0 the linear
    root c0 / c1."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        p, q = c1 / c3, c0 / c3
        w = np.sqrt(p * (1.0 / 3.0))
        pw = p * (w + w)
        v = (w + w) * np.sinh(np.arcsinh(q / pw * 3.0) * (1.0 / 3.0))
        v = np.where(pw > 0, v, np.cbrt(q))              # p = 0 (or p^1.5 below the float range)
        v = np.where(c3 > 0, v, c0 / c1)
        v2 = v * v
        step = ((c3 * v2 + c1) * v - c0) / (3.0 * c3 * v2 + c1)     # one Newton step: to about 1 ulp
        v = np.where(np.isfinite(step), v - step, v)
    return np.where(c0 > 0, v, 0.0)


_ONE_SIX, _ONE_FOUR, _ONE_THREE = (np.array([1.0, x]).reshape(2, 1, 1) for x in (6.0, 4.0, 3.0))


def _newton_down(f, v: np.ndarray) -> np.ndarray:
    """NEWTON_STEPS Newton steps on a convex rising f (returning (f, f')) from v above its root (inf: none)."""
    v = np.array(v, dtype=np.float64)
    live = np.isfinite(v)
    every = bool(live.all())           # then f takes v itself (no inf to mask) and every point may move
    for _ in range(NEWTON_STEPS):
        fv, dv = f(v if every else np.where(live, v, 0.0))
        move = fv > 0
        move &= dv > 0
        if not every:
            move &= live
        step = np.divide(fv, dv, out=np.zeros(v.shape), where=move)
        v -= step
        if not (step > 1e-14 * v).any():
            break
    return v


def velocity_limit(t: np.ndarray, r2: np.ndarray, r3: np.ndarray, budget: Budget,
                   per_axis: bool = True, at: np.ndarray | None = None) -> np.ndarray:
    """Largest path velocity (n,) mm/s at points (r', r'', r''') = (t, r2, r3): the path's curvature limits
    (``curvature_velocity``: chord error, normal acceleration and jerk) and every axis's (``axis_velocity``).

    ``at`` (n,) mm/s: only the points where this velocity breaks a limit get their limit computed; the
    others get inf (a check of a profile against the limits needs no more, at a fraction of the cost)."""
    with np.errstate(invalid="ignore"):
        k2 = np.einsum("ij,ij->i", r2, r2)
        k = np.sqrt(k2)
    bad = ~np.isfinite(k) | ~np.isfinite(r3).all(axis=1) | ~np.isfinite(t).all(axis=1)
    some_bad = bool(bad.any())
    if some_bad:                       # a singular point is evaluated as a straight one (its limit is 0)
        t, r2, r3 = (np.where(bad[:, None], 0.0, x) for x in (t, r2, r3))
        k2, k = np.where(bad, 0.0, k2), np.where(bad, 0.0, k)
        path = curvature_velocity(np.where(bad, np.nan, k), budget.motion)
    else:
        path = curvature_velocity(k, budget.motion)
    terms = _terms_of(t, r2, r3, k2, k)
    if at is None:
        out = np.minimum(path, _axis_velocity_of(terms, budget, per_axis))
    else:
        out = np.full(k.shape, np.inf)
        rows = np.flatnonzero(bad | (at > path) | ~_admissible_of(terms, budget, per_axis)(at))
        if rows.size:
            out[rows] = np.minimum(path[rows], _axis_velocity_of(_rows(terms, rows), budget, per_axis))
    return np.where(bad, 0.0, out) if some_bad else out


AXIS_MARGIN = 1e-3      # share of each axis limit ``axis_excess`` keeps free (the motion between samples)


def axis_excess(t: np.ndarray, r2: np.ndarray, r3: np.ndarray, v: np.ndarray, a: np.ndarray,
                j: np.ndarray, budget: Budget) -> np.ndarray:
    """Largest axis figure / limit (n,) of the motion with path velocity v, acceleration a and jerk j
    (mm/s, mm/s^2, mm/s^3, each (n,)) at points with r' = t, r'' = r2, r''' = r3 (each (n, 3)): the exact
    axis velocity v r', acceleration a r' + v^2 r'' and jerk j r' + 3 v a r'' + v^3 r''' (see ``Budget``)
    against V_i, A_i and J_i (1 - JOINT_SHARE), each less AXIS_MARGIN. Above 1: a limit is broken there.

    The check of a planned profile: it sees the motion's own a and j where ``Budget``'s bounds assume the
    worst the scheduler allows, so a profile is refused only where it really breaks a limit."""
    v, a, j = v[:, None], a[:, None], j[:, None]
    keep = 1.0 - AXIS_MARGIN
    vel = np.abs(v * t) / (budget.v_axis * keep)
    acc = np.abs(a * t + v * v * r2) / (budget.a_axis * keep)
    jer = np.abs(j * t + 3.0 * v * a * r2 + v * v * v * r3) / (budget.j_axis * keep)
    return np.maximum(np.maximum(vel, acc), jer).max(axis=1)


def joint_is_tangent(t1, t2, k1, k2) -> bool:
    """True where two pieces join curvature-continuously: unit tangents t1, t2 within TURN_MERGE and
    curvature vectors k1 = kappa N, k2 within KAPPA_MERGE (else the joint is a stop, see ``Budget``)."""
    dt = math.sqrt((t2[0] - t1[0]) ** 2 + (t2[1] - t1[1]) ** 2 + (t2[2] - t1[2]) ** 2)
    if not dt <= TURN_MERGE:
        return False
    dk = math.sqrt((k2[0] - k1[0]) ** 2 + (k2[1] - k1[1]) ** 2 + (k2[2] - k1[2]) ** 2)
    return dk <= KAPPA_MERGE
