"""Shape metrics of SI Sec. 5: alignment, mean curvature, mean squared torsion."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._frames import RodShape, frenet

__all__ = ["Metrics", "metrics", "trapezoid"]

# numpy's trapezoidal rule, the same formula as scipy.integrate.trapezoid: importing
# scipy.integrate would cost every run ~0.1 s of start-up (it pulls in scipy.optimize,
# scipy.linalg and scipy.special) for a three-line rule.
_trapezoid = getattr(np, "trapezoid", None) or np.trapz  # noqa: NPY201 - numpy < 2


def trapezoid(y: np.ndarray, x: np.ndarray, axis: int = 0) -> np.ndarray:
    """Trapezoidal rule ``int y dx`` along ``axis`` (default 0, the nodes), as
    ``scipy.integrate.trapezoid(y, x, axis=axis)``.

    Parameters
    ----------
    y
        Samples, ``(n, ...)`` for ``axis = 0``.
    x
        Sample points, ``(n,)``.
    """
    return _trapezoid(y, x, axis=axis)


@dataclass(frozen=True)
class Metrics:
    """SI Sec. 5 metrics of one configuration (all averaged over material length ``L``)."""

    length: float
    alignment: float
    curvature: float
    torsion: float


def metrics(shape: RodShape, u: np.ndarray, gamma: np.ndarray | float = 1.0,
            vertical: np.ndarray = (0.0, 0.0, 1.0), floor: float = 1e-10, *,
            kappa_tau: tuple[np.ndarray, np.ndarray] | None = None) -> Metrics:
    """SI Sec. 5 metrics, integrals over the material arc length by the trapezoidal rule.

    - alignment ``= (1/L) int_0^L (d3 . e_z)^2 dS``;
    - curvature ``= (1/L) int_0^L sqrt(u1^2 + u2^2) dS``;
    - torsion ``= (1/L) int_0^L ((u2' u1 - u1' u2) / (u1^2 + u2^2))^2 dS``, the prime the
      derivative in current arc length as in SI Eq. 7; points with ``kappa < floor`` carry
      no normal and contribute zero;
    - length: the current length ``l = int gamma dS``.

    Parameters
    ----------
    shape
        The configuration, ``n`` nodes.
    u
        Curvature, ``(n, 3)``.
    gamma
        Stretch, broadcast to ``(n,)``.
    vertical
        ``e_z`` of the alignment, ``(3,)``: pass the upward direction of the scene.
    floor
        Curvature below which the torsion is not defined (see :func:`rod.frenet`).
    kappa_tau
        ``frenet(S, u, gamma, floor)`` if the caller has it already (an output step
        computes both): skips the second finite-difference pass.
    """
    S = shape.S
    L = S[-1] - S[0]
    u = np.asarray(u, dtype=float)
    ez = np.asarray(vertical, dtype=float)
    ez = ez / np.linalg.norm(ez)
    if kappa_tau is None:
        gamma = np.broadcast_to(np.asarray(gamma, dtype=float), S.shape)
        kappa_tau = frenet(S, u, gamma, floor)
    kappa, tau = kappa_tau
    f = np.empty((S.size, 3))
    f[:, 0] = shape.d3 @ ez
    f[:, 0] *= f[:, 0]
    f[:, 1] = kappa
    np.subtract(tau, u[:, 2], out=f[:, 2])
    f[:, 2] *= f[:, 2]
    align, curv, tors = trapezoid(f, S) / L  # one pass for the three integrals
    return Metrics(length=float(shape.length), alignment=float(align),
                   curvature=float(curv), torsion=float(tors))
