"""Cross-sections of the stem as P1 triangle meshes, centred and on principal axes.

A section is the polygon of a triangle mesh, moved so that its centroid is the origin and
turned so that its axes are principal (SI Eq. 14)::

    int x1 = int x2 = int x1 x2 = 0.

Everything the moment integrals need is computed once, exactly for the polygon (P1
integrands of degree <= 2 on triangles, closed-form vertex formulas): the area
``A = int 1``, the second moments ``I1 = int x2^2`` and ``I2 = int x1^2`` (SI Eq. 16),
and the moment vectors ``w0, w1, w2`` of the P1 space, with which ``int A = w0 @ A``,
``int x1 A = w1 @ A``, ``int x2 A = w2 @ A`` for any nodal field ``A`` (SI Eqs. 16-17,
24). Since ``x1, x2`` are themselves P1 fields, ``I1 = w2 @ x2`` and ``I2 = w1 @ x1``.

The only geometric error is the polygonal boundary: nodes lie on the exact curve, so the
area and second moments of a disk or ellipse have a relative error ``O(h^2)``
(``pi a^2 - (n/2) a^2 sin(2 pi/n) ~ pi a^2 (2 pi/n)^2/6`` for the inscribed ``n``-gon).
Disks and ellipses are meshed by :mod:`tissue._meshing` (layered, optionally with a ring
of facets and wall-graded layers); any other shape comes from a triangle mesh file read by
meshio (:func:`from_mesh`) or from arrays (:func:`from_triangles`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
from skfem import Basis, ElementTriP1, MeshTri

from ._errors import TissueError
from ._meshfile import read_mesh
from ._points import GL_W, GL_X, as_point

__all__ = ["Section", "from_mesh", "from_triangles"]



@dataclass(frozen=True, eq=False)
class Section:
    """A cross-section: a P1 triangle mesh with its centroid at 0, on principal axes.

    Build with :func:`disk`, :func:`ellipse`, :func:`from_mesh` or :func:`from_triangles`.

    Attributes
    ----------
    mesh
        The scikit-fem ``MeshTri``; node ``i`` is degree of freedom ``i`` of the P1 space.
    kind
        ``"disk"``, ``"ellipse"`` or ``"mesh"``.
    x1, x2
        Nodal coordinates, ``(n_dofs,)`` each, in the principal frame.
    w0, w1, w2
        Moment vectors, ``(n_dofs,)``: ``w0_i = int phi_i``, ``w1_i = int x1 phi_i``,
        ``w2_i = int x2 phi_i`` (SI Eqs. 16-17, 24).
    wall_n1, wall_n2
        Wall vectors, ``(n_dofs,)``: ``oint phi_i n1 ds``, ``oint phi_i n2 ds`` over the
        boundary with outward normal ``n``.
    area, I1, I2
        ``int 1``, ``int x2^2``, ``int x1^2`` of the polygon (SI Eq. 16).
    ring
        Radius of the mesh-aligned ring of facets, or ``None``.
    ring_edges
        ``(n_ring, 2)`` node pairs of that ring polygon (empty without a ring).
    offset, rotation
        The input's centroid ``(2,)`` and the rotation ``(2, 2)`` applied to it:
        ``x = rotation @ (x_input - offset)``.
    h
        Longest edge of the mesh.
    layers
        For layered disks and ellipses: node indices of each closed layer (centre node
        excluded), from the centre out, each in increasing polar angle; else ``None``.
    wall_curve
        For disks and ellipses: the wall ``r = wall_curve(theta)`` in the principal frame
        (vectorised in ``theta``); ``None`` for meshes from files.
    layer_curves
        For disks and ellipses, ``(n_layers, 2)``: layer ``j`` (of :attr:`layers`) lies on
        the curve ``r = (1 - tau_j) r_j + tau_j wall_curve(theta)`` with ``(r_j, tau_j) =
        layer_curves[j]`` (circles ``r = r_j`` inside the ring, ``tau = 0``). The curved P2
        elements of :mod:`tissue._quadratic` put their edge nodes on these curves.
    """

    mesh: MeshTri
    kind: str
    x1: np.ndarray
    x2: np.ndarray
    w0: np.ndarray
    w1: np.ndarray
    w2: np.ndarray
    wall_n1: np.ndarray
    wall_n2: np.ndarray
    area: float
    I1: float
    I2: float
    ring: float | None
    ring_edges: np.ndarray
    offset: np.ndarray
    rotation: np.ndarray
    h: float
    layers: tuple[np.ndarray, ...] | None = None
    wall_curve: object = None
    layer_curves: np.ndarray | None = None

    @property
    def n_dofs(self) -> int:
        return int(self.x1.size)

    @cached_property
    def basis(self) -> Basis:
        """The P1 basis on :attr:`mesh` (built on first use)."""
        return Basis(self.mesh, ElementTriP1())

    @cached_property
    def quadratic(self):
        """The P2 space of the section (:class:`tissue._quadratic.QuadraticSpace`), curved
        on the layer curves of disks and ellipses, built on first use."""
        from ._quadratic import quadratic_space

        return quadratic_space(self)

    @cached_property
    def inradius(self) -> float:
        """Distance from the centroid to the nearest point of the wall."""
        p = self.mesh.p
        e = self.mesh.facets[:, self.mesh.boundary_facets()]
        a, b = p[:, e[0]], p[:, e[1]]
        d = b - a
        s = np.clip(-np.einsum("ij,ij->j", a, d) / np.einsum("ij,ij->j", d, d), 0.0, 1.0)
        return float(np.linalg.norm(a + s * d, axis=0).min())

    @cached_property
    def wall_length(self) -> float:
        """Length of the boundary polygon."""
        p = self.mesh.p
        e = self.mesh.facets[:, self.mesh.boundary_facets()]
        return float(np.linalg.norm(p[:, e[1]] - p[:, e[0]], axis=0).sum())

    def interpolate(self, fun) -> np.ndarray:
        """Nodal values ``(n_dofs,)`` of ``fun(x1, x2)``."""
        return np.asarray(fun(self.x1, self.x2), dtype=float) * np.ones(self.n_dofs)

    def point_load(self, x: np.ndarray | tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """``phi_i(x)``, ``(n_dofs,)``: the load vector of a unit point source at ``x``.

        Raises
        ------
        TissueError
            If ``x`` is outside the section.
        """
        x = as_point(x)
        node = self._node_at(x[:, 0])
        if node is not None:  # a mesh node (the centroid of layered sections): phi_i = delta
            out = np.zeros(self.n_dofs)
            out[node] = 1.0
            return out
        if self._locate(x) is None:
            raise TissueError("point", f"the point {x.ravel().tolist()} is outside the section")
        return self.basis.point_source(x[:, 0])

    def _node_at(self, x: np.ndarray) -> int | None:
        """The node at ``x`` ``(2,)`` (within ``1e-12 h``), or ``None``. Spares the element
        finder (and the scipy.spatial import it costs) for the usual centroid sink."""
        d = np.hypot(self.x1 - x[0], self.x2 - x[1])
        j = int(np.argmin(d))
        return j if d[j] <= 1e-12 * self.h else None

    def ring_load(self, r0: float) -> np.ndarray:
        """Load vector ``(n_dofs,)`` of the unit ring measure on the circle ``r = r0``.

        ``b_i = (1/|ring|) oint_ring phi_i ds``, so ``sum(b) = 1`` and ``C * b`` is the load
        of a total ``C`` spread uniformly over the ring. On a mesh built with ``ring=r0``
        the ring is the polygon of mesh facets (exact for P1); otherwise the exact circle,
        cut at every mesh edge it crosses and integrated arc by arc (4-point Gauss in the
        angle on each arc, where the P1 field is smooth).

        Raises
        ------
        TissueError
            (key ``"r0"``) if ``r0 <= 0`` or the circle leaves the section.
        """
        try:
            r0 = float(r0)
        except (TypeError, ValueError):
            raise TissueError("r0", f"must be a positive number, got {r0!r}") from None
        if not math.isfinite(r0) or r0 <= 0.0:
            raise TissueError("r0", f"must be positive, got {r0}")
        out = np.zeros(self.n_dofs)
        if self.ring is not None and math.isclose(r0, self.ring, rel_tol=1e-12):
            p = self.mesh.p
            i, j = self.ring_edges.T
            ell = np.linalg.norm(p[:, j] - p[:, i], axis=0)
            np.add.at(out, i, 0.5 * ell)
            np.add.at(out, j, 0.5 * ell)
            return out / ell.sum()
        if r0 >= self.inradius:
            raise TissueError("r0", f"the ring r0 = {r0} is not inside the section "
                                    f"(distance from the centroid to the wall {self.inradius:.6g})")
        theta = np.sort(np.concatenate([[0.0, 2 * np.pi], self._circle_cuts(r0)]))
        ta, tb = theta[:-1], theta[1:]
        keep = tb - ta > 1e-13
        ta, dt = ta[keep], (tb - ta)[keep]
        th = ta[:, None] + dt[:, None] * GL_X[None, :]  # (n_arcs, 4)
        mid = r0 * np.stack([np.cos(ta + 0.5 * dt), np.sin(ta + 0.5 * dt)])
        if self._locate(mid) is None:
            raise TissueError("r0", f"the ring r0 = {r0} leaves the section")
        pts = r0 * np.stack([np.cos(th.ravel()), np.sin(th.ravel())])
        wq = (r0 * dt[:, None] * GL_W[None, :]).ravel()
        # each arc lies in one element, where the P1 field is smooth: skfem's probes give
        # phi_i at the Gauss points, (n_points, n_dofs), in chunks (a point its element
        # finder misses among the 5 nearest centroids is searched for in every element)
        for i in range(0, wq.size, 256):
            out += self.basis.probes(pts[:, i:i + 256]).T @ wq[i:i + 256]
        return out / (2 * np.pi * r0)

    def _circle_cuts(self, r0: float) -> np.ndarray:
        """Angles at which the circle ``r = r0`` crosses mesh edges."""
        p = self.mesh.p
        f = self.mesh.facets
        a, d = p[:, f[0]], p[:, f[1]] - p[:, f[0]]
        A = np.einsum("ij,ij->j", d, d)
        B = 2 * np.einsum("ij,ij->j", a, d)
        C = np.einsum("ij,ij->j", a, a) - r0**2
        disc = B**2 - 4 * A * C
        ok = disc >= 0
        sq = np.sqrt(np.where(ok, disc, 0.0))
        ts = np.concatenate([(-B - sq) / (2 * A), (-B + sq) / (2 * A)])
        ok2 = np.concatenate([ok, ok]) & (ts >= 0.0) & (ts <= 1.0)
        pts = (np.concatenate([a, a], axis=1)[:, ok2]
               + np.concatenate([d, d], axis=1)[:, ok2] * ts[ok2])
        return np.mod(np.arctan2(pts[1], pts[0]), 2 * np.pi)

    @cached_property
    def _finder(self):
        return self.mesh.element_finder()

    def _locate(self, x: np.ndarray) -> np.ndarray | None:
        """Elements ``(m,)`` containing the points ``x`` ``(2, m)``, or ``None`` if one is
        outside the section (skfem's element finder raises ``ValueError`` then)."""
        lo, hi = self.mesh.p.min(axis=1), self.mesh.p.max(axis=1)
        if np.any(x < lo[:, None] - 1e-12 * self.h) or np.any(x > hi[:, None] + 1e-12 * self.h):
            return None  # outside the bounding box (also keeps 1e300 away from the finder)
        try:
            elem = np.asarray(self._finder(x[0], x[1]), dtype=int)
        except (ValueError, IndexError):
            return None
        if elem.size != x.shape[1] or np.any(elem < 0):
            return None
        return elem


# --------------------------------------------------------------------------- geometry


def _polygon_moments(p: np.ndarray, t: np.ndarray):
    """Exact ``int 1, int x, int x x^T`` of the union of the triangles (vertex formulas)."""
    x = p[:, t]  # (2, 3, m)
    area_t = 0.5 * ((x[0, 1] - x[0, 0]) * (x[1, 2] - x[1, 0])
                    - (x[0, 2] - x[0, 0]) * (x[1, 1] - x[1, 0]))
    s = x.sum(axis=1)  # (2, m)
    first = (area_t * s).sum(axis=1) / 3.0
    # int_T x_i x_j = |T|/12 (sum_a x_i^a x_j^a + (sum_a x_i^a)(sum_a x_j^a))
    second = (np.einsum("iam,jam,m->ij", x, x, area_t)
              + np.einsum("im,jm,m->ij", s, s, area_t)) / 12.0
    return area_t, first, second


def _moment_vectors(p: np.ndarray, t: np.ndarray, area_t: np.ndarray):
    """``w0, w1, w2`` (``int phi_i``, ``int x_k phi_i``), exact for P1 on triangles."""
    n = p.shape[1]
    w0, w1, w2 = np.zeros(n), np.zeros(n), np.zeros(n)
    s = p[:, t].sum(axis=1)  # (2, m)
    for a in range(3):
        i = t[a]
        np.add.at(w0, i, area_t / 3.0)
        # int_T x phi_a = |T|/12 (x_a + sum_b x_b)
        np.add.at(w1, i, area_t / 12.0 * (p[0, i] + s[0]))
        np.add.at(w2, i, area_t / 12.0 * (p[1, i] + s[1]))
    return w0, w1, w2


def _wall_vectors(p: np.ndarray, t: np.ndarray):
    """``oint phi_i n ds`` for the boundary of counter-clockwise triangles ``t``."""
    e = np.concatenate([t[[0, 1]], t[[1, 2]], t[[2, 0]]], axis=1)  # directed edges
    key = np.sort(e, axis=0)
    _, inv, cnt = np.unique(key, axis=1, return_inverse=True, return_counts=True)
    bd = e[:, cnt[inv.ravel()] == 1]  # boundary edges, interior on their left
    d = p[:, bd[1]] - p[:, bd[0]]
    nds = np.stack([d[1], -d[0]])  # outward normal times length
    n1, n2 = np.zeros(p.shape[1]), np.zeros(p.shape[1])
    for k in range(2):
        np.add.at(n1, bd[k], 0.5 * nds[0])
        np.add.at(n2, bd[k], 0.5 * nds[1])
    return n1, n2


def _principal_rotation(J: np.ndarray) -> np.ndarray:
    """Rotation ``R`` with ``R J R^T`` diagonal, the one closest to the identity."""
    tr = J[0, 0] + J[1, 1]
    if abs(J[0, 1]) <= 1e-14 * tr:
        return np.eye(2)
    phi = 0.5 * math.atan2(2 * J[0, 1], J[0, 0] - J[1, 1])
    if phi > math.pi / 4:
        phi -= math.pi / 2
    elif phi < -math.pi / 4:
        phi += math.pi / 2
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, s], [-s, c]])


def _check_one_sheet(p: np.ndarray, t: np.ndarray, scale: float) -> None:
    """Refuse, as a :class:`TissueError` naming ``mesh``, triangles that do not tile one
    connected region once: a triangle listed twice or overlapping (an edge shared by
    more than two triangles; they made the wall empty, an internal error), nodes at the
    same place (an unmerged seam: a wall inside the section that changed the run without
    a word), or separate parts. ``p`` ``(2, n)``, ``t`` ``(3, m)``, every node used."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    m = t.shape[1]
    twice = m - np.unique(np.sort(t, axis=0), axis=1).shape[1]
    if twice:
        raise TissueError("mesh", f"{twice} triangle(s) listed twice")
    edges = np.sort(np.concatenate([t[[0, 1]], t[[1, 2]], t[[2, 0]]], axis=1), axis=0)
    _, count = np.unique(edges, axis=1, return_counts=True)
    if count.max() > 2:
        raise TissueError("mesh", f"{int(np.sum(count > 2))} edge(s) shared by more than two "
                                  "triangles: the triangles overlap")
    grid = np.round(p / (1e-12 * scale)).T
    same = p.shape[1] - np.unique(grid, axis=0).shape[0]
    if same:
        raise TissueError("mesh", f"{same} node(s) at the same place as another: merge them "
                                  "(unmerged, they leave a seam inside the section, a wall "
                                  "the auxin cannot cross)")
    n = p.shape[1]
    rows = np.repeat(np.arange(m), 3)
    graph = coo_matrix((np.ones(3 * m), (rows, t.T.ravel())), shape=(m, n)).tocsr()
    parts, _ = connected_components(graph @ graph.T, directed=False)
    if parts > 1:
        raise TissueError("mesh", f"the triangles form {parts} separate parts: a section is "
                                  "one connected region")


def from_triangles(points: np.ndarray, triangles: np.ndarray, *, kind: str = "mesh",
                   ring: float | None = None, ring_nodes: np.ndarray | None = None,
                   layers: list[np.ndarray] | None = None, wall_curve=None,
                   layer_curves: np.ndarray | None = None) -> Section:
    """A section from nodes ``(n, 2)`` and triangles ``(m, 3)`` (any orientation).

    The nodes are moved to the centroid and rotated to principal axes (SI Eq. 14); nodes
    used by no triangle are dropped.

    Raises
    ------
    TissueError
        (key ``"mesh"``) for non-finite nodes, a size outside ``[1e-30, 1e30]`` (its fourth
        power in ``I1, I2`` would over- or underflow), bad indices or degenerate triangles.
    """
    try:
        p = np.asarray(points, dtype=float)
        t = np.asarray(triangles)
    except (TypeError, ValueError) as err:
        raise TissueError("mesh", f"nodes and triangles must be numeric arrays: {err}") from None
    if p.ndim != 2 or p.shape[1] != 2 or t.ndim != 2 or t.shape[1] != 3 or t.shape[0] == 0:
        raise TissueError("mesh", f"need nodes (n, 2) and triangles (m, 3), got {p.shape}, "
                                  f"{t.shape}")
    if not np.all(np.isfinite(p)):
        raise TissueError("mesh", "non-finite node coordinates")
    if not np.issubdtype(t.dtype, np.integer) or t.min() < 0 or t.max() >= p.shape[0]:
        raise TissueError("mesh", "triangle node indices out of range")
    extent = float(np.ptp(p[np.unique(t)], axis=0).max())
    if not 1e-30 <= extent <= 1e30:
        raise TissueError("mesh", f"the mesh spans {extent:g}, outside [1e-30, 1e30]")
    if np.abs(p).max() > 1e30:
        raise TissueError("mesh", "node coordinates above 1e30")
    used = np.unique(t)
    renum = np.full(p.shape[0], -1)
    renum[used] = np.arange(used.size)
    p, t = p[used].T.copy(), renum[t].T.copy()
    if ring_nodes is not None:
        ring_nodes = renum[np.asarray(ring_nodes)]
    if layers is not None:
        layers = tuple(renum[np.asarray(L)] for L in layers)
    area_t, _, _ = _polygon_moments(p, t)
    scale = float(np.ptp(p, axis=1).max())
    if np.any(np.abs(area_t) <= 1e-14 * scale**2):
        raise TissueError("mesh", f"{int(np.sum(np.abs(area_t) <= 1e-14 * scale**2))} "
                                  "degenerate triangle(s)")
    _check_one_sheet(p, t, scale)
    flip = area_t < 0
    t[1:, flip] = t[2:0:-1, flip]  # counter-clockwise
    area_t, first, _ = _polygon_moments(p, t)
    offset = first / area_t.sum()
    p = p - offset[:, None]
    _, _, J = _polygon_moments(p, t)
    R = _principal_rotation(J)
    p = R @ p
    area_t, first, J = _polygon_moments(p, t)
    w0, w1, w2 = _moment_vectors(p, t, area_t)
    n1, n2 = _wall_vectors(p, t)
    edges = np.concatenate([t[[0, 1]], t[[1, 2]], t[[2, 0]]], axis=1)
    h = float(np.linalg.norm(p[:, edges[1]] - p[:, edges[0]], axis=0).max())
    ring_edges = (np.stack([ring_nodes, np.roll(ring_nodes, -1)], axis=1)
                  if ring_nodes is not None else np.zeros((0, 2), dtype=int))
    return Section(mesh=MeshTri(p, t), kind=kind, x1=p[0].copy(), x2=p[1].copy(),
                   w0=w0, w1=w1, w2=w2, wall_n1=n1, wall_n2=n2, area=float(area_t.sum()),
                   I1=float(J[1, 1]), I2=float(J[0, 0]), ring=ring, ring_edges=ring_edges,
                   offset=offset, rotation=R, h=h, layers=layers, wall_curve=wall_curve,
                   layer_curves=layer_curves)


def from_mesh(path: str | Path) -> Section:
    """A section from any triangle mesh meshio reads (``.msh``, ``.vtu``, ``.xdmf``, ...).

    Only ``triangle`` cells are used; a third coordinate must be constant (a planar
    mesh). The ring source of a drift problem then cuts through elements (no aligned ring).

    Raises
    ------
    TissueError
        (key ``"mesh"``) if the file cannot be read or holds no planar triangles.
    """
    m = read_mesh(path, "mesh")  # meshio, quietly: every failure a TissueError
    tri = [c.data for c in m.cells if c.type == "triangle"]
    if not tri:
        raise TissueError("mesh", f"{path} has no triangle cells")
    p = np.asarray(m.points, dtype=float)
    if p.ndim != 2 or p.shape[1] not in (2, 3) or not np.all(np.isfinite(p)):
        raise TissueError("mesh", f"{path}: node coordinates must be finite (n, 2) or (n, 3)")
    if p.shape[1] == 3:
        if np.ptp(p[:, 2]) > 1e-12 * max(np.ptp(p[:, :2]), 1e-300):
            raise TissueError("mesh", f"{path} is not planar (z varies)")
        p = p[:, :2]
    return from_triangles(p, np.vstack(tri).astype(np.int64), kind="mesh")
