"""cnc: G-code in, exact jerk-limited per-period motion out.

Pipeline (one subpackage per stage, data flows one way):

    cnc.gcode      text -> Segment/Dwell/Stop items (parser + modal interpreter)
    cnc.geometry   exact path geometry: Line, Arc (helix), Nurbs
    cnc.spans      items -> Span (look-ahead break points and velocity limits)
    cnc.plan       Span -> Profile (integer-period S-curve, rounding eliminated in cnc/plan/exact.py)
    cnc.interpolate Profile + geometry -> Setpoints (per-period positions and encoder counts)
    cnc.bus        Setpoints -> CAN frames -> simulated servo drives
"""

__version__ = "0.1.0"
