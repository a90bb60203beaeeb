"""The exception types for bad input and the ``cnc`` exit statuses.

Every error a user can cause (a bad program, machine file, output path, bus) is an ``InputError``: the
command line prints it as one line ``cnc: <where>: <what>`` and exits with its ``exit_code``; no traceback.
"""

from __future__ import annotations

EXIT_OK = 0
EXIT_INPUT = 1       # bad input: program, machine file, output path; no admissible motion; nothing written
EXIT_USAGE = 2       # bad command line (argparse)
EXIT_FAULT = 3       # a drive reported a fault (cnc stream, cnc servo-sim)
EXIT_FAILED = 4      # the stream failed otherwise: drive silent, not at the start, not settled, counts differ
EXIT_BUS = 5         # the CAN bus cannot be opened: unknown interface, no kernel support, channel, server
EXIT_INTERRUPTED = 130

ECHO_CHARS = 120     # source text echoed in a message is cut to this many characters


class InputError(Exception):
    """Bad input, located: file, 1-based line and column (0: not known), offending text, the rule broken.

    ``str()`` is ``file[:line[:col]]: message [text]``, the line and column only where there is one.
    """

    exit_code = EXIT_INPUT

    def __init__(self, message: str, *, file: str = "<input>", line: int = 0,
                 col: int = 0, text: str = "", rule: str = "") -> None:
        super().__init__(message)
        self.message = message
        self.file = file
        self.line = line
        self.col = col
        self.text = text
        self.rule = rule or message

    @property
    def where(self) -> str:
        """``file``, ``file:line`` or ``file:line:col``: as far as the place is known."""
        if not self.line:
            return self.file
        return f"{self.file}:{self.line}:{self.col}" if self.col else f"{self.file}:{self.line}"

    def __str__(self) -> str:
        return f"{self.where}: {one_line(self.message)}{echo(self.text, self.col)}"


class BusUnavailable(InputError):
    """The CAN bus cannot be opened (interface unknown or unsupported here, channel, remote server)."""

    exit_code = EXIT_BUS


def one_line(text: str) -> str:
    """``text`` with its line breaks and runs of blanks as single spaces."""
    return " ".join(str(text).split())


def echo(text: str, col: int = 0, limit: int = ECHO_CHARS) -> str:
    """`` [text]`` for a message (empty for blank text), cut to about ``limit`` characters around the
    1-based column ``col`` (0: from the start), an ellipsis marking each cut."""
    text = one_line(text)
    if not text:
        return ""
    if len(text) > limit:
        start = min(max(col - 1 - limit // 2, 0), len(text) - limit)
        text = ("..." if start else "") + text[start:start + limit] + ("..." if start + limit < len(text) else "")
    return f" [{text}]"
