"""The growth field ``g`` on every cross-section and the moment integrals (SI Eqs. 16-21).

At each rod node ``j`` the growth field is a finite-element field ``g_j(x1, x2)`` on the
cross-section, evolved by

    dg/dt = sum_i beta_i (A_i - A*_i) - xi (g - gbar),              (SI Eqs. 18, 21, 48)

and turned into the rod's intrinsic curvature and stretch by the moment integrals

    uhat1 = (1/I1) int x2 g,  uhat2 = -(1/I2) int x1 g,  gamma = 1 + gbar.  (SI Eqs. 16-17)

Each auxin field ``A_i`` at node ``j`` is a combination ``c_ij @ Phi_i`` of a fixed set of
section fields ``Phi_i`` (the drift solutions a response is interpolated from, or the
cross-sectional transport modes). The right-hand side is then linear in those fields, so
``g_j`` stays exactly in the span of ``[Phi_1, Phi_2, ..., 1, x1, x2]`` and is stored by its
coefficients ``b_j``: an exact representation of the evolved FEM field, advanced at the
cost of the coefficients (``n_nodes x K`` numbers) instead of ``n_nodes x n_dofs``, and
expanded into nodal values only when written out.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["SectionMoments", "GrowthField"]


@dataclass(frozen=True)
class SectionMoments:
    """What the growth field needs of a section: area, second moments and the moment
    vectors of its P1 space (``int A = w0 @ A``, ``int x_i A = w_i @ A``), and the nodal
    coordinates ``x1, x2`` (``(n_dofs,)`` each, principal axes, centroid at 0)."""

    area: float
    I1: float
    I2: float
    w0: np.ndarray
    w1: np.ndarray
    w2: np.ndarray
    x1: np.ndarray
    x2: np.ndarray

    @classmethod
    def of(cls, section) -> SectionMoments:
        return cls(area=float(section.area), I1=float(section.I1), I2=float(section.I2),
                   w0=np.asarray(section.w0), w1=np.asarray(section.w1),
                   w2=np.asarray(section.w2), x1=np.asarray(section.x1),
                   x2=np.asarray(section.x2))


class GrowthField:
    """Growth fields of all rod nodes as coefficients over ``[Phi_1, ..., 1, x1, x2]``.

    Parameters
    ----------
    section
        Anything with ``area, I1, I2, w0, w1, w2, x1, x2`` (a ``tissue`` section).
    blocks
        The fixed section fields of each auxin source, ``(K_i, n_dofs)`` each.
    """

    def __init__(self, section, blocks: Sequence[np.ndarray] = ()):
        sm = SectionMoments.of(section)
        self.section = sm
        self.section_mesh = section  # the section itself (mesh, nodes) for output
        n_dofs = sm.w0.size
        parts = [np.asarray(b, float).reshape(-1, n_dofs) for b in blocks]
        sizes = [p.shape[0] for p in parts]
        self.slices = []
        start = 0
        for k in sizes:
            self.slices.append(slice(start, start + k))
            start += k
        self.i_one, self.i_x1, self.i_x2 = start, start + 1, start + 2
        self.basis = np.vstack([*parts, np.ones(n_dofs), sm.x1, sm.x2])  # (K, n_dofs)
        self.K = self.basis.shape[0]
        # moments of every basis field
        self.mean = self.basis @ sm.w0 / sm.area  # (K,) gbar per unit coefficient
        self.mx1 = self.basis @ sm.w1  # (K,) int x1 Phi
        self.mx2 = self.basis @ sm.w2  # (K,) int x2 Phi

    def initial(self, n_nodes: int, uhat0: Sequence[float]) -> np.ndarray:
        """Coefficients ``(n_nodes, K)`` of ``g = uhat1 x2 - uhat2 x1``: curvature ``uhat0``
        and no stretch (SI Eq. 16 with SI Eq. 14: ``int x1 x2 = 0``)."""
        return self.linear(np.tile(np.asarray(uhat0, float)[:2], (n_nodes, 1)))

    @property
    def _x2x2(self) -> float:
        return float(self.mx2[self.i_x2])  # int x2^2 of the P1 interpolant of x2

    @property
    def _x1x1(self) -> float:
        return float(self.mx1[self.i_x1])

    def linear(self, du: np.ndarray) -> np.ndarray:
        """Coefficients ``(m, K)`` of the linear growth fields ``g = du1 x2 - du2 x1`` that
        add ``du`` ``(m, 2)`` to the curvature and nothing to the stretch (SI Eq. 16)."""
        B = np.zeros((du.shape[0], self.K))
        B[:, self.i_x2] = du[:, 0] * self.section.I1 / self._x2x2
        B[:, self.i_x1] = -du[:, 1] * self.section.I2 / self._x1x1
        return B

    def curvature(self, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``uhat`` ``(n, 3)`` and ``gbar`` ``(n,)`` of the coefficients (SI Eqs. 16-17)."""
        sm = self.section
        uhat = np.zeros((B.shape[0], 3))
        uhat[:, 0] = B @ self.mx2 / sm.I1
        uhat[:, 1] = -(B @ self.mx1) / sm.I2
        return uhat, B @ self.mean

    def rate(self, B: np.ndarray, sources: Sequence[tuple[float, np.ndarray, float]],
             xi: float = 0.0) -> np.ndarray:
        """``dB/dt`` of SI Eqs. 18, 21, 48.

        Parameters
        ----------
        B
            Coefficients ``(n, K)``.
        sources
            ``(beta_i, c_i, A_star_i)`` per auxin source: ``A_i = c_i @ Phi_i`` with
            ``c_i`` ``(n, K_i)``.
        xi
            Autotropism: ``- xi (g - gbar)``.
        """
        dB = np.zeros_like(B)
        for (beta, c, a_star), sl in zip(sources, self.slices, strict=True):
            dB[:, sl] += beta * c
            if a_star:
                dB[:, self.i_one] -= beta * a_star
        if xi:
            dB -= xi * B
            dB[:, self.i_one] += xi * (B @ self.mean)  # + xi gbar (the constant field)
        return dB

    def field(self, B: np.ndarray) -> np.ndarray:
        """Nodal values of ``g`` on every section, ``(n, n_dofs)``."""
        return B @ self.basis
