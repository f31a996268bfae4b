"""Rigid obstacles: the canopy block of SI Sec. 6 and the poles of SI Secs. 8F-8G.

Both are solid. The rod touches an obstacle in two ways (see :mod:`rod._active_set`):

- *nodal* contact with a smooth part (a pole's surface, a face of the block): node ``j``
  carries a normal force ``lambda_j nu_j``, ``lambda_j >= 0``, and its gap ``g_j = 0``.
  Each obstacle gives, for nodes ``r`` ``(m, 3)``: the signed gap ``g`` ``(m,)``, the
  outward unit normal ``nu`` ``(m, 3)`` (also the gradient of ``g``) and ``d nu / d r``
  ``(m, 3, 3)``;
- *sliding* point contact at a material point ``S_c`` between nodes (the corner edge,
  SI Sec. 6; an isolated touch on a pole): two scalar conditions ``c(r_c, d3_c) = 0``
  with their derivatives ``(2, 3)`` in ``r_c`` and ``d3_c``, and the normal ``nu`` with its
  derivatives ``(3, 3)``.

Features (the ``feature`` integers): pole ``0`` its surface; block ``0`` the edge, ``1`` the
face ``x = px``, ``2`` the face ``y = py``. The block sees the centreline (radius ignored,
as in the SI), a pole the stem's surface (distance ``c + a`` from the axis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ._contact import Proximity
from ._errors import ContactError
from ._frames import RodShape
from ._hermite import closest_to_line, frame_at, point_at
from ._lie import unit

__all__ = ["Corner", "Pole"]

_E3 = np.array([0.0, 0.0, 1.0])
_I3 = np.eye(3)
# A point this close to the corner's faces counts as on the boundary (round-off).
_ON_BOUNDARY = 1e-12
# A penetration of the block is the rod cutting its edge (a sliding point contact at the
# edge, SI Sec. 6) when the rod comes within this many times its depth of the edge: a
# straight chord cutting a right-angled corner at distance e penetrates between
# e/sqrt(2) and e deep, while a rod pressing on a face penetrates far from the edge.
_LOCAL = 3.0


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _proximity(shape, gamma, S, point, P, gap_of) -> Proximity:
    """Proximity at material point ``S``; ``psi`` is the angle of the direction from the
    centreline to the feature line ``point + t a`` in the cross-section basis."""
    k, x, r, dr, _ = point_at(shape, gamma, S)
    d3 = dr / np.linalg.norm(dr)
    d1, d2 = frame_at(shape, k, x, d3)
    e = -(P @ (r - point))
    psi = math.atan2(e @ d2, e @ d1) if e @ e > 0 else 0.0
    gap, feature_gap = gap_of(r)
    return Proximity(gap=gap, S=S, point=r, psi=psi, feature_gap=feature_gap)


@dataclass(frozen=True)
class Corner:
    """The canopy block of SI Sec. 6: the region ``s1 (x - px) >= 0, s2 (y - py) >= 0``
    (default ``signs = (-1, 1)``: ``x <= px, y >= py``), any ``z``.

    Its edge (the line through ``p`` along ``e_z``) is solid; with ``faces = True`` the
    whole block is (both faces too), else a rod pressing on a face away from the edge is
    refused with a :class:`~rod.ContactError`, as in the SI's model. Contact is with
    the centreline, as in the SI (``r(s_c) = p`` in the plane of motion); the stem radius
    is ignored. At the edge the reaction is normal to the rod and to the edge,
    ``nu = +-(e_z x d3)/|e_z x d3|`` away from the region (a sliding point contact); on a
    face it is the face's outward normal (nodal contacts).
    """

    point: tuple = (1.0, 1.2, 0.0)
    signs: tuple = (-1.0, 1.0)
    faces: bool = False
    # a rod cannot wrap onto the block: its edge contact stays a sliding point
    wraps = False

    def refuse(self, depth: float, where: str) -> ContactError:
        """The error for a face contact when the faces are not solid."""
        return ContactError(f"the rod penetrates the block's face by {depth:.3g} {where}: "
                            "face contact needs Corner(faces=True) (SI Sec. 6 models the "
                            "corner point only)")

    @property
    def axis(self) -> np.ndarray:
        return _E3

    def _ab(self, r: np.ndarray):
        s1, s2 = self.signs
        return s1 * (r[:, 0] - self.point[0]), s2 * (r[:, 1] - self.point[1])

    def node_gaps(self, r: np.ndarray, radius: float = 0.0) -> np.ndarray:
        """Signed distance ``(m,)`` of points ``r`` ``(m, 3)`` to the region (negative
        inside: minus the depth below the nearer face)."""
        a, b = self._ab(r)
        inside = (a >= 0) & (b >= 0)
        out = np.hypot(np.minimum(a, 0.0), np.minimum(b, 0.0))
        return np.where(inside, -np.minimum(a, b), out)

    def face_of(self, r: np.ndarray) -> np.ndarray:
        """The face ``(m,)`` (1: ``x = px``, 2: ``y = py``) nearer to points inside."""
        a, b = self._ab(r)
        return np.where(a <= b, 1, 2)

    def _normal(self, feature: np.ndarray) -> np.ndarray:
        s1, s2 = self.signs
        nu = np.zeros((feature.size, 3))
        nu[feature == 1, 0] = -s1
        nu[feature == 2, 1] = -s2
        return nu

    def nodal(self, r: np.ndarray, radius: float, feature: np.ndarray):
        """Face contacts of nodes ``r`` ``(m, 3)``: gap ``nu . (r - p)`` ``(m,)`` to the
        plane of the face, its outward normal ``nu`` ``(m, 3)``, ``d nu/d r = 0``."""
        nu = self._normal(np.asarray(feature))
        g = np.einsum("ij,ij->i", r - np.asarray(self.point, float), nu)
        return g, nu, np.zeros((r.shape[0], 3, 3))

    def holds(self, r: np.ndarray, feature: np.ndarray) -> np.ndarray:
        """Whether each node ``r`` still faces its face (within the face's extent); a node
        that slid past the edge no longer does."""
        a, b = self._ab(r)
        return np.where(np.asarray(feature) == 1, b >= -_ON_BOUNDARY, a >= -_ON_BOUNDARY)

    def seed(self, shape: RodShape, gamma: np.ndarray, radius: float,
             run: np.ndarray) -> np.ndarray:
        """Nodes of a new run of face penetrations to put in contact first: the whole run
        if the rod curves into the face on average (it lies on it), else the deepest
        node alone (it touches at a point)."""
        into = []
        for k, nu in zip(run, self._normal(self.face_of(shape.r[run])), strict=True):
            _, _, _, dr, ddr = point_at(shape, gamma, float(shape.S[k]))
            d3 = dr / np.linalg.norm(dr)
            into.append(-((ddr - (ddr @ d3) * d3) @ nu))
        if np.mean(into) > 0:
            return run
        return np.array([int(run[np.argmin(self.node_gaps(shape.r[run]))])])

    def proximity(self, shape: RodShape, gamma=1.0, radius: float = 0.0) -> Proximity:
        """Closest approach (see :class:`~rod.Proximity`). ``gap`` is the least signed
        distance of the nodes to the region, and of the rod's point closest to the edge
        (so that a rod cutting the corner between two nodes is seen)."""
        gamma = np.broadcast_to(np.asarray(gamma, float), shape.S.shape)
        node_gap = float(self.node_gaps(shape.r).min())
        p = np.asarray(self.point, float)
        P = _I3 - np.outer(_E3, _E3)

        def gap_of(r):
            edge = float(np.hypot(r[0] - p[0], r[1] - p[1]))
            inside = self.node_gaps(r[None])[0] < -_ON_BOUNDARY
            at_edge = -edge if inside else edge
            return min(at_edge, node_gap), at_edge

        return _proximity(shape, gamma, closest_to_line(shape, gamma, p, P), p, P, gap_of)

    def classify(self, shape: RodShape, gamma: np.ndarray, radius: float, run: np.ndarray,
                 depth: float, gap_tol: float, between: bool = False):
        """A new contact for a run of penetrating nodes (``depth`` the deepest): the edge
        (``("sliding", 0, S)``) when the rod cuts the corner near the edge, else the faces
        (``("nodal", None, None)``)."""
        pr = self.proximity(shape, gamma)
        h = shape.S[1] - shape.S[0]
        near = shape.S[run[0]] - 2 * h <= pr.S <= shape.S[run[-1]] + 2 * h if run.size else True
        # the depth of the cut: the nodes', or that of the rod's point nearest the edge
        depth = max(depth, -float(self.node_gaps(pr.point[None])[0])) if near else depth
        if near and abs(pr.feature_gap) <= _LOCAL * depth + gap_tol:
            return "sliding", 0, pr.S
        if not self.faces:
            raise self.refuse(depth, f"at {abs(pr.feature_gap):.3g} from its edge")
        return "nodal", None, None

    def constraint(self, r: np.ndarray, d3: np.ndarray, radius: float = 0.0, feature: int = 0):
        """``c = ((r - p).e_x, (r - p).e_y)`` (SI Sec. 6: ``r(s_c) = p``) and its
        derivatives ``(2, 3)`` in ``r`` and ``d3``."""
        c = np.array([r[0] - self.point[0], r[1] - self.point[1]])
        return c, np.eye(3)[:2], np.zeros((2, 3))

    def direction(self, r: np.ndarray, d3: np.ndarray, feature: int = 0):
        """Unit normal ``nu`` of the edge reaction and its derivatives in ``r``, ``d3``."""
        a = np.array([-d3[1], d3[0], 0.0])  # e_z x d3
        na = np.linalg.norm(a)
        if na < 1e-12:
            raise ContactError("the rod is tangent to the corner edge: no contact normal")
        nu = a / na
        bis = np.array([self.signs[0], self.signs[1], 0.0])  # into the region
        sign = 1.0
        if nu @ bis > 0:
            nu, sign = -nu, -1.0
        N_d = sign * (_I3 - np.outer(nu, nu)) @ _skew(_E3) / na
        return nu, np.zeros((3, 3)), N_d


@dataclass(frozen=True)
class Pole:
    """A rigid pole: the solid of radius ``radius`` (the SI's ``c``) about its axis, the
    line through ``point`` along ``axis`` (vertical by default; SI Secs. 8F-8G).

    ``length = None``: an infinite cylinder. A finite ``length``: the capsule around the
    axis segment from ``point`` to ``point + length * axis / |axis|`` (a cylinder with
    hemispherical end caps, so that its surface, and the contact normal, stay smooth).
    The stem of radius ``a`` touches it when its centreline is at distance ``a + c`` from
    the axis; the reaction is along the offset from the axis (the radial direction).
    """

    point: tuple = (0.0, 0.0, 0.0)
    radius: float = 0.05
    axis: tuple = (0.0, 0.0, 1.0)
    length: float | None = None
    # a point contact spreads into nodal contacts when the rod wraps onto the pole
    wraps = True

    def __post_init__(self):
        a = np.asarray(self.axis, float)
        if a.shape != (3,) or not np.all(np.isfinite(a)) or not np.max(np.abs(a)) > 0:
            raise ValueError(f"pole axis must be a finite nonzero 3-vector, got {self.axis!r}")
        if not self.radius > 0:
            raise ValueError(f"pole radius must be > 0, got {self.radius!r}")
        if self.length is not None and not self.length > 0:
            raise ValueError(f"pole length must be > 0 or None, got {self.length!r}")

    @cached_property
    def unit_axis(self) -> np.ndarray:
        """The axis scaled to unit length (computed once: a contact solve asks ~15 times)."""
        a = unit(self.axis)  # (scaled first: 1e-300 entries would underflow in the norm)
        a.flags.writeable = False
        return a

    @cached_property
    def _projection(self) -> np.ndarray:
        a = self.unit_axis
        P = _I3 - np.outer(a, a)
        P.flags.writeable = False
        return P

    def _projector(self) -> np.ndarray:
        return self._projection

    def basis(self):
        """``(e1, e2, a)``: right-handed, ``a`` the unit axis (for winding angles)."""
        a = self.unit_axis
        e1 = np.cross(a, _I3[int(np.argmin(np.abs(a)))])
        e1 /= np.linalg.norm(e1)
        return e1, np.cross(a, e1), a

    def offset(self, r: np.ndarray):
        """Offset ``v`` ``(m, 3)`` of points ``r`` ``(m, 3)`` from the nearest point of the
        axis (segment), and ``dv/dr`` ``(m, 3, 3)``: ``I - a a^T`` beside the segment,
        ``I`` beyond its ends."""
        v, t = self._offset(r)
        J = np.broadcast_to(self._projector(), (r.shape[0], 3, 3)).copy()
        if self.length is not None:
            J[(t < 0) | (t > self.length)] = _I3
        return v, J

    def _offset(self, r: np.ndarray):
        """:meth:`offset`'s ``v`` without its Jacobian, and the axial coordinate ``t`` of
        each point (unclipped)."""
        a = self.unit_axis
        w = r - np.asarray(self.point, float)
        t = w @ a
        tc = np.clip(t, 0.0, self.length) if self.length is not None else t
        return w - tc[:, None] * a, t

    def axis_distance(self, r: np.ndarray) -> np.ndarray:
        """Distance ``(m,)`` of points ``r`` ``(m, 3)`` from the axis (segment): the
        length of :meth:`offset`'s ``v``."""
        v, _ = self._offset(r)
        return np.sqrt(np.einsum("ij,ij->i", v, v))

    def passage(self, r0: np.ndarray, r1: np.ndarray, radius: float = 0.0):
        """Where the stem of radius ``radius`` passed through the pole between two
        shapes: ``(k, depth)`` for the point ``k`` of ``r0``, ``r1`` ``(m, 3)`` (the same
        material points) whose straight path from ``r0[k]`` to ``r1[k]`` comes closest to
        the axis, ``depth`` its distance inside ``a + c``; ``None`` if none passed.

        A path counts when it comes within ``a + c`` of the axis (segment) and its ends
        lie on sides of the pole more than 90 degrees apart about the axis: the stem
        crossed the pole in one step. A point sliding round the pole in contact cuts
        inside the circle by the chord's sag, but turns less than 90 degrees a step."""
        a = self.unit_axis
        p = np.asarray(self.point, float)
        d = r1 - r0
        w = r0 - p
        A = np.einsum("ij,ij->i", d, d)
        B = d @ a
        C = np.einsum("ij,ij->i", d, w)
        F = w @ a
        moved = A > 0.0
        safe = np.where(moved, A, 1.0)
        denom = A - B * B  # (|a| = 1; 0 for a path along the axis)
        par = denom <= 1e-12 * safe
        tau = np.where(par | ~moved, 0.0,
                       np.clip((B * F - C) / np.where(par, 1.0, denom), 0.0, 1.0))
        s = B * tau + F
        if self.length is not None:  # the capsule's segment: clamp, then re-project
            low, high = s < 0.0, s > self.length
            s = np.clip(s, 0.0, self.length)
            tau = np.where(moved & (low | high), np.clip((s * B - C) / safe, 0.0, 1.0),
                           tau)
        gap = np.linalg.norm(w + tau[:, None] * d - s[:, None] * a, axis=1)
        v0, _ = self._offset(r0)
        v1, _ = self._offset(r1)
        across = np.einsum("ij,ij->i", v0, v1) < 0.0
        reach = self.radius + radius
        inside = moved & across & (gap < reach * (1.0 - 1e-9))
        if not inside.any():
            return None
        k = int(np.argmin(np.where(inside, gap, np.inf)))
        return k, float(reach - gap[k])

    def node_gaps(self, r: np.ndarray, radius: float = 0.0) -> np.ndarray:
        v, _ = self._offset(r)
        return np.sqrt(np.einsum("ij,ij->i", v, v)) - (self.radius + radius)

    def face_of(self, r: np.ndarray) -> np.ndarray:
        return np.zeros(r.shape[0], dtype=int)

    def holds(self, r: np.ndarray, feature: np.ndarray) -> np.ndarray:
        return np.ones(r.shape[0], dtype=bool)

    def nodal(self, r: np.ndarray, radius: float, feature=None):
        """Surface contacts of nodes ``r`` ``(m, 3)``: gap ``|v| - (c + a)``, normal
        ``nu = v/|v|``, ``d nu/d r = (I - nu nu^T) (dv/dr) / |v|``."""
        v, J = self.offset(r)
        d = np.sqrt(np.einsum("ij,ij->i", v, v))
        if np.any(d < 1e-12 * max(1.0, self.radius)):
            raise ContactError("the centreline crosses the pole axis: no contact normal")
        nu = v / d[:, None]
        N_r = (_I3 - nu[:, :, None] * nu[:, None, :]) @ J / d[:, None, None]
        return d - (self.radius + radius), nu, N_r

    def proximity(self, shape: RodShape, gamma=1.0, radius: float = 0.0) -> Proximity:
        """Closest approach of the stem of radius ``radius`` (see :class:`~rod.Proximity`):
        the Hermite point closest to the axis line, the gap the least of its gap and the
        nodes' (the same for an infinite pole)."""
        gamma = np.broadcast_to(np.asarray(gamma, float), shape.S.shape)
        p, P = np.asarray(self.point, float), self._projector()
        node_gap = float(self.node_gaps(shape.r, radius).min())

        def gap_of(r):
            gap = float(self.node_gaps(r[None], radius)[0])
            return min(gap, node_gap), gap

        return _proximity(shape, gamma, closest_to_line(shape, gamma, p, P), p, P, gap_of)

    def touch_point(self, shape: RodShape, gamma: np.ndarray, radius: float,
                    near: int) -> float | None:
        """``S`` of a sliding point contact for a touch near node ``near``: the rod's point
        closest to the axis, if it lies strictly between the neighbouring nodes (not at
        an end of the rod) and the touch is point-like (:meth:`point_like`); else
        ``None`` (a nodal contact fits)."""
        S = closest_to_line(shape, gamma, np.asarray(self.point, float), self._projector(),
                            near=near)
        Sn = shape.S
        lo, hi = Sn[max(near - 1, 0)], Sn[min(near + 1, Sn.size - 1)]
        h = Sn[1] - Sn[0]
        if not (lo < S < hi and Sn[0] + 0.5 * h < S < Sn[-1] - 1e-6 * h):
            return None
        _, _, r, dr, ddr = point_at(shape, gamma, S)
        return S if self.point_like(r, dr, ddr, radius) else None

    def excess_curvature(self, r: np.ndarray, dr: np.ndarray, ddr: np.ndarray,
                         radius: float) -> float:
        """How much more the rod at ``r`` (tangent ``dr``, ``ddr = d2r/dS2``) curves
        towards the axis than the surface of radius ``c + a`` does in its direction
        (normal curvature ``|P t|^2/(c + a)`` of the cylinder, ``1/(c + a)`` of a cap):
        negative where a touch is point-like (the rod leaves the surface on both sides),
        positive where the rod wraps onto it."""
        v, J = self.offset(r[None])
        nu = v[0] / np.linalg.norm(v[0])
        d3 = dr / np.linalg.norm(dr)
        kappa = (ddr - (ddr @ d3) * d3) / (dr @ dr)
        t = d3 - (d3 @ nu) * nu
        norm = np.linalg.norm(t)
        if not norm > 1e-12:  # (0/0 was numpy's invalid value, a run stopped unexplained)
            raise ContactError("the rod meets the pole end-on: its tangent along the "
                               "contact normal (a straight rod pushed end-on against a "
                               "surface buckles, a bifurcation without a preferred side)")
        t /= norm
        return float(-(kappa @ nu) - (t @ J[0] @ t) / (self.radius + radius))

    def point_like(self, r: np.ndarray, dr: np.ndarray, ddr: np.ndarray, radius: float) -> bool:
        """Whether a touch at ``r`` is point-like (:meth:`excess_curvature` < 0)."""
        return self.excess_curvature(r, dr, ddr, radius) < 0

    def seed(self, shape: RodShape, gamma: np.ndarray, radius: float,
             run: np.ndarray) -> np.ndarray:
        """Nodes of a new run of penetrating nodes to put in contact first: the whole run
        if the rod curves more than the surface there on average (it wraps), else its
        deepest node alone (a point touch: holding a flatter rod on the surface at every
        node would ask for large forces of both signs, mostly released)."""
        excess = [self.excess_curvature(*point_at(shape, gamma, float(shape.S[k]))[2:],
                                        radius) for k in run]
        if np.mean(excess) > 0:
            return run
        return np.array([int(run[np.argmin(self.node_gaps(shape.r[run], radius))])])

    def classify(self, shape: RodShape, gamma: np.ndarray, radius: float, run: np.ndarray,
                 depth: float, gap_tol: float, between: bool = False):
        """A new contact: nodal contacts on a run of penetrating nodes (an isolated one
        becomes a sliding point once converged, see :mod:`rod._active_set`); for a rod
        cutting the pole between nodes (``between``), a sliding point contact if
        point-like."""
        if between:
            S = self.touch_point(shape, gamma, radius, int(run[0]))
            return ("sliding", 0, S) if S is not None else (None, None, None)
        return "nodal", None, None

    def constraint(self, r: np.ndarray, d3: np.ndarray, radius: float = 0.0, feature: int = 0):
        """``c = (|v| - (a + c), v.d3)`` with ``v`` the offset from the axis: the centreline
        at distance ``a + c`` from the axis, at its point of closest approach. Returns ``c``
        and the derivatives ``(2, 3)`` in ``r`` and ``d3``."""
        v, J = self.offset(r[None])
        v, J = v[0], J[0]
        d = np.linalg.norm(v)
        c = np.array([d - (self.radius + radius), v @ d3])
        return c, np.stack([v / d, J @ d3]), np.stack([np.zeros(3), v])

    def direction(self, r: np.ndarray, d3: np.ndarray, feature: int = 0):
        _, nu, N_r = self.nodal(r[None], 0.0)
        return nu[0], N_r[0], np.zeros((3, 3))
