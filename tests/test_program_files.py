"""The files a program reads besides itself: ``--tool-table FILE`` in every command and the machine
config's ``[program]`` table (tool table, subroutine search path, paths relative to the config file).
Truths: the tool table's numbers (G43 length, G41 radius) and where a subroutine file lies."""

from __future__ import annotations

from pathlib import Path

import pytest

from cnc.cli import main
from cnc.config import load_machine
from cnc.errors import InputError
from cnc.gcode import parse_file

COMP = "G21 G90\nG0 X0 Y0\nG41 D1\nG1 X10 Y0 F600\nG1 X20\nG40\nM2\n"   # left of +X: Y = +radius


def files(tmp_path: Path) -> tuple[Path, Path]:
    (tmp_path / "cfg" / "subs").mkdir(parents=True)
    (tmp_path / "cfg" / "tools.tbl").write_text("T1 P1 D4.0 Z10 ;4 mm cutter, 10 mm long\n")
    (tmp_path / "cfg" / "subs" / "step.ngc").write_text("o<step> sub\nG1 X#1 F600\no<step> endsub\n")
    machine = tmp_path / "cfg" / "m.toml"
    machine.write_text('[program]\ntool_table = "tools.tbl"\nsubroutine_path = ["subs"]\n')
    return machine, tmp_path / "cfg" / "tools.tbl"


def test_paths_are_relative_to_the_config_file(tmp_path):
    machine, table = files(tmp_path)
    m = load_machine(machine)
    assert Path(m.program.tool_table) == table
    assert [Path(d) for d in m.program.subroutine_path] == [tmp_path / "cfg" / "subs"]


@pytest.mark.parametrize("text, needle", [
    ('[program]\ntool_table = 3\n', "[program] tool_table must be a file name"),
    ('[program]\nsubroutine_path = "subs"\n', "[program] subroutine_path must be a list"),
    ('[program]\nsub_path = []\n', "unknown key(s) in [program]: sub_path"),
])
def test_bad_program_table_names_its_line(tmp_path, text, needle):
    f = tmp_path / "m.toml"
    f.write_text(text)
    with pytest.raises(InputError) as e:
        load_machine(f)
    assert needle in e.value.message and e.value.line == 2


def test_config_tool_table_gives_g43_length_and_g41_radius(tmp_path):
    machine, _ = files(tmp_path)
    m = load_machine(machine)
    prog = tmp_path / "p.ngc"
    prog.write_text("G21 G90\nG43 H1\nG0 X0 Y0 Z0\nM2\n")
    assert parse_file(prog, m).end.tolist() == [0.0, 0.0, 10.0]          # Z10 of tool 1
    prog.write_text(COMP)
    ys = {round(float(v), 9) for s in parse_file(prog, m).items if hasattr(s, "end") for v in s.end[1:2]}
    assert 2.0 in ys                                                    # D4.0: 2 mm to the left


def test_subroutine_found_on_the_config_path(tmp_path):
    machine, _ = files(tmp_path)
    prog = tmp_path / "main.ngc"
    prog.write_text("G21 G90\no<step> call [7]\nM2\n")
    assert parse_file(prog, load_machine(machine)).end.tolist() == [7.0, 0.0, 0.0]
    with pytest.raises(InputError):
        parse_file(prog)                                               # not beside the program


@pytest.mark.parametrize("command", ["parse", "post", "regress"])
def test_tool_table_option_in_every_command(tmp_path, capsys, command):
    _, table = files(tmp_path)
    d = tmp_path / "parts"
    d.mkdir()
    prog = d / "comp.ngc"
    prog.write_text(COMP)
    argv = {"parse": ["parse", str(prog)], "post": ["post", str(prog), "-o", str(tmp_path / "out")],
            "regress": ["regress", str(d), "--update"]}[command]
    assert main(argv) != 0                                  # D1 without a tool table: refused
    out = capsys.readouterr()
    assert "G41 D1" in out.out + out.err
    assert main(argv + ["--tool-table", str(table)]) == 0
    capsys.readouterr()


def test_bad_tool_table_option_is_one_error(tmp_path, capsys):
    prog = tmp_path / "p.ngc"
    prog.write_text(COMP)
    assert main(["parse", str(prog), "--tool-table", str(tmp_path / "missing.tbl")]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"cnc: {tmp_path / 'missing.tbl'}: cannot read tool table") and len(err.splitlines()) == 1
