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

One evaluation path: consecutive spans are interpolated together, up to ``chunk_rows`` rows at a time (a
longer span in windows of its periods). The rows' s come from their profiles at once
(``cnc.plan.profile.s_grid``), their positions from the spans' pieces read through the span's public
arrays (``segments``, ``s0``, ``lens``, ``cum``), one vectorized call per piece type: every line piece
at once (``cnc.geometry.line.line_points``, the formula of ``Line.point``), every clothoid corner at once
(``cnc.blend.clothoid.ClothoidTable``, the formula of ``Clothoid.point``), each other segment (arc, NURBS,
quintic) with its own ``point`` on all its rows. The chord error's path points (the middle of each
period's s) are evaluated in the same call as the setpoints.

Output is a stream of ``SetpointChunk`` s of at most ``CHUNK_ROWS`` rows. Units: mm, s.
"""

from __future__ import annotations

from array import array
from typing import Iterable, Iterator

import numpy as np

from cnc.blend.clothoid import Clothoid, ClothoidTable
from cnc.config import Machine, extra_of
from cnc.geometry.line import Line, line_arrays, line_points
from cnc.geometry.rotary import EXTRA, turn_angles
from cnc.lookahead import Planned
from cnc.plan.profile import Profile, s_grid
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


class Pieces:
    """The pieces of several spans (their ``segments``, ``s0``, ``lens`` and ``cum``) in flat arrays, and
    their points: ``point(g, s)`` evaluates ``spans[g[i]]`` at span arc length ``s[i]`` (mm) row by row,
    per piece type in one vectorized call: every line piece of every span at once (``line_points``),
    every clothoid at once (``ClothoidTable``), each other segment (arc, NURBS, quintic) with its own
    ``point`` on all its rows."""

    def __init__(self, spans: list[Span], angles: np.ndarray | None = None) -> None:
        count = np.array([len(sp.segments) for sp in spans], dtype=np.int64)
        self.first = np.cumsum(count) - count            # each span's first piece in the flat arrays
        self.segments = [seg for sp in spans for seg in sp.segments]
        if len(spans) == 1:
            sp = spans[0]
            self.s0, self.lens, self.cum = sp.s0, sp.lens, sp.cum[:-1]
        else:
            self.s0 = np.concatenate([sp.s0 for sp in spans])
            self.lens = np.concatenate([sp.lens for sp in spans])
            self.cum = np.concatenate([sp.cum[:-1] for sp in spans])   # span arc length at each piece's start
        self.is_line = np.fromiter((type(seg) is Line for seg in self.segments), dtype=bool,
                                   count=len(self.segments))
        lines = [seg for seg, yes in zip(self.segments, self.is_line.tolist()) if yes]
        ends, self.line_len = line_arrays(lines) if lines else (np.zeros((0, 2, 3)), np.zeros(0))
        self.line_start, self.line_end = ends[:, 0], ends[:, 1]
        self.line_of = np.cumsum(self.is_line) - 1       # a line piece's row in the line arrays
        is_clothoid = [type(seg) is Clothoid for seg in self.segments]
        if any(is_clothoid):                             # a piece's row in the clothoid table, else -1
            self.clothoid_of = np.where(is_clothoid, np.cumsum(is_clothoid) - 1, -1)
            self.clothoids = ClothoidTable([seg for seg, yes in zip(self.segments, is_clothoid) if yes])
        else:
            self.clothoid_of, self.clothoids = None, None
        # (span, span arc length at the piece's start) of every piece, ordered as complex numbers are
        # (lexicographically), when some span has several pieces: one searchsorted finds every row's piece
        self.keys = np.repeat(np.arange(len(spans)), count) + 1j * self.cum if np.any(count > 1) else None
        if angles is not None:
            self._turns(angles)

    def _turns(self, angles: np.ndarray) -> None:
        """Each piece's A, B, C (deg), U, V, W (mm) at its segment's start and end and the segment's path
        length: its ``rotary`` turn, else the positions the last turn before it left (``angles``: those
        before the first); ``angles_end``: the positions after the last piece."""
        m = len(self.segments)
        self.turn_start, self.turn_end, self.turn_len = np.empty((m, 6)), np.empty((m, 6)), np.zeros(m)
        cur = tuple(angles.tolist())
        for i, seg in enumerate(self.segments):
            turn = getattr(seg, "rotary", None)
            if turn is None:
                self.turn_start[i] = self.turn_end[i] = cur
            else:
                self.turn_start[i], self.turn_end[i], self.turn_len[i] = turn.start, turn.end, seg.length
                cur = turn.end
        self.angles_end = np.array(cur, dtype=np.float64)

    def _locate(self, g: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(piece index, arc length on its segment) of span arc lengths s (mm, in [0, length]) of spans g:
        s is on the last piece of its span that starts at or before it (as ``Span`` locates it), clipped
        to the piece."""
        if self.keys is None:
            flat = self.first[g]
        else:                                            # the last piece of span g starting at or before s
            flat = np.searchsorted(self.keys, g + 1j * s, side="right") - 1
        return flat, np.minimum(np.maximum(s - self.cum[flat], 0.0), self.lens[flat]) + self.s0[flat]

    def angles(self, g: np.ndarray, s: np.ndarray) -> np.ndarray:
        """A, B, C, U, V, W (n, 6) deg and mm at span path lengths s of spans g (``cnc.geometry.rotary.turn_angles``; the
        pieces were given the angles before them)."""
        flat, u = self._locate(g, s)
        return turn_angles(self.turn_start[flat], self.turn_end[flat], self.turn_len[flat], u)

    def point(self, g: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Positions (n, 3) mm at span arc lengths s (mm, in [0, length]) of spans g (indices into the spans
        given), on the pieces ``_locate`` finds."""
        flat, u = self._locate(g, s)
        line = self.is_line[flat]
        if line.all():
            r = self.line_of[flat]
            return line_points(self.line_start[r], self.line_end[r], self.line_len[r], u)
        out = np.empty((s.size, 3))
        if line.any():
            r = self.line_of[flat[line]]
            out[line] = line_points(self.line_start[r], self.line_end[r], self.line_len[r], u[line])
        rest = ~line
        if self.clothoids is not None:
            row = self.clothoid_of[flat]
            on = row >= 0
            if on.any():
                out[on] = self.clothoids.point(row[on], u[on])
                rest &= ~on
        other = np.flatnonzero(rest)
        if other.size == 0:
            return out
        step = np.diff(flat[other])
        if np.any(step < 0):                             # rows not in path order: group them by piece
            other = other[np.argsort(flat[other], kind="stable")]
            step = np.diff(flat[other])
        cut = (np.flatnonzero(step) + 1).tolist()
        for a, b in zip([0] + cut, cut + [other.size]):
            rows = other[a:b]
            out[rows] = self.segments[int(flat[rows[0]])].point(u[rows])
        return out


def s_rows(profiles: list[Profile], g: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Path lengths s (mm) of rows (profile g[i] at period k[i]; rows of one profile consecutive): the grid
    profiles together (``s_grid``), the others (``naive``, off the grid) each with ``s_at``."""
    grid = np.fromiter((p.grid for p in profiles), dtype=bool, count=len(profiles))
    if grid.all():
        return s_grid(profiles, g, k)
    s = np.empty(g.size)
    on = grid[g]
    if on.any():
        s[on] = s_grid(profiles, g[on], k[on])
    for i in np.flatnonzero(~grid).tolist():
        a, b = np.searchsorted(g, (i, i + 1))
        s[a:b] = profiles[i].s_at(k[a:b])
    return s


class Interpolator:
    """Turns ``Planned`` profiles and ``Hold`` s into setpoint chunks; keeps the running state.

    After the run: ``span_end`` (period index of each span's end), ``span_length`` (mm),
    ``max_chord_error_mm``, ``periods`` (N), ``final_position`` (mm).
    """

    def __init__(self, machine: Machine, *, chord_error: bool = True, chunk_rows: int = CHUNK_ROWS,
                 rotary: tuple[str, ...] = ()) -> None:
        if chunk_rows < 1:
            raise ValueError("chunk_rows must be >= 1")
        self.chunk_rows = int(chunk_rows)
        self.period = machine.motion.period_s
        # the extra axes of ``rotary`` (A, B, C, U, V, W order) are columns after X, Y, Z: degrees or mm, counts
        # per degree or mm
        self.rotary = tuple(a for a in EXTRA if a in rotary)
        self.rot_cols = [EXTRA.index(a) for a in self.rotary]
        self.angles = np.array(extra_of(machine, "start"), dtype=np.float64)   # A..W after the last row
        counts = extra_of(machine, "counts", 1.0)
        self.cpm = np.asarray(tuple(machine.axes.counts_per_mm) + tuple(counts[i] for i in self.rot_cols),
                              dtype=np.float64)
        self.axes = tuple(machine.axes.names) + self.rotary
        self.start = np.asarray(tuple(machine.axes.start_mm) + tuple(self.angles[self.rot_cols].tolist()),
                                dtype=np.float64)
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
        self._span_k, self._span_s = 0, 0.0   # k and s at the start of the span being interpolated
        self._s_last = 0.0                    # its profile's s (from the span's start) at row k, mm
        self._rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._n = 0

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
        return SetpointChunk(int(k[0]), k * self.period, s, pos, counts_of(pos, self.cpm))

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

    def _hold(self, hold: Hold) -> Iterator[SetpointChunk]:
        n = hold.periods
        for b0 in range(1, n + 1, self.chunk_rows):
            kk = np.arange(b0, min(n, b0 + self.chunk_rows - 1) + 1)
            yield from self._add(self.k + kk, np.full(kk.size, self.s),
                                 np.broadcast_to(self.position, (kk.size, self.position.size)).copy())
        self.k += n

    def _spans(self, planned: list[Planned]) -> Iterator[SetpointChunk]:
        """The rows of consecutive spans, at most ``chunk_rows`` of them evaluated at once: windows
        (span, first period, last period), a span longer than that in several."""
        windows: list[tuple[Planned, int, int]] = []
        rows = 0
        for item in planned:
            if not item.span.lines_only:
                self._deviation(item.span)
            n, k = item.profile.periods, 1
            if n == 0:
                windows.append((item, 1, 0))
            while k <= n:
                take = min(n - k + 1, self.chunk_rows - rows)
                windows.append((item, k, k + take - 1))
                rows, k = rows + take, k + take
                if rows == self.chunk_rows:
                    yield from self._windows(windows)
                    windows, rows = [], 0
        if windows:
            yield from self._windows(windows)

    def _windows(self, windows: list[tuple[Planned, int, int]]) -> Iterator[SetpointChunk]:
        """The rows of the windows: s from the profiles, positions from the spans' pieces, the chord error
        of the spans that are no single line; then the running state and the per-span records."""
        k_lo = np.fromiter((x[1] for x in windows), dtype=np.int64, count=len(windows))
        size = np.fromiter((x[2] - x[1] + 1 for x in windows), dtype=np.int64, count=len(windows))
        g = np.repeat(np.arange(len(windows)), size)
        first = np.cumsum(size) - size                   # each window's first row
        k = np.arange(g.size) - np.repeat(first - k_lo, size)
        profiles = [x[0].profile for x in windows]
        spans = [x[0].span for x in windows]
        s_loc = s_rows(profiles, g, k)
        length = np.fromiter((sp.length for sp in spans), dtype=np.float64, count=len(spans))
        periods = np.fromiter((p.periods for p in profiles), dtype=np.int64, count=len(profiles))
        s_geo = np.clip(s_loc, 0.0, length[g])
        snap = (k == periods[g]) & (np.abs(s_loc - length[g]) <= END_SNAP_MM)
        s_geo[snap] = length[g[snap]]                    # a span's last setpoint is its end point exactly
        pieces = Pieces(spans, self.angles if self.rot_cols else None)
        chord = self._chord_rows(spans, g, k, s_loc, length) if self.chord else None
        if chord is None:
            xyz = pieces.point(g, s_geo)
        else:                                            # the setpoints and the chords' middles at once
            xyz = pieces.point(np.concatenate([g, chord[1]]), np.concatenate([s_geo, chord[2]]))
            xyz, middle = xyz[:g.size], xyz[g.size:]
            self._chord_error(chord[0], xyz, middle)
        pos = xyz
        if self.rot_cols:
            pos = np.concatenate([xyz, pieces.angles(g, s_geo)[:, self.rot_cols]], axis=1)
            self.angles = pieces.angles_end
        k_base, s_base = self._advance(windows, s_loc, first + size - 1)
        if pos.shape[0]:
            self.position = pos[-1].copy()
            self._s_last = float(s_loc[-1])
        yield from self._add(k_base[g] + k, s_base[g] + s_loc, pos)

    def _advance(self, windows: list[tuple[Planned, int, int]], s_loc: np.ndarray,
                 last: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(k, s) at the start of each window's span; the running state moved past each span that ends in
        these windows (k and s summed span by span), and its records appended."""
        s_last = s_loc.take(np.maximum(last, 0)).tolist() if s_loc.size else [0.0] * len(windows)
        k_base, s_base = [], []
        for (item, lo, hi), sl in zip(windows, s_last):
            if lo == 1:                                  # a span starts: its rows count from here
                self._span_k, self._span_s = self.k, self.s
            k_base.append(self._span_k)
            s_base.append(self._span_s)
            if hi == item.profile.periods:               # ... and ends
                self.k = self._span_k + hi
                if hi:
                    self.s = self._span_s + sl
                self.span_end.append(self.k)
                self.span_length.append(item.span.length)
                self.span_s_end.append(self.s)
        return np.array(k_base, dtype=np.int64), np.array(s_base, dtype=np.float64)

    def _chord_rows(self, spans: list[Span], g: np.ndarray, k: np.ndarray, s_loc: np.ndarray,
                    length: np.ndarray) -> tuple[np.ndarray | slice, np.ndarray, np.ndarray] | None:
        """(rows, their spans, the profile's s at the middle of each row's period) of the rows on spans that
        are no single line (s from 0 at a span's start; the first period of a span starts at s = 0), None
        when there are none."""
        curved = np.fromiter((not sp.straight for sp in spans), dtype=bool, count=len(spans))
        if not curved.any():
            return None
        s_before = np.empty_like(s_loc)                  # the profile's s a period before
        s_before[0], s_before[1:] = self._s_last, s_loc[:-1]
        rows = slice(None) if curved.all() else np.flatnonzero(curved[g])
        gr = g[rows]
        before = np.where(k[rows] == 1, 0.0, s_before[rows])
        return rows, gr, np.clip(0.5 * (before + s_loc[rows]), 0.0, length[gr])

    def _chord_error(self, rows: np.ndarray | slice, pos: np.ndarray, middle: np.ndarray) -> None:
        """Raise ``max_chord_error_mm`` to the largest deviation of the chords between consecutive setpoints
        ``pos`` (the chord of the first row starts at the setpoint before it) of ``rows`` from the path
        points ``middle`` at the middle of their periods' s."""
        p_before = np.empty_like(pos)
        p_before[0], p_before[1:] = self.position[:3], pos[:-1]
        dev = chord_deviation(p_before[rows], pos[rows], middle)
        if dev.size:
            self.max_chord_error_mm = max(self.max_chord_error_mm, float(dev.max()))

    def run(self, planned: Iterable[Planned | Hold]) -> Iterator[SetpointChunk]:
        """Setpoint chunks for rows k = 0..N (row 0: the start position). Consecutive spans are evaluated
        together, up to ``chunk_rows`` rows at a time."""
        yield from self._add(np.array([0]), np.array([0.0]), self.start[None, :].copy())
        batch: list[Planned] = []
        rows = 0
        for item in planned:
            if isinstance(item, Hold):
                yield from self._spans(batch)
                batch, rows = [], 0
                yield from self._hold(item)
                continue
            batch.append(item)
            rows += item.profile.periods
            if rows >= self.chunk_rows:
                yield from self._spans(batch)
                batch, rows = [], 0
        yield from self._spans(batch)
        if self._n:
            yield self._flush()

    @property
    def final_position(self) -> np.ndarray:
        return self.position.copy()


def interpolate(planned: Iterable[Planned | Hold], machine: Machine) -> Iterator[SetpointChunk]:
    """Setpoint chunks for committed profiles (see ``Interpolator``)."""
    return Interpolator(machine).run(planned)
