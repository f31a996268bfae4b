"""Quadratic (P2) elements on a section, curved along the layers of disks and ellipses.

The drift problem (SI Eq. 27) converges at ``O(h^2)`` with P1 on the polygon, whose wall
misses the exact curve by ``O(h^2)``. P2 alone would not help: the polygon's geometric
error would stay ``O(h^2)``. So on layered disks and ellipses the P2 space is
isoparametric: every element is the P2 image of a straight triangle, and the midpoint
node of every layer edge (both ends on one layer ``j``) is put on that layer's curve
``r = (1 - tau_j) r_j + tau_j R(theta)`` (:attr:`Section.layer_curves`) at the mean angle,
the midpoint of every other edge at the mean of the ends' ``(r_j, tau_j, theta)``. The
element maps are then the P2 interpolant of one smooth polar map: the wall and the ring
``r = r0`` are exact to ``O(h^3)``, and thin wall-graded layers (thickness far below the
bulge ``h^2/(8a)`` of an arc) stay valid elements, which curving the wall edges alone
would invert. Edges to the centre node are straight (radial). Sections from files get
straight P2 elements (their polygon is the geometry).

Moment identities. The coordinate functions ``x1, x2`` are in the isoparametric P2 space
(they are its map), so the test functions ``1, x1, x2`` are admissible and the Galerkin
identities of :mod:`tissue._drift` hold to round-off, with

- moment vectors ``w_k = M (1, x1, x2)_k`` (the same quadrature as the mass matrix, so
  ``int A = w0 @ A`` for every P2 field ``A``);
- wall vectors ``wall_n_m,j = int d_m phi_j dx``, which equal ``oint phi_j n_m ds`` on the
  curved boundary exactly (the integrand times the Jacobian is a polynomial of degree 2,
  integrated exactly; divergence theorem).

Loads: the aligned ring ``(1/|ring|) oint_ring phi_i ds`` by Gauss quadrature along the
curved ring facets (normalised by the discrete length, so ``sum = 1``); a ring cutting through
straight P2 elements by 4-point Gauss on each arc between edge crossings (as in P1, through
skfem's ``probes``); the centroid sink, a mesh vertex of layered sections, as the unit
vector of that vertex (P2 Lagrange basis: ``phi_i(vertex) = delta``). A ring that cuts
through curved elements, or a point source away from the vertices of a curved mesh, is not
needed by the drift problem and is refused (:class:`~tissue.TissueError`, use
``ring=r0``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from skfem import Basis, BilinearForm, ElementTriP2, LinearForm, MeshTri2, asm

from ._errors import TissueError
from ._points import GL_W, GL_X, as_point

__all__ = ["QuadraticSpace", "quadratic_space"]


@dataclass(frozen=True, eq=False)
class QuadraticSpace:
    """The P2 space of a section (build with :func:`quadratic_space`).

    Attributes
    ----------
    section
        The :class:`~tissue.Section` (its P1 mesh gives the vertices and edges).
    basis
        scikit-fem ``CellBasis`` of ``ElementTriP2`` (on a ``MeshTri2`` when curved).
    curved
        Whether the elements are curved (layered disk or ellipse).
    x1, x2
        Coordinates of the degrees of freedom, ``(n_dofs,)`` each: the vertices (the
        section's nodes, in order), then one midpoint per edge of ``section.mesh.facets``.
    """

    section: object
    basis: Basis
    curved: bool
    x1: np.ndarray
    x2: np.ndarray

    @cached_property
    def M(self) -> sp.csr_matrix:
        """Mass matrix ``(n_dofs, n_dofs)``."""
        return asm(_mass, self.basis).tocsr()

    @cached_property
    def w0(self) -> np.ndarray:
        """``M 1``, ``(n_dofs,)``: ``int A = w0 @ A`` (SI Eq. 24)."""
        return self.M @ np.ones(self.n_dofs)

    @cached_property
    def w1(self) -> np.ndarray:
        """``M x1``, ``(n_dofs,)``: ``int x1 A = w1 @ A``."""
        return self.M @ self.x1

    @cached_property
    def w2(self) -> np.ndarray:
        """``M x2``, ``(n_dofs,)``: ``int x2 A = w2 @ A``."""
        return self.M @ self.x2

    @cached_property
    def wall_n1(self) -> np.ndarray:
        """``oint phi_j n1 ds = int d_1 phi_j``, ``(n_dofs,)``."""
        return LinearForm(lambda v, w: v.grad[0]).assemble(self.basis)

    @cached_property
    def wall_n2(self) -> np.ndarray:
        """``oint phi_j n2 ds = int d_2 phi_j``, ``(n_dofs,)``."""
        return LinearForm(lambda v, w: v.grad[1]).assemble(self.basis)

    @property
    def area(self) -> float:
        """``int 1`` of the (curved) geometry."""
        return float(self.w0.sum())

    @property
    def I1(self) -> float:
        """``int x2^2``."""
        return float(self.w2 @ self.x2)

    @property
    def I2(self) -> float:
        """``int x1^2``."""
        return float(self.w1 @ self.x1)

    @property
    def n_dofs(self) -> int:
        return int(self.x1.size)

    def point_load(self, x=(0.0, 0.0)) -> np.ndarray:
        """``phi_i(x)``, ``(n_dofs,)``: the load of a unit point source at ``x``."""

        s = self.section
        x = as_point(x)[:, 0]
        j = s._node_at(x)
        if j is not None:  # a vertex: the nodal basis is the unit vector there
            out = np.zeros(self.n_dofs)
            out[j] = 1.0
            return out
        if s._locate(x.reshape(2, 1)) is None:
            raise TissueError("point", f"the point {x.tolist()} is outside the section")
        if self.curved:
            raise TissueError("point", "a point source off the vertices of a curved P2 mesh "
                                       "is not supported (put a node there or use order=1)")
        return self.basis.point_source(x)

    def ring_load(self, r0: float) -> np.ndarray:
        """Load ``(n_dofs,)`` of the unit ring measure on ``r = r0`` (``sum = 1``)."""
        s = self.section
        r0 = float(r0)
        if s.ring is not None and np.isclose(r0, s.ring, rtol=1e-12, atol=0.0):
            return self._aligned_ring_load()
        if self.curved:
            raise TissueError("r0", f"the ring r0 = {r0} cuts through curved P2 elements: "
                                    "build the section with ring=r0 (or use order=1)")
        # straight P2: the P1 arcs (cut at every mesh edge) with P2 values through probes
        b1 = s.ring_load(r0)  # validates r0 (inside the section)
        del b1
        theta, wq = _ring_quadrature(s, r0)
        pts = r0 * np.stack([np.cos(theta), np.sin(theta)])
        out = np.zeros(self.n_dofs)
        for i in range(0, wq.size, 256):
            out += self.basis.probes(pts[:, i:i + 256]).T @ wq[i:i + 256]
        return out / out.sum()


    def _aligned_ring_load(self) -> np.ndarray:
        """``(1/|ring|) oint_ring phi_i ds`` on the ring facets. The trace of the P2 element
        on an edge is the 1D P2 Lagrange basis in the edge's parameter ``t``; the edge is
        ``x(t) = sum_k psi_k(t) x_k`` through its two vertices and midpoint node; 5-point
        Gauss in ``t`` (``|x'(t)|`` is smooth, not polynomial, on a curved edge)."""
        s = self.section
        facets = _facets_of_edges(s.mesh, s.ring_edges)
        n = s.n_dofs
        nodes = np.stack([s.mesh.facets[0, facets], n + facets, s.mesh.facets[1, facets]])
        X = np.stack([self.x1[nodes], self.x2[nodes]])  # (2, 3, m)
        t, wt = np.polynomial.legendre.leggauss(5)
        t, wt = 0.5 * (t + 1.0), 0.5 * wt
        psi = np.stack([(1 - t) * (1 - 2 * t), 4 * t * (1 - t), t * (2 * t - 1)])  # (3, q)
        dpsi = np.stack([4 * t - 3, 4 - 8 * t, 4 * t - 1])
        speed = np.linalg.norm(np.einsum("dkm,kq->dmq", X, dpsi), axis=0)  # (m, q)
        contrib = np.einsum("kq,mq,q->km", psi, speed, wt)  # (3, m)
        out = np.bincount(nodes.ravel(), weights=contrib.ravel(), minlength=self.n_dofs)
        return out / out.sum()


def _ring_quadrature(section, r0: float) -> tuple[np.ndarray, np.ndarray]:
    """4-point Gauss in the angle on each arc of ``r = r0`` between mesh-edge crossings."""

    theta = np.sort(np.concatenate([[0.0, 2 * np.pi], section._circle_cuts(r0)]))
    ta, tb = theta[:-1], theta[1:]
    keep = tb - ta > 1e-13
    ta, dt = ta[keep], (tb - ta)[keep]
    th = (ta[:, None] + dt[:, None] * GL_X[None, :]).ravel()
    wq = (r0 * dt[:, None] * GL_W[None, :]).ravel()
    return th, wq


def _facets_of_edges(mesh, edges: np.ndarray) -> np.ndarray:
    """Facet indices ``(m,)`` of the node pairs ``edges`` ``(m, 2)``."""
    n = mesh.p.shape[1]
    f = np.sort(mesh.facets, axis=0)
    key = f[0].astype(np.int64) * n + f[1]
    e = np.sort(np.asarray(edges), axis=1)
    want = e[:, 0].astype(np.int64) * n + e[:, 1]
    order = np.argsort(key)
    pos = np.searchsorted(key[order], want)
    return order[pos]


def _curved_doflocs(section, m2) -> np.ndarray:
    """Degree-of-freedom locations ``(2, n_vertices + n_edges)`` of the curved P2 mesh:
    edge midpoints on the blended polar map of the layers (module notes)."""
    s = section
    p = s.mesh.p
    n = p.shape[1]
    layer_of = np.full(n, -1)
    for j, nodes in enumerate(s.layers):
        layer_of[nodes] = j
    curves = np.asarray(s.layer_curves, float)
    theta = np.arctan2(p[1], p[0])
    f = s.mesh.facets
    a, b = f[0], f[1]
    centre = (layer_of[a] < 0) | (layer_of[b] < 0)
    la, lb = np.maximum(layer_of[a], 0), np.maximum(layer_of[b], 0)
    r_m = 0.5 * (curves[la, 0] + curves[lb, 0])
    tau_m = 0.5 * (curves[la, 1] + curves[lb, 1])
    dth = np.angle(np.exp(1j * (theta[b] - theta[a])))  # wrapped to (-pi, pi]
    th_m = theta[a] + 0.5 * dth
    R = s.wall_curve(th_m)
    rad = (1.0 - tau_m) * r_m + tau_m * R
    mid = rad * np.stack([np.cos(th_m), np.sin(th_m)])
    straight = 0.5 * (p[:, a] + p[:, b])
    mid[:, centre] = straight[:, centre]
    doflocs = m2.doflocs.copy()
    doflocs[:, n:] = mid
    return doflocs


@BilinearForm
def _mass(u, v, w):
    return u * v


def quadratic_space(section, *, curved: bool | None = None) -> QuadraticSpace:
    """The P2 space of ``section``: curved when it is a layered disk or ellipse (or
    ``curved=False``: straight P2 on the polygon)."""
    from skfem import MeshTri

    s = section
    can = s.wall_curve is not None and s.layer_curves is not None and s.layers is not None
    curved = can if curved is None else bool(curved) and can
    if curved:
        m2 = MeshTri2.from_mesh(s.mesh)
        m2 = replace(m2, doflocs=_curved_doflocs(s, m2))
        basis = Basis(m2, ElementTriP2(), intorder=4)
    else:
        basis = Basis(MeshTri(s.mesh.p, s.mesh.t, sort_t=False), ElementTriP2(), intorder=4)
    x1, x2 = basis.doflocs
    return QuadraticSpace(section=s, basis=basis, curved=curved, x1=x1.copy(), x2=x2.copy())
