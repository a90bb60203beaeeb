"""Tools of the interpreter: T (select), M6 (change), G43/G43.1/G49 (tool offset) and the tool-table
edits G10 L1/L10/L11, as LinuxCNC's interpreter does them with a non-random tool changer.

The tool table (:class:`cnc.gcode.tooltable.ToolTable`) holds lengths in the machine's user units
(``self.user`` mm each: 1 for a mm machine, 25.4 for LinuxCNC's stand-alone ``rs274``, an inch
machine); the offset in force, ``self.tool_offset``, is machine mm (x, y, z), in the machine frame
(G10 R rotation does not turn it). LinuxCNC's index 0 is the spindle: M6 copies the selected tool's
entry there, G43 without H applies it, and a G10 edit of the loaded tool (``self.pocket``, the sai's
first pocket before any M6) copies it again. Without a table, G43 H<n> applies the machine config's
``[tools]`` length n (Z only).

A mixin of :class:`cnc.gcode.interpreter.Interpreter`.
"""

from __future__ import annotations

import math
from dataclasses import replace

from cnc.gcode.fault import Fault
from cnc.gcode.tooltable import Tool
from cnc.gcode.words import whole


def _rotate(x: float, y: float, degrees: float) -> tuple[float, float]:
    """(x, y) turned counter-clockwise by ``degrees``."""
    r = math.radians(degrees)
    c, s = math.cos(r), math.sin(r)
    return x * c - y * s, x * s + y * c


def _entry(idx: int, t: Tool) -> str:
    """LinuxCNC's SET_TOOL_TABLE_ENTRY call text (lengths in user units, as stored)."""
    offs = " ".join(f"{v:.4f}" for v in t.offsets)
    return f"SET_TOOL_TABLE_ENTRY({idx}, {t.number}, {offs}, {t.i:.4f}, {t.j:.4f}, {t.q})"


class ToolMoves:
    """T, M6, G43/G43.1/G49 and G10 L1/L10/L11 for the interpreter."""

    def _tool_index(self, number: int) -> int | None:
        """LinuxCNC's table index of tool ``number`` (0 is the spindle); None without a table."""
        if self.tool_table is None:
            return None
        if number == 0:
            return 0
        k = self.tool_table.index(number)
        if k is None:
            raise Fault(f"Requested tool {number} not found in the tool table", "tool in table", "T")
        return k

    def _select_tool(self, vals) -> None:
        """T<n>: the tool the next M6 loads."""
        t = whole(vals["T"], "T", "tool number")
        try:
            self.selected_pocket = self._tool_index(t)
        except Fault as f:
            f.letter = "T"
            raise
        self.selected_tool = t
        if self.canon is not None:
            self.canon.call(f"SELECT_TOOL({t})")

    def _change_tool(self) -> None:
        """M6: the spindle stops, the selected tool is loaded (its entry copied to index 0)."""
        if self.selected_tool is not None:
            self.tool = self.selected_tool
        self.spindle = "M5"
        if self.canon is not None:
            self.canon.call("STOP_SPINDLE_TURNING(0)")
            self.canon.call("CHANGE_TOOL()")
        if self.tool_table is not None and self.selected_pocket is not None:
            self.pocket = self.selected_pocket
            self.spindle_tool = self._entry_at(self.pocket)

    def _entry_at(self, idx: int) -> Tool:
        return self.spindle_tool if idx == 0 else self.tool_table.tools[idx - 1]

    def _apply_tool_offset(self, offset_mm) -> None:
        self.tool_offset = tuple(float(v) for v in offset_mm)
        self._offset()
        if self.canon is not None:
            x, y, z = (v / self.units for v in self.tool_offset)
            self.canon.call(f"USE_TOOL_LENGTH_OFFSET({x:.4f} {y:.4f} {z:.4f}, 0.0000 0.0000 0.0000, "
                            "0.0000 0.0000 0.0000)")

    def _g43(self, vals) -> set[str]:
        """G43 [H<n>]: the offsets of tool n (default: the loaded tool)."""
        used = set()
        h = None
        if "H" in vals:
            h = whole(vals["H"], "H", "tool length offset number")
            used.add("H")
        if self.tool_table is None:
            length = float(self.machine.tools.get(self.tool if h is None else h, 0.0))
            self._apply_tool_offset((0.0, 0.0, length))
            return used
        try:
            tool = self.spindle_tool if h is None else self._entry_at(self._tool_index(h))
        except Fault as f:
            f.letter = "H"
            raise
        self._apply_tool_offset(tuple(v * self.user for v in tool.offsets[:3]))
        return used

    def _g43_1(self, vals) -> set[str]:
        """G43.1 X.. Y.. Z..: the offset in force takes the given values (program units)."""
        given = {a: i for a, i in (("X", 0), ("Y", 1), ("Z", 2)) if a in vals}
        if not given:
            raise Fault("G43.1 needs X, Y or Z (the tool offset)", "G43.1 needs axes", "G")
        t = list(self.tool_offset)
        for a, i in given.items():
            t[i] = float(vals[a]) * self.units
        self._apply_tool_offset(t)
        return set(given)

    # -- G10 L1 / L10 / L11 ----------------------------------------------------------------------
    def _g10_tool(self, lv: float, vals) -> set[str]:
        """G10 L1 P<tool> (offsets given), L10 (offsets that make the current point read the given
        coordinates in the system in force) and L11 (the same in G59.3, without G92)."""
        if self.tool_table is None:
            raise Fault(f"G10 L{vals['L']} edits the tool table: give one (--tool-table FILE or "
                        "[program] tool_table in the machine config)", "G10 tool table", "L")
        pv = float(vals["P"])
        if pv != int(pv):
            raise Fault(f"G10 P{vals['P']}: tool number must be a whole number", "G10 P tool", "P")
        idx = self._tool_index(int(pv)) if pv else 0
        letters = {"X", "Y", "Z", "R", "I", "J", "Q"} & vals.keys()
        if not letters:
            raise Fault("G10 L1 without offsets has no effect", "G10 L1 offsets", "G")
        old = self._entry_at(idx)
        k = self.units / self.user                      # program units -> user units
        off = list(old.offsets[:3])
        if lv == 1.0:
            for a, i in (("X", 0), ("Y", 1), ("Z", 2)):
                if a in vals:
                    off[i] = float(vals[a]) * k
        else:
            off = self._touch_off(lv == 11.0, vals, off, k)
        fields = {"x": off[0], "y": off[1], "z": off[2]}
        if "R" in vals:
            fields["diameter"] = float(vals["R"]) * k * 2.0
        if "I" in vals:
            fields["i"] = float(vals["I"])
        if "J" in vals:
            fields["j"] = float(vals["J"])
        if "Q" in vals:
            q = float(vals["Q"])
            if q != int(q):
                raise Fault("Q number in G10 is not an integer", "G10 Q integer", "Q")
            if q > 9:
                raise Fault("Invalid tool orientation", "G10 Q orientation", "Q")
            fields["q"] = int(q)
        new = replace(old, **fields)
        if idx == 0:
            self.spindle_tool = new
        else:
            tools = list(self.tool_table.tools)
            tools[idx - 1] = new
            self.tool_table = type(self.tool_table)(tools=tuple(tools), file=self.tool_table.file)
        if self.canon is not None:
            self.canon.call(_entry(idx, new))
        if idx == self.pocket and idx != 0:
            self.spindle_tool = new
            if self.canon is not None:
                self.canon.call(_entry(0, new))
        return {"L", "P"} | letters

    def _touch_off(self, fixture: bool, vals, old: list[float], k: float) -> list[float]:
        """L10/L11: the current point in the destination system without the tool offset, minus the
        given coordinates, turned by that system's rotation (user units). An axis given alone keeps
        the old offset's component along the other (rotated) axis."""
        name = "G59.3" if fixture else self.work
        w, rot, u = self.work_offsets[name], self.rotations[name], self.units
        dx, dy = _rotate(self.pos[0] - w[0], self.pos[1] - w[1], -rot)
        t = [dx / u, dy / u, (self.pos[2] - w[2]) / u]
        if not fixture:
            t = [t[i] - self.g92[i] / u for i in range(3)]
        out = list(old)
        x, y = "X" in vals, "Y" in vals
        if x or y:
            ox, oy = _rotate(old[0] / k, old[1] / k, -rot)
            if x and y:
                ox = oy = 0.0
            elif x:
                ox = 0.0
            else:
                oy = 0.0
            ox, oy = _rotate(ox, oy, rot)
            tx = t[0] - float(vals["X"]) if x else 0.0
            ty = t[1] - float(vals["Y"]) if y else 0.0
            tx, ty = _rotate(tx, ty, rot)
            out[0], out[1] = (tx + ox) * k, (ty + oy) * k
        if "Z" in vals:
            out[2] = (t[2] - float(vals["Z"])) * k
        return out
