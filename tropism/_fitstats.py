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
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import stats
from scipy.interpolate import PchipInterpolator
from scipy.optimize import brentq, least_squares
from scipy.stats import qmc

__all__ = ["FitError", "Parameter", "ParamEstimate", "StartReport", "FitStats",
           "fit_least_squares", "LOSSES"]

LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")

# Relative singular value (of the column-normalised Jacobian) below which a direction
# counts as unidentified: a forward-difference Jacobian is accurate to ~sqrt(eps) ~ 1.5e-8
# of its column scale, so an exactly degenerate direction shows up at ~1e-8, and 1e-6
# leaves two decades of room while a real (if strong) correlation stays far above.
_RANK_RTOL = 1e-6
# A parameter takes part in an unidentified direction when its component in a null
# vector (unit length, normalised coordinates) exceeds this.
_NULL_SHARE = 0.1
# Profile walk: aim at this increase of the signed root sqrt(deviance) per step (the 95%
# crossing is at 1.96, so ~4 steps per side for a nearly quadratic profile).
_PROFILE_DRHO = 0.6
# A side whose deviance stays below this fraction of the threshold up to the bound is
# reported as flat (rather than as rising but not closing).
_FLAT_SHARE = 0.1
# A profile point whose deviance is below -this (cost lower than the optimum) means the
# optimum found was a local one.
_DEV_TOL = 1e-2
# Re-optimise at the interpolated crossing until its deviance is this close (relative) to
# the threshold: one refinement does it on a smooth profile; a kinked one (another
# parameter reaching its bound) needs a few.
_CROSS_TOL = 1e-3
# Lag-1 autocorrelation of the residuals above which the fit warns that its independent-
# error uncertainties are too narrow: for n ~ 25-250 independent residuals the lag-1
# estimate scatters by ~1/sqrt(n) < 0.2, so 0.5 is far outside chance.
_AUTOCORR = 0.5
# An estimate this close to a bound (relative to the internal range) is on it: the
# trust-region reflective iterates stay strictly inside, ~1e-10 from an active bound.
_AT_BOUND = 1e-6


class FitError(ValueError):
    """Bad input to a fit; ``key`` names the offending parameter or option."""

    def __init__(self, key: str, message: str):
        self.key = key
        self.detail = message
        super().__init__(f"{key}: {message}" if key else message)


def _finite(key: str, name: str, v) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise FitError(key, f"{name} must be a number, got {v!r}") from None
    if not math.isfinite(f):
        raise FitError(key, f"{name} must be finite, got {v!r}")
    return f


@dataclass(frozen=True)
class Parameter:
    """A fitted parameter: its key, bounds, optional log scale and start.

    The optimiser works in the internal coordinate ``z = log(value)`` when ``log`` is
    true, else ``z = value``; the Latin hypercube / Sobol starts are spread uniformly in
    ``z`` (so log-uniformly for log parameters).
    """

    key: str
    lower: float
    upper: float
    log: bool = False
    start: float | None = None

    def __post_init__(self):
        k = self.key
        if not isinstance(k, str) or not k:
            raise FitError(str(k), "a parameter key must be a non-empty string")
        lo = _finite(k, "lower bound", self.lower)
        hi = _finite(k, "upper bound", self.upper)
        if lo >= hi:
            raise FitError(k, f"bounds must satisfy lower < upper, got [{lo:g}, {hi:g}]")
        if self.log and lo <= 0:
            raise FitError(k, f"log = true needs a positive lower bound, got {lo:g}")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "log", bool(self.log))
        if self.start is not None:
            s = _finite(k, "start", self.start)
            if not lo <= s <= hi:
                raise FitError(k, f"start {s:g} lies outside the bounds [{lo:g}, {hi:g}]")
            object.__setattr__(self, "start", s)

    @property
    def bounds_internal(self) -> tuple[float, float]:
        """Bounds of the internal coordinate ``z``."""
        return self.to_internal(self.lower), self.to_internal(self.upper)

    def to_internal(self, value):
        """``z`` of a value (``log`` applied for log parameters)."""
        return np.log(value) if self.log else value

    def from_internal(self, z):
        """The value of an internal coordinate ``z``."""
        return np.exp(z) if self.log else z

    def dvalue_dz(self, z):
        """``d value / d z`` (the delta method's factor: the value itself on a log scale)."""
        return np.exp(z) if self.log else np.ones_like(np.asarray(z, float))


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
    """

    key: str
    value: float
    stderr: float  # inf when the Jacobian does not determine it
    ci95: tuple[float, float]
    wald95: tuple[float, float]
    identifiable: bool
    reason: str  # why not identifiable ("" when identifiable)
    profile: ProfileTrace | None = None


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
    autocorr: float  # lag-1 autocorrelation of the weighted residuals, in the data's order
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

    @property
    def identifiable(self) -> bool:
        return all(pe.identifiable for pe in self.params.values())

    def values(self) -> dict[str, float]:
        return {k: float(v) for k, v in zip(self.keys, self.x, strict=True)}

    def to_json(self, detail: bool = False) -> dict[str, Any]:
        """The contract's ``fit.json`` block: ``{"params": {KEY: {"value", "stderr",
        "ci95", "identifiable"}}, "r2", "rmse", "n", "dof", "aic", "bic", "nfev",
        "converged", "correlation"}``; non-finite numbers become ``null``.

        ``detail`` adds what the contract does not fix (reasons, Wald intervals,
        reduced chi-square, rank, the starts, warnings).
        """
        params = {}
        for k, pe in self.params.items():
            d = {"value": _num(pe.value), "stderr": _num(pe.stderr),
                 "ci95": [_num(pe.ci95[0]), _num(pe.ci95[1])],
                 "identifiable": bool(pe.identifiable)}
            if detail:
                d["reason"] = pe.reason
                d["wald95"] = [_num(pe.wald95[0]), _num(pe.wald95[1])]
            params[k] = d
        out = {"params": params, "r2": _num(self.r2), "rmse": _num(self.rmse),
               "n": int(self.n), "dof": int(self.dof), "aic": _num(self.aic),
               "bic": _num(self.bic), "nfev": int(self.nfev),
               "converged": bool(self.converged),
               "correlation": [[_num(c) for c in row] for row in self.correlation]}
        if detail:
            out.update(
                reduced_chi2=_num(self.reduced_chi2), chi2=_num(self.chi2),
                ssr=_num(self.ssr), sigma_hat=_num(self.sigma_hat),
                autocorr=_num(self.autocorr), loss=self.loss,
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


# -- the problem sent to workers ----------------------------------------------------------

class _Problem:
    """Weighted residuals ``(model(values) - y) / sigma`` as a function of the internal
    coordinates; picklable when the model is (it travels to Dask workers)."""

    def __init__(self, model, data, sigma, params, loss, f_scale, options):
        self.model = model
        self.data = data
        self.sigma = sigma
        self.params = tuple(params)
        self.loss = loss
        self.f_scale = f_scale
        self.options = dict(options)
        self.lo = np.array([p.bounds_internal[0] for p in self.params])
        self.hi = np.array([p.bounds_internal[1] for p in self.params])
        self.calls = 0

    def values(self, z: np.ndarray) -> np.ndarray:
        return np.array([p.from_internal(zi) for p, zi in zip(self.params, z, strict=True)])

    def residuals(self, z: np.ndarray) -> np.ndarray:
        self.calls += 1
        m = np.asarray(self.model(self.values(z)), float)
        if m.shape != self.data.shape:
            raise FitError("model", f"returned shape {m.shape}, the data have "
                                    f"{self.data.shape}")
        r = m - self.data
        return r if self.sigma is None else r / self.sigma

    def solve(self, z0: np.ndarray, fixed: dict[int, float] | None = None):
        """``least_squares`` from ``z0`` over the free coordinates (``fixed``: index ->
        internal value held fixed, for profiles)."""
        fixed = fixed or {}
        free = np.array([i for i in range(len(self.params)) if i not in fixed], int)
        full = np.asarray(z0, float).copy()
        for i, v in fixed.items():
            full[i] = v
        lo, hi = self.lo[free], self.hi[free]

        def fun(zf):
            zz = full.copy()
            zz[free] = zf
            return self.residuals(zz)

        if free.size == 0:
            f = fun(np.empty(0))
            return full, 0.5 * float(np.sum(_rho(f ** 2 / self.f_scale ** 2, self.loss)[0])
                                     * self.f_scale ** 2), None
        x0 = np.clip(full[free], lo, hi)
        res = least_squares(fun, x0, bounds=(lo, hi), x_scale="jac", loss=self.loss,
                            f_scale=self.f_scale, **self.options)
        full[free] = res.x
        return full, float(res.cost), res


@dataclass
class _StartTask:
    problem: _Problem
    z0: np.ndarray


def _run_start(task: _StartTask) -> dict:
    """One start of the multi-start (a top-level function: Dask pickles it)."""
    pr = task.problem
    pr.calls = 0
    try:
        z, cost, res = pr.solve(task.z0)
    except FitError:
        raise
    except Exception as err:  # a model that fails at some point fails this start only
        return {"z": np.full(task.z0.shape, np.nan), "cost": math.nan, "status": -2,
                "message": f"{type(err).__name__}: {err}", "nfev": pr.calls, "res": None}
    return {"z": z, "cost": cost, "status": int(res.status), "message": str(res.message),
            "nfev": pr.calls, "res": res}


@dataclass
class _ProfileTask:
    problem: _Problem
    j: int
    direction: int  # +1 towards the upper bound, -1 towards the lower
    z_hat: np.ndarray
    h0: float
    cost_min: float
    deviance: str  # "lr" (sigma estimated), "chi2" (sigma known), "f" or "robust"
    n: int
    threshold: float
    max_steps: int
    refine: int
    scale: float = 1.0  # robust: deviance per unit of 2 (cost - cost_min)


def _deviance(cost: float, task: _ProfileTask) -> float:
    if task.deviance in ("chi2", "robust"):
        return 2.0 * (cost - task.cost_min) * task.scale
    ratio = cost / task.cost_min if task.cost_min > 0 else math.inf
    if task.deviance == "f":
        return (task.n - task.z_hat.size) * (ratio - 1.0)
    return task.n * math.log(ratio) if ratio > 0 else -math.inf


def _run_profile_side(task: _ProfileTask) -> dict:
    """Walk one side of one parameter's profile until the deviance crosses the threshold
    or the bound is reached (a top-level function: Dask pickles it)."""
    pr, j, d = task.problem, task.j, task.direction
    pr.calls = 0
    bound = pr.hi[j] if d > 0 else pr.lo[j]
    zs, devs, fulls = [task.z_hat[j]], [0.0], [task.z_hat.copy()]
    h = task.h0
    out = {"status": "open", "message": ""}

    def point(zj, warm):
        full, cost, _ = pr.solve(warm, fixed={j: zj})
        return full, _deviance(cost, task)

    try:
        if d * (bound - task.z_hat[j]) <= _AT_BOUND * (pr.hi[j] - pr.lo[j]):
            out["status"] = "at-bound"
        for _ in range(task.max_steps if out["status"] == "open" else 0):
            zn = zs[-1] + d * h
            at_bound = d * (zn - bound) >= 0
            if at_bound:
                zn = bound
            full, dev = point(zn, fulls[-1])
            zs.append(zn)
            devs.append(dev)
            fulls.append(full)
            if dev >= task.threshold:
                out["status"] = "closed"
                break
            if at_bound:
                out["status"] = "bound"
                break
            rho0 = math.sqrt(max(devs[-2], 0.0))
            rho1 = math.sqrt(max(dev, 0.0))
            slope = (rho1 - rho0) / h
            target = _PROFILE_DRHO / slope if slope > 0 else 3.0 * h
            h = min(max(target, 0.5 * h), 3.0 * h)
        if out["status"] == "closed":
            for _ in range(task.refine):
                zc = _crossing(zs, devs, task.threshold, d)
                k = int(np.argmin(np.abs(np.asarray(zs) - zc)))
                full, dev = point(zc, fulls[k])
                zs.append(zc)
                devs.append(dev)
                fulls.append(full)
                if abs(dev - task.threshold) < _CROSS_TOL * task.threshold:
                    break
    except FitError:
        raise
    except Exception as err:
        out["status"] = "failed"
        out["message"] = f"{type(err).__name__}: {err}"
    out.update(z=np.array(zs), deviance=np.array(devs), nfev=pr.calls,
               best=int(np.argmin(devs)), fulls=np.array(fulls))
    if out["status"] == "closed":
        out["z_cross"] = _crossing(zs, devs, task.threshold, d)
    return out


def _crossing(zs, devs, threshold: float, d: int) -> float:
    """Where the signed root of the deviance reaches ``sqrt(threshold)``: brentq on a
    monotone (pchip) interpolant through the walked points, in the last bracket."""
    z = np.asarray(zs, float)
    rho = np.sqrt(np.maximum(np.asarray(devs, float), 0.0))
    order = np.argsort(d * z)
    z, rho = z[order], rho[order]  # increasing distance from the optimum along the side
    keep = np.concatenate([[True], np.diff(d * z) > 0])
    z, rho = z[keep], rho[keep]
    c = math.sqrt(threshold)
    above = np.nonzero(rho >= c)[0]
    k = int(above[0])
    if k == 0:
        return float(z[0])
    t = d * z
    f = PchipInterpolator(t, rho - c)
    return float(d * brentq(f, t[k - 1], t[k]))


# -- losses and covariance ----------------------------------------------------------------

def _rho(zsq: np.ndarray, loss: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """scipy's loss ``rho(z)`` and its first two derivatives, ``z = (r / f_scale)^2``."""
    if loss == "linear":
        return zsq, np.ones_like(zsq), np.zeros_like(zsq)
    if loss == "soft_l1":
        t = 1.0 + zsq
        return 2.0 * (np.sqrt(t) - 1.0), t ** -0.5, -0.5 * t ** -1.5
    if loss == "huber":
        big = zsq > 1.0
        zs = np.where(big, zsq, 1.0)
        return (np.where(big, 2.0 * np.sqrt(zs) - 1.0, zsq), np.where(big, zs ** -0.5, 1.0),
                np.where(big, -0.5 * zs ** -1.5, 0.0))
    if loss == "cauchy":
        t = 1.0 + zsq
        return np.log(t), 1.0 / t, -1.0 / t ** 2
    t = 1.0 + zsq ** 2  # arctan
    return np.arctan(zsq), 1.0 / t, -2.0 * zsq / t ** 2


def _fd_jacobian(fun, z, f0, lo, hi, rel_step) -> np.ndarray:
    """Forward differences ``(n, p)``, stepping inwards at an upper bound."""
    J = np.empty((f0.size, z.size))
    for i in range(z.size):
        h = rel_step * max(1.0, abs(z[i]))
        if z[i] + h > hi[i]:
            h = -h
        zz = z.copy()
        zz[i] += h
        J[:, i] = (fun(zz) - f0) / h
    return J


def _covariance(J, r, loss, f_scale, n, p, sigma_known):
    """Covariance of the internal coordinates, rank, singular values, null vectors and
    the name of the estimator; ``J`` ``(n, p)`` of the weighted residuals ``r``."""
    zsq = (r / f_scale) ** 2
    _, d1, d2 = _rho(zsq, loss)
    psi_prime = np.maximum(d1 + 2.0 * d2 * zsq, 0.0)  # curvature weight, clipped as scipy
    Jw = J * np.sqrt(psi_prime)[:, None]
    norms = np.linalg.norm(Jw, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    U, s, Vt = np.linalg.svd(Jw / norms, full_matrices=False)
    keep = s > _RANK_RTOL * max(s[0], np.finfo(float).tiny) if s.size else s > 0
    rank = int(np.sum(keep))
    Vk = Vt[keep].T / s[keep]
    a_inv = (Vk @ Vk.T) / np.outer(norms, norms)  # pinv(Jw^T Jw)
    dof = n - rank  # the combinations actually estimated (n - p at full rank)
    if loss == "linear":
        s2 = 1.0 if sigma_known else float(r @ r) / dof
        cov = s2 * a_inv
        kind = ("(J^T W J)^-1 with the given sigma (s^2 = 1)" if sigma_known
                else "s^2 (J^T J)^-1, s^2 = SSR/(n - p)")
    else:
        psi = d1 * r  # the M-estimating equation: sum psi_i J_i = 0
        B = (J * psi[:, None]).T @ (J * psi[:, None])
        cov = a_inv @ B @ a_inv * (n / dof)
        kind = (f"sandwich A^-1 B A^-1 n/(n-p) of the {loss} M-estimator (A = J^T diag(psi') "
                "J, B = J^T diag(psi^2) J): asymptotic, robust to the outliers the loss "
                "down-weights; not a Gaussian-likelihood covariance")
    null = Vt[~keep]
    return cov, rank, s, null, kind


# -- starts -------------------------------------------------------------------------------

def _qmc_engine(name: str, d: int, seed: int):
    cls = {"lhs": qmc.LatinHypercube, "sobol": qmc.Sobol}[name]
    try:
        return cls(d, rng=np.random.default_rng(seed))
    except TypeError:  # scipy < 1.15
        return cls(d, seed=np.random.default_rng(seed))


def _start_points(params: Sequence[Parameter], starts: int, sampler: str,
                  seed: int) -> np.ndarray:
    """``(starts, p)`` internal start points: the user's start (missing entries at the
    middle of the internal box) then ``starts - 1`` Latin hypercube or Sobol points."""
    lo = np.array([p.bounds_internal[0] for p in params])
    hi = np.array([p.bounds_internal[1] for p in params])
    first = np.array([p.to_internal(p.start) if p.start is not None else 0.5 * (a + b)
                      for p, a, b in zip(params, lo, hi, strict=True)])
    pts = [first]
    k = starts - 1
    if k > 0:
        eng = _qmc_engine(sampler, len(params), seed)
        u = eng.random_base2(max(math.ceil(math.log2(k)), 0))[:k] if sampler == "sobol" \
            else eng.random(k)
        pts.extend(qmc.scale(u, lo, hi))
    return np.array(pts)


# -- the entry point ----------------------------------------------------------------------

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
    profile_test: str = "lr",
    confidence: float = 0.95,
    profile_steps: int = 30,
    profile_refine: int = 4,
    corr_max: float = 0.99,
    options: Mapping[str, Any] | None = None,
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
        The observations ``y``, ``(n,)``.
    params
        The fitted parameters.
    sigma
        Standard error of each datum (scalar or ``(n,)``): residuals are weighted by
        ``1/sigma`` and the noise scale is taken as known (``s^2 = 1``). Without it the
        noise variance is estimated as ``s^2 = SSR/(n - p)``.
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
        ``"lr"``: deviance ``n log(SSR_prof / SSR_min)`` against the chi-square(1)
        quantile (3.841 at 95%), the likelihood ratio with the noise variance profiled
        out; ``"f"``: ``(n - p)(SSR_prof / SSR_min - 1)`` against F(1, n - p), exact for
        models linear in the parameters (slightly wider for small ``n``). With ``sigma``
        the deviance is ``chi2_prof - chi2_min`` against chi-square(1) in both cases.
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

    A parameter is non-identifiable (with the reason given) when its profile does not
    close on a side inside the bounds, when it takes part in a null direction of ``J``,
    or when its correlation with another exceeds ``corr_max`` in absolute value.
    """
    params = list(params)
    y, sg = _check_inputs(data, sigma, params, loss, f_scale, starts, sampler, confidence)
    if profile_test not in ("lr", "f"):
        raise FitError("profile_test", f"must be 'lr' or 'f', got {profile_test!r}")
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
    un = _uncertainty(pr, zhat, J, r, corr_max, confidence)
    warns = un["warnings"]
    ci, traces = list(un["wald"]), [None] * p
    if profile:
        prof = _profiles(pr, zhat, un["se_internal"], r, float(res.cost), profile_test,
                         confidence, profile_steps, profile_refine, mapper)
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
            profile=traces[i])
    gof = _goodness(y, r, sg, p)
    rho = gof["autocorr"]
    if rho > _AUTOCORR:
        warns.append(f"the residuals are autocorrelated (lag-1 {rho:.2f}, in the data's order): "
                     "the standard errors and intervals assume independent errors and are "
                     f"too narrow, by ~sqrt((1 + rho)/(1 - rho)) = "
                     f"{math.sqrt((1 + rho) / (1 - rho)):.1f}x for AR(1) errors, more for a "
                     "systematic misfit")
    return FitStats(
        keys=[q.key for q in params], x=pr.values(zhat), params=estimates, cov=un["cov"],
        cov_internal=un["cov_internal"], correlation=un["corr"], covariance=un["kind"],
        rank=un["rank"], singular_values=un["sv"], n=n, p=p, dof=n - p, **gof,
        cost=float(res.cost), loss=loss, f_scale=float(f_scale),
        converged=bool(res.status > 0) and not local, status=int(res.status),
        message=str(res.message) + (" (a profile found a lower cost)" if local else ""),
        nfev=int(best["nfev"]), nfev_total=int(nfev_total), data=y,
        sigma=sg, starts=reports, warnings=warns)


def _multistart(pr: _Problem, starts: int, sampler: str, seed: int, mapper):
    """Run every start; the reports, the best outcome and the model evaluations."""
    z0s = _start_points(pr.params, starts, sampler, seed)
    outs = list(mapper(_run_start, [_StartTask(pr, z0) for z0 in z0s]))
    reports = [StartReport(start=pr.values(z0), value=pr.values(o["z"]), cost=o["cost"],
                           converged=o["status"] > 0, status=o["status"],
                           message=o["message"], nfev=o["nfev"])
               for z0, o in zip(z0s, outs, strict=True)]
    ok = [o for o in outs if o["res"] is not None]
    if not ok:
        raise FitError("fit", "every start failed: " + "; ".join(
            sorted({o["message"] for o in outs})))
    return reports, min(ok, key=lambda o: o["cost"]), sum(o["nfev"] for o in outs)


def _goodness(y, r, sg, p) -> dict:
    """SSR, chi2, R^2, RMSE, AIC, BIC (the formulas are in :class:`FitStats`)."""
    n = y.size
    mhat = y + (r if sg is None else r * sg)
    resid = y - mhat
    ssr = float(resid @ resid)
    sst = float(np.sum((y - y.mean()) ** 2))
    chi2 = float(r @ r) if sg is not None else None
    if sg is None:
        ll = n * math.log(ssr / n) if ssr > 0 else -math.inf
        aic, bic = ll + 2 * (p + 1), ll + (p + 1) * math.log(n)
    else:
        aic, bic = chi2 + 2 * p, chi2 + p * math.log(n)
    rc = r - r.mean()
    den = float(rc @ rc)
    autocorr = float(rc[1:] @ rc[:-1]) / den if den > 0 and n > 2 else math.nan
    return dict(autocorr=autocorr, ssr=ssr, chi2=chi2,
                reduced_chi2=chi2 / (n - p) if chi2 is not None else None,
                sigma_hat=math.sqrt(ssr / (n - p)), r2=1.0 - ssr / sst if sst > 0 else math.nan,
                rmse=math.sqrt(ssr / n), aic=aic, bic=bic, model=mhat, residuals=resid)


def _uncertainty(pr: _Problem, zhat, J, r, corr_max: float, confidence: float) -> dict:
    """Covariance, standard errors, correlations and Wald intervals at the optimum, and
    the Jacobian's reasons for non-identifiability."""
    params, n, p = pr.params, r.size, len(pr.params)
    keys = [q.key for q in params]
    sigma_known = pr.sigma is not None
    cov_i, rank, sv, null, kind = _covariance(J, r, pr.loss, pr.f_scale, n, p, sigma_known)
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
    qw = (stats.norm.ppf(0.5 + confidence / 2) if sigma_known or pr.loss != "linear"
          else stats.t.ppf(0.5 + confidence / 2, n - p))
    wald = [(float(q.from_internal(zhat[i] - qw * se_i[i])),
             float(q.from_internal(zhat[i] + qw * se_i[i]))) if np.isfinite(se_i[i])
            else (q.lower, q.upper) for i, q in enumerate(params)]
    return dict(cov=cov, cov_internal=cov_i, corr=corr, kind=kind, rank=rank, sv=sv,
                se=se, se_internal=se_i, reasons=reasons, warnings=warns, wald=wald)


def _profiles(pr: _Problem, zhat, se_i, r, cost_min: float, profile_test: str,
              confidence: float, max_steps: int, refine: int, mapper) -> dict:
    """Profile-likelihood intervals: both sides of every parameter as independent tasks."""
    params, n, p = pr.params, r.size, len(pr.params)
    dof = n - p
    thr = float(stats.chi2.ppf(confidence, 1))
    scale = 1.0
    if pr.loss != "linear":
        zsq = (r / pr.f_scale) ** 2
        _, d1, d2 = _rho(zsq, pr.loss)
        psi, psi_prime = d1 * r, np.maximum(d1 + 2.0 * d2 * zsq, 0.0)
        scale = float(psi_prime.sum() / (psi @ psi)) * dof / n
        dev_kind = "robust"
    elif pr.sigma is not None:
        dev_kind = "chi2"
    elif profile_test == "f":
        dev_kind, thr = "f", float(stats.f.ppf(confidence, 1, dof))
    else:
        dev_kind = "lr"
    tasks = []
    for i in range(p):
        span = pr.hi[i] - pr.lo[i]
        h0 = _PROFILE_DRHO * se_i[i] if np.isfinite(se_i[i]) and se_i[i] > 0 else span / 20
        for d in (-1, 1):
            tasks.append(_ProfileTask(pr, i, d, zhat.copy(), min(h0, span / 4), cost_min,
                                      dev_kind, n, thr, max_steps, refine, scale))
    sides = list(mapper(_run_profile_side, tasks))
    out = {"ci": [], "traces": [], "reasons": [[] for _ in range(p)], "warnings": [],
           "nfev": sum(sd["nfev"] for sd in sides), "lower_cost": False}
    for i, q in enumerate(params):
        lo_s, hi_s = sides[2 * i], sides[2 * i + 1]
        ends = []
        for sd, d in ((lo_s, -1), (hi_s, 1)):
            name = "upper" if d > 0 else "lower"
            bval = q.upper if d > 0 else q.lower
            if sd["status"] == "closed":
                ends.append(float(q.from_internal(sd["z_cross"])))
                continue
            ends.append(bval)
            dev_b = float(sd["deviance"][-1])
            if sd["status"] == "at-bound":
                why = f"estimate at the {name} bound {bval:g}: the interval is one-sided"
            elif sd["status"] == "failed":
                why = f"profile towards the {name} bound failed: {sd['message']}"
            elif sd["status"] == "bound" and dev_b < _FLAT_SHARE * thr:
                why = (f"profile flat: deviance {dev_b:.3g} at the {name} bound {bval:g} "
                       f"({thr:.3g} needed)")
            elif sd["status"] == "bound":
                why = (f"profile does not close {'below' if d > 0 else 'above'} the {name} "
                       f"bound {bval:g}: deviance {dev_b:.3g} < {thr:.3g}")
            else:
                why = (f"profile not closed after {max_steps} steps towards the {name} "
                       f"bound (deviance {dev_b:.3g})")
            out["reasons"][i].append(why)
        out["ci"].append((ends[0], ends[1]))
        zz = np.concatenate([lo_s["z"][::-1], hi_s["z"][1:]])
        dd = np.concatenate([lo_s["deviance"][::-1], hi_s["deviance"][1:]])
        o = np.argsort(zz)
        out["traces"].append(ProfileTrace(value=q.from_internal(zz[o]), deviance=dd[o],
                                          threshold=thr))
        if float(dd.min()) < -_DEV_TOL:
            out["lower_cost"] = True
            out["warnings"].append(f"the profile of {q.key} found a lower cost than the "
                                   "optimum (a local one): use more starts")
    return out
