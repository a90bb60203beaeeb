"""LinuxCNC's own interpreter regression cases (../shared/lcnc_interp) through ``cnc canon``.

The truth is LinuxCNC's ``rs274 -g`` output (``expected``): for every good case the motion calls
(STRAIGHT_TRAVERSE, STRAIGHT_FEED, ARC_FEED, DWELL), MESSAGE calls and printed lines must be equal to the
4 printed decimals, and so must the whole canonical output; every bad case must be refused naming a line. Cases needing a feature not built yet
are listed in KNOWN_GAPS with the reason (``tools/lcnc_interp_report.py`` prints the figures).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT.parent / "shared" / "lcnc_interp"

_spec = importlib.util.spec_from_file_location("lcnc_interp_report", ROOT / "tools" / "lcnc_interp_report.py")
report = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(report)

KNOWN_GAPS: dict[str, str] = {}


def _cases() -> list[dict]:
    if not (CASES / "MANIFEST.json").exists():
        return []
    return report.manifest()


@pytest.mark.parametrize("case", _cases() or [None], ids=lambda c: c["name"] if c else "<absent>")
def test_case(case):
    if case is None:
        pytest.skip("../shared/lcnc_interp not present")
    outcome, detail = report.run_case(case)
    if case["name"] in KNOWN_GAPS:
        if outcome == "fail":
            pytest.skip(f"known gap: {KNOWN_GAPS[case['name']]}")
        return                      # a known gap that now passes: remove it from KNOWN_GAPS
    if case.get("expect") == "error":
        assert outcome == "refused", detail
    else:
        assert outcome == "motion+full", detail       # the whole canonical output, not only the motion


def test_known_gaps_are_cases():
    cases = {c["name"] for c in _cases()}
    if not cases:
        pytest.skip("../shared/lcnc_interp not present")
    assert set(KNOWN_GAPS) <= cases


def test_awk_and_subset_follow_test_sh():
    # awk '{$1=""; print}' drops the counter column and squeezes blanks to one
    assert report.awk(["   12 N..... STRAIGHT_FEED(1.0000, 2.0000)", "Q  A  b"]) == \
        [" N..... STRAIGHT_FEED(1.0000, 2.0000)", " A b"]
    assert report.subset([" N..... COMMENT(\"x\")", " N12 DWELL(1.0000)", " printed"]) == \
        ["N12 DWELL(1.0000)", "printed"]
