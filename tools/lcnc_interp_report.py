"""Run every case of LinuxCNC's interpreter tests (../shared/lcnc_interp) through ``cnc canon``.

    python tools/lcnc_interp_report.py [-v]

For each good case, compares with ``expected`` (after ``awk '{$1=""; print}'`` as LinuxCNC's test.sh does,
and ``-0.0000`` -> ``0.0000`` where the manifest says ``negzero``):
the motion subset (STRAIGHT_TRAVERSE, STRAIGHT_FEED, ARC_FEED, DWELL), MESSAGE calls and printed lines;
and the whole canonical output. A bad case passes when it is refused with an error naming a line.
Prints one line per case and the counts.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cnc.commands.canon import canon_lines  # noqa: E402
from cnc.errors import InputError  # noqa: E402

CASES = ROOT.parent / "shared" / "lcnc_interp"
_CALL = re.compile(r"N(?:\.{5}|\d+) +")
MOTION = ("STRAIGHT_TRAVERSE(", "STRAIGHT_FEED(", "ARC_FEED(", "DWELL(", "MESSAGE(")


def awk(lines: list[str]) -> list[str]:
    """``awk '{$1=""; print}'``: drop the first field, fields joined by one space after a leading one."""
    return [" " + " ".join(line.split()[1:]) if line.split() else "" for line in lines]


def subset(lines: list[str]) -> list[str]:
    """Motion calls, MESSAGE calls and printed (non-call) lines."""
    out = []
    for line in lines:
        body = line.strip()
        m = _CALL.match(body)
        if m:
            if body[m.end():].startswith(MOTION):
                out.append(body)
        elif body:
            out.append(body)
    return out


def manifest() -> list[dict]:
    return json.loads((CASES / "MANIFEST.json").read_text())


def expected_of(case: dict) -> list[str] | None:
    d = CASES / case["name"].split("/")[0]
    if case.get("expect") == "error":
        return None
    if "expect" in case:
        return awk((d / case["expect"].split(":", 1)[1]).read_text().splitlines())
    return (d / "expected").read_text().splitlines()


def run_case(case: dict) -> tuple[str, str]:
    """(outcome, detail): outcome 'motion+full', 'motion', 'fail'."""
    d = CASES / case["name"].split("/")[0]
    program = d / case["program"]
    want = expected_of(case)
    try:
        table = d / case["tool_table"] if case.get("tool_table") else None
        got = awk(canon_lines(program, tool_table=table))
    except InputError as exc:
        if want is None:
            return ("refused" if exc.line > 0 else "fail"), str(exc)
        return "fail", str(exc)
    except Exception as exc:                                    # a crash is a failure to report
        return "fail", f"crash: {type(exc).__name__}: {exc}"
    if want is None:
        return "fail", "accepted a program LinuxCNC refuses"
    if case.get("negzero"):
        got = [line.replace("-0.0000", "0.0000") for line in got]
    if subset(got) != subset(want):
        a, b = subset(got), subset(want)
        k = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), min(len(a), len(b)))
        return "fail", f"motion differs at {k}: got {a[k] if k < len(a) else '<end>'!r} " \
                       f"want {b[k] if k < len(b) else '<end>'!r}"
    if [g.strip() for g in got] == [w.strip() for w in want]:
        return "motion+full", ""
    return "motion", "full canon output differs"


def main(argv: list[str]) -> int:
    if not (CASES / "MANIFEST.json").exists():
        print(f"{CASES} not present")
        return 0
    verbose = "-v" in argv
    counts = {"motion": 0, "full": 0, "bad": 0}
    cases = manifest()
    good = [c for c in cases if c.get("expect") != "error"]
    for case in cases:
        outcome, detail = run_case(case)
        if outcome in ("motion", "motion+full"):
            counts["motion"] += 1
        if outcome == "motion+full":
            counts["full"] += 1
        if outcome == "refused":
            counts["bad"] += 1
        print(f"{outcome:12s} {case['name']}" + (f"  {detail}" if verbose and detail else ""))
    nbad = len(cases) - len(good)
    print(f"good cases: motion/MESSAGE/printed equal {counts['motion']}/{len(good)}, "
          f"whole canon output equal {counts['full']}/{len(good)}; bad cases refused {counts['bad']}/{nbad}; "
          f"passing {counts['motion'] + counts['bad']}/{len(cases)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
