"""Exact linearisation of the discrete kinematics: how the nodal positions of the rod
built by :class:`~rod.FrameIntegrator` (SI Eqs. 3-4, Magnus steps on SE(3)) respond to a
change ``du`` of the nodal curvature.

The continuum tangent of :mod:`rod._tangent` integrates ``dpsi' = gamma R du``,
``dr' = gamma dpsi x d3`` at second order: right for smooth ``du``, off by O(1) for a
``du`` that varies from node to node, which is what a contact at every node of a wrapped
rod asks for (the fourth-order step weighs the four nodes around a segment, the
trapezoid two). The gap of a nodal contact therefore uses this exact map instead.

Segment ``k`` advances the pose by ``T_{k+1} = T_k exp(xi_k)``, ``xi_k = (w_k, v_k)`` the
Magnus twist of :meth:`~rod.FrameIntegrator.twists`, a function of ``gamma u`` at the four
nodes of its stencil (two for the second-order step). With spatial perturbations
``dT T^-1 = (dpsi, dr - dpsi x r)``:

    (dpsi, dr - dpsi x r)_{k+1} = (...)_k + Ad_{T_k} J_l(xi_k) dxi_k,

``J_l`` the left Jacobian of the SE(3) exponential (its series to fifth order: error
``|xi|^5 / 720``, below 1e-9 relative for ``|xi| < 0.1``), so that
``dr_j = sum_{k<j} (tau_k + omega_k x r_j)`` with ``(omega_k, tau_k) = Ad J dxi_k``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Kinematics"]

_SQRT3 = np.sqrt(3.0)
_GAUSS = np.array([0.5 - _SQRT3 / 6.0, 0.5 + _SQRT3 / 6.0])
# (x, y, z) -> (y, -x, 0): the linear part of the fourth-order Magnus term w x (g e3)
_M = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])


def _hat(w: np.ndarray) -> np.ndarray:
    z = np.zeros(w.shape[:-1])
    return np.stack([np.stack([z, -w[..., 2], w[..., 1]], -1),
                     np.stack([w[..., 2], z, -w[..., 0]], -1),
                     np.stack([-w[..., 1], w[..., 0], z], -1)], -2)


class Kinematics:
    """Sensitivities of the nodal positions to the nodal curvature, for a grid of ``n``
    nodes with spacing ``h`` and a Magnus step of ``order`` 2 or 4 (as
    :class:`~rod.FrameIntegrator`)."""

    def __init__(self, n: int, h: float, order: int):
        self.n, self.h, self.order = n, h, order
        seg = np.arange(n - 1)
        if order == 4:
            self.first = np.clip(seg - 1, 0, n - 4)
            nodes = np.arange(4.0)
            self.weights = np.empty((2, n - 1, 4))  # Lagrange weights at the Gauss points
            for g, c in enumerate(_GAUSS):
                x = (seg - self.first) + c
                for k in range(4):
                    wk = np.ones(n - 1)
                    for m in range(4):
                        if m != k:
                            wk *= (x - nodes[m]) / (nodes[k] - nodes[m])
                    self.weights[g, :, k] = wk
        else:
            self.first = seg
            self.weights = np.zeros((2, n - 1, 4))
            self.weights[:, :, :2] = 0.5
        # (n-1, 4) stencil nodes (the second-order step uses two; the others weigh 0)
        self.index = np.minimum(self.first[:, None] + np.arange(4)[None, :], n - 1)

    def sensitivities(self, shape, u: np.ndarray, gamma: np.ndarray,
                      segs: np.ndarray) -> np.ndarray:
        """``G`` ``(K, 4, 6, 3)`` for the segments ``segs`` ``(K,)``: the spatial twist
        increment ``(omega_k, tau_k)`` of segment ``k`` is ``sum_i G[k, i]
        du[index[k, i]]``. The twists are those of :meth:`~rod.FrameIntegrator.twists`,
        recomputed here from the same stencils."""
        h = self.h
        idx = self.index[segs]  # (K, 4)
        W1, W2 = self.weights[0, segs], self.weights[1, segs]
        gw = gamma[idx]  # (K, 4)
        gu = gamma[idx][:, :, None] * u[idx]  # (K, 4, 3)
        a = (W1[:, :, None] * gu).sum(1)
        b = (W2[:, :, None] * gu).sum(1)
        ag, bg = (W1 * gw).sum(1), (W2 * gw).sum(1)
        K = segs.size
        w = 0.5 * h * (a + b)
        v = np.zeros((K, 3))
        v[:, 2] = 0.5 * h * (ag + bg)
        dxi = np.zeros((K, 4, 6, 3))
        dxi[:, :, 0:3, 0:3] = (0.5 * h * (W1 + W2) * gw)[:, :, None, None] * np.eye(3)
        if self.order == 4:
            c = _SQRT3 / 12.0 * h * h
            A, B = _hat(a), _hat(b)
            w += c * np.cross(a, b)
            v[:, 0] += c * (a[:, 1] * bg - b[:, 1] * ag)
            v[:, 1] -= c * (a[:, 0] * bg - b[:, 0] * ag)
            dxi[:, :, 0:3, 0:3] += c * ((W2 * gw)[:, :, None, None] * A[:, None]
                                        - (W1 * gw)[:, :, None, None] * B[:, None])
            dxi[:, :, 3:6, 0:3] = c * ((bg[:, None] * W1 - ag[:, None] * W2)
                                       * gw)[:, :, None, None] * _M
        # left Jacobian of exp on SE(3): sum_k ad^k / (k + 1)!
        ad = np.zeros((K, 6, 6))
        Wh, Vh = _hat(w), _hat(v)
        ad[:, 0:3, 0:3] = ad[:, 3:6, 3:6] = Wh
        ad[:, 3:6, 0:3] = Vh
        J = np.broadcast_to(np.eye(6), ad.shape).copy()
        term = J.copy()
        for k in range(1, 6):
            term = term @ (ad / (k + 1))
            J += term
        R, p = shape.R[segs], shape.r[segs]
        AdJ = np.empty((K, 6, 6))
        AdJ[:, 0:3] = R @ J[:, 0:3]
        AdJ[:, 3:6] = (_hat(p) @ R) @ J[:, 0:3] + R @ J[:, 3:6]
        return AdJ[:, None] @ dxi

    def compiled_sensitivities(self, kern, shape, u: np.ndarray, gamma: np.ndarray,
                               last: int) -> np.ndarray:
        """:meth:`sensitivities` of the segments ``0 .. last - 1`` by the compiled kernel
        ``kern`` (:mod:`rod._contact_kernel`; equal to round-off)."""
        G = np.empty((last, 4, 6, 3))
        kern.sensitivities(shape.R, shape.r, u, gamma, self.index, self.weights[0],
                           self.weights[1], self.h, self.order == 4, G)
        return G

    def span_states(self, G: np.ndarray, D: np.ndarray, lo: int, s0: int,
                    V0: np.ndarray, r: np.ndarray, nodes: np.ndarray):
        """``(dpsi, dr)``, ``(m, 3, q)`` each, at ``nodes`` (all ``>= s0``), ``G`` the
        sensitivities of the segments ``s0 .. max(nodes) - 1``, for ``du`` given at nodes
        ``lo, lo + 1, ...`` as affine maps ``D`` ``(., 3, q)``: from node ``s0``, whose
        ``dpsi``, ``dr`` are ``V0[0:3]``, ``V0[3:6]`` ``(3, q)``, by the exact increments
        of the segments ``s0 .. node - 1``: ``dpsi_j = dpsi_s + sum_k omega_k``,
        ``dr_j = dr_s + dpsi_s x (r_j - r_s) + sum_k (tau_k + omega_k x r_j)``."""
        last = int(nodes.max())
        q = D.shape[-1]
        cum = np.zeros((last - s0 + 1, 6, q))
        if last > s0:
            loc = self.index[s0:last] - lo  # (K, 4)
            inc = G[:, 0] @ D[loc[:, 0]]
            for i in range(1, 4):
                inc += G[:, i] @ D[loc[:, i]]  # (K, 6, q)
            np.cumsum(inc, axis=0, out=cum[1:])
        c = cum[nodes - s0]  # (m, 6, q)
        dpsi = V0[None, 0:3] + c[:, 0:3]
        dr = V0[None, 3:6] + c[:, 3:6] - _hat(r[nodes]) @ dpsi + _hat(r[s0])[None] @ V0[None, 0:3]
        return dpsi, dr

    def span_positions(self, G: np.ndarray, D: np.ndarray, lo: int, s0: int,
                       V0: np.ndarray, r: np.ndarray, nodes: np.ndarray) -> np.ndarray:
        """``dr`` ``(m, 3, q)`` at ``nodes`` (see :meth:`span_states`)."""
        return self.span_states(G, D, lo, s0, V0, r, nodes)[1]
