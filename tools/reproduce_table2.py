"""Reproduce the seed paper's Table 2 on the butterfly (gcode_samples/butterfly.nc, Table 1 parameters).

    python tools/reproduce_table2.py            # markdown table on stdout

Each method runs through the same pipeline (spans -> look-ahead -> interpolator) and its figures come from
the setpoint stream exactly as `cnc post` reports them: rounding error = max |s at a span's end - the
cumulative span length|; max feedrate, acceleration, jerk = finite differences of s (Ts = 1 ms).
`exact` additionally holds the curvature limits inside every span (splitting spans where needed), which
the paper's pipeline (he2023, du2015, naive here) does not check.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cnc.config import Machine  # noqa: E402
from cnc.post import post_stats  # noqa: E402

PAPER = [  # REFERENCE §1.3 (the paper's Table 2)
    ("paper: Du et al. 2015 [16]", "1.42", "100.00", "1016.10", "31341.63"),
    ("paper: He & Yang 2023 (proposed)", "0", "99.91", "992.37", "29336.45"),
]
METHODS = ("du2015", "he2023", "exact", "naive")


def rows(program: Path) -> list[tuple]:
    out = []
    machine = Machine()
    for method in METHODS:
        d = post_stats(program, machine, method=method).data
        out.append((method, d))
    return out


def table(results) -> str:
    head = ("| method | rounding error (mm) | max feedrate (mm/s) | max acceleration (mm/s^2) | max jerk (mm/s^3) "
            "| cycle time (s) | periods | spans | limits held |")
    lines = [head, "|" + "---|" * 9]
    for name, err, v, a, j in PAPER:
        lines.append(f"| {name} | {err} | {v} | {a} | {j} | – | – | 26 | – |")
    for method, d in results:
        lines.append(f"| {method} | {d['rounding_error_mm']:.3g} | {d['max_feedrate_mm_s']:.2f} | "
                     f"{d['max_acceleration_mm_s2']:.4f} | {d['max_jerk_mm_s3']:.4f} | {d['cycle_time_s']:.3f} | "
                     f"{d['periods']} | {d['spans']} | {'yes' if d['limits_held'] else 'no'} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("program", nargs="?", default=str(ROOT / "gcode_samples" / "butterfly.nc"))
    args = ap.parse_args(argv)
    results = rows(Path(args.program))
    print(table(results))
    d = dict(results)
    print()
    print(f"spans: 26 butterfly spans + 1 approach move (G0) = 27 before the look-ahead; `exact` splits "
          f"{d['exact']['spans'] - 27} more where the profile would exceed the curvature-limited velocity inside a span.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
