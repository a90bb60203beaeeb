"""Cutter radius compensation G41/G42, G41.1/G42.1 and G40 as LinuxCNC's interpreter does it.

Interface
---------
``CutterComp(position, plane="G17", units="mm")``
    One transformer per program run. ``position`` is the current programmed position
    ``(x, y, z, ...)`` in program units (further axes a b c u v w ... ride along unchanged in
    meaning). ``plane`` is "G17" (compensate in X/Y) or "G18" (in Z/X, LinuxCNC's lathe plane; the
    plane's first axis is Z, as in LinuxCNC's ARC_FEED); ``units`` "mm" or "in" picks LinuxCNC's
    tolerances. ``select_plane(plane)`` changes the plane while compensation is off.

Every G0/G1/G2/G3 move goes through the transformer, compensation on or off, in program order:

``line(end, rapid=False) -> list``
    A straight move to ``end`` (full position tuple, program units, absolute). Omitted axes and G91
    increments are taken from the programmed position, as LinuxCNC's ``find_ends`` does while
    compensation is on (``programmed``, not the tool's ``current``).
``arc(end, center, turn) -> list``
    An arc to ``end``; ``center`` is the arc centre in plane coordinates (G17: (x, y); G18: (z, x))
    computed, as LinuxCNC does, from the programmed start point (the previous programmed end);
    ``turn`` is LinuxCNC's turn count: +n for G3, -n for G2 with P n.
``on(side, diameter, orientation=0) -> list``
    G41 (``side`` "left") / G42 ("right"); ``orientation`` is the lathe tool's orientation (tool table
    Q, 0..9; G18 only): for 1..8 the controlled point is the tool tip, not the nose centre, so every
    emitted point is shifted by the nose radius as LinuxCNC does. ``diameter`` in program units: the tool table diameter of
    the D tool (G41, G42; LinuxCNC converts it from machine to program units, so divide a mm table's
    value by 25.4 under G20) or the D word as written (G41.1, G42.1). A negative diameter swaps the
    side, as in LinuxCNC; zero diameter leaves moves uncompensated. The block-level checks are the
    caller's, with LinuxCNC's messages: "G41.1 with no D word", "G41 requires D word to be a whole
    number", "Negative d word tool radius index used", "Requested tool 7 not found in the tool
    table" (G41 without D uses the tool in the spindle), "Cannot use g53 with cutter radius comp".
``off() -> list``
    G40: flushes the held move; the next move starts from the compensated point and goes straight
    to its programmed end (LinuxCNC's exit move); it must not be an arc.
``other(item) -> list``
    A non-motion canonical call LinuxCNC queues behind a held move (SET_FEED_RATE, DWELL,
    SET_FEED_MODE, MIST/FLOOD ON/OFF, spindle start/stop/speed/mode/orient, COMMENT, user M
    codes): returned at once when nothing is held, else emitted later in order.
``flush() -> list``
    Program end (M2/M30): emits whatever is held and turns compensation off, as LinuxCNC's M2 does
    (no exit-move rule follows).
``sync(position)``
    Tell the transformer the programmed position changed by other means (canned cycles, G28,
    G92 ...); only while compensation is off.

Each call returns the records to emit now, in order: ``Line(end, rapid)`` (STRAIGHT_FEED or, with
``rapid``, STRAIGHT_TRAVERSE), ``Arc(end, center, turn)`` (ARC_FEED(end[first], end[second],
center[0], center[1], turn, end[third], ...)) and the ``other`` items. Positions are full tuples in
program units. LinuxCNC holds the last compensated move until the next one shows where the corner
is, hence the one-move delay. ``programmed`` and ``current`` give LinuxCNC's programmed and
compensated (tool) positions.

Behaviour (LinuxCNC's): the entry move (first move after G41/G42) ends one radius to the side of
its programmed end, perpendicular to the move; a corner where the offset paths cross (inside) is cut
at their intersection by moving the held move's end; an outside corner gets an arc of the tool
radius around the programmed corner (a straight traverse for G0); offset arcs keep their centre
with radius r +/- R. Errors are ``cnc.gcode.fault.Fault`` with LinuxCNC's messages, e.g. "Length of
cutter compensation entry move is not greater than the tool radius", "Tool radius not less than arc
radius with comp", "Straight feed in concave corner cannot be reached by the tool without gouging",
"Arc to arc motion makes a corner the compensated tool can't fit in without gouging", "The move just
after exiting cutter compensation mode must be straight, not an arc", "Cannot turn cutter radius
comp on when on", "Cutter radius compensation allowed only in XY, XZ planes", "G41 with lathe tool,
but plane is not G18".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from cnc.gcode.fault import Fault

SMALL = 0.05  # LinuxCNC's TOLERANCE_CONCAVE_CORNER, radians
TAU = 2.0 * math.pi
HALF_PI = math.pi / 2.0
# plane -> indices of (first, second, third) axes in (x, y, z)
PLANES = {"G17": (0, 1, 2), "G18": (2, 0, 1)}
# LinuxCNC: an arc whose end is moved may grow its sweep by this much (radians) before it gouges;
# the allowed spiral of an entry arc (CENTER_ARC_RADIUS_TOLERANCE)
SWEEP_SLACK = {"mm": 0.0254, "in": 0.001}
SPIRAL_TOL = {"mm": 2 * 0.01 * math.sqrt(2.0), "in": 2 * 0.001 * math.sqrt(2.0)}


@dataclass(frozen=True)
class Line:
    """STRAIGHT_FEED (or STRAIGHT_TRAVERSE when ``rapid``) to ``end`` (program units)."""

    end: tuple[float, ...]
    rapid: bool = False


@dataclass(frozen=True)
class Arc:
    """ARC_FEED to ``end`` around ``center`` (plane coordinates), ``turn`` as in LinuxCNC."""

    end: tuple[float, ...]
    center: tuple[float, float]
    turn: int


def find_turn(x1: float, y1: float, cx: float, cy: float, turn: int, x2: float, y2: float) -> float:
    """Signed sweep (radians, CCW positive) of an arc from (x1, y1) to (x2, y2) about (cx, cy)."""
    if turn == 0:
        return 0.0
    alpha = math.atan2(y1 - cy, x1 - cx)
    beta = math.atan2(y2 - cy, x2 - cx)
    if turn > 0:
        if beta <= alpha:
            beta += TAU
        return beta - alpha + (turn - 1) * TAU
    if alpha <= beta:
        alpha += TAU
    return beta - alpha + (turn + 1) * TAU


@dataclass
class _Held:
    """A compensated move not yet emitted: its plane end (movable), the rest, and its history."""

    kind: str  # "line" or "arc"
    e1: float
    e2: float
    rest: tuple  # the full end position (the plane coordinates are overwritten on emission)
    rapid: bool = False
    d1: float = 0.0  # original direction (lines) in the plane
    d2: float = 0.0
    c1: float = 0.0  # centre (arcs)
    c2: float = 0.0
    turn: int = 0
    sweep: float = 0.0  # the arc's sweep when queued (0: may grow freely)


class CutterComp:
    """Stateful G41/G42 transformer with LinuxCNC's one-move look-ahead; see the module docstring."""

    def __init__(self, position: Sequence[float], plane: str = "G17", units: str = "mm") -> None:
        self.units = units
        self.side: str | None = None
        self.orientation = 0
        self._plane = plane
        self.radius = 0.0
        self.first = True
        self.arc_not_allowed = False
        self._prog = tuple(float(v) for v in position)
        self._cur = self._prog
        self._queue: list = []
        self._endpoint: tuple[float, float] | None = None  # start of the held move, when valid

    # ---- state ------------------------------------------------------------------------------
    @property
    def active(self) -> bool:
        """True while moves are being offset (G41/G42 with a non-zero radius)."""
        return self.side is not None and self.radius > 0.0

    @property
    def programmed(self) -> tuple[float, ...]:
        return self._prog

    @property
    def current(self) -> tuple[float, ...]:
        return self._cur

    def select_plane(self, plane: str) -> None:
        """Change the plane ("G17", "G18", "G19"); compensation must be off."""
        if self.side is not None and plane != self._plane:
            raise Fault("Cannot change planes with cutter radius compensation on", "comp plane change")
        self._plane = plane

    def sync(self, position: Sequence[float]) -> None:
        """Set the programmed (and tool) position after a move made outside the transformer."""
        if self.active:
            raise ValueError("sync while cutter compensation is on")
        self._prog = self._cur = tuple(float(v) for v in position)

    def _idx(self) -> tuple[int, int, int]:
        return PLANES[self._plane]

    def _p(self, pos: Sequence[float]) -> tuple[float, float, float]:
        i, j, k = self._idx()
        return pos[i], pos[j], pos[k]

    def _full(self, base: Sequence[float], a: float, b: float, c: float) -> tuple[float, ...]:
        out = list(base)
        i, j, k = self._idx()
        out[i], out[j], out[k] = a, b, c
        return tuple(out)

    # ---- G41 / G42 / G40 ------------------------------------------------------------------------
    def on(self, side: str, diameter: float, orientation: int = 0) -> list:
        if self._plane not in PLANES:
            raise Fault("Cutter radius compensation allowed only in XY, XZ planes", "comp plane")
        if self.side is not None:
            raise Fault("Cannot turn cutter radius comp on when on", "comp on twice")
        if side not in ("left", "right"):
            raise ValueError(f"side must be 'left' or 'right', got {side!r}")
        if orientation not in (0, 9) and self._plane != "G18":
            raise Fault(f"G{41 if side == 'left' else 42} with lathe tool, but plane is not G18",
                        "comp lathe plane")
        self.orientation = orientation
        radius = diameter / 2.0
        if radius < 0.0:
            radius = -radius
            side = "right" if side == "left" else "left"
        self.side, self.radius = side, radius
        return []

    def off(self) -> list:
        out: list = []
        if self.active and not self.first:
            c1, c2, _ = self._p(self._cur)
            out = self._move_endpoint_and_flush(c1, c2)
            self._cur = self._prog
            self.arc_not_allowed = True
        self.side, self.first = None, True
        return out

    def other(self, item) -> list:
        if self._queue:
            self._queue.append(item)
            return []
        return [item]

    def flush(self) -> list:
        out: list = []
        if self._queue:
            c1, c2, _ = self._p(self._cur)
            out = self._move_endpoint_and_flush(c1, c2) + self._dequeue()
        self.side, self.first = None, True
        return out

    # ---- the held-move queue --------------------------------------------------------------------
    def _tip(self, first: float, second: float) -> tuple[float, float]:
        """LinuxCNC's lathe tool origin: the tip of an oriented tool, from the nose centre (G18)."""
        o, r = self.orientation, self.radius
        if self._plane != "G18" or o in (0, 9):
            return first, second
        z = first - r if o in (2, 7, 3) else first + r if o in (1, 5, 4) else first
        x = second - r if o in (2, 6, 1) else second + r if o in (3, 8, 4) else second
        return z, x

    def _dequeue(self) -> list:
        out = []
        for q in self._queue:
            if isinstance(q, _Held):
                i, j, _ = self._idx()
                end = list(q.rest)
                end[i], end[j] = self._tip(q.e1, q.e2)
                out.append(Line(tuple(end), q.rapid) if q.kind == "line"
                           else Arc(tuple(end), self._tip(q.c1, q.c2), q.turn))
            else:
                out.append(q)
        self._queue = []
        self._endpoint = None
        return out

    def _move_endpoint_and_flush(self, x: float, y: float) -> list:
        """Move every held move's plane end to (x, y), refusing a move that would reverse."""
        if not self._queue:
            return []
        for q in self._queue:
            if not isinstance(q, _Held):
                continue
            if q.kind == "arc":
                r1 = math.hypot(q.e1 - q.c1, q.e2 - q.c2)
                r2 = math.hypot(x - q.c1, y - q.c2)
                if abs(r1 - r2) > 0.01:
                    raise Fault("BUG: cutter compensation has generated an invalid arc with mismatched"
                                f" radii r1 {r1:f} r2 {r2:f}", "comp bug")
                if q.sweep != 0.0 and self._endpoint is not None:
                    sweep = find_turn(*self._endpoint, q.c1, q.c2, q.turn, x, y)
                    if abs(sweep) > abs(q.sweep) + SWEEP_SLACK[self.units]:
                        raise Fault("Arc move in concave corner cannot be reached by the tool"
                                    " without gouging", "comp gouge")
            elif self._endpoint is not None:
                dot = q.d1 * (x - self._endpoint[0]) + q.d2 * (y - self._endpoint[1])
                if dot < 0.0:
                    what = "Straight traverse" if q.rapid else "Straight feed"
                    raise Fault(f"{what} in concave corner cannot be reached by the tool without"
                                " gouging", "comp gouge")
            q.e1, q.e2 = x, y
        out = self._dequeue()
        self._endpoint = (x, y)
        return out

    def _hold_line(self, e1, e2, e3, end, rapid, d1, d2) -> None:
        self._queue.append(_Held("line", e1, e2, self._full(end, e1, e2, e3), rapid, d1, d2))

    def _hold_arc(self, e1, e2, e3, end, c1, c2, turn, sweep) -> None:
        self._queue.append(_Held("arc", e1, e2, self._full(end, e1, e2, e3), c1=c1, c2=c2,
                                 turn=turn, sweep=sweep))

    def _front_arc(self) -> _Held | None:
        q = self._queue[0] if self._queue else None
        return q if isinstance(q, _Held) and q.kind == "arc" else None

    def _inside(self, turn: int) -> bool:
        """LinuxCNC's TOOL_INSIDE_ARC: the tool is on the centre's side of the arc."""
        return (self.side == "left" and turn > 0) or (self.side == "right" and turn < 0)

    # ---- straight moves -------------------------------------------------------------------------
    def line(self, end: Sequence[float], rapid: bool = False) -> list:
        end = tuple(float(v) for v in end)
        self.arc_not_allowed = False
        if not self.active:
            self._prog = self._cur = end
            return [Line(end, rapid)]
        return self._line_first(end, rapid) if self.first else self._line_next(end, rapid)

    def _line_first(self, end, rapid) -> list:
        cx, cy, _ = self._p(self._cur)
        px, py, pz = self._p(end)
        r = self.radius
        if math.hypot(px - cx, py - cy) <= r:
            raise Fault("Length of cutter compensation entry move is not greater than the tool radius",
                        "comp entry length")
        alpha = math.atan2(py - cy, px - cx) + (HALF_PI if self.side == "left" else -HALF_PI)
        ex, ey = px + r * math.cos(alpha), py + r * math.sin(alpha)
        self._endpoint = (cx, cy)
        self._hold_line(ex, ey, pz, end, rapid, math.cos(alpha), math.sin(alpha))
        self.first = False
        self._cur, self._prog = self._full(end, ex, ey, pz), end
        return []

    def _line_next(self, end, rapid) -> list:
        cx, cy, cz = self._p(self._cur)
        ox, oy, oz = self._p(self._prog)
        px, py, pz = self._p(end)
        r, left = self.radius, self.side == "left"
        out: list = []
        if px == ox and py == oy:  # no motion in the plane: held behind the previous move
            self._hold_line(cx, cy, pz, end, rapid, 0.0, 0.0)
            self._cur, self._prog = self._full(end, cx, cy, pz), end
            return out
        theta = math.atan2(cy - oy, cx - ox)
        alpha = math.atan2(py - oy, px - ox)
        if left:
            if theta < alpha:
                theta += TAU
            beta, gamma = theta - alpha - HALF_PI, HALF_PI
        else:
            if alpha < theta:
                alpha += TAU
            beta, gamma = alpha - theta - HALF_PI, -HALF_PI
        ex, ey = px + r * math.cos(alpha + gamma), py + r * math.sin(alpha + gamma)
        mx, my = ox + r * math.cos(alpha + gamma), oy + r * math.sin(alpha + gamma)
        prev_arc = self._front_arc()
        concave = beta < -SMALL or beta > math.pi + SMALL or (
            beta > math.pi - SMALL and prev_arc is not None
            and ((not left and prev_arc.turn > 0) or (left and prev_arc.turn < 0)))
        if not concave and beta > SMALL:  # outside corner: go around it
            out += self._move_endpoint_and_flush(cx, cy)
            if rapid:
                self._hold_line(mx, my, cz, end, True, 0.0, 0.0)
            else:
                self._hold_arc(mx, my, cz, end, ox, oy, -1 if left else 1, 0.0)
            out += self._dequeue()
            self._endpoint = (mx, my)
        elif concave:
            if prev_arc is None:  # line -> line: back up along the held line to the intersection
                half = (beta + math.pi) / 2.0
                if half == 0.0:
                    raise Fault("Zero degree inside corner is invalid for cutter compensation",
                                "comp zero corner")
                retreat = r / math.tan(half)
                out += self._move_endpoint_and_flush(cx + retreat * math.cos(theta + gamma),
                                                     cy + retreat * math.sin(theta + gamma))
            else:
                out += self._move_endpoint_and_flush(*self._arc_line_corner(prev_arc, ox, oy, px, py))
        else:  # straight on, or a tangent arc -> line
            out += self._dequeue()
            self._endpoint = (cx, cy)
        self._hold_line(ex, ey, pz, end, rapid, px - ox, py - oy)
        self._cur, self._prog = self._full(end, ex, ey, pz), end
        return out

    def _arc_line_corner(self, prev: _Held, ox, oy, px, py) -> tuple[float, float]:
        """Where the held (compensated) arc meets the offset of the new line."""
        r = self.radius
        oldrad = math.hypot(prev.c2 - prev.e2, prev.c1 - prev.e1)
        base = math.atan2(py - oy, px - ox)
        theta = base + HALF_PI if prev.turn > 0 else base - HALF_PI
        phi = math.atan2(prev.c2 - oy, prev.c1 - ox)
        inside = self._inside(prev.turn)
        d = (oldrad + r if inside else oldrad - r) * math.cos(theta - phi)
        ratio = (d - r if inside else d + r) / oldrad
        if ratio > 1.0 or ratio < -1.0:
            raise Fault("Arc to straight motion makes a corner the compensated tool can't fit in"
                        " without gouging", "comp gouge")
        turn_sign = 1.0 if prev.turn > 0 else -1.0
        if inside:
            angle = -turn_sign * math.acos(ratio) + theta + math.pi
        else:
            angle = turn_sign * math.acos(ratio) + theta + math.pi
        return prev.c1 + oldrad * math.cos(angle), prev.c2 + oldrad * math.sin(angle)

    # ---- arcs -----------------------------------------------------------------------------------
    def arc(self, end: Sequence[float], center: Sequence[float], turn: int) -> list:
        if self.arc_not_allowed:
            raise Fault("The move just after exiting cutter compensation mode must be straight, not"
                        " an arc", "comp exit arc")
        end = tuple(float(v) for v in end)
        c1, c2 = float(center[0]), float(center[1])
        if not self.active:
            self._prog = self._cur = end
            return [Arc(end, (c1, c2), turn)]
        return self._arc_first(end, c1, c2, turn) if self.first else self._arc_next(end, c1, c2, turn)

    def _arc_first(self, end, ccx, ccy, turn) -> list:
        cx, cy, _ = self._p(self._cur)
        ex, ey, ez = self._p(end)
        r = self.radius
        if math.hypot(ex - cx, ey - cy) <= r:
            raise Fault("Radius of cutter compensation entry arc is not greater than the tool radius",
                        "comp entry arc")
        if math.hypot(ccx - cx, ccy - cy) <= r and self._inside(turn):
            raise Fault("Tool radius not less than arc radius with comp", "comp arc radius")
        if self._inside(turn):
            gamma = math.atan2(ccy - ey, ccx - ex)
        else:
            gamma = math.atan2(ey - ccy, ex - ccx)
        self.first = False
        prog = end
        ex, ey = ex + r * math.cos(gamma), ey + r * math.sin(gamma)
        # the entry arc starts at the uncompensated point: its centre moves along the end's radius
        b_len = math.hypot(cy - ey, cx - ex) / 2.0
        ab = math.atan2(ccy - ey, ccx - ex)
        a_ang = math.atan2(cy - ey, cx - ex) - ab
        if abs(math.cos(a_ang)) < 1e-6:
            raise Fault("Tool radius not less than arc radius with comp", "comp arc radius")
        c_len = b_len / math.cos(a_ang)
        nx, ny = ex + c_len * math.cos(ab), ey + c_len * math.sin(ab)
        if abs(math.hypot(nx - ex, ny - ey) - math.hypot(nx - cx, ny - cy)) > SPIRAL_TOL[self.units]:
            raise Fault("Bug in tool radius comp", "comp bug")
        sweep = find_turn(cx, cy, nx, ny, turn, ex, ey)
        if self.orientation not in (0, 9):  # move the tool origin first, or the arc is not one
            self._hold_line(cx, cy, self._p(self._cur)[2], end, False, 0.0, 0.0)
            self._endpoint = (cx, cy)
        self._hold_arc(ex, ey, ez, end, nx, ny, turn, sweep)
        self._cur, self._prog = self._full(end, ex, ey, ez), prog
        return []

    def _arc_next(self, end, ccx, ccy, turn) -> list:
        ox, oy, _ = self._p(self._prog)
        cx, cy, cz = self._p(self._cur)
        ex, ey, ez = self._p(end)
        r, left = self.radius, self.side == "left"
        arc_radius = math.hypot(ccx - ex, ccy - ey)
        theta = math.atan2(cy - oy, cx - ox)
        theta = theta - HALF_PI if left else theta + HALF_PI
        delta = math.atan2(ccy - oy, ccx - ox)
        alpha = delta - HALF_PI if turn > 0 else delta + HALF_PI
        beta = theta - alpha if left else alpha - theta
        if beta > 1.5 * math.pi:
            beta -= TAU
        elif beta < -HALF_PI:
            beta += TAU
        inside = self._inside(turn)
        if inside:
            gamma = math.atan2(ccy - ey, ccx - ex)
            if arc_radius <= r:
                raise Fault("Tool radius not less than arc radius with comp", "comp arc radius")
        else:
            gamma = math.atan2(ey - ccy, ex - ccx)
            delta += math.pi
        nx, ny = ex + r * math.cos(gamma), ey + r * math.sin(gamma)
        sweep = find_turn(ox, oy, ccx, ccy, turn, ex, ey)
        out: list = []
        if beta < -SMALL or beta > math.pi + SMALL or (abs(beta - math.pi) < SMALL and not inside):
            prev_arc = self._front_arc()
            if prev_arc is None:
                mid = self._line_arc_corner(arc_radius, beta, theta, ccx, ccy, turn, inside)
            else:
                mid = self._arc_arc_corner(prev_arc, arc_radius, ccx, ccy, turn, inside)
            out += self._move_endpoint_and_flush(*mid)
        elif beta > SMALL:  # outside corner: an arc of the tool radius around it
            mx, my = ox + r * math.cos(delta), oy + r * math.sin(delta)
            out += self._dequeue()
            self._hold_arc(mx, my, cz, end, ox, oy, -1 if left else 1, 0.0)
            out += self._dequeue()
            self._endpoint = (mx, my)
        else:
            out += self._dequeue()
            self._endpoint = (cx, cy)
        self._hold_arc(nx, ny, ez, end, ccx, ccy, turn, sweep)
        self._cur, self._prog = self._full(end, nx, ny, ez), end
        return out

    def _line_arc_corner(self, arc_radius, beta, theta, ccx, ccy, turn, inside):
        """Where the held line's offset meets the offset arc (an inside line -> arc corner)."""
        r = self.radius
        cyy = arc_radius * math.sin(beta - HALF_PI)
        if inside:
            dist = arc_radius - r
            ratio = (cyy + r) / dist
        else:
            dist = arc_radius + r
            ratio = (cyy - r) / dist
        if ratio > 1.0 or ratio < -1.0:
            raise Fault("Arc move in concave corner cannot be reached by the tool without gouging",
                        "comp gouge")
        if inside:
            angle = theta + math.asin(ratio) if turn > 0 else theta - math.asin(ratio)
        else:
            angle = theta + math.pi - math.asin(ratio) if turn > 0 else theta + math.pi + math.asin(ratio)
        return ccx + dist * math.cos(angle), ccy + dist * math.sin(angle)

    def _arc_arc_corner(self, prev: _Held, arc_radius, ccx, ccy, turn, inside):
        """Where the held offset arc meets the new offset arc (an inside arc -> arc corner)."""
        r = self.radius
        oldrad = math.hypot(prev.c2 - prev.e2, prev.c1 - prev.e1)
        newrad = arc_radius - r if inside else arc_radius + r
        arc_cc = math.hypot(prev.c2 - ccy, prev.c1 - ccx)
        if oldrad == 0.0 or arc_cc == 0.0:
            raise Fault("Arc to arc motion is invalid because the arcs have the same center",
                        "comp same centre")
        a = (oldrad ** 2 + arc_cc ** 2 - newrad ** 2) / (2.0 * oldrad * arc_cc)
        if a > 1.0 or a < -1.0:
            raise Fault("Arc to arc motion makes a corner the compensated tool can't fit in without"
                        " gouging", "comp gouge")
        pullback = math.acos(a)
        cc_dir = math.atan2(ccy - prev.c2, ccx - prev.c1)
        if self._inside(prev.turn):
            direction = cc_dir + pullback if turn > 0 else cc_dir - pullback
        else:
            direction = cc_dir - pullback if turn > 0 else cc_dir + pullback
        return prev.c1 + oldrad * math.cos(direction), prev.c2 + oldrad * math.sin(direction)
