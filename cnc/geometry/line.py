"""Straight segment (G0 / G1): exact linear interpolation between two machine points (mm)."""

from __future__ import annotations

import math
from itertools import chain

import numpy as np

from cnc.geometry.arclength import clip_lengths
from cnc.geometry.base import Blend

_G64 = Blend()


def as_coords(p, name: str) -> tuple[float, float, float]:
    """A machine point (mm) as three finite floats; ValueError otherwise."""
    if (type(p) is list or type(p) is tuple) and len(p) == 3 and type(p[0]) is float \
            and type(p[1]) is float and type(p[2]) is float:     # fast path: lists or tuples of floats
        if math.isfinite(p[0] + p[1] + p[2]):
            return (p[0], p[1], p[2])
    return tuple(as_point(p, name).tolist())


def as_point(p, name: str) -> np.ndarray:
    """A (3,) float64 copy of a machine point (mm); ValueError if not three finite numbers."""
    try:
        a = np.array(p, dtype=np.float64)
    except (TypeError, ValueError):
        a = np.empty(0)
    if a.shape != (3,) or not math.isfinite(a[0] + a[1] + a[2]):
        raise ValueError(f"{name} must be three finite coordinates (X, Y, Z in mm), got {p!r}")
    return a


class Line:
    """Straight move from ``start`` to ``end`` (mm) at ``feed`` (mm/s); a zero-length line is allowed."""

    kind = "line"
    rotary = None            # no rotary axis moves (cnc.geometry.rotary.RotaryLine carries a Turn)
    __slots__ = ("_p0", "_p1", "_start", "_end", "feed", "rapid", "blend", "line", "_length")

    def __init__(self, start, end, *, feed: float, rapid: bool = False, blend: Blend = _G64,
                 line: int = 0) -> None:
        # the end points are kept as float tuples (a 3-tuple of finite Python floats as it is, anything else
        # validated and copied by ``as_coords``); their numpy arrays are made on first use
        if not (type(start) is tuple and len(start) == 3 and type(start[0]) is float and type(start[1]) is float
                and type(start[2]) is float and math.isfinite(start[0] + start[1] + start[2])):
            start = as_coords(start, "line start")
        if not (type(end) is tuple and len(end) == 3 and type(end[0]) is float and type(end[1]) is float
                and type(end[2]) is float and math.isfinite(end[0] + end[1] + end[2])):
            end = as_coords(end, "line end")
        self._p0 = start
        self._p1 = end
        self._start = self._end = None
        self.feed = feed if type(feed) is float else float(feed)
        self.rapid = rapid if rapid is False or rapid is True else bool(rapid)
        self.blend = blend
        self.line = line if type(line) is int else int(line)
        self._length = math.dist(start, end)

    @classmethod
    def of_floats(cls, p0: tuple[float, float, float], p1: tuple[float, float, float], feed: float,
                  rapid: bool, blend: Blend, line: int) -> Line:
        """``Line(p0, p1, feed=feed, rapid=rapid, blend=blend, line=line)`` with positional arguments."""
        return cls(p0, p1, feed=feed, rapid=rapid, blend=blend, line=line)

    @property
    def start(self) -> np.ndarray:
        """Start point (3,), mm."""
        if self._start is None:
            self._start = np.array(self._p0)
        return self._start

    @property
    def end(self) -> np.ndarray:
        """End point (3,), mm: exactly the programmed one."""
        if self._end is None:
            self._end = np.array(self._p1)
        return self._end

    @property
    def length(self) -> float:
        """Segment length, mm."""
        return self._length

    @property
    def coords(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """(start, end) as 3-tuples of floats, mm: the same values as ``start``/``end``, no arrays built."""
        return self._p0, self._p1

    def point(self, s: np.ndarray | float) -> np.ndarray:
        """Positions (n, 3) mm at arc lengths ``s`` (mm); point(0) is start and point(length) is end exactly."""
        return line_points(self.start, self.end, self._length, np.asarray(s, dtype=np.float64).reshape(-1))

    def tangent(self, s: np.ndarray | float) -> np.ndarray:
        """Unit tangents (n, 3); zeros for a zero-length line."""
        n = clip_lengths(s, self._length).size
        unit = (self.end - self.start) / self._length if self._length > 0 else np.zeros(3)
        return np.broadcast_to(unit, (n, 3)).copy()

    def curvature(self, s: np.ndarray | float) -> np.ndarray:
        """Curvature (n,) 1/mm: zero."""
        return np.zeros(clip_lengths(s, self._length).size)

    def frenet(self, s: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(r', r'', r''') (n, 3) at arc lengths ``s``: the unit direction, zeros (cnc.geometry.frenet)."""
        n = np.atleast_1d(s).size
        return self.tangent(np.zeros(n)), np.zeros((n, 3)), np.zeros((n, 3))

    def curvature_maxima(self) -> np.ndarray:
        """No interior curvature maxima on a line: empty array."""
        return np.empty(0)

    def __repr__(self) -> str:
        return (f"Line({self.start.tolist()} -> {self.end.tolist()}, length={self._length:.6g} mm, "
                f"feed={self.feed:g} mm/s{', rapid' if self.rapid else ''}, line={self.line})")


def line_points(start: np.ndarray, end: np.ndarray, length: np.ndarray | float, u: np.ndarray) -> np.ndarray:
    """Points (n, 3) mm at arc lengths ``u`` (n,) mm on lines from ``start`` to ``end`` ((n, 3) or (3,)) of
    ``length`` ((n,) or a scalar, mm): u clipped to [0, length], then (1 - t) start + t end with
    t = u / length, so u = 0 gives the start and u = length the end exactly; a zero-length line gives its
    start. ``Line.point`` for one line, and the interpolator's evaluation of many lines at once."""
    u = np.minimum(np.maximum(u, 0.0), length)
    t = np.divide(u, length, out=np.zeros_like(u), where=np.asarray(length) > 0)[:, None]
    return (1.0 - t) * start + t * end


def line_arrays(lines: list[Line]) -> tuple[np.ndarray, np.ndarray]:
    """(end points (n, 2, 3), lengths (n,)) of a list of Lines, mm: their ``coords`` and ``length`` as two
    arrays, read in one pass without making any per-line array."""
    n = len(lines)
    ends = np.fromiter(chain.from_iterable(g._p0 + g._p1 for g in lines), dtype=np.float64, count=6 * n)
    return ends.reshape(n, 2, 3), np.fromiter((g._length for g in lines), dtype=np.float64, count=n)
