"""Confidence intervals for the benchmark tables.

- Proportions (success rate): the Wilson score interval (Wilson 1927; scipy.stats.binomtest), which stays inside [0, 1]
  and keeps a sensible width at 0 % and 100 %, unlike the normal approximation.
- Means (time, length, power, energy): Student's t interval (scipy.stats.t.interval), or a
  seeded percentile bootstrap (Efron 1979) for skewed metrics; both return NaN bounds when there
  are too few values to say anything (n < 2), never a misleading zero-width interval.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats as _st

from agrnav.errors import BadArgumentError, is_real


def _check_confidence(confidence: float) -> None:
    if not (is_real(confidence) and 0.0 < confidence < 1.0):
        raise BadArgumentError(f"confidence: expected a number in (0, 1), found {confidence!r}")


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval (lo, hi) of a proportion successes / n; (nan, nan) when n == 0."""
    _check_confidence(confidence)
    if n < 0 or successes < 0 or successes > n:
        raise BadArgumentError(f"wilson_interval: expected 0 <= successes <= n, found successes={successes}, n={n}")
    if n == 0:
        return (math.nan, math.nan)
    ci = _st.binomtest(int(successes), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return (max(0.0, float(ci.low)), min(1.0, float(ci.high)))


def mean_interval(values, confidence: float = 0.95, method: str = "t", seed: int = 0,
                  resamples: int = 2000) -> tuple[float, float, float]:
    """(mean, lo, hi) of finite `values`; NaN mean for no values, NaN bounds for fewer than two."""
    _check_confidence(confidence)
    x = np.asarray(values, dtype=float).reshape(-1)
    x = x[np.isfinite(x)]
    n = x.size
    if n == 0:
        return (math.nan, math.nan, math.nan)
    mean = float(x.mean())
    if n < 2:
        return (mean, math.nan, math.nan)
    if method == "t":
        sem = float(x.std(ddof=1)) / math.sqrt(n)
        if sem == 0.0:
            return (mean, mean, mean)
        lo, hi = _st.t.interval(confidence, n - 1, loc=mean, scale=sem)
        return (mean, float(lo), float(hi))
    if method == "bootstrap":
        rng = np.random.default_rng(seed)
        means = x[rng.integers(0, n, size=(resamples, n))].mean(axis=1)
        a = (1.0 - confidence) / 2.0
        lo, hi = np.quantile(means, [a, 1.0 - a])
        return (mean, float(lo), float(hi))
    raise BadArgumentError(f"mean_interval method: expected 't' or 'bootstrap', found {method!r}")
