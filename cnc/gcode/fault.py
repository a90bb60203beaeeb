"""A block-level fault raised inside the interpreter; turned into a located InputError by the caller."""

from __future__ import annotations


class Fault(Exception):
    """A rule broken by the current block. ``letter``/``nth`` locate the offending word for the column."""

    def __init__(self, message: str, rule: str, letter: str | None = None, nth: int = 1) -> None:
        super().__init__(message)
        self.message = message
        self.rule = rule
        self.letter = letter
        self.nth = nth
