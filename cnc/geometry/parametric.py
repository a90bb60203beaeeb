"""The arc-length half of the Segment contract for curves given by a parameter u (NURBS, the corner quintic).

A subclass supplies ``param(s)`` (its arc-length map, s in mm -> u), ``evaluate(u)``, ``derivatives(u, order)``
(C, C', ..., in mm per unit parameter), ``curvature_at(u)``, ``length`` and its ``start``/``end`` points;
this class evaluates everything at arc lengths from them, so both curve types share one evaluation path.
"""

from __future__ import annotations

import numpy as np

from cnc.geometry.arclength import clip_lengths
from cnc.geometry.frenet import from_parametric, row_norms


class ArcLengthCurve:
    """point, tangent, curvature and frenet at arc lengths s (mm), through the subclass's ``param``."""

    def point(self, s: np.ndarray | float) -> np.ndarray:
        """Positions (n, 3) mm at arc lengths ``s``; point(0) is start and point(length) is end exactly."""
        s = clip_lengths(s, self.length)
        p = self.evaluate(self.param(s))
        p[s <= 0.0] = self.start
        p[s >= self.length] = self.end
        return p

    def parametric_derivatives(self, u: np.ndarray, order: int) -> tuple[np.ndarray, ...]:
        """(C', ..., C^(order)) (n, 3) at parameters ``u``: ``derivatives`` without C itself (a subclass
        that can skip computing C overrides this)."""
        return self.derivatives(u, order=order)[1:]

    def tangent(self, s: np.ndarray | float) -> np.ndarray:
        """Unit tangents C'/|C'| (n, 3) at arc lengths ``s``."""
        d1, = self.parametric_derivatives(self.param(s), 1)
        return d1 / row_norms(d1)[:, None]

    def curvature(self, s: np.ndarray | float) -> np.ndarray:
        """Curvature (n,) 1/mm at arc lengths ``s``."""
        return self.curvature_at(self.param(s))

    def frenet(self, s: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(r', r'', r''') (n, 3) at arc lengths ``s`` (cnc.geometry.frenet), from C', C'', C'''."""
        d1, d2, d3 = self.parametric_derivatives(self.param(s), 3)
        with np.errstate(divide="ignore", invalid="ignore"):
            return from_parametric(d1, d2, d3)
