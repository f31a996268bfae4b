"""Shape metrics of SI Sec. 5: alignment, mean curvature, mean squared torsion."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._frames import RodShape, frenet

__all__ = ["Metrics", "metrics", "trapezoid"]


def trapezoid(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Trapezoidal rule along axis 0."""
    dx = np.diff(x)
    return np.tensordot(dx, 0.5 * (y[1:] + y[:-1]), axes=(0, 0))


@dataclass(frozen=True)
class Metrics:
    """SI Sec. 5 metrics of one configuration (all averaged over material length ``L``)."""

    length: float
    alignment: float
    curvature: float
    torsion: float


def metrics(shape: RodShape, u: np.ndarray, gamma: np.ndarray | float = 1.0,
            vertical: np.ndarray = (0.0, 0.0, 1.0), floor: float = 1e-10) -> Metrics:
    """SI Sec. 5 metrics, integrals over the material arc length by the trapezoidal rule.

    - alignment ``= (1/L) int_0^L (d3 . e_z)^2 dS``;
    - curvature ``= (1/L) int_0^L sqrt(u1^2 + u2^2) dS``;
    - torsion ``= (1/L) int_0^L ((u2' u1 - u1' u2) / (u1^2 + u2^2))^2 dS``, the prime the
      derivative in current arc length as in SI Eq. 7; points with ``kappa < floor`` carry
      no normal and contribute zero;
    - length: the current length ``l = int gamma dS``.

    ``vertical`` is ``e_z`` of the alignment; pass the upward direction of the scene.
    """
    S = shape.S
    L = S[-1] - S[0]
    u = np.asarray(u, dtype=float)
    gamma = np.broadcast_to(np.asarray(gamma, dtype=float), S.shape)
    ez = np.asarray(vertical, dtype=float)
    ez = ez / np.linalg.norm(ez)
    align = (shape.d3 @ ez) ** 2
    kappa, tau = frenet(S, u, gamma, floor)
    rate = tau - u[:, 2]
    return Metrics(
        length=float(shape.length),
        alignment=float(trapezoid(align, S) / L),
        curvature=float(trapezoid(kappa, S) / L),
        torsion=float(trapezoid(rate**2, S) / L),
    )
