"""Frictionless unilateral contact: what a solve reports, and contact detection without
mechanics (SI Sec. 6, Eq. 51; the poles of SI Secs. 8F-8G).

A contact is a normal force ``f nu`` (``f >= 0``, pushing the rod away from the obstacle)
at a material point: a node (distributed contact, SI Eq. 8 with a line load ``f`` per node)
or a point between nodes (a sliding point contact, SI Eq. 51). :class:`ContactSet` gathers
those of one obstacle; :func:`proximity` and :func:`clearance` measure a shape alone, so
that a time loop can locate the onset of contact (bisect on ``clearance = 0``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._frames import RodShape

__all__ = ["Proximity", "Contact", "ContactSet", "proximity", "clearance", "nearest_on_polyline"]


@dataclass(frozen=True)
class Proximity:
    """Closest approach of a rod to one obstacle (first-contact detection).

    Attributes
    ----------
    gap
        Signed clearance: the least distance from the rod (its centreline, fattened by
        the stem radius ``a`` for a pole) to the obstacle; negative when the rod
        penetrates it.
    S
        Material arc length where the rod comes closest to the obstacle's feature line
        (the corner edge, the pole axis): the would-be contact point ``S_c``.
    point
        Centreline point ``r(S)``, ``(3,)``.
    psi
        Angle of the direction from the centreline to the feature in the cross-section
        basis, ``atan2(e.d2, e.d1)``: the contact angle ``psi_c`` of SI Sec. 4E.
    feature_gap
        Signed clearance to the feature at ``S`` alone: for the corner ``+-|r(S) - p|``
        in the plane, negative when that point is inside the region (the rod cuts the
        corner); for the pole the gap there. A penetration with ``|feature_gap|`` much
        larger than ``-gap`` is a rod touching a face, not the corner.
    """

    gap: float
    S: float
    point: np.ndarray
    psi: float
    feature_gap: float


@dataclass(frozen=True)
class Contact:
    """One contact point (SI Eq. 51): force ``force * direction`` at ``S``.

    Attributes
    ----------
    obstacle
        Index of the obstacle in the ``obstacles`` given to the solver.
    S
        Contact point in material arc length.
    force
        ``f >= 0``, the magnitude of the normal reaction.
    direction
        Unit normal ``nu`` ``(3,)``: the reaction on the rod is ``f nu``.
    point
        Centreline point ``r(S)`` ``(3,)`` (the corner point ``p`` for the corner edge).
    psi
        Angle of ``-nu`` (from the centreline towards the obstacle) in the cross-section
        basis, ``atan2(-nu.d2, -nu.d1)``: the contact angle ``psi_c`` of SI Sec. 4E.
    """

    obstacle: int
    S: float
    force: float
    direction: np.ndarray
    point: np.ndarray
    psi: float


@dataclass(frozen=True)
class ContactSet:
    """The contacts of the rod with one obstacle, in increasing ``S``.

    Attributes
    ----------
    obstacle
        Index of the obstacle.
    S
        Contact points ``(k,)`` in material arc length.
    nodes
        ``(k,)`` int: the node of each nodal contact, ``-1`` for a sliding point contact
        between nodes (the corner edge, an isolated touch on a pole).
    force
        Magnitudes ``(k,)``, ``>= 0``.
    direction
        Unit normals ``(k, 3)``: the force on the rod at ``S[i]`` is
        ``force[i] * direction[i]``.
    point
        Centreline points ``(k, 3)``.
    feature
        ``(k,)`` int: the part of the obstacle touched (pole: 0; block: 0 edge, 1 face
        ``x = px``, 2 face ``y = py``).
    psi
        Contact angles ``(k,)`` (see :class:`Contact`).
    winding
        Angle (radians) swept about a pole's axis by the centreline from the first to the
        last contact point, unwrapped, positive counter-clockwise seen from the tip of the
        axis vector; 0 for the block and for a single contact.
    tributary
        ``(k,)``: current length ``gamma h`` carried by each nodal contact (``nan`` for a
        sliding one), so that ``force / tributary`` is the line load (SI Eq. 8).
    """

    obstacle: int
    S: np.ndarray
    nodes: np.ndarray
    force: np.ndarray
    direction: np.ndarray
    point: np.ndarray
    feature: np.ndarray
    psi: np.ndarray
    winding: float
    tributary: np.ndarray

    @property
    def count(self) -> int:
        return int(self.S.size)

    @property
    def active_nodes(self) -> np.ndarray:
        """Nodes carrying a nodal contact, ``(m,)`` int."""
        return self.nodes[self.nodes >= 0]

    @property
    def S_range(self) -> tuple[float, float]:
        """``(min S, max S)``; ``(nan, nan)`` without contact."""
        if not self.S.size:
            return (float("nan"), float("nan"))
        return (float(self.S[0]), float(self.S[-1]))

    @property
    def total(self) -> np.ndarray:
        """Resultant contact force on the rod ``(3,)``: the sum of the contact forces."""
        return (self.force[:, None] * self.direction).sum(axis=0)

    @property
    def line_load(self) -> np.ndarray:
        """Force per unit current length ``(k,)`` of the nodal contacts (``nan`` for
        sliding ones): meaningful inside a contact region, where the nodal forces
        discretise a distributed load; the ends of a region also carry point forces."""
        return self.force / self.tributary

    def __getitem__(self, i: int) -> Contact:
        return Contact(obstacle=self.obstacle, S=float(self.S[i]), force=float(self.force[i]),
                       direction=self.direction[i], point=self.point[i],
                       psi=float(self.psi[i]))


def proximity(shape: RodShape, obstacles, gamma=1.0, radius: float = 0.0) -> tuple:
    """Closest approach of the rod to each obstacle, ``tuple[Proximity, ...]``: first-
    contact detection without mechanics (e.g. the pole dance of SI Sec. 8G)."""
    return tuple(ob.proximity(shape, gamma, radius) for ob in obstacles)


def clearance(shape: RodShape, obstacles, gamma=1.0, radius: float = 0.0) -> float:
    """Signed clearance of a shape: the least signed gap (distance to the obstacle's
    surface, ``c + a`` subtracted for a pole; minus the depth inside) over the obstacles,
    of the nodes and of the rod's Hermite point closest to each pole axis and corner edge
    (any axis direction, finite poles, the block's faces included); ``inf`` without
    obstacles.

    Continuous in the shape, negative when the rod penetrates: a time loop locates the
    onset of contact by bisecting in time on ``clearance(shape(t)) = 0``.
    """
    out = np.inf
    for ob in obstacles:
        pr = ob.proximity(shape, gamma, radius)
        # the signed distance at the Hermite point (for the block the depth below the
        # nearer face: Proximity.gap holds the distance to its edge there)
        at = float(ob.node_gaps(pr.point[None], radius)[0])
        out = min(out, float(ob.node_gaps(shape.r, radius).min()), at)
    return out


def nearest_on_polyline(r: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The nearest point of the polyline ``r`` ``(n, 3)`` to each of ``points`` ``(k, 3)``
    and its distance: ``(k, 3)``, ``(k,)``.

    Each point is projected on every segment (the parameter clamped to ``[0, 1]``) and
    the closest projection kept; the distance is continuous in the points and the nodes,
    smooth except where two segments are equally close.
    """
    a, b = r[:-1], r[1:]  # (n-1, 3) segment ends
    ab = b - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    L2 = np.where(L2 > 0, L2, 1.0)
    ap = points[:, None, :] - a[None, :, :]  # (k, n-1, 3)
    s = np.clip(np.einsum("kij,ij->ki", ap, ab) / L2, 0.0, 1.0)
    proj = a[None] + s[..., None] * ab[None]
    d2 = np.einsum("kij,kij->ki", points[:, None, :] - proj, points[:, None, :] - proj)
    j = np.argmin(d2, axis=1)
    k = np.arange(points.shape[0])
    return proj[k, j], np.sqrt(d2[k, j])
