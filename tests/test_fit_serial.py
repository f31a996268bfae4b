"""Serial correlation of the residuals and the AR(1) correction of the uncertainty
(``tropism._fit._serial`` and ``fit_least_squares(errors="ar1")``): exact values on
constructed sequences, and the coverage of the corrected intervals under AR(1) noise."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tropism._fit import Parameter, ar1_inflation, fit_least_squares, serial_correlation

T = np.linspace(0.05, 6.0, 200)
TRUTH = (2.0, 1.5)


def rise(x):
    return x[0] * (1.0 - np.exp(-T / x[1]))


def params():
    return [Parameter("A", 0.1, 10.0), Parameter("tau", 0.05, 20.0)]


def ar1_noise(rng, n: int, rho: float, scale: float) -> np.ndarray:
    """A stationary AR(1) series e_k = rho e_{k-1} + w_k, w ~ N(0, scale^2)."""
    e = np.empty(n)
    e[0] = rng.normal(0.0, scale / math.sqrt(1 - rho ** 2))
    w = rng.normal(0.0, scale, n)
    for k in range(1, n):
        e[k] = rho * e[k - 1] + w[k]
    return e


def test_serial_correlation_exact_values():
    """(1, -1, 1, ...) of even length n: mean 0, lag-1 sum -(n - 1), sum of squares n;
    replicates at a time are averaged first (the same value); two blocks take no lag
    across their boundary; a ramp gives sum c_k c_(k+1) / sum c_k^2 of its centred
    values; fewer than 3 times give nan."""
    n = 10
    alt = np.array([(-1.0) ** k for k in range(n)])
    assert serial_correlation(alt) == pytest.approx(-(n - 1) / n, abs=1e-15)
    t = np.repeat(np.arange(n), 2)
    noisy_pairs = np.repeat(alt, 2) + np.tile([0.3, -0.3], n)  # replicates average out
    assert serial_correlation(noisy_pairs, t) == pytest.approx(-(n - 1) / n, abs=1e-15)
    both = np.concatenate([alt, alt])
    blocks = np.repeat([0, 1], n)
    assert serial_correlation(both, np.tile(np.arange(n), 2), blocks) == pytest.approx(
        -(n - 1) / n, abs=1e-15)
    c = np.arange(n) - (n - 1) / 2
    assert serial_correlation(np.arange(float(n))) == pytest.approx(
        float(c[1:] @ c[:-1] / (c @ c)), abs=1e-15)
    assert math.isnan(serial_correlation(np.array([1.0, 2.0])))


def test_ar1_inflation():
    assert ar1_inflation(0.5) == pytest.approx(3.0)
    assert ar1_inflation(-0.3) == 1.0 and ar1_inflation(float("nan")) == 1.0
    assert ar1_inflation(1.0) == pytest.approx((1 + 0.999) / (1 - 0.999))


def test_ar1_standard_errors_are_the_iid_ones_inflated(rng):
    """errors = 'ar1' keeps the estimate and multiplies every standard error by
    sqrt((1 + rho)/(1 - rho)) (rho the residuals' lag-1 autocorrelation), and reports
    both; with independent noise the factor stays near 1 (rho ~ N(0, 1/n): |rho| < 0.25
    is 3.5 SD)."""
    y = rise(TRUTH) + ar1_noise(rng, T.size, 0.7, 0.03)
    a = fit_least_squares(rise, y, params(), profile=False)
    b = fit_least_squares(rise, y, params(), profile=False, errors="ar1")
    assert np.allclose(a.x, b.x, rtol=1e-10)
    f = math.sqrt(ar1_inflation(b.autocorr))
    assert b.autocorr > 0.5 and f > 2
    for k in ("A", "tau"):
        assert b.params[k].stderr == pytest.approx(a.params[k].stderr * f, rel=1e-12)
        assert b.params[k].stderr_iid == pytest.approx(a.params[k].stderr, rel=1e-12)
        assert a.params[k].stderr_ar1 == pytest.approx(b.params[k].stderr, rel=1e-12)
    assert b.n_eff == pytest.approx(T.size / f ** 2)
    c = fit_least_squares(rise, rise(TRUTH) + rng.normal(0, 0.03, T.size), params(),
                          profile=False, errors="ar1")
    assert abs(c.autocorr) < 0.25


# Coverage of 100 replicates: binomial SE ~2.2% at 0.95. The AR(1) correction rests on an
# estimated rho, biased low by ~(1 + 3 rho)/n plus the fit's own pull (measured mean 0.76
# for rho = 0.8, n = 200): its intervals undercover by a few percent (0.85-0.92 measured
# over seeds), so they are held to >= 0.80 (about 4 SE below 0.89) and to beating the
# independent-error intervals, which cover ~0.5.
AR1_MIN_COVERAGE = 0.80
IID_MAX_COVERAGE = 0.75


def test_ar1_intervals_cover_under_ar1_noise():
    """AR(1) noise, rho = 0.8, n = 200: over 100 replicates the iid Wald intervals of A
    cover the truth at most 75% of the time, the AR(1)-inflated Wald and profile ones at
    least 80%."""
    rng = np.random.default_rng(1)
    hits = {"iid": 0, "ar1": 0, "profile_ar1": 0}
    for _ in range(100):
        y = rise(TRUTH) + ar1_noise(rng, T.size, 0.8, 0.03)
        s = fit_least_squares(rise, y, params(), errors="ar1")
        pe = s.params["A"]
        hits["iid"] += pe.wald95_iid[0] <= TRUTH[0] <= pe.wald95_iid[1]
        hits["ar1"] += pe.wald95_ar1[0] <= TRUTH[0] <= pe.wald95_ar1[1]
        hits["profile_ar1"] += pe.ci95[0] <= TRUTH[0] <= pe.ci95[1]
    rates = {k: v / 100 for k, v in hits.items()}
    print("\nAR(1) noise rho 0.8, coverage of A:", rates)
    assert rates["iid"] <= IID_MAX_COVERAGE
    assert rates["ar1"] >= AR1_MIN_COVERAGE and rates["profile_ar1"] >= AR1_MIN_COVERAGE


def test_trust_says_which_intervals_to_use():
    """The summary's advice follows the residuals' lag-1 autocorrelation against
    2/sqrt(m), m the distinct times: independent noise -> the profile intervals; AR(1)
    noise with rho = +0.8 -> too narrow, errors = 'ar1'; rho = -0.6 -> conservative."""
    from tropism._fit._report import trust_text

    rng = np.random.default_rng(5)
    texts = {}
    for rho in (0.0, 0.8, -0.6):
        y = rise(TRUTH) + ar1_noise(rng, T.size, rho, 0.03)
        texts[rho] = trust_text(fit_least_squares(rise, y, params(), profile=False))
    assert "look independent" in texts[0.0] and "use ci95" in texts[0.0]
    assert "too narrow" in texts[0.8] and "errors = 'ar1'" in texts[0.8]
    assert "too wide" in texts[-0.6]
    # without profiles the ci95 column is the Wald interval, and the advice says so
    for rho in (0.0, -0.6):
        assert "Wald interval" in texts[rho] and "profile likelihood" not in texts[rho]
    y = rise(TRUTH) + ar1_noise(rng, T.size, 0.0, 0.03)
    profiled = trust_text(fit_least_squares(rise, y, params(), profile=True))
    assert "use ci95 (profile likelihood)" in profiled
    # every datum at one time: no lag-1 autocorrelation (it said "nan ... the residuals
    # look independent (... within 2/sqrt(1) = 2.00 of 0)")
    from tropism._fit._report import stats_text

    one = fit_least_squares(lambda v: np.full(6, v[0]), 1.0 + 0.1 * rng.normal(size=6),
                            [params()[0]], profile=False, times=np.ones(6))
    assert np.isnan(one.autocorr)
    assert "cannot be checked" in trust_text(one) and "look independent" not in \
        trust_text(one)
    assert "nan" not in stats_text(one)


def test_serial_count_counts_distinct_times_per_block():
    from tropism._fit._serial import serial_count

    t = np.array([0.0, 0.0, 1.0, 2.0, 0.0, 1.0])
    assert serial_count(6) == 6
    assert serial_count(6, t) == 3
    assert serial_count(6, t, np.array([0, 0, 0, 0, 1, 1])) == 5
