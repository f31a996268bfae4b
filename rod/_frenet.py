"""Frenet curvature and torsion of a rod from its Darboux vector (SI Eqs. 6-7)."""

from __future__ import annotations

import numpy as np

__all__ = ["frenet"]


def frenet(S: np.ndarray, u: np.ndarray, gamma: np.ndarray | float = 1.0,
           floor: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
    """Frenet curvature and torsion at the nodes (SI Eqs. 6-7).

    ``kappa = sqrt(u1^2 + u2^2)`` and ``tau = u3 + (u2' u1 - u1' u2) / kappa^2`` with the
    prime the derivative in current arc length, ``d/ds = (1/gamma) d/dS``, taken by
    second-order finite differences (those of ``np.gradient(..., edge_order=2)``, on any
    grid). Where ``kappa < floor`` the normal, and with it the torsion, is undefined:
    ``tau`` is returned as ``u3`` there.

    Parameters
    ----------
    S
        Material grid, ``(n,)``, ``n >= 3``.
    u
        Curvature in the local frame, ``(n, 3)``.
    gamma
        Stretch, broadcast to ``(n,)``.

    Returns
    -------
    kappa, tau
        Shape ``(n,)`` each.
    """
    u = np.asarray(u, dtype=float)
    S = np.asarray(S, dtype=float)
    gamma = np.broadcast_to(np.asarray(gamma, dtype=float), S.shape)
    u1, u2 = u[:, 0], u[:, 1]
    kappa = np.hypot(u1, u2)
    du = _gradient2(u[:, :2], S) / gamma[:, None]
    k2 = kappa * kappa
    num = du[:, 1] * u1 - du[:, 0] * u2
    twist = np.divide(num, k2, out=np.zeros_like(kappa), where=kappa > floor)
    return kappa, u[:, 2] + twist


def _gradient2(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Second-order derivative of ``y`` ``(n, k)`` along axis 0 on the grid ``x`` ``(n,)``:
    the three-point formulas of ``np.gradient(y, x, axis=0, edge_order=2)`` for a
    non-uniform grid, written once for ``(n, k)`` without its generic-axis overhead."""
    dx = np.diff(x)
    d1, d2 = dx[:-1, None], dx[1:, None]
    out = np.empty_like(y)
    out[1:-1] = (-d2 / (d1 * (d1 + d2)) * y[:-2] + (d2 - d1) / (d1 * d2) * y[1:-1]
                 + d1 / (d2 * (d1 + d2)) * y[2:])
    a, b = dx[0], dx[1]
    out[0] = (-(2 * a + b) / (a * (a + b)) * y[0] + (a + b) / (a * b) * y[1]
              - a / (b * (a + b)) * y[2])
    a, b = dx[-2], dx[-1]
    out[-1] = (b / (a * (a + b)) * y[-3] - (a + b) / (a * b) * y[-2]
               + (2 * b + a) / (b * (a + b)) * y[-1])
    return out
