"""Profile-likelihood intervals: each side of each parameter walked as an independent task
(a top-level, picklable function), the crossing of the deviance threshold located."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats
from scipy.interpolate import PchipInterpolator
from scipy.optimize import brentq

from ._params import FitError
from ._problem import _AT_BOUND, _Problem, _rho
from ._stats import ProfileTrace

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
    inflation: float = 1.0  # errors = "ar1": the deviance is divided by (1 + rho)/(1 - rho)


def _deviance(cost: float, task: _ProfileTask) -> float:
    return _raw_deviance(cost, task) / task.inflation


def _raw_deviance(cost: float, task: _ProfileTask) -> float:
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


def _profiles(pr: _Problem, zhat, se_i, r, cost_min: float, profile_test: str,
              confidence: float, max_steps: int, refine: int, mapper,
              inflation: float = 1.0) -> dict:
    """Profile-likelihood intervals: both sides of every parameter as independent tasks.

    ``inflation > 1`` (``errors = "ar1"``): every deviance is divided by it, i.e. the
    data count as ``n_eff = n / inflation`` independent ones; without ``sigma`` (and with
    the linear loss) the threshold is then F(1, ``max(n_eff - p, 1)``) for either test.
    """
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
    elif inflation > 1.0:
        dev_kind = "f" if profile_test == "f" else "lr"
        thr = float(stats.f.ppf(confidence, 1, max(n / inflation - p, 1.0)))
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
                                      dev_kind, n, thr, max_steps, refine, scale,
                                      inflation))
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
