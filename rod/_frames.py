"""Kinematics of a growing, unshearable Kirchhoff rod (SI Sec. 1, Eqs. 1-4).

Given the Darboux vector ``u(S)`` in the local frame and the growth stretch
``gamma(S) = ds/dS``, the centreline and frame follow from

    r'(S) = gamma d3,        d_i'(S) = gamma u x d_i,          (SI Eqs. 3-4)

integrated from a clamped base. Writing the frame as the rotation ``R = [d1 d2 d3]``
the system is ``R' = R [gamma u]_x``, ``r' = R (gamma e3)``: a left-invariant flow on
SE(3) driven by the body twist ``xi = gamma (u, e3)``. Each segment is advanced by the
exact SE(3) exponential of a Magnus approximation of that twist, so a constant ``u``
(a helix) is reproduced to round-off whatever the mesh, and the frame stays orthonormal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ._lie import cross, prefix_compose, se3_exp

__all__ = ["RodShape", "FrameIntegrator", "frenet"]

_SQRT3 = np.sqrt(3.0)
# Gauss-Legendre points of [0, 1], used by the fourth-order Magnus step.
_GAUSS = np.array([0.5 - _SQRT3 / 6.0, 0.5 + _SQRT3 / 6.0])


@dataclass(frozen=True)
class RodShape:
    """A rod configuration at one instant.

    Attributes
    ----------
    S
        Material arc length of the nodes, ``(n,)``.
    s
        Current arc length of the nodes, ``(n,)``, ``s = int gamma dS``.
    r
        Centreline positions, ``(n, 3)``.
    R
        Frames, ``(n, 3, 3)``; column ``i`` of ``R[j]`` is ``d_{i+1}`` at node ``j``.
    """

    S: np.ndarray
    s: np.ndarray
    r: np.ndarray
    R: np.ndarray

    @property
    def d1(self) -> np.ndarray:
        return self.R[:, :, 0]

    @property
    def d2(self) -> np.ndarray:
        return self.R[:, :, 1]

    @property
    def d3(self) -> np.ndarray:
        return self.R[:, :, 2]

    @property
    def length(self) -> float:
        """Current length ``l = s(L)``."""
        return float(self.s[-1])


class FrameIntegrator:
    """Integrate SI Eqs. 3-4 on a fixed uniform grid of material points.

    Build once per discretisation, call many times: the interpolation weights of the
    Magnus step are precomputed and each call is a fixed number of vectorised array
    operations (no Python loop over nodes).

    Parameters
    ----------
    S
        Uniform material grid, ``(n,)``, ``n >= 3``.
    order
        ``4``: fourth-order Magnus step with the twist interpolated (cubic Lagrange) at
        the two Gauss points of each segment; ``2``: the midpoint twist. Both are exact
        for a constant twist.
    """

    def __init__(self, S: np.ndarray, order: int = 4):
        S = np.asarray(S, dtype=float)
        n = S.size
        if n < 3:
            raise ValueError("a rod needs at least 3 nodes")
        h = np.diff(S)
        if not np.allclose(h, h[0], rtol=1e-10, atol=0.0):
            raise ValueError("FrameIntegrator needs a uniform grid in S")
        if order not in (2, 4):
            raise ValueError("order must be 2 or 4")
        if order == 4 and n < 4:
            order = 2
        self.S = S
        self.h = float(h[0])
        self.order = order
        self.n = n
        if order == 4:
            self._gauss = self._gauss_matrix(n)

    @staticmethod
    def _gauss_matrix(n: int):
        """Sparse ``(2 (n-1), n)`` map from nodal values to values at the Gauss points.

        Rows ``0..n-2`` hold the first Gauss point of each segment, rows ``n-1..`` the
        second; each row is a four-point (cubic) Lagrange stencil, shifted inwards at the
        two end segments.
        """
        seg = np.arange(n - 1)
        first = np.clip(seg - 1, 0, n - 4)
        nodes = np.arange(4.0)
        rows, cols, vals = [], [], []
        for g, c in enumerate(_GAUSS):
            x = (seg - first) + c  # Gauss point, in units of h from node `first`
            for k in range(4):
                wk = np.ones(n - 1)
                for m in range(4):
                    if m != k:
                        wk *= (x - nodes[m]) / (nodes[k] - nodes[m])
                rows.append(g * (n - 1) + seg)
                cols.append(first + k)
                vals.append(wk)
        return sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(2 * (n - 1), n),
        )

    def twists(self, u: np.ndarray, gamma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Angular and linear parts ``(n-1, 3)`` of the per-segment Magnus twist."""
        u = np.asarray(u, dtype=float)
        gamma = np.broadcast_to(np.asarray(gamma, dtype=float), (self.n,))
        h = self.h
        m = self.n - 1
        if self.order == 2:
            om = gamma[:, None] * u
            w = 0.5 * h * (om[:-1] + om[1:])
            v = np.zeros_like(w)
            v[:, 2] = 0.5 * h * (gamma[:-1] + gamma[1:])
            return w, v
        nodal = np.empty((self.n, 4))
        nodal[:, :3] = gamma[:, None] * u
        nodal[:, 3] = gamma
        at = self._gauss @ nodal  # (2m, 4): twist (w, gamma e3) at both Gauss points
        a, b = at[:m], at[m:]
        w = 0.5 * h * (a[:, :3] + b[:, :3])
        v = np.zeros((m, 3))
        v[:, 2] = 0.5 * h * (a[:, 3] + b[:, 3])
        # Fourth-order Magnus term sqrt(3)/12 h^2 [X1, X2] for Y' = Y X, with
        # [X1, X2] = (w1 x w2, w1 x v2 - w2 x v1) and v = gamma e3, so that
        # w x (g e3) = g (w_y, -w_x, 0).
        c = _SQRT3 / 12.0 * h * h
        w += c * cross(a[:, :3], b[:, :3])
        v[:, 0] += c * (a[:, 1] * b[:, 3] - b[:, 1] * a[:, 3])
        v[:, 1] -= c * (a[:, 0] * b[:, 3] - b[:, 0] * a[:, 3])
        return w, v

    def __call__(
        self,
        u: np.ndarray,
        gamma: np.ndarray | float = 1.0,
        base_R: np.ndarray | None = None,
        base_r: np.ndarray | None = None,
    ) -> RodShape:
        """Shape of the rod with curvature ``u`` ``(n, 3)`` and stretch ``gamma`` ``(n,)``.

        ``base_R`` ``(3, 3)`` and ``base_r`` ``(3,)`` give the clamped frame and position
        at ``S = 0`` (SI Eq. 12); identity and origin by default.
        """
        gamma = np.broadcast_to(np.asarray(gamma, dtype=float), (self.n,))
        w, v = self.twists(u, gamma)
        T = np.empty((self.n, 4, 4))
        se3_exp(w, v, out=T[1:])
        T[0] = np.eye(4)
        if base_R is not None:
            T[0, :3, :3] = base_R
        if base_r is not None:
            T[0, :3, 3] = base_r
        T = prefix_compose(T, inplace=True)  # T[j] = base @ E_1 ... E_j
        s = np.empty(self.n)
        s[0] = 0.0
        np.cumsum(0.5 * self.h * (gamma[:-1] + gamma[1:]), out=s[1:])
        return RodShape(S=self.S, s=s, r=T[:, :3, 3], R=T[:, :3, :3])


def frenet(S: np.ndarray, u: np.ndarray, gamma: np.ndarray | float = 1.0,
           floor: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
    """Frenet curvature and torsion at the nodes (SI Eqs. 6-7).

    ``kappa = sqrt(u1^2 + u2^2)`` and ``tau = u3 + (u2' u1 - u1' u2) / kappa^2`` with the
    prime the derivative in current arc length, ``d/ds = (1/gamma) d/dS``, taken by
    second-order finite differences. Where ``kappa < floor`` the normal, and with it the
    torsion, is undefined: ``tau`` is returned as ``u3`` there.

    Returns
    -------
    kappa, tau
        Shape ``(n,)`` each.
    """
    u = np.asarray(u, dtype=float)
    gamma = np.broadcast_to(np.asarray(gamma, dtype=float), S.shape)
    kappa = np.hypot(u[:, 0], u[:, 1])
    du = np.gradient(u[:, :2], S, axis=0, edge_order=2) / gamma[:, None]
    k2 = kappa * kappa
    ok = kappa > floor
    twist = np.zeros_like(kappa)
    twist[ok] = (du[ok, 1] * u[ok, 0] - du[ok, 0] * u[ok, 1]) / k2[ok]
    return kappa, u[:, 2] + twist
