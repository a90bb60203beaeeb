"""Every user error is one line ``cnc: <where>: <what>`` with the documented exit status, no traceback and no
file changed; ``cnc stream`` moves nothing for a program it rejects; the CLI's help, version and usage."""

from __future__ import annotations

import importlib.metadata
import socket
import subprocess
import sys
import uuid
from pathlib import Path

import pytest

from bus_sniffer import Sniffer
from cnc.cli import COMMANDS, build_parser, main
from cnc.errors import EXIT_BUS, EXIT_INPUT, EXIT_OK, EXIT_USAGE, InputError

ROOT = Path(__file__).resolve().parents[1]
SMALL = "G21 G90\nG1 X5 Y5 F600\nG1 X0\nM2\n"


def snapshot(d: Path) -> dict[str, bytes]:
    """Every file and directory under ``d`` (hidden ones too) with its bytes."""
    return {str(p.relative_to(d)): (p.read_bytes() if p.is_file() else b"<dir>") for p in sorted(d.rglob("*"))}


def one_error(capsys, argv: list[str], code: int, tmp: Path) -> str:
    """Run ``cnc argv`` in-process; assert exit ``code``, exactly one stderr line ``cnc: ...``, no traceback
    and nothing under ``tmp`` changed; return the line."""
    before = snapshot(tmp)
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == code, err
    assert len(err.splitlines()) == 1 and err.startswith("cnc: ") and "Traceback" not in err, err
    assert ":0:0:" not in err and "<defaults>" not in err, err
    assert snapshot(tmp) == before
    return err.strip()


@pytest.fixture
def prog(tmp_path: Path) -> Path:
    p = tmp_path / "p.nc"
    p.write_text(SMALL)
    return p


def chan() -> str:
    return f"test-{uuid.uuid4().hex}"


def command_argv(command: str, prog: Path, tmp: Path) -> list[str]:
    return {"parse": ["parse", str(prog)], "post": ["post", str(prog), "-o", str(tmp / "out")],
            "stream": ["stream", str(prog), "--channel", chan(), "--json", str(tmp / "s.json")],
            "servo-sim": ["servo-sim", "--channel", chan(), "--timeout", "0.1"],
            "regress": ["regress", str(tmp)]}[command]


MACHINE_FILES = {
    "missing": (None, "not found"),
    "directory": ("<dir>", "is a directory"),
    "not UTF-8": (b"\xff\xfe[motion]\n", "not UTF-8"),
    "bad TOML": (b"[motion\n", "invalid TOML"),
    "unknown key": (b"[motion]\nperiod = 0.001\n", "unknown key(s) in [motion]: period"),
    "out of range": (b"[motion]\nperiod_s = 1e-9\n", "outside its valid range"),
}


@pytest.mark.parametrize("command", ["parse", "post", "stream", "servo-sim", "regress"])
@pytest.mark.parametrize("case", list(MACHINE_FILES))
def test_bad_machine_file_is_one_line(capsys, tmp_path, prog, command, case):
    content, words = MACHINE_FILES[case]
    cfg = tmp_path / "m.toml"
    if content == "<dir>":
        cfg.mkdir()
    elif content is not None:
        cfg.write_bytes(content)
    line = one_error(capsys, command_argv(command, prog, tmp_path) + ["--machine", str(cfg)], EXIT_INPUT, tmp_path)
    assert line.startswith(f"cnc: {cfg}") and words in line
    if case == "bad TOML":
        assert line.startswith(f"cnc: {cfg}:1:8: ")             # TOML's own line and column
    if case == "not UTF-8":
        assert line.startswith(f"cnc: {cfg}:1:1: ") and "0xff" in line
    if case in ("unknown key", "out of range"):
        assert line.startswith(f"cnc: {cfg}:2: ")               # the line of the key


@pytest.mark.parametrize("case", ["missing", "directory", "bad word"])
def test_bad_tool_table_is_one_line(capsys, tmp_path, prog, case):
    table = tmp_path / "tools.tbl"
    if case == "directory":
        table.mkdir()
    elif case == "bad word":
        table.write_text("T1 P1 D6.35\nT2 P2 K3\n")
    line = one_error(capsys, ["canon", str(prog), "--tool-table", str(table)], EXIT_INPUT, tmp_path)
    assert line.startswith(f"cnc: {table}" + (":2:" if case == "bad word" else ": cannot read tool table"))


def test_program_directory_same_message_in_parse_and_post(capsys, tmp_path):
    d = tmp_path / "dir.nc"
    d.mkdir()
    lines = {c: one_error(capsys, [c, str(d)], EXIT_INPUT, tmp_path) for c in ("parse", "post", "stream")}
    assert len(set(lines.values())) == 1 and lines["parse"] == f"cnc: {d}: cannot read the program: it is a directory"


def test_missing_program_same_message(capsys, tmp_path):
    f = tmp_path / "none.nc"
    lines = {c: one_error(capsys, [c, str(f)], EXIT_INPUT, tmp_path) for c in ("parse", "post", "stream")}
    assert len(set(lines.values())) == 1 and f"cnc: {f}: cannot read the program" in lines["parse"]


def test_long_line_is_echoed_cut(capsys, tmp_path):
    p = tmp_path / "long.nc"
    p.write_text("G1 X1 F100 " + "X1 " * 3000 + "Q\n")
    line = one_error(capsys, ["parse", str(p)], EXIT_INPUT, tmp_path)
    echoed = line[line.index(" [") + 2:-1]
    assert len(echoed) <= 120 + 6 and echoed.endswith("Q")       # the text around the column in error


def test_input_error_names_only_what_is_known():
    assert str(InputError("bad", file="f.toml")) == "f.toml: bad"
    assert str(InputError("bad", file="f.nc", line=3)) == "f.nc:3: bad"
    assert str(InputError("bad", file="f.nc", line=3, col=7, text="G1 X1O")) == "f.nc:3:7: bad [G1 X1O]"


@pytest.mark.parametrize("command", ["parse", "post", "stream"])
@pytest.mark.parametrize("text", ["", "(only a comment)\n; and another\n\n", "G21 G90 G17\nM2\n"])
def test_program_without_motion_is_a_warning(capsys, tmp_path, command, text):
    p = tmp_path / "empty.nc"
    p.write_text(text)
    argv = command_argv(command, p, tmp_path)
    assert main(argv) == EXIT_OK
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith(f"cnc: {p}: warning: the program has no motion")
    if command == "stream":
        assert not (tmp_path / "s.json").exists()             # nothing streamed, nothing to report


# --- paths of cnc stream ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("option, name", [("--json", "s.json"), ("--log", "s.log")])
def test_stream_output_in_a_missing_directory(capsys, tmp_path, prog, option, name):
    path = tmp_path / "nonexistent" / name
    argv = ["stream", str(prog), "--channel", chan(), option, str(path)]
    if option == "--log":
        argv += ["--json", str(tmp_path / "s.json")]
    line = one_error(capsys, argv, EXIT_INPUT, tmp_path)
    assert line.startswith(f"cnc: {path}: {option}: directory") and "does not exist" in line


def test_stream_never_overwrites_an_input_or_a_foreign_json(capsys, tmp_path, prog):
    line = one_error(capsys, ["stream", str(prog), "--channel", chan(), "--json", str(prog)], EXIT_INPUT, tmp_path)
    assert "is an input of this command" in line
    mine = tmp_path / "notes.json"
    mine.write_text('{"mine": 1}\n')
    line = one_error(capsys, ["stream", str(prog), "--channel", chan(), "--json", str(mine)], EXIT_INPUT, tmp_path)
    assert "not the figures of a cnc stream" in line
    out = tmp_path / "s.json"                            # its own figures: replaced on the next run
    for _ in range(2):
        assert main(["stream", str(prog), "--channel", chan(), "--json", str(out)]) == EXIT_OK
    assert capsys.readouterr().err == ""


# --- the bus ------------------------------------------------------------------------------------------------------
def _has_socketcan() -> bool:
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
        return True
    except (AttributeError, OSError):
        return False


@pytest.mark.parametrize("command", ["stream", "servo-sim"])
def test_unknown_interface(capsys, tmp_path, prog, command):
    argv = command_argv(command, prog, tmp_path) + ["--interface", "bogus"]
    line = one_error(capsys, argv, EXIT_BUS, tmp_path)
    assert line.startswith("cnc: bogus:") and "cannot open the CAN bus" in line


@pytest.mark.skipif(_has_socketcan(), reason="this kernel has SocketCAN")
def test_socketcan_without_kernel_support(capsys, tmp_path, prog):
    argv = ["stream", str(prog), "--interface", "socketcan", "--channel", "vcan0", "--json", str(tmp_path / "s.json")]
    assert "no SocketCAN" in one_error(capsys, argv, EXIT_BUS, tmp_path)


def test_remote_server_refusing(capsys, tmp_path, prog):
    pytest.importorskip("can_remote")
    with socket.socket() as s:                 # a port of 127.0.0.1 that nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    argv = ["stream", str(prog), "--interface", "remote", "--channel", f"ws://127.0.0.1:{port}/",
            "--json", str(tmp_path / "s.json")]
    assert "refused" in one_error(capsys, argv, EXIT_BUS, tmp_path).lower()


def test_bus_overload_names_the_bitrate(capsys, tmp_path, prog):
    argv = ["stream", str(prog), "--channel", chan(), "--bitrate", "125000", "--json", str(tmp_path / "s.json")]
    assert one_error(capsys, argv, EXIT_INPUT, tmp_path).startswith("cnc: --bitrate 125000: bus overloaded")


def test_stream_moves_nothing_for_a_program_with_an_error_on_its_last_line(capsys, tmp_path):
    p = tmp_path / "late.nc"                  # ~20 s of motion, then a line the parser rejects
    p.write_text("G21 G90\n" + "".join(f"G1 X{i % 2 * 10} Y{i * 0.5:g} F1200\n" for i in range(400)) + "G1 X1 Q\n")
    c = chan()
    sniffer = Sniffer(c)
    try:
        line = one_error(capsys, ["stream", str(p), "--channel", c, "--json", str(tmp_path / "s.json")],
                         EXIT_INPUT, tmp_path)
    finally:
        frames = sniffer.stop()
    assert line.startswith(f"cnc: {p}:402:")
    assert frames == []                       # no setpoint, no SYNC, not even the enable sequence


# --- help, version, usage -----------------------------------------------------------------------------------------
def subparsers():
    return build_parser().subcommands


def test_version_is_the_package_metadata(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0 and capsys.readouterr().out.strip() == f"cnc {importlib.metadata.version('cnc')}"


def test_unknown_option_prints_the_sub_command_usage(tmp_path):
    r = subprocess.run([sys.executable, "-m", "cnc", "post", "x.nc", "--bogus"], capture_output=True, text=True,
                       cwd=tmp_path, timeout=60)
    assert r.returncode == EXIT_USAGE and r.stderr.startswith("usage: cnc post ")
    assert "cnc post: error: unrecognized arguments: --bogus" in r.stderr and list(tmp_path.iterdir()) == []


def test_every_help_lists_its_exit_statuses_and_machine_file():
    import importlib
    for name in COMMANDS:
        module = importlib.import_module(f"cnc.commands.{name}")
        text = subparsers()[name.replace("_", "-")].format_help()
        assert "exit status:" in text
        for code in getattr(module, "EXITS", (0, 1, 2, 130)):
            assert f"\n  {code:<3}  " in text, (name, code)
        if "--machine" in text:
            assert "--machine FILE" in text, name
        for jargon in ("seed paper", "the seed", "Table 1", "REFERENCE", "issue "):
            assert jargon not in text, (name, jargon)


def test_top_level_help_is_for_users():
    text = build_parser().format_help()
    assert "--version" in text and "sub-command per module" not in text and "cnc.commands" not in text
