"""report.json: the posted program's figures, computed on the setpoint stream chunk by chunk.

Tangential figures come from finite differences of the planned path length s (mm) at t_k = k Ts:

    v_k = (s[k+1] - s[k]) / Ts,   a_k = (v[k+1] - v[k]) / Ts,   j_k = (a[k+1] - a[k]) / Ts

and the per-axis figures from the same differences of ``position``. The differences run across chunk
boundaries (the last three rows of a chunk are kept). For ``exact`` they never exceed the continuous limits:
s is a C^2 piecewise cubic with |s'''| <= J_max, and a k-th difference of exact samples is the average of
s^(k) against a B-spline kernel of unit mass, so |j_k| <= J_max, |a_k| <= A_max, v_k <= V_max, up to
the float64 round-off of the differences themselves (``fd_noise``: 8 ulp(s)/Ts^3 for the jerk, e.g.
0.12 mm/s^3 at s = 1e5 mm, 1e-3 mm/s^3 at s = 1000 mm); ``limits_held`` allows exactly that.
Units: mm, s, mm/s, mm/s^2, mm/s^3.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cnc.audit import AuditResult, LimitAudit
from cnc.config import UVW_NAMES
from cnc.setpoints import SetpointChunk

#: Keys of report.json and their units (README).
KEYS = {
    "program": "path of the G-code program",
    "method": "scheduler method",
    "period_s": "s",
    "axes": "axis names, column order",
    "counts_per_mm": "counts/mm per linear axis (X, Y, Z, then the posted U, V, W)",
    "periods": "N, number of interpolation periods",
    "cycle_time_s": "s, N * period",
    "path_length_mm": "mm, sum of span lengths",
    "spans": "number of spans",
    "holds": "dwells and stops (rest points between spans)",
    "corners": "blended: corners replaced by a curvature-continuous transition within the G64 tolerance; "
               "stopped: line corners stopped at because a stop is faster than the transition the tolerance "
               "allows; not_blended: corners the motion stops at (G61/G61.1, G64 P0, too short to blend, at "
               "an arc or NURBS); arcs_absorbed: corner-rounding arcs taken whole into a transition; "
               "polylines_fitted: runs of CAM polyline followed as the curve they approximate",
    "synchronized_moves": "G33/G33.1/G76 moves following the simulated spindle (feed K*S, at rest at both ends)",
    "rounding_error_mm": "mm, max |s[span_end] - cumulative span length| incl. the program end",
    "max_feedrate_mm_s": "mm/s, max of (s[k+1]-s[k])/Ts",
    "min_feedrate_mm_s": "mm/s, min of the same (negative: the path runs backwards)",
    "max_acceleration_mm_s2": "mm/s^2, max |2nd difference of s| / Ts^2",
    "max_jerk_mm_s3": "mm/s^3, max |3rd difference of s| / Ts^3",
    "axis_max_velocity_mm_s": "mm/s per linear axis (X, Y, Z and the posted U, V, W), from position",
    "axis_max_acceleration_mm_s2": "mm/s^2 per axis, from position",
    "axis_max_jerk_mm_s3": "mm/s^3 per axis, from position",
    "max_chord_error_mm": "mm, max distance of the path at mid arc length from the chord between setpoints",
    "limits": "limits used (mm/s, mm/s^2, mm/s^3, mm)",
    "limits_held": "true if the path and every axis limit hold at every period and the contour deviation is "
                   "within its tolerance (cnc.audit: relative 1e-9 + the differences' float round-off), and "
                   "the chord error is within its tolerance",
    "axis_periods_over": "per axis: periods over its velocity, acceleration, jerk limit",
    "path_periods_over": "periods over the path feed, tangential acceleration, jerk limit",
    "worst_limit_ratio": "largest figure / limit over the axes and the path",
    "contour_deviation_mm": "mm, largest distance of a setpoint from the programmed path",
    "fd_noise": "float64 round-off bound of the finite differences of s (mm/s, mm/s^2, mm/s^3)",
    "final_position_mm": "mm per axis (deg for a rotary axis)",
    "counts_per_deg": "rotary axes only: encoder counts per degree, per rotary axis",
    "rotary_max_velocity_deg_s": "rotary axes only: max |axis velocity| per rotary axis, deg/s",
    "rotary_max_acceleration_deg_s2": "rotary axes only: max |axis acceleration|, deg/s^2",
    "rotary_max_jerk_deg_s3": "rotary axes only: max |axis jerk|, deg/s^3",
    "final_counts": "counts per axis",
    "elapsed_s": "s, wall time of the post",
    "real_time_factor": "cycle_time_s / elapsed_s",
    "setpoints_per_s": "rows per second of wall time",
    "warnings": "messages (clamped feeds, parser warnings)",
    "repairs": "look-ahead repairs (merges, backtracks, curvature splits)",
}


class StreamStats:
    """Running figures of the setpoint stream: the audit's finite differences (``cnc.audit.LimitAudit``:
    tangential from s, per axis from ``position``, with the rest state before the first and after the last
    row) and the last row. ``axis_limits`` (3, A) and ``path_limits`` (3,) default to no limit."""

    def __init__(self, period: float, n_axes: int, axis_limits: np.ndarray | None = None,
                 path_limits: np.ndarray | None = None) -> None:
        self.period = period
        self.audit = LimitAudit(period, np.full((3, n_axes), np.inf) if axis_limits is None else axis_limits,
                                np.full(3, np.inf) if path_limits is None else path_limits)
        self.last_s = 0.0
        self.last_position = None
        self.last_counts = None

    def update(self, chunk: SetpointChunk) -> None:
        self.audit.update(chunk.s, chunk.position)
        self.last_s = float(chunk.s[-1])
        self.last_position = chunk.position[-1].copy()
        self.last_counts = chunk.counts[-1].copy()

    def result(self, axes: tuple[str, ...], contour_deviation_mm: float = 0.0,
               contour_tolerance_mm: float = float("inf")) -> AuditResult:
        return self.audit.result(axes, contour_deviation_mm, contour_tolerance_mm)

    @property
    def rows(self) -> int:
        return self.audit.rows

    def _fig(self, q: int, axis: bool):
        self.audit.finish()
        return self.audit.axis_max[q].copy() if axis else float(self.audit.path_max[q])

    v_max = property(lambda self: self._fig(0, False), doc="max path feedrate, mm/s")
    a_max = property(lambda self: self._fig(1, False), doc="max |path acceleration|, mm/s^2")
    j_max = property(lambda self: self._fig(2, False), doc="max |path jerk|, mm/s^3")
    axis_v = property(lambda self: self._fig(0, True), doc="(A,) max |axis velocity|, mm/s")
    axis_a = property(lambda self: self._fig(1, True), doc="(A,) max |axis acceleration|, mm/s^2")
    axis_j = property(lambda self: self._fig(2, True), doc="(A,) max |axis jerk|, mm/s^3")

    @property
    def v_min(self) -> float:
        self.audit.finish()
        return float(self.audit.path_min_v)


@dataclass
class Report:
    """The figures of one post (``data`` is what report.json holds) and where the files went."""

    data: dict[str, Any]
    outdir: Path | None = None
    files: list[str] = field(default_factory=list)

    def __getitem__(self, key: str) -> Any:
        return self.data[key]

    def write(self, path: Path) -> None:
        path.write_text(json.dumps(self.data, indent=2) + "\n")

    def summary(self) -> str:
        """One screen of the main figures, with units."""
        d = self.data
        lim = d["limits"]
        ax = d["axes"]
        fmt = lambda xs, names=ax: " ".join(f"{a}={x:.4f}" for a, x in zip(names, xs))
        lines = [
            f"program        {d['program']}",
            f"method         {d['method']}   period {d['period_s'] * 1e3:g} ms",
            f"path           {d['path_length_mm']:.4f} mm in {d['spans']} spans, {d['holds']} holds",
            *([f"synchronized   {d['synchronized_moves']} moves at K*S (simulated spindle)"]
              if d.get("synchronized_moves") else []),
            *([f"corners        {c['blended']} blended, {c['stopped']} stopped at (faster than blending), "
               f"{c['not_blended']} not blended"]
              if (c := d.get("corners")) and c["blended"] + c["stopped"] + c["not_blended"] else []),
            f"cycle time     {d['cycle_time_s']:.4f} s ({d['periods']} periods)",
            f"rounding error {d['rounding_error_mm']:.3e} mm",
            f"max feedrate   {d['max_feedrate_mm_s']:.3f} mm/s      (limit {lim['max_feed_mm_s']:g})",
            f"max accel.     {d['max_acceleration_mm_s2']:.3f} mm/s^2    (limit {lim['tangential_acceleration_mm_s2']:g})",
            f"max jerk       {d['max_jerk_mm_s3']:.3f} mm/s^3   (limit {lim['tangential_jerk_mm_s3']:g})",
            f"axis maxima    v {fmt(d['axis_max_velocity_mm_s'].values(), d['axis_max_velocity_mm_s'])} mm/s",
            f"               a {fmt(d['axis_max_acceleration_mm_s2'].values(), d['axis_max_acceleration_mm_s2'])} mm/s^2",
            f"               j {fmt(d['axis_max_jerk_mm_s3'].values(), d['axis_max_jerk_mm_s3'])} mm/s^3",
            *([f"rotary maxima  v {fmt(d['rotary_max_velocity_deg_s'].values(), rot)} deg/s",
               f"               a {fmt(d['rotary_max_acceleration_deg_s2'].values(), rot)} deg/s^2",
               f"               j {fmt(d['rotary_max_jerk_deg_s3'].values(), rot)} deg/s^3"]
              if (rot := list(d.get("rotary_max_velocity_deg_s", ()))) else []),
            f"worst ratio    {d['worst_limit_ratio']:.4f} of a limit "
            f"({sum(sum(x.values()) for x in d['axis_periods_over'].values())} axis periods over)",
            f"contour dev.   {d['contour_deviation_mm'] * 1e3:.4f} um",
            f"limits held    {'yes' if d['limits_held'] else 'NO'}",
            f"chord error    {d['max_chord_error_mm'] * 1e3:.4f} um   (tolerance {lim['chord_tolerance_mm'] * 1e3:g})",
            f"final position {fmt(d['final_position_mm'])} mm{' / deg' if rot else ''}",
            f"elapsed        {d['elapsed_s']:.3f} s  ({d['real_time_factor']:.0f}x real time, "
            f"{d['setpoints_per_s']:.3g} setpoints/s)",
        ]
        for w in d["warnings"][:5]:
            lines.append(f"warning        {w}")
        if len(d["warnings"]) > 5:
            lines.append(f"warning        ... {len(d['warnings']) - 5} more in report.json")
        if self.outdir is not None:
            lines.append(f"output         {self.outdir}/ ({', '.join(self.files)})")
        return "\n".join(lines)


def fd_noise(s_max: float, period: float) -> tuple[float, float, float]:
    """Float64 round-off bound of the 1st, 2nd, 3rd differences of s (|s| <= s_max mm), in mm/s, mm/s^2,
    mm/s^3: the k-th difference sums 2^k terms, each with round-off <= ulp(s_max)."""
    u = float(np.spacing(max(abs(s_max), 1.0)))
    return 2 * u / period, 4 * u / period ** 2, 8 * u / period ** 3


def rounding_error(span_s_end: np.ndarray, span_length: np.ndarray, s_final: float) -> float:
    """max |s at a span's end - cumulative span length| over spans and at the program end (mm)."""
    if span_length.size == 0:
        return abs(s_final)
    cum = np.cumsum(span_length)
    return float(max(np.abs(span_s_end - cum).max(), abs(s_final - cum[-1])))


def chord_warning(max_chord_error: float, motion) -> list[str]:
    """The warning (a list of 0 or 1) when the measured chord error (mm) exceeds the chord tolerance."""
    if max_chord_error <= motion.chord_tolerance_mm * (1.0 + 1e-9):
        return []
    return [f"chord error {max_chord_error * 1e3:.4g} um exceeds chord_tolerance_mm = "
            f"{motion.chord_tolerance_mm * 1e3:g} um: shorten [motion] period_s or raise the tolerance"]


def build(*, program: str, method: str, machine, stats: StreamStats, span_s_end: np.ndarray,
          span_length: np.ndarray, holds: int, max_chord_error: float, elapsed: float,
          warnings: list[str], repairs: int, contour_deviation: float = 0.0,
          contour_tolerance: float = float("inf"), rotary: tuple[str, ...] = (),
          synchronized_moves: int = 0, corners: dict[str, int] | None = None) -> Report:
    """Assemble report.json's figures (see ``KEYS``); ``rotary``: the extra axes posted after X, Y, Z (A, B,
    C's figures under ``rotary_*`` keys, in degrees; U, V, W's with X, Y, Z's under ``axis_*``, in mm)."""
    m, axes = machine.motion, machine.axes
    periods = stats.rows - 1
    cycle = periods * m.period_s
    limits = {"max_feed_mm_s": m.max_feed_mm_s, "rapid_feed_mm_s": m.rapid_feed_mm_s,
              "tangential_acceleration_mm_s2": m.tangential_acceleration_mm_s2,
              "tangential_jerk_mm_s3": m.tangential_jerk_mm_s3,
              "normal_acceleration_mm_s2": m.normal_acceleration_mm_s2,
              "normal_jerk_mm_s3": m.normal_jerk_mm_s3, "chord_tolerance_mm": m.chord_tolerance_mm,
              "arc_length_tolerance_mm": m.arc_length_tolerance_mm}
    noise = fd_noise(stats.last_s, m.period_s)
    audit = stats.result(tuple(axes.names) + tuple(rotary), contour_deviation, contour_tolerance)
    n = len(axes.names)
    uvw = tuple(a for a in rotary if a in UVW_NAMES)
    rotary = tuple(a for a in rotary if a not in UVW_NAMES)
    mm = list(range(n)) + list(range(n + len(rotary), n + len(rotary) + len(uvw)))   # the columns in mm
    names = tuple(axes.names) + uvw
    held = audit.held and max_chord_error <= m.chord_tolerance_mm * (1.0 + 1e-9)
    limits["axes"] = {a: {"velocity_mm_s": v, "acceleration_mm_s2": acc, "jerk_mm_s3": j}
                      for a, v, acc, j in zip(names, *audit.axis_limits[:, mm].tolist())}
    data = {
        "program": program, "method": method, "period_s": m.period_s, "axes": list(axes.names),
        "counts_per_mm": list(axes.counts_per_mm) + [machine.uvw.counts_per_mm[machine.uvw.names.index(a)]
                                                     for a in uvw], "periods": int(periods), "cycle_time_s": cycle,
        "path_length_mm": float(np.sum(span_length)), "spans": int(span_length.size), "holds": int(holds),
        "synchronized_moves": int(synchronized_moves), "corners": dict(corners or {}),
        "rounding_error_mm": rounding_error(span_s_end, span_length, stats.last_s),
        "max_feedrate_mm_s": stats.v_max, "min_feedrate_mm_s": stats.v_min,
        "max_acceleration_mm_s2": stats.a_max, "max_jerk_mm_s3": stats.j_max,
        "axis_max_velocity_mm_s": dict(zip(names, stats.axis_v[mm].tolist())),
        "axis_max_acceleration_mm_s2": dict(zip(names, stats.axis_a[mm].tolist())),
        "axis_max_jerk_mm_s3": dict(zip(names, stats.axis_j[mm].tolist())),
        "axis_periods_over": {a: dict(zip(("velocity", "acceleration", "jerk"), map(int, col)))
                              for a, col in zip(axes.names + rotary + uvw, audit.axis_over.T)},
        "path_periods_over": dict(zip(("velocity", "acceleration", "jerk"), map(int, audit.path_over))),
        "worst_limit_ratio": audit.worst_ratio,
        "contour_deviation_mm": float(contour_deviation),
        "max_chord_error_mm": float(max_chord_error), "limits": limits, "limits_held": bool(held),
        "fd_noise": {"feedrate_mm_s": noise[0], "acceleration_mm_s2": noise[1], "jerk_mm_s3": noise[2]},
        "final_position_mm": stats.last_position.tolist(), "final_counts": stats.last_counts.tolist(),
        "elapsed_s": elapsed, "real_time_factor": cycle / elapsed if elapsed > 0 else float("inf"),
        "setpoints_per_s": stats.rows / elapsed if elapsed > 0 else float("inf"),
        "warnings": list(warnings) + chord_warning(max_chord_error, m), "repairs": int(repairs),
    }
    if rotary or uvw:
        data["axes"] = list(axes.names) + list(rotary) + list(uvw)
    if rotary:
        data["counts_per_deg"] = [machine.rotary.counts_per_deg[machine.rotary.names.index(a)] for a in rotary]
        limits["rotary"] = {a: {"velocity_deg_s": v, "acceleration_deg_s2": acc, "jerk_deg_s3": j}
                            for a, v, acc, j in zip(rotary, *audit.axis_limits[:, n:n + len(rotary)].tolist())}
        data["rotary_max_velocity_deg_s"] = dict(zip(rotary, stats.axis_v[n:n + len(rotary)].tolist()))
        data["rotary_max_acceleration_deg_s2"] = dict(zip(rotary, stats.axis_a[n:n + len(rotary)].tolist()))
        data["rotary_max_jerk_deg_s3"] = dict(zip(rotary, stats.axis_j[n:n + len(rotary)].tolist()))
    return Report(data)
