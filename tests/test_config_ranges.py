"""Every number of the machine file has a documented valid range; a value outside it is refused with the range in the
message; settings that cannot hold together are refused or warned about, never reported as "limits held"."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import cnc.bus.config as bus_cfg
import cnc.config as cfg
from cnc.bus.config import bus_config, servo_config
from cnc.cli import main
from cnc.config import Machine, config_warnings, load_machine
from cnc.errors import InputError
from cnc.post import post_program

ROOT = Path(__file__).resolve().parents[1]
BUTTERFLY = ROOT / "gcode_samples" / "butterfly.nc"

TABLES = [("motion", cfg.RANGES), ("axes", cfg.RANGES), ("bus", bus_cfg.RANGES), ("servo", bus_cfg.RANGES)]
VECTOR = {"counts_per_mm", "min_mm", "max_mm", "start_mm", "node_ids", "max_velocity_mm_s",
          "max_acceleration_mm_s2", "max_jerk_mm_s3"}


def toml_value(table: str, key: str, x: float) -> str:
    """``key = x`` as TOML; integers where the key is an integer, lists for per-axis keys."""
    integer = isinstance(bus_cfg.RANGES.get(table, {}).get(key, (0.0,))[0], int)
    text = str(int(x)) if integer else repr(float(x))
    if key in VECTOR:
        return f"{key} = [{text}, {text}, {text}]" if key != "node_ids" else f"{key} = [{text}, 2, 3]"
    return f"{key} = {text}"


def load(tmp_path: Path, text: str) -> Machine:
    f = tmp_path / "m.toml"
    f.write_text(text)
    m = load_machine(f)
    bus_config(m)
    servo_config(m)
    return m


CASES = [(t, k, lo, hi, unit) for t, ranges in TABLES for k, (lo, hi, unit) in ranges[t].items()]


@pytest.mark.parametrize("table, key, lo, hi, unit", CASES, ids=[f"{c[0]}.{c[1]}" for c in CASES])
def test_outside_the_range_is_refused_with_the_range(tmp_path, table, key, lo, hi, unit):
    integer = isinstance(lo, int)
    below = lo - 1 if integer else lo * 0.5 if lo > 0 else lo - abs(hi) * 0.5 - 1.0
    above = hi + 1 if integer else hi * 2 if hi > 0 else hi + 1.0
    for x in (below, above):
        if integer and x < 0 and key == "node_ids":
            continue
        with pytest.raises(InputError) as info:
            load(tmp_path, f"[{table}]\n{toml_value(table, key, x)}\n")
        msg = str(info.value)
        assert msg.startswith(f"{tmp_path / 'm.toml'}:2: [{table}] {key} = "), msg   # the key's line
        shown = re.search(r"valid range (\S+) \.\. (\S+)", msg)
        assert (float(shown[1]), float(shown[2])) == (lo, hi), msg
        assert unit in msg


def test_period_of_the_issue_is_refused(tmp_path):
    for period in ("1e-9", "10"):
        with pytest.raises(InputError, match=r"period_s = .* outside its valid range 1e-05 \.\. 0\.1 s"):
            load(tmp_path, f"[motion]\nperiod_s = {period}\n")


def test_range_ends_are_accepted(tmp_path):
    assert load(tmp_path, "[motion]\nperiod_s = 1e-5\n").period == 1e-5
    assert load(tmp_path, "[motion]\nperiod_s = 0.1\n").period == 0.1
    assert load(tmp_path, "[servo]\nvelocity_feedforward = 0.0\n") is not None


@pytest.mark.parametrize("text, words", [
    ("[axes]\nmin_mm = [0, 0, 0]\nmax_mm = [0, 1, 1]\n", "min_mm must be below max_mm"),
    ("[axes]\nstart_mm = [500, 0, 0]\nmax_mm = [100, 100, 100]\n", "start_mm lies outside the travel limits"),
    ("[bus]\nfd = true\nbitrate = 1000000\ndata_bitrate = 500000\n", "data_bitrate (500000) must not be below"),
    ("[bus]\nwindow = 12\nstatus_every = 8\n", "window must lie in 2 x status_every"),
])
def test_combinations_that_cannot_hold_are_refused(tmp_path, text, words):
    with pytest.raises(InputError, match=words.replace("(", r"\(").replace(")", r"\)")):
        load(tmp_path, text)


def test_chord_tolerance_below_half_a_count_is_warned(tmp_path):
    m = load(tmp_path, "[motion]\nchord_tolerance_mm = 1e-5\n[axes]\ncounts_per_mm = [1000, 1000, 1000]\n")
    (text,) = config_warnings(m)                       # half a count of 1 um > 0.01 um
    assert "below half a count (0.0005 mm)" in text
    assert config_warnings(Machine()) == []


def test_chord_error_beyond_the_tolerance_is_not_limits_held(tmp_path, capsys):
    """A 10 ms period on the butterfly: whatever the measured chord error, "limits held" implies it is within the
    tolerance, and an excess is a warning."""
    f = tmp_path / "m.toml"
    for period in (0.001, 0.01):
        f.write_text(f"[motion]\nperiod_s = {period}\n")
        rep = post_program(BUTTERFLY, tmp_path / "out", load_machine(f))
        over = rep["max_chord_error_mm"] > rep["limits"]["chord_tolerance_mm"] * (1 + 1e-9)
        assert rep["limits_held"] is not over
        assert any("exceeds chord_tolerance_mm" in w for w in rep["warnings"]) is over
        if period == 0.001:
            assert not over and rep["limits_held"]


def test_cli_prints_config_warnings(tmp_path, capsys):
    f = tmp_path / "m.toml"
    f.write_text("[motion]\nchord_tolerance_mm = 1e-5\n[axes]\ncounts_per_mm = [1000, 1000, 1000]\n")
    p = tmp_path / "p.nc"
    p.write_text("G1 X1 F600\n")
    assert main(["parse", str(p), "--machine", str(f)]) == 0
    err = capsys.readouterr().err
    assert err.startswith(f"cnc: {f}: warning: chord_tolerance_mm") and len(err.splitlines()) == 1


@pytest.mark.parametrize("text", ["[offsets]\nG54 = [2e5, 0, 0]\n", "[offsets]\nG28 = [0, nan, 0]\n",
                                  "[tools]\n1 = -2e5\n", "[tools]\n7 = inf\n", "[servo]\ndamping = nan\n",
                                  "[motion]\nperiod_s = inf\n"])
def test_offsets_tools_and_non_finite_values_are_refused(tmp_path, text):
    with pytest.raises(InputError, match=r"^.*m\.toml:2: \[\w+\] \w+ = .* is outside its valid range"):
        load(tmp_path, text)
