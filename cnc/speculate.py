"""Speculative look-ahead: plan later stretches of a program ahead of the real look-ahead, so that it finds
its scheduler results computed.

When ``cnc post`` plans in a second process (``cnc.lookahead_process``) the parent, which interpolates, waits
for the child's plan about 40 % of the time. In that time a ``Speculator`` plans the program's last
stretches (but for the last few spans, ``leave``: cnc.lookahead_process.LEAVE), from the end backwards,
each with a look-ahead of its own started at a break point with a low limit at that limit (the velocity
the real plan most likely passes it with), and sends every scheduler result it computes to the child,
which ``learn`` s them (``Lookahead.learn``).

Nothing of the plan depends on it. A scheduler result is a pure function of its key (span length,
v_start, v_end, v_max; the machine and the method are the child's), so a result taken from the parent is
the one the child would compute; a guess that was wrong (another start velocity, another window) only
leaves results nobody asks for. Measured on lcnc_tp_LHchips4_edgecam.ngc: a stretch started at the
lowest limit near 75 % of the program gave all 2,194 of its profiles equal to the real plan's, and 97 %
of the scheduler time the real plan spends there.
"""

from __future__ import annotations

from typing import Callable, Sequence

from cnc.config import Machine
from cnc.lookahead import Lookahead, PlanError, break_limit
from cnc.spans import Hold, Span

STRETCH = 256        # spans per speculative stretch, at most ...
MIN_STRETCH = 96     # ... and at least (shorter as the real look-ahead comes closer)
SEARCH = 32          # the stretch starts at the lowest break limit among this many spans before its target
LEAD = 2             # ... and only while the real look-ahead is at least LEAD stretches before that start


class Speculator:
    """Plans stretches of ``spans`` (a whole program, cut) from the end backwards, one window per ``step``,
    passing each batch of new scheduler results to ``send``. ``leave``: the program's last this many spans
    are not planned ahead (the real look-ahead plans them while the interpolator takes in the stretches
    planned ahead, which it gets all at once)."""

    def __init__(self, spans: Sequence[Span | Hold], machine: Machine, method: str,
                 send: Callable[[list], None], leave: int = 0) -> None:
        self.spans, self.send = spans, send
        self.lookahead = Lookahead(machine, method)
        self.lookahead.fresh = []
        self.top = max(len(spans) - max(int(leave), 0), 0)   # the last ``leave`` spans are left to the child
        self.end = self.top            # the next stretch ends here (it runs on past it by ``_overlap``)
        self._run = None               # the current stretch's plan (a generator of committed items)
        self._at = 0                   # index of the span the current stretch has planned up to
        self.stretches = 0             # statistics: stretches started

    def step(self, frontier: int) -> bool:
        """Plan a little more (at most one window). ``frontier``: index of the last span the real look-ahead
        has committed. False when there is nothing left worth planning."""
        if self._run is None:
            start = self._start(frontier)
            if start is None:
                return False
            k, v0 = start
            stop = self._overlap(self.end)
            self._run = self.lookahead.run(self.spans[k:stop], start_velocity=v0)
            self.end = self._at = k
            self.stretches += 1
        elif frontier >= self._at:                 # the real look-ahead has caught up: it is faster
            self._run = None
            return False
        try:
            if next(self._run, None) is None:
                self._run = None
            self._at += 1
        except PlanError:                          # a start velocity guessed wrong: drop the stretch
            self._run = None
        fresh = self.lookahead.fresh
        if fresh:
            self.send(fresh)
            self.lookahead.fresh = []
        return True

    def _start(self, frontier: int) -> tuple[int, float] | None:
        """(index, start velocity) of the next stretch: the break point with the lowest limit among the
        SEARCH spans before end - size (a point after a Hold starts at rest), or None when the real
        look-ahead is less than LEAD stretches from there."""
        size = max(MIN_STRETCH, min(STRETCH, (self.end - frontier) // (LEAD + 2)))
        target = self.end - size
        if target - frontier < LEAD * size:
            return None
        best = None
        for i in range(target, max(target - SEARCH, 1), -1):
            a, b = self.spans[i - 1], self.spans[i]
            if isinstance(b, Hold):
                continue
            v = 0.0 if isinstance(a, Hold) else break_limit(a, b)
            if best is None or v < best[1]:
                best = (i, v)
            if v == 0.0:
                break
        return best

    def _overlap(self, end: int) -> int:
        """End of a stretch that should plan spans[.. end] as the real look-ahead does: it runs on past end by
        the look-ahead's keep distance (whose window ends there in a stop), or to a Hold."""
        length, keep, i = 0.0, self.lookahead.keep, end
        while i < len(self.spans) and length < keep and not isinstance(self.spans[i], Hold):
            length += self.spans[i].length
            i += 1
        return i
