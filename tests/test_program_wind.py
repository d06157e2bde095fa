"""Pitch program consistency and the 1-cosine gust, against analytic values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pysim.errors import ConfigError
from pysim.program import PitchProgram
from pysim.wind import OneMinusCosineGust


def test_theta_c_is_the_integral_of_q_c(vehicle):
    prog = PitchProgram(vehicle)
    t = np.linspace(0.0, 125.0, 250001)
    q = np.array([prog.command(x)[0] for x in t[::50]])
    th = np.array([prog.command(x)[2] for x in t[::50]])
    # independent: trapezoid of the interpolated table on a fine grid
    qf = np.interp(t, vehicle.t, vehicle["qref_radps"])
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (qf[1:] + qf[:-1]) * np.diff(t))))
    np.testing.assert_allclose(th, cum[::50], atol=1e-9)
    np.testing.assert_allclose(q, qf[::50], atol=1e-15)


def test_qdot_c_is_the_slope_of_q_c(vehicle):
    prog = PitchProgram(vehicle)
    for t in (3.0, 15.0, 47.5, 99.0, 121.0):
        h = 1e-4
        fd = (prog.command(t + h)[0] - prog.command(t - h)[0]) / (2 * h)
        assert prog.command(t)[1] == pytest.approx(fd, rel=1e-6, abs=1e-12)
    assert prog.command(200.0)[1] == 0.0


def test_gust_shape_peak_and_area():
    g = OneMinusCosineGust(15.0, 45.0, 3.0)
    assert g(44.9) == 0.0 and g(48.1) == 0.0
    assert g(46.5) == pytest.approx(15.0)
    t = np.linspace(44.0, 49.0, 500001)
    area = np.trapezoid([g(x) for x in t], t) if hasattr(np, "trapezoid") else None
    assert area == pytest.approx(15.0 * 3.0 / 2.0, rel=1e-6)


def test_gust_rejects_bad_parameters():
    with pytest.raises(ConfigError, match="duration_s"):
        OneMinusCosineGust(9.0, 10.0, 0.0)
    with pytest.raises(ConfigError, match="amplitude_mps"):
        OneMinusCosineGust(math.nan, 10.0, 1.0)
