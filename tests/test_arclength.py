"""ArcLengthTable against closed-form arc lengths: the table's nodes and its inverse ``param``."""

import numpy as np
import pytest

from cnc.geometry.arclength import ArcLengthTable


def parabola_speed(u):
    """|d/du (u, u^2)| = sqrt(1 + 4 u^2)."""
    return np.sqrt(1.0 + 4.0 * u * u)


def parabola_length(u):
    """Closed form of the integral of sqrt(1 + 4 t^2) from 0 to u."""
    return 0.5 * u * np.sqrt(1.0 + 4.0 * u * u) + 0.25 * np.arcsinh(2.0 * u)


def cusp_speed(u):
    """|d/du (u - 0.3)^3| with a zero at u = 0.3 (the Hermite inverse falls back to linear there)."""
    return 3.0 * (u - 0.3) ** 2


def cusp_length(u):
    return (u - 0.3) ** 3 + 0.027


CASES = [
    (parabola_speed, parabola_length, [0.0, 3.0], 1e-6, np.inf),
    (parabola_speed, parabola_length, [0.0, 0.5, 1.25, 3.0], 1e-9, 0.05),   # deep and uneven refinement
    (parabola_speed, parabola_length, [0.0, 3.0], 1e-6, 0.7),
    (cusp_speed, cusp_length, [0.0, 1.0], 1e-7, np.inf),
]


@pytest.mark.parametrize("speed, length, breaks, tolerance, ds_max", CASES)
def test_nodes_match_the_closed_form_length(speed, length, breaks, tolerance, ds_max):
    table = ArcLengthTable.build(speed, np.array(breaks), tolerance, ds_max)
    assert np.all(np.diff(table.u) > 0) and table.u[0] == breaks[0] and table.u[-1] == breaks[-1]
    assert set(breaks) <= set(table.u)                       # every break is a node
    np.testing.assert_allclose(table.s, length(table.u) - length(breaks[0]), rtol=0, atol=tolerance / 100)
    np.testing.assert_array_equal(table.speed, speed(table.u))
    assert np.diff(table.s).max() <= ds_max                  # a leaf <= ds_max, its halves the intervals


@pytest.mark.parametrize("speed, length, breaks, tolerance, ds_max", CASES)
def test_param_inverts_the_closed_form_length(speed, length, breaks, tolerance, ds_max):
    table = ArcLengthTable.build(speed, np.array(breaks), tolerance, ds_max)
    s = np.linspace(0.0, table.length, 1001)
    u = table.param(s, speed, newton_steps=1)
    assert np.all(np.diff(u) >= 0)
    np.testing.assert_allclose(length(u) - length(breaks[0]), s, rtol=0, atol=tolerance / 10)


@pytest.mark.parametrize("speed, length, breaks, tolerance, ds_max", CASES)
def test_levels_per_step_do_not_change_the_leaves(monkeypatch, speed, length, breaks, tolerance, ds_max):
    """Deciding several refinement levels per speed call gives the leaves of refining one level at a time."""
    import cnc.geometry.arclength as arclength
    tables = []
    for levels, intervals in ((1, 1), (2, 1 << 20), (3, 64), (4, 1 << 20)):
        monkeypatch.setattr(arclength, "_STEP_LEVELS", levels)
        monkeypatch.setattr(arclength, "_STEP_INTERVALS", intervals)
        tables.append(ArcLengthTable.build(speed, np.array(breaks), tolerance, ds_max))
    for table in tables[1:]:
        np.testing.assert_array_equal(table.u, tables[0].u)
        np.testing.assert_array_equal(table.speed, tables[0].speed)
        np.testing.assert_allclose(table.s, tables[0].s, rtol=1e-14, atol=0)   # BLAS sums by batch position
