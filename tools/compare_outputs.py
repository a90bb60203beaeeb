"""Compare ``cnc post`` of this tree with ``cnc post`` of a reference tree, program by program.

Every program is posted twice in subprocesses, ``python -m cnc post PROGRAM -o DIR`` with PYTHONPATH set to
this tree and to the reference (default /work/main), then every array of setpoints.npz (t, s, position,
counts, span_end, span_length, axes) and every figure of report.json (the span records, the chord error,
...; not the timings) are compared. Arrays are compared exactly; where they differ the largest absolute
difference is printed. A program both trees refuse is "refused (both)" when the exit status and the place
of the error (file:line:col) agree.

With ``--tolerance TOL`` a float array or report figure that differs by at most TOL x (1 + |reference|)
counts as "within TOL" (same shapes, same integers): for a change that reorders float arithmetic on purpose
and must leave the plan itself (spans, period counts, every integer) unchanged.

    python tools/compare_outputs.py                       # gcode_samples/ and ../shared/gcode_corpus/
    python tools/compare_outputs.py --reference /tmp/ref A.nc B.ngc

Exit status 1 if any program differs.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SUFFIXES = (".nc", ".ngc", ".gcode", ".tap")
TIMINGS = {"elapsed_s", "real_time_factor", "setpoints_per_s", "program"}


def programs(paths: list[Path]) -> list[Path]:
    out = []
    for p in paths:
        out += sorted(q for q in p.iterdir() if q.suffix in SUFFIXES) if p.is_dir() else [p]
    return out


def post(tree: Path, program: Path, outdir: Path) -> tuple[int, str]:
    """Run ``cnc post`` of ``tree`` on ``program`` into ``outdir``: (exit status, stderr)."""
    machine = program.with_name(program.stem + ".machine.toml")
    cmd = [sys.executable, "-m", "cnc", "post", str(program), "-o", str(outdir)]
    if machine.exists():
        cmd += ["--machine", str(machine)]
    env = dict(os.environ, PYTHONPATH=str(tree))
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=tree)
    return r.returncode, r.stderr.strip()


def where(stderr: str) -> str:
    """The place of a one-line error ``cnc: file:line:col: message`` (its wording may change)."""
    last = stderr.strip().splitlines()[-1] if stderr.strip() else ""
    head = last.split(": ")
    return ": ".join(head[:2])


def _near(x, y, tol: float) -> bool:
    """Whether two report values agree within ``tol`` relative (exactly for everything but floats)."""
    if isinstance(x, float) and isinstance(y, (int, float)) or isinstance(y, float) and isinstance(x, int):
        return abs(x - y) <= tol * (1.0 + abs(y))
    if isinstance(x, dict) and isinstance(y, dict):
        return x.keys() == y.keys() and all(_near(x[k], y[k], tol) for k in x)
    if isinstance(x, list) and isinstance(y, list):
        return len(x) == len(y) and all(_near(u, v, tol) for u, v in zip(x, y))
    return x == y


def differences(a: Path, b: Path, tol: float = 0.0) -> tuple[list[str], list[str]]:
    """(differences, differences within ``tol``) between two output directories (both empty: identical)."""
    out, near = [], []
    za, zb = np.load(a / "setpoints.npz"), np.load(b / "setpoints.npz")
    for name in sorted(set(za.files) | set(zb.files)):
        if name not in za.files or name not in zb.files:
            out.append(f"{name}: only in one")
            continue
        x, y = za[name], zb[name]
        if x.shape != y.shape:
            out.append(f"{name}: shape {x.shape} != {y.shape}")
        elif not np.array_equal(x, y):
            if x.dtype.kind in "fiu":
                diff = np.abs(x.astype(np.float64) - y.astype(np.float64))
                line = f"{name}: {int(np.count_nonzero(diff))} values differ, max |diff| {diff.max():.3g}"
                ok = x.dtype.kind == "f" and tol > 0 and bool(np.all(diff <= tol * (1.0 + np.abs(y))))
                (near if ok else out).append(line)
            else:
                out.append(f"{name}: differs")
    ra, rb = (json.loads((d / "report.json").read_text()) for d in (a, b))
    for key in sorted((set(ra) | set(rb)) - TIMINGS):
        if ra.get(key) != rb.get(key):
            line = f"report {key}: {ra.get(key)!r} != {rb.get(key)!r}"[:200]
            (near if tol > 0 and _near(ra.get(key), rb.get(key), tol) else out).append(line)
    return out, near


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("programs", nargs="*", type=Path, help="programs or directories "
                    "(default: gcode_samples/ and ../shared/gcode_corpus/)")
    ap.add_argument("--reference", type=Path, default=Path("/work/main"), help="the reference source tree")
    ap.add_argument("--tolerance", type=float, default=0.0, metavar="TOL",
                    help="accept float differences up to TOL x (1 + |reference|) (default 0: exact)")
    args = ap.parse_args()
    paths = args.programs or [ROOT / "gcode_samples", ROOT.parent / "shared" / "gcode_corpus"]
    progs = programs([p for p in paths if p.exists()])
    bad = near_count = 0
    with tempfile.TemporaryDirectory() as tmp:
        for i, prog in enumerate(progs):
            new, ref = Path(tmp) / f"{i}-new", Path(tmp) / f"{i}-ref"
            (rc_new, err_new), (rc_ref, err_ref) = post(ROOT, prog, new), post(args.reference, prog, ref)
            if rc_new or rc_ref:
                same = rc_new == rc_ref and where(err_new) == where(err_ref)
                status = "refused (both)" if same else "DIFFERENT exit"
                diffs = [] if same else [f"{rc_new}: {err_new[-160:]}", f"{rc_ref}: {err_ref[-160:]}"]
            else:
                diffs, near = differences(new, ref, args.tolerance)
                status = "DIFFERENT" if diffs else f"within {args.tolerance:g}" if near else "identical"
                diffs += near
                near_count += bool(near) and status != "DIFFERENT"
            bad += status.startswith("DIFFERENT")
            print(f"{prog.name}: {status}", flush=True)
            for d in diffs:
                print(f"    {d}", flush=True)
    print(f"{len(progs)} programs, {bad} different, {near_count} within the tolerance "
          f"(reference {args.reference})")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
