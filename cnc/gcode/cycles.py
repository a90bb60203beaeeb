"""Canned cycles G73, G81-G89 expanded into canonical calls as LinuxCNC's interpreter emits them.

Interface
---------
``expand_cycle(code, words, *, position, plane="G17", retract="G98", incremental=False,
previous_motion=None, modal=CycleModal(), ...) -> CycleResult``

``code``
    "G73", "G74", "G81", "G82", "G83", "G84", "G85", "G86", "G87", "G88" or "G89" (G74 is G84
    for left-hand taps: spindle counter-clockwise, reversed to clockwise at the bottom).
``words``
    The block's words that matter, already evaluated, in program units (lengths) and seconds (P):
    a mapping from upper-case letter to float for the letters present among
    ``X Y Z A B C U V W R Q P L I J K D``. Polar words (``@ ^``) are not handled here.
``position``
    The current position ``(x, y, z, ...)`` in program units (any further axes, e.g. a b c u v w,
    are carried unchanged into every move, as LinuxCNC's cycles never move them).
``plane``
    "G17" (drill along Z), "G18" (ZX plane, drill along Y) or "G19" (YZ plane, drill along X).
``retract``
    "G98" (back to the initial level, if above R) or "G99" (back to R).
``incremental``
    G91: X/Y (the plane's axes) advance the hole by that much per repeat, R is measured from the
    initial level, the drilling-axis word from R; G87's middle level is measured from the bottom.
``previous_motion``
    The modal motion code in effect before this block ("G0", "G1", "G81", ...). When it equals
    ``code``, R, the drilling-axis word, P and Q (and G87's I J K) may be omitted and the values of
    ``modal`` are used, as LinuxCNC does.
``modal``
    ``CycleModal`` returned by the previous cycle block. Its ``initial_level`` is LinuxCNC's
    "initial level" of a series of cycles: the interpreter MUST reset it (``modal.end_series()``)
    whenever it executes any motion that is not a canned cycle (G0, G1, G2, G3, G33, G38.x, G80 ...).
Keyword options with LinuxCNC's meaning: ``spindle_direction`` ("cw", "ccw" or "off", the M3/M4/M5
state; G84 needs "cw", G74 "ccw", G86/G87/G88 a turning spindle), ``spindle`` (spindle number in the calls),
``exact_path`` (True when G61 is already in effect: no ``PathMode`` records are emitted),
``feed_override``/``speed_override`` (M48/M49 state: what G84 restores), ``peck_clearance`` (the
G73/G83 back-off; LinuxCNC uses 1 on a metric machine and 0.050 on an inch machine, as a number in
program units; a D word overrides it), ``feed_rate``, ``inverse_time`` (G93), ``cutter_comp``
(G41/G42 active), ``max_moves`` (a budget on the number of records, against Q tiny beside the depth).

``CycleResult``
    ``events``: a tuple of records in LinuxCNC's order: ``Move(kind, end)`` (``kind`` "traverse"
    for STRAIGHT_TRAVERSE or "feed" for STRAIGHT_FEED, ``end`` the full position tuple in program
    units), ``Dwell(seconds)``, ``Canon(name, args)`` for the non-motion calls LinuxCNC makes inside
    cycles (``DISABLE_FEED_OVERRIDE``, ``DISABLE_SPEED_OVERRIDE``, ``ENABLE_...``,
    ``STOP_SPINDLE_TURNING``, ``START_SPINDLE_CLOCKWISE``/``COUNTERCLOCKWISE``, ``ORIENT_SPINDLE``,
    ``PROGRAM_STOP``; ``Canon.text`` prints it as ``rs274 -g`` does) and ``PathMode(exact)``:
    ``exact=True`` is ``SET_MOTION_CONTROL_MODE(CANON_EXACT_PATH)``; ``exact=False`` means "restore
    the path mode in effect before the cycle" (LinuxCNC prints ``SET_MOTION_CONTROL_MODE(<saved
    mode>, <saved tolerance>)`` then ``SET_NAIVECAM_TOLERANCE(<saved>)``).
    ``position``: where LinuxCNC's interpreter believes the tool is afterwards (the last hole at the
    clearance level; note G84 outside G17, below). ``modal``: the new ``CycleModal``.

Errors: ``cnc.gcode.fault.Fault`` with LinuxCNC's message and, in ``letter``, the word to point the
column at (None where no word is at fault): an A/B/C word ("Cannot put an a in canned cycle"), a
U/V/W word, zero feed rate, G93, cutter compensation on, R missing ("R clearance plane unspecified in
cycle"), L not a whole number, negative or zero, the drilling-axis word missing ("Z value
unspecified in xy plane canned cycle"), R below the bottom ("R less than z in cycle in xy plane"),
P missing for G82/G86/G88/G89, Q missing for G73/G83 or not positive, I/J/K missing for G87, the
spindle stopped or turning the wrong way, and the ``max_moves`` budget.

LinuxCNC quirk kept on purpose: in G18 and G19, G84's (and G74's) two feed moves pass the cycle's coordinates
to the canonical call in the wrong order (LinuxCNC's own regression output shows it), so the tap
goes to a point with the bottom level on the plane's first axis; the interpreter's idea of the
position afterwards is the hole at the clearance level, as for every other cycle.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

from cnc.gcode.fault import Fault

CODES = ("G73", "G74", "G81", "G82", "G83", "G84", "G85", "G86", "G87", "G88", "G89")
# plane -> (first plane axis, second plane axis, drilling axis) as indices into (x, y, z)
PLANES = {"G17": (0, 1, 2), "G18": (2, 0, 1), "G19": (1, 2, 0)}
_PLANE_NAME = {"G17": "xy", "G18": "xz", "G19": "yz"}
_AXIS = "XYZ"
_DIRECTION = {"off": 1, "cw": 2, "ccw": 3}  # LinuxCNC's CANON_DIRECTION numbers
_NEEDS_P = ("G82", "G86", "G88", "G89")


@dataclass(frozen=True)
class Move:
    """A straight move: ``kind`` "traverse" (rapid) or "feed"; ``end`` in program units."""

    kind: str
    end: tuple[float, ...]


@dataclass(frozen=True)
class Dwell:
    """DWELL(seconds)."""

    seconds: float


@dataclass(frozen=True)
class Canon:
    """A canonical call without motion, e.g. ``Canon("STOP_SPINDLE_TURNING", (0,))``."""

    name: str
    args: tuple = ()

    @property
    def text(self) -> str:
        """The call as ``rs274 -g`` prints it: integers as such, reals with 4 decimals."""
        parts = [f"{a:.4f}" if isinstance(a, float) else str(a) for a in self.args]
        return f"{self.name}({', '.join(parts)})"


@dataclass(frozen=True)
class PathMode:
    """True: switch to CANON_EXACT_PATH; False: restore the mode in effect before the cycle."""

    exact: bool


@dataclass(frozen=True)
class CycleModal:
    """What LinuxCNC remembers between cycle blocks (words as written, program units)."""

    r: float = 0.0
    cc: float = 0.0  # the drilling-axis word (an increment from R in G91)
    p: float = 0.0
    q: float = 0.0
    i: float = 0.0
    j: float = 0.0
    k: float = 0.0
    l: int = 0
    initial_level: float | None = None

    def end_series(self) -> CycleModal:
        """The state after a non-cycle motion: the next cycle takes its initial level afresh."""
        return replace(self, initial_level=None)


@dataclass(frozen=True)
class CycleResult:
    events: tuple
    position: tuple[float, ...]
    modal: CycleModal


def _repeats(words: Mapping[str, float]) -> int:
    if "L" not in words:
        return 1
    value = words["L"]
    n = math.floor(value)
    if value - n > 0.9999:
        n = math.ceil(value)
    elif value - n > 0.0001:
        raise Fault("Non integer value for integer", "L integer", "L")
    if n < 0:
        raise Fault("Negative l word used", "L positive", "L")
    return int(n)


def _check_block(code: str, words: Mapping[str, float], plane: str, feed_rate: float,
                 inverse_time: bool, cutter_comp: bool) -> None:
    if code not in CODES:
        raise ValueError(f"not a canned cycle: {code}")
    if plane not in PLANES:
        raise ValueError(f"plane must be G17, G18 or G19, got {plane}")
    for letter in "ABC":
        if letter in words:
            article = "an" if letter == "A" else "a"
            raise Fault(f"Cannot put {article} {letter.lower()} in canned cycle",
                        "no rotary axis in canned cycle", letter)
    if feed_rate == 0.0:
        raise Fault("Cannot feed with zero feed rate", "cycle feed rate")
    if inverse_time:
        raise Fault("Cannot use inverse time feed with canned cycles", "cycle G93")
    if cutter_comp:
        raise Fault("Cannot use canned cycles with cutter compensation on", "cycle cutter comp")


class _Emitter:
    """Builds the event list; moves are given in plane coordinates (a, b, c)."""

    def __init__(self, position: Sequence[float], plane: str, max_moves: int) -> None:
        self.base = list(position)
        self.idx = PLANES[plane]
        self.events: list = []
        self.max_moves = max_moves

    def point(self, a: float, b: float, c: float) -> tuple[float, ...]:
        end = list(self.base)
        ia, ib, ic = self.idx
        end[ia], end[ib], end[ic] = a, b, c
        return tuple(end)

    def add(self, event) -> None:
        if len(self.events) >= self.max_moves:
            raise Fault(f"canned cycle needs more than {self.max_moves} moves (Q too small?)",
                        "cycle move budget", "Q")
        self.events.append(event)

    def traverse(self, a: float, b: float, c: float) -> None:
        self.add(Move("traverse", self.point(a, b, c)))

    def feed(self, a: float, b: float, c: float) -> None:
        self.add(Move("feed", self.point(a, b, c)))

    def call(self, name: str, *args) -> None:
        self.add(Canon(name, args))


def expand_cycle(code: str, words: Mapping[str, float], *, position: Sequence[float],
                 plane: str = "G17", retract: str = "G98", incremental: bool = False,
                 previous_motion: str | None = None, modal: CycleModal = CycleModal(),
                 spindle_direction: str = "cw", spindle: int = 0, exact_path: bool = False,
                 feed_override: bool = True, speed_override: bool = True,
                 peck_clearance: float = 1.0, feed_rate: float = 1.0, inverse_time: bool = False,
                 cutter_comp: bool = False, max_moves: int = 1_000_000) -> CycleResult:
    """Expand one canned-cycle block; see the module docstring for every argument."""
    repeats = _repeats(words)
    _check_block(code, words, plane, feed_rate, inverse_time, cutter_comp)
    same = previous_motion == code
    if "R" in words:
        r_word = words["R"]
    elif same:
        r_word = modal.r
    else:
        raise Fault("R clearance plane unspecified in cycle", "cycle R")
    if repeats == 0:
        raise Fault("Cannot do zero repeats of cycle", "cycle L", "L")
    name = _PLANE_NAME[plane]
    for letter in "UVW":
        if letter in words:
            raise Fault(f"Cannot put a {letter} in a canned cycle in the {name.upper()} plane",
                        "no UVW in canned cycle", letter)
    ia, ib, ic = PLANES[plane]
    axis_a, axis_b, axis_c = _AXIS[ia], _AXIS[ib], _AXIS[ic]
    if not same and axis_c not in words:
        raise Fault(f"{axis_c} value unspecified in {name} plane canned cycle",
                    "cycle drilling axis", None)
    c_word = words.get(axis_c, modal.cc)
    current_c = float(position[ic])
    old_c = modal.initial_level if modal.initial_level is not None else current_c
    initial_level = old_c
    if incremental:
        step = (words.get(axis_a, 0.0), words.get(axis_b, 0.0))
        r = r_word + old_c
        bottom = r + c_word
        a, b = float(position[ia]), float(position[ib])
    else:
        step = (0.0, 0.0)
        r, bottom = r_word, c_word
        a = words.get(axis_a, float(position[ia]))
        b = words.get(axis_b, float(position[ib]))
    if r < bottom:
        raise Fault(f"R less than {axis_c.lower()} in cycle in {name} plane", "cycle R above bottom",
                    "R")
    new = replace(modal, r=r_word, cc=c_word, l=repeats, initial_level=initial_level)
    body, new = _body(code, words, same, new, incremental, bottom, spindle_direction)

    out = _Emitter(position, plane, max_moves)
    if old_c < r:  # below the R plane: straight up to it first
        out.traverse(float(position[ia]), float(position[ib]), r)
        old_c = current_c = r
    clear = r if retract == "G99" else old_c
    if not exact_path:
        out.add(PathMode(True))
    for n in range(repeats):
        a, b = a + step[0], b + step[1]
        if n == 0 and current_c > r:
            out.traverse(a, b, current_c)
            out.traverse(a, b, r)
        else:
            out.traverse(a, b, clear)
            if clear > r:
                out.traverse(a, b, r)
        body(out, plane, a, b, r, clear, bottom, spindle, feed_override, speed_override,
             peck_clearance)
    if not exact_path:
        out.add(PathMode(False))
    return CycleResult(events=tuple(out.events), position=out.point(a, b, clear), modal=new)


def _body(code, words, same, modal, incremental, bottom, direction):
    """Check the cycle's own words; return (the function emitting one hole, the new modal)."""
    if code in _NEEDS_P and not same and "P" not in words:
        raise Fault(f"Dwell time p word missing with {code.lower()}", "cycle P", None)
    if code in ("G73", "G83") and not same and "Q" not in words:
        raise Fault(f"Q word missing with {code.lower()}", "cycle Q", None)
    if code == "G87" and not same:
        for letter in "IJK":
            if letter not in words:
                raise Fault(f"{letter} word missing with g87", f"G87 {letter}", None)
    if code in ("G74", "G84") and direction == "off":
        raise Fault(f"Spindle not turning in {code}", f"{code} spindle", None)
    if code == "G84" and direction == "ccw":
        raise Fault("Spindle turning counterclockwise in G84", "G84 spindle", None)
    if code == "G74" and direction == "cw":
        raise Fault("Spindle turning clockwise in G74", "G74 spindle", None)
    if code in ("G86", "G87", "G88") and direction == "off":
        raise Fault(f"Spindle not turning in {code.lower()}", f"{code} spindle", None)
    if code in ("G74", "G82", "G84", "G86", "G88", "G89"):
        modal = replace(modal, p=words.get("P", modal.p))
    if code in ("G73", "G83"):
        modal = replace(modal, q=words.get("Q", modal.q))
        if modal.q <= 0.0:
            raise Fault("Negative or zero q value used", "cycle Q positive", "Q")
    if code == "G87":
        modal = replace(modal, i=words.get("I", modal.i), j=words.get("J", modal.j),
                        k=words.get("K", modal.k))
    m, d = modal, words.get("D")
    cw = direction == "cw"

    def drill(out, plane, a, b, r, clear, bot, sp, fo, so, peck):
        if code in ("G73", "G83"):
            back = peck if d is None else d
            depth = r - m.q
            while depth > bot:
                out.feed(a, b, depth)
                if code == "G83":
                    out.traverse(a, b, r)
                out.traverse(a, b, depth + back)
                depth = depth - m.q
        if code in ("G74", "G84"):
            _tap(out, plane, a, b, clear, bot, sp, fo, so, m.p, left_hand=code == "G74")
            return
        if code == "G87":
            _back_bore(out, plane, a, b, r, clear, bot, m, incremental, sp, cw)
            return
        out.feed(a, b, bot)
        if code in ("G82", "G86", "G88", "G89"):
            out.add(Dwell(m.p))
        if code in ("G86", "G88"):
            out.call("STOP_SPINDLE_TURNING", sp)
        if code == "G88":
            out.call("PROGRAM_STOP")
        elif code == "G85":
            out.feed(a, b, r)
            out.traverse(a, b, clear)
        elif code == "G89":
            out.feed(a, b, clear)
        else:
            out.traverse(a, b, clear)
        if code in ("G86", "G88"):
            out.call("START_SPINDLE_CLOCKWISE" if cw else "START_SPINDLE_COUNTERCLOCKWISE", sp)

    return drill, modal


def _tap(out, plane, a, b, clear, bottom, sp, feed_override, speed_override, dwell, left_hand):
    """G84/G74: feed in, reverse the spindle, dwell, feed out, restore; overrides off meanwhile."""
    reverse, forward = "START_SPINDLE_COUNTERCLOCKWISE", "START_SPINDLE_CLOCKWISE"
    if left_hand:
        reverse, forward = forward, reverse
    def feed_to(level):
        if plane == "G17":
            out.feed(a, b, level)
        elif plane == "G19":  # LinuxCNC's argument order (see the module docstring)
            out.feed(level, a, b)
        else:
            out.feed(b, level, a)
    out.call("DISABLE_FEED_OVERRIDE")
    out.call("DISABLE_SPEED_OVERRIDE", sp)
    feed_to(bottom)
    out.call("STOP_SPINDLE_TURNING", sp)
    out.call(reverse, sp)
    out.add(Dwell(dwell))
    feed_to(clear)
    out.call("STOP_SPINDLE_TURNING", sp)
    out.call(forward, sp)
    if feed_override:
        out.call("ENABLE_FEED_OVERRIDE")
    if speed_override:
        out.call("ENABLE_SPEED_OVERRIDE", sp)


def _back_bore(out, plane, a, b, r, clear, bottom, m, incremental, sp, cw):
    """G87: enter off-centre with the spindle oriented, bore back up to the middle level, leave."""
    # offsets along the plane's axes and the middle level, by plane (I J K are X Y Z offsets)
    off_a, off_b, middle = {"G17": (m.i, m.j, m.k), "G19": (m.j, m.k, m.i),
                            "G18": (m.k, m.i, m.j)}[plane]
    if incremental:
        middle = bottom + middle
    oa, ob = a + off_a, b + off_b
    direction = _DIRECTION["cw" if cw else "ccw"]
    start = "START_SPINDLE_CLOCKWISE" if cw else "START_SPINDLE_COUNTERCLOCKWISE"
    out.traverse(oa, ob, r)
    out.call("STOP_SPINDLE_TURNING", sp)
    out.call("ORIENT_SPINDLE", sp, 0.0, direction)
    out.traverse(oa, ob, bottom)
    out.traverse(a, b, bottom)
    out.call(start, sp)
    out.feed(a, b, middle)
    out.feed(a, b, bottom)
    out.call("STOP_SPINDLE_TURNING", sp)
    out.call("ORIENT_SPINDLE", sp, 0.0, direction)
    out.traverse(oa, ob, bottom)
    out.traverse(oa, ob, clear)
    out.traverse(a, b, clear)
    out.call(start, sp)
