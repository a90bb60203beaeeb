"""The ``cnc`` process (``cnc.cli.run``): after ``cnc post`` its files are in place, everything it printed
arrives, and the exit status is kept."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from cnc.config import Machine

ROOT = Path(__file__).resolve().parents[1]


def cnc(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cnc", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300)


def test_post_output_and_printout_arrive_whole(tmp_path):
    prog = tmp_path / "p.nc"
    prog.write_text("G21 G90\nG0 X0 Y0\nG1 X10 F600\nG1 Y10 F99999999\nM2\n")
    r = cnc("post", str(prog), "-o", str(tmp_path / "out"), "--csv", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "clamped" in r.stdout and r.stdout.rstrip().endswith("(setpoints.npz, report.json, setpoints.csv)")
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    z = np.load(tmp_path / "out" / "setpoints.npz")
    csv = (tmp_path / "out" / "setpoints.csv").read_text().splitlines()
    assert rep["periods"] + 1 == len(z["counts"]) == len(csv) - 1          # every row written, to the end
    assert np.array_equal(z["position"][-1], [10.0, 10.0, 0.0])                 # the program's end point
    assert np.array_equal(z["counts"][-1], np.rint(z["position"][-1] * np.array(Machine().axes.counts_per_mm)))


def test_post_exit_status_is_kept(tmp_path):
    r = cnc("post", str(tmp_path / "missing.nc"), cwd=tmp_path)
    assert r.returncode == 1 and "missing.nc" in r.stderr and "Traceback" not in r.stderr
    r = cnc("parse", str(ROOT / "gcode_samples" / "butterfly.nc"), cwd=tmp_path)   # the ordinary exit
    assert r.returncode == 0 and r.stdout
