"""What every path item shares: the contract between the parser and the planner.

A program is a stream of items: moving segments (``Line``, ``Arc``, ``Nurbs``) and markers
(``Dwell``, ``Stop``). Coordinates are machine coordinates in mm, shape (3,) for X, Y, Z.
Feeds are mm/s. ``line`` is the 1-based source line of the block that produced the item.

A moving segment offers (all vectorized over numpy arrays of arc length ``s`` in mm,
0 <= s <= length):

    seg.length                 float, mm
    seg.start, seg.end         (3,) float arrays, mm; ``end`` equals the programmed end point
    seg.point(s)               (n, 3) positions, mm
    seg.tangent(s)             (n, 3) unit tangents
    seg.curvature(s)           (n,) curvature, 1/mm
    seg.curvature_maxima()     arc lengths (mm) of interior local curvature maxima (NURBS; empty otherwise)
    seg.feed                   commanded feed, mm/s (rapids carry the machine's rapid feed)
    seg.rapid                  True for G0
    seg.blend                  Blend (G61 / G61.1 / G64 P Q in force)
    seg.line                   source line number
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class Blend:
    """Path control mode in force for a segment: G61 exact stop, G61.1 exact path, G64 blending.

    ``p`` is the G64 P path tolerance (mm) and ``q`` the G64 Q naive-cam tolerance (mm), None if absent.
    """

    mode: str = "G64"
    p: float | None = None
    q: float | None = None

    @property
    def exact_stop(self) -> bool:
        """G61: motion comes to a stop at every junction."""
        return self.mode == "G61"


@dataclass(frozen=True)
class Dwell:
    """G4 P: stand still for ``seconds`` (s)."""

    seconds: float
    line: int = 0


@dataclass(frozen=True)
class Stop:
    """A program stop: ``code`` is 'M0', 'M1', 'M2', 'M30' or 'M6' (tool change); motion stops here."""

    code: str
    line: int = 0
    message: str = ""


@runtime_checkable
class Segment(Protocol):
    """A moving path segment (see the module docstring for units)."""

    start: np.ndarray
    end: np.ndarray
    feed: float
    rapid: bool
    blend: Blend
    line: int

    @property
    def length(self) -> float: ...

    def point(self, s: np.ndarray | float) -> np.ndarray: ...

    def tangent(self, s: np.ndarray | float) -> np.ndarray: ...

    def curvature(self, s: np.ndarray | float) -> np.ndarray: ...

    def curvature_maxima(self) -> np.ndarray: ...


Item = "Segment | Dwell | Stop"
