"""The blending stage: junctions of the parser's item stream replaced by curvature-continuous transitions.

``blend_segments`` reads the parser's items (``Line``, ``Arc``, ``Nurbs``, ``Dwell``, ``Stop``) and yields the
same path with every junction under G64 that is not curvature-continuous replaced by a G2 transition whose
deviation from the programmed path is at most the active tolerance: G64 P<tol> (mm), or the machine default
for G64 without P. Between two lines: a symmetric clothoid pair (``cnc.blend.clothoid``); at arcs and NURBS:
a G2 quintic (``cnc.blend.quintic``); runs of CAM polylines are first fitted by a spline
(``cnc.blend.polyline``). A NURBS is first cut at its knots where it is at most C1 (``cnc.geometry.knots``),
so that its corners and curvature jumps are junctions too. The neighbours are trimmed to meet the transition:
the junction at a line's start takes at most half of it (``MAX_TRIM``), the one at its end the rest
(``FREE_TRIM`` of a line whose start no corner took); arcs and NURBS give at most half at each end. A line
that two corners would leave as a sliver is taken by them (the two pairs meet).

A short arc that rounds a corner (its deviation from the corner of its tangents within the tolerance, as CAM
output's fillets between lines) is not blended at each end but taken whole into one quintic from the segment
before it to the one after, its deviation measured against the arc as well (``BlendStats.absorbed``): two
transitions of the arc's curvature within its length would cross it slowly, one across it need not.

A move that turns rotary axes passes unchanged, and so do its junctions (the look-ahead stops at them: a
transition would change the move's length and so its rotary rates). A junction is left as it is (and
counted in ``BlendStats.kept``) under G61 / G61.1, G64 P0, or when no transition fits (too short, or no
quintic within the tolerance): the motion must stop there (the cutter's
business). So is a line corner whose clothoid pair would be crossed slower than a stop there
(``cnc.blend.stoptime``, counted in ``BlendStats.stopped``) when ``blend_segments`` is given the limits.

Units: mm, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Iterator

import numpy as np

from cnc.blend.clothoid import Clothoid, shape_ratios
from cnc.blend.polyline import FIT_SHARE, fit_polylines
from cnc.blend.quintic import fit, part, transition
from cnc.blend.stoptime import CornerLimits
from cnc.geometry.base import Blend, Dwell, Stop
from cnc.geometry.frenet import frenet, vector_norm
from cnc.geometry.knots import split_nonsmooth
from cnc.geometry.line import Line
from cnc.geometry.nurbs import Nurbs

DEFAULT_TOLERANCE_MM = 0.01  # G64 without P when the machine config names none
MAX_TRIM = 0.5               # fraction of a line that the corner at its start may take (its end: the rest)
MIN_HALF_MM = 1e-6           # shortest clothoid half (mm): below it the corner is kept (and stopped at)
MEET_TRIM = 0.75            # ... when two corners meet (no line left between them), of the next line
FREE_TRIM = 0.75            # fraction of a line whose start no corner took (a stop, a tangent joint) that the
                            # corner at its end may take: half would leave the next corners of a zig-zag of
                            # equal lines alternately short and long (the pairs meet), and the short ones slow
SLIVER = 0.25               # a line left shorter than this share of it between two corners is taken by them
MIN_REMAINDER_MM = 1e-4     # a line left shorter than this by its corners (but not empty) is trimmed less:
                            # its direction, from its end points, would carry their rounding / its length
COLLINEAR_RAD = 1e-10        # deflections below this are no corner (below the cutter's tangent test, 1e-9)
TOLERANCE_MARGIN = 1.0 - 1e-9    # the pair is sized to this fraction of the tolerance (rounding headroom)
PROGRAM_END = ("M2", "M30")
_ZERO_LENGTH_MM = 1e-9       # lines shorter than this carry no direction (the cutter drops them)
_G2_TANGENT = 1e-9           # unit tangents closer than this are the same direction
_G2_CURVATURE = 1e-9         # curvature vectors closer than this (1/mm, relative to max(1, |k|)) are equal
ABSORB_MAX_SWEEP = 0.5 * math.pi     # an arc turning more than this is never taken into a corner's transition
ABSORB_REACH = 16.0          # ... nor one farther than this many tolerances from the corner of its tangents
ABSORB_CURVATURE = 1.5       # ... nor by a transition whose curvature (sampled) exceeds this many times the arc's
_KAPPA_U = np.linspace(0.0, 1.0, 201)


@dataclass
class BlendStats:
    """Counts of one stream: junctions blended, junctions kept (not curvature-continuous: the motion stops
    there), polyline runs fitted, and the largest deviation of a transition (mm)."""

    blended: int = 0
    kept: int = 0
    fitted: int = 0             # runs of CAM polylines replaced by a fitted spline
    absorbed: int = 0           # short arcs taken whole into the transition across the corner they round
    stopped: int = 0            # line corners stopped at because their pair would be slower than the stop
    max_deviation_mm: float = 0.0


def default_tolerance(machine) -> float:
    """The machine's G64 tolerance without P (mm): ``[motion] blend_tolerance_mm``, else 0.01 mm."""
    return float(getattr(machine.motion, "blend_tolerance_mm", DEFAULT_TOLERANCE_MM))


def corner_tolerance(a: Blend, b: Blend, default: float) -> float:
    """The tolerance (mm) of the corner between a segment under ``a`` and one under ``b``: 0 (no blending)
    unless both are G64; a G64 without P has ``default``; the smaller of the two."""
    if a.mode != "G64" or b.mode != "G64":
        return 0.0
    pa = default if a.p is None else a.p
    pb = default if b.p is None else b.p
    return min(pa, pb)


def corner_half(deflection: float, tolerance: float, max_trim: float) -> float:
    """Half length L (mm) of the symmetric pair of a corner of ``deflection`` (rad) whose deviation is at most
    ``tolerance`` (mm) and whose trim d from the vertex is at most ``max_trim`` (mm); 0 when none fits."""
    if not (tolerance > 0 and max_trim > 0 and COLLINEAR_RAD < deflection < math.pi):
        return 0.0
    d_ratio, dev_ratio = shape_ratios(deflection)
    half = min(TOLERANCE_MARGIN * tolerance / dev_ratio, max_trim / d_ratio)
    if not half >= MIN_HALF_MM:
        return 0.0
    while d_ratio * half > max_trim:          # rounding of the product: never trim past the limit
        half = math.nextafter(half, 0.0)
    return half


def _direction(seg: Line) -> tuple[float, float, float]:
    (x0, y0, z0), (x1, y1, z1) = seg.coords
    n = seg.length
    return ((x1 - x0) / n, (y1 - y0) / n, (z1 - z0) / n)


def _deflection(u1: tuple, u2: tuple) -> float:
    """Angle (rad) between two unit vectors, accurate for small angles (atan2 of |u1 x u2| and u1 . u2)."""
    cx = u1[1] * u2[2] - u1[2] * u2[1]
    cy = u1[2] * u2[0] - u1[0] * u2[2]
    cz = u1[0] * u2[1] - u1[1] * u2[0]
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), u1[0] * u2[0] + u1[1] * u2[1] + u1[2] * u2[2])


def _curvature_continuous(a_end: tuple, b_start: tuple) -> bool:
    """Same unit tangent and the same curvature vector at a junction (to rounding)."""
    (ta, ka), (tb, kb) = a_end, b_start
    if not (np.all(np.isfinite(ta)) and np.all(np.isfinite(tb)) and np.all(np.isfinite(ka))
            and np.all(np.isfinite(kb))):
        return False
    scale = max(1.0, float(np.linalg.norm(ka)), float(np.linalg.norm(kb)))
    return vector_norm(ta - tb) <= _G2_TANGENT and vector_norm(ka - kb) <= _G2_CURVATURE * scale


def _ends(a, b) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """(unit tangent, curvature vector) at the end of ``a`` and at the start of ``b``."""
    (ta, ka, _), (tb, kb, _) = (x[-1] for x in frenet(a, np.array([a.length]))), \
        (x[0] for x in frenet(b, np.array([0.0])))
    return (ta, ka), (tb, kb)


def _fit_tolerance(a, b, tolerance: float) -> float:
    """The tolerance (mm) left for a transition between a and b: a fitted polyline's neighbour gets what its
    fit has not used (it is measured against the fit, already within FIT_SHARE of the tolerance)."""
    if getattr(a, "fitted", False) or getattr(b, "fitted", False):
        return tolerance * (1.0 - FIT_SHARE)
    return tolerance


class _Blender:
    """The stream's state: the last segment (``pending``), not yet emitted, with the part already taken at its
    start by the junction before (``head_trim`` mm; ``head`` its new start point)."""

    def __init__(self, tolerance: float, stats: BlendStats, limits: CornerLimits | None = None) -> None:
        self.tolerance, self.stats, self.limits = tolerance, stats, limits
        self.pending = None
        self.head: tuple[float, float, float] | None = None
        self.head_trim = 0.0                 # mm of the pending segment before ``head``
        self.share = 0.0                     # what the pending segment's next junction may trim (mm)
        self.run = 0.0                       # mm of straight line (one feed) ending at the pending one's end
        self.middle = None                   # a short arc after the pending segment, held for absorption
        self.middle_ends: tuple | None = None    # ``_ends`` of the pending segment and the held arc

    def _emit_pending(self, end: tuple[float, float, float] | None, cut: float = 0.0) -> Iterator:
        """The pending segment from ``head`` to ``end`` (``cut`` mm before its end; its own end if None)."""
        g = self.pending
        self.pending = None
        if type(g) is not Line:
            if g.length - cut - self.head_trim > _ZERO_LENGTH_MM:
                yield part(g, self.head_trim, g.length - cut, None if self.head_trim <= 0 else self.head, end)
            return
        p0 = self.head
        p1 = g.coords[1] if end is None else end
        if p0 == g.coords[0] and end is None:
            yield g
        elif math.dist(p0, p1) > _ZERO_LENGTH_MM:      # what both corners left of it (none: they meet)
            yield Line.of_floats(p0, p1, g.feed, g.rapid, g.blend, g.line)

    def line(self, seg: Line) -> Iterator:
        if not seg.length > _ZERO_LENGTH_MM:
            return
        if self.middle is not None:
            yield from self._across(seg)
            return
        a = self.pending
        if a is None:
            self._take(seg, seg.coords[0])
            return
        if type(a) is not Line:
            yield from self._junction(seg)
            return
        u1, u2 = _direction(a), _direction(seg)
        deflection = _deflection(u1, u2)
        if deflection <= COLLINEAR_RAD:
            run = self.run if (a.feed, a.rapid) == (seg.feed, seg.rapid) else 0.0
            yield from self._emit_pending(None)
            self._take(seg, seg.coords[0])
            self.run += run
            return
        tol = corner_tolerance(a.blend, seg.blend, self.tolerance)
        limit = min(self.share, MAX_TRIM * seg.length)
        half = corner_half(deflection, tol, limit)
        d_ratio = shape_ratios(deflection)[0]
        rem = a.length - self.head_trim - d_ratio * half if half > 0 else 0.0
        meet = half > 0 and self.head_trim > 0 and rem <= _ZERO_LENGTH_MM     # nothing left of the line
        if _ZERO_LENGTH_MM < rem < SLIVER * a.length:     # a sliver of a line left: the corners meet instead
            grown = corner_half(deflection, tol, a.length - self.head_trim)
            meet = self.head_trim > 0 and d_ratio * grown >= (a.length - self.head_trim) * (1.0 - 1e-12) \
                and d_ratio * grown <= MEET_TRIM * seg.length
            if meet:
                half = (a.length - self.head_trim) / d_ratio
            elif rem < MIN_REMAINDER_MM and limit - (MIN_REMAINDER_MM - rem) > 0.5 * limit:
                half = corner_half(deflection, tol, limit - (MIN_REMAINDER_MM - rem))    # a line, not a sliver
        slower = half > 0.0 and self.limits is not None and self.limits.pair_slower(
            deflection, half, d_ratio * half, min(a.feed, seg.feed), self.run, seg.length)
        if half <= 0.0 or slower:              # no pair fits, or stopping is faster: the corner is kept
            if slower:
                self.stats.stopped += 1
            else:
                self.stats.kept += 1
            yield from self._emit_pending(None)
            self._take(seg, seg.coords[0])
            return
        c = Clothoid(a.coords[1], u1, u2, half, feed=min(a.feed, seg.feed), rapid=a.rapid and seg.rapid,
                     blend=seg.blend, line=seg.line)
        if meet:
            c.start = np.array(self.head)        # where the corner before ended (differs by rounding only)
        self.stats.blended += 1
        self.stats.max_deviation_mm = max(self.stats.max_deviation_mm, c.deviation)
        start, end = tuple(c.start.tolist()), tuple(c.end.tolist())
        yield from self._emit_pending(start)
        yield c
        self._take(seg, end, c.trim)

    def _take(self, seg, head: tuple | None, trimmed: float = 0.0) -> None:
        """``seg`` becomes the pending segment, starting at ``head`` (``trimmed`` mm after its start); the
        junction at its end may take the rest of a line whose start was taken, FREE_TRIM of one whose start
        was not, MAX_TRIM of an arc or NURBS."""
        if head is None and type(seg) is Line:
            head = seg.coords[0]
        self.pending, self.head, self.head_trim = seg, head, trimmed
        self.run = seg.length - trimmed if type(seg) is Line else 0.0
        if type(seg) is not Line:
            self.share = MAX_TRIM * seg.length
        else:
            self.share = seg.length - trimmed if trimmed > 0 else FREE_TRIM * seg.length

    def _junction(self, seg, ends: tuple | None = None) -> Iterator:
        """The junction of the pending segment and ``seg`` when one of them is no line: kept if already
        curvature-continuous, else a G2 quintic within the tolerance (``cnc.blend.quintic``), else counted.
        ``ends``: their ``_ends`` when already known."""
        a = self.pending
        (ta, ka), (tb, kb) = _ends(a, seg) if ends is None else ends
        if _curvature_continuous((ta, ka), (tb, kb)):
            yield from self._emit_pending(None)
            self._take(seg, None)
            return
        tol = _fit_tolerance(a, seg, corner_tolerance(a.blend, seg.blend, self.tolerance))
        tangent = vector_norm(ta - tb) <= _G2_TANGENT
        found = fit(a, self.head_trim, seg, tol, self.share, MAX_TRIM * seg.length, tangent) if tol > 0 else None
        if found is None:
            self.stats.kept += 1
            yield from self._emit_pending(None)
            self._take(seg, None)
            return
        d, ctrl, dev = found
        q = transition(ctrl, feed=min(a.feed, seg.feed), rapid=a.rapid and seg.rapid, blend=seg.blend,
                       line=seg.line, tolerance=1e-6, deviation=dev)
        self.stats.blended += 1
        self.stats.max_deviation_mm = max(self.stats.max_deviation_mm, dev)
        yield from self._emit_pending(tuple(q.start.tolist()), d)
        yield q
        self._take(seg, tuple(q.end.tolist()), d)

    def other(self, seg) -> Iterator:
        """An arc or NURBS (or any segment that is no ``Line``)."""
        if not seg.length > _ZERO_LENGTH_MM:
            return
        if self.middle is not None:
            yield from self._across(seg)
            return
        if self.pending is None:
            self._take(seg, None)
            return
        if self._absorbable(seg):
            self.middle = seg
            return
        yield from self._junction(seg)

    def _absorbable(self, arc) -> bool:
        """``arc`` (after the pending segment) may be taken whole into one transition: an arc (or near-circular
        spiral, r its larger radius) under G64 turning by theta < ABSORB_MAX_SWEEP whose distance from the
        corner of its end tangents, r (sec(theta/2) - 1), is within the corner's tolerance, joined to the
        pending segment with a curvature jump."""
        a = self.pending
        if getattr(arc, "kind", None) != "arc" or not self.share > 0:
            return False
        tol = corner_tolerance(a.blend, arc.blend, self.tolerance)
        theta, r = arc.sweep, max(arc.radius, arc.radius_end)
        if not (tol > 0 and 0 < theta < ABSORB_MAX_SWEEP and r * (1.0 / math.cos(0.5 * theta) - 1.0) <= ABSORB_REACH * tol):
            return False
        self.middle_ends = _ends(a, arc)
        return not _curvature_continuous(*self.middle_ends)

    def _across(self, seg) -> Iterator:
        """``seg`` follows a held arc: one G2 quintic from the pending segment to ``seg`` replacing the arc
        whole, within both corners' tolerance; failing that, a transition at each end of the arc."""
        arc, a = self.middle, self.pending
        self.middle = None
        tol = min(corner_tolerance(a.blend, arc.blend, self.tolerance),
                  corner_tolerance(arc.blend, seg.blend, self.tolerance))
        tol = _fit_tolerance(a, seg, tol)
        found = fit(a, self.head_trim, seg, tol, self.share, MAX_TRIM * seg.length, False, middle=arc) \
            if tol > 0 else None
        q = None
        if found is not None:
            d, ctrl, dev = found
            q = transition(ctrl, feed=min(a.feed, arc.feed, seg.feed), rapid=False, blend=seg.blend,
                           line=arc.line, tolerance=1e-6, deviation=dev)
        # a transition whose curvature rises well above the arc's would be crossed slower than the arc
        if q is None or float(q.curvature_at(_KAPPA_U).max()) > ABSORB_CURVATURE / min(arc.radius, arc.radius_end):
            yield from self._junction(arc, self.middle_ends)
            yield from (self.line(seg) if type(seg) is Line else self.other(seg))
            return
        self.stats.blended += 2
        self.stats.absorbed += 1
        self.stats.max_deviation_mm = max(self.stats.max_deviation_mm, dev)
        yield from self._emit_pending(tuple(q.start.tolist()), d)
        yield q
        self._take(seg, tuple(q.end.tolist()), d)

    def flush(self) -> Iterator:
        if self.middle is not None:
            arc, self.middle = self.middle, None
            yield from self._junction(arc, self.middle_ends)
        if self.pending is not None:
            yield from self._emit_pending(None)


def blend_segments(items: Iterable, tolerance_default: float = DEFAULT_TOLERANCE_MM,
                   stats: BlendStats | None = None, warnings: list[str] | None = None,
                   limits: CornerLimits | None = None) -> Iterator:
    """The item stream with its line corners blended (see the module docstring); streaming, one item late.

    ``tolerance_default``: the G64 tolerance without P (mm). ``stats`` (if given) receives the counts; when
    the stream ends, a warning goes to ``warnings`` if corners were kept (the motion stops at each).
    ``limits`` (if given): a line corner whose clothoid pair would be crossed slower than a stop there is
    stopped at instead (``cnc.blend.stoptime``; ``BlendStats.stopped``).
    """
    stats = BlendStats() if stats is None else stats
    b = _Blender(float(tolerance_default), stats, limits)
    for item in fit_polylines(items, float(tolerance_default)):
        if getattr(item, "fitted", False):
            stats.fitted += 1
        if type(item) is Line:
            yield from b.line(item)
        elif getattr(item, "rotary", None) is not None:
            yield from b.flush()                     # a move that turns rotary axes is never blended:
            yield item                               # its junctions are stops (cnc.spans.cut.add_rotary)
        elif isinstance(item, Nurbs):
            for piece in split_nonsmooth(item):      # knots where it is at most C1 are junctions too
                yield from b.other(piece)
        elif isinstance(item, (Dwell, Stop)):
            yield from b.flush()
            if isinstance(item, Stop) and item.code in PROGRAM_END:
                _warn(stats, warnings)               # the cutter reads nothing after the program's end
                warnings = None
            yield item
        else:
            yield from b.other(item)
    yield from b.flush()
    _warn(stats, warnings)


def _warn(stats: BlendStats, warnings: list[str] | None) -> None:
    if warnings is not None and stats.kept:
        warnings.append(f"{stats.kept} corner{'s' if stats.kept != 1 else ''} not blended "
                        f"(G61/G61.1, G64 P0, too short, or at an arc or NURBS): the motion stops there; "
                        f"{stats.blended} blended")
