"""Canned cycles (G73, G81-G89) of the interpreter: each block expanded by :mod:`cnc.gcode.cycles` into
LinuxCNC's moves, which become the interpreter's own straight moves (same limits, same canon calls);
and spindle-synchronized G33/G33.1/G76 (:mod:`cnc.gcode.spindle_sync`), whose synchronized moves follow
the simulated spindle: feed moves at K * S, at rest at both ends.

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
        """G76 (the XZ plane): LinuxCNC's threading passes; the moves inside a feed sync follow the
        simulated spindle (:meth:`_sync_line`), the others are the interpreter's own moves."""
        if self.plane != 1:
            raise Fault("G76 only allowed in XZ plane", "G76 in XZ", "G")
        words = {k: float(v) for k, v in vals.items() if k in _G76_WORDS}
        end = self._target(vals)
        events = spindle_sync.expand_g76(words, self._program(self.pos), self._program(end),
                                         spindle_direction=_SPINDLE.get(self.spindle, "off"),
                                         cutter_comp=self.comp is not None and self.comp.active,
                                         lathe_diameter_mode=self.diameter)
        items: list = []
        pitch = None
        for ev in events:
            if isinstance(ev, cycles.Move):
                target = self._machine(ev.end[:3])
                if pitch is not None and ev.kind == "feed":
                    self._sync_line(items, target, pitch, "G76", "P", first_axis(vals))
                else:
                    seg = self._line(target, ev.kind == "traverse", first_axis(vals))
                    if seg is not None:
                        items.append(seg)
                continue
            if isinstance(ev, spindle_sync.SpeedFeedSync):
                pitch = ev.pitch
            if self.canon is not None:
                self.canon.call(ev.text)
        return items or None, set(vals.keys() & _G76_WORDS)

    def _spindle_sync(self, mode: str, vals) -> tuple[list | None, set[str]]:
        """G33 X.. Z.. K<pitch>: one move following the simulated spindle; G33.1 (rigid tap): down to
        the point and back along the same line to the start, both at the synchronized feed."""
        name = "G" + mode
        if "K" not in vals:
            raise Fault(f"{name} needs K (the pitch)", f"{name} needs K", "G")
        if self.comp is not None and self.comp.active:
            raise Fault(f"{name} with cutter radius compensation on is not supported (G40 first)",
                        f"{name} without comp", "G")
        pitch = float(vals["K"])
        end = self._target(vals)
        prog_end = tuple(self._program(end))
        expand = spindle_sync.expand_g33 if mode == "33" else spindle_sync.expand_g33_1
        events = expand(prog_end, pitch, spindle_direction=_SPINDLE.get(self.spindle, "off"))
        items: list = []
        if mode == "33.1" and self.canon is None:     # RIGID_TAP: the tool returns to where it started
            start = self.pos
            self._sync_line(items, end, pitch, name, "K", first_axis(vals))
            self._sync_line(items, start, pitch, name, "K", first_axis(vals))
            return items or None, {"K"}
        for ev in events:
            if isinstance(ev, cycles.Move):
                self._sync_line(items, end, pitch, name, "K", first_axis(vals))
            elif self.canon is not None:
                self.canon.call(ev.text)
        return items or None, {"K"}

    def _sync_line(self, items: list, end: list[float], pitch: float, name: str, letter: str,
                   axis: str | None = None) -> None:
        """Append a synchronized straight move to ``end`` (machine mm) at the simulated spindle's feed,
        at rest at both ends (zero-length dwells), to ``items``. ``pitch`` is program units per
        revolution; ``letter`` is the word a feed error points at, ``axis`` the one a travel error does."""
        feed = self.feed
        if self.canon is None:                        # the canonical calls keep LinuxCNC's feed untouched
            if self.css is not None:
                raise Fault(f"{name} in G96 (constant surface speed): the simulated spindle turns at S rev/min "
                            "only; program G97 first", f"{name} needs G97", "G")
            feed = spindle_sync.sync_feed_mm_s(pitch, self.speed, self.units)
            if not feed > 0.0:
                raise Fault(f"{name} with spindle speed S0 or pitch 0: the synchronized feed {letter}*S is 0",
                            f"{name} feed > 0", letter)
            m = self.machine
            limit = spindle_sync.sync_limit_mm_s(m.motion.max_feed_mm_s, m.axes.names, m.axes.max_velocity_mm_s)
            if feed > limit:
                raise Fault(f"{name} feed {letter}*S = {feed:.6g} mm/s exceeds the machine maximum {limit:g} mm/s:"
                            " lower S", f"{name} feed <= max", letter)
        saved, self.feed = self.feed, feed
        try:
            seg = self._line(end, False, axis or letter)
        finally:
            self.feed = saved
        if seg is None:
            return
        if not (items and isinstance(items[-1], Dwell) and items[-1].seconds == 0.0):
            items.append(Dwell(0.0, self.lineno))
        items += [seg, Dwell(0.0, self.lineno)]
        self.diagnostics.synchronized_moves += 1
