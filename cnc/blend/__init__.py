"""Corner blending: the stage between the parser and the span cutter.

Corners between lines under G64 become symmetric clothoid pairs (``Clothoid``): curvature-continuous, with
a constant curvature derivative and a deviation from the programmed corner, in closed form, within the
G64 P tolerance (or the machine default). ``blend_segments`` is the stream transform.

Modules: ``clothoid`` (the transition piece), ``stream`` (the stage).
"""

from cnc.blend.clothoid import Clothoid, shape_ratios
from cnc.blend.stream import DEFAULT_TOLERANCE_MM, BlendStats, blend_segments, corner_half, default_tolerance

__all__ = ["DEFAULT_TOLERANCE_MM", "BlendStats", "Clothoid", "blend_segments", "corner_half",
           "default_tolerance", "shape_ratios"]
