"""The one exception type for bad input (G-code, NURBS blocks, machine config)."""

from __future__ import annotations


class InputError(Exception):
    """Bad input, located: file, 1-based line and column, offending text, the rule broken.

    The CLI prints ``file:line:col: message`` and exits non-zero; no traceback.
    """

    def __init__(self, message: str, *, file: str = "<input>", line: int = 0,
                 col: int = 0, text: str = "", rule: str = "") -> None:
        super().__init__(message)
        self.message = message
        self.file = file
        self.line = line
        self.col = col
        self.text = text
        self.rule = rule or message

    def __str__(self) -> str:
        where = f"{self.file}:{self.line}:{self.col}"
        tail = f" [{self.text.strip()}]" if self.text.strip() else ""
        return f"{where}: {self.message}{tail}"
