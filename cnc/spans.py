"""Spans: the units the scheduler schedules, cut from the parser's item stream.

A ``Span`` is a run of one or more path pieces (a whole segment or part of a NURBS) that the machine
traverses with one S-curve profile. Spans end (break points) at:

- program start and end, stops (M0/M1/M2/M30/M6) and dwells (G4): velocity 0, emitted as ``Hold``;
- every junction under G61 exact stop: velocity 0;
- feed changes and rapid/feed changes: velocity <= the lower of the two feeds;
- non-tangent junctions (junction model below) and local NURBS curvature maxima above K_cr (REFERENCE §2).

Velocity limits at a break point of curvature k (radius rho = 1/k), REFERENCE §2, Table 1 symbols:

    chord error          v <= (2/Ts) sqrt(2 rho delta - delta^2)
    normal acceleration  v <= sqrt(A_n rho)
    normal jerk          v <= (J_n rho^2)^(1/3)
    K_cr(v) = min(8 delta / ((v Ts)^2 + 4 delta^2), A_n / v^2, sqrt(J_n / v^3))

Junction model (non-tangent junction with unit tangents t1 -> t2): the velocity vector may change across
the junction by at most A_n * Ts, the change one period at full normal acceleration allows:
v |t2 - t1| <= A_n Ts, i.e. v <= A_n Ts / (2 sin(theta / 2)); 0 under G61. A junction whose bound is not
below the feeds on both sides is tangent: it is no break point.

A span's own ``v_max`` is its feed (clamped to the machine maximum), lowered to the curvature limit of its
arcs (constant or monotone curvature) and, when short spans are merged, to the limits of the junctions
merged inside it. NURBS pieces keep the feed: their interior curvature maxima lie below K_cr, and the
look-ahead checks the profile against the curvature limit along the whole piece (cnc.lookahead).

Units: mm, s, mm/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Iterator

import numpy as np

from cnc.config import Machine, Motion
from cnc.errors import InputError
from cnc.geometry.arc import PLANE_AXES
from cnc.geometry.base import Dwell, Stop
from cnc.geometry.line import Line, line_arrays

ZERO_LENGTH_MM = 1e-9        # segments shorter than this are dropped (no motion)
MIN_SPAN_PERIODS = 4         # a span shorter than this many periods at its v_max is merged with a neighbour
# A merge caps only CAP_PERIODS periods (at the cap) of a long neighbour: a capped piece must absorb up to one
# period of distance by a dip below its cap, and a dip of depth dv over T covers ~J T^3 / 16, so one period at
# 100 mm/s takes T = (16 v Ts / J)^(1/3) = 38 periods (Table 1).
CAP_PERIODS = 48
MAX_PIECES = 2048            # pieces per span (memory bound for endless tangent chains); more -> a break
PROGRAM_END = ("M2", "M30")


# -- velocity limits -----------------------------------------------------------------------------------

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
    """K_cr (1/mm): curvatures above it limit the velocity below ``v`` (mm/s), REFERENCE §2."""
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


def _line_coords(seg) -> tuple:
    """(start, end) points (mm) of a line segment: ``Line.coords`` (float tuples), else its arrays."""
    return seg.coords if type(seg) is Line else (seg.start, seg.end)


# -- data types --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Hold:
    """A rest point between spans: velocity 0, the position held for ``periods`` periods (dwell) or 0 (stop).

    Stops M0/M1/M6 bring the motion to rest and the program continues (no operator wait in a post).
    """

    periods: int
    code: str = "G4"       # 'G4' (dwell), 'M0', 'M1', 'M2', 'M30', 'M6'
    line: int = 0


class Span:
    """Pieces (segment, s0, s1) traversed with one profile; ``v_max`` and ``end_limit`` in mm/s.

    ``point(s)`` is vectorized over arc lengths s in [0, length] mm along the whole span (searchsorted
    on the cumulative piece lengths); line pieces are evaluated in one numpy expression.

    ``Span.of_arrays`` builds one from piece arrays (the span cutter), with the line geometry if known.
    """

    __slots__ = ("segments", "s0", "lens", "cum", "v_max", "end_limit", "rapid", "line", "curved",
                 "lines_only", "_line_mask", "_p0", "_dir")

    def __init__(self, pieces: list[tuple[object, float, float]], v_max: float, end_limit: float,
                 rapid: bool, line: int) -> None:
        segs, a, b = zip(*pieces) if pieces else ((), (), ())
        s0 = np.array(a, dtype=np.float64)
        self._setup(list(segs), s0, np.array(b, dtype=np.float64) - s0, v_max, end_limit, rapid, line, None)

    @classmethod
    def of_arrays(cls, segments: list, s0: np.ndarray, lens: np.ndarray, v_max: float, end_limit: float,
                  rapid: bool, line: int, lines: tuple[np.ndarray, np.ndarray] | None = None) -> "Span":
        """The span of pieces (segments[i], s0[i], s0[i] + lens[i]) (mm), without the piece tuples.

        ``lines``: when every piece lies on a ``Line``, its start points and unit directions (m, 3),
        exactly ``start`` and ``(end - start) / length`` of each segment (what ``point`` would compute)."""
        self = object.__new__(cls)
        self._setup(segments, s0, lens, v_max, end_limit, rapid, line, lines)
        return self

    def _setup(self, segments: list, s0: np.ndarray, lens: np.ndarray, v_max: float, end_limit: float,
               rapid: bool, line: int, lines: tuple[np.ndarray, np.ndarray] | None) -> None:
        self.segments, self.s0, self.lens = segments, s0, lens
        self.cum = np.concatenate([[0.0], np.cumsum(lens)])
        self.v_max, self.end_limit = float(v_max), float(end_limit)
        self.rapid, self.line = bool(rapid), int(line)
        if lines is not None:
            self.curved = False
            self._line_mask = np.ones(len(segments), dtype=bool)
            self._p0, self._dir = lines
        else:
            kinds = [getattr(g, "kind", "line") for g in segments]
            self.curved = "nurbs" in kinds
            self._line_mask = np.fromiter((k == "line" for k in kinds), dtype=bool, count=len(kinds))
            self._p0 = self._dir = None
        #: every piece is a line: ``point`` is evaluated elementwise in closed form
        self.lines_only = bool(self._line_mask.all())

    @property
    def length(self) -> float:
        """Path length, mm."""
        return float(self.cum[-1])

    @property
    def straight(self) -> bool:
        """A single line piece (no chord error possible inside it)."""
        return len(self.segments) == 1 and bool(self._line_mask[0])

    @property
    def feed(self) -> float:
        """The span's velocity limit v_max (clamped feed, curvature and merged junction limits), mm/s."""
        return self.v_max

    @property
    def pieces(self) -> list[tuple[object, float, float]]:
        return [(g, float(a), float(a + n)) for g, a, n in zip(self.segments, self.s0, self.lens)]

    @property
    def start(self) -> np.ndarray:
        return self.point(np.array([0.0]))[0]

    @property
    def end(self) -> np.ndarray:
        return self.point(np.array([self.length]))[0]

    def _locate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        idx = np.searchsorted(self.cum, s, side="right") - 1
        np.clip(idx, 0, len(self.segments) - 1, out=idx)
        local = np.minimum(np.maximum(s - self.cum[idx], 0.0), self.lens[idx]) + self.s0[idx]
        return idx, local

    def _lines(self) -> tuple[np.ndarray, np.ndarray]:
        """Start points and unit directions (m, 3) of the line pieces (zeros for other pieces), cached."""
        if self._p0 is None:
            m = len(self.segments)
            p0, d = np.zeros((m, 3)), np.zeros((m, 3))
            idx = [i for i in np.flatnonzero(self._line_mask).tolist() if self.segments[i].length > 0]
            if idx:
                ends = [_line_coords(self.segments[i]) for i in idx]
                a = np.array([e[0] for e in ends], dtype=np.float64)
                b = np.array([e[1] for e in ends], dtype=np.float64)
                length = np.array([self.segments[i].length for i in idx], dtype=np.float64)
                p0[idx], d[idx] = a, (b - a) / length[:, None]
            self._p0, self._dir = p0, d
        return self._p0, self._dir

    def _evaluate(self, s: np.ndarray, what: str) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, dtype=np.float64))
        if len(self.segments) == 1:
            return getattr(self.segments[0], what)(
                np.minimum(np.maximum(s, 0.0), self.lens[0]) + self.s0[0])
        idx, local = self._locate(s)
        if what == "point" and self.lines_only:
            p0, d = self._lines()
            return p0[idx] + d[idx] * local[:, None]
        shape = (s.size, 3) if what != "curvature" else (s.size,)
        out = np.empty(shape)
        is_line = self._line_mask[idx]
        if what == "point" and is_line.any():
            p0, d = self._lines()
            li = idx[is_line]
            out[is_line] = p0[li] + d[li] * local[is_line][:, None]
            rest = ~is_line
        else:
            rest = np.ones(s.size, dtype=bool)
        if rest.any():
            ridx = idx[rest]
            where = np.flatnonzero(rest)
            order = np.argsort(ridx, kind="stable")
            ridx_sorted = ridx[order]
            bounds = np.flatnonzero(np.diff(ridx_sorted)) + 1
            for grp in np.split(order, bounds):
                g = self.segments[ridx[grp[0]]]
                rows = where[grp]
                out[rows] = getattr(g, what)(local[rows])
        return out

    def point(self, s: np.ndarray | float) -> np.ndarray:
        """Positions (n, 3), mm, at span arc lengths ``s`` (mm)."""
        return self._evaluate(s, "point")

    def tangent(self, s: np.ndarray | float) -> np.ndarray:
        """Unit tangents (n, 3) at span arc lengths ``s`` (mm)."""
        return self._evaluate(s, "tangent")

    def curvature(self, s: np.ndarray | float) -> np.ndarray:
        """Curvature (n,), 1/mm, at span arc lengths ``s`` (mm)."""
        return self._evaluate(s, "curvature")

    def split(self, s: float, limit: float) -> tuple["Span", "Span"]:
        """Two spans meeting at span arc length ``s`` (mm) with break-point limit ``limit`` (mm/s)."""
        idx, local = self._locate(np.array([s]))
        i, u = int(idx[0]), float(local[0])
        pieces = self.pieces
        g, a, b = pieces[i]
        left = pieces[:i] + ([(g, a, u)] if u > a else [])
        right = ([(g, u, b)] if b > u else []) + pieces[i + 1:]
        return (Span(left, self.v_max, limit, self.rapid, self.line),
                Span(right, self.v_max, self.end_limit, self.rapid, self.line))

    def merged(self, other: "Span") -> "Span":
        """This span followed by ``other``, the break between them removed (v_max lowered to its limit)."""
        v = min(self.v_max, other.v_max, self.end_limit)
        return Span(self.pieces + other.pieces, v, other.end_limit, self.rapid and other.rapid, self.line)

    def merged_near(self, other: "Span", keep_self: float, keep_other: float, motion: Motion) -> list["Span"]:
        """This span followed by ``other``, the break between them removed, its limit capping only near it.

        The merged span (``merged``: v_max lowered to the removed break's limit) holds the last
        ``keep_self`` mm of this span and the first ``keep_other`` mm of ``other`` (math.inf: all of it);
        a remainder is cut off (only where it is at least that long and not short at its own v_max) and
        keeps its own v_max, with the cut as a new break point whose limit is that v_max (lowered to the
        curvature-limited velocity there on a NURBS piece). Returns 1 to 3 spans, in path order.
        """
        head, tail = [], []
        a, b = self, other
        if self._cuttable(keep_self, motion):
            cut = self.length - keep_self
            first, a = self.split(cut, self.limit_at(cut, motion))
            head = [first]
        if other._cuttable(keep_other, motion):
            b, last = other.split(keep_other, other.limit_at(keep_other, motion))
            tail = [last]
        return head + [a.merged(b)] + tail

    def _cuttable(self, keep: float, motion: Motion) -> bool:
        """A piece of ``keep`` mm can be cut off, leaving a remainder that is no short span."""
        rest = self.length - keep
        return math.isfinite(keep) and rest >= max(keep, MIN_SPAN_PERIODS * motion.period_s * self.v_max)

    def limit_at(self, s: float, motion: Motion) -> float:
        """Limit (mm/s) of a break point cut at span arc length s (mm): v_max, on a NURBS piece lowered to
        the curvature-limited velocity there (v_max holds at every other interior point: junctions inside a
        span are tangent, arcs and merged junctions are in v_max)."""
        if not self.curved:
            return self.v_max
        with np.errstate(divide="ignore", invalid="ignore"):
            return min(self.v_max, float(curvature_velocity(self.curvature(np.array([s])), motion)[0]))

    def __repr__(self) -> str:
        return (f"Span({len(self.segments)} pieces, length={self.length:.6g} mm, v_max={self.v_max:.6g}, "
                f"end_limit={self.end_limit:.6g} mm/s, line={self.line})")


# -- cutting the item stream -------------------------------------------------------------------------

class FeedClamp:
    """Clamps feeds above the machine maximum and collects one warning per distinct clamped feed."""

    def __init__(self, machine: Machine, warnings: list[str] | None) -> None:
        self.max = machine.motion.max_feed_mm_s
        self.warnings = warnings
        self.seen: dict[tuple[float, bool], list[int]] = {}     # (feed, rapid) -> [first line, count]

    def __call__(self, seg) -> float:
        f = float(seg.feed)
        if not f > 0:
            raise InputError(f"feed must be > 0 mm/s, got {f!r}", line=seg.line, rule="feed")
        if f <= self.max:
            return f
        entry = self.seen.setdefault((f, bool(seg.rapid)), [seg.line, 0])
        entry[1] += 1
        return self.max

    def flush(self) -> None:
        if self.warnings is None:
            return
        for (f, rapid), (first, count) in self.seen.items():
            more = f" and {count - 1} more" if count > 1 else ""
            kind = "rapid feed" if rapid else "feed"
            self.warnings.append(f"line {first}{more}: {kind} {f:.6g} mm/s ({f * 60:.6g} mm/min) "
                                 f"above the machine maximum, clamped to {self.max:g} mm/s")
        self.seen.clear()


def _pieces(seg, feed: float, ends_k: np.ndarray, motion: Motion) -> tuple[list[tuple[float, float, float]], float]:
    """(s0, s1, end_limit) pieces of one segment and its v_max (mm/s); NURBS break at maxima > K_cr.

    ``ends_k``: curvature at the segment's start and end (1/mm); an arc's curvature is constant or
    monotone (spiral), so its larger end value bounds it."""
    length = seg.length
    kind = getattr(seg, "kind", "line")
    if kind == "arc":
        return [(0.0, length, math.inf)], min(feed, curvature_velocity_at(float(ends_k[0]), motion),
                                              curvature_velocity_at(float(ends_k[1]), motion))
    if kind != "nurbs":
        return [(0.0, length, math.inf)], feed
    kcr = critical_curvature(feed, motion)
    m = np.asarray(seg.curvature_maxima(), dtype=np.float64)
    m = m[(m > ZERO_LENGTH_MM) & (m < length - ZERO_LENGTH_MM)]
    if m.size:
        k = seg.curvature(m)
        keep = k > kcr
        m, lim = m[keep], curvature_velocity(k[keep], motion)
    else:
        lim = np.empty(0)
    edges = np.concatenate([[0.0], m, [length]])
    limits = np.concatenate([lim, [math.inf]])
    return [(float(a), float(b), float(v)) for a, b, v in zip(edges[:-1], edges[1:], limits)], feed


def _ends(seg) -> tuple[np.ndarray, np.ndarray]:
    """(unit tangents (2, 3), curvatures (2,)) at the start and end of a segment; nan at singular ends."""
    if getattr(seg, "kind", "") == "arc":
        return _arc_ends(seg)
    s = np.array([0.0, seg.length])
    with np.errstate(invalid="ignore", divide="ignore"):
        return seg.tangent(s), seg.curvature(s)


def _arc_ends(arc) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form end tangents and curvatures of an Arc (circle, helix, spiral) from its documented
    parametrization P(theta) = c + r(theta) e_r(phi) + h(theta) e_n, phi = phi0 + sign theta, at theta = 0
    and theta = sweep, so no arc-length inversion is needed (cnc.geometry.arc; checked in the tests)."""
    iu, iv = PLANE_AXES[arc.plane]
    n = arc.plane
    sign = -1.0 if arc.clockwise else 1.0
    c, p0 = arc.center, arc.start
    dr = (arc.radius_end - arc.radius) / arc.sweep
    dh = (arc.end[n] - arc.start[n]) / arc.sweep
    phi0 = math.atan2(p0[iv] - c[iv], p0[iu] - c[iu])
    tangents, ks = np.zeros((2, 3)), np.zeros(2)
    for i, (phi, r) in enumerate(((phi0, arc.radius), (phi0 + sign * arc.sweep, arc.radius_end))):
        cos, sin = math.cos(phi), math.sin(phi)
        d = np.zeros(3)
        d[iu] = dr * cos - r * sign * sin            # r' e_r + r e_t + h' e_n
        d[iv] = dr * sin + r * sign * cos
        d[n] = dh
        tangents[i] = d / math.sqrt(float(d @ d))
        cross2 = (2 * dr * dh) ** 2 + (r * dh) ** 2 + (2 * dr * dr + r * r) ** 2
        ks[i] = math.sqrt(cross2) / (r * r + dr * dr + dh * dh) ** 1.5
    return tangents, ks


def _junction(a_end: tuple, b_start: tuple, a, va: float, b, vb: float, motion: Motion) -> tuple[bool, float]:
    """(is_break, limit mm/s) at the junction of segment a (end) and segment b (start).

    ``a_end``/``b_start``: (unit tangent, curvature) there."""
    if a.blend.exact_stop:
        return True, 0.0
    vj = junction_velocity(a_end[0], b_start[0], motion)
    kv = min(curvature_velocity_at(float(a_end[1]), motion), curvature_velocity_at(float(b_start[1]), motion))
    limit = min(vj, va, vb, kv)
    same = bool(a.rapid) == bool(b.rapid) and abs(va - vb) <= 1e-12 * max(va, vb)
    if same and vj >= min(va, vb) and kv >= min(va, vb):
        return False, limit
    return True, limit


def _line_tangent(seg, length: float) -> tuple[float, float, float]:
    """Unit tangent of a line segment of ``length`` mm > 0, a 3-tuple (from its end points)."""
    (x0, y0, z0), (x1, y1, z1) = _line_coords(seg)
    return ((x1 - x0) / length, (y1 - y0) / length, (z1 - z0) / length)


def _line_junction(t1: tuple, t2: tuple, a, va: float, b, vb: float, an_ts: float) -> tuple[bool, float]:
    """``_junction`` of two lines (curvature 0, unit tangents t1, t2 as 3-tuples): the same result, scalar.

    ``an_ts``: A_n * Ts (mm/s); the junction model gives v <= A_n Ts / |t2 - t1| (``junction_velocity``)."""
    if a.blend.exact_stop:
        return True, 0.0
    dx, dy, dz = t2[0] - t1[0], t2[1] - t1[1], t2[2] - t1[2]
    dv = math.sqrt(dx * dx + dy * dy + dz * dz)
    if 0.0 < dv < math.inf:
        vj = an_ts / dv
    else:
        vj = math.inf if dv <= 0.0 else 0.0          # parallel; undefined tangent: stop there
    lower = va if va <= vb else vb                  # min(va, vb); feeds are > 0, never nan
    limit = vj if vj < lower else lower              # min(vj, va, vb)
    same = bool(a.rapid) == bool(b.rapid) and (va == vb or abs(va - vb) <= 1e-12 * max(va, vb))
    return not (same and vj >= lower), limit


def _line_junctions(tan: np.ndarray, feeds: np.ndarray, rapid: np.ndarray, exact: np.ndarray,
                    an_ts: float) -> tuple[np.ndarray, np.ndarray]:
    """``_line_junction`` at the n - 1 junctions of n consecutive lines, vectorized: (is_break, limit mm/s).

    ``tan`` (n, 3) unit tangents, ``feeds`` (n,) clamped feeds mm/s, ``rapid`` and ``exact`` (G61) (n,)
    flags; junction i joins line i to line i + 1. The same float operations in the same order as the
    scalar function, so the same results."""
    d = tan[1:] - tan[:-1]
    dv = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2])
    with np.errstate(divide="ignore", invalid="ignore"):
        vj = np.where((dv > 0.0) & (dv < np.inf), an_ts / dv, np.where(dv <= 0.0, np.inf, 0.0))
    va, vb = feeds[:-1], feeds[1:]
    lower = np.minimum(va, vb)
    same = (rapid[:-1] == rapid[1:]) & ((va == vb) | (np.abs(va - vb) <= 1e-12 * np.maximum(va, vb)))
    stop = exact[:-1]
    return stop | ~(same & (vj >= lower)), np.where(stop, 0.0, np.minimum(vj, lower))


class _Cutter:
    """The state of ``_cut``: the span being built and the last segment added.

    The open span: ``segs`` (one entry per piece), its ``v_max``, ``rapid`` and first source ``line``;
    per piece s0 and length (mm) and, while all its pieces are ``Line`` s (``lines``), the start point and
    unit tangent: pieces added one by one are listed in ``_pending``, runs of lines are kept as arrays in
    ``_blocks``. ``last`` is the last segment added, ``last_v`` its v_max (mm/s), ``last_end`` its (unit
    tangent, curvature) at the end, ``last_line`` whether it is a line (its tangent is then a 3-tuple).
    Every ``add_*`` returns the spans it closed, in order.
    """

    def __init__(self, motion: Motion, clamp: FeedClamp) -> None:
        self.motion, self.clamp = motion, clamp
        self.an_ts = motion.normal_acceleration_mm_s2 * motion.period_s
        self.last, self.last_v, self.last_end, self.last_line = None, math.inf, ((), 0.0), False
        self._open()

    def _open(self) -> None:
        self.segs, self._blocks = [], []
        self._pending = ([], [], [], [])          # s0, lengths, start points and unit tangents (flat)
        self.lines, self.v_max, self.rapid, self.first = True, math.inf, False, 0

    def _seal(self) -> None:
        """Move the pending one-by-one pieces into a block of arrays."""
        s0, lens, starts, units = self._pending
        if s0:
            lines = self.lines and (np.array(starts, dtype=np.float64).reshape(-1, 3),
                                    np.array(units, dtype=np.float64).reshape(-1, 3))
            self._blocks.append((np.array(s0, dtype=np.float64), np.array(lens, dtype=np.float64),
                                 lines or None))
            self._pending = ([], [], [], [])

    def close(self, limit: float) -> list[Span]:
        """The open span ending with break-point limit ``limit`` (mm/s), if it has pieces."""
        if not self.segs:
            return []
        self._seal()
        blocks = self._blocks
        if len(blocks) == 1:
            s0, lens, lines = blocks[0]
        else:
            s0 = np.concatenate([b[0] for b in blocks])
            lens = np.concatenate([b[1] for b in blocks])
            lines = self.lines and (np.concatenate([b[2][0] for b in blocks]),
                                    np.concatenate([b[2][1] for b in blocks]))
        span = Span.of_arrays(self.segs, s0, lens, self.v_max, limit, self.rapid, self.first,
                              lines if self.lines else None)
        self._open()
        return [span]

    def _feed(self, seg) -> float:
        feed = seg.feed                             # a float (Line); clamp() for anything unusual
        return feed if 0.0 < feed <= self.clamp.max else self.clamp(seg)

    def add_line(self, seg: Line) -> list[Span]:
        """One ``Line`` (scalar path): constant tangent, k = 0, one piece."""
        length = seg.length
        if not length > ZERO_LENGTH_MM:
            return []
        feed = self._feed(seg)
        p0, (x1, y1, z1) = seg.coords
        tan = ((x1 - p0[0]) / length, (y1 - p0[1]) / length, (z1 - p0[2]) / length)
        out = []
        if self.segs:
            if self.last_line:
                brk, limit = _line_junction(self.last_end[0], tan, self.last, self.last_v, seg, feed, self.an_ts)
            else:
                brk, limit = _junction(self.last_end, (tan, 0.0), self.last, self.last_v, seg, feed, self.motion)
            if brk or len(self.segs) >= MAX_PIECES:
                out = self.close(limit)
        if not self.segs:
            self.rapid, self.first = seg.rapid, seg.line
        self.segs.append(seg)
        s0, lens, starts, units = self._pending
        s0.append(0.0)
        lens.append(length)
        starts.extend(p0)
        units.extend(tan)
        if feed < self.v_max:
            self.v_max = feed
        self.last, self.last_v, self.last_end, self.last_line = seg, feed, (tan, 0.0), True
        return out

    def add_lines(self, run: list[Line]) -> list[Span]:
        """A run of consecutive ``Line`` s, vectorized: the same spans as ``add_line`` on each in turn."""
        ends, lengths = line_arrays(run)
        keep = lengths > ZERO_LENGTH_MM
        if not keep.all():
            run = [g for g, k in zip(run, keep.tolist()) if k]
            ends, lengths = ends[keep], lengths[keep]
        if not run:
            return []
        n = len(run)
        f = np.array([g.feed for g in run], dtype=np.float64)
        clamped = ~((f > 0.0) & (f <= self.clamp.max))
        for j in np.flatnonzero(clamped).tolist():     # in program order (the clamp's warnings)
            f[j] = self.clamp(run[j])
        feeds = f.tolist()
        tan = (ends[:, 1] - ends[:, 0]) / lengths[:, None]
        blends = [g.blend for g in run]
        if blends.count(blends[0]) == n:             # one blend mode for the whole run (the usual case)
            exact = np.full(n, blends[0].exact_stop)
        else:
            exact = np.array([b.exact_stop for b in blends], dtype=bool)
        brk, limit = _line_junctions(tan, f, np.fromiter((g.rapid for g in run), dtype=bool, count=n), exact,
                                     self.an_ts)
        first = tuple(tan[0].tolist())
        if self.segs:                                # junction 0: with the open span's last segment
            if self.last_line:
                b0, l0 = _line_junction(self.last_end[0], first, self.last, self.last_v, run[0], feeds[0],
                                        self.an_ts)
            else:
                b0, l0 = _junction(self.last_end, (first, 0.0), self.last, self.last_v, run[0], feeds[0],
                                   self.motion)
        else:
            b0, l0 = False, 0.0
        breaks = ([0] if b0 else []) + (np.flatnonzero(brk) + 1).tolist() + [n]
        out: list[Span] = []
        i, nb = 0, 0
        while i < n:                                  # lines i .. k-1 join the open span, then a break
            if breaks[nb] == i:
                nb += 1
                if self.segs:
                    out += self.close(l0 if i == 0 else float(limit[i - 1]))
            elif len(self.segs) >= MAX_PIECES:
                out += self.close(l0 if i == 0 else float(limit[i - 1]))
            k = min(breaks[nb], i + MAX_PIECES - len(self.segs))
            self._extend(run, i, k, lengths, ends, tan, f)
            i = k
        self.last, self.last_v, self.last_line = run[-1], feeds[-1], True
        self.last_end = (tuple(tan[-1].tolist()), 0.0)
        return out

    def _extend(self, run: list[Line], i: int, k: int, lengths: np.ndarray, ends: np.ndarray,
                tan: np.ndarray, feeds: np.ndarray) -> None:
        """Lines run[i:k] join the open span (no break between them)."""
        if not self.segs:
            self.rapid, self.first = run[i].rapid, run[i].line
        self._seal()
        self.segs.extend(run[i:k])
        self._blocks.append((np.zeros(k - i), lengths[i:k], (ends[i:k, 0], tan[i:k]) if self.lines else None))
        v = float(feeds[i:k].min())
        if v < self.v_max:
            self.v_max = v

    def add_segment(self, seg) -> list[Span]:
        """Any other segment (arc, NURBS, a line-like segment that is no ``Line``)."""
        length = seg.length
        if not length > ZERO_LENGTH_MM:
            return []
        feed = self.clamp(seg)
        is_line = getattr(seg, "kind", "line") == "line"
        if is_line:
            tan = _line_tangent(seg, length)
            start_end = end_end = (tan, 0.0)
            pieces, vseg = [(0.0, length, math.inf)], feed
        else:
            tangents, ks = _ends(seg)
            start_end, end_end = (tangents[0], ks[0]), (tangents[1], ks[1])
            pieces, vseg = _pieces(seg, feed, ks, self.motion)
        out = []
        if self.segs:
            if is_line and self.last_line:
                brk, limit = _line_junction(self.last_end[0], tan, self.last, self.last_v, seg, vseg, self.an_ts)
            else:
                brk, limit = _junction(self.last_end, start_end, self.last, self.last_v, seg, vseg, self.motion)
            if brk or len(self.segs) >= MAX_PIECES:
                out = self.close(limit)
        for a, b, end_limit in pieces:
            if not self.segs:
                self.rapid, self.first = bool(seg.rapid), int(seg.line)
            self.segs.append(seg)
            self._pending[0].append(a)
            self._pending[1].append(b - a)
            self.lines = False
            if vseg < self.v_max:
                self.v_max = vseg
            if end_limit < math.inf:
                out += self.close(min(end_limit, vseg))
        self.last, self.last_v, self.last_end, self.last_line = seg, vseg, end_end, is_line
        return out


LINE_RUN = 1024        # consecutive Lines cut together (vectorized); shorter runs go line by line
LINE_RUN_MIN = 16


def _cut(items: Iterable, machine: Machine, clamp: FeedClamp) -> Iterator[Span | Hold]:
    """Spans and holds in program order, before short spans are merged (state: ``_Cutter``).

    Runs of consecutive ``Line`` s are buffered (up to LINE_RUN) and cut together by ``add_lines``; runs
    shorter than LINE_RUN_MIN take the scalar ``add_line``. Both give the spans the item-by-item rules give."""
    ts = machine.motion.period_s
    cut = _Cutter(machine.motion, clamp)
    run: list = []

    def flush() -> list[Span]:
        if len(run) >= LINE_RUN_MIN:
            out = cut.add_lines(run)
        else:
            out = [s for g in run for s in cut.add_line(g)]
        run.clear()
        return out

    for item in items:
        if type(item) is Line:
            run.append(item)
            if len(run) >= LINE_RUN:
                yield from flush()
            continue
        if run:
            yield from flush()
        if isinstance(item, Dwell):
            yield from cut.close(0.0)
            yield Hold(int(math.ceil(item.seconds / ts - 1e-9)) if item.seconds > 0 else 0, "G4", item.line)
        elif isinstance(item, Stop):
            yield from cut.close(0.0)
            yield Hold(0, item.code, item.line)
            if item.code in PROGRAM_END:
                return
        else:
            yield from cut.add_segment(item)
    if run:
        yield from flush()
    yield from cut.close(0.0)


def _short(span: Span, start_limit: float, ts: float) -> bool:
    """Shorter than MIN_SPAN_PERIODS periods at the fastest speed its break points allow."""
    return span.length < MIN_SPAN_PERIODS * ts * min(span.v_max, max(start_limit, span.end_limit))


def _merge_short(stream: Iterable[Span | Hold], motion: Motion) -> Iterator[Span | Hold]:
    """Merge spans too short for the motion into a neighbour (never across a limit-0 break).

    The removed break point's limit caps the merged span, so it is safe everywhere; of a long neighbour
    only the CAP_PERIODS periods (at the cap) next to the removed break go into it (``Span.merged_near``).
    """
    ts = motion.period_s
    prev: Span | None = None
    prev_start = 0.0                 # limit at prev's start break point
    for x in stream:
        if isinstance(x, Hold):
            if prev is not None:
                yield prev
                prev = None
            prev_start = 0.0
            yield x
            continue
        if prev is None:
            prev = x
            continue
        short_prev, short_x = _short(prev, prev_start, ts), _short(x, prev.end_limit, ts)
        if prev.end_limit > 0 and (short_prev or short_x) \
                and len(prev.segments) + len(x.segments) <= MAX_PIECES:
            cap = min(prev.v_max, x.v_max, prev.end_limit)
            parts = prev.merged_near(x, math.inf if short_prev else _keep(x, cap, ts),
                                     math.inf if short_x else _keep(prev, cap, ts), motion)
            for done in parts[:-1]:
                yield done
                prev_start = done.end_limit
            prev = parts[-1]
            continue
        yield prev
        prev_start = prev.end_limit
        prev = x
    if prev is not None:
        yield prev


def _keep(short: Span, cap: float, ts: float) -> float:
    """Length (mm) of a long neighbour that a merge with ``short`` caps at ``cap`` (mm/s)."""
    return max(short.length, CAP_PERIODS * ts * cap)


def iter_spans(items: Iterable, machine: Machine, warnings: list[str] | None = None) -> Iterator[Span | Hold]:
    """Cut the parser's item stream into ``Span`` s and ``Hold`` s (streaming; the last span ends at 0).

    Feeds above ``machine.motion.max_feed_mm_s`` are clamped; one warning per distinct feed goes to
    ``warnings`` at the end of the stream.
    """
    clamp = FeedClamp(machine, warnings)
    try:
        yield from _merge_short(_cut(items, machine, clamp), machine.motion)
    finally:
        clamp.flush()
