"""LinuxCNC tool tables (``T1 P1 D6.35 Z10 ;comment``) read into frozen records.

Interface
---------
``parse_tool_table(text, file="<tool table>") -> ToolTable``
    Parses the whole text of a table. ``file`` only names the source in errors.
``load_tool_table(path) -> ToolTable``
    Reads ``path`` (UTF-8, undecodable bytes replaced) and parses it; an unreadable file is an
    ``InputError`` naming the path.
``ToolTable.get(number) -> Tool | None``
    The tool a program's ``T<number>`` selects: the first line of the file with that tool number
    (LinuxCNC's non-random tool changer keeps every line, so a duplicated tool number's later lines
    are never found); ``None`` if the table has no such tool.
``ToolTable.tools``
    Every entry in file order; ``ToolTable.pockets`` maps LinuxCNC's internal pocket index (1, 2, ...
    in file order, what ``SET_TOOL_TABLE_ENTRY``'s first argument counts) to the tool, and
    ``ToolTable.index(number)`` is the pocket index of the tool ``get`` finds (None if absent).
``ToolTable.replace(number, **fields) -> ToolTable``
    A new table with that tool's fields changed (G10 L1/L10/L11 rewrite offsets and diameter);
    ``Fault("Requested tool 7 not found in the tool table")`` if the table has no such tool.

Units: every length (``diameter``, ``x`` ... ``w``) is stored as written, in the machine's length
units (mm in this project; LinuxCNC's stand-alone ``rs274`` without an INI file, which printed the
regression outputs, takes them as inches). LinuxCNC converts them into program units where it uses
them (G43's USE_TOOL_LENGTH_OFFSET, the G41/G42 radius): under G20 on a mm machine ``D6.35`` is a
0.25 in cutter. ``a``, ``b``, ``c`` are degrees, ``i`` and ``j`` (lathe front and back
angles) degrees, ``q`` the lathe orientation 0..9.

Format (LinuxCNC ``tooldata_read_entry``): one tool a line; everything after the first ``;`` is the
comment (kept verbatim without the line ending; ``None`` where nothing follows the ``;``); a line that
starts with ``;`` or is empty before its ``;`` is skipped. Words are a letter (any case) and a
number, separated by white space: ``T`` tool number and ``P`` pocket (integers), ``D`` diameter,
``X Y Z A B C U V W`` offsets, ``I J`` angles (reals) and ``Q`` orientation (integer). A missing word
takes LinuxCNC's default: 0 for every number, pocket 0; a line without ``T`` describes no tool and
is skipped. Where LinuxCNC prints "Unrecognized line skipped" (an unknown letter, a word that is not
a number, a pocket outside 0..1000) this module raises ``cnc.errors.InputError`` naming the file,
line and column of the offending word: a table the machine would silently read differently is
refused rather than guessed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from pathlib import Path

from cnc.errors import InputError
from cnc.gcode.fault import Fault

POCKETS_MAX = 1001  # LinuxCNC's CANON_POCKETS_MAX: pockets 0..1000

_REAL = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?\Z")
_INT = re.compile(r"[+-]?\d+\Z")
_INT_WORDS = {"T": "number", "P": "pocket", "Q": "q"}
_REAL_WORDS = {"D": "diameter", "X": "x", "Y": "y", "Z": "z", "A": "a", "B": "b", "C": "c",
               "U": "u", "V": "v", "W": "w", "I": "i", "J": "j"}


@dataclass(frozen=True)
class Tool:
    """One tool-table line: tool ``number``, ``pocket`` (the P word), diameter and offsets."""

    number: int
    pocket: int = 0
    diameter: float = 0.0
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    a: float = 0.0
    b: float = 0.0
    c: float = 0.0
    u: float = 0.0
    v: float = 0.0
    w: float = 0.0
    i: float = 0.0
    j: float = 0.0
    q: int = 0
    comment: str | None = None
    line: int = 0

    @property
    def radius(self) -> float:
        """Half the diameter: the G41/G42 compensation radius."""
        return self.diameter / 2.0

    @property
    def offsets(self) -> tuple[float, ...]:
        """(x, y, z, a, b, c, u, v, w): the tool offset G43 applies."""
        return (self.x, self.y, self.z, self.a, self.b, self.c, self.u, self.v, self.w)


@dataclass(frozen=True)
class ToolTable:
    """The tools of one table file, in file order."""

    tools: tuple[Tool, ...] = ()
    file: str = "<tool table>"
    _first: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        for tool in self.tools:
            self._first.setdefault(tool.number, tool)

    def get(self, number: int) -> Tool | None:
        """The first tool with ``number``, or None."""
        return self._first.get(number)

    def index(self, number: int) -> int | None:
        """LinuxCNC's 1-based pocket index of the tool ``get(number)`` returns, or None."""
        tool = self._first.get(number)
        return None if tool is None else next(k for k, t in enumerate(self.tools, 1) if t is tool)

    def replace(self, number: int, **fields) -> ToolTable:
        """A copy of the table with tool ``number``'s first entry changed (G10 L1/L10/L11)."""
        k = self.index(number)
        if k is None:
            raise Fault(f"Requested tool {number} not found in the tool table", "tool number")
        tools = list(self.tools)
        tools[k - 1] = replace(tools[k - 1], **fields)
        return ToolTable(tools=tuple(tools), file=self.file)

    @property
    def pockets(self) -> dict[int, Tool]:
        """LinuxCNC's non-random pocket index (1-based, file order) -> tool."""
        return {k + 1: t for k, t in enumerate(self.tools)}

    def __len__(self) -> int:
        return len(self.tools)


def _words(body: str):
    """(column, word) for each white-space separated word of ``body`` (1-based columns)."""
    for m in re.finditer(r"\S+", body):
        yield m.start() + 1, m.group()


def _parse_line(body: str, comment: str | None, file: str, lineno: int) -> Tool | None:
    values: dict[str, object] = {}
    for col, word in _words(body):
        letter, number = word[0].upper(), word[1:]
        def fail(why: str) -> InputError:
            return InputError(f"tool table: {why}", file=file, line=lineno, col=col, text=word,
                              rule="tool table word")
        if letter in _INT_WORDS:
            if not _INT.match(number):
                raise fail(f"{letter} needs a whole number, got {word!r}")
            values[_INT_WORDS[letter]] = int(number)
        elif letter in _REAL_WORDS:
            if not _REAL.match(number):
                raise fail(f"{letter} needs a number, got {word!r}")
            values[_REAL_WORDS[letter]] = float(number)
        else:
            raise fail(f"unknown word {word!r} (allowed: T P D X Y Z A B C U V W I J Q, ';' comment)")
        if letter == "P" and not 0 <= int(number) < POCKETS_MAX:
            raise fail(f"pocket {word!r} out of range 0..{POCKETS_MAX - 1}")
    if "number" not in values:
        return None
    return Tool(comment=comment, line=lineno, **values)  # type: ignore[arg-type]


def parse_tool_table(text: str, file: str = "<tool table>") -> ToolTable:
    """Parse a LinuxCNC tool table's text; see the module docstring for the rules."""
    tools: list[Tool] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        if raw.startswith(";"):
            continue
        body, sep, comment = raw.partition(";")
        if not body.strip():
            continue
        tool = _parse_line(body, comment if sep and comment else None, file, lineno)
        if tool is not None:
            tools.append(tool)
    return ToolTable(tools=tuple(tools), file=file)


def load_tool_table(path: str | Path) -> ToolTable:
    """Read and parse the tool table file at ``path``."""
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise InputError(f"cannot read tool table: {exc.strerror or exc}", file=str(path),
                         rule="tool table file") from None
    return parse_tool_table(text, file=str(path))
