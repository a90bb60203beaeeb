"""Straight probing G38.2-G38.5 of the interpreter against a simulated probe.

A mixin of :class:`cnc.gcode.interpreter.Interpreter`. The workpiece is a flat top at machine Z
``machine.probe.surface_z_mm`` (mm): the controlled point (machine coordinates, tool length included) is in
contact where its Z is below it. Exactly at the surface the probe reads what it read when a probe move last
stopped there: touching after G38.2/G38.3 (and at the start), clear after G38.4/G38.5, which stop where the
contact is lost; so a G38.3 along the surface after a G38.5 slides clear, as a real probe lifted off by the
move does, instead of tripping again at once. A probe move is the straight feed move toward the programmed point,
cut where the probe changes state (G38.2/G38.3: first contact, G38.4/G38.5: loss of contact): the point of
the line where z equals the surface, in closed form. The move ends there at rest (a zero-time stop, so the
planner brings the speed to 0 at the trip point) and the tool stays there.

LinuxCNC's semantics: #5061-#5066 take the program coordinates (the units and work system in force) of the
trip point, or of the programmed point when the probe did not trip; #5070 is 1 if it tripped, else 0.
G38.2 and G38.4 are errors when the move ends without the change, or when the probe starts in the state
they seek; G38.3 and G38.5 are not (they trip at once where they start in that state).
"""

from __future__ import annotations

from cnc.gcode.fault import Fault
from cnc.gcode.words import first_axis
from cnc.geometry import Dwell, Line

PROBES = ("38.2", "38.3", "38.4", "38.5")


def in_target_state(z: float, surface: float, toward: bool, touching: bool = True) -> bool:
    """The probe at machine Z ``z`` (mm) is already in the state the move seeks (touching / clear);
    ``touching`` is what it reads exactly at the surface."""
    contact = z < surface or (z == surface and touching)
    return contact if toward else not contact


def trip_fraction(z0: float, z1: float, surface: float, toward: bool, touching: bool = True) -> float | None:
    """Fraction t in [0, 1] of the move from Z ``z0`` to ``z1`` (mm) where the probe changes state, or None.

    ``toward`` (G38.2/3): the first point in contact (z = surface on the way down; a move along the surface
    from a clear start stays clear); else (G38.4/5) the point where the move leaves the contact region
    (z = surface on the way up). 0 where it starts in the sought state.
    """
    if in_target_state(z0, surface, toward, touching):
        return 0.0
    if toward:
        return (z0 - surface) / (z0 - z1) if z1 < surface or (z1 == surface and z0 > surface) else None
    return (surface - z0) / (z1 - z0) if z1 > surface else None


class ProbeMoves:
    """G38.2-G38.5 for the interpreter (machine mm)."""

    def _probe(self, mode: str, vals) -> tuple[list | None, set[str] | None]:
        name = "G" + mode
        if not any(a in vals for a in "XYZABCUVW"):
            raise Fault("All axes missing with motion code", "probe needs axes", "G")
        if self.comp is not None and self.comp.side is not None:
            raise Fault("Cannot probe with cutter radius comp on", "probe without comp", "G")
        if self.inverse:
            if self._inverse_f is None:
                raise Fault(f"F word missing with inverse time {name} move", "G93 needs F", first_axis(vals))
        elif self.feed <= 0.0:
            raise Fault("Cannot probe with zero feed rate", "probe feed > 0", first_axis(vals))
        self._rotary_move(vals, allowed=False)
        start, end = list(self.pos), self._target(vals)
        errors = mode in ("38.2", "38.4")
        if errors and end == start:
            raise Fault("Start point too close to probe point", "probe move length > 0", first_axis(vals))
        # LinuxCNC refuses a probe whose programmed point is out of range; only the travelled part is path
        self._check_limits([min(a, b) for a, b in zip(start, end)], [max(a, b) for a, b in zip(start, end)],
                           first_axis(vals), bbox=False)
        if self.inverse:                       # the whole programmed move would take 1/F minutes
            self._inverse_rate(name, vals, sum((a - b) ** 2 for a, b in zip(start, end)) ** 0.5)
        if self.canon is not None:
            self.canon.probe(end)
        surface = float(self.machine.probe.surface_z_mm)
        toward = mode in ("38.2", "38.3")
        touching = self.probe_touching
        t = trip_fraction(start[2], end[2], surface, toward, touching)
        if errors and in_target_state(start[2], surface, toward, touching):
            raise Fault("Probe is already tripped when starting G38.2 or G38.3 move" if toward else
                        "Probe is already clear when starting G38.4 or G38.5 move", "probe starts untripped",
                        first_axis(vals))
        if t is None:
            if errors:
                raise Fault("G38.2 move finished without making contact." if toward else
                            "G38.4 move finished without breaking contact.", "probe must trip",
                            first_axis(vals))
            trip = end
        elif t == 0.0:
            trip = start
        elif t == 1.0:
            trip = end
        else:
            trip = [a + t * (b - a) for a, b in zip(start, end)]
            trip[2] = surface                  # exactly on the surface (no rounding of a + t (b - a))
        self.probe_result = (*self._program(trip), *self._program_ext(), float(t is not None))
        if t is not None:
            self.probe_touching = toward
        items: list = [Dwell(0.0, self.lineno)]
        if trip != start:
            self._check_limits([min(a, b) for a, b in zip(start, trip)], [max(a, b) for a, b in zip(start, trip)])
            items.insert(0, Line.of_floats(tuple(start), tuple(trip), self.feed, False, self.blend, self.lineno))
            self.pos = trip
        self.feeds.add(self.feed)
        self._comp_sync()
        return items, set()
