"""Exact answers for transport along the stem (SI Eqs. 36-47), each derived in its docstring.

Notation: ``xi = |S - S_c|`` the distance from the source section, ``tau = xi/U`` the
transit time, linear Dirichlet data ``a(t) = (a1, a2)`` (``A = a1 x1 + a2 x2`` on the
source section) held at ``a(0)`` for ``t < 0`` (constant history, SI Sec. 8C). On a
section with principal axes (SI Eq. 14) the moments of a linear field are
``int x1 A = a1 I2`` and ``int x2 A = a2 I1`` (``I2 = int x1^2``, ``I1 = int x2^2``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import jnp_zeros


def rotate(a1, a2, phi):
    """Coefficients of the linear profile ``a1 x1 + a2 x2`` turned by ``phi`` about the
    centre: ``A(x) = A0(R(-phi) x) = (R(phi) a) . x``."""
    c, s = np.cos(phi), np.sin(phi)
    return c * a1 - s * a2, s * a1 + c * a2


def delayed_moments(S, t, data, *, U, Q, S_c, I1, I2, omega=0.0, both_ways=False):
    """Moments ``(int x1 A, int x2 A)`` ``(n, 2)`` of the exact ``D = 0`` solution.

    With ``D = 0`` the transport ``dA/dt + sigma U dA/dS + omega d_theta A = -Q A``
    (SI Eqs. 36, 46) is solved along characteristics: the section at distance ``xi`` holds
    what left the source ``tau = xi/U`` earlier, turned by ``omega tau`` (the rotational
    flux ``omega r e_theta``) and damped by ``exp(-Q tau)``::

        A(x, S, t) = A_src(R(-omega tau) x, t - tau) exp(-Q tau),

    SI Eq. 38 for ``omega = 0`` and, in steady state, SI Eq. 47 (whose printed phase
    ``omega/U sign(s - s_c)`` lacks the factor ``|s - s_c|``; the phase is
    ``omega |s - s_c|/U``, the one of SI Eqs. 57-58). For linear data the moments follow
    from :func:`rotate`. Above a basipetal source (``both_ways=False``) there is none.

    Parameters
    ----------
    S
        Material points ``(n,)`` (``gamma = 1``).
    data
        ``data(t) -> (a1, a2)`` for arrays ``t >= 0``.
    """
    S = np.asarray(S, float)
    xi = np.abs(S - S_c)
    tau = xi / U
    a1, a2 = data(np.maximum(t - tau, 0.0))
    b1, b2 = rotate(np.asarray(a1, float), np.asarray(a2, float), omega * tau)
    amp = np.exp(-Q * tau)
    out = np.stack([b1 * amp * I2, b2 * amp * I1], axis=1)
    if not both_ways:
        out[S > S_c] = 0.0
    return out


def uniform_growth_amplitude(S, t, *, U, Q, L, c):
    """Emission time ``t0`` ``(n,)`` and amplitude factor ``(n,)`` of the exact ``D = 0``
    solution from a tip source at ``S = L`` under uniform growth ``gamma = 1 + c t``
    (``gamma = 1`` and a steady state for ``t < 0``).

    In material coordinates (tissue._axial, Eq. (*)) with ``gamma`` uniform::

        dA/dt - (U/gamma) dA/dS = -(Q + gamma'/gamma) A.

    The characteristic ``dS/dt = -U/gamma`` covers the material distance
    ``xi = L - S = (U/c) ln(gamma(t)/gamma(t0))`` between the emission time ``t0`` and
    ``t``, so ``gamma(t0) = gamma(t) exp(-c xi/U)``. Along it ``d ln A/dt = -Q -
    gamma'/gamma``, so ``A = A_src(t0) exp(-Q (t - t0)) gamma(t0)/gamma(t)``: turnover and
    the dilution by growth. If ``gamma(t0) < 1`` the parcel was already in the stem at
    ``t = 0``, at ``xi0 = xi - (U/c) ln gamma(t)`` where the steady state held
    ``A_src(0) exp(-Q xi0/U)``; then ``A = A_src(0) exp(-Q xi0/U) exp(-Q t)/gamma(t)``
    (and ``t0 = 0`` is returned, the data being held at ``a(0)``).
    """
    xi = L - np.asarray(S, float)
    g = 1.0 + c * t
    g0 = g * np.exp(-c * xi / U)
    t0 = (g0 - 1.0) / c
    amp = np.exp(-Q * (t - t0)) * g0 / g
    before = g0 < 1.0
    xi0 = xi - (U / c) * math.log(g)
    amp = np.where(before, np.exp(-Q * np.where(before, xi0, 0.0) / U) * math.exp(-Q * t) / g,
                   amp)
    return np.maximum(t0, 0.0), amp


def neumann_disk_eigenvalues(a: float, count: int) -> np.ndarray:
    """The ``count`` smallest Neumann eigenvalues of ``-Laplace`` on the disk of radius
    ``a``, with multiplicity, ``0`` first.

    Separation ``J_m(k r) (cos m theta, sin m theta)`` and ``d/dr = 0`` at ``r = a``:
    ``k = j'_{m,n}/a`` with ``J_m'(j'_{m,n}) = 0``; twice for ``m >= 1`` (cos and sin),
    once for ``m = 0`` (whose first root ``0`` is the constant). First roots: 1.8412 (m=1),
    3.0542 (m=2), 3.8317 (m=0), 4.2012 (m=3), 5.3176 (m=4), 5.3314 (m=1).
    """
    roots = [0.0]
    for m in range(0, count + 1):
        z = jnp_zeros(m, count) if m else jnp_zeros(0, count)
        roots += list(z) * (2 if m else 1)
    return (np.sort(np.array(roots))[:count] / a) ** 2


def fourier_bessel_weights(n_terms: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """Roots ``j_n`` of ``J1'`` and the weights ``w_n = 8/(j_n^2 (j_n^2 - 1))``, ``(n,)``
    each: the fraction of ``int x1^2`` carried by the Neumann mode ``J1(j_n r/a) cos theta``.

    Expand ``r = sum_n b_n J1(j_n r/a)`` on ``[0, a]`` (weight ``r``). With
    ``int_0^j x^2 J1 dx = j^2 J2(j)`` and, at ``J1'(j) = 0``, ``J2(j) = J1(j)/j``:
    ``int_0^a r^2 J1(j r/a) dr = a^3 J1(j)/j^2``, and the norm
    ``int_0^a J1(j r/a)^2 r dr = (a^2/2)(1 - 1/j^2) J1(j)^2``, so
    ``b_n = 2 a/((j_n^2 - 1) J1(j_n))``. The moment of the mode,
    ``int x1 b_n J1 cos theta = pi b_n a^3 J1(j_n)/j_n^2``, over ``int x1^2 = pi a^4/4``:
    ``w_n = 8/(j_n^2 (j_n^2 - 1))`` (Parseval: ``sum w_n = 1``; ``w_1 = 0.98743``). The
    tail beyond ``n`` terms is ``~ 8/(3 pi^4 n^3)``.
    """
    j = jnp_zeros(1, n_terms)
    return j, 8.0 / (j**2 * (j**2 - 1.0))


def steady_mode_profile(xi, mu, *, U, D_axial=0.0, length=math.inf):
    """Steady ``c(xi)`` ``(n,)`` of one section mode: ``U c' - D_axial c'' + mu c = 0`` on
    ``[0, length]``, ``c(0) = 1``, ``c'(length) = 0`` (outflow: no diffusive flux).

    ``D_axial = 0``: ``exp(-mu xi/U)``. Otherwise the roots of ``D r^2 - U r - mu = 0``,
    ``r_- < 0 < r_+``, and ``c = alpha e^{r_- xi} + beta e^{r_+ (xi - length)}`` with
    ``alpha + beta e^{-r_+ length} = 1`` and ``alpha r_- e^{r_- length} + beta r_+ = 0``.
    """
    xi = np.asarray(xi, float)
    if D_axial == 0.0:
        return np.exp(-mu * xi / U)
    disc = math.sqrt(U * U + 4.0 * D_axial * mu)
    rm = (U - disc) / (2.0 * D_axial)
    rp = (U + disc) / (2.0 * D_axial)
    if not math.isfinite(length):
        return np.exp(rm * xi)
    k = -rm * math.exp(rm * length) / rp  # beta = k alpha
    alpha = 1.0 / (1.0 + k * math.exp(-rp * length))
    return alpha * (np.exp(rm * xi) + k * np.exp(rp * (xi - length)))


def bessel_moment_ratio(xi, *, a, U, Q, D_section, D_axial=0.0, length=math.inf,
                        n_terms=400):
    """``int x1 A / int x1^2`` ``(n,)`` of the exact steady state on the disk of radius
    ``a`` with the profile ``A = x1`` on the source section (SI Eq. 37 with diffusion).

    The linear profile is not a Neumann eigenfunction (its normal derivative at the wall
    is ``cos theta``, not 0): ``x1 = sum_n b_n J1(j_n r/a) cos theta``
    (:func:`fourier_bessel_weights`). Each term is a section mode of decay
    ``mu_n = Q + D_section (j_n/a)^2`` carried along the stem
    (:func:`steady_mode_profile`), so::

        int x1 A / int x1^2 = sum_n w_n c_n(xi),

    which falls faster than ``exp(-Q xi/U)``: with ``D_axial = 0``, at least as fast as
    ``exp(-(Q + D_section (1.8412/a)^2) xi/U)`` (98.7 % of the weight) and exactly
    ``exp(-Q xi/U)`` only at ``D_section = 0``.
    """
    j, w = fourier_bessel_weights(n_terms)
    w = np.append(w, 1.0 - w.sum())  # the tail, decaying as its first term (a bound)
    j = np.append(j, j[-1])
    xi = np.asarray(xi, float)
    out = np.zeros(xi.shape)
    for jn, wn in zip(j, w, strict=True):
        mu = Q + D_section * (jn / a) ** 2
        out += wn * steady_mode_profile(xi, mu, U=U, D_axial=D_axial, length=length)
    return out
