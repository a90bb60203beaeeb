"""Setpoints: the interpolator's output, the servo bus's input.

A posted program is a sequence of ``SetpointChunk`` s covering period indices k = 0..N without gaps
or overlap (chunk i+1 starts at chunk i's ``k0 + len``). Row k is the commanded state at t = k * Ts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SetpointHeader:
    """What a consumer needs before the first chunk."""

    axes: tuple[str, ...]            # axis names, column order
    period_s: float                  # Ts, s
    counts_per_mm: tuple[float, ...] # per axis
    start_counts: np.ndarray         # (A,) int64, commanded counts at k = 0


@dataclass(frozen=True)
class SetpointChunk:
    """Rows k0 .. k0+len-1 of the setpoint stream."""

    k0: int
    t: np.ndarray         # (n,) float64, s
    s: np.ndarray         # (n,) float64, planned path length travelled, mm
    position: np.ndarray  # (n, A) float64, commanded machine position, mm
    counts: np.ndarray    # (n, A) int64, round(position * counts_per_mm)

    def __len__(self) -> int:
        return int(self.t.shape[0])
