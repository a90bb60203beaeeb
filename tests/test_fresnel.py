"""The clothoid's Fresnel integrals (cnc.blend.clothoid.fresnel_sc, power series) against two independent
references: mpmath at 40 digits and scipy.special.fresnel (Cephes' rational approximations)."""

from __future__ import annotations

import mpmath
import numpy as np
import pytest
from scipy.special import fresnel

from cnc.blend.clothoid import FRESNEL_MAX_T, fresnel_sc


def test_series_against_mpmath_and_scipy_over_the_whole_range():
    mpmath.mp.dps = 40
    t = np.linspace(0.0, FRESNEL_MAX_T, 1001)
    s, c = fresnel_sc(t)
    ref_s, ref_c = fresnel(t)
    for i in range(1, t.size, 10):
        x = mpmath.mpf(float(t[i]))
        want_s, want_c = float(mpmath.fresnels(x)), float(mpmath.fresnelc(x))
        # a few units in the last place of the 40-digit value (the docstring's bound: below 1e-15)
        assert abs(s[i] - want_s) <= 1e-15 * want_s and abs(c[i] - want_c) <= 1e-15 * want_c
    assert np.allclose(s, ref_s, rtol=2e-15, atol=0.0) and np.allclose(c, ref_c, rtol=2e-15, atol=0.0)
    assert s[0] == 0.0 and c[0] == 0.0


@pytest.mark.parametrize("t", [0.0, 1e-8, 0.3, 0.7071, 1.0])
def test_floats_give_floats_with_the_arrays_values(t):
    s, c = fresnel_sc(t)
    arr_s, arr_c = fresnel_sc(np.array([t]))
    assert type(s) is float and type(c) is float
    assert s == arr_s[0] and c == arr_c[0]
