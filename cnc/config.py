"""Machine configuration: TOML (stdlib ``tomllib``), defaults equal to the seed's Table 1.

Every key, its unit and its default are listed in ``DEFAULT_TOML`` below and in the README.
Unknown keys are errors (a typo must not silently fall back to a default).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import InputError

WORK_OFFSETS = ("G54", "G55", "G56", "G57", "G58", "G59")

DEFAULT_TOML = """\
# cnc machine configuration. Units: mm, s, mm/s, mm/s^2, mm/s^3.
[motion]
period_s = 0.001                      # interpolation period Ts
arc_length_tolerance_mm = 1e-6        # NURBS arc length / arc-length map accuracy
chord_tolerance_mm = 0.001            # max chord error delta (1 um)
max_feed_mm_s = 100.0                 # programmed F is clamped to this (with a warning)
rapid_feed_mm_s = 100.0               # G0 feed
tangential_acceleration_mm_s2 = 1000.0
tangential_jerk_mm_s3 = 30000.0
normal_acceleration_mm_s2 = 1000.0
normal_jerk_mm_s3 = 30000.0
arc_radius_tolerance_mm = 0.002       # G2/G3 start/end radius mismatch allowed (absolute) ...
arc_radius_tolerance_rel = 0.001      # ... or relative to the radius, whichever is larger
blend_tolerance_mm = 0.01             # corner-blend path tolerance of G64 without P

[axes]
names = ["X", "Y", "Z"]
counts_per_mm = [10000, 10000, 10000] # encoder resolution
min_mm = [-1000.0, -1000.0, -1000.0]  # travel limits (machine coordinates)
max_mm = [1000.0, 1000.0, 1000.0]
start_mm = [0.0, 0.0, 0.0]            # machine position at program start
max_velocity_mm_s = [100.0, 100.0, 100.0]          # per-axis limits, held at every period
max_acceleration_mm_s2 = [1000.0, 1000.0, 1000.0]
max_jerk_mm_s3 = [30000.0, 30000.0, 30000.0]

[offsets]                             # work offsets, mm (machine coordinates of the work zero)
G54 = [0.0, 0.0, 0.0]
G55 = [0.0, 0.0, 0.0]
G56 = [0.0, 0.0, 0.0]
G57 = [0.0, 0.0, 0.0]
G58 = [0.0, 0.0, 0.0]
G59 = [0.0, 0.0, 0.0]
G28 = [0.0, 0.0, 0.0]                 # G28 home position (machine coordinates)
G30 = [0.0, 0.0, 0.0]                 # G30 home position

[tools]                               # tool length offsets for G43 H<n>, mm; missing tools are 0
# 1 = 25.0
"""


@dataclass(frozen=True)
class Motion:
    """Motion limits and tolerances (Table 1 of the seed paper by default)."""

    period_s: float = 0.001
    arc_length_tolerance_mm: float = 1e-6
    chord_tolerance_mm: float = 0.001
    max_feed_mm_s: float = 100.0
    rapid_feed_mm_s: float = 100.0
    tangential_acceleration_mm_s2: float = 1000.0
    tangential_jerk_mm_s3: float = 30000.0
    normal_acceleration_mm_s2: float = 1000.0
    normal_jerk_mm_s3: float = 30000.0
    arc_radius_tolerance_mm: float = 0.002
    arc_radius_tolerance_rel: float = 0.001
    blend_tolerance_mm: float = 0.01


@dataclass(frozen=True)
class Axes:
    """Linear axes: names, resolution (counts/mm), travel limits and start position (mm), and the
    per-axis velocity, acceleration and jerk limits (mm/s, mm/s^2, mm/s^3) every period must respect."""

    names: tuple[str, ...] = ("X", "Y", "Z")
    counts_per_mm: tuple[float, ...] = (10000.0, 10000.0, 10000.0)
    min_mm: tuple[float, ...] = (-1000.0, -1000.0, -1000.0)
    max_mm: tuple[float, ...] = (1000.0, 1000.0, 1000.0)
    start_mm: tuple[float, ...] = (0.0, 0.0, 0.0)
    max_velocity_mm_s: tuple[float, ...] = (100.0, 100.0, 100.0)
    max_acceleration_mm_s2: tuple[float, ...] = (1000.0, 1000.0, 1000.0)
    max_jerk_mm_s3: tuple[float, ...] = (30000.0, 30000.0, 30000.0)


AXIS_LIMITS = ("max_velocity_mm_s", "max_acceleration_mm_s2", "max_jerk_mm_s3")


def _zero3() -> tuple[float, float, float]:
    return (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Machine:
    """The whole machine configuration. ``extra`` keeps other top-level tables (e.g. ``[bus]``)."""

    motion: Motion = field(default_factory=Motion)
    axes: Axes = field(default_factory=Axes)
    offsets: dict[str, tuple[float, float, float]] = field(
        default_factory=lambda: {k: _zero3() for k in WORK_OFFSETS + ("G28", "G30")})
    tools: dict[int, float] = field(default_factory=dict)
    source: str = "<defaults>"
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def period(self) -> float:
        """Interpolation period Ts, s."""
        return self.motion.period_s


def config_error(source: str, msg: str) -> InputError:
    """An InputError about the machine configuration file ``source``."""
    return InputError(msg, file=source, line=0, col=0, rule="machine config")



def _vector(source: str, key: str, value: Any, n: int) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != n or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in value):
        raise config_error(source, f"{key} must be a list of {n} numbers, got {value!r}")
    return tuple(float(x) for x in value)


def check_table(source: str, name: str, table: Any, allowed: set[str]) -> dict[str, Any]:
    """``table`` if it is a TOML table with no key outside ``allowed``; else an InputError naming ``source``."""
    if not isinstance(table, dict):
        raise config_error(source, f"[{name}] must be a table")
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise config_error(source, f"unknown key(s) in [{name}]: {', '.join(unknown)} "
                           f"(allowed: {', '.join(sorted(allowed))})")
    return table


def _motion(source: str, table: dict[str, Any]) -> Motion:
    fields = Motion.__dataclass_fields__
    check_table(source, "motion", table, set(fields))
    values = {}
    for key, value in table.items():
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not value > 0:
            raise config_error(source, f"[motion] {key} must be a positive number, got {value!r}")
        values[key] = float(value)
    return Motion(**values)


def _axes(source: str, table: dict[str, Any]) -> Axes:
    check_table(source, "axes", table, set(Axes.__dataclass_fields__))
    names = table.get("names", list(Axes.names))
    if (not isinstance(names, list) or not names
            or any(not isinstance(a, str) or a.upper() not in "XYZ" or len(a) != 1 for a in names)
            or len(set(a.upper() for a in names)) != len(names)):
        raise config_error(source, f"[axes] names must be distinct linear axes among X, Y, Z, got {names!r}")
    names = [a.upper() for a in names]
    if names != ["X", "Y", "Z"][:len(names)] or len(names) != 3:
        raise config_error(source, "[axes] names must be [\"X\", \"Y\", \"Z\"] (3 linear axes; others not supported yet)")
    n = len(names)
    values: dict[str, Any] = {"names": tuple(names)}
    for key in ("counts_per_mm", "min_mm", "max_mm", "start_mm", *AXIS_LIMITS):
        if key in table:
            values[key] = _vector(source, f"[axes] {key}", table[key], n)
    axes = Axes(**values)
    if any(not 0 < x < float("inf") for key in AXIS_LIMITS for x in getattr(axes, key)):
        raise config_error(source, f"[axes] {', '.join(AXIS_LIMITS)} must be positive and finite")
    if any(c <= 0 for c in axes.counts_per_mm):
        raise config_error(source, "[axes] counts_per_mm must be positive")
    if any(lo >= hi for lo, hi in zip(axes.min_mm, axes.max_mm)):
        raise config_error(source, "[axes] min_mm must be below max_mm on every axis")
    if any(not lo <= x <= hi for lo, x, hi in zip(axes.min_mm, axes.start_mm, axes.max_mm)):
        raise config_error(source, "[axes] start_mm lies outside the travel limits")
    return axes


def load_machine(path: str | Path | None = None) -> Machine:
    """Read a machine TOML file (``None``: the defaults). Raises InputError naming the file."""
    if path is None:
        return Machine()
    source = str(path)
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise config_error(source, "machine config file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise config_error(source, f"invalid TOML: {exc}") from None
    return machine_from_dict(data, source)


def machine_from_dict(data: dict[str, Any], source: str = "<dict>") -> Machine:
    """Build a Machine from parsed TOML data (see ``DEFAULT_TOML`` for the keys)."""
    motion = _motion(source, data.get("motion", {}))
    axes = _axes(source, data.get("axes", {}))
    offsets = {k: _zero3() for k in WORK_OFFSETS + ("G28", "G30")}
    for key, value in check_table(source, "offsets", data.get("offsets", {}), set(offsets)).items():
        offsets[key] = _vector(source, f"[offsets] {key}", value, 3)  # type: ignore[assignment]
    tools: dict[int, float] = {}
    for key, value in check_table(source, "tools", data.get("tools", {}),
                               set(data.get("tools", {}))).items():
        if not str(key).isdigit() or not isinstance(value, (int, float)) or isinstance(value, bool):
            raise config_error(source, f"[tools] entries are <tool number> = <length mm>, got {key} = {value!r}")
        tools[int(key)] = float(value)
    extra = {k: v for k, v in data.items() if k not in ("motion", "axes", "offsets", "tools")}
    unknown = sorted(set(extra) - {"bus", "servo"})
    if unknown:
        raise config_error(source, f"unknown table(s): {', '.join(unknown)} "
                           "(allowed: motion, axes, offsets, tools, bus, servo)")
    return Machine(motion=motion, axes=axes, offsets=offsets, tools=tools, source=source, extra=extra)
