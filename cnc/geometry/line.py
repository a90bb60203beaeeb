"""Straight segment (G0 / G1): exact linear interpolation between two machine points (mm)."""

from __future__ import annotations

import math

import numpy as np

from cnc.geometry.arclength import clip_lengths
from cnc.geometry.base import Blend


def as_point(p, name: str) -> np.ndarray:
    """A (3,) float64 copy of a machine point (mm); ValueError if not three finite numbers."""
    if type(p) is list and len(p) == 3:       # fast path: the interpreter passes lists of floats
        try:
            x, y, z = float(p[0]), float(p[1]), float(p[2])
        except (TypeError, ValueError):
            x = y = z = math.nan
        if math.isfinite(x + y + z):
            return np.array((x, y, z))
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
    __slots__ = ("start", "end", "feed", "rapid", "blend", "line", "_length")

    def __init__(self, start, end, *, feed: float, rapid: bool = False, blend: Blend = Blend(),
                 line: int = 0) -> None:
        self.start = as_point(start, "line start")
        self.end = as_point(end, "line end")
        self.feed = float(feed)
        self.rapid = bool(rapid)
        self.blend = blend
        self.line = int(line)
        self._length = math.dist(self.start.tolist(), self.end.tolist())

    @property
    def length(self) -> float:
        """Segment length, mm."""
        return self._length

    def point(self, s: np.ndarray | float) -> np.ndarray:
        """Positions (n, 3) mm at arc lengths ``s`` (mm); point(0) is start and point(length) is end exactly."""
        s = clip_lengths(s, self._length)
        if self._length == 0:
            return np.broadcast_to(self.start, (s.size, 3)).copy()
        t = (s / self._length)[:, None]
        return (1.0 - t) * self.start + t * self.end      # exact at t = 0 and t = 1

    def tangent(self, s: np.ndarray | float) -> np.ndarray:
        """Unit tangents (n, 3); zeros for a zero-length line."""
        n = clip_lengths(s, self._length).size
        unit = (self.end - self.start) / self._length if self._length > 0 else np.zeros(3)
        return np.broadcast_to(unit, (n, 3)).copy()

    def curvature(self, s: np.ndarray | float) -> np.ndarray:
        """Curvature (n,) 1/mm: zero."""
        return np.zeros(clip_lengths(s, self._length).size)

    def curvature_maxima(self) -> np.ndarray:
        """No interior curvature maxima on a line: empty array."""
        return np.empty(0)

    def __repr__(self) -> str:
        return (f"Line({self.start.tolist()} -> {self.end.tolist()}, length={self._length:.6g} mm, "
                f"feed={self.feed:g} mm/s{', rapid' if self.rapid else ''}, line={self.line})")
