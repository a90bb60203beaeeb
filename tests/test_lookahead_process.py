"""The look-ahead in a second process (cnc.lookahead_process): the same output as one process, bit for bit,
errors raised in the parent as in one process, no process left behind, and the policy of when it is used."""

from __future__ import annotations

import json
import multiprocessing
import os
from pathlib import Path

import numpy as np
import pytest

from cnc import lookahead_process
from cnc.cli import main
from cnc.config import Machine
from cnc.errors import InputError
from cnc.lookahead import PlanError
from cnc.post import Pipeline, iter_setpoints, post_program

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT.parent / "shared" / "gcode_corpus"

pytestmark = pytest.mark.skipif(not lookahead_process.available(), reason="needs fork and 2 cores")

# lines with short non-tangent junctions, arcs, a helix, a dwell and a stop, rapid/feed changes
HEAD = "G21 G90 G17\nG0 X0 Y0 Z1\nG1 Z0 F600\n"
TAIL = "G0 Z5\nM2\n"


def zigzag(n: int, step: float = 0.3) -> str:
    rows = []
    for i in range(n):                   # rows of 1000 moves, back and forth, 3 mm apart
        j = i % 1000 if (i // 1000) % 2 == 0 else 999 - i % 1000
        x, y = step * (j + 1), 3.0 * (i // 1000) + 0.05 * (i % 2)
        rows.append(f"X{x:.4f} Y{y:.4f} F{900 + 300 * (i % 3)}")
        if i % 97 == 50:
            rows.append("G4 P0.01")
        if i % 211 == 100:
            rows.append("M0")
        if i % 53 == 20:                 # a half circle out and a helical half circle back, radius 1 mm
            rows.append(f"G3 X{x + 2:.4f} Y{y:.4f} I1 J0")
            rows.append(f"G3 X{x:.4f} Y{y:.4f} Z-0.5 I-1 J0")
            rows.append("G1 Z0")
    return "\n".join(rows) + "\n"


def post_both(program: Path, tmp_path: Path, machine=None):
    machine = machine or Machine()
    out = {}
    for jobs in (1, 2):
        rep = post_program(program, tmp_path / f"j{jobs}", machine, jobs=jobs)
        z = np.load(tmp_path / f"j{jobs}" / "setpoints.npz")
        out[jobs] = ({k: z[k] for k in z.files}, json.loads((tmp_path / f"j{jobs}" / "report.json").read_text()),
                     rep)
    return out


def assert_same(out):
    (a, ra, _), (b, rb, _) = out[1], out[2]
    assert sorted(a) == sorted(b)
    for k in a:
        assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k]), k
    for timing in ("elapsed_s", "real_time_factor", "setpoints_per_s"):
        ra.pop(timing), rb.pop(timing)
    assert ra == rb


def test_two_processes_give_the_one_process_output_bit_for_bit(tmp_path):
    prog = tmp_path / "zig.nc"
    prog.write_text(HEAD + zigzag(1500) + TAIL)
    out = post_both(prog, tmp_path)
    assert_same(out)
    rep = out[2][1]
    assert rep["holds"] >= 7 and rep["periods"] > 1000       # dwells and stops crossed the pipe too
    assert not multiprocessing.active_children()


def test_repaired_spans_cross_the_pipe(tmp_path):
    """The butterfly NURBS: the in-span curvature check splits spans (sent whole by the child)."""
    prog = ROOT / "gcode_samples" / "butterfly.nc"
    out = post_both(prog, tmp_path)
    assert_same(out)
    assert out[2][1]["spans"] > 27                    # 26 NURBS spans + the approach, then splits
    assert out[2][1]["repairs"] == out[1][1]["repairs"] > 0    # the child's statistics reach the parent


@pytest.mark.skipif(not (CORPUS / "lcnc_tp_LHchips4_edgecam.ngc").exists(), reason="needs ../shared corpus")
def test_corpus_program_two_processes_equal_one(tmp_path):
    out = post_both(CORPUS / "lcnc_tp_LHchips4_edgecam.ngc", tmp_path)
    assert_same(out)


def test_bad_input_late_in_the_program_is_the_same_error(tmp_path):
    prog = tmp_path / "bad.nc"
    body = HEAD + zigzag(400)
    prog.write_text(body + "G1 X1 Q\n" + TAIL)
    line = body.count("\n") + 1
    errors = []
    for jobs in (1, 2):
        with pytest.raises(InputError) as exc:
            post_program(prog, tmp_path / f"o{jobs}", Machine(), jobs=jobs)
        errors.append((exc.value.file, exc.value.line, exc.value.col, exc.value.message))
        assert not (tmp_path / f"o{jobs}").exists()          # no output on bad input
    assert errors[0] == errors[1] and errors[0][1] == line
    assert not multiprocessing.active_children()


def fails_in_child(tmp_path: Path, match: str) -> None:
    """Post a small program in two processes: PlanError matching ``match``, no output, no process left."""
    prog = tmp_path / "p.nc"
    prog.write_text(HEAD + zigzag(50) + TAIL)
    with pytest.raises(PlanError, match=match):
        post_program(prog, tmp_path / "o", Machine(), jobs=2)
    assert not (tmp_path / "o").exists() and not multiprocessing.active_children()


def test_a_planning_failure_in_the_child_is_raised_in_the_parent(tmp_path, monkeypatch):
    class Failing(lookahead_process.Lookahead):
        def run(self, stream):
            raise PlanError("no admissible plan near source line 3 (test)")
            yield

    monkeypatch.setattr(lookahead_process, "Lookahead", Failing)     # forked: the child sees it
    fails_in_child(tmp_path, "source line 3")


def test_a_child_that_dies_is_a_plan_error(tmp_path, monkeypatch):
    monkeypatch.setattr(lookahead_process, "_plan_child", lambda conn, *a: os._exit(3))
    fails_in_child(tmp_path, "ended without a result")


def test_an_abandoned_stream_stops_the_child(tmp_path):
    prog = tmp_path / "p.nc"
    prog.write_text(HEAD + zigzag(3000) + TAIL)
    pipe = Pipeline(prog, Machine(), jobs=2, chunk_rows=100)
    chunks = pipe.chunks()
    first = next(chunks)
    assert first.k0 == 0 and len(first) == 100
    chunks.close()
    assert not multiprocessing.active_children()


def test_when_two_processes_are_used(tmp_path, monkeypatch):
    small, big = tmp_path / "small.nc", tmp_path / "big.nc"
    small.write_text(HEAD + TAIL)
    big.write_text(HEAD + zigzag(4000) + TAIL)
    assert big.stat().st_size >= lookahead_process.MIN_BYTES > small.stat().st_size
    m = Machine()
    assert not Pipeline(small, m).two_processes() and Pipeline(big, m).two_processes()
    assert Pipeline(small, m, jobs=2).two_processes() and not Pipeline(big, m, jobs=1).two_processes()
    assert not Pipeline(iter(["G1 X1 F100"]), m, jobs=2).two_processes()     # lines, not a file
    monkeypatch.setattr(lookahead_process, "MAX_BYTES", 1000)
    assert not Pipeline(big, m).two_processes()                             # too big: read twice
    monkeypatch.setattr(lookahead_process, "_disabled", True)              # cnc regress --jobs workers
    assert not Pipeline(big, m, jobs=2).two_processes()
    monkeypatch.setattr(lookahead_process, "_disabled", False)
    monkeypatch.setattr(multiprocessing.current_process(), "daemon", True)  # a daemon: no children
    assert not Pipeline(big, m, jobs=2).two_processes()


def test_regress_workers_post_in_one_process():
    from concurrent.futures import ProcessPoolExecutor
    from cnc import regress
    with ProcessPoolExecutor(max_workers=1, initializer=regress._one_process_posts) as pool:
        assert pool.submit(lookahead_process.available).result() is False


def test_iter_setpoints_stream_is_the_same_with_two_processes(tmp_path):
    prog = tmp_path / "p.nc"
    prog.write_text(HEAD + zigzag(4000) + TAIL)
    assert Pipeline(prog, Machine()).two_processes()           # the post's default for this size
    _, two = iter_setpoints(prog, Machine(), jobs=2)
    one = Pipeline(prog, Machine(), chord_error=False, chunk_rows=1000, jobs=1).chunks()
    a = np.concatenate([c.counts for c in two])
    b = np.concatenate([c.counts for c in one])
    assert np.array_equal(a, b)


def test_cli_jobs_flag(tmp_path, capsys):
    prog = tmp_path / "p.nc"
    prog.write_text(HEAD + zigzag(300) + TAIL)
    for jobs in ("1", "2"):
        assert main(["post", str(prog), "-o", str(tmp_path / jobs), "--jobs", jobs]) == 0
    capsys.readouterr()
    a, b = (np.load(tmp_path / j / "setpoints.npz") for j in ("1", "2"))
    assert np.array_equal(a["counts"], b["counts"]) and np.array_equal(a["s"], b["s"])
    with pytest.raises(SystemExit):
        main(["post", str(prog), "--jobs", "3"])


def test_an_exception_that_does_not_pickle_arrives_as_a_plan_error(tmp_path, monkeypatch):
    class Unpicklable(RuntimeError):
        def __reduce__(self):
            raise TypeError("cannot pickle")

    class Failing(lookahead_process.Lookahead):
        def run(self, stream):
            raise Unpicklable("a lock inside")
            yield

    monkeypatch.setattr(lookahead_process, "Lookahead", Failing)
    fails_in_child(tmp_path, "look-ahead process failed: Unpicklable")


def test_one_allowed_cpu_means_one_process(monkeypatch):
    if not hasattr(os, "sched_getaffinity"):
        pytest.skip("no CPU affinity on this OS")
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0})     # e.g. a container limited to 1 CPU
    assert not lookahead_process.available()


def test_ctrl_c_in_the_child_prints_no_traceback(tmp_path, monkeypatch, capfd):
    class Interrupted(lookahead_process.Lookahead):
        def run(self, stream):
            raise KeyboardInterrupt
            yield

    monkeypatch.setattr(lookahead_process, "Lookahead", Interrupted)
    fails_in_child(tmp_path, "ended without a result")   # the parent, not interrupted itself here, reports it
    assert "Traceback" not in capfd.readouterr().err
