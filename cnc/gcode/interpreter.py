"""The modal interpreter: lexed blocks -> Line / Arc / Nurbs segments and Dwell / Stop markers.

This is the one stateful class of the front end. Positions are machine coordinates in mm::

    machine = rotate(program * units + G92 offset) + work offset (G54..G59.3) + tool offset (G43)

``units`` is 25.4 under G20; the rotation is G10 R's, about the work origin. G53 takes the block's axis
words as machine coordinates. Rotary axes A, B, C are degrees, U, V, W mm (:mod:`cnc.gcode.motion_rotary`). Feeds are
stored in mm/s (F is per minute, inch/min under G20; under G93 each move's length over 1/F minutes);
rapids carry ``machine.motion.rapid_feed_mm_s``. The programmed feed is stored unclamped (the look-ahead
clamps it to the machine limit).

Within a block the execution order is LinuxCNC's: G93/G94, F, S, T, M6, M3-M5, M7-M9, G4, G17-G19, G20/G21,
G40, G43/G49, G54-G59, G61/G64, G90/G91, G90.1/G91.1, G28/G30/G92, motion (with G53), M0/M1/M2/M30.
So ``F`` is read in the units in force before the block's G20/G21, exactly as LinuxCNC does.
"""

from __future__ import annotations

import math
import re

from cnc.config import Machine, extra_of
from cnc.errors import InputError
from cnc.gcode.codes import (AXIS_USERS, G_GROUPS, G_REFUSED, LETTER_REFUSED, LETTERS, M_GROUPS,
                             M_REFUSED, MOTION, STOPS, code_key)
from cnc.gcode.diagnostics import Diagnostics
from cnc.gcode.fault import Fault
from cnc.gcode.flow import FlowError, LineSource
from cnc.gcode.lexer import PLAIN_RE, TAPE, lex_line
from cnc.gcode.cycles import CycleModal
from cnc.gcode.motion_arcs import ArcMoves
from cnc.geometry.rotary import PURE_MM, RotaryLine
from cnc.gcode.motion_comp import CompMoves
from cnc.gcode.motion_cycles import CYCLES, CycleMoves
from cnc.gcode.motion_io import IO_CODES, M_WORDS, SWITCHES_AT_START, IOMoves
from cnc.gcode.modal_state import STATE_CODES, ModalStateMoves
from cnc.gcode.motion_nurbs import NurbsMoves
from cnc.gcode.motion_probe import PROBES, ProbeMoves
from cnc.gcode.motion_rotary import EXTRA, ZERO6, RotaryMoves, has_extra
from cnc.gcode.motion_tools import ToolMoves
from cnc.gcode.ngc import OWord, ParamError, Reader, split_comments, substitute
from cnc.gcode.nurbs_blocks import FanucCurve, LinuxCurve
from cnc.gcode.owords import OWordMoves
from cnc.gcode.params import Parameters
from cnc.gcode.tooltable import Tool, load_tool_table
from cnc.gcode.words import AXES, IDX, column_of_nth, first_axis
from cnc.geometry import Blend, Dwell, Line, Stop

_INCH = 25.4
_WORK = ("G54", "G55", "G56", "G57", "G58", "G59", "G59.1", "G59.2", "G59.3")
"""The coordinate systems, P1..P9 of G10; G59.1-G59.3 start at zero (the machine config has G54..G59)."""
_ALWAYS_USED = {"F", "S", "T", "X", "Y", "Z", "A", "B", "C", "U", "V", "W"}
_FAST_WORDS = {"X", "Y", "Z", "F"}
_FAST_G = {"0": "0", "00": "0", "1": "1", "01": "1"}
_PLAIN = PLAIN_RE.fullmatch
_GKEYS: dict[str, str] = {}
_MKEYS: dict[str, str] = {}
_NGC = re.compile(r"[#\[\]oO@^]").search
_MSG_KINDS = re.compile(r"\s*(msg|print|debug)\s*,", re.IGNORECASE)
_AXIS_NAMES = "xyzabcuvw"
_COMP_CODES = {None: 400.0, "left": 410.0, "right": 420.0}

_NAMED = {
    "_vmajor": lambda i: 2, "_vminor": lambda i: 9,
    "_line": lambda i: i.lineno, "_metric": lambda i: i.units == 1.0, "_imperial": lambda i: i.units != 1.0,
    "_absolute": lambda i: i.absolute, "_incremental": lambda i: not i.absolute,
    "_inverse_time": lambda i: i.inverse, "_units_per_minute": lambda i: not i.inverse,
    "_units_per_rev": lambda i: 0, "_spindle_rpm_mode": lambda i: i.css is None,
    "_spindle_css_mode": lambda i: i.css is not None,
    "_ijk_absolute_mode": lambda i: i.arc_absolute,
    "_lathe_diameter_mode": lambda i: i.diameter, "_lathe_radius_mode": lambda i: not i.diameter,
    "_retract_r_plane": lambda i: i.retract == "G99", "_retract_old_z": lambda i: i.retract == "G98",
    "_ccomp": lambda i: _COMP_CODES.get(i.comp.side if i.comp is not None else None, 400.0),
    "_tool_offset": lambda i: any(i.tool_offset),
    "_feed": lambda i: i.feed * 60.0 / i.units, "_rpm": lambda i: i.speed,
    "_spindle_on": lambda i: i.spindle != "M5", "_spindle_cw": lambda i: i.spindle == "M3",
    "_mist": lambda i: i.coolant == "M7", "_flood": lambda i: i.coolant == "M8",
    "_feed_override": lambda i: i.switches["feed_override"],
    "_speed_override": lambda i: i.switches["speed_override"],
    "_adaptive_feed": lambda i: i.switches["adaptive_feed"], "_feed_hold": lambda i: i.switches["feed_hold"],
    "_current_tool": lambda i: i.tool,
    "_selected_tool": lambda i: i.selected_tool if i.selected_tool is not None else -1,
    "_current_pocket": lambda i: i.pocket,
    "_selected_pocket": lambda i: i.selected_pocket if i.selected_pocket is not None else -1,
    "_coord_system": lambda i: float(i.work[1:].replace(".", "")) * (10.0 if "." not in i.work else 1.0),
    "_plane": lambda i: {2: 170.0, 1: 180.0, 0: 190.0}[i.plane],
    "_motion_mode": lambda i: float(i.motion.replace(".", "")) * 10 if i.motion else 800.0,
    "_task": lambda i: 1, "_call_level": lambda i: len(i.params.frames) - 1, "_remap_level": lambda i: 0,
}
"""LinuxCNC's predefined named parameters (``#<_metric>`` ...) from the interpreter's state. A post is
the machine running the program, so ``_task`` is 1 (0 is a GUI's preview); the version is 2.9's; feed
per revolution (G95) is never in force."""


def _cos_sin(degrees: float) -> tuple[float, float]:
    """cos and sin of an angle in degrees, exact at multiples of 90 (so 90 degrees maps X to Y exactly)."""
    if degrees % 90.0 == 0.0:
        return {0: (1.0, 0.0), 1: (0.0, 1.0), 2: (-1.0, 0.0), 3: (0.0, -1.0)}[int(degrees // 90.0) % 4]
    r = math.radians(degrees)
    return math.cos(r), math.sin(r)


def _axis_words(vx: str | None, vy: str | None, vz: str | None) -> dict[str, str]:
    """The axis words present among X, Y, Z (for error messages of the plain-line path)."""
    return {a: v for a, v in zip(AXES, (vx, vy, vz)) if v is not None}


class Interpreter(ArcMoves, NurbsMoves, OWordMoves, CycleMoves, CompMoves, ToolMoves,
                  RotaryMoves, ProbeMoves, IOMoves, ModalStateMoves):
    """RS274/NGC modal state machine for one program; feed it lines with :meth:`feed_line`.

    Arc and NURBS moves live in the :class:`ArcMoves` and :class:`NurbsMoves` mixins (same state).

    ``lenient`` turns unknown M codes into warnings. ``block_delete`` (default True: the block-delete
    switch is on) skips lines starting with ``/``.
    """

    def __init__(self, machine: Machine | None = None, *, file: str = "<input>", lenient: bool = False,
                 diagnostics: Diagnostics | None = None, block_delete: bool = True, canon=None,
                 sub_path: tuple[str, ...] = (), tool_table=None, user_unit_mm: float = 1.0) -> None:
        self.machine = m = machine or Machine()
        if tool_table is None and m.program.tool_table:
            tool_table = load_tool_table(m.program.tool_table)
        self.file = file
        self.lenient = lenient
        self.diagnostics = diagnostics if diagnostics is not None else Diagnostics()
        self.block_delete = block_delete
        self.pos = [float(v) for v in m.axes.start_mm]
        self.start = list(self.pos)
        self.lo, self.hi = list(m.axes.min_mm), list(m.axes.max_mm)
        self.bbox_lo, self.bbox_hi = list(self.pos), list(self.pos)
        self.rapid_feed = float(m.motion.rapid_feed_mm_s)
        self.motion: str | None = None      # '0', '1', '2', '3', '5', '5.1', '5.2', '6.2' or None (start, G80, G5.3)
        self.probe_result = (0.0,) * 10             # #5061-#5069 (program units, degrees) and #5070
        self.probe_touching = True                  # what the probe reads exactly at the surface
        self.g5_reflection: tuple[tuple[float, float], list[float]] | None = None   # (-P, -Q) of the last G5
        #                                   (program units) and its end point (machine mm)
        self.plane = 2
        self.units = 1.0
        self.absolute = True
        self.arc_absolute = False           # G91.1 (incremental I/J/K) is the default
        self.feed = 0.0                     # mm/s
        self.diameter = False               # G7: X words are diameters (halved), G8 radius (default)
        self.inverse = False                # G93: F is 1/min of each move, read by the move
        self._inverse_f: float | None = None
        self.blend = Blend()
        self.work = "G54"
        self.g92 = [0.0, 0.0, 0.0]
        self.user = float(user_unit_mm)     # mm per user unit (tool table, offset parameters)
        self.tool_offset = (0.0, 0.0, 0.0)  # mm, machine frame: G43 / G43.1
        self.tool = 0
        self.selected_tool: int | None = None
        self.selected_pocket: int | None = None
        self.pocket = 1                     # LinuxCNC's loaded-tool index (the sai starts at 1)
        self.spindle_tool = Tool(number=0)  # index 0 of the tool table: the loaded tool's entry
        self.spindle, self.speed, self.coolant = "M5", 0.0, "M9"
        self.css: float | None = None       # G96: the D maximum rev/min (1e30 without D); None in G97
        self.switches = dict(SWITCHES_AT_START)    # M48-M53 override switches (1 on, 0 off)
        self.saved_states: dict[int, dict] = {}      # M70/M73 state of each call level
        self.restore_on_return: set[int] = set()     # call levels whose M73 state their return restores
        self.feeds: set[float] = set()
        self.ended = False
        self.tape = 0                       # '%' markers seen
        self.curve: FanucCurve | LinuxCurve | None = None
        self.curve_feed = 0.0
        self.pending_message = ""
        self.lineno = 0
        self.raw = ""
        self._pos_list = self.pos           # self.pos (replaced, never changed in place) and its float
        #                                     tuple, which the next Line shares as its start
        self._pos_tuple = tuple(self.pos)
        self.canon = canon                  # a cnc.gcode.canon.Canon told every canonical call, or None
        self.sub_path = tuple(sub_path) + m.program.subroutine_path
        self.source = LineSource((), file)   # replaced by lines(); feed_line alone has no jump targets
        self.source.now = lambda: (self.lineno, self.raw)
        self.params = Parameters(self._predefined, self._assign)
        self.params.globals.update({"_value": 0.0, "_value_returned": 0.0})
        self.reader = Reader(self.params.get, self.params.exists)
        self.blocks_run = 0
        self.program_ended = False          # by M2/M30 (not by the end of the file or a closing %)
        self.retract = "G98"                # G98 / G99: canned-cycle retract level
        self.cycle_modal = CycleModal()
        self.cycle_previous: str | None = None
        self.tool_table = tool_table        # a cnc.gcode.tooltable.ToolTable (G41/G42 D) or None
        self.comp = None                    # the cutter compensation transformer, from the first G41/G42
        self._comp_items: list | None = None    # moves G40 flushed, for the block's items
        self.work_offsets = {k: tuple(m.offsets.get(k, (0.0, 0.0, 0.0))) for k in _WORK}   # mm; G10 sets them
        self.ext = list(extra_of(m, "start"))         # A, B, C machine degrees, U, V, W machine mm
        self._turn = None                            # the block's extra-axis motion, for its line or arc
        self.work_ext = {k: ZERO6 for k in _WORK}
        self.homes = {k: [float(v) for v in m.offsets["G" + k]] for k in ("28", "30")}   # machine mm; G28.1/G30.1
        self.g92_ext = list(ZERO6)
        self.g92_params: tuple[list[float], list[float]] | None = None   # G92.2: the offsets #5211.. keep
        self.g92_applied = False                     # #5210: G92/G52/G92.3 set, G92.1/G92.2 cleared
        self.rotations = {k: 0.0 for k in _WORK}     # G10 R: XY rotation of each system, degrees
        self.rot = 0.0                               # the rotation in force, and its cos/sin
        self._cs = (1.0, 0.0)
        self._offset()
        if canon is not None:
            canon.begin(self)

    def lines(self, lines) -> LineSource:
        """The source of this program's lines in execution order (see :mod:`cnc.gcode.flow`)."""
        path = tuple(self.sub_path)
        if self.file not in ("<input>", "-"):
            from pathlib import Path
            path = (str(Path(self.file).resolve().parent),) + path
        self.source = LineSource(lines, self.file, path)
        self.source.now = lambda: (self.lineno, self.raw)
        return self.source

    # ----------------------------------------------------------------------------------------------
    def feed_line(self, raw: str, lineno: int) -> list | None:
        """Interpret one source line; return the items it produces (or None).

        A plain G0/G1 line (:data:`cnc.gcode.lexer.PLAIN_RE`) goes straight to :meth:`_plain_line`; every
        other line is lexed by :func:`lex_line` and run by :meth:`_block` (same rules, same errors)."""
        if self.ended:
            return None
        m = _PLAIN(raw)
        if m is not None and m.lastindex is not None and self.curve is None and self.comp is None \
                and self.rot == 0.0 and not self.inverse:
            g, vx, vy, vz, vf = m.groups()          # a plain G0/G1 X Y Z F line, lexed by one regex
            if self.diameter and vx is not None:
                vx = repr(float(vx) / 2.0)
            mode = self.motion if g is None else g
            if mode == "1" or mode == "0":
                self.lineno, self.raw = lineno, raw
                self.blocks_run += 1
                if g is not None:
                    self.motion = g
                    if self.cycle_previous is not None:
                        self._end_cycles()
                try:
                    return self._plain_line(mode, vx, vy, vz, vf)
                except Fault as f:
                    raise self._input_error(f, raw, lineno) from None
        comments = None
        if "(" in raw or ";" in raw or ")" in raw:
            code, comments = split_comments(raw, self.file, lineno)
            if _NGC(code) is not None:
                return self._ngc_line(raw, code, comments, lineno)
        elif _NGC(raw) is not None:
            return self._ngc_line(raw, raw, None, lineno)
        words, messages, deleted = lex_line(raw, self.file, lineno)
        if deleted and self.block_delete:
            return None
        self.lineno, self.raw = lineno, raw
        if comments:
            self._comments(comments)
        if words is TAPE:
            self.tape += 1
            if self.tape == 2:
                self.ended = True          # the closing '%' ends the program
            return None
        if not words:
            return None
        try:
            self.blocks_run += 1
            return self._block(words)
        except Fault as f:
            raise self._input_error(f, raw, lineno) from None
        except FlowError as exc:                   # M98/M99 on a plain line (runaway recursion, ...)
            raise InputError(str(exc), file=self.file, line=lineno, col=1, text=raw.rstrip("\r\n"),
                             rule="O-word control flow") from None

    def _ngc_line(self, raw: str, code: str, comments: list[str] | None, lineno: int) -> list | None:
        """A line with parameters, expressions or an O-word (:mod:`cnc.gcode.ngc`)."""
        if self.block_delete and code.lstrip().startswith("/"):
            return None
        self.lineno, self.raw = lineno, raw
        line = self.reader.line(code, raw, self.file, lineno)
        try:
            for key, value in line.assigns:
                self.params.set(key, value)
        except ParamError as exc:
            raise InputError(str(exc), file=self.file, line=lineno, col=raw.find("#") + 1,
                             text=raw.rstrip("\r\n"), rule="parameter setting") from None
        if comments and line.oword is None:        # LinuxCNC ignores comments on O-word lines
            self._comments(comments)
        try:
            if line.oword is not None:
                self._oword(line.oword, raw)
                return None
            if not line.words:
                return None
            self.blocks_run += 1
            return self._block(line.words)
        except Fault as f:
            raise self._input_error(f, raw, lineno) from None
        except FlowError as exc:
            raise InputError(str(exc), file=self.file, line=lineno, col=1, text=raw.rstrip("\r\n"),
                             rule="O-word control flow") from None

    def _values(self, ow: OWord, raw: str, lineno: int | None = None) -> list[float]:
        """The ``[expr]`` values after an O-word's keyword."""
        return self.reader.values(ow.args, raw, self.file, lineno or self.lineno)

    def _read_oword(self, raw: str, lineno: int) -> OWord:
        code, _ = split_comments(raw, self.file, lineno)
        return self.reader.line(code, raw, self.file, lineno).oword

    def _comments(self, bodies: list[str]) -> None:
        """( ) comments of the current line: MSG and DEBUG are messages, PRINT a printed line, the rest
        comments (only the canonical output shows those)."""
        for body in bodies:
            m = _MSG_KINDS.match(body)
            if m is None:
                if self.canon is not None:
                    self.canon.comment(body)
                continue
            kind, text = m.group(1).lower(), body[m.end():]
            if kind != "msg":
                text = substitute(text, self.params.get)
            if kind == "print":
                self.diagnostics.printed.append(text)
                if self.canon is not None:
                    self.canon.printed(text)
                continue
            self.diagnostics.messages.append(text.strip())
            self.pending_message = text.strip()
            if self.canon is not None:
                self.canon.message(text)

    def _predefined(self, key: int | str) -> float | None:
        """Read-only parameters LinuxCNC's programs read: position, offsets, tool, modes."""
        if isinstance(key, int):
            if 5061 <= key <= 5070:
                return self.probe_result[key - 5061]
            if 5420 <= key <= 5428:
                return (self._program(self.pos) + self._program_ext())[key - 5420]
            if key == 5220:
                return float(_WORK.index(self.work) + 1)
            if 5221 <= key <= 5400 and (key - 5221) % 20 < 9:
                n, axis = divmod(key - 5221, 20)
                if n < len(_WORK):
                    if axis < 3:
                        return self.work_offsets[_WORK[n]][axis] / self.user
                    return self.work_ext[_WORK[n]][axis - 3] / self._scale(axis - 3)
                return 0.0
            if key == 5210:
                return float(self.g92_applied)
            if 5161 <= key <= 5169 or 5181 <= key <= 5189:
                home, axis = self.homes["28" if key < 5170 else "30"], (key - 1) % 20
                return home[axis] / self.user if axis < 3 else 0.0
            if 5211 <= key <= 5219:
                g, g_ext = self.g92_params or (self.g92, self.g92_ext)
                return g[key - 5211] / self.user if key < 5214 else g_ext[key - 5214] / self._scale(key - 5214)
            if key == 5400:
                return float(self.tool)
            if 5401 <= key <= 5413:
                return self._tool_parameter(key)
            return None
        if key.startswith("_abs_") and len(key) == 6 and key[5] in _AXIS_NAMES:
            axis = _AXIS_NAMES.index(key[5])
            return self.pos[axis] / self.units if axis < 3 else self.ext[axis - 3] / self._scale(axis - 3)
        axis = _AXIS_NAMES.find(key[1:]) if key.startswith("_") and len(key) == 2 else -1
        if axis >= 0:
            return self._program(self.pos)[axis] if axis < 3 else \
                self._program_ext()[axis - 3]
        read = _NAMED.get(key)
        return None if read is None else float(read(self))

    def _assign(self, key: int, value: float) -> bool:
        """A program's write to a predefined number LinuxCNC lets it set: the probe results #5061-#5070
        (kept until the next probe move replaces them)."""
        if 5061 <= key <= 5070:
            r = list(self.probe_result)
            r[key - 5061] = value
            self.probe_result = tuple(r)
            return True
        return False

    def _tool_parameter(self, key: int) -> float:
        """#5401-#5413: the loaded tool's entry (user units); without a table the offset in force."""
        if self.tool_table is None:
            return self.tool_offset[key - 5401] / self.user if key <= 5403 else 0.0
        t = self.spindle_tool
        return float((*t.offsets, t.diameter, t.i, t.j, t.q)[key - 5401])

    def _input_error(self, f: Fault, raw: str, lineno: int) -> InputError:
        col = column_of_nth(raw, f.letter, f.nth) if f.letter else 1
        return InputError(f.message, file=self.file, line=lineno, col=col, text=raw.rstrip("\r\n"),
                          rule=f.rule)

    def finish(self) -> list | None:
        """End of input: an unfinished NURBS curve is an error naming its first line; a move cutter
        compensation still holds (a program without M2/M30) is returned."""
        if self.curve is not None:
            what = ("G06.2 curve" if isinstance(self.curve, FanucCurve) else "G5.2 curve (no G5.3)")
            raise InputError(f"{what} starting here is not finished at the end of the program",
                             file=self.file, line=self.curve.line, col=1,
                             rule="NURBS curve must be closed")
        more = None
        if self.comp is not None and not self.ended:
            try:
                more = self._comp_emit(self.comp.flush())
            except Fault as f:
                raise self._input_error(f, self.raw, self.lineno) from None
        if self.canon is not None and not self.program_ended:
            self.canon.finish()
        return more

    # ----------------------------------------------------------------------------------------------
    def _offset(self) -> None:
        w = self.work_offsets[self.work]
        g = self.g92
        t = self.tool_offset
        self.off = [w[0] + g[0] + t[0], w[1] + g[1] + t[1], w[2] + g[2] + t[2]]
        self.rot = self.rotations[self.work]
        self._cs = _cos_sin(self.rot)

    def _block(self, words: list[tuple[str, str]]) -> list | None:
        vals = dict(words)
        if len(vals) == len(words) and "M" not in vals:   # common case: distinct letters, at most one G
            g = [vals.pop("G")] if "G" in vals else None
            mw = None
        else:
            g, mw, vals = self._split_words(words)
        if "N" in vals:
            if words[0][0] != "N":
                raise Fault("N (line number) must be the first word of the block", "N word first", "N")
            n = vals.pop("N")
            if not n.replace(".", "", 1).isdigit():
                raise Fault("N (line number) must be a number >= 0", "N word number", "N")
            if self.canon is not None:
                self.canon.number = (self.lineno, int(float(n)))
            if not vals and g is None and mw is None:
                return None
        if "@" in vals or "^" in vals:
            self._polar(vals)
        if mw is None and self.curve is None and self.comp is None and self.rot == 0.0 \
                and not self.inverse and vals.keys() <= _FAST_WORDS:
            mode = self.motion if g is None else _FAST_G.get(g[0]) if len(g) == 1 else None
            if mode is not None and (mode == "1" or mode == "0"):
                if self.diameter and "X" in vals:
                    vals["X"] = repr(float(vals["X"]) / 2.0)
                if g is not None:
                    self.motion = mode
                    if self.cycle_previous is not None:
                        self._end_cycles()
                return self._fast_line(mode, vals)
        gk = self._gcodes(g) if g else ()
        mk = self._mcodes(mw) if mw else ()
        if "7" in gk or "8" in gk:
            self._diameter_mode("7" in gk)
        if self.diameter and "X" in vals:        # LinuxCNC halves X as it reads it (after this block's G7/G8)
            vals["X"] = repr(float(vals["X"]) / 2.0)
        if not vals.keys() <= LETTERS:        # after the codes: 'G41 D1' is refused for G41
            self._letter_fault(words, vals)
        if self.curve is not None:
            return self._curve_block(gk, mk, vals)
        return self._execute(gk, mk, vals)

    def _split_words(self, words: list[tuple[str, str]]):
        """G numbers, M numbers and the other words of a block; a letter given twice is an error."""
        g: list[str] | None = None
        mw: list[str] | None = None
        vals: dict[str, str] = {}
        for letter, num in words:
            if letter == "G":
                if g is None:
                    g = [num]
                else:
                    g.append(num)
            elif letter == "M":
                if mw is None:
                    mw = [num]
                else:
                    mw.append(num)
            elif letter in vals:
                raise Fault(f"{letter} word given twice in one block", "same word twice", letter, 2)
            else:
                vals[letter] = num
        return g, mw, vals

    def _fast_line(self, mode: str, vals: dict[str, str]) -> list | None:
        """The hot path: a G0/G1 block with only X, Y, Z, F words (same rules as the general path)."""
        return self._plain_line(mode, vals.get("X"), vals.get("Y"), vals.get("Z"), vals.get("F"))

    def _plain_line(self, mode: str, vx: str | None, vy: str | None, vz: str | None,
                    f: str | None) -> list | None:
        """:meth:`_fast_line` on the X, Y, Z, F number texts (None when absent)."""
        if f is not None:
            fv = float(f)
            if fv < 0:
                raise Fault(f"negative feed F{f}", "feed >= 0", "F")
            self.feed = fv * self.units / 60.0
            if self.canon is not None:
                self.canon.feed(fv)
        p = self.pos
        u = self.units
        if self.absolute:
            o = self.off
            x = p[0] if vx is None else float(vx) * u + o[0]
            y = p[1] if vy is None else float(vy) * u + o[1]
            z = p[2] if vz is None else float(vz) * u + o[2]
        else:
            x = p[0] if vx is None else p[0] + float(vx) * u
            y = p[1] if vy is None else p[1] + float(vy) * u
            z = p[2] if vz is None else p[2] + float(vz) * u
        if x == p[0] and y == p[1] and z == p[2]:
            if self.canon is not None and (vx is not None or vy is not None or vz is not None):
                self.canon.straight(mode == "0", p)
            return None
        if mode == "1" and self.feed <= 0.0:
            self._no_feed("G1", _axis_words(vx, vy, vz))
        lo, hi = self.lo, self.hi
        if not (lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1] and lo[2] <= z <= hi[2]):
            self._check_limits([x, y, z], [x, y, z], first_axis(_axis_words(vx, vy, vz)))
        bl, bh = self.bbox_lo, self.bbox_hi
        if x < bl[0]:
            bl[0] = x
        elif x > bh[0]:
            bh[0] = x
        if y < bl[1]:
            bl[1] = y
        elif y > bh[1]:
            bh[1] = y
        if z < bl[2]:
            bl[2] = z
        elif z > bh[2]:
            bh[2] = z
        end = [x, y, z]
        seg = self._make_line(p, end, mode == "0")
        self.pos = end
        return [seg]

    def _make_line(self, start: list[float], end: list[float], rapid: bool):
        """Build the Line segment of a straight move (the one place segments of straight moves are made).

        ``end`` becomes the new position: its tuple is kept so the next Line shares it as its start."""
        p1 = (end[0], end[1], end[2])
        seg = Line(self._pos_tuple if start is self._pos_list else tuple(start), p1,
                   feed=self.rapid_feed if rapid else self.feed, rapid=rapid, blend=self.blend, line=self.lineno)
        if not rapid:
            self.feeds.add(self.feed)
        self._pos_list, self._pos_tuple = end, p1
        if self.canon is not None:
            self.canon.straight(rapid, end)
        return seg

    def _letter_fault(self, words, vals) -> None:
        for letter, _ in words:
            if letter not in LETTERS:
                reason = LETTER_REFUSED.get(letter, f"{letter} words are not supported")
                raise Fault(reason, f"{letter} words", letter)

    def _gcodes(self, nums: list[str]) -> list[str]:
        keys = []
        for nth, n in enumerate(nums, 1):
            k = _GKEYS.get(n)
            if k is None:
                k = code_key(n)
                if k is None:
                    raise Fault(f"G{n} is not a valid G code", "G code syntax", "G", nth)
                if k not in G_GROUPS:
                    if k in G_REFUSED:
                        raise Fault(f"G{k}: {G_REFUSED[k]}", f"G{k} not supported", "G", nth)
                    raise Fault(f"unknown G code G{k}", "unknown G code", "G", nth)
                _GKEYS[n] = k
            keys.append(k)
        if len(keys) > 1:
            seen: dict[int, str] = {}
            for nth, k in enumerate(keys, 1):
                grp = G_GROUPS[k]
                if grp in seen:
                    raise Fault(f"G{seen[grp]} and G{k} are in the same modal group ({grp}): only one "
                                "per block", "two codes of one modal group", "G", nth)
                seen[grp] = k
        return keys

    def _mcodes(self, nums: list[str]) -> list[str]:
        keys = []
        seen: dict[int, str] = {}
        for nth, n in enumerate(nums, 1):
            k = _MKEYS.get(n)
            if k is None:
                k = code_key(n)
                if k is None or k not in M_GROUPS:
                    shown = n if k is None else k
                    if k in M_REFUSED:
                        raise Fault(f"M{k}: {M_REFUSED[k]}", f"M{k} not supported", "M", nth)
                    if self.lenient:
                        self.diagnostics.warnings.append(
                            f"{self.file}:{self.lineno}: unknown M code M{shown} ignored (--lenient)")
                        continue
                    raise Fault(f"unknown M code M{shown} (--lenient turns unknown M codes into warnings)",
                                "unknown M code", "M", nth)
                _MKEYS[n] = k
            grp = M_GROUPS[k]
            if grp in seen and {seen[grp], k} != {"7", "8"}:
                raise Fault(f"M{seen[grp]} and M{k} are in the same modal group: only one per block",
                            "two codes of one modal group", "M", nth)
            seen[grp] = k
            keys.append(k)
        return keys

    # ----------------------------------------------------------------------------------------------
    def _execute(self, gk, mk, vals: dict[str, str]) -> list | None:
        self._turn = None
        items: list | None = None
        used: set[str] | None = None
        motion_code = None
        group0 = None
        for k in gk:
            grp = G_GROUPS[k]
            if grp == 1:
                motion_code = k
            elif grp == 0:
                group0 = k
        if "96" in gk or "97" in gk:                      # the spindle mode comes first (LinuxCNC)
            used = self._spindle_mode("96" in gk, vals)
        if "93" in gk or "94" in gk:                      # the feed mode comes before F (LinuxCNC)
            self._feed_mode("93" in gk)
        if "F" in vals:                                   # F in the units before this block's G20/G21
            f = float(vals["F"])
            if f < 0:
                raise Fault(f"negative feed F{vals['F']}", "feed >= 0", "F")
            if self.inverse:
                self._inverse_f = f
            else:
                self.feed = f * self.units / 60.0
                if self.canon is not None:
                    self.canon.feed(f)
        elif self.inverse:
            self._inverse_f = None
        if "S" in vals:
            s = float(vals["S"])
            if s < 0:
                raise Fault(f"negative spindle speed S{vals['S']}", "spindle speed >= 0", "S")
            self.speed = s
            if self.canon is not None:
                self.canon.speed(s)
        if "T" in vals:
            self._select_tool(vals)
        if mk:
            if "19" in mk and "R" in vals and gk and "64" in gk:
                raise Fault("R word is ambiguous on a line with both G64 and M19 - use separate lines",
                            "one R user per block", "R")
            items = self._mcodes_before(mk, vals)
        if gk and (len(gk) > 1 or motion_code is None):
            used = self._modal_gcodes(gk, vals) | (used or set())
            if self._comp_items:
                items = (items or []) + self._comp_items
                self._comp_items = None
            if group0 == "4":
                items = (items or []) + [self._dwell(vals)]
        axes = ("X" in vals or "Y" in vals or "Z" in vals or has_extra(vals)) \
            and "43.1" not in gk                                                    # G43.1 Z is an offset
        if group0 in AXIS_USERS:
            if motion_code is not None and axes:
                raise Fault(f"G{group0} and G{motion_code} both use the axis words: put them in separate "
                            "blocks", "one axis-word user per block", "G")
            more = self._group0_move(group0, vals)
            self._comp_sync()
            if more:
                items = (items or []) + more
        else:
            if motion_code is not None:
                if motion_code == "5.3":
                    raise Fault("G5.3 without a G5.2 curve to end", "G5.3 ends a G5.2 curve", "G")
                else:
                    self.motion = motion_code
                    if self.cycle_previous is not None and motion_code not in CYCLES:
                        self._end_cycles()
            if axes or (motion_code is not None and motion_code in MOTION):
                mode = self.motion
                if mode is None:
                    raise Fault("axis words without a motion mode (program G0/G1/G2/G3 first)", "motion mode needed", first_axis(vals))
                more, used2 = self._motion(mode, vals, axes, group0 == "53")
                if used2:
                    used = used2 if used is None else used | used2
                if more:
                    items = (items or []) + more
            elif group0 == "53":
                pass
        if mk:
            if "98" in mk:
                self._m98_vals = vals
                used = (used or set()) | {"P", "L"}
            items = self._mcodes_after(mk, items)
            used = (used or set()).union(*(M_WORDS.get(k, ()) for k in mk))
        extra = vals.keys() - _ALWAYS_USED
        if extra and (used is None or not extra <= used):
            letter = sorted(extra - (used or set()))[0]
            raise Fault(f"{letter} word not used by any code in this block", "unused word", letter)
        return items

    # ----------------------------------------------------------------------------------------------
    def _mcodes_before(self, mk, vals) -> list | None:
        items = None
        for k in mk:
            if k == "6":
                self._change_tool()
                items = [Stop("M6", self.lineno, f"tool change to T{self.tool}")]
            elif k in ("3", "4", "5"):
                self.spindle = "M" + k
                if self.canon is not None:
                    self.canon.spindle(self.spindle, self.speed)
            elif k == "19":
                items = (items or []) + [self._orient(vals)]
            elif k in ("7", "8", "9"):
                self.coolant = "M" + k
            elif k in STATE_CODES:
                self._state_code(k)
            elif k in IO_CODES:
                more = self._io_code(k, vals)
                if more:
                    items = (items or []) + more
        return items

    def _orient(self, vals) -> Stop:
        """M19 R<degrees> Q<timeout s> P<0|1|2 direction>: LinuxCNC stops the spindle and orients it once
        the axes are at rest, so the motion stops here."""
        p = float(vals.get("P", 0))
        if p not in (0.0, 1.0, 2.0):
            raise Fault(f"M19 P{vals['P']}: the direction P must be 0, 1 or 2", "M19 P is 0, 1 or 2", "P")
        q = float(vals.get("Q", 0))
        if q < 0:
            raise Fault(f"M19 Q{vals['Q']}: the timeout Q must be >= 0", "M19 Q >= 0", "Q")
        angle = float(vals.get("R", 0))
        self.spindle = "M5"
        if self.canon is not None:
            self.canon.call(f"ORIENT_SPINDLE(0, {angle:.4f}, {int(p)})")
            if "Q" in vals:
                self.canon.call(f"SPINDLE.0.WAIT_ORIENT_COMPLETE({q:.4f})")
        return Stop("M19", self.lineno, f"spindle orient to {angle:g} deg")

    def _mcodes_after(self, mk, items):
        for k in mk:
            if k == "98":
                self._m98(self._m98_vals)
                continue
            if k == "99":
                self._m99()
                continue
            code = STOPS.get(k)
            if code is not None:
                items = (items or []) + [Stop(code, self.lineno, self.pending_message)]
                self.pending_message = ""
                if k in ("2", "30"):
                    self.program_ended = True
                    self.work = "G54"                  # LinuxCNC's program end selects G54
                    self._offset()
                    if self.comp is not None:
                        more = self._comp_emit(self.comp.flush())
                        if more:
                            items[-1:-1] = more
                    self.ended = True
                    if self.source is not None:
                        self.source.end_program()
                if self.canon is not None:
                    self.canon.end(k) if k in ("2", "30") else self.canon.stop(code)
        return items

    def _spindle_mode(self, css: bool, vals) -> set[str]:
        """G96 [D<max rpm>] (S is then a surface speed) or G97 (S in rev/min). The spindle turns no axis,
        so the mode changes no motion; only spindle-synchronized moves read it (refused in G96)."""
        self.css = (abs(float(vals["D"])) if "D" in vals else 1e30) if css else None
        if self.canon is not None:
            self.canon.call(f"SET_SPINDLE_MODE(0 {self.css or 0.0:.4f})")
        return {"D"} if css and "D" in vals else set()

    def _dwell(self, vals) -> Dwell:
        if "P" not in vals:
            raise Fault("G4 dwell needs P (seconds)", "G4 needs P", "G")
        p = float(vals["P"])
        if p < 0:
            raise Fault(f"negative dwell time P{vals['P']}", "dwell >= 0", "P")
        if self.canon is not None:
            self.canon.dwell(p)
        return Dwell(p, self.lineno)

    def _modal_gcodes(self, gk, vals) -> set[str]:
        """Non-motion G codes in execution order; returns the letters they consume."""
        used: set[str] = set()
        ks = set(gk)
        c = self.canon
        if "4" in ks:
            used.add("P")
        for k in ("17", "18", "19"):
            if k in ks:
                self.plane = {"17": 2, "18": 1, "19": 0}[k]
                if self.canon is not None:
                    self.canon.plane(self.plane)
        if "20" in ks:
            self.units = _INCH
            if self.canon is not None:
                self.canon.units(True)
        if "21" in ks:
            self.units = 1.0
            if self.canon is not None:
                self.canon.units(False)
        g7 = ks & {"40", "41", "42", "41.1", "42.1"}
        if g7:
            more, used7 = self._comp_mode(g7.pop(), vals)
            used |= used7
            self._comp_items = more
        if "10" in ks:
            used |= self._g10(vals)
        if "43.1" in ks:
            used |= self._g43_1(vals)
        if "43" in ks:
            used |= self._g43(vals)
        if "49" in ks:
            self._apply_tool_offset((0.0, 0.0, 0.0))
        for k in _WORK:
            if k[1:] in ks:
                same = k == self.work
                self.work = k
                self._offset()
                if c is not None:
                    if same:
                        c.comment("interpreter: continuing to use same coordinate system")
                    else:
                        c.system()
        if "61" in ks:
            self.blend = Blend("G61")
            if c is not None:
                c.call("SET_MOTION_CONTROL_MODE(CANON_EXACT_PATH)")
        if "61.1" in ks:
            self.blend = Blend("G61.1")
            if c is not None:
                c.call("SET_MOTION_CONTROL_MODE(CANON_EXACT_STOP)")
        if "64" in ks:
            p = q = None
            if "P" in vals:
                p = self._tolerance(vals, "P")
                used.add("P")
            if "Q" in vals:
                q = self._tolerance(vals, "Q")
                used.add("Q")
            if "R" in vals:                   # LinuxCNC's planner peak scale: no effect on the path here
                used.add("R")
            self.blend = Blend("G64", p, q)
            if c is not None:
                pp = (p or 0.0) / self.units
                qq = pp if q is None else q / self.units
                if "R" in vals:                 # LinuxCNC keeps the peak scale within 0.1 .. 1
                    r = float(vals["R"])
                    scale = min(max(r, 0.1), 1.0) if r > 0 else -1.0
                    c.call(f"SET_PLANNER_MODE(type={1 if r > 0 else 0}, peak_scale={scale:.6f})")
                c.call(f"SET_MOTION_CONTROL_MODE(CANON_CONTINUOUS, {pp:.6f})")
                c.call(f"SET_NAIVECAM_TOLERANCE({qq:.4f})")
        if "90" in ks or "91" in ks:
            absolute = "90" in ks
            if c is not None and absolute != self.absolute:
                c.comment(f"interpreter: distance mode changed to {'absolute' if absolute else 'incremental'}")
            self.absolute = absolute
        if "98" in ks or "99" in ks:
            self.retract = "G98" if "98" in ks else "G99"
            if c is not None:
                c.comment(f"interpreter: retract mode set to {'old_z' if '98' in ks else 'r_plane'}")
        if "80" in ks:
            if self.motion in CYCLES:
                self.motion = None
            if self.cycle_previous is not None:
                self._end_cycles()
            if c is not None:
                c.comment("interpreter: motion mode set to none")
        if "90.1" in ks:
            self.arc_absolute = True
        if "91.1" in ks:
            self.arc_absolute = False
        for code in ("28", "30"):
            if code + ".1" in ks:           # the current machine position becomes the G28/G30 position
                self.homes[code] = list(self.pos[:3])
        if "92.1" in ks or "92.2" in ks or "92.3" in ks:
            self._g92_family(ks)
        if "53" in ks and not self.absolute:
            raise Fault("G53 (machine coordinates) cannot be used in G91 incremental mode",
                        "G53 needs G90", "G")
        return used

    def _g92_family(self, ks) -> None:
        """G92.1 clears the G92 offsets and #5211-#5219; G92.2 clears the offsets, the parameters keep
        them; G92.3 applies the parameters again (LinuxCNC)."""
        if "92.3" in ks:
            if self.g92_params is not None:
                self.g92, self.g92_ext = self.g92_params
            self.g92_params, self.g92_applied = None, True
        else:
            if "92.2" in ks and self.g92_params is None:
                self.g92_params = (self.g92, self.g92_ext)
            elif "92.1" in ks:
                self.g92_params = None
            self.g92, self.g92_ext, self.g92_applied = [0.0, 0.0, 0.0], list(ZERO6), False
        self._offset()
        if self.canon is not None:
            self.canon.g92()

    def _polar(self, vals: dict[str, str]) -> None:
        """``@`` radius and ``^`` angle (degrees) -> X, Y words (G17 only): from the work origin in G90, from
        the current point in G91; a missing one is the current point's."""
        if self.plane != 2:
            raise Fault("polar coordinates (@ ^) only in the G17 (XY) plane", "polar in XY", "@" if "@" in vals else "^")
        if "X" in vals or "Y" in vals:
            raise Fault("polar coordinates (@ ^) cannot be combined with X or Y words", "polar or XY", "X" if "X" in vals else "Y")
        if self.absolute:
            x, y, _ = self._program(self.pos)
            r0, a0 = math.hypot(x, y), math.degrees(math.atan2(y, x))
        else:
            r0, a0 = 0.0, 0.0
        r = float(vals.pop("@")) if "@" in vals else r0
        a = math.radians(float(vals.pop("^")) if "^" in vals else a0)
        vals["X"], vals["Y"] = repr(r * math.cos(a)), repr(r * math.sin(a))

    def _g10(self, vals) -> set[str]:
        """G10 L2 P<n> (work offset n = the axis words, mm after units) and G10 L20 P<n> (offset n such
        that the current point has the axis words' coordinates); P0 is the system in force."""
        if "L" not in vals or "P" not in vals:
            raise Fault("G10 needs L and P words", "G10 words", "G")
        lv, pv = float(vals["L"]), float(vals["P"])
        if lv in (1.0, 10.0, 11.0):
            return self._g10_tool(lv, vals)
        if lv not in (2.0, 20.0):
            raise Fault(f"G10 L{vals['L']} is not supported; G10 L1, L2, L10, L11 and L20 are",
                        "G10 L not supported", "L")
        if pv != int(pv) or not 0 <= pv <= 9:
            raise Fault(f"G10 P{vals['P']}: coordinate system must be 0 (in force) or 1..9 (G54..G59.3)",
                        "G10 P range", "P")
        name = self.work if pv == 0 else _WORK[int(pv) - 1]
        if "R" in vals:
            if self.plane != 2 and float(vals["R"]) != 0.0:
                raise Fault("G10 R rotation needs the G17 (XY) plane", "G10 R in XY", "R")
            self.rotations[name] = float(vals["R"])
        w = list(self.work_offsets[name])
        u, g, t = self.units, self.g92, self.tool_offset
        m = [self.pos[i] - t[i] for i in range(3)]      # the point without the tool offset
        if lv == 2.0:
            for a, i in IDX.items():
                if a in vals:
                    w[i] = float(vals[a]) * u
        else:                                   # L20: the origin that gives the current point these values
            c, s = _cos_sin(self.rotations[name])
            dx, dy = m[0] - w[0], m[1] - w[1]
            qx = float(vals["X"]) * u if "X" in vals else c * dx + s * dy - g[0]
            qy = float(vals["Y"]) * u if "Y" in vals else c * dy - s * dx - g[1]
            x, y = qx + g[0], qy + g[1]
            w[0], w[1] = m[0] - (c * x - s * y), m[1] - (s * x + c * y)
            if "Z" in vals:
                w[2] = m[2] - float(vals["Z"]) * u - g[2]
        self.work_offsets[name] = tuple(w)
        self._rotary_g10(name, lv == 20.0, vals)
        if name == self.work:
            self._offset()
            if self.canon is not None:
                self.canon.offsets()
        elif self.canon is not None:
            self.canon.comment("interpreter: setting coordinate system origin")
        return {"L", "P", "R", "X", "Y", "Z", "A", "B", "C", "U", "V", "W"} & vals.keys()

    def _tolerance(self, vals, letter: str) -> float:
        v = float(vals[letter])
        if v < 0:
            raise Fault(f"G64 {letter}{vals[letter]} must be >= 0", "G64 tolerance >= 0", letter)
        return v * self.units

    # ----------------------------------------------------------------------------------------------
    def _target(self, vals: dict[str, str], machine: bool = False, base: list[float] | None = None) -> list[float]:
        """End point (machine mm) of a move from the block's axis words (from ``base``, default the
        current position; with cutter compensation the programmed one)."""
        p, u = self.pos if base is None else base, self.units
        t = list(p)
        if machine:
            for a, i in IDX.items():
                if a in vals:
                    t[i] = float(vals[a]) * u
        elif self.rot != 0.0:
            q = self._program(p)
            for a, i in IDX.items():
                if a in vals:
                    q[i] = float(vals[a]) if self.absolute else q[i] + float(vals[a])
            t = self._machine(q)
        elif self.absolute:
            o = self.off
            for a, i in IDX.items():
                if a in vals:
                    t[i] = float(vals[a]) * u + o[i]
        else:
            for a, i in IDX.items():
                if a in vals:
                    t[i] = p[i] + float(vals[a]) * u
        return t

    def _check_limits(self, lo, hi, letter: str | None = None, bbox: bool = True) -> None:
        """Travel limits of a move spanning [lo, hi] (machine mm); ``bbox``: it is path, grow the bounding box."""
        for i in range(3):
            if lo[i] < self.lo[i] or hi[i] > self.hi[i]:
                a = AXES[i]
                v, lim, side = (lo[i], self.lo[i], "min") if lo[i] < self.lo[i] else (hi[i], self.hi[i], "max")
                raise Fault(f"move outside the travel limits: {a} reaches {v:.6g} mm, {side} is {lim:g} mm "
                            "(machine coordinates)", "travel limits", letter or a)
        if not bbox:
            return
        bl, bh = self.bbox_lo, self.bbox_hi
        for i in range(3):
            if lo[i] < bl[i]:
                bl[i] = lo[i]
            if hi[i] > bh[i]:
                bh[i] = hi[i]

    def _line(self, end: list[float], rapid: bool, letter: str | None = None) -> Line | None:
        p = self.pos
        if self._turn is not None:
            return self._rotary_line(end, rapid, letter)
        if end == p:
            if self.canon is not None:
                self.canon.straight(rapid, p)
            return None
        lo = [min(a, b) for a, b in zip(p, end)]
        hi = [max(a, b) for a, b in zip(p, end)]
        self._check_limits(lo, hi, letter)
        seg = self._make_line(p, end, rapid)
        self.pos = end
        return seg

    def _rotary_line(self, end: list[float], rapid: bool, letter: str | None) -> RotaryLine:
        """The straight move to ``end`` (mm) that takes the block's turn, by LinuxCNC's feed rule: feed mm/s
        along X, Y, Z when they move, else mm/s along U, V, W when they move, else deg/s (F is deg/min along
        the rotary length; a rotary rapid: as fast as the rotary limits allow)."""
        p, turn = self.pos, self._take_turn()
        self._check_limits([min(a, b) for a, b in zip(p, end)], [max(a, b) for a, b in zip(p, end)], letter)
        if math.dist(p, end) > PURE_MM or turn.linear:
            feed = self.rapid_feed if rapid else self.feed
        else:
            feed = math.inf if rapid else self.feed / self.units
        if not rapid:
            self.feeds.add(self.feed)
        seg = RotaryLine(list(p), list(end), turn, feed=feed, rapid=rapid, blend=self.blend, line=self.lineno)
        self._pos_list, self._pos_tuple = end, (end[0], end[1], end[2])
        if self.canon is not None:
            self.canon.straight(rapid, end)
        self.pos = end
        return seg

    def _need_feed(self, mode: str, vals) -> None:
        if self.inverse:
            if self._inverse_f is None:
                raise Fault("F word missing with inverse time arc move", "G93 needs F", first_axis(vals) or "G")
            return
        if self.feed <= 0.0:
            self._no_feed({"6.2": "G06.2", "5.2": "G5.2"}.get(mode, "G" + mode), vals)

    def _diameter_mode(self, diameter: bool) -> None:
        """G7 (lathe diameter mode: X words and G76's I J K are diameters) or G8 (radius mode)."""
        if diameter != self.diameter and self.canon is not None:
            self.canon.comment(f"interpreter: Lathe diameter mode changed to {'diameter' if diameter else 'radius'}")
        self.diameter = diameter

    def _feed_mode(self, inverse: bool) -> None:
        """G93 (inverse time) or G94 (units per minute, which forgets the feed as LinuxCNC does)."""
        self.inverse = inverse
        if not inverse:
            self.feed = 0.0
        c = self.canon
        if c is not None:
            c.comment(f"interpreter: feed mode set to {'inverse time' if inverse else 'units per minute'}")
            c.call("SET_FEED_MODE(0, 0)")
            if not inverse:
                c.call("SET_FEED_RATE(0.0000)")

    def _inverse_rate(self, name: str, vals, length_mm: float) -> None:
        """G93: the feed of a move of ``length_mm`` that takes 1/F minutes (LinuxCNC uses 0.1 units/min for
        a move of length 0); F must be in the block."""
        f = self._inverse_f
        if f is None:
            raise Fault(f"F word missing with inverse time {name.lower()} move", "G93 needs F",
                        first_axis(vals) or "G")
        if f == 0.0:
            raise Fault(f"F0 with inverse time {name} move: the move would never end", "G93 F > 0", "F")
        rate = length_mm / self.units * f if length_mm > 0.0 else 0.1
        self.feed = rate * self.units / 60.0
        if self.canon is not None:
            self.canon.feed(rate)

    def _no_feed(self, name: str, vals) -> None:
        """A feed move before any F word: an error (as in LinuxCNC and grbl); --lenient warns and uses the
        machine's max feed (the look-ahead limit) from here until an F word comes."""
        if not self.lenient:
            raise Fault(f"{name} with feed rate 0: program an F word first (--lenient uses the machine's "
                        "max feed)", "feed > 0", first_axis(vals) or "G")
        self.feed = float(self.machine.motion.max_feed_mm_s)
        self.diagnostics.warnings.append(f"{self.file}:{self.lineno}: {name} before any F word: using the "
                                         f"machine max feed {self.feed:g} mm/s (--lenient)")

    def _motion(self, mode: str, vals, axes: bool, g53: bool) -> tuple[list | None, set[str] | None]:
        if g53 and mode not in ("0", "1"):
            raise Fault("G53 needs G0 or G1 motion", "G53 with G0/G1", "G")
        if self.comp is not None and mode in ("0", "1", "2", "3") and not (g53 and self._comp_idle()):
            if not axes and mode in ("0", "1"):
                return None, None
            return self._comp_motion(mode, vals, g53)
        if mode == "0" or mode == "1":
            if not axes:
                return None, None
            if has_extra(vals):
                self._rotary_move(vals, g53)
            end = self._target(vals, g53)
            if mode == "1":
                if self.inverse:
                    length = math.dist(self.pos, end)
                    if length <= PURE_MM and self._turn is not None:    # pure: 1/F min over its U, V, W or degrees
                        turn = self._turn
                        length = turn.length if turn.linear else turn.length * self.units
                    self._inverse_rate("G1", vals, length)
                elif self.feed <= 0.0:
                    self._no_feed("G1", vals)
            seg = self._line(end, mode == "0", first_axis(vals))
            self._comp_sync()
            return ([seg] if seg is not None else None), None
        if mode == "5" or mode == "5.1":
            return self._spline(mode, vals)
        if mode in PROBES:
            return self._probe(mode, vals)
        rotary = has_extra(vals)
        if rotary and mode not in ("2", "3"):
            if mode in CYCLES:
                letter = next((a for a in "ABC" if a in vals), None)
                if letter is not None:
                    raise Fault(f"Cannot put an {letter} in canned cycle", "no rotary words in cycles", letter)
            else:                                   # U, V, W in a cycle: the cycle's own check refuses them
                self._rotary_move(vals, allowed=False)
        if mode == "33" or mode == "33.1":
            return self._spindle_sync(mode, vals)
        if mode == "76":
            return self._threading(vals)
        if self.inverse and mode not in ("2", "3"):
            what = "canned cycles" if mode in CYCLES else "G" + mode
            raise Fault(f"Cannot use inverse time feed with {what}", "G93 moves", "G")
        if mode in CYCLES:
            if self.comp is not None and self.comp.active:
                raise Fault("Cannot use canned cycles with cutter compensation on", "cycles without comp", "G")
            more = self._cycle(mode, vals)
            self._comp_sync()
            return more
        self._need_feed(mode, vals)
        if self.rot != 0.0 and mode in ("5.2", "6.2"):
            raise Fault("NURBS curves in a rotated coordinate system (G10 R) are not supported yet",
                        "NURBS without rotation", "G")
        if mode == "2" or mode == "3":
            if rotary:
                self._rotary_move(vals)
            return self._arc(mode == "2", vals)
        if mode == "6.2":
            return self._fanuc_start(vals)
        return self._g52_start(vals)

    # ----------------------------------------------------------------------------------------------
    def _g92_here(self, vals) -> None:
        """G92 X..: the G92 offsets that make the current point read the given X, Y, Z (mm, unrotated)."""
        w, t = self.work_offsets[self.work], self.tool_offset
        c, s = self._cs
        dx, dy = self.pos[0] - w[0] - t[0], self.pos[1] - w[1] - t[1]
        unrotated = [c * dx + s * dy, c * dy - s * dx, self.pos[2] - w[2] - t[2]]
        for a, i in IDX.items():
            if a in vals:
                self.g92[i] = unrotated[i] - float(vals[a]) * self.units

    def _group0_move(self, code: str, vals) -> list | None:
        if code == "10":
            return None                       # G10 set its offsets with the modal codes
        rotary = has_extra(vals)
        axes = "X" in vals or "Y" in vals or "Z" in vals
        if code in ("52", "92"):
            if not axes and not rotary:
                raise Fault(f"G{code} needs at least one axis word", f"G{code} needs axes", "G")
            self.g92, self.g92_ext = list(self.g92), list(self.g92_ext)
            if code == "52":            # the offsets themselves (program units), G91 or not
                self.g92 = [float(vals[a]) * self.units if a in vals else self.g92[i] for a, i in IDX.items()]
                self.g92_ext = [float(vals[a]) * self._scale(i) if a in vals else self.g92_ext[i]
                                for i, a in enumerate(EXTRA)]
            else:
                self._rotary_g92(vals)
                self._g92_here(vals)
            self.g92_params, self.g92_applied = None, True
            self._offset()
            if self.canon is not None:
                self.canon.g92()
            return None
        home = self.homes[code]
        items = []
        if rotary:                      # the extra axes go to the given positions, then to their home 0
            self._rotary_move(vals)
        if axes or rotary:
            mid = self._target(vals)
            seg = self._line(mid, True, first_axis(vals))
            if seg is not None:
                items.append(seg)
            end = [home[i] if a in vals else mid[i] for a, i in IDX.items()]
        else:
            end = home
        if rotary:
            self._rotary_move({a: "0" for a in EXTRA if a in vals}, machine=True)
        seg = self._line(end, True, first_axis(vals) or "G")
        if seg is not None:
            items.append(seg)
        return items or None

    def _program(self, p: list[float]) -> list[float]:
        """Machine mm -> program coordinates in the current units (for messages)."""
        if self.rot == 0.0:
            return [(v - o) / self.units for v, o in zip(p, self.off)]
        c, s = self._cs
        w, g, u, t = self.work_offsets[self.work], self.g92, self.units, self.tool_offset
        dx, dy = p[0] - w[0] - t[0], p[1] - w[1] - t[1]
        return [(c * dx + s * dy - g[0]) / u, (c * dy - s * dx - g[1]) / u, (p[2] - self.off[2]) / u]

    def _machine(self, q) -> list[float]:
        """Program coordinates (current units) -> machine mm: G92, then the G10 R rotation about the work
        origin, then the work offset and tool length (LinuxCNC's order)."""
        u = self.units
        if self.rot == 0.0:
            o = self.off
            return [q[0] * u + o[0], q[1] * u + o[1], q[2] * u + o[2]]
        c, s = self._cs
        w, g, t = self.work_offsets[self.work], self.g92, self.tool_offset
        x, y = q[0] * u + g[0], q[1] * u + g[1]
        return [w[0] + c * x - s * y + t[0], w[1] + s * x + c * y + t[1], q[2] * u + self.off[2]]


