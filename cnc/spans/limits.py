"""Velocity limits at break points: curvature (chord error, normal acceleration and jerk) and junctions.

The paper's break-point criteria and the junction model (see ``cnc.spans``). Units: mm, s, mm/s, 1/mm.
"""

from __future__ import annotations

import math

import numpy as np

from cnc.config import Motion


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
    """Scalar ``curvature_velocity`` (mm/s) for one curvature k (1/mm); inf for k = 0."""
    if k == 0.0:
        return math.inf
    if not k > 0.0:                                   # nan or inf: singular point
        return 0.0 if k != k or k == math.inf else math.inf
    rho = 1.0 / k
    d, ts = motion.chord_tolerance_mm, motion.period_s
    arg = 2.0 * rho * d - d * d
    chord = (2.0 / ts) * math.sqrt(arg) if arg > 0 else math.inf
    return min(chord, math.sqrt(motion.normal_acceleration_mm_s2 * rho),
               (motion.normal_jerk_mm_s3 * rho * rho) ** (1.0 / 3.0))


def critical_curvature(v: float, motion: Motion) -> float:
    """K_cr (1/mm): curvatures above it limit the velocity below ``v`` (mm/s)."""
    d, ts = motion.chord_tolerance_mm, motion.period_s
    return min(8 * d / ((v * ts) ** 2 + 4 * d * d), motion.normal_acceleration_mm_s2 / v ** 2,
               math.sqrt(motion.normal_jerk_mm_s3 / v ** 3))


def junction_velocity(t1: np.ndarray, t2: np.ndarray, motion: Motion) -> float:
    """Junction model: largest v (mm/s) with |v t2 - v t1| <= A_n Ts (t1, t2 unit tangents)."""
    dx, dy, dz = t2[0] - t1[0], t2[1] - t1[1], t2[2] - t1[2]
    dv = math.sqrt(dx * dx + dy * dy + dz * dz)
    if not math.isfinite(dv):
        return 0.0                                   # undefined tangent (singular point): stop there
    if dv <= 0.0:
        return math.inf
    return motion.normal_acceleration_mm_s2 * motion.period_s / dv
