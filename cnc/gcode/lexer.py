"""G-code lexer: one source line -> words ``(letter, number text)``, messages, block-delete flag.

The accepted line syntax is LinuxCNC's (RS274/NGC) without parameters and expressions:

- whitespace (spaces, tabs, CR) is ignored everywhere outside comments, so ``G 1`` is ``G1`` and
  ``X - 1.5`` is ``X-1.5``; letters are case-insensitive;
- ``( ... )`` comments anywhere (not nested), ``;`` comments to the end of the line, both on one line;
  ``(MSG, text)`` is kept as a message;
- ``/`` as the first character marks a block-delete line; ``%`` alone on a line is a tape marker;
- numbers: ``1``, ``1.``, ``.5``, ``-0``, ``+2``, ``007``; no exponent (``1e-3`` is refused, never read as
  ``X1`` plus an ``E`` word); after an M number an ``E`` is a word (``M66E0`` is ``M66 E0``, as in LinuxCNC).

The fast path is two C-level regex calls per line (a full-match check, then ``findall``); only a line that
fails the check is scanned character by character (:func:`diagnose`) to name the column and the rule.
The commonest block (plain ``G0``/``G1`` with X, Y, Z, F) is matched by one regex, :data:`PLAIN_RE`, which
the interpreter tries first.
"""

from __future__ import annotations

import re

from cnc.errors import InputError

_NUM = r"[+-]?(?:\d+\.?\d*|\.\d+)"
WORD_RE = re.compile(r"([A-Z])(" + _NUM + r")", re.ASCII)
LINE_RE = re.compile(r"(?:[A-Z]" + _NUM + r")*", re.ASCII)
MAX_DIGITS = 40
_LONG_RE = re.compile(r"[\d.]{%d,}" % (MAX_DIGITS + 1))
_COMMENT_RE = re.compile(r"\(([^()]*)\)|;.*|[()]", re.DOTALL)
_MSG_RE = re.compile(r"\s*MSG\s*,", re.IGNORECASE)

# Possessive quantifiers (``?+``, ``{m,n}+``): at each of them giving back characters can never lead to a
# match (a number's sign, digits and point cannot be followed by another of them; a word present in the
# text must be taken, no later word starts with its letter), so the pattern matches exactly the lines, with
# exactly the groups, of the plain greedy one, without the backtracking attempts (2.5x faster on XYZ lines).
_PLAIN_NUM = r"([+-]?+(?:\d{1,16}+(?:\.\d{0,16}+)?+|\.\d{1,16}+))"
PLAIN_RE = re.compile(r"(?:G0?([01]))?+" + "".join(rf"(?: ?+{a}{_PLAIN_NUM})?+" for a in "XYZF")
                      + r"\r?+\n?+", re.ASCII)
"""Fast-path pattern (``fullmatch`` on the raw line) for the commonest block: an optional upper-case
``G0``/``G1``/``G00``/``G01``, then upper-case X, Y, Z, F words in this order (each optional) with short
plain numbers, at most one space between words, no comment. Groups: the motion digit and the X, Y, Z, F
number texts (None when absent; a line matching with no group is empty). A match lexes exactly as
:func:`lex_line` would (same words, same number texts, no messages, no block delete); a line that does not
match simply takes the general path, which alone reports errors."""

TAPE = "%"
"""Returned by :func:`lex_line` in place of the word list for a ``%`` tape-marker line."""

Words = list[tuple[str, str]]


def _fail(message: str, rule: str, col: int, raw: str, file: str, line: int) -> InputError:
    return InputError(message, file=file, line=line, col=col, text=raw.rstrip("\r\n"), rule=rule)


def strip_comments(raw: str, file: str = "<input>", line: int = 0) -> tuple[str, list[str] | None]:
    """Remove ``( )`` and ``;`` comments; return the remaining text and the ``(MSG, ...)`` messages."""
    out: list[str] = []
    messages: list[str] | None = None
    pos = 0
    for m in _COMMENT_RE.finditer(raw):
        out.append(raw[pos:m.start()])
        pos = m.end()
        tok = m.group(0)
        if tok[0] == ";":
            break
        if tok == "(":
            inner, close = raw.find("(", m.end()), raw.find(")", m.end())
            if close == -1:
                raise _fail("unclosed comment: '(' without ')'", "comment syntax", m.start() + 1, raw, file, line)
            raise _fail("nested comment: '(' inside a ( ) comment", "comment syntax", inner + 1, raw, file, line)
        if tok == ")":
            raise _fail("')' without an opening '('", "comment syntax", m.start() + 1, raw, file, line)
        body = m.group(1)
        msg = _MSG_RE.match(body)
        if msg:
            messages = (messages or []) + [body[msg.end():].strip()]
    else:
        out.append(raw[pos:])
    return "".join(out), messages


def lex_line(raw: str, file: str = "<input>", line: int = 0) -> tuple[Words | str, list[str] | None, bool]:
    """Lex one source line.

    Returns ``(words, messages, block_delete)``: ``words`` is a list of ``(LETTER, number text)`` in source
    order (or :data:`TAPE` for a ``%`` line), ``messages`` the ``(MSG, ...)`` texts or None.
    Raises InputError naming the column and the rule for any malformed text.
    """
    messages = None
    text = raw
    if "(" in text or ";" in text or ")" in text:
        text, messages = strip_comments(raw, file, line)
    if not text.isascii():                        # upper() would turn e.g. dotless i into I
        col, message, rule = diagnose(raw)
        raise _fail(message, rule, col, raw, file, line)
    s = "".join(text.upper().split())
    block_delete = False
    if s:
        c = s[0]
        if c == "/":
            block_delete = True
            s = s[1:]
        elif c == "%":
            if len(s) > 1:
                raise _fail("text after a '%' tape marker", "tape marker", raw.find("%") + 2, raw, file, line)
            return TAPE, messages, False
    if LINE_RE.fullmatch(s) is None or "E" in s or len(s) > MAX_DIGITS and _LONG_RE.search(s):
        col, message, rule = diagnose(raw)        # 'E' may be an exponent: let the scanner judge
        if col == 0:
            return WORD_RE.findall(s), messages, block_delete
        raise _fail(message, rule, col, raw, file, line)
    return WORD_RE.findall(s), messages, block_delete


_UNSUPPORTED_CHARS = {
    "#": ("'#' parameters are not supported yet", "parameters"),
    "[": ("'[...]' expressions are not supported yet", "expressions"),
    "]": ("'[...]' expressions are not supported yet", "expressions"),
    "@": ("polar coordinates ('@' radius) are not supported yet", "polar coordinates"),
    "^": ("polar coordinates ('^' angle) are not supported yet", "polar coordinates"),
}


def diagnose(raw: str) -> tuple[int, str, str]:
    """Scan a line that failed the fast check; return ``(column, message, rule)`` of its first fault
    (column 0 if the scanner finds none, e.g. a plain ``E`` word, which the interpreter judges)."""
    for col, kind, a, b in scan(raw):
        if kind == "error":
            return col, a, b
    return 0, "", ""


def scan(raw: str):
    """Character scanner: yields ``(col, 'word', LETTER, number text)`` and ``(col, 'error', msg, rule)``.

    Columns are 1-based positions in ``raw``. Used for error reporting only (slow path).
    """
    n = len(raw)
    i = 0
    first = True

    def skip_ws(j: int) -> int:
        while j < n and raw[j] in " \t\r\n\f\v":
            j += 1
        return j

    while True:
        i = skip_ws(i)
        if i >= n:
            return
        c = raw[i]
        if c == ";":
            return
        if c == "(":
            close = raw.find(")", i + 1)
            inner = raw.find("(", i + 1)
            if close == -1:
                yield i + 1, "error", "unclosed comment: '(' without ')'", "comment syntax"
                return
            if inner != -1 and inner < close:
                yield inner + 1, "error", "nested comment: '(' inside a ( ) comment", "comment syntax"
                return
            i = close + 1
            continue
        if c == ")":
            yield i + 1, "error", "')' without an opening '('", "comment syntax"
            return
        if first and c in "/%":
            i += 1
            first = False
            continue
        first = False
        if c in _UNSUPPORTED_CHARS:
            yield i + 1, "error", *_UNSUPPORTED_CHARS[c]
            return
        if c.isascii() and c.isalpha():
            letter, col = c.upper(), i + 1
            if letter == "O":
                yield col, "error", "O-word control flow and subroutines are not supported yet", "O-words"
                return
            j = skip_ws(i + 1)
            start = j
            if j < n and raw[j] in "+-":
                j = skip_ws(j + 1)
            digits = 0
            dot = False
            while j < n and (raw[j].isdigit() and raw[j].isascii() or (raw[j] == "." and not dot)
                             or raw[j] in " \t"):
                if raw[j] == ".":
                    dot = True
                elif raw[j].isdigit():
                    digits += 1
                j += 1
            if digits == 0:
                if j < n and raw[j] in _UNSUPPORTED_CHARS:
                    yield j + 1, "error", *_UNSUPPORTED_CHARS[raw[j]]
                    return
                yield col, "error", f"letter {letter} without a number", "word syntax"
                return
            number = "".join(raw[start:j].split())
            if len(number.lstrip("+-")) > MAX_DIGITS:
                yield col, "error", f"number with more than {MAX_DIGITS} digits after {letter}", "number syntax"
                return
            k = skip_ws(j)
            if k < n and raw[k] in "eE" and raw[k - 1] not in " \t" and letter != "M":   # 'X1 E2', 'M66E0': E words
                yield k + 1, "error", (f"'E' after {letter}{number}: exponent notation (like 1e-3) is not "
                                       "allowed in G-code"), "number syntax"
                return
            yield col, "word", letter, number
            i = j
            continue
        if c.isdigit() or c in "+-.":
            yield i + 1, "error", "number without a letter", "word syntax"
            return
        yield i + 1, "error", f"unexpected character {c!r}", "syntax"
        return


def column_of(raw: str, letter: str, number: str | None = None) -> int:
    """1-based column of the first word ``letter`` (with ``number`` text if given) in ``raw``; 1 if absent."""
    want = None if number is None else _numval(number)
    for col, kind, a, b in scan(raw):
        if kind == "word" and a == letter and (want is None or _numval(b) == want):
            return col
    return 1


def _numval(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None
