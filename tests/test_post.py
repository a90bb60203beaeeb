"""`cnc post` and cnc.post: output files, arrays, report figures, atomicity, errors, streaming API."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cnc.cli import main
from cnc.config import Machine
from cnc.post import iter_setpoints, post_program

ROOT = Path(__file__).resolve().parents[1]
ARRAYS = {"t": np.float64, "s": np.float64, "position": np.float64, "counts": np.int64,
          "axes": np.str_, "span_end": np.int64, "span_length": np.float64, "period_s": np.float64,
          "axis_limits": np.float64, "path_limits": np.float64, "contour_deviation_mm": np.float64,
          "contour_tolerance_mm": np.float64}
PROGRAM = """G21 G90 G17
G0 X5 Y0
G1 X25 Y0 F3000
G3 X35 Y10 I0 J10
G1 Y20
G4 P0.05
G2 X35 Y20 Z-2 I-5 J0 F1200
G1 X0 Y0 Z0 F6000
M2
"""


@pytest.fixture
def prog(tmp_path):
    p = tmp_path / "part.nc"
    p.write_text(PROGRAM)
    return p


def test_cli_writes_exactly_the_listed_arrays(prog, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["post", str(prog), "-o", str(out), "--csv"]) == 0
    summary = capsys.readouterr().out
    assert "rounding error" in summary and "mm/s^2" in summary and "limits held    yes" in summary
    assert sorted(p.name for p in out.iterdir()) == [".cnc-post", "report.json", "setpoints.csv", "setpoints.npz"]
    z = np.load(out / "setpoints.npz")
    assert sorted(z.files) == sorted(ARRAYS)
    for name, dtype in ARRAYS.items():
        assert np.issubdtype(z[name].dtype, dtype), name
    n1 = z["t"].shape[0]
    assert z["s"].shape == (n1,) and z["position"].shape == (n1, 3) and z["counts"].shape == (n1, 3)
    assert list(z["axes"]) == ["X", "Y", "Z"]
    assert z["span_end"].shape == z["span_length"].shape and z["span_end"][-1] <= n1 - 1
    assert np.array_equal(z["t"], np.arange(n1) * 1e-3) and z["s"][0] == 0.0

    rep = json.loads((out / "report.json").read_text())
    for key in ("program", "method", "period_s", "axes", "counts_per_mm", "periods", "cycle_time_s",
                "path_length_mm", "spans", "rounding_error_mm", "max_feedrate_mm_s", "max_acceleration_mm_s2",
                "max_jerk_mm_s3", "max_chord_error_mm", "limits", "final_position_mm", "final_counts",
                "elapsed_s", "axis_max_velocity_mm_s"):
        assert key in rep, key
    assert rep["periods"] == n1 - 1 and rep["cycle_time_s"] == pytest.approx((n1 - 1) * 1e-3)
    assert rep["spans"] == z["span_end"].size
    # the report's figures equal the same figures computed here from the npz arrays
    s, ts = z["s"], 1e-3
    v = np.diff(s) / ts
    a = np.diff(v) / ts
    j = np.diff(a) / ts
    assert rep["max_feedrate_mm_s"] == pytest.approx(v.max(), rel=1e-12)
    assert rep["max_acceleration_mm_s2"] == pytest.approx(np.abs(a).max(), rel=1e-12)
    assert rep["max_jerk_mm_s3"] == pytest.approx(np.abs(j).max(), rel=1e-12)
    pv = np.abs(np.diff(z["position"], axis=0)).max(axis=0) / ts
    assert list(rep["axis_max_velocity_mm_s"].values()) == pytest.approx(pv.tolist(), rel=1e-12)
    cum = np.cumsum(z["span_length"])         # the cumulative span length (pairwise sum() rounds differently)
    err = max(np.abs(s[z["span_end"]] - cum).max(), abs(s[-1] - cum[-1]))
    assert rep["rounding_error_mm"] == pytest.approx(err, abs=1e-15) and err <= 1e-9
    assert rep["final_position_mm"] == pytest.approx([0, 0, 0], abs=1e-9)
    assert rep["final_counts"] == [0, 0, 0]
    assert rep["max_chord_error_mm"] <= 1e-3 and rep["limits_held"]
    # path length: 20 + 90deg arc r=10 + 10 + dwell + helix (full circle r=5, rise 2) + line back; + the rapid
    helix = math.hypot(2 * math.pi * 5, 2)
    # (G64: the corners are blended within 0.01 mm, each transition a little shorter than the corner it cuts)
    programmed = 5 + 20 + 5 * math.pi + 10 + helix + math.hypot(35, 20, 2)
    assert programmed - 0.02 <= rep["path_length_mm"] <= programmed

    csv = np.loadtxt(out / "setpoints.csv", delimiter=",", skiprows=1)
    assert csv.shape == (n1, 6)
    assert np.array_equal(csv[:, 0], np.arange(n1))
    assert np.abs(csv[:, 3:] - z["position"]).max() < 1e-8


def test_default_outdir_and_plots(prog):
    assert main(["post", str(prog), "--plot"]) == 0
    out = prog.with_name("part.nc.post")
    names = sorted(p.name for p in out.iterdir())
    assert names == [".cnc-post", "path.png", "profile.png", "report.json", "setpoints.npz"]
    assert (out / "profile.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # a second post replaces the directory atomically
    assert main(["post", str(prog), "--method", "du2015"]) == 0
    assert json.loads((out / "report.json").read_text())["method"] == "du2015"
    assert not (out / "profile.png").exists()
    assert [p.name for p in prog.parent.iterdir() if p.name.startswith(".")] == []


def test_bad_program_file_line_col_exit_1_and_no_outdir(tmp_path, capsys):
    bad = tmp_path / "bad.nc"
    bad.write_text("G21\nG1 X10 F600\nG1 X20 Y\nG1 X30\n")
    out = tmp_path / "bad.out"
    assert main(["post", str(bad), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert f"{bad}:3:" in err and "Traceback" not in err
    assert not out.exists() and list(tmp_path.iterdir()) == [bad]       # no output, no temporary left


def test_error_late_in_stream_leaves_old_output_untouched(tmp_path, prog):
    out = tmp_path / "keep"
    post_program(prog, out, Machine())
    before = (out / "setpoints.npz").read_bytes()
    bad = tmp_path / "late.nc"
    bad.write_text(PROGRAM.replace("M2", "G1 X1 Q\nM2"))
    with pytest.raises(Exception) as exc:
        post_program(bad, out, Machine())
    assert "late.nc:9:" in str(exc.value)
    assert (out / "setpoints.npz").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep", "late.nc", "part.nc"]


def test_iter_setpoints_stream_matches_npz(prog, tmp_path):
    header, chunks = iter_setpoints(prog, Machine())
    assert header.axes == ("X", "Y", "Z") and header.period_s == 1e-3
    assert np.array_equal(header.start_counts, [0, 0, 0])
    chunks = list(chunks)
    z = np.load(post_program(prog, tmp_path / "o", Machine()).outdir / "setpoints.npz")
    assert np.array_equal(np.concatenate([c.counts for c in chunks]), z["counts"])
    assert np.array_equal(np.concatenate([c.s for c in chunks]), z["s"])
    # also from lines instead of a path
    _, it = iter_setpoints(PROGRAM.splitlines(), Machine())
    assert np.array_equal(np.concatenate([c.position for c in it]), z["position"])


def test_npz_written_from_many_chunks(tmp_path):
    # 200 mm at 1 mm/s: 200k periods, several chunks streamed into the npz
    p = tmp_path / "slow.nc"
    p.write_text("G1 X200 F60\nM2\n")
    rep = post_program(p, None, Machine())
    z = np.load(rep.outdir / "setpoints.npz")
    assert z["s"].size == rep["periods"] + 1 > 3 * 65536
    assert z["position"][-1].tolist() == [200.0, 0.0, 0.0]
    assert np.array_equal(z["counts"][:, 0], np.rint(z["position"][:, 0] * 10000).astype(np.int64))
    # the running figures, computed chunk by chunk, equal those of the whole array (across chunk borders)
    v = np.diff(z["s"]) / 1e-3
    a = np.diff(v) / 1e-3
    assert rep["max_feedrate_mm_s"] == v.max()
    assert rep["max_acceleration_mm_s2"] == np.abs(a).max()
    assert rep["max_jerk_mm_s3"] == np.abs(np.diff(a)).max() / 1e-3


def test_console_script_module_entry(prog, tmp_path):
    r = subprocess.run([sys.executable, "-m", "cnc", "post", str(prog), "-o", str(tmp_path / "m")],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert "cycle time" in r.stdout and "s (" in r.stdout


def test_stream_stats_equal_whole_array_figures_for_any_chunking():
    from cnc.report import StreamStats
    from cnc.setpoints import SetpointChunk
    rng = np.random.default_rng(3)
    n = 5000
    s = np.cumsum(np.abs(rng.normal(0.05, 0.02, n)))
    pos = np.column_stack([np.sin(s), np.cos(s), s / 10])
    cuts = np.sort(rng.choice(np.arange(1, n), 40, replace=False))
    st = StreamStats(1e-3, 3)
    for a, b in zip(np.r_[0, cuts], np.r_[cuts, n]):         # chunks of 1 row and more
        st.update(SetpointChunk(int(a), np.arange(a, b) * 1e-3, s[a:b], pos[a:b], np.zeros((b - a, 3), np.int64)))
    v = np.diff(s) / 1e-3
    acc = np.diff(v) / 1e-3
    jerk = np.diff(acc) / 1e-3
    assert st.v_max == v.max() and st.a_max == np.abs(acc).max() and st.j_max == np.abs(jerk).max()
    pj = np.abs(np.diff(pos, 3, axis=0)) / 1e-9
    assert st.axis_j == pytest.approx(pj.max(axis=0), rel=1e-12)


def test_readme_command_butterfly_plot(tmp_path, capsys):
    # mirrors the README's `cnc post gcode_samples/butterfly.nc --plot` (into a temporary OUTDIR)
    out = tmp_path / "bfly"
    assert main(["post", str(ROOT / "gcode_samples" / "butterfly.nc"), "--plot", "-o", str(out)]) == 0
    assert "limits held    yes" in capsys.readouterr().out
    rep = json.loads((out / "report.json").read_text())
    assert rep["rounding_error_mm"] <= 1e-9
    assert rep["max_acceleration_mm_s2"] <= 1000 and rep["max_jerk_mm_s3"] <= 30000      # exactly (Table 1)
    assert rep["final_position_mm"] == pytest.approx([54.492, 52.139, 0.0], abs=1e-12)   # last control point
    assert (out / "path.png").exists() and (out / "profile.png").exists()


def _tool(name):
    import importlib.util
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_reproduce_table2_targets(capsys):
    assert _tool("reproduce_table2").main([]) == 0
    rows = [r for r in capsys.readouterr().out.splitlines() if r.startswith("| ") and "method" not in r]
    cells = {r.split("|")[1].strip(): [c.strip() for c in r.split("|")[2:]] for r in rows}
    assert set(cells) >= {"du2015", "he2023", "exact", "naive"}
    exact, he = cells["exact"], cells["he2023"]
    assert float(exact[0]) <= 1e-9 and float(he[0]) <= 1e-9                # rounding error
    assert float(exact[2]) <= 1000 and float(exact[3]) <= 30000            # max acceleration, jerk
    assert float(cells["du2015"][0]) > 0.1                                 # du2015 shows its rounding error


def test_bench_tool_runs_a_post_in_a_subprocess(tmp_path):
    bench = _tool("bench_post")
    prog = tmp_path / "small.nc"
    n = bench.generate_million(prog, rows=3, per_row=20)
    assert n == 3 + 3 * 21 + 2
    r = bench.bench_program(prog, tmp_path, repeat=1)
    assert r["machine_s"] > 0 and r["cpu_s"] > 0 and r["peak_mib"] > 10
    assert r["rtf"] == r["machine_s"] / r["cpu_s"]
    assert not (tmp_path / "out").exists()
    same = bench.bench_program(prog, tmp_path, repeat=1, reference=bench.ROOT)    # this tree as its own reference
    assert same["machine_s"] == r["machine_s"] and same["ref_cpu_s"] > 0
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("mode, feed, key", [("G61", 3000, "not_blended"), ("G64 P0", 3000, "not_blended"),
                                             ("G64 P0.5", 600, "blended")])
def test_report_counts_every_corner_of_a_square(mode, feed, key):
    """A closed square of 4 lines has 3 interior corners (the last line ends the program): each is counted
    once, under the rule the mode selects; a stop where the program holds leaves v = 0 in the setpoints."""
    from cnc.post import post_stats
    lines = ["G21 G90 " + mode, f"G1 F{feed} X20", "Y20", "X0", "Y0", "M2"]
    report = post_stats(lines, Machine())
    corners = report.data["corners"]
    assert corners["blended"] + corners["stopped"] + corners["not_blended"] == 3
    assert corners[key] == 3
    assert report.data["limits_held"]


def test_summary_names_the_corner_counts():
    from cnc.post import post_stats
    text = post_stats(["G21 G90 G61", "G1 F3000 X20", "Y20", "M2"], Machine()).summary()
    assert "corners        0 blended, 0 stopped at (faster than blending), 1 not blended" in text
