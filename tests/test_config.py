"""Machine configuration: Table 1 defaults, every error names the file, no typo falls back silently."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from cnc.bus.config import bus_config, servo_config
from cnc.config import DEFAULT_TOML, Machine, load_machine
from cnc.errors import InputError

ROOT = Path(__file__).resolve().parents[1]


def test_defaults_are_table_1_of_the_seed():
    m = Machine().motion          # REFERENCE section 1.3 (the paper's Table 1)
    assert (m.period_s, m.arc_length_tolerance_mm, m.chord_tolerance_mm) == (0.001, 1e-6, 0.001)
    assert (m.max_feed_mm_s, m.normal_acceleration_mm_s2, m.normal_jerk_mm_s3) == (100.0, 1000.0, 30000.0)
    assert (m.tangential_acceleration_mm_s2, m.tangential_jerk_mm_s3) == (1000.0, 30000.0)
    a = Machine().axes
    assert a.names == ("X", "Y", "Z") and a.counts_per_mm == (10000.0,) * 3 and a.start_mm == (0.0,) * 3
    assert all(x == 0.0 for v in Machine().offsets.values() for x in v) and Machine().tools == {}


def test_default_toml_text_parses_to_the_defaults(tmp_path):
    f = tmp_path / "m.toml"
    f.write_text(DEFAULT_TOML)
    m, d = load_machine(f), Machine()
    assert (m.motion, m.axes, m.offsets, m.tools) == (d.motion, d.axes, d.offsets, d.tools)
    assert m.source == str(f)


def test_values_are_read(tmp_path):
    f = tmp_path / "m.toml"
    f.write_text('[motion]\nperiod_s = 0.0005\nmax_feed_mm_s = 250\n[axes]\ncounts_per_mm = [1000, 2000, 4000]\n'
                 '[offsets]\nG55 = [10.0, -5.0, 2.5]\n[tools]\n3 = 42.5\n[bus]\nbitrate = 500000\n')
    m = load_machine(f)
    assert m.period == 0.0005 and m.motion.max_feed_mm_s == 250.0
    assert m.axes.counts_per_mm == (1000.0, 2000.0, 4000.0)
    assert m.offsets["G55"] == (10.0, -5.0, 2.5) and m.tools == {3: 42.5}
    assert bus_config(m).bitrate == 500000 and servo_config(m).watchdog_periods == 3


@pytest.mark.parametrize("text, words", [
    ("[motion]\nperiod = 0.001\n", ["unknown key", "period"]),                  # a typo is not ignored
    ("[motion]\nperiod_s = -1\n", ["positive", "period_s"]),
    ("[motion]\nperiod_s = true\n", ["positive", "period_s"]),
    ("[axes]\ncounts_per_mm = [1, 2]\n", ["3 numbers", "counts_per_mm"]),
    ("[axes]\nnames = [\"X\", \"Y\", \"A\"]\n", ["names"]),
    ("[axes]\nmin_mm = [0, 0, 0]\nmax_mm = [0, 1, 1]\n", ["below"]),
    ("[axes]\nstart_mm = [5000, 0, 0]\n", ["outside the travel limits"]),
    ("[offsets]\nG60 = [0, 0, 0]\n", ["unknown key", "G60"]),
    ("[tools]\nT1 = 3.0\n", ["tools"]),
    ("[spindle]\nmax_rpm = 1\n", ["unknown table", "spindle"]),
    ("[bus]\nbitrat = 1\n", ["unknown key", "bitrat"]),
    ("[motion\n", ["invalid TOML"]),
])
def test_bad_config_is_a_located_error(tmp_path, text, words):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(InputError) as info:
        m = load_machine(f)
        bus_config(m)
    msg = str(info.value)
    assert msg.startswith(f"{f}:") and all(w in msg for w in words), msg


def test_missing_config_file():
    with pytest.raises(InputError, match="not found"):
        load_machine("/nonexistent/machine.toml")


def test_cli_reports_a_bad_config_without_traceback(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[motion]\nmax_feed = 10\n")
    proc = subprocess.run([sys.executable, "-m", "cnc", "post", "gcode_samples/helical_bore.nc", "--machine", str(f),
                           "-o", str(tmp_path / "out")], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert proc.returncode == 1 and f"cnc: {f}: unknown key(s) in [motion]: max_feed" in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "out").exists()
