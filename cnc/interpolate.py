"""Interpolator: committed span profiles -> per-period setpoints (positions and encoder counts).

For every period k the planned path length s_k comes from the span's profile (``Profile.sample``, exact
piecewise cubic at t = k Ts), and the axis positions are the span's geometry evaluated exactly at s_k
(lines and arcs in closed form, NURBS through the arc-length map, 1e-6 mm): the feedrate fluctuation is
that of the profile itself. Counts are ``rint(position * counts_per_mm)`` of these exact positions, never
accumulated rounded increments, so the increments always sum to the final position's counts.

- Row k = 0 is the machine's start position; each span contributes rows k0+1 .. k0+n (its own k = 0 row
  is the previous span's last row). The last row of a span is its end point exactly (geometry evaluated
  at the span length when the profile ends within 1e-9 mm of it; s keeps the profile's own value).
- A dwell holds the position for ceil(seconds / Ts) periods (rounded up: never shorter than programmed).
- Stops M0/M1/M6 bring the motion to rest (v = 0) and the program continues; M2/M30 end it.
- ``du2015``/``naive`` profiles do not travel exactly the span length: s carries the displacement actually
  scheduled (the rounding error shows in s), positions are evaluated at the span's own arc length clipped
  to [0, length], so the residual appears as a jump at the next span's start.

Runs of spans of line pieces (most spans of a CAM polyline: one line, or a few merged) are interpolated
together, up to a chunk of rows at a time (``Interpolator._lines``, with ``cnc.plan.profile.s_many``): the
same floating-point operations as span by span, so the same rows and the same chord error to the bit
(tests/test_fastpaths.py).

Output is a stream of ``SetpointChunk`` s of at most ``CHUNK_ROWS`` rows. Units: mm, s.
"""

from __future__ import annotations

from array import array
from typing import Iterable, Iterator

import numpy as np

from cnc.config import Machine
from cnc.geometry.line import Line
from cnc.lookahead import Planned
from cnc.plan.profile import s_many
from cnc.setpoints import SetpointChunk, SetpointHeader
from cnc.spans import Hold, Span

CHUNK_ROWS = 65536
END_SNAP_MM = 1e-9     # a profile ending this close to the span length ends exactly at the span's end point


def counts_of(position: np.ndarray, counts_per_mm: np.ndarray) -> np.ndarray:
    """Encoder counts (int64) of exact positions (mm): rint(position * counts_per_mm)."""
    return np.rint(position * counts_per_mm).astype(np.int64)


def chord_deviation(a: np.ndarray, b: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Distance (mm) of path points m from the chords a-b (all (n, 3)); the chord error estimate."""
    d = b - a
    w = m - a
    dd = np.einsum("ij,ij->i", d, d)
    t = np.where(dd > 0, np.einsum("ij,ij->i", w, d) / np.where(dd > 0, dd, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    r = w - t[:, None] * d
    return np.sqrt(np.einsum("ij,ij->i", r, r))


def _one_line(s_geo, g, seg_len, s0, piece, p0, p1) -> np.ndarray:
    """Positions (n, 3) mm of rows on spans of one line (span g of each row): ``Span.point`` ->
    ``Line.point``, the piece's arc length on its line, clipped to the line, then the blend."""
    u = np.minimum(np.maximum(np.minimum(np.maximum(s_geo, 0.0), piece[g]) + s0[g], 0.0), seg_len[g])
    t = (u / seg_len[g])[:, None]
    return (1.0 - t) * p0[g] + t * p1[g]


class _Pieces:
    """The line pieces of several spans (``Span.line_pieces``) in flat arrays: ``point(r, s)`` is
    ``spans[r].point(s)`` row by row, the same operations (the piece found by ``searchsorted(cum, s,
    'right') - 1`` on the span's own cumulative lengths, clipped, then p0 + d * local)."""

    def __init__(self, spans: list[Span]) -> None:
        parts = [sp.line_pieces() for sp in spans]
        self.cums = [p[0] for p in parts]
        count = np.array([p[1].size for p in parts], dtype=np.int64)
        self.last = count - 1
        self.first = np.cumsum(count) - count            # each span's first piece in the flat arrays
        self.cum = np.concatenate(self.cums)             # count + 1 entries a span
        self.first_cum = self.first + np.arange(len(parts))
        self.lens = np.concatenate([p[1] for p in parts])
        self.s0 = np.concatenate([p[2] for p in parts])
        self.p0 = np.concatenate([p[3] for p in parts])
        self.d = np.concatenate([p[4] for p in parts])

    def point(self, r: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Positions (n, 3) mm at arc lengths s (mm) of spans r (indices into the spans given)."""
        if not s.size:
            return np.empty((0, 3))
        idx = np.empty(s.size, dtype=np.int64)
        cut = (np.flatnonzero(np.diff(r)) + 1).tolist()  # runs of rows of one span
        for a, b in zip([0] + cut, cut + [s.size]):
            idx[a:b] = np.searchsorted(self.cums[r[a]], s[a:b], side="right")
        idx = np.minimum(np.maximum(idx - 1, 0), self.last[r])
        flat = self.first[r] + idx
        local = np.minimum(np.maximum(s - self.cum[self.first_cum[r] + idx], 0.0), self.lens[flat]) + self.s0[flat]
        return self.p0[flat] + self.d[flat] * local[:, None]


class Interpolator:
    """Turns ``Planned`` profiles and ``Hold`` s into setpoint chunks; keeps the running state.

    After the run: ``span_end`` (period index of each span's end), ``span_length`` (mm),
    ``max_chord_error_mm``, ``periods`` (N), ``final_position`` (mm).
    """

    def __init__(self, machine: Machine, *, chord_error: bool = True, chunk_rows: int = CHUNK_ROWS) -> None:
        if chunk_rows < 1:
            raise ValueError("chunk_rows must be >= 1")
        self.chunk_rows = int(chunk_rows)
        self.period = machine.motion.period_s
        self.cpm = np.asarray(machine.axes.counts_per_mm, dtype=np.float64)
        self.axes = tuple(machine.axes.names)
        self.start = np.asarray(machine.axes.start_mm, dtype=np.float64)
        self.chord = chord_error
        self.k = 0                       # index of the last row produced
        self.s = 0.0                     # planned path length at row k, mm
        self.position = self.start.copy()
        # per-span records, compact (8 bytes a span): the only state that grows with the program
        self.span_end = array("q")            # period index of each span's end row
        self.span_length = array("d")         # mm
        self.span_s_end = array("d")          # s written at each span's end row, mm
        self.max_chord_error_mm = 0.0
        # contour deviation: pieces that leave the programmed path (corner blends) carry ``deviation`` (mm), the
        # largest distance of their points from it, computed for the curve; the worst piece relative to its
        # tolerance (G64 P, else the machine's blend_tolerance_mm) is kept
        self.blend_tolerance = machine.motion.blend_tolerance_mm
        self.contour_deviation_mm, self.contour_tolerance_mm = 0.0, self.blend_tolerance
        self._rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._n = 0
        self._k0 = 0

    @property
    def header(self) -> SetpointHeader:
        return SetpointHeader(self.axes, self.period, tuple(float(c) for c in self.cpm),
                              counts_of(self.start[None, :], self.cpm)[0])

    @property
    def periods(self) -> int:
        return self.k

    # -- buffering ---------------------------------------------------------------------------------------
    def _add(self, k: np.ndarray, s: np.ndarray, pos: np.ndarray) -> Iterator[SetpointChunk]:
        """Buffer rows; emit a chunk whenever ``chunk_rows`` rows are buffered (never more)."""
        while k.size:
            take = min(k.size, self.chunk_rows - self._n)
            self._rows.append((k[:take], s[:take], pos[:take]))
            self._n += take
            k, s, pos = k[take:], s[take:], pos[take:]
            if self._n >= self.chunk_rows:
                yield self._flush()

    def _flush(self) -> SetpointChunk:
        k = np.concatenate([r[0] for r in self._rows])
        s = np.concatenate([r[1] for r in self._rows])
        pos = np.concatenate([r[2] for r in self._rows])
        self._rows, self._n = [], 0
        chunk = SetpointChunk(int(k[0]), k * self.period, s, pos, counts_of(pos, self.cpm))
        return chunk

    # -- items ---------------------------------------------------------------------------------------------
    def _deviation(self, span: Span) -> None:
        """Raise the contour deviation to that of the span's pieces (0 for pieces of the programmed path)."""
        for g in span.segments:
            dev = getattr(g, "deviation", 0.0)
            if dev > 0.0:
                p = getattr(getattr(g, "blend", None), "p", None)
                tol = self.blend_tolerance if p is None else p
                worst = self.contour_deviation_mm - self.contour_tolerance_mm
                if dev - tol > worst or (dev > self.contour_deviation_mm and dev - tol == worst):
                    self.contour_deviation_mm, self.contour_tolerance_mm = float(dev), float(tol)

    def _span(self, span: Span, prof) -> Iterator[SetpointChunk]:
        self._deviation(span)
        n = prof.periods
        length = span.length
        chord = self.chord and not span.straight
        s_prev, p_prev = 0.0, self.position
        s_loc = np.empty(0)
        for b0 in range(1, n + 1, self.chunk_rows):
            kk = np.arange(b0, min(n, b0 + self.chunk_rows - 1) + 1)
            s_loc = prof.s_at(kk)
            s_geo = np.clip(s_loc, 0.0, length)
            if kk[-1] == n and abs(s_loc[-1] - length) <= END_SNAP_MM:
                s_geo[-1] = length          # the span's last setpoint is its end point exactly
            if chord:
                pos = self._chord_error(span, s_prev, p_prev, s_loc, s_geo)
            else:
                pos = span.point(s_geo)
            s_prev, p_prev = float(s_loc[-1]), pos[-1]
            yield from self._add(self.k + kk, self.s + s_loc, pos)
        self.k += n
        if n:
            self.s += float(s_loc[-1])
            self.position = p_prev.copy()
        self.span_end.append(self.k)
        self.span_length.append(length)
        self.span_s_end.append(self.s)

    def _chord_error(self, span: Span, s_prev: float, p_prev: np.ndarray, s_loc: np.ndarray,
                     s_geo: np.ndarray) -> np.ndarray:
        """Setpoints at span arc lengths ``s_geo`` (mm); raises ``max_chord_error_mm`` to the largest deviation
        of the chords from ``p_prev`` (at profile s ``s_prev``) through them, the path point of each chord
        taken at the middle of the profile's s (``s_loc``). On a span of lines only (evaluated elementwise)
        the setpoints and the middle points come from one ``point`` call."""
        sl = np.concatenate([[s_prev], s_loc])
        mid = np.clip(0.5 * (sl[:-1] + sl[1:]), 0.0, span.length)
        if span.lines_only:
            both = span.point(np.concatenate([s_geo, mid]))
            pos, mid_pos = both[:s_geo.size], both[s_geo.size:]
        else:
            pos, mid_pos = span.point(s_geo), span.point(mid)
        pl = np.vstack([p_prev[None, :], pos])
        self._record_chords(pl[:-1], pl[1:], mid_pos)
        return pos

    def _record_chords(self, a: np.ndarray, b: np.ndarray, mid_pos: np.ndarray) -> None:
        """Raise ``max_chord_error_mm`` to the largest deviation of the path points ``mid_pos`` from the
        chords a-b (mm)."""
        dev = chord_deviation(a, b, mid_pos)
        if dev.size:
            self.max_chord_error_mm = max(self.max_chord_error_mm, float(dev.max()))

    def _hold(self, hold: Hold) -> Iterator[SetpointChunk]:
        n = hold.periods
        for b0 in range(1, n + 1, self.chunk_rows):
            kk = np.arange(b0, min(n, b0 + self.chunk_rows - 1) + 1)
            yield from self._add(self.k + kk, np.full(kk.size, self.s),
                                 np.broadcast_to(self.position, (kk.size, 3)).copy())
        self.k += n

    def _batchable(self, item: Planned) -> bool:
        """A span of line pieces on a grid profile of at most ``chunk_rows`` periods (``_lines``): one
        non-empty ``Line``, or several line pieces (``Span.lines_only``)."""
        sp, prof = item.span, item.profile
        if not prof.grid or prof.periods > self.chunk_rows:
            return False
        if len(sp.segments) == 1:
            return type(sp.segments[0]) is Line and sp.segments[0].length > 0.0
        return sp.lines_only

    def _lines(self, batch: list[Planned]) -> Iterator[SetpointChunk]:
        """``_span`` for a run of spans of line pieces at once: the same rows, to the bit (``s_many`` is
        ``s_at``; positions are ``Line.point`` / ``Span.point`` of the same clipped arc lengths, operation
        for operation; the chord error of the spans of several pieces as ``_chord_error`` takes it)."""
        spans = [it.span for it in batch]
        g, k, s_loc = s_many([it.profile for it in batch])
        m = len(batch)
        periods = np.bincount(g, minlength=m)
        span_len = np.array([sp.length for sp in spans])
        # the running state, span by span as _span keeps it: k and s after each span (s sequentially summed,
        # as cumsum does, from each span's last s_loc; a span of no periods adds nothing)
        row_end = np.cumsum(periods)
        k_base, k_end = self.k + (row_end - periods), self.k + row_end
        last = s_loc[np.maximum(row_end - 1, 0)] if s_loc.size else np.zeros(m)
        s_run = np.cumsum(np.concatenate(([self.s], np.where(periods > 0, last, 0.0))))
        s_base = s_run[:-1]
        self.k, self.s = int(k_end[-1]), float(s_run[-1])
        several = [i for i, sp in enumerate(spans) if len(sp.segments) > 1]
        one = [i for i, sp in enumerate(spans) if len(sp.segments) == 1] if several else range(m)
        seg_len, s0, piece = np.ones(m), np.zeros(m), np.zeros(m)
        p0, p1 = np.zeros((m, 3)), np.zeros((m, 3))
        if len(one):
            ends = np.array([spans[i].segments[0].coords for i in one], dtype=np.float64).reshape(-1, 2, 3)
            seg_len[one] = [spans[i].segments[0].length for i in one]
            s0[one] = [spans[i].s0[0] for i in one]
            piece[one] = [spans[i].lens[0] for i in one]
            p0[one], p1[one] = ends[:, 0], ends[:, 1]
        s_geo = np.clip(s_loc, 0.0, span_len[g])
        snap = (k == periods[g]) & (np.abs(s_loc - span_len[g]) <= END_SNAP_MM)
        s_geo[snap] = span_len[g[snap]]          # a span's last setpoint is its end point exactly
        if not several:
            pos = _one_line(s_geo, g, seg_len, s0, piece, p0, p1)
        else:
            pos = np.empty((g.size, 3))
            table = _Pieces([spans[i] for i in several])
            row_of = np.full(m, -1, dtype=np.int64)
            row_of[several] = np.arange(len(several))
            r = row_of[g]
            single_rows, many = np.flatnonzero(r < 0), np.flatnonzero(r >= 0)
            if single_rows.size:
                pos[single_rows] = _one_line(s_geo[single_rows], g[single_rows], seg_len, s0, piece, p0, p1)
            rm, gm = r[many], g[many]
            pos[many] = table.point(rm, s_geo[many])
            if self.chord:
                self._batch_chord_error(pos, s_loc, k, many, rm, span_len[gm], table)
        if pos.shape[0]:
            self.position = pos[-1].copy()
        yield from self._add(k_base[g] + k, s_base[g] + s_loc, pos)
        self.span_end.extend(k_end.tolist())   # after the rows, as _span records them
        self.span_length.extend(span_len.tolist())
        self.span_s_end.extend(s_run[1:].tolist())

    def _batch_chord_error(self, pos: np.ndarray, s_loc: np.ndarray, k: np.ndarray, rows: np.ndarray,
                           pieces_row: np.ndarray, length: np.ndarray, table: "_Pieces") -> None:
        """``_chord_error`` of the batch rows ``rows`` (of spans of several pieces, their rows in ``table``):
        each chord runs from the row before (the previous span's last row, or the position before the
        batch) and its path point is taken at the middle of the profile's s (from 0 at a span's start)."""
        before = np.where(k[rows] == 1, 0.0, s_loc[rows - 1])
        mid = np.clip(0.5 * (before + s_loc[rows]), 0.0, length)
        mid_pos = table.point(pieces_row, mid)
        pl = np.vstack([self.position[None, :], pos])
        self._record_chords(pl[rows], pl[rows + 1], mid_pos)

    def run(self, planned: Iterable[Planned | Hold]) -> Iterator[SetpointChunk]:
        """Setpoint chunks for rows k = 0..N (row 0: the start position). Runs of spans of line pieces
        are interpolated together (``_lines``), at most ``chunk_rows`` periods at a time."""
        yield from self._add(np.array([0]), np.array([0.0]), self.start[None, :].copy())
        batch: list[Planned] = []
        rows = 0
        for item in planned:
            if type(item) is not Hold and self._batchable(item):
                if rows + item.profile.periods > self.chunk_rows:
                    yield from self._lines(batch)
                    batch, rows = [], 0
                batch.append(item)
                rows += item.profile.periods
                continue
            if batch:
                yield from self._lines(batch)
                batch, rows = [], 0
            if isinstance(item, Hold):
                yield from self._hold(item)
            else:
                yield from self._span(item.span, item.profile)
        if batch:
            yield from self._lines(batch)
        if self._n:
            yield self._flush()

    @property
    def final_position(self) -> np.ndarray:
        return self.position.copy()


def interpolate(planned: Iterable[Planned | Hold], machine: Machine) -> Iterator[SetpointChunk]:
    """Setpoint chunks for committed profiles (see ``Interpolator``)."""
    return Interpolator(machine).run(planned)
