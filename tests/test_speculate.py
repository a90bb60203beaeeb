"""Planning ahead (cnc.speculate, Lookahead.learn): results learned from a speculative look-ahead never
change the plan (they are the scheduler's own values, so the plan with them equals the plan without, bit for
bit), they are found (a large share of the real plan's scheduler results), and the parent of a two-process
post plans ahead without changing its output."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cnc import lookahead_process
from cnc.config import Machine
from cnc.gcode import Diagnostics, iter_items
from cnc.lookahead import Lookahead, PlanError
from cnc.plan import Limits, schedule
from cnc.post import Pipeline
from cnc.spans import Hold, iter_spans
from cnc.speculate import LEAD, MIN_STRETCH, STRETCH, Speculator


def contour(n: int, holds: bool = False) -> list[str]:
    """A CAM-like contour of n moves: short lines at changing angles (junction limits of all sizes, some
    reversals), a few arcs, feed changes; with ``holds`` a stop every 400 moves."""
    rows = ["G21 G90 G17", "G0 X0 Y0 Z1", "G1 Z0 F900"]
    x = y = 0.0
    for i in range(n):
        a = math.radians((i * 47) % 360 if i % 9 else 180.0 + (i * 47) % 360)
        r = 0.2 + 0.15 * (i % 7)
        x, y = x + r * math.cos(a), y + r * math.sin(a)
        rows.append(f"G1 X{x:.4f} Y{y:.4f} F{600 + 300 * (i // 150 % 3)}")
        if i % 61 == 30:
            rows.append(f"G2 X{x + 1:.4f} Y{y:.4f} I0.5 J0")
            x += 1.0
        if holds and i % 400 == 399:
            rows.append("M0")
    return rows + ["G0 Z5", "M2"]


def cut(lines: list[str], machine: Machine) -> list:
    return list(iter_spans(iter_items(lines, machine, diagnostics=Diagnostics()), machine, []))


def planned(items: list, machine: Machine, learned: list | None = None) -> tuple[list, Lookahead]:
    la = Lookahead(machine)
    if learned is not None:
        la.learn(learned)
    out = [("hold", x.periods, x.code) if isinstance(x, Hold) else
           (x.profile.counts, x.profile.phase_jerks, x.profile.v_start, x.profile.v_peak, x.profile.v_end,
            x.profile.length, x.span.length) for x in la.run(iter(items))]
    return out, la


def speculate_all(items: list, machine: Machine) -> tuple[list, Speculator]:
    sent: list = []
    spec = Speculator(items, machine, "exact", sent.extend)
    while spec.step(frontier=0):
        pass
    return sent, spec


@pytest.mark.parametrize("holds", [False, True])
def test_learned_results_leave_the_plan_unchanged_and_are_used(holds):
    m = Machine()
    items = cut(contour(2500, holds), m)
    plain, la0 = planned(items, m)
    sent, spec = speculate_all(items, m)
    assert spec.stretches >= 3 and sent
    hinted, la1 = planned(items, m, sent)
    assert hinted == plain                                   # bit for bit: the scheduler's own values
    assert la1.schedules == la0.schedules                    # the same calls, some answered from the hints
    # the stretches cover the program from spec.end on: most of the results asked for there were ready
    la2 = Lookahead(m)
    la2.fresh = []
    for _ in la2.run(iter(items)):
        pass
    tail = {r[0][0] for r in la2.fresh} & {sp.length for sp in items[spec.end:] if not isinstance(sp, Hold)}
    asked = sum(1 for key, _ in la2.fresh if key[0] in tail)
    assert la1.hinted >= 0.8 * asked > 0


def test_every_learned_result_is_the_schedulers_own():
    """The speculative look-ahead's results, recomputed one by one with a fresh look-ahead's scheduler."""
    m = Machine()
    items = cut(contour(1200), m)
    sent, _ = speculate_all(items, m)
    la = Lookahead(m)                                   # for the planning limits (a_max, j_max with margins)
    jerk_of = dict(la.tangential.values())              # a_max -> j_max: lines only, with curved pieces
    for (length, vs, ve, v_max, a_max), hit in sent[:: max(1, len(sent) // 300)]:
        try:
            p = schedule(length, vs, ve, Limits(v_max=v_max, a_max=a_max, j_max=jerk_of[a_max]), la.period)
            assert type(hit) is not tuple and (p.counts, p.phase_jerks, p.v_end) == \
                (hit.counts, hit.phase_jerks, hit.v_end)
        except ValueError as e:
            assert type(hit) is tuple and hit[0] is type(e)


def test_stretches_start_at_the_lowest_limit_and_at_rest_after_a_hold():
    m = Machine()
    items = cut(contour(2500, holds=True), m)
    spec = Speculator(items, m, "exact", lambda r: None)
    end = spec.end
    k, v0 = spec._start(frontier=0)
    lims = []
    for i in range(end - STRETCH, end - STRETCH - 32, -1):
        a, b = items[i - 1], items[i]
        if not isinstance(b, Hold):
            lims.append(0.0 if isinstance(a, Hold) else min(a.end_limit, a.v_max, b.v_max))
    assert v0 == min(lims) and end - STRETCH - 32 < k <= end - STRETCH
    hold = next(i for i in range(len(items) - 1, 0, -1) if isinstance(items[i - 1], Hold)
                and not isinstance(items[i], Hold))
    spec.end = hold + STRETCH + 3                       # a Hold within the search: a stretch from rest
    k, v0 = spec._start(frontier=0)                     # (there, or at a corner after it: a stop too)
    assert v0 == 0.0 and hold <= k <= spec.end - STRETCH
    assert isinstance(items[k - 1], Hold) or min(items[k - 1].end_limit, items[k].v_max) == 0.0


def test_no_stretch_the_real_look_ahead_would_reach_first():
    m = Machine()
    items = cut(contour(1500), m)
    spec = Speculator(items, m, "exact", lambda r: None)
    n = len(items)
    assert spec._start(frontier=n - (LEAD + 1) * MIN_STRETCH + 1) is None
    k, _ = spec._start(frontier=n - (LEAD + 1) * MIN_STRETCH - 1)       # shorter stretches near the end
    assert n - MIN_STRETCH - 32 < k <= n - MIN_STRETCH
    assert not spec.step(frontier=n)
    spec = Speculator(items, m, "exact", lambda r: None)
    assert spec.step(frontier=0) and spec.stretches == 1
    assert not spec.step(frontier=spec._at)            # caught up: the rest of the stretch is abandoned
    assert spec._run is None


def test_the_last_spans_left_to_the_real_look_ahead_are_not_planned_ahead():
    m = Machine()
    items = cut(contour(1500), m)
    sent: list = []
    leave = 300
    spec = Speculator(items, m, "exact", sent.extend, leave=leave)
    top = len(items) - leave
    assert spec.top == spec.end == top
    assert spec.step(frontier=0)
    first_start, stop = spec.end, spec._overlap(top)
    while spec._run is not None:
        spec.step(frontier=0)
    assert top - STRETCH - 32 < first_start <= top - STRETCH
    # the first stretch plans up to its end, and past it only by the keep distance (its window's stop)
    beyond = {key[0] for key, _ in sent} - {it.length for it in items[:stop] if not isinstance(it, Hold)}
    assert not beyond and stop < len(items)
    assert sum(it.length for it in items[top:stop]) < spec.lookahead.keep + items[stop - 1].length


def test_a_stretch_that_fails_is_dropped():
    m = Machine()
    items = cut(contour(1500), m)
    spec = Speculator(items, m, "exact", lambda r: None)

    def failing(stream, start_velocity=0.0):
        raise PlanError("test: a wrong start velocity")
        yield

    spec.lookahead.run = failing
    assert spec.step(frontier=0) and spec._run is None and spec.stretches == 1
    assert spec.step(frontier=0) and spec.stretches == 2          # on to the next stretch


@pytest.mark.skipif(not lookahead_process.available(), reason="needs fork and 2 cores")
def test_two_processes_plan_ahead_with_the_same_output(tmp_path):
    prog = tmp_path / "contour.nc"
    prog.write_text("\n".join(contour(4000, holds=True)) + "\n")
    assert lookahead_process.speculates(str(prog), "exact") and not lookahead_process.speculates(str(prog), "he2023")
    one = Pipeline(prog, Machine(), jobs=1)
    two = Pipeline(prog, Machine(), jobs=2)
    a = np.concatenate([c.counts for c in one.chunks()])
    b = np.concatenate([c.counts for c in two.chunks()])
    assert np.array_equal(a, b)
    assert two.lookahead.schedules == one.lookahead.schedules
    assert two.lookahead.hinted > 0 and one.lookahead.hinted == 0      # the child used the parent's results
