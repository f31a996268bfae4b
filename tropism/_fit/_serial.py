"""Serial correlation of the residuals of a time series, and the AR(1) effective-sample-
size correction of the independent-error uncertainties.

The standard errors and intervals of least squares assume independent errors. Residuals
of a time series sampled densely against a smooth model are usually not: a systematic
misfit, or a process noise that persists over several samples, makes neighbours alike.
For errors following a stationary AR(1) process ``e_k = rho e_{k-1} + w_k`` the variance
of a mean of ``n`` of them is, for large ``n``, ``(1 + rho)/(1 - rho)`` times the
independent-error value, and so is, approximately, the variance of a regression
coefficient whose regressor (the Jacobian column) varies slowly over the series (the
Jacobian of a smooth model on a dense time grid does): the data are worth ``n_eff = n (1 -
rho)/(1 + rho)`` independent ones.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["serial_correlation", "serial_count", "ar1_inflation", "RHO_MAX"]

# Largest lag-1 coefficient used for the inflation: beyond it (1 + rho)/(1 - rho) > 2000
# and n_eff < 1 for every series this project meets; the estimate of rho from n samples
# scatters by ~1/sqrt(n) anyway.
RHO_MAX = 0.999


def serial_correlation(r: np.ndarray, times: np.ndarray | None = None,
                       blocks: np.ndarray | None = None) -> float:
    """Pooled lag-1 autocorrelation of residuals ordered in time.

    Parameters
    ----------
    r
        Residuals ``(n,)`` (weighted, when the fit is weighted).
    times
        Time of each residual ``(n,)``; replicates (the same time in a block) are
        averaged first, so that only the correlation between successive times counts.
        Default: the residuals' order, one per time.
    blocks
        Label of each residual's independent stretch ``(n,)`` (a component of a tip
        position, a series): lags are taken within blocks only. Default: one block.

    Returns
    -------
    float
        ``sum_b sum_k c_{b,k} c_{b,k+1} / sum_b sum_k c_{b,k}^2`` with ``c`` the per-time
        mean residuals of block ``b`` less their block mean; ``nan`` with fewer than 3
        times in every block or no spread.
    """
    r = np.asarray(r, float).ravel()
    n = r.size
    t = np.arange(n, dtype=float) if times is None else np.asarray(times, float).ravel()
    b = np.zeros(n, int) if blocks is None else np.unique(np.asarray(blocks).ravel(),
                                                          return_inverse=True)[1]
    num = den = 0.0
    usable = False
    for label in np.unique(b):
        sel = b == label
        ut, inv = np.unique(t[sel], return_inverse=True)
        if ut.size < 3:
            continue
        mean = np.bincount(inv, weights=r[sel]) / np.bincount(inv)
        c = mean - mean.mean()
        num += float(c[1:] @ c[:-1])
        den += float(c @ c)
        usable = True
    return num / den if usable and den > 0 else math.nan


def serial_count(n: int, times: np.ndarray | None = None,
                 blocks: np.ndarray | None = None) -> int:
    """How many per-time means :func:`serial_correlation` uses: distinct (block, time)
    pairs (``n`` without times). Independent residuals give a lag-1 autocorrelation
    within ``2/sqrt(count)`` of 0 about 95% of the time."""
    if times is None:
        return int(n)
    t = np.asarray(times, float).ravel()
    b = np.zeros(t.size) if blocks is None else np.unique(np.asarray(blocks).ravel(),
                                                          return_inverse=True)[1]
    return int(np.unique(np.column_stack([b, t]), axis=0).shape[0])


def ar1_inflation(rho: float) -> float:
    """Variance inflation ``(1 + rho)/(1 - rho)`` of AR(1) errors, 1 for ``rho <= 0`` (a
    negative correlation would shrink the intervals: they are kept at the independent-
    error width, the conservative side) and for ``nan``; ``rho`` capped at
    :data:`RHO_MAX`."""
    if not math.isfinite(rho) or rho <= 0.0:
        return 1.0
    rho = min(rho, RHO_MAX)
    return (1.0 + rho) / (1.0 - rho)
