"""Fuzz the command line: generated and mutated G-code, machine files and options through `cnc parse`,
`cnc post` and `cnc stream` (python-can's virtual bus, in-process drives).

Every case runs ``cnc.cli.main`` in this process with stdout and stderr captured, and is judged by the
rules a user relies on:

- no traceback: no exception escapes ``main`` and none is printed (threads included);
- the exit status is one the command documents (parse, post: 0 1 2; stream: 0 to 5);
- a failure (status 1) prints exactly one line starting ``cnc: `` (warnings aside), of bounded length and
  without a meaningless ``:0:0:`` position; a usage error (status 2) ends with an ``... error: ...`` line;
- the files beside the program (the program itself, a user's file) are still there, unchanged;
- a case ends within ``--timeout`` seconds.

Programs come from hypothesis strategies (word blocks close to real G-code) and from mutated windows of the
sample parts and, where present, of the corpus in ``../shared/gcode_corpus`` (lines deleted, duplicated,
swapped, characters and bytes changed, numbers replaced by odd ones, very long lines). Motion is bounded: a
case whose program plans to more periods than the command's budget is skipped (counted), so that a run of
~10^4 cases takes minutes. Usage::

    python tools/fuzz_cli.py                 # 10,000 cases
    python tools/fuzz_cli.py -n 500 --seed 1 --save /tmp/fuzz-failures

prints the number of cases per command, the outcomes, and each kind of failure with its count and the
smallest case found (``--save DIR`` writes each such case's files and argv there). Exit status 1 if any
case broke a rule.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import functools
import gc
import io
import os
import re
import shutil
import signal
import sys
import tempfile
import traceback
from collections import Counter
from pathlib import Path
from typing import Iterator

import hypothesis
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "gcode_samples"
CORPUS = ROOT.parent / "shared" / "gcode_corpus"
EXIT_CODES = {"parse": {0, 1, 2}, "post": {0, 1, 2}, "stream": {0, 1, 2, 3, 4, 5}}   # as each --help lists
BUDGET_ROWS = {"parse": None, "post": 100_000, "stream": 3_000}   # periods a case may plan to
KEEP = b"a user's file that no command may touch\n"
MAX_MESSAGE = 400     # characters of a failure line: echoed source text is cut, paths are not
WARNING = re.compile(r"^cnc(?: [a-z-]+)?: (?:.*: )?warning: ")

# -- programs ---------------------------------------------------------------------------------------------

NUMBERS = ["0", "1", "-1", "2.5", ".5", "-.5", "10", "-10", "50", "0.001", "1.", "007", "+2", "-0", "99999",
           "1e3", "1.2.3", "", "-", ".", "nan", "inf", "9" * 40, "1" * 330, "0.0000000001", "1O"]
LETTERS = list("XYZIJKRPQLHFSTDNABCEOUVW")
CODES = ["G0", "G1", "G2", "G3", "G4", "G5.2", "G5.3", "G06.2", "G6.2", "G17", "G18", "G19", "G20", "G21",
         "G28", "G30", "G40", "G43", "G49", "G53", "G54", "G55", "G59", "G61", "G61.1", "G64", "G80", "G90",
         "G91", "G90.1", "G91.1", "G92", "G92.1", "G93", "G94", "G81", "G41", "G10", "G999", "G1.5", "M0",
         "M1", "M2", "M3", "M5", "M6", "M8", "M30", "M98", "M999", "O100", "#1=2", "[1+2]", "(MSG, note)",
         "(comment", "; tail", "%", "/", "@1", "^2", "é", "\t", "G 1", "X - 1", "\x00", "\x1b"]
number = st.sampled_from(NUMBERS)
axis_word = st.builds(lambda l, n: l + n, st.sampled_from(["X", "Y", "Z"]), st.sampled_from(NUMBERS[:12]))
plausible = st.sampled_from(["G0", "G1", "G2", "G3", "G17", "G18", "G19", "G90", "G91", "G61", "G64", "F600",
                             "F6000", "F60", "R5", "R-5", "I1", "J-1", "K1", "P1", "L4", "H1", "T1", "M6",
                             "G4 P0.01", "G43 H1", "G54", "G92 X0"])
word = st.one_of(plausible, axis_word, axis_word, st.sampled_from(CODES),
                 st.builds(lambda l, n: l + n, st.sampled_from(LETTERS), number))
block = st.lists(word, max_size=7).map(" ".join)
HEADERS = ["", "G21 G90 G17 F600", "G20 G91 F10", "G21 G90 G61 F3000", "G21 G90 G64 P0.01 F1200"]
generated = st.builds(lambda head, blocks, tail: "\n".join([head, *blocks, tail]).encode("utf-8"),
                      st.sampled_from(HEADERS), st.lists(block, max_size=14), st.sampled_from(["", "M2", "M30"]))


def seed_programs() -> list[Path]:
    """The programs whose windows are mutated: the sample parts, and the corpus where it is present."""
    files = sorted(p for p in SAMPLES.iterdir() if p.suffix in (".nc", ".ngc", ".gcode", ".tap"))
    if CORPUS.is_dir():
        files += sorted(p for p in CORPUS.iterdir() if p.suffix in (".nc", ".ngc", ".gcode", ".tap"))
    return files


@dataclasses.dataclass(frozen=True)
class Mutation:
    kind: str
    at: int          # a line (or byte) index, taken modulo the size
    payload: str


MUTATIONS = ["delete", "duplicate", "swap", "insert", "number", "char", "byte", "truncate", "crlf", "bom",
             "long", "empty"]
mutation = st.builds(Mutation, st.sampled_from(MUTATIONS), st.integers(0, 10_000),
                     st.one_of(block, st.sampled_from(NUMBERS), st.characters(codec="utf-8")))


def mutate(lines: list[str], muts: list[Mutation]) -> bytes:
    """Apply the mutations to the lines; the result is bytes (some mutations break the UTF-8)."""
    lines = list(lines)
    raw_edits: list[Mutation] = []
    for m in muts:
        n = len(lines)
        i = m.at % n if n else 0
        if m.kind == "delete" and n:
            del lines[i]
        elif m.kind == "duplicate" and n:
            lines.insert(i, lines[i])
        elif m.kind == "swap" and n > 1:
            j = (i + 1 + m.at // 7) % n
            lines[i], lines[j] = lines[j], lines[i]
        elif m.kind == "insert":
            lines.insert(i, m.payload)
        elif m.kind == "number" and n:
            nums = list(re.finditer(r"[-+]?\d*\.?\d+", lines[i]))
            if nums:
                k = nums[m.at % len(nums)]
                lines[i] = lines[i][:k.start()] + m.payload + lines[i][k.end():]
        elif m.kind == "char" and n and lines[i]:
            c = m.at % len(lines[i])
            lines[i] = lines[i][:c] + m.payload[:1] + lines[i][c + 1:]
        elif m.kind == "long":
            lines.insert(i, "G1 X1 (" + "x" * 10_000 + ")")
        elif m.kind == "empty":
            lines = []
        else:
            raw_edits.append(m)
    data = "\n".join(lines).encode("utf-8")
    for m in raw_edits:
        if m.kind == "byte":
            k = m.at % (len(data) + 1)
            data = data[:k] + bytes([0x80 + m.at % 128]) + data[k:]
        elif m.kind == "truncate":
            data = data[:m.at % (len(data) + 1)]
        elif m.kind == "crlf":
            data = data.replace(b"\n", b"\r\n")
        elif m.kind == "bom":
            data = b"\xef\xbb\xbf" + data
    return data


@functools.lru_cache(maxsize=None)
def _lines_of(path: Path) -> tuple[str, ...]:
    return tuple(path.read_text(encoding="utf-8", errors="replace").splitlines())


def window(path: Path, start: int, size: int) -> list[str]:
    """The first 8 lines of a program (its modal set-up) and ``size`` lines from ``start`` on."""
    lines = list(_lines_of(path))
    head = lines[:8]
    if len(lines) <= 8 + size:
        return lines
    s = 8 + start % (len(lines) - 8 - size)
    return head + lines[s:s + size]


def mutated(files: list[Path]) -> st.SearchStrategy[bytes]:
    return st.builds(lambda f, start, size, muts: mutate(window(f, start, size), muts),
                     st.sampled_from(files), st.integers(0, 10**6), st.integers(1, 60),
                     st.lists(mutation, max_size=4))


# -- machine files ----------------------------------------------------------------------------------------

SANE_VALUES = ["0.002", "0.0005", "50.0", "200.0", "[1, 2, 3]", "5000"]
ODD_VALUES = ["0", "-1", "1e-9", "1e300", "nan", "inf", "\"text\"", "[]", "[1, 2]", "true", "{a = 1}", "10",
              "1e-300", "0.5", "1"]


def machine_text(default: str, key_index: int, value: str, extra: str) -> str:
    lines = default.splitlines()
    keyed = [i for i, ln in enumerate(lines) if re.match(r"^[a-zA-Z_0-9]+ = ", ln)]
    i = keyed[key_index % len(keyed)]
    lines[i] = lines[i].split("=")[0] + "= " + value
    return "\n".join(lines + [extra]) + "\n"


def machines(risky: bool) -> st.SearchStrategy[object]:
    """None (built-in), a TOML text (bytes), or a path kind: 'missing', 'directory'.

    ``risky`` adds odd values (zero, negative, tiny, huge, NaN, wrong types), a file that is not UTF-8, a
    directory, and an unknown key in the table the drives read."""
    from cnc.config import DEFAULT_TOML
    default = DEFAULT_TOML + "\n[servo]\ndamping = 1.0\n[bus]\nbitrate = 1000000\nwindow = 64\n"
    values = SANE_VALUES + (ODD_VALUES if risky else [])
    extras = ["", "unknown_key = 1", "[nosuchtable]", "[tools]\n1 = 25.0", "= 3", "[motion", "[tools]\nx = 1"]
    text = st.builds(lambda k, v, extra: machine_text(default, k, v, extra).encode("utf-8"),
                     st.integers(0, 1000), st.sampled_from(values),
                     st.sampled_from(extras + (["[servo]\nunknown_key = 1"] if risky else [])))
    broken = st.sampled_from([b"[motion]\nperiod_s = \n", b""] + ([b"\xff\xfe[motion]\n"] if risky else []))
    return st.one_of(st.none(), st.none(), text, broken,
                     st.sampled_from(["missing"] + (["directory"] if risky else [])))


# -- options ----------------------------------------------------------------------------------------------

OUTDIRS = ["default", "new", "nested-missing-parent"]
OUTDIRS_RISKY = ["existing-user-dir", "existing-file", "dot"]
INJECT = ["drop=0.01,seed=1", "corrupt=0.01,seed=2", "drop=2", "bogus=1", "drop=0.5,corrupt=0.6", "seed=x", ""]


@dataclasses.dataclass(frozen=True)
class Case:
    command: str
    program: bytes
    machine: object          # None, bytes (file contents), 'missing' or 'directory'
    options: tuple[str, ...]
    outdir: str = "default"  # post: where -o points
    json: str = "default"    # stream: where --json points

    def describe(self) -> str:
        return f"{self.command} options={list(self.options)} outdir={self.outdir} json={self.json} " \
               f"machine={self.machine if not isinstance(self.machine, bytes) else 'file'}"


def cases(files: list[Path], commands: tuple[str, ...], risky: bool) -> st.SearchStrategy[Case]:
    program = st.one_of(generated, mutated(files))
    method = st.sampled_from([(), (), ("--method", "he2023"), ("--method", "du2015"), ("--method", "naive")])
    lenient = st.sampled_from([(), ("--lenient",)])
    post_opts = st.builds(lambda m, l, c: m + l + c, method, lenient, st.sampled_from([(), ("--csv",)]))
    stream_opts = st.builds(lambda m, l, i, f: m + l + i + f, method, lenient,
                            st.sampled_from([()] * 12 + [("--inject", s) for s in INJECT]),
                            st.sampled_from([()] * 6 + [("--fd",), ("--bitrate", "125000"), ("--bitrate", "0")]))
    per_command = {
        "parse": st.builds(lambda p, m, l: Case("parse", p, m, l), program, machines(risky), lenient),
        "post": st.builds(lambda p, m, o, d: Case("post", p, m, o, outdir=d), program, machines(risky),
                          post_opts, st.sampled_from(OUTDIRS + (OUTDIRS_RISKY if risky else []))),
        "stream": st.builds(lambda p, m, o, j: Case("stream", p, m, o, json=j), program, machines(risky),
                            stream_opts, st.sampled_from(["default", "new"]
                                                         + (["missing-dir", "directory"] if risky else []))),
    }
    return st.one_of(*(per_command[c] for c in commands))


# -- running one case -------------------------------------------------------------------------------------

@dataclasses.dataclass
class Outcome:
    kind: str                 # 'ok', 'error', 'usage', 'skipped: ...' or a failure 'traceback: ...', ...
    rc: int | None
    stderr: str
    detail: str = ""

    @property
    def failed(self) -> bool:
        return not self.kind.startswith(("ok", "error", "usage", "skipped"))


class CaseTimeout(Exception):
    pass


@contextlib.contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    def expire(signum, frame):
        raise CaseTimeout(f"no result within {seconds:g} s")
    old = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def _where(exc: BaseException) -> str:
    """The innermost frame of ``exc`` inside the package (file:line function), else the innermost one."""
    frames = traceback.extract_tb(exc.__traceback__)
    ours = [f for f in frames if f"{os.sep}cnc{os.sep}" in f.filename] or frames
    f = ours[-1] if ours else None
    return f"{Path(f.filename).relative_to(ROOT) if str(ROOT) in f.filename else f.filename}:{f.lineno} " \
           f"{f.name}" if f else "?"


def prepare(case: Case, work: Path, serial: int) -> list[str]:
    """Write the case's files under ``work`` and return the argv."""
    prog = work / "part.nc"
    prog.write_bytes(case.program)
    (work / "keep.txt").write_bytes(KEEP)
    argv = [case.command, str(prog), *case.options]
    if case.machine == "missing":
        argv += ["--machine", str(work / "no-such-machine.toml")]
    elif case.machine == "directory":
        (work / "machine.d").mkdir()
        argv += ["--machine", str(work / "machine.d")]
    elif isinstance(case.machine, bytes):
        (work / "machine.toml").write_bytes(case.machine)
        argv += ["--machine", str(work / "machine.toml")]
    if case.command == "post":
        target = {"default": None, "new": work / "out", "nested-missing-parent": work / "a" / "b" / "out",
                  "existing-user-dir": work / "user", "existing-file": work / "keep.txt", "dot": Path(".")}
        if case.outdir == "existing-user-dir":
            (work / "user").mkdir()
            (work / "user" / "keep.txt").write_bytes(KEEP)
        if target[case.outdir] is not None:
            argv += ["-o", str(target[case.outdir])]
    if case.command == "stream":
        argv += ["--channel", f"fuzz-{os.getpid()}-{serial}"]
        target = {"default": None, "new": work / "s.json", "missing-dir": work / "none" / "s.json",
                  "directory": work}
        if target[case.json] is not None:
            argv += ["--json", str(target[case.json])]
    return argv


def planned_rows(case: Case, argv: list[str], limit: int) -> int:
    """Periods the program plans to, counted up to ``limit`` (+1); 0 where it cannot be planned at all."""
    from cnc.config import load_machine
    from cnc.post import iter_setpoints
    try:
        i = argv.index("--machine")
        machine = load_machine(argv[i + 1])
    except ValueError:
        machine = load_machine(None)
    except Exception:
        return 0
    method = argv[argv.index("--method") + 1] if "--method" in argv else "exact"
    rows = 0
    try:
        _, chunks = iter_setpoints(argv[1], machine, method=method, lenient="--lenient" in argv)
        for chunk in chunks:
            rows += len(chunk)
            if rows > limit:
                break
    except Exception:
        pass
    return rows


def run_case(case: Case, serial: int = 0, timeout: float = 60.0,
             budget_rows: dict[str, int | None] = BUDGET_ROWS) -> Outcome:
    """Run one case in a scratch directory and judge it (a case planning to more periods than
    ``budget_rows[command]`` is skipped)."""
    from cnc.cli import main
    work = Path(tempfile.mkdtemp(prefix="cnc-fuzz-"))
    cwd = os.getcwd()
    try:
        argv = prepare(case, work, serial)
        os.chdir(work)     # '-o .' and relative outputs land in the scratch directory, never in the tree
        budget = budget_rows[case.command]
        try:
            with time_limit(timeout):
                if budget is not None and planned_rows(case, argv, budget) > budget:
                    return Outcome("skipped: motion over budget", None, "")
        except CaseTimeout as exc:
            return Outcome("timeout", None, "", f"{exc} (planning) {case.describe()}")
        out, err = io.StringIO(), io.StringIO()
        rc: int | None = None
        escaped: BaseException | None = None
        old_hook = _catch_thread_exceptions(err)
        try:
            with time_limit(timeout), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                try:
                    rc = main(argv)
                except SystemExit as exc:
                    rc = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
                if case.command == "stream":
                    gc.collect()   # a bus left open warns when it is collected: blame the case that left it
        except CaseTimeout as exc:
            return Outcome("timeout", None, err.getvalue(), f"{exc} {case.describe()}")
        except Exception as exc:   # noqa: BLE001 -- an escaped exception is the finding
            escaped = exc
        finally:
            import threading
            threading.excepthook = old_hook
        return judge(case, rc, err.getvalue(), escaped, work)
    finally:
        os.chdir(cwd)
        shutil.rmtree(work, ignore_errors=True)


def _catch_thread_exceptions(err: io.StringIO):
    """Route exceptions of threads (the drives, the bus) into the captured stderr as a traceback."""
    import threading
    old = threading.excepthook

    def hook(args):
        err.write("Traceback (thread %s):\n" % getattr(args.thread, "name", "?"))
        err.write("".join(traceback.format_exception(args.exc_type, args.exc_value, args.exc_traceback)))
    threading.excepthook = hook
    return old


def _intact(path: Path, content: bytes) -> bool:
    try:
        return path.read_bytes() == content
    except OSError:
        return False


def judge(case: Case, rc: int | None, stderr: str, escaped: BaseException | None, work: Path) -> Outcome:
    if escaped is not None:
        return Outcome(f"traceback: {type(escaped).__name__} at {_where(escaped)}", None, stderr,
                       f"{escaped!s:.200}")
    if "Traceback" in stderr:
        last = [ln for ln in stderr.splitlines() if ln.strip()][-1:]
        return Outcome("traceback: printed", rc, stderr, last[0][:200] if last else "")
    kept = [work / "keep.txt", work / "part.nc"] + ([work / "user" / "keep.txt"]
                                                    if case.outdir == "existing-user-dir" else [])
    if not all(_intact(p, case.program if p.name == "part.nc" else KEEP) for p in kept):
        return Outcome("data loss: a file beside the program changed or vanished", rc, stderr)
    if rc not in EXIT_CODES[case.command]:
        return Outcome(f"exit status {rc} not documented for {case.command}", rc, stderr)
    lines = [ln for ln in stderr.splitlines() if ln.strip() and not WARNING.match(ln)]
    if rc == 0:
        return Outcome("ok", rc, stderr)
    if rc == 2:
        if lines and re.match(r"^(cnc|usage)", lines[0]) and "error: " in lines[-1]:
            return Outcome("usage", rc, stderr)
        return Outcome("usage error without an 'error:' line", rc, stderr)
    if rc in (3, 4, 5):
        if rc != 5 and "--inject" in case.options:
            return Outcome("ok: drive fault detected", rc, stderr)
        return Outcome(f"stream ended with status {rc} on the virtual bus without --inject", rc, stderr)
    if len(lines) != 1:
        return Outcome(f"failure printed {len(lines)} lines, not 1", rc, stderr)
    if not lines[0].startswith("cnc: "):
        return Outcome("failure line does not start with 'cnc: '", rc, stderr)
    if ":0:0:" in lines[0]:
        return Outcome("failure line carries a meaningless ':0:0:'", rc, stderr)
    if len(lines[0]) > MAX_MESSAGE:
        return Outcome(f"failure line longer than {MAX_MESSAGE} characters", rc, stderr)
    return Outcome("error", rc, stderr)


# -- the run ----------------------------------------------------------------------------------------------

def fuzz(n: int, commands: tuple[str, ...], risky: bool, timeout: float,
         on_outcome=None, seed: int | None = None) -> list[tuple[Case, Outcome]]:
    """Run ``n`` hypothesis-generated cases (repeatable with ``seed``); every (case, outcome) pair, in order."""
    results: list[tuple[Case, Outcome]] = []
    files = seed_programs()

    @settings(max_examples=n, deadline=None, database=None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck))
    @given(cases(files, commands, risky))
    def one(case: Case) -> None:
        outcome = run_case(case, len(results), timeout)
        results.append((case, outcome))
        if on_outcome is not None:
            on_outcome(len(results), case, outcome)

    (one if seed is None else hypothesis.seed(seed)(one))()
    return results


def save(case: Case, outcome: Outcome, directory: Path, index: int) -> Path:
    d = directory / f"{index:03d}-{re.sub(r'[^a-z0-9]+', '-', outcome.kind.lower())[:60].strip('-')}"
    d.mkdir(parents=True, exist_ok=True)
    (d / "part.nc").write_bytes(case.program)
    if isinstance(case.machine, bytes):
        (d / "machine.toml").write_bytes(case.machine)
    (d / "case.txt").write_text(f"{case.describe()}\n{outcome.kind}\n{outcome.detail}\n--- stderr\n"
                                f"{outcome.stderr[-4000:]}", encoding="utf-8")
    return d


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-n", type=int, default=10_000, help="cases (default 10000)")
    ap.add_argument("--commands", default="parse,post,stream", help="comma-separated (default: all three)")
    ap.add_argument("--safe", action="store_true",
                    help="leave out odd machine values and risky output and --json paths")
    ap.add_argument("--seed", type=int, default=None, help="repeat the cases of this seed")
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds per case (default 60)")
    ap.add_argument("--save", type=Path, default=None, metavar="DIR", help="write the smallest case of each failure")
    args = ap.parse_args(argv)
    commands = tuple(c for c in args.commands.split(",") if c)

    def progress(i: int, case: Case, outcome: Outcome) -> None:
        if i % 500 == 0:
            print(f"  {i} cases", file=sys.stderr, flush=True)

    results = fuzz(args.n, commands, not args.safe, args.timeout, progress, args.seed)
    per_command = Counter(c.command for c, _ in results)
    kinds = Counter((c.command, o.kind if o.failed else o.kind.split(":")[0]) for c, o in results)
    print(f"cases: {len(results)} ({', '.join(f'{k} {v}' for k, v in sorted(per_command.items()))})")
    print("outcomes:")
    for (command, kind), count in sorted(kinds.items()):
        print(f"  {command:7s} {count:6d}  {kind}")
    failures: dict[tuple[str, str], tuple[Case, Outcome, int]] = {}
    for case, outcome in results:
        if outcome.failed:
            key = (case.command, outcome.kind)
            count = failures[key][2] + 1 if key in failures else 1
            best = failures.get(key, (case, outcome, 0))
            if len(case.program) < len(best[0].program):
                best = (case, outcome, 0)
            failures[key] = (best[0], best[1], count)
    print(f"failures: {sum(f[2] for f in failures.values())} in {len(failures)} kinds")
    for i, ((command, kind), (case, outcome, count)) in enumerate(sorted(failures.items())):
        print(f"- {count} x {command}: {kind}")
        print(f"    smallest: {case.describe()}; program {case.program[:160]!r}")
        if outcome.detail:
            print(f"    {outcome.detail}")
        if args.save is not None:
            print(f"    saved in {save(case, outcome, args.save, i)}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
