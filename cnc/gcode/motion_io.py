"""Machine I/O and override M codes of the interpreter, as LinuxCNC's interpreter reads them.

- ``M48``/``M49`` and ``M50``–``M53 [P]`` switch the feed and spindle overrides, adaptive feed and the
  feed-stop input on (no P, or P not 0) or off (P0). A post runs at 100 % with no operator and no
  inputs, so they change no motion; they are checked and passed to the canonical output.
- ``M62``–``M65 P<n>`` set or clear digital output n (``M62``/``M63`` with the next move,
  ``M64``/``M65`` at once); ``M67``/``M68 E<n> Q<value>`` set analog output n. No motion effect.
- ``M61 Q<n>`` makes tool n the loaded tool without a tool change (no stop, no spindle stop).
- ``M66 P<n> | E<n> [L<mode>] [Q<seconds>]`` waits for digital input P or analog input E. LinuxCNC's
  interpreter waits for the motion queue to empty there, so the path stops (a :class:`Stop` ``M66``).
  The simulated machine's inputs all read 0 and never change: ``L0`` (immediate) and ``L4`` (wait
  for low) are satisfied at once and ``#5399`` is 0; ``L1`` (rise), ``L2`` (fall) and ``L3`` (high)
  time out after Q seconds (a dwell) with ``#5399`` = -1, as LinuxCNC reports a timeout.

All but M61 are refused with cutter compensation on, as in LinuxCNC.

A mixin of :class:`cnc.gcode.interpreter.Interpreter`.
"""

from __future__ import annotations

from cnc.gcode.fault import Fault
from cnc.geometry import Dwell, Stop

M_WORDS: dict[str, set[str]] = {
    "19": {"R", "Q", "P"},
    "50": {"P"}, "51": {"P"}, "52": {"P"}, "53": {"P"},
    "61": {"Q"},
    "62": {"P"}, "63": {"P"}, "64": {"P"}, "65": {"P"},
    "66": {"P", "E", "L", "Q"}, "67": {"E", "Q"}, "68": {"E", "Q"},
}
"""The words each of these M codes reads (no other code of the block may need them)."""

IO_CODES = frozenset({"48", "49", *M_WORDS})

_OUTPUTS = {"62": "SET_MOTION_OUTPUT_BIT", "63": "CLEAR_MOTION_OUTPUT_BIT",
            "64": "SET_AUX_OUTPUT_BIT", "65": "CLEAR_AUX_OUTPUT_BIT"}
_ANALOG = {"67": "SET_MOTION_OUTPUT_VALUE", "68": "SET_AUX_OUTPUT_VALUE"}
_SWITCHES = {"50": "FEED_OVERRIDE", "52": "ADAPTIVE_FEED", "53": "FEED_STOP"}
_SWITCH_NAMES = {"50": ("feed_override",), "51": ("speed_override",), "52": ("adaptive_feed",),
                 "53": ("feed_hold",), "48": ("feed_override", "speed_override"),
                 "49": ("feed_override", "speed_override")}

SWITCHES_AT_START = {"feed_override": 1.0, "speed_override": 1.0, "adaptive_feed": 0.0, "feed_hold": 1.0}
"""LinuxCNC's switches at start (``#<_feed_override>`` ...): overrides and feed hold on, adaptive feed off."""

INPUT_LEVEL = 0.0
"""What every simulated input reads (digital low, analog 0); it never changes."""


def _index(vals, letter: str) -> int:
    return int(round(float(vals[letter])))


class IOMoves:
    """M48-M53, M61, M62-M68 and M66 for the interpreter."""

    def _io_code(self, k: str, vals) -> list | None:
        """Run I/O or override code ``k`` (a key of :data:`IO_CODES`); returns items (M66's stop, wait)."""
        if k != "61" and self.comp is not None and self.comp.side is not None:
            raise Fault(f"M{k} is not allowed with cutter radius compensation on (LinuxCNC: 'Cannot "
                        "set or wait for I/O, or switch overrides, with cutter radius compensation on')",
                        "no I/O with cutter compensation", "M")
        c = self.canon
        if k in _SWITCH_NAMES:
            on = k == "48" or (k != "49" and float(vals.get("P", "1")) != 0.0)
            for name in _SWITCH_NAMES[k]:
                self.switches[name] = float(on)
        if k in ("48", "49", "51"):
            on = k == "48" or (k == "51" and float(vals.get("P", "1")) != 0.0)
            if c is not None:
                verb = "ENABLE" if on else "DISABLE"
                if k != "51":
                    c.call(f"{verb}_FEED_OVERRIDE()")
                c.call(f"{verb}_SPEED_OVERRIDE(0)")
        elif k in _SWITCHES:
            if c is not None:
                verb = "ENABLE" if float(vals.get("P", "1")) != 0.0 else "DISABLE"
                c.call(f"{verb}_{_SWITCHES[k]}()")
        elif k == "61":
            self._m61(vals)
        elif k in _OUTPUTS:
            if "P" not in vals:
                raise Fault(f"No valid P word with M{k}", f"M{k} needs P", "M")
            if c is not None:
                c.call(f"{_OUTPUTS[k]}({_index(vals, 'P')})")
        elif k in _ANALOG:
            if "E" not in vals or _index(vals, "E") < 0:
                raise Fault(f"Invalid analog index with M{k}", f"M{k} needs E >= 0", "M")
            if c is not None:
                c.call(f"{_ANALOG[k]}({_index(vals, 'E')},{float(vals.get('Q', '0')):f})")
        elif k == "66":
            return self._m66(vals)
        return None

    def _m61(self, vals) -> None:
        """M61 Q<n>: tool n is the loaded tool (LinuxCNC accepts Q0, no tool)."""
        q = _index(vals, "Q") if "Q" in vals else -1
        if q < 0:
            raise Fault("Need non-negative Q-word to specify tool number with M61", "M61 needs Q >= 0", "M")
        try:
            idx = self._tool_index(q)
        except Fault as f:
            f.letter = "Q"
            raise
        self.tool = q
        if idx is not None:
            self.pocket = idx
            self.spindle_tool = self._entry_at(idx)
        if self.canon is not None:
            self.canon.call(f"CHANGE_TOOL_NUMBER({idx if idx is not None else q})")

    def _m66(self, vals) -> list:
        """M66: the path stops; the simulated input answers (see the module docstring)."""
        digital, analog = "P" in vals, "E" in vals
        mode = _index(vals, "L") if "L" in vals else 0
        timeout = float(vals.get("Q", "0"))
        if digital and analog:
            raise Fault("Both digital and analog input selected with M66", "M66 P or E", "E")
        if mode > 0 and timeout <= 0:
            raise Fault("Zero timeout with wait not immediate (M66 L1..L4 needs Q > 0 seconds)",
                        "M66 timeout", "L")
        if analog and mode != 0:
            raise Fault("Analog input with wait not immediate (M66 E needs L0)", "M66 analog L0", "L")
        if not (digital or analog) or (digital and _index(vals, "P") < 0) or (analog and _index(vals, "E") < 0):
            raise Fault("Invalid or missing P and E words for wait input (M66)", "M66 needs P or E", "M")
        if not 0 <= mode <= 4:
            raise Fault(f"M66 wait type L{mode} is not one of 0..4", "M66 L 0..4", "L")
        items: list = [Stop("M66", self.lineno, "wait for input")]
        satisfied = mode in (0, 4)
        if not satisfied:
            items.append(Dwell(timeout, self.lineno))
        self.params.numbered[5399] = INPUT_LEVEL if satisfied else -1.0
        return items
