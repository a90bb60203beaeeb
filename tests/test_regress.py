"""``cnc regress``: committed goldens hold, and every kind of difference is reported as it should be."""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cnc.cli import main
from cnc.regress import (ROUNDING_ABS_TOL_MM, CountsDigest, compare, figure_kind, regress)

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "gcode_samples"
SMALL = ("helical_bore.nc", "inch_g91.nc")   # quick parts for the tmp-copy tests


def _cnc(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    """``python -m cnc ARGS`` in a fresh process."""
    return subprocess.run([sys.executable, "-m", "cnc", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=120)


def _run(*args: str) -> subprocess.CompletedProcess:
    """``cnc ARGS`` in this process (cnc.cli.main), captured like a subprocess (faster)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as exc:          # argparse usage errors
            code = int(exc.code or 0)
    return subprocess.CompletedProcess(["cnc", *args], code, out.getvalue(), err.getvalue())


@pytest.fixture
def small(tmp_path: Path) -> Path:
    """A copy of two small parts with goldens freshly written by ``regress(update=True)``
    (so these tests do not depend on the committed goldens being current)."""
    d = tmp_path / "parts"
    d.mkdir()
    for name in SMALL:
        shutil.copy(SAMPLES / name, d / name)
    assert regress([d], update=True).exit_code == 0
    return d


def _table_rows(out: str) -> dict[str, str]:
    """part name -> its status cell (the last column)."""
    rows = {}
    for line in out.splitlines()[1:]:
        parts = line.split()
        if parts and not line.startswith(" ") and parts[0].endswith((".nc", ".ngc", ".gcode", ".tap")):
            rows[parts[0]] = line
    return rows


def test_committed_samples_match_their_goldens_and_jobs_equal_serial():
    goldens = sorted(SAMPLES.glob("*.golden.json"))
    programs = sorted(p for p in SAMPLES.iterdir() if p.suffix == ".nc")
    assert len(goldens) == len(programs) >= 8
    before = set(SAMPLES.iterdir())
    parallel = _cnc("regress", "--jobs", "2")
    assert parallel.returncode == 0, parallel.stdout + parallel.stderr
    rows = _table_rows(parallel.stdout)
    assert sorted(rows) == sorted(p.name for p in programs)
    assert all(line.rstrip().endswith("same") for line in rows.values()), parallel.stdout
    assert set(SAMPLES.iterdir()) == before          # nothing left behind beside the programs


def test_jobs_output_equals_serial_output(small):
    serial = _run("regress", str(small))
    parallel = _run("regress", str(small), "--jobs", "2")
    assert serial.returncode == parallel.returncode == 0
    assert serial.stdout == parallel.stdout


def test_figures_are_those_of_cnc_post_and_digest_is_that_of_its_counts(small, tmp_path):
    out = tmp_path / "post"
    done = _run("post", str(small / "helical_bore.nc"), "-o", str(out))
    assert done.returncode == 0, done.stderr
    report = json.loads((out / "report.json").read_text())
    counts = np.load(out / "setpoints.npz")["counts"]
    golden = json.loads((small / "helical_bore.nc.golden.json").read_text())
    assert golden["counts_sha256"] == hashlib.sha256(counts.astype("<i8").tobytes()).hexdigest()
    assert golden["counts_rows"] == counts.shape[0] == report["periods"] + 1
    for key in ("periods", "spans", "cycle_time_s", "path_length_mm", "max_jerk_mm_s3"):
        assert golden["figures"][key] == report[key]
    assert [golden["figures"][f"final_counts.{a}"] for a in report["axes"]] == report["final_counts"]


def test_stream_reaches_the_planned_final_counts_exactly(small):
    (small / "inch_g91.nc").unlink()
    done = _run("regress", str(small), "--stream")
    assert done.returncode == 0, done.stdout + done.stderr
    assert _table_rows(done.stdout)["helical_bore.nc"].rstrip().endswith("same")


def test_counts_digest_is_chunking_independent():
    rng = np.random.default_rng(7)
    counts = rng.integers(-2**40, 2**40, size=(1000, 3))
    whole = hashlib.sha256(counts.astype("<i8").tobytes()).hexdigest()
    d = CountsDigest()
    for lo, hi in ((0, 1), (1, 500), (500, 999), (999, 1000)):
        d.update(counts[lo:hi])
    assert d.hexdigest() == whole and d.rows == 1000


def test_tampered_golden_is_changed_with_figure_and_amounts(small):
    path = small / "helical_bore.nc.golden.json"
    golden = json.loads(path.read_text())
    periods = golden["figures"]["periods"]
    golden["figures"]["periods"] = periods + 10
    golden["figures"]["cycle_time_s"] *= 1.001
    path.write_text(json.dumps(golden))
    done = _run("regress", str(small))
    assert done.returncode == 1
    rows = _table_rows(done.stdout)
    assert rows["helical_bore.nc"].rstrip().endswith("changed")
    assert rows["inch_g91.nc"].rstrip().endswith("same")
    assert f"periods: {periods + 10} -> {periods} (diff -10, rel " in done.stdout
    rel = [ln for ln in done.stdout.splitlines() if ln.strip().startswith("cycle_time_s:")]
    assert rel and "rel -9.990e-04" in rel[0]            # 1/1.001 - 1
    assert json.loads(path.read_text()) == golden         # nothing written without --update


def test_new_part_then_update_then_same(small):
    golden = small / "inch_g91.nc.golden.json"
    first = golden.read_text()
    golden.unlink()
    done = _run("regress", str(small))
    assert done.returncode == 1 and _table_rows(done.stdout)["inch_g91.nc"].rstrip().endswith("new")
    updated = _run("regress", str(small), "--update")
    assert updated.returncode == 0 and "new (golden written)" in updated.stdout
    assert golden.read_text() == first                   # deterministic: the same bytes again
    again = _run("regress", str(small))
    assert again.returncode == 0 and "2 parts: 2 same" in again.stdout
    assert not [p for p in small.iterdir() if p.name.startswith(".")]


def test_other_method_or_machine_is_changed_config_differs(small, tmp_path):
    done = _run("regress", str(small), "--method", "du2015")
    assert done.returncode == 1 and "method/config differs: method exact -> du2015" in done.stdout
    cfg = tmp_path / "slow.toml"
    cfg.write_text("[motion]\ntangential_jerk_mm_s3 = 20000.0\n")
    done = _run("regress", str(small), "--machine", str(cfg))
    assert done.returncode == 1
    assert "method/config differs: machine motion.tangential_jerk_mm_s3 30000.0 -> 20000.0" in done.stdout


def test_refused_programs(tmp_path):
    d = tmp_path / "corpus"
    d.mkdir()
    (d / "probe.ngc").write_text("G38.2 Z-1 F100\nM2\n")           # probing: refused as not supported
    shutil.copy(SAMPLES / "helical_bore.nc", d / "helical_bore.nc")
    strict = _run("regress", str(d))
    assert strict.returncode == 1
    allowed = _run("regress", str(d), "--allow-refused")
    row = _table_rows(allowed.stdout)["probe.ngc"]
    assert "refused: " in row and "line 1" in row
    assert _table_rows(allowed.stdout)["helical_bore.nc"].rstrip().endswith("new")
    assert allowed.returncode == 1                       # the new part still fails without --update
    updated = _run("regress", str(d), "--allow-refused", "--update")
    assert updated.returncode == 0
    assert not (d / "probe.ngc.golden.json").exists()


def test_corrupt_golden_fails_and_empty_directory_is_an_error(small, tmp_path):
    (small / "inch_g91.nc.golden.json").write_text("{not json")
    done = _run("regress", str(small))
    assert done.returncode == 1
    assert "failed: " in _table_rows(done.stdout)["inch_g91.nc"] and "not valid JSON" in done.stdout
    empty = tmp_path / "empty"
    empty.mkdir()
    done = _run("regress", str(empty))
    assert done.returncode == 1 and "no programs" in done.stderr


def test_update_refused_in_a_read_only_directory(small):
    os.chmod(small, stat.S_IRUSR | stat.S_IXUSR)
    try:
        done = _run("regress", str(small), "--update")
    finally:
        os.chmod(small, stat.S_IRWXU)
    assert done.returncode == 1
    assert "read-only: --update refused" in done.stderr
    assert sorted(p.name for p in small.iterdir()) == sorted(
        [n for n in SMALL] + [f"{n}.golden.json" for n in SMALL])


def test_shared_corpus_without_goldens_is_new_or_refused():
    corpus = Path(__file__).resolve().parents[2] / "shared" / "gcode_corpus"
    if not corpus.is_dir():
        pytest.skip("../shared/gcode_corpus absent")
    done = _run("regress", str(corpus), "--update")
    assert done.returncode == 1 and "read-only: --update refused" in done.stderr


# ---- the tolerance rules, on records built here --------------------------------------------

def _record(**figures) -> dict:
    base = {"periods": 1000, "spans": 3, "cycle_time_s": 1.0, "path_length_mm": 50.0,
            "rounding_error_mm": 0.0, "max_jerk_mm_s3": 30000.0, "final_position_mm.X": 50.0}
    base.update(figures)
    return {"method": "exact", "machine": {"motion": {"period_s": 0.001}}, "figures": base,
            "counts_sha256": "ab" * 32, "counts_rows": 1001}


def test_float_figures_within_relative_1e9_are_the_same():
    old = _record()
    assert compare(old, _record(cycle_time_s=1.0 * (1 + 5e-10), path_length_mm=50.0 * (1 - 5e-10))) == []
    changed = compare(old, _record(path_length_mm=50.0 * (1 + 1e-8)))
    assert len(changed) == 1 and changed[0].startswith("path_length_mm: 50 -> 50.0000005")


def test_rounding_error_is_absolute_1e9_mm():
    assert compare(_record(), _record(rounding_error_mm=0.9 * ROUNDING_ABS_TOL_MM)) == []
    assert compare(_record(), _record(rounding_error_mm=2 * ROUNDING_ABS_TOL_MM))[0].startswith(
        "rounding_error_mm: 0 -> 2e-09")


def test_integers_and_digest_are_exact():
    assert compare(_record(), _record(periods=1001)) == ["periods: 1000 -> 1001 (diff 1, rel +1.000e-03)"]
    new = _record()
    new["counts_sha256"] = "cd" * 32
    assert compare(_record(), new)[0].startswith("counts digest: abababababab -> cdcdcdcdcdcd")


def test_jerk_noise_floor_is_that_of_a_third_difference():
    """Rounding of s (|s| <= M) moves a third difference by up to 8 * 4 eps M / Ts^3 — and no more."""
    eps, m, ts = np.finfo(float).eps, 100.0, 0.001
    floor = 8 * 4 * eps * m / ts**3
    assert compare(_record(), _record(max_jerk_mm_s3=30000.0 + 0.9 * floor)) == []
    assert compare(_record(), _record(max_jerk_mm_s3=30000.0 + 1.1 * floor + 3e-5))
    assert figure_kind("max_jerk_mm_s3") == "rel:3" and figure_kind("final_counts.X") == "int"


def test_in_process_api_equals_cli(small, capsys):
    outcome = regress([small])
    assert outcome.exit_code == 0
    assert main(["regress", str(small)]) == 0
    assert capsys.readouterr().out == outcome.table + "\n" == _cnc("regress", str(small)).stdout
