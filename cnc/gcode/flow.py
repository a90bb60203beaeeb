"""Where the next line comes from: streaming, then O-word control flow once a program needs it.

A :class:`LineSource` yields ``(lineno, raw)``. A program without O-words or M98/M99 is streamed line by
line (memory independent of its length). The first O-word line or M98/M99 turns the rest of the file into
a :class:`Buffer` (that line first; no earlier line can be a jump target, as every target is itself an
O-word line) with an index of its O-word lines, and from then on the source follows a program counter:

- ``oN sub`` .. ``oN endsub`` define a subroutine (skipped when reached); ``oN call [a]..`` runs it with
  #1..#30 = the arguments; ``oN return [v]`` / ``oN endsub [v]`` return, ``#<_value>`` = v (0 without);
  a subroutine not in the program is read from ``name.ngc`` on the subroutine path;
- ``if/elseif/else/endif``, ``while/endwhile``, ``do/while``, ``repeat/endrepeat``, ``break``, ``continue``;
  blocks are matched by their O name, as LinuxCNC matches them;
- Fanuc ``O<n>`` .. ``M99`` subprograms called ``M98 P<n> L<k>`` (k times, parameters shared); an
  ``O<n>`` line before any other block is the program number.

A loop may run at most :data:`LOOP_BUDGET` iterations each time it is entered; one more is an error
naming the loop's line (a program that never ends must not hang the tool).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from cnc.gcode.lexer import _COMMENT_RE

LOOP_BUDGET = 100_000
"""Iterations one entry of a while/do/repeat loop (or the L count of an M98) may make."""

MAX_CALL_DEPTH = 200
"""Nested O calls / M98 calls allowed (deeper is an error: runaway recursion)."""

_O_LINE = re.compile(r"\s*(?:/\s*)?(?:[nN][\d.\s]*)?[oO]\s*(<[^>]*>|\d[\d\s]*)\s*([a-zA-Z\s]*)")
_M99 = re.compile(r"[mM]\s*0*99(?![\d.])")


class FlowError(Exception):
    """A control-flow fault; the interpreter turns it into an InputError at the current line."""


@dataclass
class Buffer:
    """The lines of one file from a point on, with the O-word lines indexed by name."""

    file: str
    lines: list[tuple[int, str]]
    where: dict[str, list[tuple[int, str]]] = field(default_factory=dict)   # name -> [(pos, keyword)]
    m99: list[int] = field(default_factory=list)
    do_end: set[int] = field(default_factory=set)         # positions of 'while' lines that end a 'do'

    def __post_init__(self) -> None:
        for pos, (_, raw) in enumerate(self.lines):
            m = _O_LINE.match(raw)
            if m:
                name = m.group(1)
                name = "".join(name.lower().split()) if name.startswith("<") else str(int("".join(name.split())))
                keyword = "".join(m.group(2).split()).lower()      # spaces mean nothing: 'end sub' is 'endsub'
                self.where.setdefault(name, []).append((pos, keyword))
            elif ("M" in raw or "m" in raw) and _M99.search(_COMMENT_RE.sub("", raw)):
                self.m99.append(pos)
        for entries in self.where.values():
            open_do = False
            for pos, kw in entries:
                if kw == "do":
                    open_do = True
                elif kw == "while" and open_do:
                    self.do_end.add(pos)
                    open_do = False

    def next(self, name: str, after: int, keywords: set[str]) -> int | None:
        """First position after ``after`` of an O-line named ``name`` with a keyword in ``keywords``."""
        for pos, kw in self.where.get(name, ()):
            if pos > after and kw in keywords:
                return pos
        return None

    def previous(self, name: str, before: int, keywords: set[str]) -> int | None:
        best = None
        for pos, kw in self.where.get(name, ()):
            if pos < before and kw in keywords:
                best = pos
        return best


@dataclass
class Call:
    """A running O call or M98: where to return, and for M98 the header and the repeats left."""

    buffer: Buffer
    return_pc: int
    fanuc: bool
    name: str
    header: int = 0
    left: int = 0


class LineSource:
    """The lines to run, in execution order; see the module docstring."""

    def __init__(self, lines: Iterable[str], file: str, path: tuple[str, ...] = ()) -> None:
        self._stream: Iterator[tuple[int, str]] | None = enumerate(lines, 1)
        self.file = file
        self.path = path
        self.buffer: Buffer | None = None
        self.main: Buffer | None = None
        self.pc = 0                       # buffer position of the next line
        self.pos = -1                     # buffer position of the current line
        self.now: Callable[[], tuple[int, str]] = lambda: (0, "")   # the line being run (streaming)
        self.calls: list[Call] = []
        self.loops: dict[tuple[int, int], int] = {}      # (buffer id, loop line) -> iterations so far
        self.repeats: dict[tuple[int, int], int] = {}    # (buffer id, repeat line) -> repeats left
        self._files: dict[str, Buffer] = {}

    def __iter__(self) -> Iterator[tuple[int, str]]:
        if self._stream is not None:
            yield from self._stream          # ends early once materialize() has taken the rest
        while self.buffer is not None:
            buf = self.buffer
            if self.pc >= len(buf.lines):
                if self.calls:
                    raise FlowError(f"end of {buf.file} inside subroutine {self.calls[-1].name}")
                return
            self.pos = self.pc
            self.pc += 1
            yield buf.lines[self.pos]

    # -- buffering -------------------------------------------------------------------------------
    def materialize(self) -> Buffer:
        """The current buffer; the first call reads the rest of the stream into one."""
        if self.buffer is None:
            rest = list(self._stream) if self._stream is not None else []
            self._stream = None
            self.buffer = self.main = Buffer(self.file, [self.now()] + rest)
            self.pos, self.pc = 0, 1
        return self.buffer

    def goto(self, pos: int) -> None:
        self.pc = pos

    def end_program(self) -> None:
        """M2/M30: nothing more runs (a call stack left open is not an error then)."""
        if self.buffer is not None:
            self.calls.clear()
            self.pc = len(self.buffer.lines)

    # -- subroutines -----------------------------------------------------------------------------
    def find_sub(self, name: str) -> tuple[Buffer, int]:
        """The buffer and line of ``oNAME sub``: this file, the main program, then NAME.ngc on the path."""
        for buf in (self.buffer, self.main):
            if buf is not None:
                pos = buf.next(name, -1, {"sub"})
                if pos is not None:
                    return buf, pos
        if name.startswith("<"):
            bare = name[1:-1]
            for d in self.path:
                for cand in (Path(d) / f"{bare}.ngc", Path(d) / f"{bare.upper()}.ngc"):
                    if cand.is_file():
                        buf = self._load(cand)
                        pos = buf.next(name, -1, {"sub"})
                        if pos is None:
                            raise FlowError(f"{cand} does not define O{name} sub")
                        return buf, pos
        where = f" (searched {', '.join(self.path)})" if name.startswith("<") and self.path else ""
        raise FlowError(f"subroutine O{name} is not defined{where}")

    def _load(self, path: Path) -> Buffer:
        from cnc.gcode.program import read_lines
        key = str(path)
        if key not in self._files:
            self._files[key] = Buffer(key, list(enumerate(read_lines(path), 1)))
        return self._files[key]

    def call(self, buf: Buffer, sub_pos: int, name: str, fanuc: bool = False, left: int = 0) -> None:
        if len(self.calls) >= MAX_CALL_DEPTH:
            raise FlowError(f"calls nested deeper than {MAX_CALL_DEPTH} (runaway recursion?)")
        self.calls.append(Call(self.buffer, self.pc, fanuc, name, sub_pos, left))
        self.buffer, self.pc = buf, sub_pos + 1

    def ret(self) -> Call:
        c = self.calls.pop()
        self.buffer, self.pc = c.buffer, c.return_pc
        return c

    # -- loops -----------------------------------------------------------------------------------
    def count(self, loop_pos: int, what: str) -> None:
        """One more iteration of the loop at ``loop_pos``; past the budget a FlowError."""
        key = (id(self.buffer), loop_pos)
        n = self.loops.get(key, 0) + 1
        if n > LOOP_BUDGET:
            line = self.buffer.lines[loop_pos][0]
            raise FlowError(f"{what} at line {line} ran {LOOP_BUDGET} iterations without ending "
                            "(the loop budget; an endless loop?)")
        self.loops[key] = n

    def leave(self, loop_pos: int) -> None:
        self.loops.pop((id(self.buffer), loop_pos), None)
