"""``Budget.share_at``: the tangential shares of a curved span, checked against the bounds they are defined by.

At the velocity v the share is sized at (here the span's cap, set below what the curvature alone allows),
with a_t = s_a A and j_t = s_j J (A, J the smallest axis limits) every point must hold the vector-length
bounds of ``Budget``: a_t^2 + kappa^2 v^4 <= A^2 and (j_t + kappa^2 v^3)^2 + (3 kappa v a_t + |kappa'| v^3)^2
+ (kappa tau v^3)^2 <= J^2; and the shares are the largest that do (a slightly larger s_a, with s_j = s_a,
breaks a bound at some point; so does a slightly larger s_j with that s_a), unless clipped to their range.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cnc.config import Machine
from cnc.spans.limits import SHARE_MAX, TRANSITION_SHARE_MIN, Budget

BUDGET = Budget.of(Machine())
A, J = BUDGET.a_min, BUDGET.j_min


def frames(kappa: np.ndarray, dkappa: np.ndarray, ktau: np.ndarray, seed: int):
    """(r', r'', r''') (n, 3) of points with curvature kappa, kappa' and kappa tau, in random orthonormal
    frames (T, N, B): r'' = kappa N, r''' = -kappa^2 T + kappa' N + kappa tau B."""
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(len(kappa), 3, 3)))
    t, n, b = q[:, :, 0], q[:, :, 1], q[:, :, 2]
    return t, kappa[:, None] * n, (-kappa ** 2)[:, None] * t + dkappa[:, None] * n + ktau[:, None] * b


def bounds_hold(sa: float, sj: float, v: float, kappa, dkappa, ktau, rel: float = 1e-12) -> bool:
    at, jt = sa * A, sj * J
    acc = at * at + kappa ** 2 * v ** 4 <= A * A * (1 + rel)
    jer = (jt + kappa ** 2 * v ** 3) ** 2 + (3 * kappa * v * at + np.abs(dkappa) * v ** 3) ** 2 \
        + (ktau * v ** 3) ** 2 <= J * J * (1 + rel)
    return bool((acc & jer).all())


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 17), top=st.floats(0.01, 50.0),
       speed=st.floats(0.05, 0.9))
def test_shares_are_the_largest_within_the_vector_bounds(seed, n, top, speed):
    rng = np.random.default_rng(seed)
    kappa = top * rng.uniform(0.0, 1.0, n)
    dkappa = top * top * rng.uniform(-1.0, 1.0, n)
    ktau = top * top * rng.uniform(-0.5, 0.5, n)
    t, r2, r3 = frames(kappa, dkappa, ktau, seed)
    # the cap: a share of what the bounds allow with a_t = j_t = 0 (so that v is the cap itself)
    g = np.sqrt(kappa ** 4 + dkappa ** 2 + ktau ** 2)
    v0 = min(math.sqrt(A / kappa.max()) if kappa.max() > 0 else math.inf, float(np.cbrt(J / g.max())))
    v = 0.5 * speed * min(v0, BUDGET.v_min)
    sa, sj = BUDGET.share_at(t, r2, r3, v)
    assert TRANSITION_SHARE_MIN <= sa <= SHARE_MAX and TRANSITION_SHARE_MIN <= sj <= SHARE_MAX
    assert bounds_hold(sa, sj, v, kappa, dkappa, ktau)
    up = 1.0 + 1e-6
    if sa < SHARE_MAX:
        assert not bounds_hold(sa * up, sa * up, v, kappa, dkappa, ktau)
    if sj < SHARE_MAX:
        assert not bounds_hold(sa, sj * up, v, kappa, dkappa, ktau)


def test_a_singular_point_gets_the_floor_share():
    t, r2, r3 = frames(np.array([1.0, 2.0]), np.array([0.5, 0.0]), np.array([0.0, 0.1]), 1)
    r2[1, 0] = math.nan                                 # a point without a defined curvature
    assert BUDGET.share_at(t, r2, r3, 100.0, 0.25) == (0.25, 0.25)
    r3[:] = math.inf
    assert BUDGET.share_at(t, r2 * 0 + 1.0, r3, 100.0, 0.25) == (0.25, 0.25)


def test_a_line_gets_the_largest_share():
    t = np.array([[1.0, 0.0, 0.0]])
    zero = np.zeros((1, 3))
    assert BUDGET.share_at(t, zero, zero, 100.0) == (SHARE_MAX, SHARE_MAX)
