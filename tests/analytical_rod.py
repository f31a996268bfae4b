"""Exact solutions and independent references for the loaded rod (SI Eqs. 3-13, 51, 56).

Nothing here uses the package: the references are closed forms of linear beam theory,
Greenhill's Bessel-function criterion, and ``scipy.integrate.solve_bvp`` (collocation,
not shooting, at tight tolerance) on the continuum equations.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_bvp
from scipy.optimize import brentq
from scipy.special import jv


def cantilever_tip_deflection(G: float, length: float = 1.0) -> float:
    """Euler-Bernoulli tip deflection of a horizontal clamped rod under its own weight.

    ``EI w'''' = q`` with ``w(0) = w'(0) = 0``, ``w''(L) = w'''(L) = 0`` gives
    ``w(L) = q L^4 / (8 EI)``; nondimensionally (``G = q L^3 / EI`` for ``L = 1``, SI Eq.
    56) a rod of length ``L`` with the same load per length deflects ``G L^4 / 8``.
    """
    return G * length**4 / 8.0


def point_load_for_deflection(delta: float, a: float, EI: float = 1.0) -> float:
    """Force ``P = 3 EI delta / a^3`` that deflects a cantilever by ``delta`` at ``a``.

    Linear beam theory: a point load ``P`` at ``x = a`` of a clamped beam deflects it by
    ``w(a) = P a^3 / (3 EI)`` there (the beam beyond ``a`` carries no moment).
    """
    return 3.0 * EI * delta / a**3


def point_load_tip_deflection(P: float, a: float, L: float, EI: float = 1.0) -> float:
    """Tip deflection ``P a^2 (3 L - a) / (6 EI)`` of a cantilever loaded at ``a <= L``
    (the segment beyond ``a`` is straight: ``w(a) + w'(a) (L - a)``)."""
    return P * a * a * (3.0 * L - a) / (6.0 * EI)


def cantilever_green(x, xi, EI: float = 1.0):
    """Deflection at ``x`` of a clamped beam (clamp at 0) under a unit point load at
    ``xi``: ``x^2 (3 xi - x) / (6 EI)`` for ``x <= xi``, ``xi^2 (3 x - xi) / (6 EI)``
    beyond (straight there). Symmetric in ``(x, xi)`` (Maxwell-Betti)."""
    x, xi = np.broadcast_arrays(np.asarray(x, float), np.asarray(xi, float))
    lo, hi = np.minimum(x, xi), np.maximum(x, xi)
    return lo * lo * (3.0 * hi - lo) / (6.0 * EI)


def point_loads_for_deflections(x, w, EI: float = 1.0) -> np.ndarray:
    """Transverse point loads ``(k,)`` at ``x`` ``(k,)`` of a cantilever that deflect it
    by ``w`` ``(k,)`` there: the linear system ``sum_k G(x_i, x_k) P_k = w_i`` of
    :func:`cantilever_green` (linear beam theory, superposition)."""
    x = np.asarray(x, float)
    return np.linalg.solve(cantilever_green(x[:, None], x[None, :], EI), np.asarray(w, float))


def greenhill_critical_load() -> float:
    """Greenhill's self-buckling load ``G_c = q L^3 / EI`` of a clamped-free column.

    The buckled slope ``phi(x)`` (from the free end) obeys ``EI phi'' + q x phi = 0``,
    ``phi'(0) = 0`` (free end), ``phi(L) = 0`` (clamp). With ``z = (2/3) sqrt(q/EI)
    x^{3/2}`` its regular solution is ``sqrt(x) J_{-1/3}(z)``, so the first critical load
    solves ``J_{-1/3}((2/3) sqrt(G)) = 0``: ``G_c = (9/4) j^2``, ``j = 1.8663...``, i.e.
    ``G_c = 7.8373``.
    """
    j = brentq(lambda z: jv(-1.0 / 3.0, z), 1.0, 2.5, xtol=1e-15)
    return 2.25 * j * j


def planar_heavy_rod(G: float, theta0: float = 0.0, gamma=None, uhat=None, K: float = 1.0,
                     tol: float = 1e-10):
    """Planar heavy rod by collocation: the elastica of SI Eq. 56 with growth and uhat.

    The rod lies in a vertical plane, gravity down, ``theta(S)`` the tangent angle above
    the horizontal, ``M`` the bending moment (``M = K (u - uhat)``, ``u = d theta/ds``):

        theta' = gamma (uhat + M / K),   M' = gamma G Gamma(S) cos(theta),
        x' = gamma cos(theta),   z' = gamma sin(theta),   Gamma(S) = int_S^1 gamma,

    ``theta(0) = theta0``, ``x(0) = z(0) = 0``, ``M(1) = 0``, on ``S in [0, 1]``. For
    ``gamma = 1, uhat = 0``: ``theta'' = G (1 - S) cos(theta)``, SI Eq. 56.

    Parameters
    ----------
    gamma, uhat
        Callables of ``S`` (vectorised); default ``1`` and ``0``.

    Returns
    -------
    scipy's ``solve_bvp`` result; ``sol(S)`` rows are ``theta, M, x, z``.
    """
    gamma = gamma or (lambda S: np.ones_like(S))
    uhat = uhat or (lambda S: np.zeros_like(S))
    xg, wg = np.polynomial.legendre.leggauss(24)

    def Gamma(S):  # int_S^1 gamma by 24-point Gauss-Legendre on [S, 1]: exact to degree 47
        half = 0.5 * (1.0 - S)[:, None]
        return (half * gamma(S[:, None] + half * (xg + 1.0)) * wg).sum(axis=1)

    def fun(S, y):
        g = gamma(S)
        th, M = y[0], y[1]
        return np.vstack([g * (uhat(S) + M / K), g * G * Gamma(S) * np.cos(th),
                          g * np.cos(th), g * np.sin(th)])

    def bc(ya, yb):
        return np.array([ya[0] - theta0, yb[1], ya[2], ya[3]])

    S = np.linspace(0.0, 1.0, 201)
    y = np.zeros((4, S.size))
    y[0] = theta0
    y[2] = S * np.cos(theta0)
    y[3] = S * np.sin(theta0)
    sol = solve_bvp(fun, bc, S, y, tol=tol, max_nodes=200000, bc_tol=tol)
    if not sol.success:
        raise RuntimeError(sol.message)
    return sol


def _skew(w):
    """Stacked skew matrices: ``(3, m) -> (m, 3, 3)``."""
    z = np.zeros_like(w[0])
    return np.stack([np.stack([z, -w[2], w[1]], -1), np.stack([w[2], z, -w[0]], -1),
                     np.stack([-w[1], w[0], z], -1)], -2)


def kirchhoff_rod_3d(G: float, e_g, R0, K, uhat, gamma: float = 1.0, length: float = 1.0,
                     tol: float = 1e-9):
    """The 3D Kirchhoff rod under self-weight by collocation (SI Eqs. 3-4, 8-10, 12-13).

    State ``y = (r, R, m)`` (3 + 9 + 3), with uniform ``gamma``, ``n(S) = G e_g gamma
    (L - S)`` (the free-tip force, SI Eq. 8 with Eq. 13) and

        r' = gamma R e3,  R' = gamma R [u]_x,  m' = -gamma (R e3) x n,
        u = uhat(S) + K^{-1} R^T m,

    ``r(0) = 0``, ``R(0) = R0``, ``m(L) = 0``. ``uhat`` is a callable ``S (m,) -> (3, m)``.
    Returns the ``solve_bvp`` result (rows: ``r`` 0-2, ``R`` row-major 3-11, ``m`` 12-14).
    """
    e_g = np.asarray(e_g, float)
    K = np.asarray(K, float)
    R0 = np.asarray(R0, float)

    def fun(S, y):
        R = y[3:12].T.reshape(-1, 3, 3)
        m = y[12:15].T
        u = uhat(S).T + np.einsum("kji,kj->ki", R, m) / K
        dr = gamma * R[:, :, 2]
        dR = gamma * R @ _skew(u.T)
        n = G * gamma * (length - S)[:, None] * e_g
        dm = -gamma * np.cross(R[:, :, 2], n)
        return np.vstack([dr.T, dR.reshape(-1, 9).T, dm.T])

    def bc(ya, yb):
        return np.concatenate([ya[0:3], ya[3:12] - R0.ravel(), yb[12:15]])

    S = np.linspace(0.0, length, 101)
    y = np.zeros((15, S.size))
    y[0:3] = gamma * np.outer(R0[:, 2], S)
    y[3:12] = R0.ravel()[:, None]
    sol = solve_bvp(fun, bc, S, y, tol=tol, max_nodes=200000, bc_tol=tol)
    if not sol.success:
        raise RuntimeError(sol.message)
    return sol
