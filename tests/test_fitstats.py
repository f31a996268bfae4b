"""The least-squares engine behind ``tropism fit`` (``tropism/_fit/``), checked as
statistics: recovery of known parameters, coverage of the 95% intervals over replicates,
non-identifiability, the covariance of weighted and log-scale fits against closed forms,
robust losses, and bad input refused with the key named.

Every model here is cheap and closed form; the truth is known, the noise Gaussian and
seeded, so each check is deterministic.
"""

from __future__ import annotations

import json
import math
import pickle
import re
import time

import numpy as np
import pytest
from scipy import stats

from tropism._fit import FitError, Parameter, fit_least_squares

# Coverage over R replicates: the binomial standard error of a 95% rate is
# sqrt(0.95 * 0.05 / R) ~ 2.2% for R = 100; the accepted range [0.90, 0.99] is about
# -2.3 and +1.8 of those standard errors (a calibrated method falls outside ~1% of the time).
N_REPLICATES = 100
COVERAGE_RANGE = (0.90, 0.99)
# Recovery: an estimate within this many of its standard errors of the truth (a Gaussian
# estimator misses it with probability 0.3% per parameter).
N_SE = 3.0
# Optimiser agreement between two fits of the same minimum: least_squares' ftol/xtol are
# 1e-8 (relative), so two runs agree to ~1e-7; 1e-5 leaves room for different paths.
OPT_RTOL = 1e-5
# Standard errors from a forward-difference Jacobian against a closed form: the difference
# of a linear model is exact up to round-off (~1e-8 relative).
FD_RTOL = 1e-6


def rise(t):
    """``y = A (1 - exp(-t / tau))``, values ``(A, tau)``."""
    return lambda x: x[0] * (1.0 - np.exp(-t / x[1]))


class Rise:
    """The same model as a top-level (picklable) object, as a Dask worker needs it."""

    def __init__(self, t):
        self.t = t

    def __call__(self, x):
        return x[0] * (1.0 - np.exp(-self.t / x[1]))


T = np.linspace(0.25, 6.0, 25)
TRUTH = {"A": 2.0, "tau": 1.5}
NOISE = 0.08


def rise_params(log_tau=False):
    return [Parameter("A", 0.1, 10.0), Parameter("tau", 0.05, 20.0, log=log_tau)]


def noisy(rng, t=T, noise=NOISE):
    return rise(t)([TRUTH["A"], TRUTH["tau"]]) + rng.normal(0.0, noise, t.size)


# -- (a) recovery -------------------------------------------------------------------------

def test_recovery_within_standard_errors(rng):
    """A(1 - exp(-t/tau)) with Gaussian noise: the fit returns A and tau within 3 standard
    errors, the residual scale estimates the noise, and the profile interval holds the
    estimate and (nearly symmetric for this mild nonlinearity) matches the Wald one."""
    y = noisy(rng)
    fs = fit_least_squares(rise(T), y, rise_params(), starts=3)
    assert fs.converged and fs.identifiable and fs.rank == 2
    for k, truth in TRUTH.items():
        pe = fs.params[k]
        z = (pe.value - truth) / pe.stderr
        assert abs(z) < N_SE, f"{k}: {pe.value:.4g} is {z:.2f} SE from {truth}"
        lo, hi = pe.ci95
        assert lo < pe.value < hi
        # profile vs Wald: equal for a linear model; here the curvature is mild (their
        # ends differ by a small fraction of the width)
        assert np.allclose(pe.ci95, pe.wald95, atol=0.15 * (hi - lo))
    # s^2 = SSR/(n-p) estimates the noise variance: its relative SE is sqrt(2/dof) ~ 0.3
    assert abs(fs.sigma_hat / NOISE - 1.0) < 3 * math.sqrt(1 / (2 * fs.dof))
    assert 0.95 < fs.r2 < 1.0
    assert fs.n == T.size and fs.dof == T.size - 2


def test_profile_interval_is_where_the_deviance_reaches_the_quantile(rng):
    """profile_test = "lr": at each reported ci95 end, re-minimising the other parameter
    by hand gives ``n log(SSR/SSR_min)`` = chi2(1) 95% quantile (the crossing is
    located, not read off a grid); tolerance: the pchip interpolation after one
    refinement, 1e-3 of 3.84."""
    from scipy.optimize import least_squares

    y = noisy(rng)
    m = rise(T)
    fs = fit_least_squares(m, y, rise_params(), profile_test="lr")
    q = stats.chi2.ppf(0.95, 1)
    for i, k in enumerate(("A", "tau")):
        for end in fs.params[k].ci95:
            def r(z, end=end, i=i):
                x = [z[0], end] if i == 1 else [end, z[0]]
                return m(x) - y

            other = fs.x[1 - i]
            ssr = float(np.sum(least_squares(r, [other]).fun ** 2))
            assert abs(fs.n * math.log(ssr / fs.ssr) - q) < 1e-3 * q


# -- (b) coverage -------------------------------------------------------------------------

def _coverage(known_sigma: bool, seed: int, replicates: int):
    """Coverage rates of the profile and Wald intervals, and of the oracle: the exact
    interval of the linearised model at the truth with the noise known, on the same noise
    draws (how lucky the draws themselves are)."""
    rng = np.random.default_rng(seed)
    truth = np.array([TRUTH["A"], TRUTH["tau"]])
    e = np.exp(-T / truth[1])
    J = np.column_stack([1.0 - e, -truth[0] * e * T / truth[1] ** 2])
    oracle_se = NOISE * np.sqrt(np.diag(np.linalg.inv(J.T @ J)))
    oracle_P = np.linalg.solve(J.T @ J, J.T)
    hits = {"profile": np.zeros(2), "wald": np.zeros(2), "oracle": np.zeros(2)}
    for _ in range(replicates):
        noise = rng.normal(0.0, NOISE, T.size)
        y = rise(T)(truth) + noise
        fs = fit_least_squares(rise(T), y, rise_params(),
                               sigma=NOISE if known_sigma else None)
        for i, k in enumerate(("A", "tau")):
            lo, hi = fs.params[k].ci95
            hits["profile"][i] += lo <= truth[i] <= hi
            lo, hi = fs.params[k].wald95
            hits["wald"][i] += lo <= truth[i] <= hi
        hits["oracle"] += np.abs(oracle_P @ noise) <= 1.959964 * oracle_se
    return {kind: h / replicates for kind, h in hits.items()}


def _report(rates, known_sigma, replicates, elapsed):
    print(f"\ncoverage ({'known' if known_sigma else 'estimated'} sigma, {replicates} "
          f"replicates, {elapsed:.1f} s): "
          + ", ".join(f"{kind} A {r[0]:.3f} tau {r[1]:.3f}" for kind, r in rates.items()))


@pytest.mark.parametrize("known_sigma", [False, True], ids=["sigma-estimated", "sigma-known"])
def test_coverage_of_95_intervals(known_sigma):
    """Over 100 seeded replicates of A(1 - exp(-t/tau)) + N(0, 0.08^2) (n = 25), the 95%
    profile-likelihood and Wald intervals of A and tau each cover the truth 90-99% of the
    time; with the noise estimated, the deviance is n log(SSR/SSR_min) and Wald uses
    Student's t(n - p), with it known chi2 - chi2_min and the normal quantile. The seed is
    the suite's (conftest, 20201). ~2 s on a free core: the time is printed, not
    asserted (a wall-clock bound fails on a loaded machine, not on slow code)."""
    t0 = time.perf_counter()
    rates = _coverage(known_sigma, 20201, N_REPLICATES)
    elapsed = time.perf_counter() - t0
    _report(rates, known_sigma, N_REPLICATES, elapsed)
    for kind in ("profile", "wald"):
        for k, rate in zip(("A", "tau"), rates[kind], strict=True):
            assert COVERAGE_RANGE[0] <= rate <= COVERAGE_RANGE[1], \
                f"{kind} interval of {k} covers {rate:.2f} (oracle {rates['oracle']})"


@pytest.mark.slow
@pytest.mark.parametrize("known_sigma", [False, True], ids=["sigma-estimated", "sigma-known"])
def test_coverage_of_95_intervals_1000(known_sigma):
    """The same over 1000 replicates: binomial SE 0.7%, so the rates must lie in
    [0.93, 0.97] (-2.9 / +2.9 SE; for the profile with estimated sigma the
    likelihood-ratio interval is known to undercover slightly at n = 25: for a linear
    model its level is P(|t_23| < sqrt(23 (exp(3.84/25) - 1))) = 0.937)."""
    rates = _coverage(known_sigma, 1, 1000)
    _report(rates, known_sigma, 1000, math.nan)
    for kind in ("profile", "wald"):
        for k, rate in zip(("A", "tau"), rates[kind], strict=True):
            assert 0.93 <= rate <= 0.97, f"{kind} interval of {k} covers {rate:.3f}"


# -- (c) non-identifiability ---------------------------------------------------------------

def test_product_only_is_flagged_and_the_product_is_determined(rng):
    """``y = a b (1 - exp(-t/tau))``: only ``c = a b`` enters. ``a`` and ``b`` are flagged
    (Jacobian rank 2 < 3, profiles flat inside bounds chosen so that ``b = c/a`` stays
    feasible), their ci95 are the bounds; ``tau`` stays identifiable; and the estimable
    combination ``log a + log b`` has, from the pseudo-inverse covariance, the variance of
    ``log c`` in the identifiable reparameterisation (FD_RTOL on rank-revealing noise)."""
    t = T
    y = 2.0 * (1.0 - np.exp(-t / 1.5)) + rng.normal(0.0, NOISE, t.size)

    def model(x):
        return x[0] * x[1] * (1.0 - np.exp(-t / x[2]))

    ps = [Parameter("a", 0.5, 4.0, log=True), Parameter("b", 0.1, 10.0, log=True),
          Parameter("tau", 0.05, 20.0)]
    # (the lr cut-off does not depend on p: the 3- and 2-parameter intervals compare)
    fs = fit_least_squares(model, y, ps, profile_test="lr")
    ref = fit_least_squares(rise(t), y, [Parameter("c", 0.1, 10.0, log=True),
                                         Parameter("tau", 0.05, 20.0)], profile_test="lr")
    assert fs.rank == 2
    c_hat = fs.x[0] * fs.x[1]
    for k in ("a", "b"):
        pe = fs.params[k]
        assert not pe.identifiable
        assert "rank 2 < 3" in pe.reason
        assert math.isinf(pe.stderr)
    # a's profile is flat across its range (b = c/a stays inside b's); b's closes where a
    # reaches its bounds, b ~ c/4 and c/0.5: bounds, not data, and the rank flag says so
    assert "profile flat" in fs.params["a"].reason
    assert fs.params["a"].ci95 == (0.5, 4.0)
    assert fs.params["b"].ci95[0] < c_hat / 4 and fs.params["b"].ci95[1] > c_hat / 0.5
    assert fs.params["tau"].identifiable, fs.params["tau"].reason
    assert c_hat == pytest.approx(ref.x[0], rel=OPT_RTOL)
    w = np.array([1.0, 1.0, 0.0])
    var_log_c = float(w @ fs.cov_internal @ w)
    assert var_log_c == pytest.approx(ref.cov_internal[0, 0], rel=1e-3)
    assert fs.params["tau"].stderr == pytest.approx(ref.params["tau"].stderr, rel=1e-3)
    assert fs.params["tau"].ci95 == pytest.approx(ref.params["tau"].ci95, rel=1e-3)
    assert json.dumps(fs.to_json(), allow_nan=False)  # inf stderr -> null


def test_strong_correlation_is_flagged(rng):
    """Data only in the early, nearly linear part (t << tau) of A(1 - exp(-t/tau)) fix
    A/tau but hardly A and tau apart: |correlation| > 0.99 is reported as the reason."""
    t = np.linspace(0.01, 0.3, 20)
    y = rise(t)([2.0, 3.0]) + rng.normal(0.0, 0.002, t.size)
    fs = fit_least_squares(rise(t), y, rise_params(), profile=False)
    assert abs(fs.correlation[0, 1]) > 0.99
    for k in ("A", "tau"):
        assert not fs.params[k].identifiable
        assert "correlation" in fs.params[k].reason


# -- (d) log scale, sigma, replicates, robust losses --------------------------------------

def test_log_scale_delta_method_and_profile_invariance(rng):
    """Fitting tau on a log scale reaches the same optimum; its standard error by the delta
    method (se = tau se_log) equals the linear-scale one (the Jacobians differ by the
    factor d tau / d log tau exactly); the profile interval, a likelihood level set, does
    not depend on the parameterisation (tolerance: the crossing interpolation, 1e-4)."""
    y = noisy(rng)
    lin = fit_least_squares(rise(T), y, rise_params(log_tau=False))
    log = fit_least_squares(rise(T), y, rise_params(log_tau=True))
    assert log.x == pytest.approx(lin.x, rel=OPT_RTOL)
    assert log.params["tau"].stderr == pytest.approx(lin.params["tau"].stderr, rel=1e-4)
    assert log.params["tau"].ci95 == pytest.approx(lin.params["tau"].ci95, rel=1e-4)
    assert log.cov_internal[1, 1] == pytest.approx(
        lin.cov[1, 1] / lin.x[1] ** 2, rel=1e-4)
    # the Wald interval of a log parameter is exp(log tau +- q se_log): asymmetric
    lo, hi = log.params["tau"].wald95
    assert hi - log.x[1] > log.x[1] - lo


def test_sigma_weights_give_the_weighted_covariance(rng):
    """A straight line ``y = a + b t`` with known, unequal sigma: the standard errors equal
    the closed form ``sqrt(diag((X^T W X)^-1))``, ``W = diag(1/sigma^2)`` (no s^2
    rescaling), and AIC/BIC are chi2 + 2p, chi2 + p log n."""
    t = np.linspace(0.0, 5.0, 40)
    sigma = 0.05 + 0.1 * t
    y = 1.0 + 0.5 * t + rng.normal(0.0, sigma)
    fs = fit_least_squares(lambda x: x[0] + x[1] * t, y,
                           [Parameter("a", -10, 10), Parameter("b", -10, 10)], sigma=sigma)
    X = np.column_stack([np.ones_like(t), t])
    cov = np.linalg.inv(X.T @ (X / sigma[:, None] ** 2))
    assert fs.cov == pytest.approx(cov, rel=FD_RTOL)
    beta = cov @ (X.T @ (y / sigma ** 2))
    assert fs.x == pytest.approx(beta, rel=OPT_RTOL)
    chi2 = float(np.sum(((y - X @ beta) / sigma) ** 2))
    assert fs.chi2 == pytest.approx(chi2, rel=OPT_RTOL)
    assert fs.aic == pytest.approx(chi2 + 4, rel=OPT_RTOL)
    assert fs.bic == pytest.approx(chi2 + 2 * math.log(t.size), rel=OPT_RTOL)


def test_reduced_chi_square_near_one_with_the_right_sigma(rng):
    """Heteroscedastic noise of known sigma on the nonlinear rise: chi2/dof is within 3 of
    its standard deviations sqrt(2/dof) of 1; with sigma set 2x too small it is ~4, the
    tell-tale of understated errors."""
    t = np.linspace(0.1, 8.0, 120)
    sigma = 0.02 + 0.03 * t / 8
    y = rise(t)([2.0, 1.5]) + rng.normal(0.0, sigma)
    fs = fit_least_squares(rise(t), y, rise_params(), sigma=sigma)
    assert abs(fs.reduced_chi2 - 1.0) < 3 * math.sqrt(2 / fs.dof)
    under = fit_least_squares(rise(t), y, rise_params(), sigma=sigma / 2, profile=False)
    assert under.reduced_chi2 == pytest.approx(4 * fs.reduced_chi2, rel=OPT_RTOL)
    # understated sigma: standard errors half as large (no s^2 rescaling with sigma)
    assert under.params["A"].stderr == pytest.approx(fs.params["A"].stderr / 2, rel=1e-4)
    # and the trust line says so (it said "use ci95" whatever chi^2 said); the right
    # sigmas (P > 1e-3 either side, as here) leave it quiet, overstated ones are named
    from tropism._fit._report import trust_text

    assert "sigma column" not in trust_text(fs)
    assert "larger than the sigma column says" in trust_text(under)
    assert re.search(r"too narrow, ~(1\.9|2|2\.1)x", trust_text(under))  # (sqrt(4 chi2/dof))
    over = fit_least_squares(rise(t), y, rise_params(), sigma=sigma * 2, profile=False)
    assert "smaller than the sigma column says" in trust_text(over)


def test_gaussian_aic_matches_the_likelihood(rng):
    """Without sigma, AIC = n log(SSR/n) + 2(p + 1) is -2 log L + 2k at the maximum-
    likelihood noise variance SSR/n, less the data-only constant n (log 2 pi + 1):
    checked against scipy's normal log-density of the residuals."""
    y = noisy(rng)
    fs = fit_least_squares(rise(T), y, rise_params(), profile=False)
    n, k = fs.n, fs.p + 1
    m2ll = -2 * np.sum(stats.norm.logpdf(fs.residuals, 0.0, math.sqrt(fs.ssr / n)))
    const = n * (math.log(2 * math.pi) + 1)
    assert fs.aic + const == pytest.approx(m2ll + 2 * k, rel=1e-12)
    assert fs.bic + const == pytest.approx(m2ll + k * math.log(n), rel=1e-12)


def test_replicates_fit_the_means(rng):
    """Four replicates at every t (repeated t rows): with equal weights the estimate is the
    fit to the per-t means, and n, dof count the rows."""
    reps = 4
    tt = np.repeat(T, reps)
    y = noisy(rng, tt)
    fs = fit_least_squares(rise(tt), y, rise_params())
    mean = fit_least_squares(rise(T), y.reshape(-1, reps).mean(axis=1), rise_params())
    assert fs.x == pytest.approx(mean.x, rel=OPT_RTOL)
    assert fs.n == reps * T.size and fs.dof == reps * T.size - 2
    # the replicate fit knows the noise better (s from 98 dof) and its SE is ~1/2 that of a
    # single series; the means' fit gives the same SE up to the s estimates' scatter
    assert fs.params["A"].stderr == pytest.approx(mean.params["A"].stderr, rel=0.5)


def test_robust_loss_resists_outliers(rng):
    """One gross outlier near the plateau (+3, ~40 sigma): the linear fit of A is pulled
    off the truth by more than 3 of the robust fit's SE (and its own SE balloons), soft_l1
    (f_scale = noise) stays within 3 SE; its covariance is the M-estimator's sandwich and
    its profile interval (robust drop-in-dispersion) is within a factor 1.5 of its Wald
    interval's width. (With several outliers on one side a bounded-influence loss keeps
    a bias of order f_scale x their share: a single draw with 3 of 25 at +12 sigma put
    soft_l1 at 1.9 SE; cauchy, redescending, does better.)"""
    y = noisy(rng)
    y[22] += 3.0
    lin = fit_least_squares(rise(T), y, rise_params(), profile=False)
    rob = fit_least_squares(rise(T), y, rise_params(), loss="soft_l1", f_scale=NOISE)
    assert abs(lin.x[0] - TRUTH["A"]) > N_SE * rob.params["A"].stderr
    for k, truth in TRUTH.items():
        pe = rob.params[k]
        assert abs(pe.value - truth) < N_SE * pe.stderr, (k, pe.value, pe.stderr)
        assert pe.ci95[0] < truth < pe.ci95[1]
        width, wald = pe.ci95[1] - pe.ci95[0], pe.wald95[1] - pe.wald95[0]
        assert 1 / 1.5 < width / wald < 1.5, (k, pe.ci95, pe.wald95)
    assert "sandwich" in rob.covariance


@pytest.mark.slow
def test_robust_sandwich_standard_error_matches_the_scatter():
    """Over 100 replicates with 3 outliers each, the mean sandwich standard error of A is
    the scatter of the soft_l1 estimates to within 3 standard errors of an SD estimate
    (relative SE 1/sqrt(2(R - 1)) ~ 7%)."""
    rng = np.random.default_rng(11)
    est, se = [], []
    for _ in range(N_REPLICATES):
        y = noisy(rng)
        y[rng.choice(T.size, 3, replace=False)] += 1.5
        fs = fit_least_squares(rise(T), y, rise_params(), loss="soft_l1", f_scale=NOISE,
                               profile=False)
        est.append(fs.x[0])
        se.append(fs.params["A"].stderr)
    ratio = np.mean(se) / np.std(est, ddof=1)
    assert abs(ratio - 1.0) < 3 / math.sqrt(2 * (N_REPLICATES - 1)), ratio


# -- multi-start and the pluggable map ----------------------------------------------------

def test_multistart_finds_the_global_minimum(rng):
    """A damped sine's frequency has many local minima in [0.5, 10]: from the middle of the
    range one start ends in a local one, 8 Latin hypercube / Sobol starts find omega = 3
    within 3 SE; every start is reported."""
    t = np.linspace(0.0, 10.0, 80)

    def model(x):
        return np.exp(-t / 6.0) * np.sin(x[0] * t)

    y = model([3.0]) + rng.normal(0.0, 0.05, t.size)
    p = [Parameter("omega", 0.5, 10.0)]
    one = fit_least_squares(model, y, p, profile=False)
    assert abs(one.x[0] - 3.0) > 0.5  # the middle (5.25) leads to a local minimum
    for sampler in ("lhs", "sobol"):
        fs = fit_least_squares(model, y, p, starts=8, sampler=sampler, seed=3)
        assert len(fs.starts) == 8
        assert fs.cost == pytest.approx(min(s.cost for s in fs.starts))
        assert abs(fs.x[0] - 3.0) < N_SE * fs.params["omega"].stderr
        assert len({round(s.value[0], 3) for s in fs.starts}) > 1  # minima differ


def _pickling_map(func, tasks):
    """What a process pool or Dask does to the work: every task and result pickled."""
    return [pickle.loads(pickle.dumps(func(pickle.loads(pickle.dumps(task)))))
            for task in tasks]


def test_work_is_picklable_and_the_map_does_not_change_the_answer(rng):
    y = noisy(rng)
    a = fit_least_squares(Rise(T), y, rise_params(), starts=3)
    b = fit_least_squares(Rise(T), y, rise_params(), starts=3, map=_pickling_map)
    assert b.x == pytest.approx(a.x, rel=1e-12)
    assert b.params["tau"].ci95 == pytest.approx(a.params["tau"].ci95, rel=1e-12)
    assert b.nfev_total == a.nfev_total


def test_fit_json_has_the_contract_shape(rng):
    fs = fit_least_squares(rise(T), noisy(rng), rise_params())
    d = json.loads(json.dumps(fs.to_json(), allow_nan=False))
    # the contract's keys, and the serial correlation the uncertainty rests on
    assert set(d) == {"params", "r2", "rmse", "n", "dof", "aic", "bic", "nfev", "converged",
                      "correlation", "autocorr", "errors"}
    assert d["errors"] == "iid" and abs(d["autocorr"]) < 1
    assert list(d["params"]) == ["A", "tau"]
    for v in d["params"].values():
        assert set(v) == {"value", "stderr", "ci95", "identifiable"}
    assert np.shape(d["correlation"]) == (2, 2)
    assert json.dumps(fs.to_json(detail=True), allow_nan=False)


def test_failing_start_is_reported_not_fatal(rng):
    """A model that raises in part of the box fails the starts there, not the fit."""
    y = noisy(rng)

    def model(x):
        if x[1] > 10:
            raise RuntimeError("unstable")
        return rise(T)(x)

    fs = fit_least_squares(model, y, [Parameter("A", 0.1, 10), Parameter("tau", 0.05, 20)],
                           starts=6, profile=False)
    failed = [s for s in fs.starts if s.status == -2]
    assert failed and all("unstable" in s.message for s in failed)
    assert abs(fs.x[1] - TRUTH["tau"]) < N_SE * fs.params["tau"].stderr


# -- (e) bad input ------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, key", [
    ({"key": "C", "lower": 1.0, "upper": 1.0}, "C"),
    ({"key": "C", "lower": 2.0, "upper": 1.0}, "C"),
    ({"key": "xi", "lower": 0.0, "upper": 1.0, "log": True}, "xi"),
    ({"key": "xi", "lower": -1.0, "upper": 1.0, "log": True}, "xi"),
    ({"key": "C", "lower": 0.0, "upper": 1.0, "start": 2.0}, "C"),
    ({"key": "C", "lower": 0.0, "upper": math.nan}, "C"),
    ({"key": "C", "lower": -math.inf, "upper": 1.0}, "C"),
    ({"key": "C", "lower": 0.0, "upper": 1.0, "start": math.nan}, "C"),
    ({"key": "C", "lower": "a", "upper": 1.0}, "C"),
])
def test_bad_parameter_is_refused_naming_the_key(kwargs, key):
    with pytest.raises(FitError) as err:
        Parameter(**kwargs)
    assert err.value.key == key and str(err.value).startswith(f"{key}: ")
    assert isinstance(err.value, ValueError)


@pytest.mark.parametrize("change, key", [
    ({"params": [Parameter("A", 0, 1), Parameter("A", 0, 2)]}, "A"),
    ({"params": []}, "param"),
    ({"data": [1.0, math.nan, 2.0, 3.0]}, "data"),
    ({"data": [1.0]}, "data"),
    ({"data": [1.0, 3e12, 2.0, 3.0]}, "data"),  # beyond twice the data file's 1e12
    ({"sigma": [1.0, 0.0, 1.0, 1.0]}, "sigma"),
    ({"sigma": [1.0, 1e-13, 1.0, 1.0]}, "sigma"),  # outside the file's [1e-12, 1e12]
    ({"sigma": 2e12}, "sigma"),
    ({"sigma": [1.0, 1.0]}, "sigma"),
    ({"loss": "l2"}, "loss"),
    ({"f_scale": 0.0}, "f_scale"),
    ({"starts": 0}, "starts"),
    ({"sampler": "grid"}, "sampler"),
    ({"options": {"bounds": (0, 1)}}, "bounds"),
    ({"model": lambda x: np.zeros(3)}, "model"),
])
def test_bad_fit_input_is_refused_naming_the_key(change, key):
    args = {"model": lambda x: x[0] * np.arange(4.0), "data": [0.0, 1.0, 2.0, 3.0],
            "params": [Parameter("A", 0, 2)]}
    args.update(change)
    model, data, params = args.pop("model"), args.pop("data"), args.pop("params")
    with pytest.raises(FitError) as err:
        fit_least_squares(model, data, params, **args)
    assert err.value.key == key


def test_profile_of_a_linear_model_is_the_exact_t_interval(rng):
    """For ``y = a + b t`` (linear in the parameters) the profile deviances are exact
    functions of the t statistic: the ``"f"`` interval, ``(n-p)(SSR/SSR_min - 1) =
    F(1, n-p)_0.95``, is the Student-t (Wald) interval; the ``"lr"`` one,
    ``n log(SSR/SSR_min) = chi2(1)_0.95``, is it scaled by
    ``sqrt((n-p)(exp(q/n) - 1)) / t_0.975`` (slightly narrower: 0.937 coverage at n = 25).
    Tolerance: the crossing's interpolation, 1e-4 of the width."""
    t = np.linspace(0.0, 5.0, 25)
    y = 1.0 + 0.5 * t + rng.normal(0.0, 0.3, t.size)
    ps = [Parameter("a", -10, 10), Parameter("b", -10, 10)]
    f = fit_least_squares(lambda x: x[0] + x[1] * t, y, ps, profile_test="f")
    lr = fit_least_squares(lambda x: x[0] + x[1] * t, y, ps, profile_test="lr")
    default = fit_least_squares(lambda x: x[0] + x[1] * t, y, ps)  # "f": the t interval
    assert all(default.params[k].ci95 == f.params[k].ci95 for k in ("a", "b"))
    dof, q = t.size - 2, stats.chi2.ppf(0.95, 1)
    shrink = math.sqrt(dof * (math.exp(q / t.size) - 1.0)) / stats.t.ppf(0.975, dof)
    for k in ("a", "b"):
        pe = f.params[k]
        width = pe.wald95[1] - pe.wald95[0]
        assert pe.ci95 == pytest.approx(pe.wald95, abs=1e-4 * width)
        half = np.array(lr.params[k].ci95) - pe.value
        assert half == pytest.approx((np.array(pe.wald95) - pe.value) * shrink, rel=1e-4)


def test_autocorrelated_residuals_are_flagged(rng):
    """AR(1) noise (rho = 0.9) on a time series: the lag-1 autocorrelation of the
    residuals is estimated (within 0.2 of 0.9: its scatter at n = 200 is ~0.03, plus the
    fit's own bias) and the fit warns that its uncertainties are too narrow; white noise
    gives |lag-1| < 0.2 (~3/sqrt(n)) and no warning."""
    t = np.linspace(0.1, 8.0, 200)
    e = np.empty(t.size)
    e[0] = rng.normal()
    for i in range(1, t.size):
        e[i] = 0.9 * e[i - 1] + math.sqrt(1 - 0.81) * rng.normal()
    red = fit_least_squares(rise(t), rise(t)([2.0, 1.5]) + 0.05 * e, rise_params(),
                            profile=False)
    assert abs(red.autocorr - 0.9) < 0.2
    assert any("autocorrelated" in w for w in red.warnings)
    white = fit_least_squares(rise(t), noisy(rng, t), rise_params(), profile=False)
    assert abs(white.autocorr) < 0.2
    assert not any("autocorrelated" in w for w in white.warnings)


def test_a_numerical_failure_at_the_optimum_is_a_fit_error():
    """Residuals of 1e155 (data of 1e155 did it; data are now at most 1e12, and a model
    far from its data still does): the SVD of the covariance did not converge, an
    internal LinAlgError (exit 3 through tropism fit); now a FitError naming the fit, as
    when every start fails."""
    y = np.array([0.0, 1.0, 17.0, 24.0, 30.0])
    far = np.array([0.0, 1e155, 0.0, 0.0, 0.0])
    with np.errstate(all="ignore"), pytest.raises(FitError) as info:
        fit_least_squares(lambda v: v[0] * np.arange(5.0) + far, y,
                          [Parameter("a", 0.1, 10.0)], profile=False)
    assert info.value.key == "fit" and "covariance" in info.value.detail


def test_data_the_model_reproduces_exactly_are_refused_without_sigma():
    """Noise-free data from the model itself: the residuals are round-off, the noise scale
    taken from them 0, and the fit reported standard errors of 0 ('certain'), profiles
    that failed on non-finite values and AIC -inf. Without sigma that is refused in one
    line; with sigma the known noise scale gives the intervals."""
    y = rise(T)([TRUTH["A"], TRUTH["tau"]])
    with pytest.raises(FitError, match="fits the data exactly") as info:
        fit_least_squares(rise(T), y, rise_params())
    assert info.value.key == "fit"
    fs = fit_least_squares(rise(T), y, rise_params(), sigma=np.full(T.size, NOISE))
    for k, truth in TRUTH.items():
        pe = fs.params[k]
        assert pe.stderr > 0 and pe.ci95[0] < truth < pe.ci95[1]
    assert math.isfinite(fs.aic)


def test_robust_wald_intervals_take_students_t_without_sigma(rng):
    """A robust loss estimates its scale from the residuals as the linear one does: its
    Wald interval is estimate -+ t(n - p) SE (it took the normal quantile, 4 % narrower
    at n = 25: soft_l1 covered 0.90-0.92); with sigma known, the normal quantile."""
    y = noisy(rng)
    q_t, q_n = stats.t.ppf(0.975, T.size - 2), stats.norm.ppf(0.975)
    fs = fit_least_squares(rise(T), y, rise_params(), loss="soft_l1", f_scale=NOISE,
                           profile=False)
    known = fit_least_squares(rise(T), y, rise_params(), loss="soft_l1", f_scale=1.0,
                              sigma=np.full(T.size, NOISE), profile=False)
    for k in ("A", "tau"):
        for got, q in ((fs, q_t), (known, q_n)):
            lo, hi = got.params[k].wald95
            assert (hi - lo) / 2 == pytest.approx(q * got.params[k].stderr, rel=1e-9)


def test_a_wald_interval_stays_within_the_bounds():
    """tau's truth 1.5 below its lower bound 2: the estimate sits on the bound, and its
    Wald interval reached past it, into values the fit may not take; it is cut there (the
    profile's one-sided interval starts there too)."""
    y = rise(T)([TRUTH["A"], TRUTH["tau"]]) + np.random.default_rng(3).normal(0, NOISE, T.size)
    fs = fit_least_squares(rise(T), y, [Parameter("A", 0.1, 10.0), Parameter("tau", 2.0, 20.0)])
    pe = fs.params["tau"]
    assert pe.value == pytest.approx(2.0, abs=1e-6)
    assert pe.wald95[0] == 2.0 and pe.wald95[1] > 2.0 and pe.ci95[0] == 2.0
