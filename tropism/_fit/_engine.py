"""Bounded nonlinear least squares with the statistics a fit report needs.

A model is a function ``model(values) -> (n,)`` predicting the data ``y`` ``(n,)`` from
parameter values ``(p,)``; the engine minimises ``0.5 sum rho(r_i^2)``,
``r_i = (y_i - model_i) / sigma_i`` (``sigma_i = 1`` when not given), with
:func:`scipy.optimize.least_squares` inside the parameters' bounds, from several starts,
and reports at the optimum:

- standard errors and correlations from the Jacobian (SVD, rank checked);
- profile-likelihood 95% intervals, flat or open profiles flagged non-identifiable;
- goodness of fit: ``R^2``, RMSE, AIC, BIC, reduced chi-square.

The module knows nothing of scenarios: it imports only numpy and scipy. Work that can run
in parallel (the starts, the profile sides) goes through a ``map`` the caller chooses
(builtin ``map``, ``concurrent.futures.Executor.map``, or Dask's ``client.map`` +
``client.gather``); the tasks are top-level, picklable objects.
"""

from __future__ import annotations

import builtins
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from scipy import stats

from coupling import MAX_MAGNITUDE, MIN_POSITIVE

from ._params import FitError, Parameter
from ._problem import _AT_BOUND, _covariance, _fd_jacobian, _multistart, _Problem
from ._profiles import _profiles
from ._serial import ar1_inflation, serial_correlation, serial_count
from ._stats import FitStats, ParamEstimate, goodness

__all__ = ["fit_least_squares", "LOSSES"]

LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")

# A parameter takes part in an unidentified direction when its component in a null
# vector (unit length, normalised coordinates) exceeds this.
_NULL_SHARE = 0.1
# Lag-1 autocorrelation of the residuals above which the fit warns that its independent-
# error uncertainties are too narrow: for n ~ 25-250 independent residuals the lag-1
# estimate scatters by ~1/sqrt(n) < 0.2, so 0.5 is far outside chance.
_AUTOCORR = 0.5


def _check_inputs(data, sigma, params, loss, f_scale, starts, sampler, confidence):
    keys = [p.key for p in params]
    if not params:
        raise FitError("param", "at least one parameter to fit is needed")
    for p in params:
        if not isinstance(p, Parameter):
            raise FitError("param", f"expected Parameter objects, got {type(p).__name__}")
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise FitError(dup[0], "the same key is fitted twice")
    y = np.asarray(data, float).ravel()
    if not np.all(np.isfinite(y)):
        raise FitError("data", f"{int(np.sum(~np.isfinite(y)))} non-finite value(s)")
    # a data file's values are at most MAX_MAGNITUDE (read_data); a relative observable's
    # differences from the first time (tropism._fit._model.prepare) at most twice that
    limit = 2.0 * MAX_MAGNITUDE
    big = np.abs(y) > limit
    if np.any(big):
        raise FitError("data", f"{int(np.sum(big))} value(s) beyond {limit:g} in "
                               f"magnitude (the largest {float(np.max(np.abs(y))):.3g}): the "
                               "squares and products of the residuals would overflow")
    if y.size <= len(params):
        raise FitError("data", f"{y.size} data for {len(params)} parameters: at least "
                               f"{len(params) + 1} needed (dof = n - p > 0)")
    sg = None
    if sigma is not None:
        sg = np.asarray(sigma, float).ravel()
        if sg.size not in (1, y.size):
            raise FitError("sigma", f"{sg.size} values for {y.size} data")
        sg = np.broadcast_to(sg, y.shape).copy()
        if not np.all(np.isfinite(sg) & (sg > 0)):
            raise FitError("sigma", "every sigma must be finite and > 0")
        if not np.all((sg >= MIN_POSITIVE) & (sg <= MAX_MAGNITUDE)):
            raise FitError("sigma", f"every sigma must lie in [{MIN_POSITIVE:g}, "
                                    f"{MAX_MAGNITUDE:g}] (the residuals are divided by it), "
                                    f"got {float(np.min(sg)):.3g} to {float(np.max(sg)):.3g}")
    if loss not in LOSSES:
        raise FitError("loss", f"must be one of {', '.join(LOSSES)}, got {loss!r}")
    if not (math.isfinite(float(f_scale)) and f_scale > 0):
        raise FitError("f_scale", f"must be finite and > 0, got {f_scale!r}")
    if not (isinstance(starts, int | np.integer) and starts >= 1):
        raise FitError("starts", f"must be an integer >= 1, got {starts!r}")
    if sampler not in ("lhs", "sobol"):
        raise FitError("sampler", f"must be 'lhs' or 'sobol', got {sampler!r}")
    if not 0 < confidence < 1:
        raise FitError("confidence", f"must lie in (0, 1), got {confidence!r}")
    return y, sg


# Residuals this small against the data (RMS over the largest |datum|) are round-off: the
# model reproduces the data exactly (measured data never fit to 1e-10).
_EXACT = 1e-10


def _check_not_exact(r: np.ndarray, y: np.ndarray) -> None:
    """Refuse a fit whose unweighted residuals are round-off: with the noise scale taken
    from them (no sigma), every standard error would be 0 and the profiles could not be
    computed (AIC -inf; before, the fit reported them as 'certain')."""
    scale = float(np.max(np.abs(y))) if y.size else 0.0
    rms = float(np.sqrt(np.mean(r * r))) if r.size else 0.0
    if rms <= _EXACT * max(scale, np.finfo(float).tiny):
        raise FitError("fit", f"the model fits the data exactly (RMS residual {rms:.3g} "
                              f"against data up to {scale:.3g}): the noise scale, taken "
                              "from the residuals, is 0, and so would be every standard "
                              "error; give each datum's sigma (a 'sigma' column), or data "
                              "with its noise")


def fit_least_squares(
    model: Callable[[np.ndarray], np.ndarray],
    data: Sequence[float] | np.ndarray,
    params: Sequence[Parameter],
    *,
    sigma: float | Sequence[float] | np.ndarray | None = None,
    loss: str = "linear",
    f_scale: float = 1.0,
    starts: int = 1,
    sampler: str = "lhs",
    seed: int = 0,
    map: Callable[[Callable, Iterable], Iterable] | None = None,
    profile: bool = True,
    profile_test: str = "f",
    confidence: float = 0.95,
    profile_steps: int = 30,
    profile_refine: int = 4,
    corr_max: float = 0.99,
    options: Mapping[str, Any] | None = None,
    errors: str = "iid",
    times: Sequence[float] | np.ndarray | None = None,
    blocks: Sequence | np.ndarray | None = None,
) -> FitStats:
    """Fit ``model(values) ~ data`` by bounded nonlinear least squares.

    Minimises ``sum f_scale^2 rho((r_i / f_scale)^2) / 2``, ``r_i = (model_i - y_i) /
    sigma_i``, with ``scipy.optimize.least_squares`` (trust-region reflective, bounded,
    ``x_scale = "jac"``) in the parameters' internal coordinates (``log`` for log
    parameters), from ``starts`` points; the lowest cost is kept.

    Parameters
    ----------
    model
        ``model(values)`` with ``values`` ``(p,)`` in the order of ``params``, returning
        the prediction ``(n,)`` of every datum (replicates: repeat the prediction).
        Must be picklable when ``map`` sends work to other processes.
    data
        The observations ``y``, ``(n,)``: finite and at most 2e12 in magnitude (a data
        file's values are at most 1e12; a relative observable's differences twice that).
    params
        The fitted parameters.
    sigma
        Standard error of each datum (scalar or ``(n,)``): residuals are weighted by
        ``1/sigma`` and the noise scale is taken as known (``s^2 = 1``). Without it the
        noise variance is estimated as ``s^2 = SSR/(n - p)``. Each in [1e-12, 1e12].
    loss, f_scale
        scipy's loss (``"linear"``, ``"soft_l1"``, ``"huber"``, ``"cauchy"``,
        ``"arctan"``) and its soft threshold in units of the (weighted) residual.
    starts
        Number of optimisations: the user's start (each parameter's ``start``, or the
        middle of its internal range) and ``starts - 1`` points of a scrambled Latin
        hypercube (``sampler = "lhs"``) or Sobol set (``"sobol"``) in the internal box,
        drawn with ``seed``.
    map
        ``map(func, tasks) -> results`` in order; default the builtin. For Dask:
        ``lambda f, xs: client.gather(client.map(f, list(xs), pure=False))``. Used for
        the starts and for the profile sides (``2 p`` independent tasks).
    profile
        Compute profile-likelihood intervals (else ``ci95`` is the Wald interval).
    profile_test
        ``"f"`` (the default): ``(n - p)(SSR_prof / SSR_min - 1)`` against F(1, n - p),
        the Student-t interval for a model linear in the parameters; ``"lr"``: deviance
        ``n log(SSR_prof / SSR_min)`` against the chi-square(1) quantile (3.841 at 95%),
        the likelihood ratio with the noise variance profiled out, asymptotic: narrower
        at small ``n`` (for a linear model in two parameters it covers 0.87 at n = 6,
        0.94 at n = 25; the two agree as n grows). With ``sigma`` the deviance is
        ``chi2_prof - chi2_min`` against chi-square(1) in both cases.
        Robust losses use their cost in place of ``SSR/2`` (an approximate,
        quasi-likelihood interval).
    confidence
        Level of the intervals.
    profile_steps, profile_refine
        Most steps per profile side; most re-optimisations at the interpolated crossing
        (stopping once its deviance is within 1e-3 of the threshold).
    corr_max
        ``|correlation|`` above which both parameters are flagged non-identifiable.
    options
        More ``least_squares`` arguments (``ftol``, ``xtol``, ``gtol``, ``max_nfev``,
        ``diff_step``, ``method``).
    errors
        ``"iid"``: independent errors. ``"ar1"``: AR(1) errors, the uncertainty of the
        independent-error fit inflated by the effective sample size (see Notes). The
        estimate is the same either way; both standard errors are reported.
    times, blocks
        Time and independent stretch (series, component) of each datum, ``(n,)``, for
        the lag-1 autocorrelation of the residuals (:func:`serial_correlation`: in time
        order within each block, replicates averaged); default: the data's order.

    Returns
    -------
    FitStats
        The estimate, its uncertainty and the goodness of fit.

    Notes
    -----
    Covariance at the optimum, from the Jacobian ``J`` ``(n, p)`` of the weighted
    residuals in internal coordinates, through the SVD of ``J`` with normalised columns
    (rank: singular values above 1e-6 of the largest): ``s^2 (J^T J)^+`` (``s^2 =
    SSR/(n - p)``, or 1 with ``sigma``); for robust losses the M-estimator's sandwich
    ``A^+ B A^+ n/(n - p)``, ``A = J^T diag(psi') J``, ``B = J^T diag(psi^2) J``. Values'
    standard errors by the delta method (``se = value * se_log`` for log parameters).
    Wald intervals use Student's t with ``n - p`` degrees of freedom when the noise is
    estimated, the normal quantile with ``sigma`` or a robust loss.

    With ``errors = "ar1"``, ``rho`` the lag-1 autocorrelation of the weighted residuals
    at the optimum and ``phi = (1 + rho)/(1 - rho)`` (1 for ``rho <= 0``), the data count
    as ``n_eff = n / phi`` independent ones: the covariance is multiplied by ``phi`` (the
    standard errors by ``sqrt(phi)``), the Wald intervals use Student's t with
    ``max(n_eff - p, 1)`` degrees of freedom (the normal quantile with ``sigma`` or a
    robust loss), and the profile deviance is divided by ``phi`` and compared with F(1,
    ``max(n_eff - p, 1)``) (chi-square(1) with ``sigma`` or a robust loss). It assumes the
    residuals are a stationary AR(1) process and the Jacobian columns vary slowly along
    the series (see :mod:`tropism._fit._serial`); a systematic misfit is not such a
    process, so the corrected intervals are a better order of magnitude, not exact.

    A parameter is non-identifiable (with the reason given) when its profile does not
    close on a side inside the bounds, when it takes part in a null direction of ``J``,
    or when its correlation with another exceeds ``corr_max`` in absolute value.
    """
    params = list(params)
    y, sg = _check_inputs(data, sigma, params, loss, f_scale, starts, sampler, confidence)
    if profile_test not in ("lr", "f"):
        raise FitError("profile_test", f"must be 'lr' or 'f', got {profile_test!r}")
    if errors not in ("iid", "ar1"):
        raise FitError("errors", f"must be 'iid' or 'ar1', got {errors!r}")
    for name, v in (("times", times), ("blocks", blocks)):
        if v is not None and np.asarray(v).size != y.size:
            raise FitError(name, f"{np.asarray(v).size} values for {y.size} data")
    bad = {"bounds", "loss", "f_scale", "args", "kwargs", "jac"} & set(options or {})
    if bad:
        raise FitError(sorted(bad)[0], "is set by the fit itself, not through options")
    mapper = map if map is not None else builtins.map
    n, p = y.size, len(params)
    pr = _Problem(model, y, sg, params, loss, float(f_scale), options or {})

    reports, best, nfev_total = _multistart(pr, starts, sampler, seed, mapper)
    res, zhat = best["res"], best["z"]
    r = res.fun  # weighted residuals (model - y)/sigma at the optimum
    if loss == "linear":
        J = res.jac
    else:  # scipy's jac is then rescaled by the loss: the raw one is needed
        pr.calls = 0
        rel = (options or {}).get("diff_step") or math.sqrt(np.finfo(float).eps)
        J = _fd_jacobian(pr.residuals, zhat, r, pr.lo, pr.hi, rel)
        nfev_total += pr.calls
    J = np.asarray(J.todense() if hasattr(J, "todense") else J, float)
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(J))):
        raise FitError("fit", "the residuals or their Jacobian at the optimum are not "
                              "finite (data or model values too large for their sigma): "
                              "no uncertainty can be computed")
    if sg is None:
        _check_not_exact(r, y)
    rho = serial_correlation(r, times, blocks)
    phi = ar1_inflation(rho)
    try:
        un = _uncertainty(pr, zhat, J, r, corr_max, confidence, phi, errors == "ar1")
    except np.linalg.LinAlgError as err:  # (an SVD that does not converge)
        raise FitError("fit", f"the covariance at the optimum could not be computed "
                              f"({err}; the largest weighted residual is "
                              f"{float(np.max(np.abs(r))):.3g})") from None
    warns = un["warnings"]
    ci, traces = list(un["wald"]), [None] * p
    if profile:
        prof = _profiles(pr, zhat, un["se_internal"], r, float(res.cost), profile_test,
                         confidence, profile_steps, profile_refine, mapper,
                         inflation=phi if errors == "ar1" else 1.0)
        nfev_total += prof["nfev"]
        for i in range(p):
            ci[i], traces[i] = prof["ci"][i], prof["traces"][i]
            un["reasons"][i].extend(prof["reasons"][i])
        warns.extend(prof["warnings"])
    local = profile and prof["lower_cost"]
    estimates = {}
    for i, q in enumerate(params):
        rs = list(dict.fromkeys(un["reasons"][i]))
        estimates[q.key] = ParamEstimate(
            key=q.key, value=float(q.from_internal(zhat[i])), stderr=float(un["se"][i]),
            ci95=ci[i], wald95=un["wald"][i], identifiable=not rs, reason="; ".join(rs),
            profile=traces[i], stderr_iid=float(un["se_iid"][i]),
            stderr_ar1=float(un["se_iid"][i] * math.sqrt(phi)),
            wald95_iid=un["wald_iid"][i], wald95_ar1=un["wald_ar1"][i])
    gof = goodness(y, r, sg, p, blocks)
    n_eff = n / phi
    if errors == "iid" and rho > _AUTOCORR:
        warns.append(f"the residuals are autocorrelated (lag-1 {rho:.2f}): the standard "
                     "errors and intervals assume independent errors and are too narrow, by "
                     f"~sqrt((1 + rho)/(1 - rho)) = {math.sqrt(phi):.1f}x for AR(1) errors "
                     "(errors = 'ar1' applies it), more for a systematic misfit")
    if errors == "ar1" and n_eff < p + 1:
        warns.append(f"the effective sample size n (1 - rho)/(1 + rho) = {n_eff:.1f} is "
                     f"below p + 1 = {p + 1}: the series holds fewer independent pieces of "
                     "information than parameters, and its ar1 intervals are indicative "
                     "only (fit replicate series separately and use their spread)")
    return FitStats(
        keys=[q.key for q in params], x=pr.values(zhat), params=estimates, cov=un["cov"],
        cov_internal=un["cov_internal"], correlation=un["corr"], covariance=un["kind"],
        rank=un["rank"], singular_values=un["sv"], n=n, p=p, dof=n - p, **gof,
        autocorr=rho, errors=errors, inflation=phi, n_eff=n_eff,
        n_serial=serial_count(n, times, blocks),
        cost=float(res.cost), loss=loss, f_scale=float(f_scale),
        converged=bool(res.status > 0) and not local, status=int(res.status),
        message=str(res.message) + (" (a profile found a lower cost)" if local else ""),
        nfev=int(best["nfev"]), nfev_total=int(nfev_total), data=y,
        sigma=sg, starts=reports, warnings=warns)



def _uncertainty(pr: _Problem, zhat, J, r, corr_max: float, confidence: float,
                 phi: float = 1.0, ar1: bool = False) -> dict:
    """Covariance, standard errors, correlations and Wald intervals at the optimum, and
    the Jacobian's reasons for non-identifiability; ``phi``: the AR(1) variance factor,
    applied when ``ar1``. ``se_iid``, ``wald_iid`` and ``wald_ar1`` are given either
    way."""
    inflation = phi if ar1 else 1.0
    params, n, p = pr.params, r.size, len(pr.params)
    keys = [q.key for q in params]
    sigma_known = pr.sigma is not None
    cov_iid, rank, sv, null, kind = _covariance(J, r, pr.loss, pr.f_scale, n, p, sigma_known)
    cov_i = cov_iid * inflation
    if inflation != 1.0:
        kind += f", times (1 + rho)/(1 - rho) = {inflation:.4g} for AR(1) errors"
    # values' covariance (delta method); parameters in null directions unresolved
    dz = np.array([q.dvalue_dz(z) for q, z in zip(params, zhat, strict=True)], float)
    cov = cov_i * np.outer(dz, dz)
    in_null = np.zeros(p, bool)
    for v in null:
        in_null |= np.abs(v) > _NULL_SHARE
    se_i = np.sqrt(np.maximum(np.diag(cov_i), 0.0))
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    se_i[in_null] = np.inf
    se[in_null] = np.inf
    with np.errstate(divide="ignore", invalid="ignore"):
        corr = cov / np.outer(se, se)
    corr[in_null, :] = np.nan
    corr[:, in_null] = np.nan
    np.fill_diagonal(corr, 1.0)
    reasons: list[list[str]] = [[] for _ in range(p)]
    if rank < p:
        involved = ", ".join(k for k, b in zip(keys, in_null, strict=True) if b)
        for i in np.nonzero(in_null)[0]:
            reasons[i].append(f"Jacobian rank {rank} < {p}: a combination of {involved} "
                              "does not change the model")
    for i in range(p):
        for k in range(p):
            if k != i and np.isfinite(corr[i, k]) and abs(corr[i, k]) > corr_max:
                reasons[i].append(f"|correlation| with {keys[k]} = {abs(corr[i, k]):.4f} "
                                  f"> {corr_max:g}")
    warns = []
    for i, q in enumerate(params):
        tol = _AT_BOUND * (pr.hi[i] - pr.lo[i])
        if zhat[i] <= pr.lo[i] + tol or zhat[i] >= pr.hi[i] - tol:
            side = "lower" if zhat[i] <= pr.lo[i] + tol else "upper"
            warns.append(f"{q.key} is at its {side} bound: its standard error assumes an "
                         "interior optimum")
    # the normal quantile with the noise scale known (sigma), else Student's t on the
    # residual degrees of freedom, for robust losses too (their scale is the residuals':
    # soft_l1 at n = 22 covered 0.90-0.92 with the normal one, measured)
    qn = stats.norm.ppf(0.5 + confidence / 2)
    q_iid = qn if sigma_known else stats.t.ppf(0.5 + confidence / 2, n - p)
    se_i_iid = se_i / math.sqrt(inflation)

    def wald(q_se):  # z -+ q se_z mapped back, within the bounds (a parameter at a bound
        # had an interval reaching past it, into values the fit may not take); the bounds
        # where se is unresolved
        with np.errstate(over="ignore"):  # a log parameter's exp(z + q se): inf is right
            return [(max(float(q.from_internal(zhat[i] - q_se[i])), q.lower),
                     min(float(q.from_internal(zhat[i] + q_se[i])), q.upper))
                    if np.isfinite(q_se[i]) else (q.lower, q.upper)
                    for i, q in enumerate(params)]

    q_ar1 = qn if sigma_known else stats.t.ppf(0.5 + confidence / 2, max(n / phi - p, 1.0))
    w_iid, w_ar1 = wald(q_iid * se_i_iid), wald(q_ar1 * se_i_iid * math.sqrt(phi))
    return dict(cov=cov, cov_internal=cov_i, corr=corr, kind=kind, rank=rank, sv=sv,
                se=se, se_internal=se_i, se_iid=se / math.sqrt(inflation), reasons=reasons,
                warnings=warns, wald=w_ar1 if ar1 else w_iid, wald_iid=w_iid,
                wald_ar1=w_ar1)

