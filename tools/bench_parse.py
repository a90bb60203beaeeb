#!/usr/bin/env python3
"""Parser throughput: cnc (lexer + modal interpreter + segment construction) against pygcode Line + Machine.

    python tools/bench_parse.py [--lines 100000] [--runs 5] [--pygcode-lines 10000]

Programs: a generated 100k-line 3-axis milling program (G1 zig-zag passes with G2/G3 corner arcs and Z steps),
two generated 100k-line programs of parameter assignments and ``[ ]`` expressions (three lines repeated as
in a loop, and every line distinct; pygcode cannot read them),
and the largest supported programs of ../shared/gcode_corpus (when present). Both parsers read the same file
in the same run; every figure is the median of ``--runs`` runs. pygcode is timed on the first
``--pygcode-lines`` lines (it is ~15-30x slower) and reported per line. Three cnc figures are printed:

- ``cnc``: ``parse_file`` (read, lex, interpret, build Line/Arc/Nurbs objects): what the CLI pays;
- ``cnc interp``: the same without building Line/Arc objects (moves recorded as tuples), i.e. the front end's
  own cost: lexing, modal state, offsets, arc centres and radius checks, travel limits, bounding box
  (cnc.geometry's numpy constructors are measured separately as ``Line()`` and ``Arc()``);
- ``lexer``: lexing alone.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cnc.errors import InputError  # noqa: E402
from cnc.gcode import Interpreter, parse_file, read_lines  # noqa: E402
from cnc.gcode.lexer import lex_line  # noqa: E402
from cnc.gcode.program import _run  # noqa: E402
from cnc.geometry import Arc, Blend, Line  # noqa: E402

CORPUS = ROOT.parent / "shared" / "gcode_corpus"
CORPUS_FILES = ["camotics_cameo.nc", "ugs_gates_cambam.nc", "fabex_waterline_internal.gcode",
                "lcnc_tp_LHchips4_edgecam.ngc"]


def milling_program(n_lines: int) -> str:
    """A 3-axis pocket: zig-zag G1 passes joined by G2/G3 half-circle turns, with a Z step every layer."""
    out = ["(generated 3-axis milling program for tools/bench_parse.py)", "G21 G90 G17 G94 G54", "G0 Z5",
           "G0 X0 Y0", "G1 Z-0.5 F300", "F1200"]
    y, z, step, width = 0.0, -0.5, 1.0, 80.0
    right = True
    while len(out) < n_lines - 2:
        for k in range(8):                       # a pass made of 8 short moves, some with a little Z
            x = (k + 1) * width / 8 if right else width - (k + 1) * width / 8
            zz = z + 0.05 * math.sin(k + y)
            out.append(f"X{x:.3f} Y{y:.3f} Z{zz:.3f}" if k % 3 == 0 else f"X{x:.3f}")
        y += step
        out.append(f"{'G3' if right else 'G2'} X{x:.3f} Y{y:.3f} I0 J{step / 2:.3f}")
        out.append("G1")
        right = not right
        if y > 60:
            y, z = 0.0, z - 0.5
            out += ["G0 Z5", "G0 X0 Y0", f"G1 Z{z:.3f} F300", "F1200"]
    out += ["G0 Z5", "M2"]
    return "\n".join(out[:n_lines - 1] + ["M2"]) + "\n"


def expression_program(n_lines: int, distinct: bool = False) -> str:
    """A spiral written with parameters: every move's words are ``[ ]`` expressions of named and numbered
    parameters (functions, operators of every precedence level), and each move is followed by two
    parameter assignments. The same three lines repeat, as a loop body's do (the interpreter compiles a
    line's text once); ``distinct`` gives every line its own constants, so every line is compiled."""
    out = ["(generated parameter/expression program for tools/bench_parse.py)", "G21 G90 G17 G94",
           "#<r> = 5", "#<step> = 0.002", "#1 = 0", "#2 = 0", "#<feed> = 1200", "G0 X[#<r>] Y0 Z1",
           "G1 Z-0.5 F[#<feed> / 4]"]
    k = 0
    while len(out) < n_lines - 1:
        c = f"{1e-3 + k * 1e-9:.9f}" if distinct else "0.001"
        out.append(f"G1 X[#<r> * COS[#1]] Y[#<r> * SIN[#1]] Z[-0.5 - #2 * {c}] F[#<feed>]")
        out.append(f"#1 = [#1 + {7.5 + k * 1e-6 if distinct else 7.5}] #2 = [#2 + 1]")
        out.append("#<r> = [#<r> + #<step> * [1 + [#2 MOD 3] ** 2 / 9]]")
        k += 1
    return "\n".join(out[:n_lines - 1] + ["M2"]) + "\n"


class _NoGeometry(Interpreter):
    """The interpreter with Line/Arc construction replaced by tuples (bench only; NURBS unchanged)."""

    def _make_line(self, start, end, rapid):
        return (start, end, rapid)

    def _make_arc(self, start, end, centre, plane, clockwise, turns):
        return (start, end, centre)


def _time(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def _count(path: Path) -> int:
    with open(path, "rb") as fh:
        return sum(1 for _ in fh)


def _pygcode_runner(path: Path, limit: int):
    """A callable running pygcode Line + Machine over the first ``limit`` lines, or None without pygcode."""
    try:
        import pygcode
    except ImportError:
        return None, 0
    lines = []
    with open(path, encoding="utf-8") as fh:
        for raw in fh:
            lines.append(raw)
            if len(lines) >= limit:
                break

    def run():
        m = pygcode.Machine()
        for raw in lines:
            m.process_block(pygcode.Line(raw).block)
    try:
        run()
    except Exception as exc:  # pygcode refuses some real programs
        print(f"  pygcode failed on {path.name}: {type(exc).__name__}: {exc}", file=sys.stderr)
        return None, 0
    return run, len(lines)


def bench(path: Path, runs: int, py_limit: int) -> dict[str, float | None]:
    """Lines/s (median of ``runs``) of each contender; runs are interleaved so machine load hits all alike."""
    n = _count(path)

    def lex_all():
        for i, raw in enumerate(read_lines(path), 1):
            lex_line(raw, "", i)

    contenders = {
        "cnc": (lambda: parse_file(path), n),
        "interp": (lambda: sum(1 for _ in _run(_NoGeometry(file=str(path)), read_lines(path))), n),
        "lex": (lex_all, n),
    }
    try:
        lex_all()
    except InputError:                        # expressions: the plain lexer alone cannot read them
        del contenders["lex"]
    py, py_n = _pygcode_runner(path, py_limit)
    if py is not None:
        contenders["pygcode"] = (py, py_n)
    times: dict[str, list[float]] = {k: [] for k in contenders}
    for _ in range(runs):
        for k, (fn, _) in contenders.items():
            times[k].append(_time(fn))
    out: dict[str, float | None] = {k: contenders[k][1] / statistics.median(v) for k, v in times.items()}
    out.setdefault("pygcode", None)
    out.setdefault("lex", None)
    out["lines"] = n
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=100_000)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--pygcode-lines", type=int, default=10_000)
    args = ap.parse_args(argv)

    b = Blend()
    t_line = statistics.median(_time(lambda: [Line((0.0, 0.0, 0.0), (1.0, 2.0, 3.0), feed=10.0, blend=b)
                                              for _ in range(20000)]) for _ in range(args.runs)) / 20000
    t_arc = statistics.median(_time(lambda: [Arc((10.0, 0.0, 0.0), (0.0, 10.0, 0.0), (0.0, 0.0, 0.0), plane=2,
                                                 clockwise=False, feed=10.0, blend=b) for _ in range(5000)])
                              for _ in range(args.runs)) / 5000
    files: list[tuple[str, Path]] = []
    with tempfile.TemporaryDirectory() as tmp:
        gen = Path(tmp) / "milling.nc"
        gen.write_text(milling_program(args.lines))
        files.append((f"generated milling ({args.lines // 1000}k lines)", gen))
        expr = Path(tmp) / "expressions.ngc"
        expr.write_text(expression_program(args.lines))
        files.append((f"generated parameters/expressions, loop-like ({args.lines // 1000}k lines)", expr))
        distinct = Path(tmp) / "expressions_distinct.ngc"
        distinct.write_text(expression_program(args.lines, distinct=True))
        files.append((f"generated parameters/expressions, every line distinct ({args.lines // 1000}k lines)",
                      distinct))
        for name in CORPUS_FILES:
            if (CORPUS / name).exists():
                files.append((name, CORPUS / name))
        print(f"cnc.geometry constructors: Line() {t_line * 1e6:.2f} us, Arc() {t_arc * 1e6:.2f} us per segment "
              f"(Line() alone caps a parser that builds Lines at {1 / t_line / 1e3:.0f}k lines/s)\n")
        print("| program | lines | cnc lines/s | cnc interp lines/s | lexer lines/s | pygcode lines/s "
              "| cnc / pygcode | interp / pygcode |")
        print("|---|---:|---:|---:|---:|---:|---:|---:|")
        for label, path in files:
            r = bench(path, args.runs, args.pygcode_lines)
            py = r["pygcode"]
            ratio = f"{r['cnc'] / py:.1f}x" if py else "-"
            ratio_i = f"{r['interp'] / py:.1f}x" if py else "-"
            pys = f"{py / 1e3:.1f}k" if py else "failed"
            lex = f"{r['lex'] / 1e3:.0f}k" if r["lex"] else "-"
            print(f"| {label} | {r['lines']} | {r['cnc'] / 1e3:.0f}k | {r['interp'] / 1e3:.0f}k | {lex} | "
                  f"{pys} | {ratio} | {ratio_i} |")
    print(f"\nmedian of {args.runs} interleaved runs (pygcode on the first {args.pygcode_lines} lines of each "
          f"file, per line); Python {sys.version.split()[0]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
