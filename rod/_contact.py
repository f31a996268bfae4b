"""Rigid obstacles and frictionless point contact (SI Sec. 6, Eq. 51; the pole of SI
Secs. 8F-8G).

An obstacle here is built on a straight line, its *feature*: the edge of the canopy
corner (SI Sec. 6: the region ``x <= px, y >= py`` of the plane of motion, whose edge is
the line through ``p`` along ``e_z``) or the axis of a vertical pole of radius ``c``. A
point contact at material point ``S_c`` is then two scalar conditions on the centreline
point ``r_c = r(S_c)`` and tangent ``d3_c`` (the SI's ``r(s_c) = p`` for the corner; for
the pole, distance ``a + c`` from the axis at the point of closest approach), and the
frictionless reaction ``f_c nu`` is normal to both the feature and the rod (the SI's
``f_c d1``), ``f_c >= 0`` pushing the rod away.

Each obstacle gives the solver, for one ``(r_c, d3_c)``: the conditions ``c`` ``(2,)``
and their derivatives ``(2, 3)`` in ``r_c`` and ``d3_c``; the unit normal ``nu`` ``(3,)``
and its derivatives ``(3, 3)``. It also measures the closest approach of a whole rod
(:class:`Proximity`) to detect first contact, with no mechanics involved.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._errors import ContactError
from ._frames import RodShape

__all__ = ["Corner", "Pole", "Proximity", "Contact", "proximity", "point_at"]

_E3 = np.array([0.0, 0.0, 1.0])
# A point this close to the corner's faces counts as on the boundary (round-off).
_ON_BOUNDARY = 1e-12


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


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
        Material arc length where the rod comes closest to the obstacle's feature (the
        corner edge, the pole axis): the would-be contact point ``S_c``.
    point
        Centreline point ``r(S)``, ``(3,)``.
    psi
        Angle of the direction from the centreline to the feature in the cross-section
        basis, ``atan2(e.d2, e.d1)``: the contact angle ``psi_c`` of SI Sec. 4E.
    feature_gap
        Signed clearance to the feature at ``S`` alone: for the corner ``+-|r(S) - p|``
        in the plane, negative when that point is inside the region (the rod cuts the
        corner); for the pole equal to ``gap``. A penetration with ``|feature_gap|``
        much larger than ``-gap`` is a rod touching a face, not the corner.
    """

    gap: float
    S: float
    point: np.ndarray
    psi: float
    feature_gap: float


@dataclass(frozen=True)
class Contact:
    """An active point contact (SI Eq. 51): force ``f_c nu`` at ``S_c``.

    Attributes
    ----------
    obstacle
        Index of the obstacle in the ``obstacles`` given to the solver.
    S
        Contact point ``S_c`` in material arc length.
    force
        ``f_c >= 0``, the magnitude of the normal reaction.
    direction
        Unit normal ``nu`` ``(3,)``: the reaction on the rod is ``f_c nu``.
    point
        Centreline point ``r(S_c)`` ``(3,)`` (the corner point ``p`` for the corner).
    psi
        Contact angle in the cross-section basis (see :class:`Proximity`).
    """

    obstacle: int
    S: float
    force: float
    direction: np.ndarray
    point: np.ndarray
    psi: float


# -- the rod between nodes ----------------------------------------------------------------

def _cubic(shape: RodShape, gamma: np.ndarray, k: int) -> np.ndarray:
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
    c = _cubic(shape, gamma, k)
    r = c[0] + x * (c[1] + x * (c[2] + x * c[3]))
    dr = (c[1] + x * (2.0 * c[2] + 3.0 * x * c[3])) / h
    ddr = (2.0 * c[2] + 6.0 * x * c[3]) / (h * h)
    return k, x, r, dr, ddr


def _frame_at(shape: RodShape, k: int, x: float, d3: np.ndarray):
    """``d1, d2`` at ``S_k + x h``: ``d1`` interpolated linearly and made orthonormal to
    ``d3`` (second order; only used for the contact angle)."""
    d1 = (1 - x) * shape.R[k, :, 0] + x * shape.R[k + 1, :, 0]
    d1 = d1 - (d1 @ d3) * d3
    d1 /= np.linalg.norm(d1)
    return d1, np.cross(d3, d1)


class _LineObstacle:
    """Shared geometry of obstacles built on a straight feature line ``point + t axis``."""

    point: np.ndarray
    axis: np.ndarray

    def _projector(self) -> np.ndarray:
        a = np.asarray(self.axis, float)
        a = a / np.linalg.norm(a)
        return np.eye(3) - np.outer(a, a)

    def _closest(self, shape: RodShape, gamma: np.ndarray):
        """Material point of the rod closest to the feature line: the nearest node, then
        the exact minimum of ``|P (r - p)|^2`` (a degree-6 polynomial) along the Hermite
        cubics of the two segments around it. Returns ``(S, k, x, r, dr)``."""
        P = self._projector()
        p = np.asarray(self.point, float)
        v = (shape.r - p) @ P
        d2 = np.einsum("ij,ij->i", v, v)
        j = int(np.argmin(d2))
        best = (float(d2[j]), float(shape.S[j]))
        h = shape.S[1] - shape.S[0]
        powers = np.arange(1, 7)
        for k in (j - 1, j):
            if not 0 <= k <= shape.S.size - 2:
                continue
            w = _cubic(shape, gamma, k) @ P
            w[0] -= P @ p
            f = sum(np.convolve(w[:, i], w[:, i]) for i in range(3))  # ascending powers
            roots = np.roots((f[1:] * powers)[::-1])
            x = roots.real[(np.abs(roots.imag) < 1e-9) & (roots.real > 0) & (roots.real < 1)]
            for xi in x:
                val = float(np.polynomial.polynomial.polyval(xi, f))
                if val < best[0]:
                    best = (val, float(shape.S[k] + xi * h))
        S = best[1]
        k, x, r, dr, _ = point_at(shape, gamma, S)
        return S, k, x, r, dr

    def _proximity(self, shape, gamma, gap_of):
        S, k, x, r, dr = self._closest(shape, gamma)
        d3 = dr / np.linalg.norm(dr)
        d1, d2 = _frame_at(shape, k, x, d3)
        e = -(self._projector() @ (r - np.asarray(self.point, float)))
        psi = math.atan2(e @ d2, e @ d1) if e @ e > 0 else 0.0
        gap, feature_gap = gap_of(r)
        return Proximity(gap=gap, S=S, point=r, psi=psi, feature_gap=feature_gap)


@dataclass(frozen=True)
class Corner(_LineObstacle):
    """The canopy corner of SI Sec. 6: the region ``s1 (x - px) >= 0, s2 (y - py) >= 0``
    (default ``signs = (-1, 1)``: ``x <= px, y >= py``), any ``z``.

    Contact is with the centreline, as in the SI (``r(s_c) = p`` in the plane ``z = pz``
    of motion); the stem radius is ignored. The reaction is normal to the rod and to the
    edge ``e_z``: ``nu = +-(e_z x d3)/|e_z x d3|``, the sign away from the region.
    """

    point: tuple = (1.0, 1.2, 0.0)
    signs: tuple = (-1.0, 1.0)

    @property
    def axis(self) -> np.ndarray:
        return _E3

    def node_gaps(self, r: np.ndarray, radius: float = 0.0) -> np.ndarray:
        """Signed distance ``(m,)`` of points ``r`` ``(m, 3)`` to the region (negative
        inside: minus the depth below the nearer face)."""
        s1, s2 = self.signs
        a = s1 * (r[:, 0] - self.point[0])
        b = s2 * (r[:, 1] - self.point[1])
        inside = (a >= 0) & (b >= 0)
        out = np.hypot(np.minimum(a, 0.0), np.minimum(b, 0.0))
        return np.where(inside, -np.minimum(a, b), out)

    def proximity(self, shape: RodShape, gamma=1.0, radius: float = 0.0) -> Proximity:
        """Closest approach (see :class:`Proximity`). ``gap`` is the least signed
        distance of the nodes to the region, and of the rod's point closest to the edge
        (so that a rod cutting the corner between two nodes is seen)."""
        gamma = np.broadcast_to(np.asarray(gamma, float), shape.S.shape)
        node_gap = float(self.node_gaps(shape.r).min())

        def gap_of(r):
            edge = float(np.hypot(r[0] - self.point[0], r[1] - self.point[1]))
            inside = self.node_gaps(r[None])[0] < -_ON_BOUNDARY
            at_edge = -edge if inside else edge
            return min(at_edge, node_gap), at_edge

        return self._proximity(shape, gamma, gap_of)

    def constraint(self, r: np.ndarray, d3: np.ndarray, radius: float = 0.0):
        """``c = ((r - p).e_x, (r - p).e_y)`` (SI Sec. 6: ``r(s_c) = p``) and its
        derivatives ``(2, 3)`` in ``r`` and ``d3``."""
        c = np.array([r[0] - self.point[0], r[1] - self.point[1]])
        return c, np.eye(3)[:2], np.zeros((2, 3))

    def direction(self, r: np.ndarray, d3: np.ndarray):
        """Unit normal ``nu`` of the reaction and its derivatives in ``r``, ``d3``."""
        a = np.array([-d3[1], d3[0], 0.0])  # e_z x d3
        na = np.linalg.norm(a)
        if na < 1e-12:
            raise ContactError("the rod is tangent to the corner edge: no contact normal")
        nu = a / na
        bis = np.array([self.signs[0], self.signs[1], 0.0])  # into the region
        if nu @ bis > 0:
            nu = -nu
            sign = -1.0
        else:
            sign = 1.0
        N_d = sign * (np.eye(3) - np.outer(nu, nu)) @ _skew(_E3) / na
        return nu, np.zeros((3, 3)), N_d


@dataclass(frozen=True)
class Pole(_LineObstacle):
    """A rigid pole: the cylinder of radius ``radius`` (the SI's ``c``) about the line
    through ``point`` along ``axis`` (vertical by default; SI Secs. 8F-8G).

    The stem of radius ``a`` touches it when its centreline is at distance ``a + c`` from
    the axis. The reaction is along the horizontal offset from the axis (normal to the
    pole surface, and to the rod at the point of closest approach).
    """

    point: tuple = (0.0, 0.0, 0.0)
    radius: float = 0.05
    axis: tuple = (0.0, 0.0, 1.0)

    def node_gaps(self, r: np.ndarray, radius: float = 0.0) -> np.ndarray:
        v = (r - np.asarray(self.point, float)) @ self._projector()
        return np.sqrt(np.einsum("ij,ij->i", v, v)) - (self.radius + radius)

    def proximity(self, shape: RodShape, gamma=1.0, radius: float = 0.0) -> Proximity:
        """Closest approach of the stem of radius ``radius`` (see :class:`Proximity`)."""
        gamma = np.broadcast_to(np.asarray(gamma, float), shape.S.shape)
        def gap_of(r):
            gap = float(self.node_gaps(r[None], radius)[0])
            return gap, gap

        return self._proximity(shape, gamma, gap_of)

    def constraint(self, r: np.ndarray, d3: np.ndarray, radius: float = 0.0):
        """``c = (|v| - (a + c), v.d3)`` with ``v = P (r - point)`` the horizontal offset:
        the centreline at distance ``a + c`` from the axis, at its point of closest
        approach. Returns ``c`` and the derivatives ``(2, 3)`` in ``r`` and ``d3``."""
        P = self._projector()
        v = P @ (r - np.asarray(self.point, float))
        d = np.linalg.norm(v)
        c = np.array([d - (self.radius + radius), v @ d3])
        Dr = np.stack([v / d, P @ d3])
        Dd = np.stack([np.zeros(3), v])
        return c, Dr, Dd

    def direction(self, r: np.ndarray, d3: np.ndarray):
        P = self._projector()
        v = P @ (r - np.asarray(self.point, float))
        d = np.linalg.norm(v)
        nu = v / d
        return nu, (np.eye(3) - np.outer(nu, nu)) @ P / d, np.zeros((3, 3))


def proximity(shape: RodShape, obstacles, gamma=1.0, radius: float = 0.0) -> tuple:
    """Closest approach of the rod to each obstacle, ``tuple[Proximity, ...]``: first-
    contact detection without mechanics (e.g. the pole dance of SI Sec. 8G)."""
    return tuple(ob.proximity(shape, gamma, radius) for ob in obstacles)
