"""Plots of a posted program (matplotlib, Agg backend, imported lazily; the optional ``plot`` extra).

``profile.png``: feedrate, acceleration and jerk from finite differences of s against time, span ends
marked, limits drawn (like the paper's Figs. 4-5). ``path.png``: the toolpath coloured by feedrate.
Long programs are decimated for drawing (min/max envelope per pixel column), never for the figures.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

MAX_POINTS = 200_000


class PlotUnavailable(RuntimeError):
    """matplotlib is not installed."""


def require():
    """Import matplotlib with the Agg backend, or raise PlotUnavailable with the fix."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise PlotUnavailable("--plot needs matplotlib: pip install 'cnc[plot]' "
                              "(or pip install matplotlib)") from None
    return plt


def _envelope(t: np.ndarray, y: np.ndarray, n: int = MAX_POINTS // 2) -> tuple[np.ndarray, np.ndarray]:
    """Decimate keeping each block's min and max (so peaks stay visible)."""
    if y.size <= 2 * n:
        return t, y
    b = int(np.ceil(y.size / n))
    m = (y.size // b) * b
    yb = y[:m].reshape(-1, b)
    tb = t[:m].reshape(-1, b)[:, 0]
    return np.repeat(tb, 2), np.column_stack([yb.min(axis=1), yb.max(axis=1)]).ravel()


def _differences(s: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    v = np.diff(s) / ts
    a = np.diff(v) / ts
    j = np.diff(a) / ts
    return v, a, j


def profile_png(path: Path, t: np.ndarray, s: np.ndarray, span_end: np.ndarray, machine,
                title: str = "") -> None:
    """Feedrate (mm/s), acceleration (mm/s^2), jerk (mm/s^3) against time (s)."""
    plt = require()
    m = machine.motion
    ts = m.period_s
    v, a, j = _differences(np.asarray(s), ts)
    fig, axs = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    rows = ((v, "feedrate (mm/s)", m.max_feed_mm_s, False), (a, "acceleration (mm/s²)",
            m.tangential_acceleration_mm_s2, True), (j, "jerk (mm/s³)", m.tangential_jerk_mm_s3, True))
    t = np.asarray(t)
    for ax, (y, label, lim, sym) in zip(axs, rows):
        tx, yy = _envelope(t[: y.size], y)
        ax.plot(tx, yy, lw=0.7)
        ax.axhline(lim, color="r", ls="--", lw=0.8)
        if sym:
            ax.axhline(-lim, color="r", ls="--", lw=0.8)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    ends = np.asarray(span_end)
    if ends.size <= 400:
        for k in ends:
            for ax in axs:
                ax.axvline(k * ts, color="0.6", lw=0.4, ls=":")
    axs[-1].set_xlabel("time (s)")
    axs[0].set_title(title + (f" — {ends.size} spans" if title else ""))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def path_png(path: Path, position: np.ndarray, s: np.ndarray, period: float, title: str = "") -> None:
    """XY toolpath coloured by feedrate (mm/s)."""
    plt = require()
    pos = np.asarray(position)
    v = np.diff(np.asarray(s)) / period
    step = max(1, int(np.ceil(v.size / MAX_POINTS)))
    xy = pos[:-1:step]
    fig, ax = plt.subplots(figsize=(8, 7))
    sc = ax.scatter(xy[:, 0], xy[:, 1], c=v[::step], s=1.5, cmap="viridis", lw=0)
    fig.colorbar(sc, ax=ax, label="feedrate (mm/s)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("X (mm)")
    ax.set_ylabel("Y (mm)")
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
