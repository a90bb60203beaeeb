"""RS274NGC lines with parameters, expressions and O-words, read as LinuxCNC reads them.

A line that uses ``#``, ``[ ]`` or an ``O`` word outside comments is read here (every other line takes the
plain lexer of :mod:`cnc.gcode.lexer`); the result is the same word list the interpreter runs, plus the
line's parameter assignments and its O-word:

- outside comments, whitespace is removed and letters are lower-cased (``#<Tool Dia>`` is ``#<tooldia>``);
- a word value is a number, ``#n`` / ``#<name>`` (``##1`` is indirect), ``[expression]`` or a function,
  and ``+``/``-`` before any of them;
- expressions: binary operators by LinuxCNC's precedence, highest first ``**``; ``* / MOD``; ``+ -``;
  ``EQ NE GT GE LT LE``; ``AND OR XOR``; left to right within one level. ``EQ``/``NE`` compare within
  1e-4 as LinuxCNC does; ``MOD`` is never negative (``fmod`` plus ``|b|``); functions ``ABS ACOS ASIN
  COS EXP FIX FUP LN ROUND SIN SQRT TAN`` (angles in degrees), ``ATAN[a]/[b]`` (atan2 in degrees) and
  ``EXISTS[#<name>]``;
- ``#n=value`` / ``#<name>=value`` are collected; the interpreter applies them after the whole line is
  read (a word on the line still sees the old value).

Every fault (unknown function, division by zero, unset named parameter, unclosed bracket ...) is an
InputError naming the line and the column of the offending character in the source line.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass

from cnc.errors import InputError

EQUAL_TOLERANCE = 1e-4
"""|a - b| below which EQ is true and NE false (LinuxCNC's TOLERANCE_EQUAL)."""

_LEVEL = {"**": 6, "*": 5, "/": 5, "mod": 5, "+": 4, "-": 4,
          "eq": 3, "ne": 3, "gt": 3, "ge": 3, "lt": 3, "le": 3, "and": 2, "or": 2, "xor": 2}
_WORD_OPS = ("mod", "eq", "ne", "gt", "ge", "lt", "le", "and", "xor", "or")
_FUNCTIONS = ("abs", "acos", "asin", "atan", "cos", "exists", "exp", "fix", "fup", "ln", "round", "sin",
              "sqrt", "tan")
O_KEYWORDS = ("sub", "endsub", "call", "return", "if", "elseif", "else", "endif", "while", "endwhile",
              "do", "repeat", "endrepeat", "break", "continue")


class ParamError(Exception):
    """A parameter access refused by the store (read-only, out of range, unset)."""


Value = float | Callable[[], float]
"""A compiled value: a constant, or a function of the parameters read when the line runs."""


@dataclass
class OWord:
    """An O-word line: ``name`` (``"100"`` or ``"<name>"`` lower-case), keyword (``""`` for a Fanuc
    program number ``O100``) and the compiled ``[expr]`` values after the keyword. ``O[expr] call`` and
    ``O#n call`` compute the number when the call runs: ``number`` holds it (``name`` is ``""`` then)."""

    name: str
    keyword: str
    args: list[Value]
    number: Value | None = None


@dataclass
class Compiled:
    """A line compiled once (:meth:`Reader.compile`): words with compiled values, assignments, O-word."""

    words: list[tuple[str, Value, int]]            # (LETTER, value, index of the letter)
    assigns: list[tuple[int | str | Callable[[], float], Value, int]]
    oword: OWord | None
    block_delete: bool
    text: str = ""                                 # the squeezed text it was compiled from


@dataclass
class NgcLine:
    """A line evaluated: words ``(LETTER, number text)``, assignments ``(key, value)`` (key an int or a
    lower-case name), the O-word or None, and whether it starts with ``/``."""

    words: list[tuple[str, str]]
    assigns: list[tuple[int | str, float]]
    oword: OWord | None
    block_delete: bool


_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)")
_CACHE_SIZE = 4096
_LITERAL_AFTER = frozenset("#no<.0123456789")
_CONSTANT = re.compile(r"(?<![#no<.\d])(\d+\.?\d*|\.\d+)(?![^<>]*>)")
"""The numbers of a squeezed line that are constants of its shape: not a parameter number (``#12``),
the N or O number, nor inside a ``<name>``; :meth:`Reader._compile` makes the same choice."""
_O_LINE = re.compile(r"/?(?:n[\d.]*)?o")


class Reader:
    """Compiles a line's text (comments blanked) once and evaluates it against a parameter store.

    ``get(key) -> float`` reads a parameter (raises ParamError), ``exists(key) -> bool`` tests one.
    A line is compiled by its shape: its text with the constants (:data:`_CONSTANT`) taken out, which
    the compiled line reads from ``self.consts`` when it runs. Lines that differ only in their numbers
    (a loop body, or a CAM program's moves written with expressions) share one compiled form (up to
    4096 shapes are kept), so evaluation is the per-line cost. O-word lines are compiled by their text.
    An error of a shared form is located by compiling that line's own text again.
    """

    def __init__(self, get: Callable[[int | str], float], exists: Callable[[int | str], bool]) -> None:
        self.get = get
        self.exists = exists
        self.cache: dict[str, Compiled] = {}      # shape -> compiled form
        self.lines: dict[str, tuple] = {}          # line text -> (form, its constants, squeezed text, shared)
        self.code = self.raw = self.file = ""
        self.lineno = 0
        self.consts: list[float] = []
        self.shared = False                 # the line being compiled is a shape (constants as slots)
        self.slots = 0

    # -- entry points ----------------------------------------------------------------------------
    def line(self, code: str, raw: str, file: str, lineno: int) -> NgcLine:
        """Compile (or reuse) and evaluate the comment-free line ``code`` (same columns as ``raw``)."""
        self.code, self.raw, self.file, self.lineno = code, raw, file, lineno
        seen = self.lines.get(code)
        if seen is not None:                               # this very text again (a loop body)
            c, self.consts, s, shared = seen
        else:
            s = "".join(code.split()).lower()
            if _O_LINE.match(s) is None:
                parts = _CONSTANT.split(s)
                key = "\x00".join(parts[0::2])
                self.consts = [float(v) for v in parts[1::2]]
                shared = True
            else:
                key, shared = s, False
            c = self.cache.get(key)
            if c is None:
                c = self._compile(code, shared)
                if len(self.cache) >= _CACHE_SIZE:
                    self.cache.clear()
                self.cache[key] = c
            if len(self.lines) >= _CACHE_SIZE:
                self.lines.clear()
            self.lines[code] = (c, self.consts, s, shared)
        try:
            return self._evaluate(c)
        except InputError:
            if c.text == s:
                raise
            return self._evaluate(self._compile(code, shared))   # locate it in this line's own text

    def _evaluate(self, c: Compiled) -> NgcLine:
        """Run a compiled line against the parameters and ``self.consts``."""
        words = []
        for letter, v, at in c.words:
            if v.__class__ is str:                         # the N word's text
                words.append((letter, v))
                continue
            if v.__class__ is not float:
                v = v()
                if v - v != 0.0:
                    raise self.fail(f"{letter} value is not a finite number", at, "number range")
            words.append((letter, repr(v)))
        assigns = []
        for key, v, at in c.assigns:
            if callable(key):
                key = self._index(key(), at)
            assigns.append((key, v if v.__class__ is float else v()))
        return NgcLine(words, assigns, c.oword, c.block_delete)

    def values(self, args: list[Value], raw: str, file: str, lineno: int) -> list[float]:
        """Evaluate an O-word's compiled arguments (errors located in ``raw`` at ``lineno``)."""
        if self.raw is not raw:
            self.code, self.raw, self.file, self.lineno = raw, raw, file, lineno
        return [v if v.__class__ is float else v() for v in args]

    # -- errors ----------------------------------------------------------------------------------
    def fail(self, message: str, at: int, rule: str = "expression syntax") -> InputError:
        """An InputError at the ``at``-th character of the squeezed text (its column in the source)."""
        k = -1
        col = len(self.code) + 1
        for pos, ch in enumerate(self.code):
            if not ch.isspace():
                k += 1
                if k == at:
                    col = pos + 1
                    break
        return InputError(message, file=self.file, line=self.lineno, col=col, text=self.raw.rstrip("\r\n"),
                          rule=rule)

    # -- compiler --------------------------------------------------------------------------------
    def _compile(self, code: str, shared: bool = False) -> Compiled:
        """Compile the line; ``shared``: its constants (:data:`_CONSTANT`) become slots of ``consts``."""
        s = self.s = "".join(code.split()).lower()
        self.shared, self.slots = shared, 0
        self.n = len(s)
        self.i = 0
        block_delete = False
        if s.startswith("/"):
            block_delete = True
            self.i = 1
        words: list = []
        assigns: list = []
        if self.i < self.n and s[self.i] == "n":
            j = self.i + 1
            while j < self.n and (s[j].isdigit() or s[j] == "."):
                j += 1
            words.append(("N", s[self.i + 1:j].split(".")[0] or "x", self.i))
            self.i = j
        if self.i < self.n and s[self.i] == "o":
            return Compiled([], [], self._oword(), block_delete, s)
        while self.i < self.n:
            c = s[self.i]
            if c == "#":
                assigns.append(self._assignment())
            elif "a" <= c <= "z" or c == "@" or c == "^":
                if c == "o":
                    self._typo_o(words)
                at = self.i
                self.i += 1
                if self.i >= self.n:
                    raise self.fail(f"letter {c.upper()} without a number", at, "word syntax")
                v = self.value()
                if v.__class__ is float and v - v != 0.0:
                    raise self.fail(f"{c.upper()} value is not a finite number", at, "number range")
                words.append((c.upper(), v, at))
            else:
                raise self.fail(f"unexpected character {self.raw_char(self.i)!r}", self.i, "syntax")
        return Compiled(words, assigns, None, block_delete, s)

    def raw_char(self, at: int) -> str:
        k = -1
        for ch in self.code:
            if not ch.isspace():
                k += 1
                if k == at:
                    return ch
        return "end of line"

    def _typo_o(self, words) -> None:
        prev = words[-1] if words else None
        hint = ""
        if prev is not None:
            shown = prev[1] if prev[1].__class__ is str else (f"{prev[1]:g}" if prev[1].__class__ is float else "..")
            hint = f" (after {prev[0]}{shown}: the letter O typed for a zero?)"
        raise self.fail("O word in the middle of a block: an O-word must start its line" + hint, self.i,
                        "O-word position")

    def _oword(self) -> OWord:
        start = self.i
        self.i += 1
        s = self.s
        number = None
        if self.i < self.n and s[self.i] == "<":
            name = "<" + self._bracketed_name("named O-word", "O-word syntax") + ">"
        elif self.i < self.n and s[self.i] in "[#":
            name, number = "", self.value()
            if not s.startswith("call", self.i):
                raise self.fail("a computed O-word number (O[...] or O#) works only with call", start,
                                "O-word syntax")
        else:
            j = self.i
            while j < self.n and s[j].isdigit():
                j += 1
            if j == self.i:
                raise self.fail("O without a number or <name>", start, "O-word syntax")
            name = str(int(s[self.i:j]))
            self.i = j
        for kw in _KEYWORDS_LONGEST_FIRST:
            if s.startswith(kw, self.i):
                self.i += len(kw)
                args = []
                while self.i < self.n:
                    if s[self.i] != "[":
                        raise self.fail("expected '[' starting an expression", self.i, "O-word syntax")
                    args.append(self.value())
                return OWord(name, kw, args, number)
        if self.i < self.n:
            raise self.fail(f"unknown O-word keyword after O{name}", self.i, "O-word syntax")
        return OWord(name, "", [])

    def _bracketed_name(self, what: str, rule: str) -> str:
        """At '<': the text up to the next '>' (the position moves past it); ``what`` names it in the error."""
        end = self.s.find(">", self.i)
        if end < 0:
            raise self.fail(f"{what} not terminated: '<' without '>'", self.i, rule)
        name = self.s[self.i + 1:end]
        self.i = end + 1
        return name

    def _assignment(self):
        at = self.i
        key = self._param_key()
        if self.i >= self.n or self.s[self.i] != "=":
            raise self.fail("expected '=' after the parameter of an assignment", self.i, "parameter setting")
        self.i += 1
        if self.i >= self.n:
            raise self.fail("no value after '=' in a parameter setting", at, "parameter setting")
        return key, self.value(), at

    def _index(self, v: float, at: int) -> int:
        if not abs(v) < 1e9:
            raise self.fail(f"parameter number {v:g} out of range", at, "parameter syntax")
        k = round(v)
        if abs(v - k) > 1e-4:
            raise self.fail(f"parameter number {v:g} is not a whole number", at, "parameter syntax")
        return int(k)

    def _param_key(self):
        """After '#': a name ``<...>``, a parameter number, or a function giving one (``##1``, ``#[..]``)."""
        at = self.i
        self.i += 1
        s = self.s
        if self.i < self.n and s[self.i] == "<":
            name = self._bracketed_name("named parameter", "named parameter")
            if not name:
                raise self.fail("empty parameter name '#<>'", self.i - 2, "named parameter")
            return name
        if self.i >= self.n:
            raise self.fail("'#' without a parameter number", at, "parameter syntax")
        v = self.value()
        if v.__class__ is float:
            return self._index(v, at)
        index = self._index
        return lambda: index(v(), at)

    def _reader(self, key, at: int) -> Callable[[], float]:
        get, fail = self.get, self.fail

        def read() -> float:
            k = key() if callable(key) else key
            try:
                return get(k)
            except ParamError as exc:
                raise fail(str(exc), at, "parameter") from None
        return read

    def value(self) -> Value:
        """A value at the cursor: number, parameter, [expression], function, or +/- one of them."""
        s, i = self.s, self.i
        if i >= self.n:
            raise self.fail("value expected", i)
        c = s[i]
        if c == "[":
            return self._bracket()
        if c == "#":
            key = self._param_key()
            return self._reader(key, i)
        if c in "+-" and i + 1 < self.n and (self.shared or not (s[i + 1].isdigit() or s[i + 1] == ".")):
            self.i += 1
            v = self.value()
            if c == "+":
                return v
            return -v if v.__class__ is float else (lambda: -v())
        if "a" <= c <= "z":
            return self._function()
        m = _NUMBER.match(s, i)
        if m is None:
            raise self.fail(f"number expected, found {self.raw_char(i)!r}", i, "number syntax")
        self.i = m.end()
        if self.shared and (i == 0 or s[i - 1] not in _LITERAL_AFTER):
            slot, reader = self.slots, self
            self.slots += 1
            return lambda: reader.consts[slot]
        return float(m.group())

    def _bracket(self) -> Value:
        """``[ expr ]``: operands and operators reduced by precedence (left-associative)."""
        open_at = self.i
        self.i += 1
        values = [self.value()]
        ops: list[tuple[str, int]] = []
        while True:
            if self.i >= self.n:
                raise self.fail("unclosed '[': ']' missing", open_at, "expression syntax")
            if self.s[self.i] == "]":
                self.i += 1
                break
            op, at = self._operator()
            while ops and _LEVEL[ops[-1][0]] >= _LEVEL[op]:
                self._reduce(values, ops)
            ops.append((op, at))
            values.append(self.value())
        while ops:
            self._reduce(values, ops)
        return values[0]

    def _operator(self) -> tuple[str, int]:
        s, i = self.s, self.i
        if s.startswith("**", i):
            self.i += 2
            return "**", i
        if s[i] in "*/+-":
            self.i += 1
            return s[i], i
        for w in _WORD_OPS:
            if s.startswith(w, i):
                self.i += len(w)
                return w, i
        raise self.fail(f"unknown operator at {self.raw_char(i)!r}", i, "expression syntax")

    def _reduce(self, values: list, ops: list[tuple[str, int]]) -> None:
        op, at = ops.pop()
        b = values.pop()
        a = values.pop()
        binary = self._binary
        if a.__class__ is float and b.__class__ is float:
            try:
                values.append(binary(op, a, b, at))          # constant folding
                return
            except InputError:
                pass                                          # the fault happens when the line runs
        fa = a if callable(a) else (lambda: a)
        fb = b if callable(b) else (lambda: b)
        fast = _FAST_OPS.get(op)
        if fast is not None:
            values.append(lambda: fast(fa(), fb()))
        else:
            values.append(lambda: binary(op, fa(), fb(), at))

    def _binary(self, op: str, a: float, b: float, at: int) -> float:
        try:
            return self._checked_binary(op, a, b, at)
        except (ValueError, OverflowError):              # e.g. MOD or ** of an infinite operand
            raise self.fail(f"{op.upper()} of a number that is not finite", at, "number range") from None

    def _checked_binary(self, op: str, a: float, b: float, at: int) -> float:
        if op == "/":
            if b == 0.0:
                raise self.fail("division by zero", at, "division by zero")
            return a / b
        if op == "mod":
            if b == 0.0:
                raise self.fail("MOD by zero", at, "division by zero")
            r = math.fmod(a, b)
            return r + abs(b) if r < 0.0 else r
        if op == "**":
            if a < 0.0 and b != math.floor(b):
                raise self.fail("negative number raised to a non-integer power", at, "power domain")
            if a == 0.0 and b < 0.0:
                raise self.fail("zero raised to a negative power", at, "division by zero")
            try:
                return math.pow(a, b)
            except OverflowError:
                raise self.fail("power overflows", at, "power domain") from None
        return _FAST_OPS[op](a, b)

    def _function(self) -> Value:
        s, at = self.s, self.i
        name = next((f for f in _FUNCTIONS if s.startswith(f, at)), None)
        if name is None:
            raise self.fail(f"unknown word or function starting with {s[at]!r}", at, "unknown function")
        self.i += len(name)
        if self.i >= self.n or s[self.i] != "[":
            raise self.fail(f"'[' expected after {name.upper()}", self.i, "function syntax")
        if name == "exists":
            return self._exists()
        arg = self._bracket()
        if name == "atan":
            if not s.startswith("/[", self.i):
                raise self.fail("ATAN needs two arguments: ATAN[y]/[x]", self.i, "function syntax")
            self.i += 1
            x = self._bracket()
            if arg.__class__ is float and x.__class__ is float:
                return math.degrees(math.atan2(arg, x))
            fy = arg if callable(arg) else (lambda: arg)
            fx = x if callable(x) else (lambda: x)
            return lambda: math.degrees(math.atan2(fy(), fx()))
        unary = self._unary
        if arg.__class__ is float:
            try:
                return unary(name, arg, at)
            except InputError:
                pass
            return lambda: unary(name, arg, at)
        if name == "abs":
            return lambda: abs(arg())
        return lambda: unary(name, arg(), at)

    def _exists(self) -> Value:
        open_at = self.i
        self.i += 1
        if self.i >= self.n or self.s[self.i] != "#":
            raise self.fail("EXISTS needs a parameter: '#' expected", self.i, "function syntax")
        key = self._param_key()
        if self.i >= self.n or self.s[self.i] != "]":
            raise self.fail("']' expected after the parameter of EXISTS", self.i if self.i < self.n else open_at,
                            "function syntax")
        self.i += 1
        exists = self.exists
        return lambda: 1.0 if exists(key() if callable(key) else key) else 0.0

    def _unary(self, name: str, v: float, at: int) -> float:
        if name in ("acos", "asin"):
            if not -1.0 <= v <= 1.0:
                raise self.fail(f"argument {v:g} to {name.upper()} out of range [-1, 1]", at, "function domain")
            return math.degrees(math.acos(v) if name == "acos" else math.asin(v))
        if name == "exp":
            try:
                return math.exp(v)
            except OverflowError:
                raise self.fail(f"EXP[{v:g}] overflows", at, "function domain") from None
        if name == "ln":
            if v <= 0.0:
                raise self.fail(f"LN of zero or a negative number ({v:g})", at, "function domain")
            return math.log(v)
        if name == "sqrt":
            if v < 0.0:
                raise self.fail(f"SQRT of a negative number ({v:g})", at, "function domain")
            return math.sqrt(v)
        if v - v != 0.0 and name != "abs":
            raise self.fail(f"{name.upper()} of a number that is not finite", at, "function domain")
        return _FAST_FUNCTIONS[name](v)


def _round(v: float) -> float:
    """LinuxCNC's ROUND: halves away from zero."""
    return float(math.floor(v + 0.5) if v >= 0.0 else -math.floor(-v + 0.5))


_FAST_OPS: dict[str, Callable[[float, float], float]] = {
    "+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b,
    "eq": lambda a, b: 1.0 if abs(a - b) < EQUAL_TOLERANCE else 0.0,
    "ne": lambda a, b: 0.0 if abs(a - b) < EQUAL_TOLERANCE else 1.0,
    "gt": lambda a, b: 1.0 if a > b else 0.0, "ge": lambda a, b: 1.0 if a >= b else 0.0,
    "lt": lambda a, b: 1.0 if a < b else 0.0, "le": lambda a, b: 1.0 if a <= b else 0.0,
    "and": lambda a, b: 0.0 if a == 0.0 or b == 0.0 else 1.0,
    "or": lambda a, b: 1.0 if a != 0.0 or b != 0.0 else 0.0,
    "xor": lambda a, b: 1.0 if (a == 0.0) != (b == 0.0) else 0.0,
}
"""Binary operators that cannot fail (``/``, ``MOD`` and ``**`` are checked in ``Reader._binary``)."""

_FAST_FUNCTIONS: dict[str, Callable[[float], float]] = {
    "abs": abs, "cos": lambda v: math.cos(math.radians(v)), "sin": lambda v: math.sin(math.radians(v)),
    "tan": lambda v: math.tan(math.radians(v)), "fix": lambda v: float(math.floor(v)),
    "fup": lambda v: float(math.ceil(v)), "round": _round,
}
"""Functions defined for every finite argument (``Reader._unary`` checks the argument first)."""

_KEYWORDS_LONGEST_FIRST = sorted(O_KEYWORDS, key=len, reverse=True)


def split_comments(raw: str, file: str, lineno: int) -> tuple[str, list[str]]:
    """``raw`` with every comment blanked to spaces (columns kept) and the ``( )`` comment bodies.

    Unbalanced or nested parentheses raise the plain lexer's InputError."""
    from cnc.gcode.lexer import _COMMENT_RE, strip_comments
    out: list[str] = []
    bodies: list[str] = []
    pos = 0
    for m in _COMMENT_RE.finditer(raw):
        tok = m.group(0)
        if tok in ("(", ")"):
            strip_comments(raw, file, lineno)            # raises the located error
        out.append(raw[pos:m.start()])
        out.append(" " * len(tok))
        pos = m.end()
        if tok[0] == ";":
            break
        bodies.append(m.group(1))
    out.append(raw[pos:])
    return "".join(out), bodies


_FORMAT = re.compile(r"%(d|f|\.\d+f|lf)")
_PARAM_REF = re.compile(r"#(<[^>]*>|\d+)")


def substitute(text: str, get: Callable[[int | str], float]) -> str:
    """A (PRINT,...)/(DEBUG,...) text with each ``#n`` / ``#<name>`` replaced by its value, printed as
    LinuxCNC prints it: ``%lf`` (6 decimals) unless a ``%d``, ``%f`` (4 decimals) or ``%.Nf`` comes
    before it: right before one parameter it formats that one, elsewhere every later one of the text.
    An unset parameter prints ``######``."""
    line_fmt = "%.6f"
    out: list[str] = []
    pos = 0
    n = len(text)
    while pos < n:
        m = _FORMAT.match(text, pos) if text[pos] == "%" else None
        if m:
            spec = {"d": "%.0f", "f": "%.4f", "lf": "%.6f"}.get(m.group(1), "%" + m.group(1))
            pos = m.end()
            ref = _PARAM_REF.match(text, pos)
            if ref:
                out.append(_show(get, ref.group(1), spec))
                pos = ref.end()
            else:
                line_fmt = spec
                while pos < n and text[pos] == " ":
                    pos += 1
            continue
        ref = _PARAM_REF.match(text, pos) if text[pos] == "#" else None
        if ref:
            out.append(_show(get, ref.group(1), line_fmt))
            pos = ref.end()
            continue
        out.append(text[pos])
        pos += 1
    return "".join(out)


def _show(get, ref: str, spec: str) -> str:
    key: int | str = "".join(ref[1:-1].lower().split()) if ref.startswith("<") else int(ref)
    try:
        return spec % get(key)
    except ParamError:
        return "######"
