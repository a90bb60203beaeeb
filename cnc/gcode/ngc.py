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


@dataclass
class OWord:
    """An O-word line: ``name`` (``"100"`` or ``"<name>"`` lower-case), keyword (``""`` for a Fanuc
    program number ``O100``), the text after the keyword (condition, arguments) and its columns."""

    name: str
    keyword: str
    rest: str
    cols: list[int]


@dataclass
class NgcLine:
    """A line read by :func:`read_line`: words ``(LETTER, number text)``, assignments ``(key, value)``
    (key an int or a lower-case name), the O-word or None, and whether it starts with ``/``."""

    words: list[tuple[str, str]]
    assigns: list[tuple[int | str, float]]
    oword: OWord | None
    block_delete: bool


class Reader:
    """Reads one line's text (comments removed) against a parameter store.

    ``get(key) -> float`` reads a parameter (raises ParamError), ``exists(key) -> bool`` tests one.
    """

    def __init__(self, get: Callable[[int | str], float], exists: Callable[[int | str], bool]) -> None:
        self.get = get
        self.exists = exists

    # -- entry points ----------------------------------------------------------------------------
    def line(self, text: str, cols: list[int], raw: str, file: str, lineno: int) -> NgcLine:
        """Read a comment-free line ``text`` (``cols[i]`` = 1-based column in ``raw`` of ``text[i]``)."""
        self._start(text, cols, raw, file, lineno)
        s = self.s
        block_delete = False
        if s.startswith("/"):
            block_delete = True
            self.i = 1
        words: list[tuple[str, str]] = []
        assigns: list[tuple[int | str, float]] = []
        oword = None
        if self.i < self.n and s[self.i] == "n":
            j = self.i + 1
            while j < self.n and (s[j].isdigit() or s[j] == "."):
                j += 1
            words.append(("N", s[self.i + 1:j].split(".")[0] or "x"))
            self.i = j
        if self.i < self.n and s[self.i] == "o":
            oword = self._oword()
            return NgcLine(words, assigns, oword, block_delete)
        while self.i < self.n:
            c = s[self.i]
            if c == "#":
                assigns.append(self._assignment())
            elif "a" <= c <= "z":
                if c == "o":
                    self._typo_o(words)
                col = self.i
                self.i += 1
                if self.i >= self.n:
                    raise self.fail(f"letter {c.upper()} without a number", col)
                v = self.value()
                if not math.isfinite(v):
                    raise self.fail(f"{c.upper()} value is not a finite number", col, "number range")
                words.append((c.upper(), repr(v)))
            else:
                raise self.fail(f"unexpected character {raw[self.cols[self.i] - 1]!r}", self.i)
        return NgcLine(words, assigns, oword, block_delete)

    def expression_list(self, text: str, cols: list[int], raw: str, file: str, lineno: int) -> list[float]:
        """Values of a sequence of ``[expr]`` (O-word call arguments, conditions)."""
        self._start(text, cols, raw, file, lineno)
        out = []
        while self.i < self.n:
            if self.s[self.i] != "[":
                raise self.fail("expected '[' starting an expression", self.i)
            out.append(self.value())
        return out

    # -- machinery -------------------------------------------------------------------------------
    def _start(self, text, cols, raw, file, lineno) -> None:
        self.s, self.cols, self.raw, self.file, self.lineno = text, cols, raw, file, lineno
        self.i, self.n = 0, len(text)

    def fail(self, message: str, at: int, rule: str = "expression syntax") -> InputError:
        col = self.cols[at] if at < len(self.cols) else (self.cols[-1] + 1 if self.cols else 1)
        return InputError(message, file=self.file, line=self.lineno, col=col, text=self.raw.rstrip("\r\n"),
                          rule=rule)

    def _typo_o(self, words) -> None:
        prev = words[-1] if words else None
        hint = (f" (after {prev[0]}{prev[1]}: the letter O typed for a zero?)" if prev else "")
        raise self.fail("O word in the middle of a block: an O-word must start its line" + hint, self.i,
                        "O-word position")

    def _oword(self) -> OWord:
        start = self.i
        self.i += 1
        s = self.s
        if self.i < self.n and s[self.i] == "<":
            end = s.find(">", self.i)
            if end < 0:
                raise self.fail("named O-word not terminated: '<' without '>'", self.i)
            name = s[self.i:end + 1]
            self.i = end + 1
        else:
            j = self.i
            while j < self.n and s[j].isdigit():
                j += 1
            if j == self.i:
                if j < self.n and s[j] in "#[":
                    name = str(int(self.value()))
                    j = self.i
                else:
                    raise self.fail("O without a number or <name>", start, "O-word syntax")
            else:
                name = str(int(s[self.i:j]))
            self.i = j
        for kw in sorted(O_KEYWORDS, key=len, reverse=True):
            if s.startswith(kw, self.i):
                self.i += len(kw)
                return OWord(name, kw, s[self.i:], self.cols[self.i:])
        if self.i < self.n:
            raise self.fail(f"unknown O-word keyword after O{name}", self.i, "O-word syntax")
        return OWord(name, "", "", [])

    def _assignment(self) -> tuple[int | str, float]:
        at = self.i
        key = self._param_key()
        if self.i >= self.n or self.s[self.i] != "=":
            raise self.fail("expected '=' after the parameter of an assignment", self.i, "parameter setting")
        self.i += 1
        if self.i >= self.n:
            raise self.fail("no value after '=' in a parameter setting", at, "parameter setting")
        return key, self.value()

    def _param_key(self) -> int | str:
        """After '#': a name ``<...>`` or the number of a numbered parameter (itself a value)."""
        at = self.i
        self.i += 1
        s = self.s
        if self.i < self.n and s[self.i] == "<":
            end = s.find(">", self.i)
            if end < 0:
                raise self.fail("named parameter not terminated: '<' without '>'", self.i, "named parameter")
            name = s[self.i + 1:end]
            if not name:
                raise self.fail("empty parameter name '#<>'", self.i, "named parameter")
            self.i = end + 1
            return name
        if self.i >= self.n:
            raise self.fail("'#' without a parameter number", at, "parameter syntax")
        v = self.value()
        k = round(v)
        if abs(v - k) > 1e-4:
            raise self.fail(f"parameter number {v:g} is not a whole number", at, "parameter syntax")
        return int(k)

    def _read(self, key: int | str, at: int) -> float:
        try:
            return self.get(key)
        except ParamError as exc:
            raise self.fail(str(exc), at, "parameter") from None

    def value(self) -> float:
        """A real value at the cursor: number, parameter, [expression], function, or +/- one of them."""
        s, i = self.s, self.i
        if i >= self.n:
            raise self.fail("value expected", i)
        c = s[i]
        if c == "[":
            return self._bracket()
        if c == "#":
            key = self._param_key()
            return self._read(key, i)
        if c in "+-" and i + 1 < self.n and not (s[i + 1].isdigit() or s[i + 1] == "."):
            self.i += 1
            v = self.value()
            return -v if c == "-" else v
        if "a" <= c <= "z":
            return self._function()
        j = i
        if j < self.n and s[j] in "+-":
            j += 1
        k = j
        while k < self.n and s[k].isdigit():
            k += 1
        if k < self.n and s[k] == ".":
            k += 1
            while k < self.n and s[k].isdigit():
                k += 1
        if s[j:k] in ("", "."):
            shown = self.raw[self.cols[i] - 1] if i < self.n else "end of line"
            raise self.fail(f"number expected, found {shown!r}", i, "number syntax")
        self.i = k
        return float(s[i:k])

    def _bracket(self) -> float:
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
        raise self.fail(f"unknown operator at {self.raw[self.cols[i] - 1]!r}", i, "expression syntax")

    def _reduce(self, values: list[float], ops: list[tuple[str, int]]) -> None:
        op, at = ops.pop()
        b = values.pop()
        a = values.pop()
        values.append(self._binary(op, a, b, at))

    def _binary(self, op: str, a: float, b: float, at: int) -> float:
        if op == "+":
            return a + b
        if op == "-":
            return a - b
        if op == "*":
            return a * b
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
        if op == "eq":
            return 1.0 if abs(a - b) < EQUAL_TOLERANCE else 0.0
        if op == "ne":
            return 0.0 if abs(a - b) < EQUAL_TOLERANCE else 1.0
        if op == "gt":
            return 1.0 if a > b else 0.0
        if op == "ge":
            return 1.0 if a >= b else 0.0
        if op == "lt":
            return 1.0 if a < b else 0.0
        if op == "le":
            return 1.0 if a <= b else 0.0
        if op == "and":
            return 0.0 if a == 0.0 or b == 0.0 else 1.0
        if op == "or":
            return 1.0 if a != 0.0 or b != 0.0 else 0.0
        return 1.0 if (a == 0.0) != (b == 0.0) else 0.0       # xor

    def _function(self) -> float:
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
            return math.degrees(math.atan2(arg, x))
        return self._unary(name, arg, at)

    def _exists(self) -> float:
        open_at = self.i
        self.i += 1
        if self.i >= self.n or self.s[self.i] != "#":
            raise self.fail("EXISTS needs a parameter: '#' expected", self.i, "function syntax")
        key = self._param_key()
        if self.i >= self.n or self.s[self.i] != "]":
            raise self.fail("']' expected after the parameter of EXISTS", self.i if self.i < self.n else open_at,
                            "function syntax")
        self.i += 1
        return 1.0 if self.exists(key) else 0.0

    def _unary(self, name: str, v: float, at: int) -> float:
        if name == "abs":
            return abs(v)
        if name in ("acos", "asin"):
            if not -1.0 <= v <= 1.0:
                raise self.fail(f"argument {v:g} to {name.upper()} out of range [-1, 1]", at, "function domain")
            return math.degrees(math.acos(v) if name == "acos" else math.asin(v))
        if name == "cos":
            return math.cos(math.radians(v))
        if name == "sin":
            return math.sin(math.radians(v))
        if name == "tan":
            return math.tan(math.radians(v))
        if name == "exp":
            try:
                return math.exp(v)
            except OverflowError:
                raise self.fail(f"EXP[{v:g}] overflows", at, "function domain") from None
        if name == "fix":
            return float(math.floor(v))
        if name == "fup":
            return float(math.ceil(v))
        if name == "ln":
            if v <= 0.0:
                raise self.fail(f"LN of zero or a negative number ({v:g})", at, "function domain")
            return math.log(v)
        if name == "round":
            return float(math.floor(v + 0.5) if v >= 0.0 else -math.floor(-v + 0.5))
        if v < 0.0:                                                    # sqrt
            raise self.fail(f"SQRT of a negative number ({v:g})", at, "function domain")
        return math.sqrt(v)


def squeeze(text: str) -> tuple[str, list[int]]:
    """``text`` without whitespace, lower-cased, and the 1-based column of each kept character."""
    out: list[str] = []
    cols: list[int] = []
    for k, ch in enumerate(text, 1):
        if not ch.isspace():
            out.append(ch)
            cols.append(k)
    return "".join(out).lower(), cols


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
