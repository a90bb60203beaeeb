"""THE method: integer-period S-curve with zero rounding error and no limit ever exceeded.

This is where rounding is eliminated. Every phase lasts a whole number of periods Ts,
the displacement is exactly S, v and a are continuous, and 0 <= v <= v_max, |a| <= a_max,
|j| <= j_max hold at every instant (relative tolerance 1e-9).

Why a search is cheap. With integer counts fixed, the profile is linear in the unknowns
(the paper's Eq. 12, corrected, in compact form; see docs/design.md): with Da = (2 n1 + n2) Ts, Dd = (2 n7 + n6) Ts,
T4 = n4 Ts,

    vc = (2 S - vs Da - ve Dd) / (Da + 2 T4 + Dd)               (constant displacement, Eqs. 10-11)
    J1 = (vc - vs) / (T1 (T1 + T2)),  J2 = (vc - ve) / (T7 (T7 + T6))   (velocity continuity, Eqs. 7-9)

so vc depends only on the part lengths (Da, Dd, n4). A part of D periods can change the velocity by
at most its *capacity* C(D) = max over n1 of min(j_max n1 (D - n1) Ts^2, a_max (D - n1) Ts), and the
velocity is monotone inside each part, so every limit reduces to an interval for vc:

    max(vs - C(Da), ve - C(Dd), 0) <= vc <= min(vs + C(Da), ve + C(Dd), v_max).

For each candidate (Da, Dd) — windows around the continuous part lengths, swapped, merged with a
short bump/dip, a few hundred pairs evaluated at once with numpy, their capacities computed once per
candidate set and limits — the fewest cruise periods n4 meeting the upper bound
follow in closed form; the feasible pair with the fewest periods wins (tie: longest ramps, least jerk).
A second, wider pass runs when no pair fits or the best is far above the continuous duration. Inside a
part the split n1/n2 is the one with the least jerk that keeps |a| <= a_max. Shape changes fall out
naturally: n2 = 0 / n6 = 0 (no constant-acceleration phase), n4 = 0 (no cruise), J1 < 0 or J2 < 0 (a
part runs the other way, e.g. a dip below vs). The candidate set is mirror-symmetric, so a span and its
time reversal get mirrored answers (the look-ahead's backward pass relies on it).

Cheap, rigorous bounds refuse hopeless spans before the search (shorter than any 2-period motion from
vs; too short to slow to <= ve) or skip a part of it (too short to reach ve > vs even with a dip: no
two-sided profile); a costlier one (between whole numbers of periods) names the reason after a failed
search — tests check them against the search.

When no two-sided profile reaches v_end, a one-sided profile ends at the best reachable
v_end' <= v_end ("pure ACC": ramp then cruise at v_end'; "pure DEC": cruise at vs then ramp to
v_end'), returned in ``Profile.v_end``. The end velocity is never negative and never above the request:
a deceleration to rest that cannot end exactly at 0 raises InfeasibleSpan (Algorithm 1 schedules the last
span as an acceleration from rest and reverses it instead). No solution at all -> InfeasibleSpan.
Units: mm, s, mm/s, mm/s^2, mm/s^3.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .continuous import ramp_distance, ramp_duration, shape_velocities
from .errors import InfeasibleSpan
from .limits import LIMIT_RTOL, Limits
from .profile import Profile

SLACK = 1e-10          # relative slack of the search; the result is verified at LIMIT_RTOL = 1e-9
SNAP = 1e-13           # |v_end' - v_end| <= SNAP * v_max counts as reaching v_end (float noise)
HALF = 4               # a window is floor(D) - HALF + 1 .. floor(D) + HALF periods (2*HALF values)
SMALL = np.arange(2, 6)  # short parts: a small bump or dip absorbs the rounding
LADDER = np.array([2, 3, 4, 6, 8, 11, 16, 22, 32, 45, 64, 90, 128])  # dips/bumps when the continuous
#   profile has (almost) no ramps, e.g. vs = ve = v_max: both parts need a capacity the centres miss


def capacity(d: np.ndarray, lim: Limits, ts: float) -> np.ndarray:
    """Largest |velocity change| (mm/s) a ramp of d periods (n1 up, n2 flat, n1 down) can make within
    j_max and a_max; 0 for d < 2. The optimum n1 is floor/ceil of a_max / (j_max Ts), clipped."""
    n_star = math.floor(lim.a_max / (lim.j_max * ts))
    return _capacity_of(_ramp_splits(np.asarray(d), n_star), lim, ts)


def _ramp_splits(d: np.ndarray, n_star: int) -> tuple[np.ndarray, ...]:
    """(n1, d - n1, d >= 2) with rows n1 = n_star and n_star + 1, each clipped to [1, max(d // 2, 1)]: the
    integer part of ``capacity`` (it depends on the limits through n_star alone)."""
    half = np.maximum(d // 2, 1)
    n1 = np.minimum(np.maximum(np.array([n_star, n_star + 1]), 1).reshape((2,) + (1,) * d.ndim), half)
    return n1, d - n1, d >= 2                        # d - n1 >= 1 where d >= 2: both terms > 0 there


def _capacity_of(splits: tuple[np.ndarray, ...], lim: Limits, ts: float) -> np.ndarray:
    """``capacity`` from its integer part ``_ramp_splits``: the better of the two splits, 0 for d < 2."""
    n1, rest, ramp = splits
    cap = np.minimum(lim.j_max * n1 * rest * ts * ts, lim.a_max * rest * ts)
    return np.where(ramp, np.maximum(cap[0], cap[1]), 0.0)


def _table(n: int, lim: Limits, ts: float) -> np.ndarray:
    """capacity(0 .. n-1) with SLACK (the integer parts shared by all limits with the same n_star)."""
    n_star = math.floor(lim.a_max / (lim.j_max * ts))
    key = (n_star, n)
    splits = _SPLITS.get(key)
    if splits is None:
        if len(_SPLITS) >= 64:
            _SPLITS.clear()
        splits = _SPLITS[key] = _ramp_splits(np.arange(n), n_star)
    return _capacity_of(splits, lim, ts) * (1.0 + SLACK)


_SPLITS: dict = {}


_CAP_CACHE: dict[tuple[float, float, float], list] = {}


def _cap_entry(size: int, lim: Limits, ts: float) -> list:
    """The table length [n] of (a_max, j_max, Ts), grown to at least ``size`` (to max(size, twice the old
    length), at first 2048); at most 65 sets of limits are tracked (all forgotten when more come).

    The off-grid bound reads the capacities up to this length: it follows every request (``_as_pairs``,
    ``_one_sided``, the bound itself), so it is the same however the values are stored."""
    key = (lim.a_max, lim.j_max, ts)
    hit = _CAP_CACHE.get(key)
    if hit is None or hit[0] < size:
        n = max(size, 2 * (hit[0] if hit is not None else 1024))
        if len(_CAP_CACHE) > 64:
            _CAP_CACHE.clear()
        hit = _CAP_CACHE[key] = [n]
    return hit


_CAP_VALUES: dict = {}          # (a_max, j_max, Ts) -> capacities with SLACK, C(0 .. n-1) (read-only array)
_CAP_VALUES_MAX = 1 << 21       # values held at most (16 MiB; all dropped when more are needed)
_cap_held = [0]


def _cap_values(size: int, lim: Limits, ts: float) -> np.ndarray:
    """capacity(0 .. n-1) with SLACK as a read-only array (n >= size: a power of two >= 256), cached per
    (a_max, j_max, Ts). Non-decreasing in d (more periods never change the velocity less): the off-grid
    bound's bisection relies on it, so it is checked once per array. The values are capacity's
    elementwise, whatever the array's length."""
    key = (lim.a_max, lim.j_max, ts)
    hit = _CAP_VALUES.get(key)
    if hit is None or hit.size < size:
        n = 256
        while n < size:
            n *= 2
        if _cap_held[0] + n > _CAP_VALUES_MAX:
            _CAP_VALUES.clear()
            _cap_held[0] = 0
        old = _CAP_VALUES.pop(key, None)
        _cap_held[0] += n - (0 if old is None else old.size)
        hit = _table(n, lim, ts)
        if (hit[1:] < hit[:-1]).any():
            raise AssertionError(f"ramp capacity not monotone for {lim}, Ts={ts}")
        hit.flags.writeable = False
        _CAP_VALUES[key] = hit
    return hit


def capacity_table(size: int, lim: Limits, ts: float) -> list[float]:
    """capacity(0 .. size-1) with SLACK as a list of floats (the search reads single entries);
    ``_cap_entry`` records the request."""
    _cap_entry(size, lim, ts)
    return _cap_values(size, lim, ts)[:size].tolist()


def split(d: int, dv: float, lim: Limits, ts: float) -> int:
    """n1 of a d-period ramp changing the velocity by dv with the least jerk and |a| <= a_max.

    |a| = |dv| / ((d - n1) Ts) rises and |j| = |dv| / (n1 (d - n1) Ts^2) falls with n1 <= d/2: take the
    largest n1 meeting the acceleration bound (checked exactly for floor-1 .. floor+1, slack 2*SLACK)."""
    if d == 0:
        return 0
    dv, half, tol = abs(dv), d // 2, 1.0 + 2.0 * SLACK
    guess = math.floor(d - dv / (lim.a_max * ts))
    best = None
    for n1 in range(max(1, guess - 1), min(half, guess + 1) + 1):
        if dv <= lim.a_max * (d - n1) * ts * tol and dv <= lim.j_max * n1 * (d - n1) * ts * ts * tol:
            best = n1
    if best is None:                                   # acceleration bound slack: least jerk within it
        best = max(1, min(half, guess))
    return best


def _block_offsets():
    """Fixed (Da, Dd) offsets and block index of the four candidate blocks (see _pairs)."""
    w, m = np.arange(2 * HALF), np.arange(SMALL.size)
    grid = lambda x, y: (np.repeat(x, y.size), np.tile(y, x.size))
    blocks = [grid(w, w), grid(w, w), grid(w, m), grid(m, w)]
    index = np.concatenate([np.full(b[0].size, k) for k, b in enumerate(blocks)])
    return np.concatenate([b[0] for b in blocks]), np.concatenate([b[1] for b in blocks]), index


_OFF_A, _OFF_D, _BLOCK = _block_offsets()
_LADDER_A, _LADDER_D = (x.ravel() for x in np.meshgrid(LADDER, LADDER, indexing="ij"))


def _layout(k: int, ladder: bool) -> tuple[np.ndarray, np.ndarray]:
    """(offsets, positions), both (2, n) int, of the candidates of k centres (and the ladder): row 0 is Da,
    row 1 Dd, and the part lengths are offsets + values[positions] with values = (a, d, m, s) of each
    centre in turn, then 0 (``_part_grid``). Centre c's blocks start their Da at (a, d, m, s) and their Dd
    at (d, a, s, m); the ladder's lengths are its offsets alone."""
    key = (k, ladder)
    hit = _LAYOUTS.get(key)
    if hit is None:
        off_a, off_d, pos_a, pos_d = [], [], [], []
        for c in range(k):
            off_a.append(_OFF_A)
            off_d.append(_OFF_D)
            pos_a.append(4 * c + np.array([0, 1, 2, 3])[_BLOCK])
            pos_d.append(4 * c + np.array([1, 0, 3, 2])[_BLOCK])
        if ladder:
            off_a.append(_LADDER_A)
            off_d.append(_LADDER_D)
            pos_a.append(np.full(_LADDER_A.size, 4 * k))
            pos_d.append(np.full(_LADDER_D.size, 4 * k))
        hit = np.stack([np.concatenate(off_a), np.concatenate(off_d)]), \
            np.stack([np.concatenate(pos_a), np.concatenate(pos_d)])
        for a in hit:
            a.flags.writeable = False
        _LAYOUTS[key] = hit
    return hit


_LAYOUTS: dict = {}


class Pairs(NamedTuple):
    """Candidate part lengths (Da, Dd) in periods with what the search computes from them alone, for one
    set of limits and Ts: ints to index the capacity table, the same values as floats for the arithmetic
    (int -> float is exact here), and the capacities of both parts (computed once, not in every call)."""

    da: np.ndarray          # int
    dd: np.ndarray          # int
    fa: np.ndarray          # float, == da
    fd: np.ndarray          # float, == dd
    base: np.ndarray        # float, Da + Dd
    c1: np.ndarray          # mm/s, capacity C(Da)
    c2: np.ndarray          # mm/s, capacity C(Dd)
    tie: np.ndarray         # (1 - 1e-7) (Da + Dd): the key's tie term (long ramps first)
    c2d: np.ndarray         # C(Dd) Dd
    dm: np.ndarray          # Dd + Da + Dd


def _candidates(parts: np.ndarray) -> tuple:
    """(parts, da, dd, fa, fd, base, tie, dm, size) of the (2, n) part lengths (rows Da, Dd): what depends
    on the part lengths alone (``Pairs``' fields, the parts themselves first; size = 1 + the longest part)."""
    f = parts.astype(float)
    fa, fd = f[0], f[1]
    base = fa + fd
    return parts, parts[0], parts[1], fa, fd, base, (1.0 - 1e-7) * base, fd + base, 1 + int(parts.max())


def _as_pairs(parts: np.ndarray, lim: Limits, ts: float,
              candidates: tuple | None = None) -> Pairs:
    """``Pairs`` of the (2, n) part lengths (rows Da, Dd; ``candidates``: their ``_candidates``, if made)."""
    parts, da, dd, fa, fd, base, tie, dm, size = candidates or _candidates(parts)
    _cap_entry(size, lim, ts)                    # the capacity table's length follows every request
    cap = _cap_values(size, lim, ts)[parts]
    c1, c2 = cap[0], cap[1]
    c2d = c2 * fd
    out = Pairs(da, dd, fa, fd, base, c1, c2, tie, c2d, dm)
    cap.flags.writeable = c2d.flags.writeable = False
    return out


def _ladder_pairs(lim: Limits, ts: float) -> Pairs:
    """LADDER x LADDER as Pairs for these limits and Ts (cached)."""
    key = ("ladder", lim.a_max, lim.j_max, ts)
    hit = _PAIR_CACHE.get(key)
    if hit is None:
        hit = _PAIR_CACHE[key] = _as_pairs(np.stack([_LADDER_A, _LADDER_D]), lim, ts)
    return hit


def _start(center: float) -> int:
    """First part length (periods, >= 2) of the 2*HALF-wide window around `center` periods."""
    return max(2, int(center) - HALF + 1)


def _pairs(centers, lim: Limits, ts: float, ladder: bool = True) -> Pairs:
    """Candidate (Da, Dd) pairs (whole periods) for each continuous centre (da, dd):
    both parts near the continuous ones, the parts swapped (the velocity change made by the other part),
    and one part merged (the whole change in one part, plus a short bump or dip of SMALL periods).
    The set of one centre is mirror-symmetric, so with the centres of the span and of its reversal
    schedule(S, a, b) and schedule(S, b, a) search mirrored candidates (time-reversal symmetry).
    ``ladder`` adds LADDER x LADDER (dips/bumps the centres miss, e.g. vs = ve = v_max). Cached by the
    part starts, ``ladder``, a_max, j_max and Ts (everything the arrays depend on)."""
    starts = tuple([(_start(da_c), _start(dd_c), _start(da_c + dd_c)) for da_c, dd_c in centers])
    key = (starts, ladder, lim.a_max, lim.j_max, ts)
    hit = _PAIR_CACHE.get(key)
    if hit is None:
        if len(_PAIR_CACHE) >= _CACHE_SIZE:
            _PAIR_CACHE.clear()
        hit = _PAIR_CACHE[key] = _build_pairs(starts, ladder, lim, ts)
    return hit


_CACHE_SIZE = 4096


_PAIR_CACHE: dict = {}      # candidate arrays by part starts (pure integers; never written to by callers)


_CANDIDATES: dict = {}      # ``_candidates`` by part starts and ladder (integers only, any limits)


def _build_pairs(starts, ladder: bool, lim: Limits, ts: float) -> Pairs:
    key = (starts, ladder)
    cand = _CANDIDATES.get(key)
    if cand is None:
        if len(_CANDIDATES) >= _CACHE_SIZE:
            _CANDIDATES.clear()
        cand = _CANDIDATES[key] = _candidates(_part_grid(starts, ladder))
        for a in cand[:-1]:
            a.flags.writeable = False
    return _as_pairs(cand[0], lim, ts, cand)


def _part_grid(starts, ladder: bool) -> np.ndarray:
    """The (Da, Dd) candidates of ``_pairs`` for these part starts, in their order: (2, n) int."""
    offsets, positions = _layout(len(starts), ladder)
    s = int(SMALL[0])
    return offsets + np.array([x for a, d, m in starts for x in (a, d, m, s)] + [0])[positions]


def _wide_pairs(centers, total: float, lim: Limits, ts: float) -> Pairs:
    """Second-pass pairs for spans whose first-pass optimum is far above the continuous duration: one
    part of total-8 .. total+16 periods (it makes nearly the whole velocity change) against a short or
    window-sized other part (LADDER, 2..9, the part windows), both orders, plus LADDER x LADDER."""
    short = set(LADDER.tolist()) | set(range(2, 10))
    for da_c, dd_c in centers:
        short |= set(range(_start(da_c), _start(da_c) + 2 * HALF))
        short |= set(range(_start(dd_c), _start(dd_c) + 2 * HALF))
    short = np.array(sorted(short))
    big = np.arange(max(2, int(total) - 8), int(total) + 17)
    a = np.concatenate([np.repeat(big, short.size), np.tile(short, big.size), _LADDER_A])
    d = np.concatenate([np.tile(short, big.size), np.repeat(big, short.size), _LADDER_D])
    return _as_pairs(np.stack([a, d]), lim, ts)


def _two_sided(S, vs, ve, lim, ts, pairs):
    """Best (Da, Dd, n4, vc) reaching ve exactly (fewest periods; tie: longest ramps, least jerk), or None.

    Per pair, in period units: vc = (2S/Ts - vs Da - ve Dd) / (Da + Dd + 2 n4)   (compact form of Eq. 12),
    with the fewest n4 >= 0 that keep vc <= hi: n4 = ceil((q / hi - base) / 2) (float noise at the bound can
    leave vc a hair above hi: such a pair is rejected). Every array is computed in place (the candidate
    sets are small: the cost is the number of numpy calls, not their size)."""
    DA, DD, FA, FD, base, c1, c2, tie = pairs[:8]
    lo = np.subtract(vs, c1)
    np.maximum(lo, np.subtract(ve, c2), out=lo)
    lo -= SLACK * lim.v_max
    np.maximum(lo, 0.0, out=lo)
    hi = np.add(vs, c1)
    np.minimum(hi, np.add(ve, c2), out=hi)
    np.minimum(hi, lim.v_max * (1 + SLACK), out=hi)
    q = np.multiply(vs, FA)
    q += np.multiply(ve, FD)
    np.subtract(2.0 * S / ts, q, out=q)
    n4 = np.divide(q, hi)
    n4 -= base
    n4 *= 0.5
    n4 -= 1e-9
    np.ceil(n4, out=n4)
    np.maximum(n4, 0.0, out=n4)
    vc = np.add(n4, n4)
    np.add(base, vc, out=vc)
    np.divide(q, vc, out=vc)
    ok = np.greater_equal(vc, lo)
    ok &= np.less_equal(vc, hi)
    key = np.add(n4, tie)
    key[~ok] = np.inf                                            # periods, tie: long ramps
    i = int(key.argmin())
    if key[i] == np.inf:
        return None
    return int(DA[i]), int(DD[i]), int(n4[i]), float(vc[i])


def _free_end(S, vs, ve, lim, ts, pairs):
    """Both parts, no cruise, end velocity w <= ve free: best (w, Da, Dd, 0, vc) or None.

    For fixed counts, 2S/Ts = vs Da + vc M + w Dd (M = Da + Dd) is linear: w falls as vc rises, so the
    largest w takes the smallest vc in the interval allowed by every limit (closed form). A cruise would
    only lower w (a span too short to reach ve gains nothing from cruising). ``pairs``: ``_pairs`` of
    the centres without the ladder (the search's)."""
    DA, DD, FA, FD, m, c1, c2, _, c2d, dm = pairs
    q = np.multiply(vs, FA)
    np.subtract(2.0 * S / ts, q, out=q)
    lo = np.subtract(vs, c1)
    np.maximum(lo, 0.0, out=lo)
    x = np.subtract(q, c2d)
    x /= dm
    y = np.multiply(ve, FD)
    np.subtract(q, y, out=y)
    y /= m
    np.maximum(x, y, out=x)
    np.maximum(lo, x, out=lo)
    hi = np.add(vs, c1)
    np.minimum(hi, lim.v_max * (1 + SLACK), out=hi)
    np.add(q, c2d, out=x)
    x /= dm
    np.minimum(hi, x, out=hi)
    lm = np.multiply(lo, m)
    w = np.subtract(q, lm)
    w /= FD
    hi *= 1 + SLACK
    ok = np.less_equal(lo, hi)
    ok &= np.less_equal(lm, q)
    np.multiply(1e-12 * lim.v_max, m, out=x)
    key = np.subtract(w, x, out=x)
    key[~ok] = -np.inf
    i = int(key.argmax())
    if key[i] == -np.inf:
        return None
    return float(min(w[i], ve)), int(DA[i]), int(DD[i]), 0, float(lo[i])


def one_sided_lengths(sums) -> list[int]:
    """Ramp lengths of a one-sided profile: SMALL (2..5) and a 2*HALF window around each continuous ramp
    length (periods)."""
    out = []
    for c in sums:
        out += [2, 3, 4, 5] + list(range(_start(c), _start(c) + 2 * HALF))
    return out


def _one_sided(S, vs, ve, lim, ts, sums):
    """Best pure-ACC or pure-DEC profile with v_end' <= ve: (v_end', D, n4, is_acc) or None.

    ACC: ramp vs -> v_end' over D periods, then n4 periods of cruise at v_end'. DEC: n4 periods of cruise at
    vs, then a ramp to v_end'. Both are one ramp and one cruise (compact form of Eq. 12):
    2S/Ts = vs a + v_end' b with (a, b) = (D, D + 2 n4) for ACC and (D + 2 n4, D) for DEC, so v_end' falls
    as n4 grows and the fewest n4 with v_end' <= hi is n4 >= (2S/Ts - (vs + hi) D) / (2 x), x = hi (ACC) or
    vs (DEC). Ramp lengths: ``one_sided_lengths(sums)``, all ACC first, then all DEC; the best v_end' wins
    (tie: fewer periods; exact tie: the first). A length is skipped when its bound v_end' <= (2S/Ts - vs D)
    / D (n4 >= 0) cannot beat the best so far."""
    lengths = list(dict.fromkeys(one_sided_lengths(sums)))     # a repeated length never wins (strict >)
    vmax = lim.v_max
    size = 1 + max(lengths)
    cap = capacity_table(size, lim, ts)
    hi_v = ve + SNAP * vmax
    kinds = (True, False)
    if vs * ts * 1e12 <= S:                  # no DEC: it needs vs > 0, a cruise at vs < 1e12 periods
        if vs <= 0.0 and ve <= 0.0:
            return None
        kinds = (True,)
    hi_acc = min(vmax * (1 + SLACK), hi_v)
    lo_dec = -SNAP * vmax
    q = 2.0 * S / ts
    slack = SLACK * vmax
    best_key, best = -math.inf, None
    for acc in kinds:
        for d in lengths:
            c = cap[d]
            hi = vs + c
            top = hi_acc if acc else hi_v
            if top < hi:
                hi = top
            if hi <= best_key or (q - vs * d) / d <= best_key:
                continue
            n4 = math.ceil((q - (vs + hi) * d) / (2.0 * (hi if acc else vs)) - 1e-9)
            if n4 < 0:
                n4 = 0
            n2 = n4 + n4
            w = (q - vs * d) / (d + n2) if acc else (q - vs * (d + n2)) / d
            lo = (vs - c) - slack
            floor = 0.0 if acc else lo_dec
            if lo < floor:
                lo = floor
            if lo <= w <= hi:
                key = w - 1e-12 * vmax * (d + n4)
                if key > best_key:
                    best_key, best = key, (w, d, n4, acc)
    return best


def min_distance(vs: float, t: float, lim: Limits) -> float:
    """Least distance (mm) any jerk-limited motion starting at vs with a = 0 covers in t seconds:
    v(t) >= max(0, vs - j_max t^2 / 2), integrated. Every profile but a pure cruise lasts >= 2 periods,
    so S below min_distance(vs, 2 Ts) has no integer-period solution (quick rejection)."""
    t0 = math.sqrt(2.0 * vs / lim.j_max)
    t = min(t, t0)
    return vs * t - lim.j_max * t ** 3 / 6.0


def _ramp_distance_down(vs: float, u: float, lim: Limits) -> float:
    """Continuous ramp distance (mm) from vs down to u <= vs (mm/s): (vs + u)/2 * duration."""
    d = vs - u
    knee = lim.a_max * lim.a_max / lim.j_max
    dur = 2.0 * math.sqrt(max(d, 0.0) / lim.j_max) if d < knee else d / lim.a_max + lim.a_max / lim.j_max
    return 0.5 * (vs + u) * dur


_GRID_CACHE: dict = {}


def _off_the_grid(S: float, vs: float, lim: Limits, ts: float) -> bool:
    """``_off_grid_check`` memoized: a pure function of (S, vs, limits, Ts), which the look-ahead asks for
    repeatedly (a span's reach and its schedules from the same start velocity)."""
    key = (S, vs, lim, ts)
    hit = _GRID_CACHE.get(key)
    if hit is None:
        if len(_GRID_CACHE) >= _CACHE_SIZE:
            _GRID_CACHE.clear()
        hit = _GRID_CACHE[key] = _off_grid_check(S, vs, lim, ts)
    return hit


def _off_grid_check(S: float, vs: float, lim: Limits, ts: float) -> bool:
    """True when no profile of any period count N >= 2 can cover S (a rigorous quick rejection).

    With both parts inside N periods, |v - vs| <= 2 C(N) everywhere (C the ramp capacity), so the lowest
    velocity u >= u_N = max(0, vs - 2C(N)) and S <= N Ts min(v_max, vs + 2C(N)), S >= N Ts u. Reaching u costs
    at least the continuous ramp distance vs -> u (also when reached through two ramps), which is unimodal
    in u, so over u in [u_N, min(vs, S / (N Ts))] its minimum sits at an end. For N >= N0 (2 C(N0) >= vs) the
    same holds with u in [0, S / (N0 Ts)]. N Ts min(v_max, vs + 2C(N)) grows with N, so the N too short to
    cover S are skipped by bisection; the first N that may work ends the check."""
    slack = S * (1 + 1e-12)
    if vs <= 0.0 or ramp_distance(vs, 0.0, lim) <= slack:
        return False                                   # long enough to stop: some large N may work
    length = _cap_entry(4096, lim, ts)[0]           # the capacities read: C(0 .. length - 1)
    half_vs, arr = 0.5 * vs, _cap_values(1, lim, ts)
    while arr.size < length and arr[-1] < half_vs:     # too short to hold n0 (C is non-decreasing)
        arr = _cap_values(2 * arr.size, lim, ts)
    n0 = int(arr[:length].searchsorted(half_vs))      # bisect_left: the first n with C(n) >= vs / 2
    cap = arr[:n0 + 1].tolist()
    if n0 >= length or ramp_distance(vs, min(vs, S / (n0 * ts)), lim) <= slack:
        return False                                   # some N >= n0 may work
    lo, hi = 2, n0 + 1                    # the first n in [2, n0] with S <= n Ts min(...) (or n0 + 1)
    while lo < hi:
        mid = (lo + hi) // 2
        if S > mid * ts * min(lim.v_max, vs + 2.0 * cap[mid]) * (1 + 1e-12):
            lo = mid + 1
        else:
            hi = mid
    for n in range(lo, n0 + 1):
        c2 = 2.0 * cap[n]
        u_lo = vs - c2
        if u_lo < 0.0:
            u_lo = 0.0
        if n * ts * u_lo > slack or S > n * ts * min(lim.v_max, vs + c2) * (1 + 1e-12):
            continue
        u_hi = min(vs, S / (n * ts))
        if min(_ramp_distance_down(vs, u_lo, lim), _ramp_distance_down(vs, u_hi, lim)) <= slack:
            return False
    return True


def _unreachable(S: float, vs: float, ve: float, lim: Limits) -> bool:
    """True when no jerk-limited motion from vs can end at ve > vs (a = 0 at both ends) within S mm.

    Let u <= vs be the motion's lowest velocity. Counted back from the end, v can fall below ve at most as
    fast as the minimum-time ramp does, and v >= u, so the motion after u covers at least
    ramp_distance(u, ve); that distance is unimodal in u (rising, then falling), so over [0, vs] its least
    value is at an end. Then the two-sided search cannot succeed (a dip below vs included)."""
    if ve <= vs:
        return False
    return S < min(ramp_distance(0.0, ve, lim), ramp_distance(vs, ve, lim)) * (1.0 - 1e-9)


def _part_lengths(S: float, vs: float, ve: float, lim: Limits, ts: float):
    """(shape, (Da, Dd), total) of the continuous profile in periods (real numbers)."""
    shape, vp, v_end, t4 = shape_velocities(S, vs, ve, lim)
    da, dd = ramp_duration(vp - vs, lim) / ts, ramp_duration(vp - v_end, lim) / ts
    return shape, (da, dd), da + dd + t4 / ts


def _counts(da: int, n1: int, n4: int, dd: int, n7: int) -> tuple[int, ...]:
    return (n1, da - 2 * n1, n1, n4, n7, dd - 2 * n7, n7)


def _jerk(dv: float, n1: int, d: int, ts: float) -> float:
    return dv / (n1 * ts * (d - n1) * ts) if n1 else 0.0       # J = dv / (T1 (T1 + T2)), Eqs. 7-8


def _cruise_only(S: float, v: float, ts: float) -> int | None:
    """n4 when S is an exact whole number of periods at constant v (no ramps needed)."""
    if v * ts * 1e12 <= S:
        return None
    n4 = round(S / (v * ts))
    return n4 if n4 > 0 and abs(n4 * v * ts - S) <= 1e-15 * S else None


def schedule_exact(S: float, vs: float, ve: float, lim: Limits, ts: float) -> Profile:
    """Integer-period profile for one span (inputs already validated); raises InfeasibleSpan.

    Rigorous quick rejections first (a span shorter than any 2-period motion from vs, or too short to slow
    to <= ve), then the candidate search; when it fails, the off-grid bound (no period count at all
    fits) names the reason."""
    build = _builder(S, vs, ve, lim, ts)
    if S == 0.0:
        if vs == 0.0 and ve == 0.0:
            return build((0,) * 7, 0.0, 0.0, 0.0, 0.0)
        raise InfeasibleSpan(f"zero-length span with non-zero velocity (v_start={vs}, v_end={ve} mm/s)")
    cruise = _cruise_only(S, vs, ts) if vs == ve else None
    if cruise is not None and cruise <= 2:
        return build((0, 0, 0, cruise, 0, 0, 0), 0.0, 0.0, vs, ve)
    if S < min_distance(vs, 2 * ts, lim) * (1 - 1e-12):
        raise InfeasibleSpan(f"S={S!r} mm is shorter than 2 periods can cover starting at {vs!r} mm/s")
    if ve < vs and S < min(ramp_distance(vs, 0.0, lim), ramp_distance(vs, ve, lim)) * (1 - 1e-12):
        raise InfeasibleSpan(f"S={S!r} mm is too short to slow from {vs!r} to <= {ve!r} mm/s")
    try:
        return search(S, vs, ve, lim, ts, cruise)
    except InfeasibleSpan:
        # the rigorous off-grid bound (~40 us) only names the reason: the search has already failed
        if _off_the_grid(S, vs, lim, ts):
            raise InfeasibleSpan(f"S={S!r} mm at about {vs!r} mm/s falls between whole numbers of "
                                 "periods") from None
        raise


def _builder(S, vs, ve, lim, ts):
    def build(counts, j1, j2, vc, v_end):
        prof = Profile.on_grid(counts, j1, j2, vs, vc, v_end, S, ts, lim, "exact", S, ve)
        _verify(prof)
        return prof
    return build


ROUNDOFF_EXCESS = 1e-6   # relative excess of a limit that float round-off of a boundary candidate explains


def search(S: float, vs: float, ve: float, lim: Limits, ts: float, cruise: int | None = None) -> Profile:
    """The candidate search alone (no quick rejection): two-sided first, then the best reduced v_end.

    ``cruise``: periods of an exact pure cruise at vs == ve, if one exists. Raises InfeasibleSpan."""
    build = _builder(S, vs, ve, lim, ts)
    shape, centers, total = _part_lengths(S, vs, ve, lim, ts)
    centers = [centers]
    if shape in ("accel", "decel"):                # else the reversed span is the mirror image
        centers.append(_part_lengths(S, ve, vs, lim, ts)[1][::-1])
        if abs(centers[1][0] - centers[0][0]) + abs(centers[1][1] - centers[0][1]) < 0.5:
            centers.pop()
    pairs = _pairs(centers, lim, ts, ladder=False)
    best = None if _unreachable(S, vs, ve, lim) else _two_sided(S, vs, ve, lim, ts, pairs)
    if shape in ("cruise", "peak"):
        if best is None:                                   # dips the centres miss (vs ~ ve ~ v_max)
            best = _two_sided(S, vs, ve, lim, ts, _ladder_pairs(lim, ts))
        elif sum(best[:3]) > 1.02 * total + 3:             # far above the continuous duration: look wider
            wide = _two_sided(S, vs, ve, lim, ts, _wide_pairs(centers, total, lim, ts))
            if wide is not None and sum(wide[:3]) < sum(best[:3]):
                best = wide
    if cruise is not None and (best is None or cruise <= best[0] + best[1] + best[2]):
        return build((0, 0, 0, cruise, 0, 0, 0), 0.0, 0.0, vs, ve)   # S is whole periods at vs
    if best is not None:
        da, dd, n4, vc = best
        n1, n7 = split(da, vc - vs, lim, ts), split(dd, vc - ve, lim, ts)
        return build(_counts(da, n1, n4, dd, n7), _jerk(vc - vs, n1, da, ts),
                     _jerk(vc - ve, n7, dd, ts), vc, ve)
    # v_end cannot be reached exactly: the best reachable v_end' <= v_end (never negative)
    options = []
    one = _one_sided(S, vs, ve, lim, ts, sorted({a + d for a, d in centers}))
    if one is not None:
        w, d, n4, is_acc = one
        options.append((w, -(d + n4), (d, n4, 0, w) if is_acc else (0, n4, d, vs)))
    reached = any(o[0] >= ve - SNAP * lim.v_max for o in options)     # nothing can beat v_end itself
    if not reached and (free := _free_end(S, vs, ve, lim, ts, pairs)) is not None:
        w, da, dd, n4, vc = free
        options.append((w, -(da + dd + n4), (da, n4, dd, vc)))
    if options:
        w, _, (da, n4, dd, vc) = max(options, key=lambda o: (o[0], o[1]))
        w = ve if abs(w - ve) <= SNAP * lim.v_max else min(w, ve)
        w = max(w, 0.0)                              # only float noise (<= SNAP * v_max) is clipped
        if dd == 0:
            vc = w                                   # pure ACC: the cruise velocity is the end velocity
        n1, n7 = split(da, vc - vs, lim, ts), split(dd, vc - w, lim, ts)
        return build(_counts(da, n1, n4, dd, n7), _jerk(vc - vs, n1, da, ts), _jerk(vc - w, n7, dd, ts),
                     vc, w)
    raise InfeasibleSpan(
        f"no integer-period profile for S={S!r} mm from {vs!r} to <= {ve!r} mm/s at Ts={ts!r} s")


def _verify(prof: Profile) -> None:
    """Analytic limit check (velocity is monotone inside each ramp): a failure here is a bug."""
    lim, (j1, j2), c = prof.limits, prof.jerks, prof.counts
    tol = 1.0 + LIMIT_RTOL
    ok = (abs(j1) <= lim.j_max * tol and abs(j2) <= lim.j_max * tol
          and abs(j1) * c[0] * prof.period <= lim.a_max * tol
          and abs(j2) * c[6] * prof.period <= lim.a_max * tol
          and max(prof.v_start, prof.v_peak, prof.v_end) <= lim.v_max * tol
          and min(prof.v_peak, prof.v_end) >= -LIMIT_RTOL * lim.v_max)
    if not ok:
        # a candidate on a limit (its jerk or acceleration exactly at the bound) can land a few 1e-9 over it
        # after the float divisions that give its jerks: no profile, like any span with no admissible one
        # (the look-ahead repairs it); a larger excess is a bug
        excess = max(abs(j1) / lim.j_max, abs(j2) / lim.j_max, abs(j1) * c[0] * prof.period / lim.a_max,
                     abs(j2) * c[6] * prof.period / lim.a_max,
                     max(prof.v_start, prof.v_peak, prof.v_end) / lim.v_max) - 1.0
        if excess <= ROUNDOFF_EXCESS and min(prof.v_peak, prof.v_end) >= -LIMIT_RTOL * lim.v_max:
            raise InfeasibleSpan(f"S={prof.length!r} mm from {prof.v_start!r} mm/s: the only integer-period "
                                 f"profile found is {excess:.1e} over a limit by float round-off")
        raise AssertionError(f"exact scheduler produced a profile outside the limits: {prof}")
