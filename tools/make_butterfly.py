#!/usr/bin/env python3
"""Write gcode_samples/butterfly.nc: the butterfly NURBS (../shared/data/butterfly.json) as a Fanuc G06.2 program.

    python tools/make_butterfly.py [--json PATH] [--out PATH]

Layout: a one-line comment header, a rapid G0 to the first control point, ``G06.2 P4 K.. X.. Y.. R.. F6000``
then one ``K X Y R`` block per further control point, the 4 closing knot-only blocks, and ``M2``.
Numbers are written with ``repr`` so they read back exactly (float round trip).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_JSON = ROOT.parent / "shared" / "data" / "butterfly.json"
DEFAULT_OUT = ROOT / "gcode_samples" / "butterfly.nc"
FEED_MM_MIN = 6000


def _num(v: float) -> str:
    return repr(float(v))


def butterfly_program(data: dict) -> str:
    """The G06.2 program text for a NURBS given as the butterfly JSON (degree, control_points, weights, knots)."""
    degree = int(data["degree"])
    rank = degree + 1
    pts, weights, knots = data["control_points"], data["weights"], data["knots"]
    if len(knots) != len(pts) + rank or len(weights) != len(pts):
        raise ValueError("butterfly JSON: need len(knots) == len(control_points) + degree + 1 and one weight each")
    x0, y0 = pts[0][:2]
    lines = [f"(butterfly NURBS test curve, degree {degree}, {len(pts)} control points, Fanuc G06.2 at "
             f"F{FEED_MM_MIN} mm/min; written by tools/make_butterfly.py from butterfly.json)",
             f"G0 X{_num(x0)} Y{_num(y0)}"]
    for i, ((x, y, *_), w) in enumerate(zip(pts, weights)):
        head = f"G06.2 P{rank} " if i == 0 else ""
        tail = f" F{FEED_MM_MIN}" if i == 0 else ""
        lines.append(f"{head}K{_num(knots[i])} X{_num(x)} Y{_num(y)} R{_num(w)}{tail}")
    lines += [f"K{_num(k)}" for k in knots[len(pts):]]
    lines.append("M2")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=str(DEFAULT_JSON), help="butterfly JSON (default: ../shared/data)")
    ap.add_argument("--out", default=str(DEFAULT_OUT), help="output program (default: gcode_samples/butterfly.nc)")
    args = ap.parse_args(argv)
    try:
        data = json.loads(Path(args.json).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        print(f"make_butterfly: cannot read {args.json}: {exc}", file=sys.stderr)
        return 1
    text = butterfly_program(data)
    out = Path(args.out)
    fd, tmp = tempfile.mkstemp(prefix=out.name + ".", suffix=".tmp", dir=out.parent)
    with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(text)
    os.replace(tmp, out)
    print(f"wrote {out} ({text.count(chr(10))} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
