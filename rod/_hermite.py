"""The centreline between nodes: cubic Hermite interpolation of ``r`` with ``r' = gamma d3``
(SI Eq. 3), and the point of a rod closest to a straight line.

Used by the contact conditions (a contact point slides between nodes) and by first-contact
detection (a rod can cut an obstacle between two nodes that are both outside it).
"""

from __future__ import annotations

import numpy as np

from ._frames import RodShape

__all__ = ["point_at", "frame_at", "closest_to_line"]

_POWERS = np.arange(1, 7)


def cubic(shape: RodShape, gamma: np.ndarray, k: int) -> np.ndarray:
    """Power-basis coefficients ``(4, 3)`` of the Hermite cubic ``r(S_k + x h)``,
    ``x in [0, 1]``, matching ``r`` and ``r' = gamma d3`` (SI Eq. 3) at both nodes."""
    h = shape.S[1] - shape.S[0]
    r0, r1 = shape.r[k], shape.r[k + 1]
    t0 = h * gamma[k] * shape.R[k, :, 2]
    t1 = h * gamma[k + 1] * shape.R[k + 1, :, 2]
    return np.stack([r0, t0, 3.0 * (r1 - r0) - 2.0 * t0 - t1, 2.0 * (r0 - r1) + t0 + t1])


def point_at(shape: RodShape, gamma: np.ndarray, S: float):
    """Centreline at an arbitrary material point by cubic Hermite interpolation.

    On the segment ``[S_k, S_k+1]`` the interpolant matches ``r`` and ``r' = gamma d3``
    (SI Eq. 3) at both nodes: fourth-order accurate in ``r``, third in ``r'``.

    Returns
    -------
    k, x
        Segment index and local coordinate ``x = (S - S_k) / h`` in ``[0, 1]``.
    r, dr, ddr
        ``r(S)``, ``dr/dS`` and ``d2r/dS2``, ``(3,)`` each.
    """
    Sn = shape.S
    h = Sn[1] - Sn[0]
    k = min(max(int((S - Sn[0]) // h), 0), Sn.size - 2)
    x = (S - Sn[k]) / h
    c = cubic(shape, gamma, k)
    r = c[0] + x * (c[1] + x * (c[2] + x * c[3]))
    dr = (c[1] + x * (2.0 * c[2] + 3.0 * x * c[3])) / h
    ddr = (2.0 * c[2] + 6.0 * x * c[3]) / (h * h)
    return k, x, r, dr, ddr


def frame_at(shape: RodShape, k: int, x: float, d3: np.ndarray):
    """``d1, d2`` at ``S_k + x h``: ``d1`` interpolated linearly and made orthonormal to
    ``d3`` (second order; only used for contact angles)."""
    d1 = (1 - x) * shape.R[k, :, 0] + x * shape.R[k + 1, :, 0]
    d1 = d1 - (d1 @ d3) * d3
    d1 /= np.linalg.norm(d1)
    return d1, np.cross(d3, d1)


def closest_to_line(shape: RodShape, gamma: np.ndarray, point: np.ndarray,
                    P: np.ndarray, near: int | None = None) -> float:
    """Material point ``S`` where the rod comes closest to the line ``point + t a``
    (``P = I - a a^T``): the nearest node (or the node ``near``), then the exact minimum
    of ``|P (r - point)|^2`` (a degree-6 polynomial) along the Hermite cubics of the two
    segments around it."""
    v = (shape.r - point) @ P
    d2 = np.einsum("ij,ij->i", v, v)
    j = int(np.argmin(d2)) if near is None else int(near)
    best = (float(d2[j]), float(shape.S[j]))
    h = shape.S[1] - shape.S[0]
    for k in (j - 1, j):
        if not 0 <= k <= shape.S.size - 2:
            continue
        w = cubic(shape, gamma, k) @ P
        w[0] -= P @ point
        f = sum(np.convolve(w[:, i], w[:, i]) for i in range(3))  # ascending powers
        roots = np.roots((f[1:] * _POWERS)[::-1])
        x = roots.real[(np.abs(roots.imag) < 1e-9) & (roots.real > 0) & (roots.real < 1)]
        for xi in x:
            val = float(np.polynomial.polynomial.polyval(xi, f))
            if val < best[0]:
                best = (val, float(shape.S[k] + xi * h))
    return best[1]
