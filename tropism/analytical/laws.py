"""Exact solutions the tests check against, each with its derivation in the docstring."""

from __future__ import annotations

import numpy as np
from scipy.special import fresnel


def helix(S: np.ndarray, u: np.ndarray, gamma: float = 1.0):
    """Rod with constant Darboux vector ``u`` and stretch ``gamma`` from the identity frame.

    ``R' = R [gamma u]_x``, ``r' = R gamma e3`` with constant coefficients is the one-
    parameter subgroup of SE(3): ``R(S) = exp(S gamma [u]_x)``,
    ``r(S) = (S I + (1 - cos q)/|w|^2 W + (q - sin q)/|w|^3 W^2) gamma e3``, ``q = |w| S``,
    ``w = gamma u``. Written out with the Rodrigues formula, independently of the code.
    """
    u = np.asarray(u, float)
    w = gamma * u
    k = np.linalg.norm(w)
    W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    W2 = W @ W
    e3 = np.array([0.0, 0.0, gamma])
    R, r = [], []
    for x in S:
        q = k * x
        # 1 - cos q = 2 sin^2(q/2) and the series of q - sin q avoid cancellation
        one_m_cos = 2.0 * np.sin(q / 2) ** 2 / k**2
        q_m_sin = (q**3 / 6 - q**5 / 120 + q**7 / 5040) if q < 1e-2 else q - np.sin(q)
        R.append(np.eye(3) + np.sin(q) / k * W + one_m_cos * W2)
        r.append((x * np.eye(3) + one_m_cos * W + q_m_sin / k**3 * W2) @ e3)
    return np.array(r), np.array(R)


def clothoid(S: np.ndarray, b: float):
    """Planar rod with ``u = (0, b S, 0)`` from the identity frame (an Euler spiral).

    ``d3' = u2 d1`` in the (d3, d1) = (z, x) plane, so the tangent angle from ``e_z``
    towards ``e_x`` is ``theta = b S^2 / 2`` and
    ``x = int_0^S sin(b s^2/2) ds``, ``z = int_0^S cos(b s^2/2) ds``: with
    ``s = sqrt(pi/b) t``, the Fresnel integrals ``x = sqrt(pi/b) S_F(S sqrt(b/pi))``,
    ``z = sqrt(pi/b) C_F(S sqrt(b/pi))``.
    """
    c = np.sqrt(np.pi / b)
    sf, cf = fresnel(S / c)
    return np.stack([c * sf, np.zeros_like(S), c * cf], axis=1)


def sine_law_steady_angle(S: np.ndarray, C: float, xi: float) -> np.ndarray:
    """Steady planar shape under gravitropism with autotropism, base clamped horizontally.

    With theta the tangent angle above the horizontal and ``u2 = theta'``, SI Eq. 61 without
    touch reads ``d u2/dt = C cos(theta) - xi u2``; at steady state ``theta' = (C/xi) cos
    theta``, ``theta(0) = 0``, whose solution is the Gudermannian
    ``theta(S) = arcsin(tanh(C S / xi))``.
    """
    return np.arcsin(np.tanh(C * S / xi))


def thigmotropism_curvature(S, t, C, Q, U):
    """SI Eq. 59: ``kappa = C exp(-Q S/U) t`` (contact at ``S = 0``, no decay)."""
    return C * np.exp(-Q * np.asarray(S) / U) * t


def arc_alignment(k: float, L: float) -> float:
    """Alignment ``(1/L) int_0^L cos^2(k S) dS = 1/2 + sin(2kL)/(4kL)`` of a circular arc
    starting vertically (``d3 . e_z = cos(k S)``)."""
    return 0.5 + np.sin(2 * k * L) / (4 * k * L)
