import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from agrnav.bench.stats import mean_interval, wilson_interval
from agrnav.errors import BadArgumentError


def test_wilson_known_value():
    # 8 of 10 at 95 %: the textbook value (z = 1.959964) is [0.4902, 0.9433].
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(0.49016, abs=1e-4) and hi == pytest.approx(0.94332, abs=1e-4)


def test_wilson_at_the_edges_stays_in_unit_interval_and_has_width():
    lo, hi = wilson_interval(10, 10)
    assert hi == pytest.approx(1.0) and 0.6 < lo < 0.8
    lo, hi = wilson_interval(0, 10)
    assert lo == pytest.approx(0.0, abs=1e-12) and 0.2 < hi < 0.4
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


@given(st.integers(1, 500).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_wilson_contains_the_estimate(kn):
    k, n = kn
    lo, hi = wilson_interval(k, n)
    assert 0.0 <= lo <= k / n + 1e-12 and k / n - 1e-12 <= hi <= 1.0


def test_wilson_coverage_by_simulation():
    rng = np.random.default_rng(1)
    p, n = 0.9, 50
    k = rng.binomial(n, p, size=4000)
    covered = np.mean([lo <= p <= hi for lo, hi in (wilson_interval(int(x), n) for x in k)])
    assert 0.92 <= covered <= 0.98


def test_t_interval_known_value():
    m, lo, hi = mean_interval([1.0, 2.0, 3.0, 4.0, 5.0])
    # s = 1.5811, t_{4, 0.975} = 2.776445 -> half width 1.9632
    assert m == 3.0 and lo == pytest.approx(3 - 1.96324, abs=1e-4) and hi == pytest.approx(3 + 1.96324, abs=1e-4)


def test_bootstrap_is_seeded_and_brackets_the_mean():
    x = np.random.default_rng(0).exponential(size=40)
    a = mean_interval(x, method="bootstrap", seed=3)
    b = mean_interval(x, method="bootstrap", seed=3)
    assert a == b and a[1] < a[0] < a[2]


def test_few_values_give_nan_bounds_and_nonfinite_are_dropped():
    m, lo, hi = mean_interval([2.0, float("nan")])
    assert m == 2.0 and math.isnan(lo) and math.isnan(hi)
    assert math.isnan(mean_interval([])[0])


@pytest.mark.parametrize("call", [lambda: wilson_interval(3, 2), lambda: wilson_interval(1, 2, confidence=1.0),
                                  lambda: mean_interval([1, 2], method="nope")])
def test_bad_arguments(call):
    with pytest.raises(BadArgumentError):
        call()


def test_bootstrap_default_seed_is_zero_and_seeds_differ():
    x = np.random.default_rng(4).exponential(size=30)
    assert mean_interval(x, method="bootstrap") == mean_interval(x, method="bootstrap", seed=0)
    assert mean_interval(x, method="bootstrap", seed=0) != mean_interval(x, method="bootstrap", seed=1)


@pytest.mark.parametrize("method", ["t", "bootstrap"])
def test_one_value_gives_nan_bounds_with_either_method(method):
    m, lo, hi = mean_interval([3.5, float("inf")], method=method)
    assert m == 3.5 and math.isnan(lo) and math.isnan(hi)


@pytest.mark.parametrize("confidence", [0.0, 1.0, -0.5, 1.5, float("nan")])
def test_confidence_outside_the_open_unit_interval_is_refused(confidence):
    with pytest.raises(BadArgumentError, match="confidence"):
        wilson_interval(3, 10, confidence=confidence)
    with pytest.raises(BadArgumentError, match="confidence"):
        mean_interval([1.0, 2.0, 3.0], confidence=confidence)


def test_no_values_give_nan_without_a_warning():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's "mean of empty slice" would be one
        for method in ("t", "bootstrap"):
            assert all(math.isnan(v) for v in mean_interval([], method=method))
            assert all(math.isnan(v) for v in mean_interval([float("nan")], method=method))


@pytest.mark.parametrize("confidence", [0.95, 0.8])
def test_bootstrap_interval_is_close_to_the_t_interval_on_normal_data(confidence):
    """For 200 normal values the percentile bootstrap and the t interval nearly agree (the bootstrap is
    a little narrower: plug-in sd, resampling noise); one at the wrong level, e.g. 98.75 % for 95 %, would
    be about 25 % wider."""
    x = np.random.default_rng(12).normal(3.0, 2.0, size=200)
    m, lo_t, hi_t = mean_interval(x, confidence=confidence)
    mb, lo_b, hi_b = mean_interval(x, confidence=confidence, method="bootstrap", seed=5)
    assert mb == m
    assert (hi_b - lo_b) / (hi_t - lo_t) == pytest.approx(1.0, abs=0.1)
