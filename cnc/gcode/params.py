"""The parameter store of RS274NGC: numbered #1..#5601, named locals ``#<name>``, globals ``#<_name>``.

- numbered parameters read 0 until set; #1..#30 are a subroutine's arguments: an ``O call`` saves the
  caller's #1..#30, sets them from the arguments (the rest 0) and restores them on return (Fanuc ``M98``
  calls share them, as LinuxCNC's tests expect);
- a named parameter without a leading ``_`` is local to the subroutine (or main program) that set it;
  reading one never set is an error; ``_`` names are global;
- predefined values (current position, offsets, modes: ``#5420``, ``#<_x>`` ...) come from the
  interpreter through ``predefined(key)``, which returns None for keys it does not define. LinuxCNC
  refuses writes to the numbered ones in :data:`READ_ONLY` only; a write to another predefined number
  (``#5070=1`` before a probing loop) goes to the interpreter's ``assign(key, value)``, which returns
  False where it cannot keep it (then the write is refused), and named ``_`` ones are all read-only.
"""

from __future__ import annotations

from collections.abc import Callable

from cnc.gcode.ngc import ParamError

MAX_NUMBERED = 5602
"""Numbered parameters are 1 .. MAX_NUMBERED - 1 (LinuxCNC's RS274NGC_MAX_PARAMETERS)."""

ARGS = 30
"""#1..#30 are subroutine arguments."""

READ_ONLY = frozenset((*range(5021, 5030), *range(5400, 5414), *range(5420, 5429)))
"""LinuxCNC's read-only numbered parameters: machine position, loaded tool, current position."""


class Parameters:
    """Numbered, local and global parameters; ``predefined(key)`` supplies the read-only ones."""

    def __init__(self, predefined: Callable[[int | str], float | None],
                 assign: Callable[[int, float], bool] = lambda key, value: False) -> None:
        self.numbered: dict[int, float] = {}
        self.globals: dict[str, float] = {}
        self.frames: list[dict[str, float]] = [{}]     # named locals of main, then of each O call
        self.saved_args: list[dict[int, float]] = []
        self.predefined = predefined
        self.assign = assign

    def get(self, key: int | str) -> float:
        if isinstance(key, int):
            if not 1 <= key < MAX_NUMBERED:
                raise ParamError(f"parameter number #{key} out of range (1..{MAX_NUMBERED - 1})")
            v = self.numbered.get(key)
            if v is None:
                p = self.predefined(key)
                return 0.0 if p is None else p
            return v
        table = self.globals if key.startswith("_") else self.frames[-1]
        v = table.get(key)
        if v is None:
            p = self.predefined(key)
            if p is None:
                raise ParamError(f"named parameter #<{key}> is not defined")
            return p
        return v

    def exists(self, key: int | str) -> bool:
        if isinstance(key, int):
            return 1 <= key < MAX_NUMBERED
        table = self.globals if key.startswith("_") else self.frames[-1]
        return key in table or self.predefined(key) is not None

    def set(self, key: int | str, value: float) -> None:
        if isinstance(key, int):
            if not 1 <= key < MAX_NUMBERED:
                raise ParamError(f"parameter number #{key} out of range (1..{MAX_NUMBERED - 1})")
            if key in READ_ONLY:
                raise ParamError(f"parameter #{key} is read-only (set by the interpreter)")
            if key > 5000 and self.predefined(key) is not None:
                if not self.assign(key, value):
                    raise ParamError(f"writing parameter #{key} (a stored offset or mode) is not supported "
                                     "yet: use G10 L2, G92 or a G54..G59.3 code")
                return
            self.numbered[key] = value
        elif key.startswith("_"):
            if self.predefined(key) is not None and key not in self.globals:
                raise ParamError(f"parameter #<{key}> is read-only (set by the interpreter)")
            self.globals[key] = value
        else:
            self.frames[-1][key] = value

    def push(self, args: list[float]) -> None:
        """Enter an O call: new locals, #1..#30 from ``args``."""
        self.saved_args.append({k: self.numbered[k] for k in range(1, ARGS + 1) if k in self.numbered})
        for k in range(1, ARGS + 1):
            self.numbered.pop(k, None)
        for k, v in enumerate(args[:ARGS], 1):
            self.numbered[k] = v
        self.frames.append({})

    def pop(self) -> None:
        """Leave an O call: the caller's locals and #1..#30 again."""
        self.frames.pop()
        for k in range(1, ARGS + 1):
            self.numbered.pop(k, None)
        self.numbered.update(self.saved_args.pop())
