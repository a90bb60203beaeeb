"""M70-M73: save and restore the modal state, as LinuxCNC's interpreter does it.

``M70`` saves the modal state in the current call level (the main program is level 0, each ``O call``
one more); ``M72`` restores it (it stays saved, so it can be restored again); ``M71`` forgets it;
``M73`` saves it and restores it when the subroutine returns (``endsub``/``return``; at level 0 it is
only saved). A level's saved state ends with its call.

Like LinuxCNC, a restore runs the G/M codes that turn the present state into the saved one: units
(``G20``/``G21``) first, so that F is read in the saved units, then the plane, distance, arc-distance,
feed and retract modes, coordinate system, lathe diameter mode, path control (``G61``/``G61.1``/``G64 P Q``),
spindle mode (``G97``, or ``G96 D`` with S a surface speed), F and S, and the spindle, coolant and
override codes. As in LinuxCNC the motion mode is not restored; cutter compensation and tool length
offsets are not restored either (a subroutine that changes them changes them back itself).

A mixin of :class:`cnc.gcode.interpreter.Interpreter`.
"""

from __future__ import annotations

from cnc.gcode.fault import Fault
from cnc.gcode.lexer import lex_line

STATE_CODES = frozenset({"70", "71", "72", "73"})

_PLANES = {2: "G17", 1: "G18", 0: "G19"}
_SWITCH_CODES = (("feed_override", "M50"), ("speed_override", "M51"), ("adaptive_feed", "M52"),
                 ("feed_hold", "M53"))


def _num(v: float) -> str:
    """A G-code number (no exponent) for ``v``, exact to 1e-10."""
    text = f"{v:.10f}".rstrip("0")
    return text + "0" if text.endswith(".") else text


class ModalStateMoves:
    """M70-M73 for the interpreter."""

    def _state_level(self) -> int:
        return len(self.params.frames) - 1

    def _state_code(self, k: str) -> None:
        """Run M70, M71, M72 or M73 (keys of :data:`STATE_CODES`) at the current call level."""
        level = self._state_level()
        if k in ("70", "73"):
            self.saved_states[level] = self._snapshot()
            if k == "73" and level > 0:
                self.restore_on_return.add(level)
        elif k == "71":
            self.saved_states.pop(level, None)
            self.restore_on_return.discard(level)
        else:
            saved = self.saved_states.get(level)
            if saved is None:
                raise Fault("Cannot restore context from invalid stack frame - missing M70/M73?",
                            "M72 needs M70 or M73", "M")
            self._restore(saved)

    def _state_return(self) -> None:
        """The current call level returns: its M73 state is restored, its saved state forgotten."""
        level = self._state_level()
        saved = self.saved_states.pop(level, None)
        if level in self.restore_on_return:
            self.restore_on_return.discard(level)
            if saved is not None:
                self._restore(saved)

    def _snapshot(self) -> dict:
        """The restorable state, each entry as the G/M code text that sets it."""
        u = self.units
        b = self.blend
        path = b.mode if b.mode != "G64" else "G64" + (f" P{_num(b.p / u)}" if b.p is not None else "") \
            + (f" Q{_num(b.q / u)}" if b.q is not None else "")
        return {
            "units": "G21" if u == 1.0 else "G20",
            "modes": (_PLANES[self.plane], "G90" if self.absolute else "G91",
                      "G90.1" if self.arc_absolute else "G91.1", "G93" if self.inverse else "G94",
                      self.work, "G99" if self.retract == "G99" else "G98", "G7" if self.diameter else "G8"),
            "path": path,
            "spindle_mode": "G97" if self.css is None else "G96" if self.css == 1e30 else f"G96 D{_num(self.css)}",
            "feed": None if self.inverse else f"F{_num(self.feed * 60.0 / u)}",
            "speed": f"S{_num(self.speed)}",
            "m": (self.spindle, self.coolant),
            "switches": dict(self.switches),
        }

    def _restore(self, saved: dict) -> None:
        """Run the blocks that turn the present state into ``saved`` (LinuxCNC's restore order)."""
        now = self._snapshot()
        if saved["units"] != now["units"]:
            self._run_block(saved["units"])
            now = self._snapshot()
        words = [m for m, n in zip(saved["modes"], now["modes"]) if m != n]
        if saved["path"] != now["path"]:
            words.append(saved["path"])
        if saved["spindle_mode"] != now["spindle_mode"]:
            words.append(saved["spindle_mode"])
        words += [w for w in (saved["feed"], saved["speed"]) if w is not None]
        self._run_block(" ".join(words))
        spindle, coolant = saved["m"]
        if spindle != now["m"][0]:
            self._run_block(spindle)
        if coolant != now["m"][1]:
            self._run_block("M9" if coolant == "M9" else f"M9\n{coolant}")
        for name, code in _SWITCH_CODES:
            if saved["switches"][name] != now["switches"][name]:
                self._run_block(f"{code} P{int(saved['switches'][name])}")

    def _run_block(self, text: str) -> None:
        """Run generated G-code lines as blocks of the current line (no motion: modal codes only)."""
        for line in text.split("\n"):
            words, _, _ = lex_line(line, self.file, self.lineno)
            if words:
                self._block(words)
