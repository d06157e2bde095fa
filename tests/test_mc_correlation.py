"""Correlated dispersions ([correlation], a Gaussian copula) against analytic
results: Pearson correlation of normal inputs equals rho, Spearman's of
uniform inputs equals (6/pi) asin(rho/2), and every input keeps its own
distribution."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from harness.montecarlo.campaign import parse_campaign
from harness.montecarlo.sampling import sample_values
from pysim.errors import ConfigError


def _campaign(sampler="random", pairs=None, flights=4000):
    data = {
        "campaign": {"flights": flights, "seed": 5, "sampler": sampler},
        "dispersion": {
            "coefficients": {
                "Z_V": {"dist": "normal", "mean": 1.0, "sigma": 0.1},
                "M_VZ": {"dist": "normal", "mean": 1.0, "sigma": 0.1},
                "Z_delta": {"dist": "uniform", "low": 0.9, "high": 1.1},
                "M_delta": {"dist": "uniform", "low": 0.9, "high": 1.1},
                "M_q": {"dist": "normal", "mean": 1.0, "sigma": 0.15, "clip_sigma": 3},
            },
        },
    }
    if pairs is not None:
        data["correlation"] = {"pairs": pairs}
    return parse_campaign(data, "c.toml")


PAIRS = [{"a": "coef.Z_V", "b": "coef.M_VZ", "rho": 0.8},
         {"a": "coef.Z_delta", "b": "coef.M_delta", "rho": -0.6}]


@pytest.mark.parametrize("sampler", ["random", "lhs", "sobol"])
def test_correlated_inputs_have_the_asked_correlation_and_keep_their_marginals(sampler):
    c = _campaign(sampler, PAIRS)
    v = sample_values(c, 0, c.flights)
    n = c.flights
    r = np.corrcoef(v["coef.Z_V"], v["coef.M_VZ"])[0, 1]
    se = (1 - 0.8 ** 2) / math.sqrt(n)                      # about 0.006
    assert abs(r - 0.8) < 5 * se
    spear = stats.spearmanr(v["coef.Z_delta"], v["coef.M_delta"]).statistic
    assert abs(spear - 6 / math.pi * math.asin(-0.6 / 2)) < 0.03   # -0.582
    # untouched pairs stay uncorrelated
    assert abs(np.corrcoef(v["coef.Z_V"], v["coef.M_q"])[0, 1]) < 0.06
    # marginals: the distribution each input was given
    assert stats.kstest(v["coef.M_VZ"], stats.norm(1.0, 0.1).cdf).pvalue > 1e-3
    assert stats.kstest(v["coef.M_delta"], stats.uniform(0.9, 0.2).cdf).pvalue > 1e-3
    assert v["coef.M_delta"].min() >= 0.9 and v["coef.M_delta"].max() <= 1.1


def test_correlation_keeps_flight_k_reproducible_alone():
    c = _campaign("random", PAIRS, flights=50)
    whole = sample_values(c, 0, 50)
    alone = sample_values(c, 37, 38)
    for k in whole:
        assert alone[k][0] == whole[k][37], k


def test_no_correlation_section_leaves_the_design_unchanged():
    a = sample_values(_campaign("lhs", None, 64), 0, 64)
    b = sample_values(_campaign("lhs", [], 64), 0, 64)
    for k in a:
        assert np.array_equal(a[k], b[k])
    assert abs(np.corrcoef(a["coef.Z_V"], a["coef.M_VZ"])[0, 1]) < 0.35


@pytest.mark.parametrize("pairs, match", [
    ([{"a": "coef.Z_V", "b": "coef.Z_q", "rho": 0.5}], "not a dispersed input"),
    ([{"a": "coef.Z_V", "b": "coef.Z_V", "rho": 0.5}], "two different inputs"),
    ([{"a": "coef.Z_V", "b": "coef.M_VZ", "rho": 0.5},
      {"a": "coef.M_VZ", "b": "coef.Z_V", "rho": 0.4}], "given once"),
    ([{"a": "coef.Z_V", "b": "coef.M_VZ", "rho": 1.0}], "inside"),
    ([{"a": "coef.Z_V", "b": "coef.M_VZ"}], "exactly a, b and rho"),
    ([{"a": "coef.Z_V", "b": "coef.M_VZ", "rho": 0.9},
      {"a": "coef.M_VZ", "b": "coef.M_q", "rho": 0.9},
      {"a": "coef.Z_V", "b": "coef.M_q", "rho": -0.9}], "not positive definite"),
])
def test_bad_correlations_are_refused_with_the_key(pairs, match):
    with pytest.raises(ConfigError, match=match) as e:
        _campaign("random", pairs)
    assert str(e.value).startswith("c.toml: ")
