"""The drift solution as a function of the direction ``f``, for many directions at once.

The rod needs the auxin moments (SI Eq. 24) at every node every step, with
``f = (g.d1, g.d2)``, ``|f| <= 1``, varying from node to node. The steady drift problem
(SI Eq. 27, :mod:`tissue._drift`) is linear in the load and its operator
``K(f) = D L + Q M + k (f1 B1 + f2 B2)`` is affine in ``f``, so ``A(f) = K(f)^{-1} b`` is a
smooth (rational) function of ``f`` on the unit disk. We solve it once on a polar grid and
interpolate:

    A(f) ~= sum_{j,l} L_j(rho) T_l(theta) A(rho_j, theta_l),      f = rho (cos theta, sin theta),

with ``L_j`` the Lagrange polynomials on the Chebyshev-Lobatto points of ``rho in [0, 1]``
(``rho_0 = 0`` is one direction, ``f = 0``, shared by all angles) and ``T_l`` the
trigonometric interpolant on ``theta_l = 2 pi l / n_theta``. Polar rather than tensor
Chebyshev in ``(f1, f2)``: for a disk the moments are a single harmonic in ``theta``, for
any shape a smooth periodic function, so few angles suffice; measured on a disk with
``k a/D = 100``, 193 polar directions reached a moment error 2e-5 where 289 tensor Chebyshev
directions had 1e-3.

For a layered disk the response to ``f`` is the response to ``|f| e1`` rotated: only the
``n_rho - 1`` radial directions are solved, and each is rotated to the ``n_theta`` angles by
periodic linear interpolation in the polar angle along each closed layer of the mesh (the
layers are circles, so the radial profile, and with it a resolved wall layer, is moved
without radial interpolation error).

Moments are computed from the same weights, ``moments(f) = weights(f) @ (fields @ W^T)``,
so a caller that keeps the growth field in the span of :attr:`DriftResponse.fields`
(coefficients ``weights(f)``) gets exactly these moments from it; the weights add to 1, so
``Q M0 = C_in - C_out`` holds to round-off for every ``f``.

The field itself is a much harder function of ``f`` than its moments when ``D`` is small:
the auxin piled against the wall in a layer of width ``~D/k`` moves round the wall with the
direction of ``f``, and a moving sharp layer needs many angles. ``validation/section.py``
reports both errors.
"""

from __future__ import annotations

import numpy as np

from ._drift import DriftOperator, DriftParams
from ._errors import TissueError, as_count
from ._modes import DENSE_LIMIT_BYTES
from ._section import Section

__all__ = ["DriftResponse"]

_MAX_N = 4096  # points in |f| or in the angle: far beyond any smooth response


def _lobatto01(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Chebyshev-Lobatto points of ``[0, 1]``, increasing, and their barycentric weights."""
    j = np.arange(n)
    x = 0.5 * (1.0 - np.cos(np.pi * j / (n - 1)))
    w = (-1.0) ** j
    w[0] *= 0.5
    w[-1] *= 0.5
    return x, w


def _lagrange(x: np.ndarray, nodes: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Barycentric Lagrange basis ``(m, n)`` at points ``x`` ``(m,)``."""
    d = x[:, None] - nodes[None, :]
    hit = d == 0.0
    d = np.where(hit, 1.0, d)
    L = w[None, :] / d
    L /= L.sum(axis=1, keepdims=True)
    rows = hit.any(axis=1)
    L[rows] = hit[rows]
    return L


def _trig(theta: np.ndarray, n: int) -> np.ndarray:
    """Trigonometric interpolation weights ``(m, n)`` on ``2 pi l/n``, ``n`` even."""
    d = theta[:, None] - 2 * np.pi * np.arange(n)[None, :] / n
    s = np.sin(0.5 * d)
    hit = np.abs(s) < 1e-15
    s = np.where(hit, 1.0, s)
    T = np.sin(0.5 * n * d) * np.cos(0.5 * d) / (n * s)
    rows = hit.any(axis=1)
    T[rows] = hit[rows]
    return T


def _as_directions(f) -> np.ndarray:
    try:
        f = np.asarray(f, dtype=float)
    except (TypeError, ValueError):
        raise TissueError("f", f"need directions of shape (m, 2), got {f!r}") from None
    if f.ndim == 1:
        f = f[None, :]
    if f.ndim != 2 or f.shape[1] != 2 or not np.all(np.isfinite(f)):
        raise TissueError("f", f"need finite directions of shape (m, 2), got {f.shape}")
    if np.any(np.hypot(f[:, 0], f[:, 1]) > 1.0 + 1e-12):
        raise TissueError("f", "directions must have |f| <= 1 (f = (g.d1, g.d2), |g| = 1)")
    return f


class DriftResponse:
    """Drift fields and moments for many directions ``f``, precomputed once per section.

    Parameters
    ----------
    section
        The cross-section.
    params
        ``k, Q, r0, C_in, C_out, D`` (SI Eq. 27).
    n_rho
        Chebyshev-Lobatto points in ``|f| in [0, 1]`` (including ``f = 0``), ``>= 2``.
    n_theta
        Angles, even, ``>= 4``; default 32 when rotating (cheap), else 16.
    rotate
        Use the rotation symmetry of a disk (one solve per radius). Default: for layered
        disks.

    Attributes
    ----------
    directions
        The ``K = 1 + (n_rho - 1) n_theta`` directions solved or rotated to, ``(K, 2)``.
    fields
        The drift solutions there, ``(K, n_dofs)``.
    field_moments
        Their ``(M0, M1, M2)``, ``(K, 3)``.
    solves
        Number of drift solves made (each one or two factorizations, see ``_drift``).
    """

    def __init__(self, section: Section, params: DriftParams, *, n_rho: int = 13,
                 n_theta: int | None = None, rotate: bool | None = None):
        if rotate is None:
            rotate = section.kind == "disk" and section.layers is not None
        if n_theta is None:
            n_theta = 32 if rotate else 16
        n_rho = as_count("n_rho", n_rho, minimum=2, maximum=_MAX_N)
        n_theta = as_count("n_theta", n_theta, minimum=4, maximum=_MAX_N)
        if n_theta % 2:
            raise TissueError("n_theta", f"must be even and >= 4, got {n_theta}")
        n_fields = 1 + (n_rho - 1) * n_theta
        if 8.0 * n_fields * section.n_dofs > DENSE_LIMIT_BYTES:
            raise TissueError("n_rho", f"{n_fields:,} fields of {section.n_dofs:,} dofs need "
                                       f"{8e-9 * n_fields * section.n_dofs:.3g} GB, above "
                                       f"{DENSE_LIMIT_BYTES / 1e9:.3g} GB")
        if rotate and (section.kind != "disk" or section.layers is None):
            raise TissueError("rotate", "needs a layered disk (tissue.disk)")
        self.section = section
        self.params = params
        self.n_rho, self.n_theta = int(n_rho), int(n_theta)
        self.rotate = bool(rotate)
        self._rho, self._wr = _lobatto01(self.n_rho)
        self._theta = 2 * np.pi * np.arange(self.n_theta) / self.n_theta
        op = DriftOperator(section, params, cache=2)
        rho, th = self._rho[1:], self._theta
        dirs = [np.zeros(2)]
        fields = [op.field((0.0, 0.0))]
        self.solves = 1
        for r in rho:
            if self.rotate:
                base = op.field((r, 0.0))
                self.solves += 1
                fields.extend(_rotated(section, base, th))
            else:
                for t in th:
                    fields.append(op.field((r * np.cos(t), r * np.sin(t))))
                    self.solves += 1
            dirs.extend(r * np.stack([np.cos(th), np.sin(th)], axis=1))
        self.directions = np.array(dirs)
        self.fields = np.array(fields)
        W = np.stack([section.w0, section.w1, section.w2])
        self.field_moments = self.fields @ W.T
        self.operator = op

    @property
    def K(self) -> int:
        """Number of fields."""
        return int(self.fields.shape[0])

    def weights(self, f) -> np.ndarray:
        """Interpolation weights ``(m, K)`` for directions ``f`` ``(m, 2)``, ``|f| <= 1``:
        ``A(f) ~= weights(f) @ fields``. Rows add to 1."""
        f = _as_directions(f)
        rho = np.hypot(f[:, 0], f[:, 1])
        th = np.mod(np.arctan2(f[:, 1], f[:, 0]), 2 * np.pi)
        Lr = _lagrange(rho, self._rho, self._wr)  # (m, n_rho)
        Tt = _trig(th, self.n_theta)  # (m, n_theta)
        out = np.empty((f.shape[0], self.K))
        out[:, 0] = Lr[:, 0]
        out[:, 1:] = (Lr[:, 1:, None] * Tt[:, None, :]).reshape(f.shape[0], -1)
        return out

    def moments(self, f) -> np.ndarray:
        """``(M0, M1, M2)`` ``(m, 3)`` for directions ``f`` ``(m, 2)`` (SI Eq. 24)."""
        return self.weights(f) @ self.field_moments

    def field(self, f) -> np.ndarray:
        """Interpolated fields ``(m, n_dofs)`` for directions ``f`` ``(m, 2)``."""
        return self.weights(f) @ self.fields


def _rotated(section: Section, A: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """``A(R(-theta) x)`` for each angle, ``(n_theta, n_dofs)``: the response to ``f``
    rotated by ``theta``, by periodic linear interpolation in the angle along each layer.

    Interpolating a sharp wall layer between nodes does not conserve its moments, so each
    rotated field is then corrected by the linear function ``c0 + c1 x1 + c2 x2`` that gives
    it the exactly rotated moments ``(M0, R(theta) (M1, M2))`` of ``A`` (the moment vectors
    are diagonal on ``1, x1, x2``: ``w0 @ 1 = area``, ``w1 @ x1 = I2``, ``w2 @ x2 = I1``).
    """
    s = section
    m0, m1, m2 = s.w0 @ A, s.w1 @ A, s.w2 @ A
    out = _interp_layers(s, A, theta)
    c, si = np.cos(theta), np.sin(theta)
    d0 = m0 - out @ s.w0
    d1 = c * m1 - si * m2 - out @ s.w1
    d2 = si * m1 + c * m2 - out @ s.w2
    out += (d0[:, None] / s.area + d1[:, None] / s.I2 * s.x1[None, :]
            + d2[:, None] / s.I1 * s.x2[None, :])
    return out


def _interp_layers(section: Section, A: np.ndarray, theta: np.ndarray) -> np.ndarray:
    out = np.empty((theta.size, A.size))
    out[:] = A[None, :]  # the centre node keeps its value
    x1, x2 = section.x1, section.x2
    for nodes in section.layers:
        phi = np.mod(np.arctan2(x2[nodes], x1[nodes]), 2 * np.pi)
        order = np.argsort(phi)
        phi, idx = phi[order], nodes[order]
        xp = np.concatenate([phi[-1:] - 2 * np.pi, phi, phi[:1] + 2 * np.pi])
        fp = np.concatenate([A[idx[-1:]], A[idx], A[idx[:1]]])
        q = np.mod(phi[None, :] - theta[:, None], 2 * np.pi)
        out[:, idx] = np.interp(q.ravel(), xp, fp).reshape(q.shape)
    return out
