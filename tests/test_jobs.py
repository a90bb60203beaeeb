"""Posting at scale (``cnc.jobs``, ``cnc post A B ... --jobs N / --cluster``): every program's output is the
one it gets posted alone, a failing program is one line and the others still finish, and the cluster path
(dask's LocalCluster on 127.0.0.1, skipped without the extra) gives the same files."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from cnc.cli import main
from cnc.commands import METHODS
from cnc.jobs import ClusterUnavailable, map_jobs, run_jobs
from cnc.plan.schedule import METHODS as PLAN_METHODS

PROGRAMS = {
    "square.nc": "G21 G90 G64\nG1 X10 F1200\nG1 Y10\nG1 X0\nG1 Y0\nM2\n",
    "arcs.nc": "G21 G90\nG0 X5 Y0\nG2 X-5 Y0 I-5 J0 F900\nG3 X5 Y0 I5 J0\nG4 P0.1\nG1 Z-1 F300\nM2\n",
    "bad.nc": "G21\nG1 X1 Q7 F600\nM2\n",            # Q is not used by G1: refused at line 2
    "helix.nc": "G21 G90 G17\nG0 X10 Y0\nG3 X10 Y0 Z-3 I-10 J0 P2 F1500\nM2\n",
}
ARRAYS = ("t", "s", "position", "counts", "span_end", "span_length")


def _fail_on_odd(x: int) -> int:
    if x % 2:
        raise ValueError(f"odd {x}")
    return 10 * x


@pytest.fixture()
def programs(tmp_path) -> list[Path]:
    paths = []
    for name, text in PROGRAMS.items():
        (tmp_path / name).write_text(text)
        paths.append(tmp_path / name)
    return paths


def _same_post(a: Path, b: Path) -> None:
    za, zb = np.load(a / "setpoints.npz"), np.load(b / "setpoints.npz")
    for name in ARRAYS:
        assert np.array_equal(za[name], zb[name]), name


def test_methods_named_for_the_command_line_are_the_planners():
    assert METHODS == tuple(PLAN_METHODS)


@pytest.mark.parametrize("jobs", [1, 2])
def test_run_jobs_gives_every_result_or_its_exception(jobs):
    args = [(i,) for i in range(5)]
    got = dict(run_jobs(_fail_on_odd, args, jobs=jobs))
    assert sorted(got) == list(range(5))
    for i, r in got.items():
        if i % 2:
            assert isinstance(r, ValueError) and str(r) == f"odd {i}"
        else:
            assert r == 10 * i
    assert map_jobs(_fail_on_odd, [(0,), (2,)], jobs=jobs) == [0, 20]


def test_several_programs_post_as_each_alone_and_a_failure_is_one_line(programs, tmp_path, capsys):
    root = tmp_path / "root"
    assert main(["post", *map(str, programs), "-o", str(root), "--jobs", "2"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and err[0].startswith("cnc: ") and "bad.nc:2:" in err[0]
    assert err[1] == "cnc: 1 of 4 programs failed"
    assert sorted(p.name for p in root.iterdir()) == ["arcs.nc.post", "helix.nc.post", "square.nc.post"]
    for prog in programs:
        if prog.name == "bad.nc":
            continue
        alone = tmp_path / f"alone-{prog.name}"
        assert main(["post", str(prog), "-o", str(alone)]) == 0
        _same_post(root / f"{prog.name}.post", alone)


def test_serial_batch_equals_parallel_batch_and_collisions_are_refused(programs, tmp_path, capsys):
    good = [p for p in programs if p.name != "bad.nc"]
    assert main(["post", *map(str, good), "-o", str(tmp_path / "serial")]) == 0
    assert main(["post", *map(str, good), "-o", str(tmp_path / "parallel"), "--jobs", "3"]) == 0
    for p in good:
        _same_post(tmp_path / "serial" / f"{p.name}.post", tmp_path / "parallel" / f"{p.name}.post")
    capsys.readouterr()
    assert main(["post", str(good[0]), str(good[0]), "-o", str(tmp_path / "twice")]) == 1
    assert "would both be written" in capsys.readouterr().err and not (tmp_path / "twice").exists()


def test_missing_dask_is_one_clear_line(programs, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)     # import fails as if not installed
    with pytest.raises(ClusterUnavailable, match=r"pip install"):
        map_jobs(_fail_on_odd, [(0,)], cluster="tcp://127.0.0.1:8786")
    assert main(["post", str(programs[0]), "--cluster", "tcp://127.0.0.1:8786", "-o", str(tmp_path / "x")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cnc: --cluster: needs dask.distributed")


def test_cluster_posts_the_same_files(programs, tmp_path, capsys):
    distributed = pytest.importorskip("dask.distributed")
    good = [p for p in programs if p.name != "bad.nc"]
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, protocol="tcp",
                                  host="127.0.0.1", scheduler_port=0, dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        assert main(["post", *map(str, programs), "-o", str(tmp_path / "c"), "--cluster", address]) == 1
        assert dict(run_jobs(_fail_on_odd, [(1,), (4,)], cluster=address))[1] == 40
    err = capsys.readouterr().err
    assert "bad.nc:2:" in err and "1 of 4 programs failed" in err
    assert main(["post", *map(str, good), "-o", str(tmp_path / "serial")]) == 0
    for p in good:
        _same_post(tmp_path / "c" / f"{p.name}.post", tmp_path / "serial" / f"{p.name}.post")
