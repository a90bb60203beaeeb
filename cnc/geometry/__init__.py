"""Exact path geometry: Line, Arc (circle, helix, spiral) and Nurbs segments plus Dwell/Stop markers.

All coordinates are machine coordinates in mm, arc lengths in mm, feeds in mm/s. Every moving segment
offers ``length``, ``point(s)``, ``tangent(s)``, ``curvature(s)`` and ``curvature_maxima()``, vectorized
over numpy arrays of arc length (see cnc.geometry.base for the contract).
"""

from cnc.geometry.arc import Arc
from cnc.geometry.base import Blend, Dwell, Item, Segment, Stop
from cnc.geometry.line import Line
from cnc.geometry.nurbs import Nurbs

__all__ = ["Arc", "Blend", "Dwell", "Item", "Line", "Nurbs", "Segment", "Stop"]
