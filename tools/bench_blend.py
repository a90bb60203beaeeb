"""Benchmark corner transitions: CPU seconds of ``cnc post`` and of the blending stage, against a reference.

    python tools/bench_blend.py                          # against `main` (its files exported to a temp dir)
    python tools/bench_blend.py --ref /path/to/checkout --repeat 5
    python tools/bench_blend.py --quick                  # the first 300 lines of the gates only (a smoke run)

Programs: LHchips4 (../shared/gcode_corpus/lcnc_tp_LHchips4_edgecam.ngc, CAM polylines, arcs, G64 P0.1) and
the first 6000 lines of ugs_gates_cambam.nc (arc chains: thousands of quintic transitions). For each, on this
tree and on the reference, run alternately: the CPU time (user + sys, ``getrusage(RUSAGE_CHILDREN)``) of a
whole ``python -m cnc post`` subprocess, and of the blending stage alone (``cnc.blend.blend_segments`` over the
parsed items, in a subprocess, parse excluded), medians of ``--repeat`` runs; plus the cycle times (exact:
counted periods), their ratio and whether the audit held every limit. Needs the development data (../shared).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CORPUS = ROOT / ".." / "shared" / "gcode_corpus"
STAGE = """
import sys, time
from cnc.blend import blend_segments
from cnc.config import Machine
from cnc.gcode import iter_items
items = list(iter_items(open(sys.argv[1]).read().splitlines(), Machine()))
t = time.process_time()
n = sum(1 for _ in blend_segments(iter(items), 0.01))
print(time.process_time() - t)
"""


def cpu_of(cmd: list[str], root: Path) -> tuple[float, str]:
    """(CPU seconds of the subprocess, its stdout) with ``cnc`` imported from ``root``."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=root,
                         env={**os.environ, "PYTHONPATH": str(root)}).stdout
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime, out


def measure(program: Path, root: Path, outdir: Path) -> tuple[float, float, dict]:
    """(post CPU s, blend-stage CPU s, report.json) of one run on ``root``."""
    post, _ = cpu_of([sys.executable, "-m", "cnc", "post", str(program), "-o", str(outdir), "--force"], root)
    _, stage = cpu_of([sys.executable, "-c", STAGE, str(program)], root)
    return post, float(stage.strip().splitlines()[-1]), json.loads((outdir / "report.json").read_text())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref", type=Path, help="reference checkout (default: main's files in a temp dir)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="only the first 300 lines of ugs_gates_cambam.nc")
    args = ap.parse_args()
    if not (CORPUS / "lcnc_tp_LHchips4_edgecam.ngc").exists():
        print("bench_blend: skipped, ../shared/gcode_corpus (the development data) is absent")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        ref = args.ref
        if ref is None:
            ref = tmp / "ref"
            ref.mkdir()
            archive = subprocess.run(["git", "archive", "main"], cwd=ROOT, check=True, capture_output=True).stdout
            subprocess.run(["tar", "-x", "-C", str(ref)], input=archive, check=True)
        size = 300 if args.quick else 6000
        gates = tmp / f"gates_{size}.nc"
        with open(CORPUS / "ugs_gates_cambam.nc") as src:
            gates.write_text("".join(line for _, line in zip(range(size), src)))
        programs = [gates] if args.quick else [CORPUS / "lcnc_tp_LHchips4_edgecam.ngc", gates]
        print(f"{'program':34s} {'side':5s} {'post CPU s':>10s} {'blend CPU s':>11s} {'cycle s':>10s} "
              f"{'RT factor':>9s} limits")
        for program in programs:
            runs: dict[str, list] = {"ref": [], "this": []}
            for _ in range(args.repeat):
                for side, root in (("ref", ref), ("this", ROOT)):
                    runs[side].append(measure(program, root, tmp / f"{side}.post"))
            cycles = {}
            for side in ("ref", "this"):
                post = statistics.median(r[0] for r in runs[side])
                stage = statistics.median(r[1] for r in runs[side])
                rep = runs[side][-1][2]
                cycles[side] = (post, stage, rep["cycle_time_s"])
                print(f"{program.name:34s} {side:5s} {post:10.2f} {stage:11.2f} {rep['cycle_time_s']:10.3f} "
                      f"{rep['cycle_time_s'] / post:8.0f}x {'held' if rep['limits_held'] else 'BROKEN'}")
            (p0, b0, c0), (p1, b1, c1) = cycles["ref"], cycles["this"]
            print(f"{'':34s} ratio this/ref: post CPU {p1 / p0:.3f}, blend CPU {b1 / b0:.3f}, "
                  f"cycle time {c1 / c0:.5f}")
        shutil.rmtree(tmp / "ref.post", ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
