"""Test helper: brute-force geometry in plain Python floats, the independent truth for the distance checks."""

from __future__ import annotations

import math


def segment_distance(p, a, b) -> float:
    """Distance from p to the segment a-b (3-sequences, mm), in Python floats (a point for a zero-length
    segment)."""
    d = [b[k] - a[k] for k in range(3)]
    w = [p[k] - a[k] for k in range(3)]
    dd = sum(x * x for x in d)
    t = 0.0 if dd == 0 else min(1.0, max(0.0, sum(w[k] * d[k] for k in range(3)) / dd))
    return math.sqrt(sum((w[k] - t * d[k]) ** 2 for k in range(3)))
