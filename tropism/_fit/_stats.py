"""What a fit reports: the estimate of each parameter, the starts, the profiles and the
goodness of fit (:class:`FitStats`, whose ``to_json`` is the contract's ``fit.json``)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["StartReport", "ProfileTrace", "ParamEstimate", "FitStats", "goodness"]


@dataclass
class StartReport:
    """One optimisation of the multi-start: where it started, where it ended."""

    start: np.ndarray  # (p,) values
    value: np.ndarray  # (p,) values at its end (nan when it failed)
    cost: float  # 0.5 sum rho(r^2) (nan when it failed)
    converged: bool
    status: int
    message: str
    nfev: int  # model evaluations, Jacobian differences included


@dataclass
class ProfileTrace:
    """The profile of one parameter: values walked and deviance there (both sides)."""

    value: np.ndarray  # (m,) parameter values, increasing
    deviance: np.ndarray  # (m,)
    threshold: float


@dataclass
class ParamEstimate:
    """The estimate of one parameter.

    ``ci95`` is the profile-likelihood interval (a bound of the parameter on a side where
    the profile does not close; the Wald interval when profiles were not computed);
    ``wald95`` the Wald interval ``z +- q se_z`` in the internal coordinate, mapped back.
    ``stderr``, ``wald95`` and ``ci95`` follow the fit's ``errors``; the ``_iid`` and
    ``_ar1`` variants give both error models' standard errors and Wald intervals.
    """

    key: str
    value: float
    stderr: float  # inf when the Jacobian does not determine it
    ci95: tuple[float, float]
    wald95: tuple[float, float]
    identifiable: bool
    reason: str  # why not identifiable ("" when identifiable)
    profile: ProfileTrace | None = None
    stderr_iid: float = math.nan  # independent errors
    stderr_ar1: float = math.nan  # AR(1) errors: stderr_iid sqrt((1 + rho)/(1 - rho))
    wald95_iid: tuple[float, float] = (math.nan, math.nan)
    wald95_ar1: tuple[float, float] = (math.nan, math.nan)


@dataclass
class FitStats:
    """Everything known about a fit at its optimum.

    Goodness of fit, with ``SSR = sum (y - model)^2`` (unweighted) and
    ``chi2 = sum ((y - model)/sigma)^2``:

    - ``r2 = 1 - SSR / sum (y - mean(y))^2``, ``rmse = sqrt(SSR / n)``; ``dof = n - p``.
    - Without ``sigma`` (the noise variance is estimated, so it counts as a parameter,
      ``k = p + 1``): ``aic = n log(SSR/n) + 2k``, ``bic = n log(SSR/n) + k log n``.
    - With ``sigma`` (known errors, ``k = p``): ``aic = chi2 + 2p``, ``bic = chi2 + p log n``,
      and ``reduced_chi2 = chi2 / dof`` (near 1 when the model and the sigmas are right).

    Both are ``-2 log L + penalty`` for Gaussian errors up to terms that depend only on
    the data (``n``, the sigmas): compare them between models fitted to the same data with
    the same ``sigma`` choice only. With a robust loss they are still computed from the
    Gaussian ``SSR``/``chi2`` at the robust optimum.

    ``cov`` is the covariance of the values (delta method for log parameters):
    ``covariance`` says which estimator (see :func:`fit_least_squares`). ``cov_internal``
    is the one of the internal coordinates, from the pseudo-inverse when the Jacobian is
    rank deficient: then it is valid only for combinations in the Jacobian's row space
    (e.g. ``log a + log b`` when only ``a b`` enters), with ``s^2 = SSR/(n - rank)``, and
    the parameters in the null space get ``stderr = inf``.

    ``autocorr`` is the lag-1 autocorrelation of the weighted residuals in time order
    (:func:`~tropism._fit._serial.serial_correlation`), ``inflation = (1 + rho)/(1 - rho)``
    and ``n_eff = n / inflation``; with ``errors = "ar1"`` the covariance and intervals are
    inflated by it (see :func:`fit_least_squares`).
    """

    keys: list[str]
    x: np.ndarray  # (p,)
    params: dict[str, ParamEstimate]
    cov: np.ndarray  # (p, p)
    cov_internal: np.ndarray  # (p, p)
    correlation: np.ndarray  # (p, p), nan for parameters in a null direction
    covariance: str
    rank: int
    singular_values: np.ndarray  # (p,), of the column-normalised weighted Jacobian
    n: int
    p: int
    dof: int
    ssr: float
    chi2: float | None
    reduced_chi2: float | None
    sigma_hat: float  # sqrt(SSR/dof) (unweighted residual scale)
    autocorr: float  # lag-1 autocorrelation of the weighted residuals, in time order
    r2: float
    rmse: float
    aic: float
    bic: float
    cost: float
    loss: str
    f_scale: float
    converged: bool
    status: int
    message: str
    nfev: int  # model evaluations of the best start (Jacobian differences included)
    nfev_total: int  # all model evaluations: starts, Jacobian, profiles
    data: np.ndarray  # (n,)
    model: np.ndarray  # (n,) at the optimum
    residuals: np.ndarray  # (n,) data - model
    sigma: np.ndarray | None  # (n,)
    starts: list[StartReport] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    errors: str = "iid"  # the error model of stderr, ci95: "iid" or "ar1"
    inflation: float = 1.0  # AR(1) variance factor (1 + rho)/(1 - rho), 1 for rho <= 0
    n_eff: float = math.nan  # n / inflation: independent data the series is worth
    n_serial: int = 0  # distinct (block, time) pairs behind autocorr

    @property
    def identifiable(self) -> bool:
        return all(pe.identifiable for pe in self.params.values())

    def values(self) -> dict[str, float]:
        return {k: float(v) for k, v in zip(self.keys, self.x, strict=True)}

    def to_json(self, detail: bool = False) -> dict[str, Any]:
        """The contract's ``fit.json`` block: ``{"params": {KEY: {"value", "stderr",
        "ci95", "identifiable"}}, "r2", "rmse", "n", "dof", "aic", "bic", "nfev",
        "converged", "correlation"}``; non-finite numbers become ``null``.

        ``autocorr`` (lag-1, of the residuals in time order) and ``errors`` (the error
        model of ``stderr`` and ``ci95``) are always given. ``detail`` adds what the
        contract does not fix (reasons, Wald intervals, both error models' standard
        errors, reduced chi-square, rank, the starts, warnings).
        """
        params = {}
        for k, pe in self.params.items():
            d = {"value": _num(pe.value), "stderr": _num(pe.stderr),
                 "ci95": [_num(pe.ci95[0]), _num(pe.ci95[1])],
                 "identifiable": bool(pe.identifiable)}
            if detail:
                d["reason"] = pe.reason
                d["wald95"] = _pair(pe.wald95)
                d.update(stderr_iid=_num(pe.stderr_iid), stderr_ar1=_num(pe.stderr_ar1),
                         wald95_iid=_pair(pe.wald95_iid), wald95_ar1=_pair(pe.wald95_ar1))
            params[k] = d
        out = {"params": params, "r2": _num(self.r2), "rmse": _num(self.rmse),
               "n": int(self.n), "dof": int(self.dof), "aic": _num(self.aic),
               "bic": _num(self.bic), "nfev": int(self.nfev),
               "converged": bool(self.converged),
               "correlation": [[_num(c) for c in row] for row in self.correlation],
               "autocorr": _num(self.autocorr), "errors": self.errors}
        if detail:
            out.update(
                reduced_chi2=_num(self.reduced_chi2), chi2=_num(self.chi2),
                ssr=_num(self.ssr), sigma_hat=_num(self.sigma_hat),
                inflation=_num(self.inflation), se_inflation=_num(math.sqrt(self.inflation)),
                n_eff=_num(self.n_eff), n_serial=int(self.n_serial), loss=self.loss,
                f_scale=self.f_scale, covariance=self.covariance, rank=self.rank,
                nfev_total=self.nfev_total, message=self.message,
                warnings=list(self.warnings),
                starts=[{"start": [_num(v) for v in s.start],
                         "value": [_num(v) for v in s.value], "cost": _num(s.cost),
                         "converged": s.converged, "nfev": s.nfev, "message": s.message}
                        for s in self.starts])
        return out


def _num(v):
    if v is None:
        return None
    f = float(v)
    return f if math.isfinite(f) else None


def _pair(v):
    return [_num(v[0]), _num(v[1])]


def goodness(y, r, sg, p, blocks=None) -> dict:
    """SSR, chi2, R^2, RMSE, AIC, BIC (the formulas are in :class:`FitStats`); with
    ``blocks`` (``(n,)`` labels: the components of a position) ``R^2`` takes the spread of
    each block about its own mean."""
    n = y.size
    mhat = y + (r if sg is None else r * sg)
    resid = y - mhat
    ssr = float(resid @ resid)
    if blocks is None:
        sst = float(np.sum((y - y.mean()) ** 2))
    else:
        inv = np.unique(np.asarray(blocks), return_inverse=True)[1].ravel()
        means = np.bincount(inv, weights=y) / np.bincount(inv)
        sst = float(np.sum((y - means[inv]) ** 2))
    chi2 = float(r @ r) if sg is not None else None
    if sg is None:
        ll = n * math.log(ssr / n) if ssr > 0 else -math.inf
        aic, bic = ll + 2 * (p + 1), ll + (p + 1) * math.log(n)
    else:
        aic, bic = chi2 + 2 * p, chi2 + p * math.log(n)
    return dict(ssr=ssr, chi2=chi2,
                reduced_chi2=chi2 / (n - p) if chi2 is not None else None,
                sigma_hat=math.sqrt(ssr / (n - p)), r2=1.0 - ssr / sst if sst > 0 else math.nan,
                rmse=math.sqrt(ssr / n), aic=aic, bic=bic, model=mhat, residuals=resid)


