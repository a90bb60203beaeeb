"""Benchmark of cnc.geometry: construction and point(s) throughput, with reference runs in the same process.

    python tools/bench_geometry.py [--n 100000] [--repeat 7]

References: a bare numpy lerp (for Line), bare cos/sin (for Arc) and one raw scipy BSpline evaluation of
the homogeneous butterfly at n parameters (for Nurbs; point(s) also has to invert the arc-length map).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np

from cnc.geometry import Arc, Line, Nurbs

BUTTERFLY = Path(__file__).resolve().parents[2] / "shared" / "data" / "butterfly.json"


def median_time(fn, repeat: int) -> float:
    """Median wall time of fn() over ``repeat`` runs, s."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def report(name: str, t: float, n: int, ref: float | None = None) -> None:
    extra = f"   {t / ref:5.2f}x reference" if ref else ""
    print(f"{name:38s} {t * 1e3:9.3f} ms   {n / t:12,.0f} points/s{extra}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000, help="arc lengths per call")
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    n, rep = args.n, args.repeat
    rng = np.random.default_rng(0)

    line = Line([0, 0, 0], [30, 40, 5], feed=100.0)
    s = np.sort(rng.uniform(0, line.length, n))
    a, b = line.start, line.end
    ref = median_time(lambda: a + (s / line.length)[:, None] * (b - a), rep)
    report("reference numpy lerp", ref, n)
    report("Line.point", median_time(lambda: line.point(s), rep), n, ref)

    arc = Arc([10, 0, 0], [0, 10, 2], [0, 0, 0], plane=2, clockwise=False, feed=100.0)
    spiral = Arc([10, 0, 0], [0, 10.001, 2], [0, 0, 0], plane=2, clockwise=False, feed=100.0)    # r 10 -> 10.001: a CAM-style near-circular spiral
    s = np.sort(rng.uniform(0, arc.length, n))
    ref = median_time(lambda: (np.cos(s / 10.0), np.sin(s / 10.0)), rep)
    report("reference numpy cos+sin", ref, n)
    report("Arc.point (helix, closed form)", median_time(lambda: arc.point(s), rep), n, ref)
    report("Arc.point (spiral, closed form + Newton)", median_time(lambda: spiral.point(s), rep), n, ref)

    t_line = median_time(lambda: Line([0, 0, 0], [1, 2, 3], feed=1.0), 2001)
    t_arc = median_time(lambda: Arc([1, 0, 0], [0, 1, 0], [0, 0, 0], plane=2, clockwise=False,
                                    feed=1.0), 2001)
    t_spi = median_time(lambda: Arc([1, 0, 0], [0, 1.001, 0], [0, 0, 0], plane=2, clockwise=False,
                                    feed=1.0), 2001)
    print(f"construct Line {t_line * 1e6:.1f} us, Arc {t_arc * 1e6:.1f} us, spiral Arc {t_spi * 1e6:.1f} us")

    if not BUTTERFLY.exists():
        print("butterfly.json not found: NURBS figures skipped")
        return
    data = json.loads(BUTTERFLY.read_text())
    pts = np.column_stack([np.array(data["control_points"]), np.zeros(len(data["control_points"]))])

    def build() -> Nurbs:
        return Nurbs(data["degree"], pts, data["weights"], data["knots"], feed=100.0)

    t_build = median_time(build, rep)
    curve = build()
    t_max = median_time(lambda: build().curvature_maxima(), rep) - t_build
    print(f"construct butterfly Nurbs {t_build * 1e3:.1f} ms ({curve._table.u.size} table nodes), "
          f"curvature_maxima {t_max * 1e3:.1f} ms, length {curve.length:.9f} mm")
    s = np.sort(rng.uniform(0, curve.length, n))
    u = curve.param(s)
    from scipy.interpolate import BSpline
    w = curve.weights[:, None]
    spline = BSpline(curve.knots, np.column_stack([curve.control_points * w, w]), curve.degree)
    ref = median_time(lambda: spline(u), rep)
    report("reference scipy BSpline (homogeneous)", ref, n)
    report("Nurbs.evaluate(u)", median_time(lambda: curve.evaluate(u), rep), n, ref)
    report("Nurbs.param(s)", median_time(lambda: curve.param(s), rep), n, ref)
    report("Nurbs.point(s)", median_time(lambda: curve.point(s), rep), n, ref)
    report("Nurbs.curvature(s)", median_time(lambda: curve.curvature(s), rep), n, ref)
    err = np.abs(curve.arclength(u) - s).max()
    print(f"param(s) round trip |S(param(s)) - s| max {err:.2e} mm over {n} points")


if __name__ == "__main__":
    main()
