"""Lines next to a corner transition keep the whole tangential budget.

A corner's transition (a CAM fillet's quintic, a clothoid pair) crossed at its feed leaves most of the axis
jerk there to its curvature, so its tangential share is small. The lines around it must still speed up and
slow down with the machine's full tangential limits: from rest to a feed V below A^2 / J the jerk-limited
S-curve takes 2 sqrt(V / J) (closed form, acceleration peak sqrt(V J) < A), whatever transition follows.
Measured from the posted setpoints: the path velocity s / Ts differences and the audit of every axis."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cnc.audit import audit_arrays, axis_limits, path_limits
from cnc.blend import BlendStats
from cnc.config import Machine
from cnc.post import Pipeline

M = Machine()
TS = M.motion.period_s
J = M.motion.tangential_jerk_mm_s3


def fillet(deg: float, radius: float = 0.5, run: float = 3.0, feed: float = 800.0) -> tuple[list[str], tuple]:
    """Two ``run`` mm lines joined by a CCW arc of ``radius`` mm turning ``deg`` degrees (a CAM fillet),
    F ``feed`` mm/min under G64 P0.01, from rest to rest; and the programmed end point."""
    th = math.radians(deg)
    x1, y1 = run + radius * math.sin(th), radius - radius * math.cos(th)
    x2, y2 = x1 + run * math.cos(th), y1 + run * math.sin(th)
    lines = ["G21 G90 G17", "G64 P0.01", "G0 X0 Y0 Z0", f"G1 X{run} Y0 F{feed}",
             f"G3 X{x1:.9f} Y{y1:.9f} I0 J{radius}", f"G1 X{x2:.9f} Y{y2:.9f}", "M2"]
    return lines, (float(f"{x2:.9f}"), float(f"{y2:.9f}"))


def post(lines: list[str]) -> tuple[np.ndarray, np.ndarray, BlendStats]:
    pipe = Pipeline(lines, M)
    chunks = list(pipe.chunks())
    return np.concatenate([c.s for c in chunks]), np.concatenate([c.position for c in chunks]), pipe.blend_stats


@pytest.mark.parametrize("deg", [18.0, 20.0])
def test_lines_by_a_fillet_quintic_at_its_feed_ramp_at_the_full_limits(deg):
    # the 0.5 mm fillet is taken into one quintic, crossed at about the feed with a tangential share near
    # 0.4; merged into one span with it, the lines took 58 and 64 periods to reach the feed
    lines, end = fillet(deg)
    s, pos, stats = post(lines)
    assert stats.absorbed == 1 and stats.kept == 0 and stats.stopped == 0
    v = np.diff(s) / TS
    feed = 800.0 / 60.0
    ramp = 2.0 * math.sqrt(feed / J)                     # rest -> feed, jerk-limited, no acceleration phase
    assert feed < M.motion.tangential_acceleration_mm_s2 ** 2 / J
    n = math.ceil(ramp / TS)
    assert int(np.argmax(v >= 0.99 * feed)) <= n + 2     # up to speed on the first line
    assert len(v) - 1 - int(np.flatnonzero(v >= 0.99 * feed)[-1]) <= n + 2      # and down on the last one
    a = audit_arrays(s, pos, TS, axis_limits(M), path_limits(M))
    assert a.axes_held and a.path_held
    np.testing.assert_allclose(pos[-1][:2], end, rtol=0, atol=1e-9)
