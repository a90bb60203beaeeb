"""Synthetic setpoint streams from closed-form motions, for the bus tests (independent of the planner)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from cnc.setpoints import SetpointChunk, SetpointHeader

TS = 0.001
CPM = 10000.0


def _chunks(pos_mm: np.ndarray, size: int) -> Iterator[SetpointChunk]:
    counts = np.round(pos_mm * CPM).astype(np.int64)
    for k0 in range(0, len(pos_mm), size):
        n = min(size, len(pos_mm) - k0)
        t = (k0 + np.arange(n)) * TS
        yield SetpointChunk(k0, t, np.zeros(n), pos_mm[k0:k0 + n], counts[k0:k0 + n])


def header(start_mm=(0.0, 0.0, 0.0)) -> SetpointHeader:
    start = np.round(np.asarray(start_mm) * CPM).astype(np.int64)
    return SetpointHeader(("X", "Y", "Z"), TS, (CPM, CPM, CPM), start)


def quintic_positions(n: int, delta_mm, start_mm=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Rest-to-rest quintic s(u) = 10u^3 - 15u^4 + 6u^5 over n periods per axis, mm (rows k = 0..n)."""
    u = np.arange(n + 1) / n
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    return np.asarray(start_mm) + np.outer(s, delta_mm)


def quintic_stream(n: int, delta_mm, start_mm=(0.0, 0.0, 0.0), chunk: int = 1000):
    """(header, chunks) of a quintic point-to-point move."""
    return header(start_mm), _chunks(quintic_positions(n, delta_mm, start_mm), chunk)


def circle_positions(n: int, radius_mm: float, z_mm: float = 0.0) -> np.ndarray:
    """A full circle (centre (r, 0), starting at the origin) with a quintic time law, Z lifted linearly, mm."""
    u = np.arange(n + 1) / n
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    phi = 2 * np.pi * s
    return np.column_stack([radius_mm * (1 - np.cos(phi)), radius_mm * np.sin(phi), z_mm * s])


def circle_stream(n: int, radius_mm: float, z_mm: float = 0.0, chunk: int = 700):
    return header(), _chunks(circle_positions(n, radius_mm, z_mm), chunk)
