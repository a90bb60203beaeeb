"""Canned cycles (G73, G81-G89) of the interpreter: each block expanded by :mod:`cnc.gcode.cycles` into
LinuxCNC's moves, which become the interpreter's own straight moves (same limits, same canon calls);
and spindle-synchronized G33/G33.1 (:mod:`cnc.gcode.spindle_sync`), which only the canonical output can
show: without a spindle position to follow, the motion pipeline refuses them.

A mixin of :class:`cnc.gcode.interpreter.Interpreter`; the cycle works in program units and coordinates,
the moves are turned into machine mm here.
"""

from __future__ import annotations

from cnc.gcode import cycles, spindle_sync
from cnc.gcode.fault import Fault
from cnc.gcode.words import first_axis
from cnc.geometry import Dwell

CYCLES = {"73", "81", "82", "83", "84", "85", "86", "87", "88", "89"}
"""Motion-group keys of the canned cycles."""

CYCLE_WORDS = frozenset("RQPLIJKD")
"""Letters a canned cycle consumes besides the axes."""

_G76_WORDS = frozenset("PIJKRQHEL")
_PLANE = {2: "G17", 1: "G18", 0: "G19"}
_SPINDLE = {"M3": "cw", "M4": "ccw", "M5": "off"}


class CycleMoves:
    """G73, G81-G89 for the interpreter (program units in, machine mm out)."""

    def _cycle(self, mode: str, vals) -> tuple[list | None, set[str]]:
        words = {k: float(v) for k, v in vals.items() if k in "XYZABCUVWRQPLIJKD"}
        u = self.units
        try:
            result = cycles.expand_cycle(
                "G" + mode, words, position=tuple(self._program(self.pos)), plane=_PLANE[self.plane],
                retract=self.retract, incremental=not self.absolute, previous_motion=self.cycle_previous,
                modal=self.cycle_modal, spindle_direction=_SPINDLE.get(self.spindle, "off"),
                exact_path=self.blend.mode == "G61.1", feed_rate=self.feed * 60.0 / u,
                peck_clearance=1.0 if u == 1.0 else 0.05, max_moves=100_000)
        except Fault as f:
            if f.letter is None:
                f.letter = first_axis(vals) or "G"
            raise
        self.cycle_previous, self.cycle_modal = "G" + mode, result.modal
        items: list = []
        for ev in result.events:
            if isinstance(ev, cycles.Move):
                end = self._machine(ev.end[:3])
                seg = self._line(end, ev.kind == "traverse", first_axis(vals))
                if seg is not None:
                    items.append(seg)
            elif isinstance(ev, cycles.Dwell):
                if self.canon is not None:
                    self.canon.dwell(ev.seconds)
                items.append(Dwell(ev.seconds, self.lineno))
            elif self.canon is not None:
                if isinstance(ev, cycles.PathMode):
                    self._path_mode(ev.exact)
                else:
                    self.canon.call(ev.text)
        self.pos = self._machine(result.position[:3])
        self._pos_list, self._pos_tuple = self.pos, tuple(self.pos)
        return items or None, set(vals.keys() & CYCLE_WORDS)

    def _path_mode(self, exact: bool) -> None:
        if exact:
            self.canon.call("SET_MOTION_CONTROL_MODE(CANON_EXACT_PATH)")
            return
        p = (self.blend.p or 0.0) / self.units
        q = (self.blend.q or 0.0) / self.units
        self.canon.call(f"SET_MOTION_CONTROL_MODE(CANON_CONTINUOUS, {p:.6f})")
        self.canon.call(f"SET_NAIVECAM_TOLERANCE({q:.4f})")

    def _end_cycles(self) -> None:
        """Any other motion ends a series of cycles (LinuxCNC's initial level is forgotten)."""
        self.cycle_modal = self.cycle_modal.end_series()
        self.cycle_previous = None

    def _threading(self, vals) -> tuple[list | None, set[str]]:
        """G76 (the XZ plane): LinuxCNC's threading passes, canonical calls only; refused for motion."""
        if self.canon is None:
            raise Fault(spindle_sync.REFUSAL.format(code="G76"), "G76 not supported", "G")
        if self.plane != 1:
            raise Fault("G76 only allowed in XZ plane", "G76 in XZ", "G")
        words = {k: float(v) for k, v in vals.items() if k in _G76_WORDS}
        end = self._target(vals)
        events = spindle_sync.expand_g76(words, self._program(self.pos), self._program(end),
                                         spindle_direction=_SPINDLE.get(self.spindle, "off"),
                                         cutter_comp=self.comp is not None and self.comp.active,
                                         lathe_diameter_mode=self.diameter)
        for ev in events:
            if isinstance(ev, cycles.Move):
                self._line(self._machine(ev.end[:3]), ev.kind == "traverse", first_axis(vals))
            else:
                self.canon.call(ev.text)
        return None, set(vals.keys() & _G76_WORDS)

    def _spindle_sync(self, mode: str, vals) -> tuple[list | None, set[str]]:
        """G33 X.. Z.. K<pitch> / G33.1 (rigid tap): canonical calls only; refused for motion."""
        name = "G" + mode
        if self.canon is None:
            raise Fault(spindle_sync.REFUSAL.format(code=name), f"{name} not supported", "G")
        if "K" not in vals:
            raise Fault(f"{name} needs K (the pitch)", f"{name} needs K", "G")
        end = self._target(vals)
        prog_end = tuple(self._program(end))
        expand = spindle_sync.expand_g33 if mode == "33" else spindle_sync.expand_g33_1
        for ev in expand(prog_end, float(vals["K"]), spindle_direction=_SPINDLE.get(self.spindle, "off")):
            if isinstance(ev, cycles.Move):
                self._line(end, False, first_axis(vals))
            else:
                self.canon.call(ev.text)
        return None, {"K"}
