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


def propped_cantilever(P: float, a: float, w_a: float, L: float = 1.0, EI: float = 1.0):
    """Cantilever of length ``L`` with a transverse tip load ``P``, propped at ``x = a``
    where its deflection is ``w_a`` (linear beam theory, superposition): the prop's
    reaction ``R`` and the tip deflection ``w_L``.

    A tip load alone deflects ``x = a`` by ``P a^2 (3L - a) / (6 EI)``, a load ``R`` at
    ``a`` by ``R a^3 / (3 EI)`` (:func:`cantilever_green`), so
    ``R = 3 EI (P a^2 (3L - a) / (6 EI) - w_a) / a^3`` and
    ``w_L = P L^3 / (3 EI) - R a^2 (3L - a) / (6 EI)``.
    """
    R = 3.0 * EI * (P * a * a * (3.0 * L - a) / (6.0 * EI) - w_a) / a**3
    return R, P * L**3 / (3.0 * EI) - R * a * a * (3.0 * L - a) / (6.0 * EI)


def tight_wrap(K: float, k0: float, rho: float):
    """A planar rod with intrinsic curvature ``k0 > 1/rho``, clamped tangent to a circle
    of radius ``rho`` (the centreline's distance ``a + c`` from a pole's axis), curling
    onto it, free tip.

    On a contact arc the curvature is ``1/rho``: the moment is ``M = K (1/rho - k0)``
    (constant), so ``m' + d3 x n = 0`` gives ``n = T d3`` (no shear) and ``n' + q nu = 0``
    (``nu`` outward) ``T' = 0``, ``q = T / rho``. A load-free tail beyond the arc would
    be the intrinsic circle of radius ``1/k0 < rho``, inside the pole: the tip touches the
    pole, with a force ``P nu_L``, and the rod leaves the arc at ``S_1`` over a lifted
    segment. Beyond ``S_1`` the force is ``P nu_L``; on the circle ``r_L - r_1 = rho
    (nu_L - nu_1)``, so the moment at ``S_1`` is ``-P rho sin(Delta)`` (``Delta`` the angle
    between the radii through ``S_1`` and the tip) and equals ``M``; the force balance at
    ``S_1``, ``T d3_1 = P nu_L + f_1 nu_1``, gives ``T = P sin(Delta)``, ``f_1 = -P
    cos(Delta)``. Hence ``T = K (k0 - 1/rho) / rho`` and ``q = T / rho`` whatever
    ``Delta``, and ``f_1 >= 0, T >= 0`` need ``pi/2 <= Delta <= pi``.

    Returns ``(M, T, q)``.
    """
    M = K * (1.0 / rho - k0)
    T = K * (k0 - 1.0 / rho) / rho
    return M, T, T / rho


def wrap_with_departure(K: float, beta: float, rho: float, S2: float, L: float,
                        rtol: float = 1e-13):
    """A planar rod clamped tangent to a circle of radius ``rho`` at ``(rho, 0)``,
    counter-clockwise, with ``uhat(S) = 1/rho + beta (S2 - S)``: tighter than the circle
    before ``S2``, looser after.

    Solution: the arc ``[0, S2]`` on the circle, then the intrinsic shape (a clothoid)
    beyond. On the arc ``M = K (1/rho - uhat) = -K beta (S2 - S)``; ``M' = -d3 x n`` gives
    the normal force ``n.N = K uhat' = -K beta`` (``N`` the inward normal), and ``n' =
    q N`` (a load ``q`` pushing outwards) gives ``T' = -K beta / rho`` and ``q = T/rho``;
    at ``S2`` the tail carries nothing (``m = n = 0``: the rod leaves where ``uhat =
    1/rho``), so ``T(S) = K beta (S2 - S) / rho`` (tension), ``q(S) = K beta (S2 - S) /
    rho^2 >= 0``, and the jump of the normal force is a point force ``K beta`` outwards at
    ``S2``. The base moment is ``M(0) = -K beta S2``.

    Returns a dict: ``M0``, ``tension(S)``, ``line_load(S)``, ``point_force``, ``total``
    (the resultant contact force ``(2,)``: ``int q nu ds + K beta nu(S2)``), ``tip``
    ``(2,)`` (by quadrature of the clothoid).
    """
    from scipy.integrate import quad

    k = 1.0 / rho

    def nu(s):
        return np.array([np.cos(k * s), np.sin(k * s)])

    th2 = k * S2 + np.pi / 2

    def th(s):
        return th2 + k * (s - S2) - 0.5 * beta * (s - S2) ** 2

    tip = rho * nu(S2) + np.array([quad(lambda s: np.cos(th(s)), S2, L, epsabs=0, epsrel=rtol)[0],
                                   quad(lambda s: np.sin(th(s)), S2, L, epsabs=0, epsrel=rtol)[0]])
    def load(s, i):
        return K * beta * (S2 - s) / rho**2 * nu(s)[i]

    total = np.array([quad(load, 0, S2, args=(i,), epsabs=0, epsrel=rtol)[0]
                      for i in (0, 1)]) + K * beta * nu(S2)
    return {"M0": -K * beta * S2, "tension": lambda S: K * beta * (S2 - S) / rho,
            "line_load": lambda S: K * beta * (S2 - S) / rho**2, "point_force": K * beta,
            "total": total, "tip": tip}


def helix_radius(kappa: float, tau: float) -> float:
    """Radius ``kappa / (kappa^2 + tau^2)`` of the helix with curvature ``kappa`` and
    torsion ``tau`` (its pitch parameter is ``tau / (kappa^2 + tau^2)``)."""
    return kappa / (kappa * kappa + tau * tau)


def pole_helix(a: float, c: float, omega: float, U: float, si_formula: bool = False):
    """The helix of SI Sec. 8F wound on a pole: radius ``alpha = a + c``, torsion
    ``tau = omega / U`` (SI Eq. 60). A helix of radius ``alpha`` and angle ``phi``
    (``tan phi`` = pitch / radius) has ``kappa = cos^2 phi / alpha``, ``tau = sin phi cos
    phi / alpha = sin(2 phi) / (2 alpha)``, so ``sin(2 phi) = 2 alpha omega / U``. The SI
    writes ``sin(2 phi) = omega (a + c) / U``, a factor 2 short (``si_formula = True``):
    with that angle, ``kappa = cos^2 phi / alpha`` and ``tau`` describe a helix of radius
    ``alpha / (1 + 3 sin^2 phi)``, inside the pole.

    Returns ``(phi, khat)``, ``khat = cos^2 phi / alpha`` the frozen curvature."""
    alpha = a + c
    phi = 0.5 * np.arcsin((1.0 if si_formula else 2.0) * alpha * omega / U)
    return phi, np.cos(phi) ** 2 / alpha


def mechanical_pole_helix_angle(K: float, K3: float, kappa_hat: float, tau_hat: float,
                                alpha: float) -> float:
    """Angle of the uniform helix of radius ``alpha`` that a rod of bending and twisting
    stiffnesses ``K, K3`` with intrinsic curvature ``kappa_hat`` and torsion ``tau_hat``
    (``uhat3 = 0``) takes on a frictionless infinite pole, away from its ends.

    On the helix, with the curvature aligned with the intrinsic one, ``m = M_b B + M_t
    T``, ``M_b = K (cos^2 phi/alpha - kappa_hat)``, ``M_t = K3 (sin phi cos phi/alpha -
    tau_hat)``. A frictionless pole exerts radial forces only: no force along the axis
    and no moment about it, so ``n.e_z = 0`` and ``(m + r x n).e_z = 0`` on every section;
    with ``n = n_T T + n_B B``, ``n_B = M_t kappa - M_b tau`` (moment balance) these give
    ``M_b sin(2 phi) = M_t cos(2 phi)``, the same as minimising the energy per length over
    ``phi``. It is the SI's kinematic angle (torsion ``tau_hat``) only for ``K3 -> inf``.
    """
    from scipy.optimize import brentq

    def f(ph):
        return (K * (np.cos(ph) ** 2 / alpha - kappa_hat) * np.sin(2 * ph)
                - K3 * (np.sin(ph) * np.cos(ph) / alpha - tau_hat) * np.cos(2 * ph))

    return brentq(f, 1e-9, np.pi / 4 - 1e-9)
