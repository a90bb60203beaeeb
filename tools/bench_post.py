"""Benchmark `cnc post`: periods, wall time, setpoints/s, real-time factor, peak memory.

    python tools/bench_post.py                 # butterfly, largest supported corpus programs, 1M-line program
    python tools/bench_post.py --quick         # without the 1,000,000-line program
    python tools/bench_post.py --repeat 5      # medians of 5 runs per program (default 3)

Each post runs in its own subprocess (`python -m cnc post ... -o TMP`, files written as a user would get
them) and its peak memory is that child's ru_maxrss. Wall time is the child's whole run (interpreter
start, import, parse, plan, interpolate, write). The reference run in the same process is an empty
`python -c "import cnc.post"` (startup + import), reported beside it.

The package is byte-compiled first (``compileall``, into cnc/**/__pycache__, as ``pip install`` does for a
regular install and Python does on a package's first import): where PYTHONDONTWRITEBYTECODE is set (this
VM sets it), Python would otherwise compile every cnc module again on every start (~50-60 ms). The
reference import is timed before and after, and both are printed.
Targets (issue 4 §6): >= 300x real time on programs with >= 60 s of machine time; < 1 GiB peak for the
1,000,000-line program.
"""

from __future__ import annotations

import argparse
import compileall
import importlib.util
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT.parent / "shared" / "gcode_corpus"
LARGEST = ("camotics_cameo.nc", "ugs_gates_cambam.nc", "fabex_waterline_internal.gcode",
           "lcnc_tp_LHchips4_edgecam.ngc", "lcnc_tort.ngc")


def generate_million(path: Path, rows: int = 2000, per_row: int = 499) -> int:
    """A 3D surfacing raster: rows of 0.2 mm G1 steps over z = 2 sin(x/10) sin(y/10), a 0.5 mm Y step
    between rows; about 1,000,000 lines, ~2,000 s of machine time at F6000."""
    n = 0
    with open(path, "w") as fh:
        fh.write("G21 G90 G94\nG0 X0 Y0 Z5\nG1 Z0 F6000\n")
        n += 3
        for r in range(rows):
            y = 0.5 * r
            xs = range(per_row + 1) if r % 2 == 0 else range(per_row, -1, -1)
            for i in xs:
                x = 0.2 * i
                z = 2.0 * math.sin(x / 10) * math.sin(y / 10)
                fh.write(f"X{x:.4f} Y{y:.4f} Z{z:.4f}\n")
                n += 1
        fh.write("G0 Z5\nM2\n")
        n += 2
    return n


def run_child(args: list[str]) -> tuple[float, int, subprocess.CompletedProcess]:
    """(wall s, peak RSS bytes, result) of one child process (its own ru_maxrss via wait4)."""
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        t0 = time.perf_counter()
        proc = subprocess.Popen(args, stdout=out, stderr=err, text=True, cwd=ROOT)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        res = subprocess.CompletedProcess(args, proc.returncode, out.read(), err.read())
    return wall, usage.ru_maxrss * 1024, res


def bench(program: Path, outdir: Path, repeat: int = 1, jobs: int | None = None) -> dict:
    """Figures of posting ``program``: wall time, post time and peak memory are medians of ``repeat`` runs.
    ``jobs``: cnc post's --jobs (None: its default)."""
    walls, posts, rsss = [], [], []
    extra = [] if jobs is None else ["--jobs", str(jobs)]
    for _ in range(repeat):
        wall, rss, res = run_child([sys.executable, "-m", "cnc", "post", str(program), "-o", str(outdir)] + extra)
        if res.returncode != 0:
            return {"program": program.name, "error": res.stderr.strip()[-300:]}
        rep = json.loads((outdir / "report.json").read_text())
        size = (outdir / "setpoints.npz").stat().st_size
        shutil.rmtree(outdir)
        walls.append(wall)
        posts.append(rep["elapsed_s"])
        rsss.append(rss)
    wall, rss = statistics.median(walls), statistics.median(rsss)
    rep["elapsed_s"] = statistics.median(posts)
    rep["real_time_factor"] = rep["cycle_time_s"] / rep["elapsed_s"]
    return {"program": program.name, "lines": sum(1 for _ in open(program, errors="replace")),
            "periods": rep["periods"], "machine_s": rep["cycle_time_s"], "wall_s": wall,
            "post_s": rep["elapsed_s"], "setpoints_per_s": (rep["periods"] + 1) / wall,
            "rtf": rep["cycle_time_s"] / wall, "rtf_post": rep["real_time_factor"], "peak_mib": rss / 2 ** 20,
            "npz_mib": size / 2 ** 20, "spans": rep["spans"], "rounding_error_mm": rep["rounding_error_mm"],
            "limits_held": rep["limits_held"]}


def reference(repeat: int = 5) -> tuple[float, int]:
    """Median wall (s) and peak RSS (bytes) of ``python -c 'import cnc.post'`` (interpreter start + import)."""
    runs = [run_child([sys.executable, "-c", "import cnc.post"])[:2] for _ in range(repeat)]
    return statistics.median(r[0] for r in runs), int(statistics.median(r[1] for r in runs))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the generated 1,000,000-line program")
    ap.add_argument("--repeat", type=int, default=3, metavar="N",
                    help="runs per program; wall, post time and memory are medians (default 3)")
    ap.add_argument("--programs", nargs="+", type=Path, metavar="PROGRAM",
                    help="post these programs instead of the butterfly and the largest corpus programs")
    ap.add_argument("--jobs", type=int, nargs="+", choices=(1, 2), default=[None], metavar="J",
                    help="cnc post --jobs values to run each program with (default: cnc post's default); "
                         "'--jobs 1 2' gives both rows, interleaved")
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="bench_post_"))
    try:
        if args.programs:
            programs = list(args.programs)
        else:
            programs = [ROOT / "gcode_samples" / "butterfly.nc"]
            programs += [CORPUS / name for name in LARGEST if (CORPUS / name).exists()]
        if not args.quick:
            big = tmp / "million.nc"
            n = generate_million(big)
            print(f"generated {big.name}: {n} lines", file=sys.stderr)
            programs.append(big)
        sources = sorted((ROOT / "cnc").rglob("*.py"))
        uncached = sum(1 for f in sources if not os.path.exists(importlib.util.cache_from_source(str(f))))
        before = reference()
        compileall.compile_dir(ROOT / "cnc", quiet=1)
        ref_wall, ref_rss = reference()
        print(f"reference: python -c 'import cnc.post': {ref_wall:.3f} s wall, {ref_rss / 2 ** 20:.0f} MiB peak "
              f"(before byte-compiling cnc, {uncached} of {len(sources)} modules without bytecode: "
              f"{before[0]:.3f} s; PYTHONDONTWRITEBYTECODE={os.environ.get('PYTHONDONTWRITEBYTECODE', 'unset')})\n")
        print("| program | jobs | lines | periods | machine time (s) | wall (s) | post (s) | setpoints/s | real-time factor "
              "(wall / post only) | peak memory (MiB) | npz (MiB) | spans | rounding error (mm) | limits held |")
        print("|" + "---|" * 14)
        for program, jobs in ((p, j) for p in programs for j in args.jobs):
            r = bench(program, tmp / (program.name + ".post"), max(1, args.repeat), jobs)
            if "error" in r:
                print(f"| {r['program']} | error: {r['error']} |")
                continue
            print(f"| {r['program']} | {jobs or 'default'} | {r['lines']} | {r['periods']} | {r['machine_s']:.1f} | {r['wall_s']:.2f} | "
                  f"{r['post_s']:.2f} | {r['setpoints_per_s']:.3g} | {r['rtf']:.0f}x / {r['rtf_post']:.0f}x | "
                  f"{r['peak_mib']:.0f} | {r['npz_mib']:.0f} | {r['spans']} | {r['rounding_error_mm']:.2g} | "
                  f"{'yes' if r['limits_held'] else 'NO'} |", flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
