"""Interpolator invariants on generated programs (issue 4 §5), checked against closed forms written here.

Programs are generated from a list of test-side geometry (lines, arcs in G17/G18/G19, helices), written
as G-code, posted with `exact`, and every setpoint is compared with the closed-form point of the
programmed path at the planned arc length s[k].
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cnc.config import Machine
from cnc.interpolate import CHUNK_ROWS
from cnc.post import Pipeline

M = Machine()
TS = M.motion.period_s
CPM = np.asarray(M.axes.counts_per_mm)
PLANES = {"G17": (0, 1, 2), "G18": (2, 0, 1), "G19": (1, 2, 0)}     # (u, v, normal) axis indices
CENTRE_WORD = "IJK"


class TLine:
    def __init__(self, p0, p1, feed):
        self.p0, self.p1, self.feed = np.asarray(p0, float), np.asarray(p1, float), feed
        self.length = float(np.linalg.norm(self.p1 - self.p0))

    def point(self, u):
        return self.p0 + (self.p1 - self.p0) * (u / self.length)

    def gcode(self, rapid=False):
        x, y, z = self.p1
        return f"{'G0' if rapid else 'G1'} X{x:.12f} Y{y:.12f} Z{z:.12f}" + ("" if rapid else f" F{self.feed * 60:g}")


class TArc:
    """Circular arc or helix in a plane: centre (u, v), radius r, start angle phi0, signed sweep, rise h."""

    def __init__(self, p0, plane, centre_uv, sweep, rise, feed):
        self.plane, self.feed = plane, feed
        iu, iv, n = PLANES[plane]
        self.p0 = np.asarray(p0, float)
        self.c = np.asarray(centre_uv, float)
        du, dv = self.p0[iu] - self.c[0], self.p0[iv] - self.c[1]
        self.r, self.phi0 = math.hypot(du, dv), math.atan2(dv, du)
        self.sweep, self.h = sweep, rise                     # sweep > 0: G3 (counter-clockwise)
        self.length = math.hypot(self.r * abs(sweep), rise)
        self.p1 = self.point(self.length)

    def point(self, u):
        iu, iv, n = PLANES[self.plane]
        th = self.sweep * (u / self.length)
        p = np.array(self.p0)
        p[iu] = self.c[0] + self.r * math.cos(self.phi0 + th)
        p[iv] = self.c[1] + self.r * math.sin(self.phi0 + th)
        p[n] = self.p0[n] + self.h * (u / self.length)
        return p

    def gcode(self):
        iu, iv, n = PLANES[self.plane]
        words = " ".join(f"{'XYZ'[a]}{self.p1[a]:.12f}" for a in range(3))
        off = f"{CENTRE_WORD[iu]}{self.c[0] - self.p0[iu]:.12f} {CENTRE_WORD[iv]}{self.c[1] - self.p0[iv]:.12f}"
        return f"{self.plane} {'G3' if self.sweep > 0 else 'G2'} {words} {off} F{self.feed * 60:g}"


def path_points(segs, s):
    """Closed-form points (n, 3) at arc lengths s along the test path (starting at the origin)."""
    cum = np.concatenate([[0.0], np.cumsum([g.length for g in segs])])
    idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(segs) - 1)
    return np.array([segs[i].point(min(max(si - cum[i], 0.0), segs[i].length)) for i, si in zip(idx, s)])


def post_lines(lines, machine=M, method="exact"):
    pipe = Pipeline(list(lines), machine, method)
    chunks = list(pipe.chunks())
    out = {k: np.concatenate([getattr(c, k) for c in chunks]) for k in ("t", "s", "position", "counts")}
    out["k0"] = [c.k0 for c in chunks]
    out["len"] = [len(c) for c in chunks]
    out["span_end"] = np.asarray(pipe.interpolator.span_end)
    out["span_length"] = np.asarray(pipe.interpolator.span_length)
    out["pipe"] = pipe
    return out


def program(segs, rapid_first=False, extra=None, mode=""):
    lines = ["G21 G90 G94" + (" " + mode if mode else "")]
    for i, g in enumerate(segs):
        lines.append(g.gcode(rapid=True) if (rapid_first and i == 0) else g.gcode())
        if extra and i in extra:
            lines.append(extra[i])
    return lines + ["M2"]


def random_path(rng, n, kinds=("line", "arc", "helix")):
    segs, p = [], np.zeros(3)
    for _ in range(n):
        kind = rng.choice(kinds)
        feed = float(rng.choice([10.0, 40.0, 100.0]))
        if kind == "line":
            q = p + rng.uniform(-20, 20, 3)
            segs.append(TLine(p, q, feed))
        else:
            plane = str(rng.choice(list(PLANES)))
            iu, iv, _ = PLANES[plane]
            r = rng.uniform(2, 15)
            a = rng.uniform(0, 2 * np.pi)
            centre = (p[iu] - r * math.cos(a), p[iv] - r * math.sin(a))
            sweep = rng.uniform(0.3, 5.5) * rng.choice([-1, 1])
            rise = rng.uniform(-5, 5) if kind == "helix" else 0.0
            segs.append(TArc(p, plane, centre, sweep, rise, feed))
        p = segs[-1].p1
    return segs


def check_invariants(out, segs, machine=M):
    s, pos, counts = out["s"], out["position"], out["counts"]
    se, sl = out["span_end"], out["span_length"]
    # s at span ends equals the cumulative span lengths (no rounding error), and the path length
    assert np.abs(s[se] - np.cumsum(sl)).max() <= 1e-9
    assert sl.sum() == pytest.approx(sum(g.length for g in segs), abs=1e-9 * len(segs) + 1e-9)
    # positions lie on the programmed path at arc length s[k] (closed forms above)
    expect = path_points(segs, s)
    assert np.abs(pos - expect).max() <= 1e-6
    # final position equals the program's end point; counts are the rounded exact positions
    assert np.abs(pos[-1] - segs[-1].p1).max() <= 1e-9
    assert np.array_equal(counts, np.rint(pos * CPM).astype(np.int64))
    assert np.array_equal(np.diff(counts, axis=0).sum(axis=0), counts[-1] - counts[0])
    # t is k * Ts, rows are consecutive, chunks bounded
    assert np.array_equal(out["t"], np.arange(s.size) * TS)
    assert out["k0"] == list(np.cumsum([0] + out["len"][:-1]))
    assert max(out["len"]) <= CHUNK_ROWS


def check_limits(out, machine=M):
    """Finite-difference feedrate, acceleration and jerk of s within the limits for `exact`.

    The third difference of exact samples of a C^2 piecewise cubic with |d3s/dt3| <= J is an average of d3s/dt3
    (B-spline kernel of unit mass), so it cannot exceed J; the float64 round-off of s (8 ulp(s)/Ts^3) is
    covered by the look-ahead's plan margin (J (1 - 1e-5), A (1 - 1e-7)): no tolerance on a and j here.
    The feedrate allows the scheduler's own 1e-9 relative tolerance."""
    m = machine.motion
    s = out["s"]
    v = np.diff(s) / TS
    a = np.diff(v) / TS
    j = np.diff(a) / TS
    assert v.min() >= -2 * np.spacing(max(s[-1], 1.0)) / TS
    assert v.max() <= max(m.max_feed_mm_s, m.rapid_feed_mm_s) * (1 + 1e-9)
    assert np.abs(a).max() <= m.tangential_acceleration_mm_s2
    assert np.abs(j).max() <= m.tangential_jerk_mm_s3


@pytest.mark.parametrize("kinds,seed", [(("line",), 1), (("arc",), 2), (("helix",), 3),
                                        (("line", "arc", "helix"), 4), (("line", "arc", "helix"), 5)])
def test_invariants_generated_programs(kinds, seed):
    # G61.1 (exact path): the closed forms of the programmed segments are the path followed
    rng = np.random.default_rng(seed)
    segs = random_path(rng, 12, kinds)
    out = post_lines(program(segs, mode="G61.1"))
    check_invariants(out, segs)
    check_limits(out)


def test_tangent_chain_and_feeds_positions_exact():
    # a rounded rectangle: lines and quarter arcs, tangent everywhere, but the curvature jumps at every
    # line/arc junction: under G61.1 (exact path, the closed forms are the path) each is a stop, so one span
    # per segment
    r = 5.0
    segs = [TLine((0, 0, 0), (20, 0, 0), 50.0)]
    segs.append(TArc(segs[-1].p1, "G17", (20, r), math.pi / 2, 0.0, 50.0))
    segs.append(TLine(segs[-1].p1, (25, 15, 0), 50.0))
    segs.append(TArc(segs[-1].p1, "G17", (20, 15), math.pi / 2, 0.0, 50.0))
    segs.append(TLine(segs[-1].p1, (0, 20, 0), 20.0))
    out = post_lines(program(segs, mode="G61.1"))
    check_invariants(out, segs)
    check_limits(out)
    assert len(out["span_end"]) == 5


def test_dwell_holds_position_ceil_periods_and_stop_rests():
    segs = [TLine((0, 0, 0), (10, 0, 0), 50.0), TLine((10, 0, 0), (10, 10, 0), 50.0),
            TLine((10, 10, 0), (0, 10, 0), 50.0)]
    out = post_lines(program(segs, extra={0: "G4 P0.2505", 1: "M0"}))
    check_invariants(out, segs)
    s, pos = out["s"], out["position"]
    k1 = out["span_end"][0]
    # 0.2505 s -> ceil(250.5) = 251 periods holding the position (s constant)
    assert out["span_end"][1] - k1 > 251
    assert np.all(s[k1:k1 + 252] == s[k1]) and np.all(pos[k1:k1 + 252] == pos[k1])
    assert s[k1 + 252] > s[k1]
    # the M0 stop: motion comes to rest (v = a = 0 at the stop, so the step into and out of it is at most
    # that of one period of pure jerk, J Ts^3 / 6) and the program continues
    k2 = out["span_end"][1]
    step = M.motion.tangential_jerk_mm_s3 * TS ** 3 / 6 * (1 + 1e-9)
    assert 0 < s[k2] - s[k2 - 1] <= step and 0 < s[k2 + 1] - s[k2] <= step
    assert s[-1] == pytest.approx(30.0, abs=1e-9)


def test_quarter_circle_nurbs_on_circle_at_arc_length():
    # REFERENCE §4: an exact quarter circle of radius 10 as a rational G06.2 NURBS, closed form here
    lines = ["G21 G90 G61.1", "G0 X10 Y0", "G06.2 P3 K0. X10. Y0. R1. F600.", "K0. X10. Y10. R0.70710678118654757",
             "K0. X0. Y10. R1.", "K1.", "K1.", "K1.", "M2"]
    out = post_lines(lines)
    s, pos = out["s"], out["position"]
    se = out["span_end"]
    assert len(se) == 2
    arc = s[se[0]:] - s[se[0]]
    expect = np.column_stack([10 * np.cos(arc / 10), 10 * np.sin(arc / 10), np.zeros_like(arc)])
    assert np.abs(pos[se[0]:] - expect).max() <= 1e-6                    # arc-length map, 1e-6 mm
    assert out["span_length"][1] == pytest.approx(5 * math.pi, abs=1e-6)
    assert np.abs(pos[-1] - [0, 10, 0]).max() <= 1e-12
    check_limits(out)


def test_counts_with_odd_resolution_never_drift():
    from cnc.config import machine_from_dict
    mach = machine_from_dict({"axes": {"counts_per_mm": [3.3, 777.7, 12345.6]}})
    rng = np.random.default_rng(11)
    segs = random_path(rng, 6)
    out = post_lines(program(segs), machine=mach)
    cpm = np.asarray(mach.axes.counts_per_mm)
    assert np.array_equal(out["counts"], np.rint(out["position"] * cpm).astype(np.int64))
    assert np.array_equal(out["counts"][-1], np.rint(segs[-1].p1 * cpm).astype(np.int64))


def test_long_span_is_chunked():
    # 300 mm at 2 mm/s: 150 s = 150,000 periods in a single span: chunks of at most CHUNK_ROWS rows
    segs = [TLine((0, 0, 0), (300, 0, 0), 2.0)]
    out = post_lines(program(segs))
    assert len(out["len"]) >= 3 and max(out["len"]) <= CHUNK_ROWS
    check_invariants(out, segs)
    check_limits(out)
