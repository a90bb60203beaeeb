"""Fuzzing the command line in the suite: a few hundred generated and mutated cases through `cnc parse`,
`cnc post` and `cnc stream`, run in-process by ``cnc.cli.main`` (``tools/fuzz_cli.py`` runs ~10^4 of them).

Every case must keep the rules a user relies on: no traceback, an exit status the command documents, a
failure printed as exactly one line starting ``cnc: ``, no file beside the program changed, an end within
the time limit. The cases are derandomized, so the suite is repeatable; the tool explores further.

The generator includes odd machine values (zero, negative, tiny, huge, NaN, wrong types), machine files
that are directories or not UTF-8, output directories holding a user's file, ``-o`` naming a file or ``.``,
and ``--json`` paths in missing or unwritable places.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, settings

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
import fuzz_cli  # noqa: E402

FILES = fuzz_cli.seed_programs()
BUDGET_ROWS = {"parse": None, "post": 20_000, "stream": 2_000}   # periods; longer cases are skipped
SUITE = settings(deadline=None, database=None, derandomize=True, phases=[Phase.explicit, Phase.generate],
                 suppress_health_check=list(HealthCheck))


def _check(case: fuzz_cli.Case) -> fuzz_cli.Outcome:
    outcome = fuzz_cli.run_case(case, timeout=30.0, budget_rows=BUDGET_ROWS)
    assert not outcome.failed, (outcome.kind, outcome.detail, case.describe(), case.program[:300],
                                outcome.stderr[-1500:])
    return outcome


@settings(SUITE, max_examples=150)
@given(fuzz_cli.cases(FILES, ("parse", "post"), risky=True))
def test_parse_and_post_never_crash(case):
    _check(case)


@settings(SUITE, max_examples=30)
@given(fuzz_cli.cases(FILES, ("stream",), risky=True))
def test_stream_never_crashes(case):
    _check(case)


@pytest.mark.parametrize("program,machine,expected", [
    (b"G1 X1O Y5 F600\n", None, "error"),                     # a typo in a number
    (b"G21 G90\nG1 X1 F600\n" + b"\xff\n", None, "error"),    # a bad byte names its line
    (b"G21 G90\nG1 X1 F600\nM2\n", None, "ok"),               # a valid program
    (b"G0 X1\n", b"[motion]\nperiod_s = -1\n", "error"),      # an out-of-range machine value
    (b"G0 X1\n", b"[motion\n", "error"),                      # bad TOML
    (b"G0 X1\n", "missing", "error"),                         # a machine file that is not there
])
def test_the_judge_accepts_clean_outcomes(program, machine, expected):
    """The rules themselves: cases whose right outcome is known are judged so (not merely 'no crash')."""
    for command in ("parse", "post"):
        outcome = _check(fuzz_cli.Case(command, program, machine, ()))
        assert outcome.kind.split(":")[0] == expected, (command, outcome.kind, outcome.stderr)
        if expected == "error":
            assert outcome.rc == 1 and outcome.stderr.startswith("cnc: ")


def test_the_judge_catches_a_traceback():
    """An exception escaping ``main`` is a failure naming its type and place."""
    outcome = fuzz_cli.judge(fuzz_cli.Case("parse", b"", None, ()), None, "", ZeroDivisionError("x"),
                             Path("/nonexistent"))
    assert outcome.failed and outcome.kind.startswith("traceback: ZeroDivisionError")
