"""The interpolator's one evaluation path against independent truths.

- ``s_grid`` (the path length of many grid profiles at once) is the exact integral of each profile's
  piecewise-constant jerk, computed here in rational arithmetic from the start state (and ends at the
  span length to the bit);
- every setpoint of a program of lines (single-line spans, spans of many line pieces, long lines over
  several chunks), arcs and a helix lies at its s on the programmed path, evaluated here in closed form
  from the G-code's own numbers (line: start + u (end - start) / length; circle: centre + r (cos, sin) of
  the start angle + u / r), for chunks of 37 rows and of 65536;
- increments sum to the final position's counts; the final position is the programmed end point;
- the chord error of a single circle is the sagitta r (1 - cos(ds / 2r)) of the largest step ds.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from cnc.config import Machine
from cnc.plan import InfeasibleSpan, Limits, schedule
from cnc.plan.profile import Profile, s_grid
from cnc.post import Pipeline

M = Machine()


def random_profiles(seed: int, n: int = 40) -> list[Profile]:
    """Exact profiles of random spans (accelerations, decelerations, reversed ones), he2023 ones, an empty one."""
    rng = np.random.default_rng(seed)
    lim = Limits(v_max=100.0, a_max=1000.0, j_max=30000.0)
    out = [Profile.on_grid((0,) * 7, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.001, lim, "exact", 0.0, 0.0)]
    while len(out) < n:
        S, vs, ve = rng.uniform(0.01, 20.0), rng.uniform(0, 100), rng.uniform(0, 100)
        try:
            p = schedule(S, vs, ve, lim, 0.001, method="he2023" if rng.random() < 0.2 else "exact")
        except (InfeasibleSpan, ValueError):
            continue
        out.append(p.reversed() if rng.random() < 0.3 else p)
    return out


def exact_s(p: Profile, k: int) -> Fraction:
    """s at t = k Ts: the jerk integrated exactly (Fractions) through the phases from (0, v_start, a_start)."""
    s, v, a = Fraction(0), Fraction(p.v_start), Fraction(p.a_start)
    ts, left = Fraction(p.period), k
    for n, j in zip(p.counts, p.phase_jerks):
        tau, j = ts * min(n, left), Fraction(j)
        if left <= n:
            return s + tau * (v + tau * (a / 2 + tau * j / 6))
        s, v, a = s + tau * (v + tau * (a / 2 + tau * j / 6)), v + tau * (a + tau * j / 2), a + tau * j
        left -= n
    return s


@pytest.mark.parametrize("seed", [1, 2])
def test_s_grid_is_the_exact_integral_of_the_jerk(seed):
    profs = random_profiles(seed)
    rows = [(g, k) for g, p in enumerate(profs) for k in sorted({0, 1, p.periods, *range(0, p.periods, 7)})]
    g, k = (np.array(x, dtype=np.int64) for x in zip(*rows))
    s = s_grid(profs, g, k)
    for si, gi, ki in zip(s.tolist(), g.tolist(), k.tolist()):
        p = profs[gi]
        assert abs(si - float(exact_s(p, ki))) <= 1e-9 * max(1.0, p.length), (gi, ki)
        if ki == p.periods:
            assert si == p.length                       # the end state, to the bit
    for p in profs[1:6]:                                # Profile.s_at is the same evaluation, one profile
        kk = np.arange(p.periods + 1)
        assert np.array_equal(p.s_at(kk), s_grid([p], np.zeros_like(kk), kk))


# -- a program whose path is known in closed form ----------------------------------------------------------

def program() -> tuple[list[str], list[tuple]]:
    """G-code lines and the path they describe: ('line', p0, p1) and ('arc', centre, r, phi0, sign, z0, dz,
    sweep) pieces (mm, rad), in order. Single lines with corners, collinear and gently bent runs (spans of
    many pieces), a long line (more periods than a small chunk), circles both ways, a helix, a dwell; under
    G61.1 (exact path: no corner is blended, so the setpoints lie on the programmed path itself)."""
    rng = np.random.default_rng(5)
    lines, path = ["G21 G90 G17 G61.1", "G0 X0 Y0 Z0", "G1 F1500"], []
    x = y = z = 0.0

    def line(nx, ny, nz=None):
        nonlocal x, y, z
        nz = z if nz is None else nz
        lines.append(f"G1 X{nx:.4f} Y{ny:.4f} Z{nz:.4f}")
        path.append(("line", (x, y, z), (float(f"{nx:.4f}"), float(f"{ny:.4f}"), float(f"{nz:.4f}"))))
        x, y, z = path[-1][2]

    for i in range(60):
        line(x + rng.uniform(0.2, 2.0), y + rng.uniform(-1, 1))
        if i % 10 == 3:
            for _ in range(5):
                line(x + 0.3, y)                        # collinear: one span of several pieces
        if i % 10 == 6:
            for j in range(30):
                line(x + 0.1, y + 0.0005 * j)            # a gentle polyline curve
        if i % 20 == 9:
            line(x + 40.0, y)                            # long
        if i % 15 == 7:
            r = 3.0
            cx, cy = x, y + r                            # G3 full circle around (x, y + r), then G2 half
            lines.append(f"G3 X{x:.4f} Y{y:.4f} I0 J{r:.4f}")
            path.append(("arc", (cx, cy), r, -math.pi / 2, 1.0, z, 0.0, 2 * math.pi))
            lines.append(f"G2 X{x:.4f} Y{y + 2 * r:.4f} I0 J{r:.4f}")
            path.append(("arc", (cx, cy), r, -math.pi / 2, -1.0, z, 0.0, math.pi))
            y += 2 * r
        if i == 40:
            lines.append("G4 P0.05")
            r = 2.0
            lines.append(f"G2 X{x:.4f} Y{y:.4f} Z{z - 1:.4f} I{r:.4f} J0")     # a helix: one turn, 1 mm down
            path.append(("arc", (x + r, y), r, math.pi, -1.0, z, -1.0, 2 * math.pi))
            z -= 1.0
    lines.append("M2")
    return lines, path


def piece_length(p: tuple) -> float:
    if p[0] == "line":
        return math.dist(p[1], p[2])
    _, _, r, _, _, _, dz, sweep = p
    return math.hypot(r * sweep, dz)


def on_path(path: list[tuple], s: np.ndarray) -> np.ndarray:
    """The path's points at path lengths s (mm), in closed form."""
    ends = np.cumsum([piece_length(p) for p in path])
    idx = np.minimum(np.searchsorted(ends, s, side="left"), len(path) - 1)
    out = np.empty((s.size, 3))
    for i in np.unique(idx).tolist():
        rows = idx == i
        p, u = path[i], s[rows] - (ends[i] - piece_length(path[i]))
        if p[0] == "line":
            a, b = np.array(p[1]), np.array(p[2])
            out[rows] = a + (b - a) * (u / piece_length(p))[:, None]
        else:
            _, (cx, cy), r, phi0, sign, z0, dz, sweep = p
            theta = u / piece_length(p) * sweep
            out[rows] = np.column_stack([cx + r * np.cos(phi0 + sign * theta), cy + r * np.sin(phi0 + sign * theta),
                                         z0 + dz * theta / sweep])
    return out


def post(lines: list[str], chunk_rows: int):
    pipe = Pipeline(lines, M, chunk_rows=chunk_rows)
    chunks = list(pipe.chunks())
    assert max(len(c) for c in chunks) <= chunk_rows
    cat = {n: np.concatenate([getattr(c, n) for c in chunks]) for n in ("t", "s", "position", "counts")}
    return pipe.interpolator, cat


@pytest.mark.parametrize("chunk_rows", [37, 65536])
def test_setpoints_lie_on_the_programmed_path_at_their_s(chunk_rows):
    lines, path = program()
    ip, out = post(lines, chunk_rows)
    s, pos = out["s"], out["position"]
    assert len(s) == ip.periods + 1 and np.all(np.diff(s) >= -1e-12)
    assert abs(s[-1] - sum(piece_length(p) for p in path)) <= 1e-9
    assert np.abs(pos - on_path(path, s)).max() <= 1e-8
    assert np.array_equal(pos[-1], path[-1][2])           # the programmed end point, exactly
    d = np.diff(out["counts"], axis=0)                    # increments sum to the final position's counts
    assert np.array_equal(out["counts"][0] + d.sum(axis=0), np.rint(pos[-1] * np.asarray(M.axes.counts_per_mm)))
    assert len(ip.span_end) > 50 and ip.span_end[-1] == ip.periods


def test_chunk_size_changes_nothing():
    lines, _ = program()
    (a, x), (b, y) = post(lines, 37), post(lines, 65536)
    for name in x:
        assert np.array_equal(x[name], y[name]), name
    assert (a.span_end, a.span_length, a.span_s_end) == (b.span_end, b.span_length, b.span_s_end)
    assert a.max_chord_error_mm == b.max_chord_error_mm > 0


def test_chord_error_of_a_circle_is_the_sagitta_of_the_longest_step():
    r = 5.0
    ip, out = post(["G21 G90 G17", "G0 X0 Y0", f"G2 X0 Y0 I{r} J0 F3000", "M2"], 1000)
    ds = np.diff(out["s"])
    expected = float(np.max(r * (1.0 - np.cos(ds / (2.0 * r)))))
    assert ip.max_chord_error_mm == pytest.approx(expected, rel=1e-6)


def test_pieces_of_blended_corners_are_each_segments_own_points():
    """Pieces evaluates a window's clothoid corners in one table call, its lines at once and the rest
    piece by piece: every row equals the segment's own ``point`` at that arc length on it."""
    from cnc.blend import blend_segments, default_tolerance
    from cnc.blend.clothoid import Clothoid
    from cnc.gcode import iter_items
    from cnc.interpolate import Pieces
    from cnc.spans import Span, iter_spans

    lines = ["G21 G90 G17 G64 P0.05", "G0 X0 Y0", "G1 F3000 X10", "Y10", "X20 Y12", "G3 X30 Y12 I5 J0",
             "G1 X30 Y0", "X40 Y5", "Y20", "X0", "Y0", "M2"]
    warnings: list[str] = []
    items = blend_segments(iter_items(lines, M, file="<t>"), default_tolerance(M), warnings=warnings)
    spans = [sp for sp in iter_spans(items, M, warnings) if isinstance(sp, Span)]
    pieces = Pieces(spans)
    assert any(type(seg) is Clothoid for seg in pieces.segments)
    rng = np.random.default_rng(5)
    g = np.repeat(np.arange(len(spans)), 40)
    s = np.concatenate([np.sort(rng.uniform(0.0, sp.length, 40)) for sp in spans])
    got = pieces.point(g, s)
    for i in range(g.size):
        sp = spans[int(g[i])]
        j = max(int(np.searchsorted(sp.cum[:-1], s[i], side="right")) - 1, 0)
        u = min(max(s[i] - sp.cum[j], 0.0), sp.lens[j]) + sp.s0[j]
        assert np.array_equal(got[i], sp.segments[j].point(np.array([u]))[0]), (i, type(sp.segments[j]))
