"""O-word lines and M98/M99 for the interpreter: each one moves the line source's program counter.

A mixin of :class:`cnc.gcode.interpreter.Interpreter` (it uses ``self.source``, ``self.params`` and
``self._values`` to evaluate conditions and arguments); :mod:`cnc.gcode.flow` has the rules.
"""

from __future__ import annotations

from cnc.gcode.fault import Fault
from cnc.gcode.flow import LineSource
from cnc.gcode.ngc import OWord

_LOOP_ENDS = {"endwhile", "endrepeat"}


class OWordMoves:
    """Executes O-word lines (sub/call/return, if, loops) and Fanuc M98/M99 on ``self.source``."""

    source: LineSource

    def _oword(self, ow: OWord, raw: str) -> None:
        src = self.source
        buf = src.materialize()
        pos = src.pos
        kw, name = ow.keyword, ow.name
        if kw == "":
            if self.blocks_run == 0 and not src.calls:
                return                                       # a program number at the top
            end = next((p for p in buf.m99 if p > pos), None)
            if end is None:
                raise Fault(f"O{name}: subprogram without M99", "O-word structure", "O")
            src.goto(end + 1)
            return
        if kw == "sub":
            end = buf.next(name, pos, {"endsub"})
            if end is None:
                raise Fault(f"O{name} sub without O{name} endsub", "O-word structure", "O")
            src.goto(end + 1)
        elif kw in ("endsub", "return"):
            if not src.calls or src.calls[-1].fanuc:
                raise Fault(f"O{name} {kw} outside a subroutine call", "O-word structure", "O")
            values = self._values(ow, raw)
            self._return(values[0] if values else None)
        elif kw == "call":
            if ow.number is not None:
                name = self._computed_name(ow, raw)
            target, sub_pos = self._find_sub(name)
            args = self._values(ow, raw)
            src.call(target, sub_pos, f"O{name}")
            self.params.push(args)
        elif kw == "if":
            self._branch(ow, raw, pos)
        elif kw in ("elseif", "else"):
            end = buf.next(name, pos, {"endif"})
            if end is None:
                raise Fault(f"O{name} {kw} without O{name} endif", "O-word structure", "O")
            src.goto(end + 1)
        elif kw == "endif":
            pass
        elif kw == "while":
            if pos in buf.do_end:
                if self._condition(ow, raw):
                    start = buf.previous(name, pos, {"do"})
                    src.count(start, f"O{name} do")
                    src.goto(start + 1)
                else:
                    src.leave(buf.previous(name, pos, {"do"}))
            elif self._condition(ow, raw):
                src.count(pos, f"O{name} while")
            else:
                src.leave(pos)
                end = buf.next(name, pos, {"endwhile"})
                if end is None:
                    raise Fault(f"O{name} while without O{name} endwhile", "O-word structure", "O")
                src.goto(end + 1)
        elif kw == "endwhile":
            start = buf.previous(name, pos, {"while"})
            if start is None:
                raise Fault(f"O{name} endwhile without O{name} while", "O-word structure", "O")
            src.goto(start)
        elif kw == "do":
            pass
        elif kw == "repeat":
            values = self._values(ow, raw)
            if len(values) != 1:
                raise Fault(f"O{name} repeat needs one count [n]", "O-word syntax", "O")
            key = (id(buf), pos)
            if not values[0] < 1e15:                          # also NaN and inf
                raise Fault(f"O{name} repeat count {values[0]:g} is too large", "O-word syntax", "O")
            n = int(round(values[0]))
            if n <= 0:
                self._after_loop(name, pos, {"endrepeat"})
            else:
                src.repeats[key] = n
        elif kw == "endrepeat":
            start = buf.previous(name, pos, {"repeat"})
            if start is None:
                raise Fault(f"O{name} endrepeat without O{name} repeat", "O-word structure", "O")
            key = (id(buf), start)
            left = src.repeats.get(key, 1) - 1
            if left > 0:
                src.count(start, f"O{name} repeat")
                src.repeats[key] = left
                src.goto(start + 1)
            else:
                src.repeats.pop(key, None)
                src.leave(start)
        elif kw == "break":
            start = buf.previous(name, pos, {"while", "do", "repeat"})
            if start is not None:
                src.leave(start)
            end = self._loop_end(name, pos)
            src.goto(end + 1)
        elif kw == "continue":
            end = self._loop_end(name, pos)
            kind = next(k for p, k in buf.where[name] if p == end)
            target = buf.previous(name, end, {"while"}) if kind == "endwhile" else end
            if target is None:
                raise Fault(f"O{name} continue outside an O{name} loop", "O-word structure", "O")
            src.goto(target)

    # ----------------------------------------------------------------------------------------------
    def _loop_end(self, name: str, pos: int) -> int:
        buf = self.source.buffer
        for p, kw in buf.where.get(name, ()):
            if p > pos and (kw in _LOOP_ENDS or p in buf.do_end):
                return p
        raise Fault(f"O{name} break/continue outside an O{name} loop", "O-word structure", "O")

    def _after_loop(self, name: str, pos: int, ends: set[str]) -> None:
        end = self.source.buffer.next(name, pos, ends)
        if end is None:
            raise Fault(f"O{name} loop without its end", "O-word structure", "O")
        self.source.goto(end + 1)

    def _find_sub(self, name: str):
        from cnc.gcode.flow import FlowError
        try:
            return self.source.find_sub(name)
        except FlowError as exc:
            raise Fault(str(exc), "subroutine not found", "O") from None

    def _computed_name(self, ow: OWord, raw: str) -> str:
        """The subroutine number of ``O[expr] call`` / ``O#n call``, evaluated now (a whole number)."""
        (v,) = self.reader.values([ow.number], raw, self.file, self.lineno)
        if not abs(v - round(v)) < 1e-6 or v < 0:
            raise Fault(f"computed O-word number {v:g} is not a whole number >= 0", "O-word syntax", "O")
        return str(int(round(v)))

    def _branch(self, ow: OWord, raw: str, pos: int) -> None:
        """``if``: fall into the first branch whose condition holds, else past ``endif``."""
        buf = self.source.buffer
        name = ow.name
        if self._condition(ow, raw):
            return
        at = pos
        while True:
            nxt = buf.next(name, at, {"elseif", "else", "endif"})
            if nxt is None:
                raise Fault(f"O{name} if without O{name} endif", "O-word structure", "O")
            kw = next(k for p, k in buf.where[name] if p == nxt)
            if kw != "elseif":
                self.source.goto(nxt + 1)
                return
            lineno, text = buf.lines[nxt]
            other = self._read_oword(text, lineno)
            if self._condition(other, text, lineno):
                self.source.goto(nxt + 1)
                return
            at = nxt

    def _condition(self, ow: OWord, raw: str, lineno: int | None = None) -> bool:
        values = self._values(ow, raw, lineno)
        if len(values) != 1:
            raise Fault(f"O{ow.name} {ow.keyword} needs one condition [expression]", "O-word syntax", "O")
        return values[0] != 0.0

    def _return(self, value: float | None) -> None:
        self._state_return()
        self.params.pop()
        self.source.ret()
        self.params.globals["_value"] = 0.0 if value is None else value
        self.params.globals["_value_returned"] = 0.0 if value is None else 1.0

    # -- Fanuc -----------------------------------------------------------------------------------
    def _m98(self, vals: dict[str, str]) -> None:
        if "P" not in vals:
            raise Fault("M98 needs P (the O number of the subprogram)", "M98 needs P", "M")
        p = float(vals["P"])
        loops = float(vals.get("L", "1"))
        if not (0 <= p < 1e9 and 0 <= loops < 1e15) or p != int(p) or loops != int(loops):
            raise Fault("M98 P and L must be whole numbers >= 0", "M98 words", "P")
        src = self.source
        src.materialize()
        name = str(int(p))
        for buf in (src.buffer, src.main):
            header = buf.next(name, -1, {""})
            if header is not None:
                break
        else:
            raise Fault(f"M98 P{name}: no O{name} subprogram in the program", "subroutine not found", "P")
        if int(loops) == 0:
            return
        src.call(buf, header, f"O{name}", fanuc=True, left=int(loops))

    def _m99(self) -> None:
        src = self.source
        src.materialize()
        if not src.calls:
            self.ended = True                                 # M99 in the main program ends it here
            return
        call = src.calls[-1]
        if not call.fanuc:
            raise Fault("M99 inside an O sub (end it with endsub)", "O-word structure", "M")
        call.left -= 1
        if call.left > 0:
            src.count(call.header, f"M98 P{call.name[1:]}")
            src.pc = call.header + 1
        else:
            src.ret()
