"""The least-squares problem sent to workers: weighted residuals in internal coordinates,
one start of the multi-start, the losses, the finite-difference Jacobian and the
covariance at the optimum."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import qmc

from ._params import FitError, Parameter
from ._stats import StartReport

# Relative singular value (of the column-normalised Jacobian) below which a direction
# counts as unidentified: a forward-difference Jacobian is accurate to ~sqrt(eps) ~ 1.5e-8
# of its column scale, so an exactly degenerate direction shows up at ~1e-8, and 1e-6
# leaves two decades of room while a real (if strong) correlation stays far above.
_RANK_RTOL = 1e-6
# An estimate this close to a bound (relative to the internal range) is on it: the
# trust-region reflective iterates stay strictly inside, ~1e-10 from an active bound.
_AT_BOUND = 1e-6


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
    if hasattr(pr.model, "failure"):
        pr.model.failure = None
    try:
        z, cost, res = pr.solve(task.z0)
    except FitError:
        raise
    except Exception as err:  # a model that fails at some point fails this start only
        why = getattr(pr.model, "failure", None)
        msg = (f"{type(err).__name__}: {err}" if why is None else
               f"the model run failed ({why})")
        return {"z": np.full(task.z0.shape, np.nan), "cost": math.nan, "status": -2,
                "message": msg, "nfev": pr.calls, "res": None}
    return {"z": z, "cost": cost, "status": int(res.status), "message": str(res.message),
            "nfev": pr.calls, "res": res}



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

