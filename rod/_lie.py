"""Vectorised rotations and rigid motions: hat maps, Rodrigues, the SE(3) exponential.

All functions act on stacks: a leading axis of any length, so that a whole rod is
processed in one call.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cross", "hat", "rodrigues", "se3_exp", "prefix_compose", "rotation_about"]

# Below this rotation angle the trigonometric coefficients are replaced by their
# Taylor series; at 1e-4 the truncated series error is ~1e-20 (round-off wins).
_SMALL_ANGLE = 1e-4


def hat(w: np.ndarray) -> np.ndarray:
    """Skew matrices ``[w]_x`` of vectors ``w``, shape ``(..., 3) -> (..., 3, 3)``."""
    w = np.asarray(w, dtype=float)
    z = np.zeros(w.shape[:-1])
    return np.stack(
        [
            np.stack([z, -w[..., 2], w[..., 1]], -1),
            np.stack([w[..., 2], z, -w[..., 0]], -1),
            np.stack([-w[..., 1], w[..., 0], z], -1),
        ],
        -2,
    )


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` along the last axis (component-wise: several times faster than np.cross)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def _coefficients(theta: np.ndarray):
    """``sin t / t``, ``(1 - cos t) / t^2`` and ``(t - sin t) / t^3`` without cancellation."""
    theta = np.atleast_1d(theta)
    small = theta < _SMALL_ANGLE
    t = np.where(small, 1.0, theta)
    st, ct = np.sin(t), np.cos(t)
    a = st / t
    b = (1.0 - ct) / (t * t)
    c = (t - st) / (t * t * t)
    if small.any():
        t2 = theta[small] ** 2
        a[small] = 1.0 - t2 / 6.0 + t2 * t2 / 120.0
        b[small] = 0.5 - t2 / 24.0 + t2 * t2 / 720.0
        c[small] = 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0
    return a, b, c


def rodrigues(w: np.ndarray) -> np.ndarray:
    """Rotation matrices ``exp([w]_x)``, shape ``(..., 3) -> (..., 3, 3)``."""
    w = np.asarray(w, dtype=float)
    theta = np.linalg.norm(w, axis=-1)
    a, b, _ = _coefficients(theta)
    a, b = a.reshape(theta.shape), b.reshape(theta.shape)
    W = hat(w)
    eye = np.broadcast_to(np.eye(3), W.shape)
    return eye + a[..., None, None] * W + b[..., None, None] * (W @ W)


def se3_exp(w: np.ndarray, v: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Homogeneous matrices of the rigid motions ``exp`` of twists ``(w, v)``.

    Parameters
    ----------
    w, v
        Angular and linear parts, shape ``(m, 3)`` each.
    out
        Optional ``(m, 4, 4)`` array to fill.

    Returns
    -------
    numpy.ndarray
        Shape ``(m, 4, 4)``: rotation ``exp([w]_x)`` and translation ``V v`` with
        ``V = I + (1 - cos t)/t^2 W + (t - sin t)/t^3 W^2``, ``t = |w|``. For a twist held
        constant over a step this is the exact flow of ``R' = R [w]_x, r' = R v``.
        Evaluated with ``W^2 = w w^T - t^2 I`` so that no matrix product is formed.
    """
    w = np.asarray(w, dtype=float).reshape(-1, 3)
    v = np.asarray(v, dtype=float).reshape(-1, 3)
    t2 = np.einsum("mi,mi->m", w, w)
    a, b, c = _coefficients(np.sqrt(t2))
    T = np.zeros((w.shape[0], 4, 4)) if out is None else out
    R = T[:, :3, :3]
    np.multiply((b[:, None] * w)[:, :, None], w[:, None, :], out=R)
    diag = 1.0 - b * t2
    aw = a[:, None] * w
    R[:, 0, 0] += diag
    R[:, 1, 1] += diag
    R[:, 2, 2] += diag
    R[:, 0, 1] -= aw[:, 2]
    R[:, 1, 0] += aw[:, 2]
    R[:, 0, 2] += aw[:, 1]
    R[:, 2, 0] -= aw[:, 1]
    R[:, 1, 2] -= aw[:, 0]
    R[:, 2, 1] += aw[:, 0]
    wv = np.einsum("mi,mi->m", w, v)
    T[:, :3, 3] = ((1.0 - c * t2)[:, None] * v + b[:, None] * cross(w, v)
                   + (c * wv)[:, None] * w)
    T[:, 3, :3] = 0.0
    T[:, 3, 3] = 1.0
    return T


def prefix_compose(T: np.ndarray, inplace: bool = False) -> np.ndarray:
    """Inclusive prefix products ``P[j] = T[0] @ T[1] @ ... @ T[j]`` along axis 0.

    A Hillis-Steele scan: ``ceil(log2 m)`` batched matrix products instead of a Python
    loop over the ``m`` factors, and round-off that grows with ``log m``.
    """
    P = np.asarray(T, dtype=float) if inplace else np.array(T, dtype=float, copy=True)
    k = 1
    m = P.shape[0]
    while k < m:
        P[k:] = P[:-k] @ P[k:]
        k *= 2
    return P


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix by ``angle`` about the unit vector ``axis`` (right-hand rule)."""
    axis = np.asarray(axis, dtype=float)
    return rodrigues(axis / np.linalg.norm(axis) * angle)


def unit(v) -> np.ndarray:
    """``v / |v|`` for any finite nonzero ``v`` ``(3,)``: scaled by its largest entry
    first, so that neither ``1e300`` (whose square overflows) nor ``1e-300`` (whose
    square underflows) loses the direction."""
    v = np.asarray(v, dtype=float)
    w = v / np.max(np.abs(v))
    return w / np.linalg.norm(w)
