"""Look-ahead: Algorithm 1 continuity, break-point limits, in-span curvature check, bounded window."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cnc.config import Machine
from cnc.gcode import iter_items
from cnc.lookahead import WINDOW_SPANS, Lookahead, Planned, stop_distance
from cnc.spans import Hold, iter_spans
from cnc.spans.limits import curvature_velocity

M = Machine()
TS = M.motion.period_s
A, J = M.motion.tangential_acceleration_mm_s2, M.motion.tangential_jerk_mm_s3


def planned_of(lines, machine=M, method="exact"):
    return list(Lookahead(machine, method).run(iter_spans(iter_items(lines, machine, file="<t>"), machine)))


def test_stop_distance_closed_form_against_phase_integration():
    for v in (1.0, 20.0, 33.3, 100.0):
        # a continuous jerk-limited stop: phases (duration, jerk), integrated exactly phase by phase
        if v >= A * A / J:
            phases = [(A / J, -J), (v / A - A / J, 0.0), (A / J, J)]
        else:
            phases = [(math.sqrt(v / J), -J), (math.sqrt(v / J), J)]
        s, vel, acc = 0.0, v, 0.0
        for T, j in phases:
            s += vel * T + acc * T ** 2 / 2 + j * T ** 3 / 6
            vel += acc * T + j * T ** 2 / 2
            acc += j * T
        assert abs(vel) < 1e-9 * v and abs(acc) < 1e-9
        assert stop_distance(v, A, J) == pytest.approx(s, rel=1e-12)


def zigzag(n, step, angle_deg, feed_mm_min=6000, z=False):
    lines, x, y = [f"G1 X0 Y0.001 F{feed_mm_min}"], 0.0, 0.001
    for i in range(n):
        x += step * math.cos(math.radians(angle_deg / 2))
        y += step * math.sin(math.radians(angle_deg / 2)) * (1 if i % 2 == 0 else -1)
        lines.append(f"G1 X{x:.9f} Y{y:.9f}" + (f" Z{0.001 * i:.6f}" if z else ""))
    return lines + ["M2"]


def check_chain(planned):
    """Algorithm 1 continuity: equal velocity and zero acceleration where profiles meet, rest at holds."""
    v = 0.0
    for item in planned:
        if isinstance(item, Hold):
            assert v == pytest.approx(0.0, abs=1e-11)
            continue
        p, span = item.profile, item.span
        s, vel, acc, _ = p.sample(np.array([0, p.periods]))
        assert vel[0] == pytest.approx(v, abs=1e-11)
        assert abs(acc[0]) < 1e-6 and abs(acc[1]) < 1e-6                 # a = 0 at both ends
        assert s[1] == pytest.approx(span.length, abs=1e-9)                # exact displacement
        assert p.violations == {}                                          # exact: every limit held
        assert p.extremes()["v"] <= span.v_max * (1 + 1e-9)
        assert vel[1] <= span.end_limit * (1 + 1e-9) + 1e-12               # break-point limit
        v = vel[1]
    assert v == pytest.approx(0.0, abs=1e-11)


def test_algorithm1_chain_on_corners_feeds_and_stops():
    lines = ["G1 X30 F6000", "G1 X30 Y20", "G1 X60 Y25 F2400", "G4 P0.1", "G1 X80 Y0", "M0",
             "G2 X100 Y0 I10 J0 F6000", "G1 X120 Y5", "M2"]
    planned = planned_of(lines)
    check_chain(planned)
    spans = [x for x in planned if isinstance(x, Planned)]
    # the last span before each stop decelerates to rest (scheduled backwards, Algorithm 1)
    assert len(spans) >= 6 and spans[-1].profile.v_end == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("step,angle", [(0.0005, 20.0), (0.003, 60.0), (0.05, 5.0), (1.0, 90.0)])
def test_tiny_segments_plan_without_error(step, angle):
    # sub-period spans (REFERENCE §1.2) must never reach the scheduler unmerged/unrepaired
    planned = planned_of(zigzag(400, step, angle))
    check_chain(planned)
    total = sum(x.span.length for x in planned if isinstance(x, Planned))
    assert total == pytest.approx(400 * step + 0.001, rel=1e-6, abs=1e-6)   # + the 1 um lead-in


def test_window_is_bounded_and_always_ends_at_rest():
    # a long program: the look-ahead never holds more than WINDOW_SPANS spans, pulls spans lazily,
    # and every window plan ends at v = 0 (the window can always stop)
    lines = zigzag(3000, 0.25, 30.0)
    la = Lookahead(M)
    sizes, ends = [], []
    orig = la.plan_window

    def spy(spans, v0, old):
        sizes.append(len(spans))
        out = orig(spans, v0, old)
        ends.append(out[1][-1].v_end)
        return out

    la.plan_window = spy
    pulled = 0

    def source():
        nonlocal pulled
        for x in iter_spans(iter_items(lines, M, file="<t>"), M):
            pulled += 1
            yield x

    run = la.run(source())
    first = next(run)
    assert isinstance(first, Planned) and pulled <= WINDOW_SPANS + 1
    rest = list(run)
    assert max(sizes) <= WINDOW_SPANS + la.splits
    assert len(sizes) > 5 and all(abs(e) < 1e-11 for e in ends)
    check_chain([first] + rest)


def butterfly_lines():
    from test_spans import butterfly_program
    return butterfly_program()


def test_in_span_axis_limits_held_at_every_period_on_butterfly():
    # at every period of every curved span: the chain rule on the path's arc-length derivatives
    # (r', r'', r''' of the geometry) gives the axes' velocity v r', acceleration a r' + v^2 r'' and jerk
    # j r' + 3 v a r'' + v^3 r''' from the profile's exact (v, a, j); each within every axis's limit, and the
    # velocity within the path's curvature limits (chord, normal acceleration and jerk)
    planned = planned_of(butterfly_lines())
    check_chain(planned)
    vmax, amax, jmax = (np.asarray(x, dtype=float) for x in (M.axes.max_velocity_mm_s,
                                                               M.axes.max_acceleration_mm_s2,
                                                               M.axes.max_jerk_mm_s3))
    worst, checked = 0.0, 0
    for item in planned:
        if isinstance(item, Planned) and item.span.curved:
            s, v, a, j = item.profile.sample()
            r1, r2, r3 = item.span.frenet(s)
            v_, a_, j_ = v[:, None], a[:, None], j[:, None]
            ratios = (np.abs(v_ * r1) / vmax, np.abs(a_ * r1 + v_ ** 2 * r2) / amax,
                      np.abs(j_ * r1 + 3 * v_ * a_ * r2 + v_ ** 3 * r3) / jmax)
            worst = max(worst, *(float(r.max()) for r in ratios))
            vc = curvature_velocity(np.linalg.norm(r2, axis=1), M.motion)
            worst = max(worst, float(np.max(v / vc)))
            checked += s.size
    assert checked > 5000 and worst <= 1 + 1e-9, (checked, worst)


def test_paper_methods_run_through_same_pipeline():
    lines = butterfly_lines()
    for method in ("he2023", "du2015", "naive"):
        planned = planned_of(lines, method=method)
        spans = [x for x in planned if isinstance(x, Planned)]
        cut = [x for x in iter_spans(iter_items(lines, M, file="<t>"), M) if not isinstance(x, Hold)]
        assert len(spans) == len(cut)             # the spans as cut: no splits
        assert all(x.profile.method == method for x in spans)


def random_program(seed, n=300):
    """Random walk of lines, lengths log-uniform 0.1 um .. 10 mm, turns 0 .. 2.5 rad, feeds up to absurd,
    with G61/G64 switches, dwells and rapids: sub-period spans, repairs and clamps all occur."""
    rng = np.random.default_rng(seed)
    p, d, lines = np.zeros(3), np.array([1.0, 0, 0]), ["G21 G90"]
    for i in range(n):
        ang = rng.choice([0, 1e-3, 0.01, 0.05, 0.3, 1.0, 2.5]) * rng.choice([-1, 1])
        c, s = math.cos(ang), math.sin(ang)
        d = np.array([c * d[0] - s * d[1], s * d[0] + c * d[1], 0.0])
        q = p + 10 ** rng.uniform(-4, 1) * d
        q[2] = rng.choice([0, 0, 0.001]) * i
        r = rng.random()
        lines += ["G61"] if r < 0.03 else ["G64"] if r < 0.06 else ["G4 P0.01"] if r < 0.07 else []
        lines.append(f"{'G0' if rng.random() < 0.05 else 'G1'} X{q[0]:.6f} Y{q[1]:.6f} Z{q[2]:.6f} "
                     f"F{rng.choice([60, 600, 3000, 6000, 9000000])}")
        p = np.round(q, 6)
    return lines + ["M2"]


@pytest.mark.parametrize("seed", range(8))
def test_random_programs_post_exactly_within_limits(seed):
    from cnc.gcode import parse_text
    from cnc.post import post_stats
    lines = random_program(seed)
    d = post_stats(lines, M).data
    assert d["rounding_error_mm"] <= 1e-9
    assert d["max_acceleration_mm_s2"] <= A and d["max_jerk_mm_s3"] <= J
    assert d["max_feedrate_mm_s"] <= 100 * (1 + 1e-9) and d["limits_held"]
    end = parse_text("\n".join(lines)).end
    assert np.abs(np.array(d["final_position_mm"]) - end).max() <= 1e-9


def test_kink_inside_nurbs_is_slowed_to_the_junction_model():
    # a triple control point makes a 90-degree corner inside one NURBS (C'(u) = 0 there): the curvature is
    # singular only at that point, so the per-period tangent-turn check must find it
    lines = ["G21 G90", "G0 X0 Y0", "G06.2 P4 K0 X0 Y0 R1 F6000", "K0 X10 Y0 R1", "K0 X20 Y10 R1",
             "K0 X20 Y10 R1", "K0.25 X20 Y10 R1", "K0.5 X30 Y0 R1", "K0.75 X40 Y0 R1", "K1", "K1", "K1", "K1", "M2"]
    from cnc.post import Pipeline
    pipe = Pipeline(lines, M)
    chunks = list(pipe.chunks())
    s = np.concatenate([c.s for c in chunks])
    pos = np.concatenate([c.position for c in chunks])
    assert pipe.interpolator.max_chord_error_mm <= M.motion.chord_tolerance_mm
    k = int(np.argmin(np.linalg.norm(pos - [20, 10, 0], axis=1)))
    v = (s[k + 1] - s[k - 1]) / (2 * TS)
    corner = M.motion.normal_acceleration_mm_s2 * TS / math.sqrt(2)          # 0.707 mm/s at 90 degrees
    assert v <= 1.1 * corner * 1.05


def test_curvature_check_in_blocks_equals_the_whole_span(monkeypatch):
    # the per-period curvature check runs CHECK_ROWS periods at a time (bounded memory on slow feeds);
    # a second method, the whole span at once (one block), must give the same plan, profile for profile
    import cnc.lookahead as la
    lines = ["G21 G90", "G0 X0 Y0", "G06.2 P4 K0 X0 Y0 R1 F6000", "K0 X10 Y0 R1", "K0 X20 Y10 R1",
             "K0 X20 Y10 R1", "K0.25 X20 Y10 R1", "K0.5 X30 Y0 R1", "K0.75 X40 Y0 R1", "K1", "K1", "K1", "K1",
             "G2 X50 Y0 I5 F30", "M2"]                # a kink the check finds (above), then a slow arc

    def plan(rows):
        monkeypatch.setattr(la, "CHECK_ROWS", rows)
        return [(i.profile.periods, i.profile.v_start, i.profile.v_end, i.span.length)
                for i in planned_of(lines) if isinstance(i, Planned)]

    whole = plan(10 ** 9)
    assert plan(7) == whole and plan(1) == whole
    assert sum(n for n, *_ in whole) > 7 * len(whole)          # the blocks did split the spans
