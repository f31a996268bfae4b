"""Layered triangle meshes of disks and ellipses (the mesher behind :func:`disk`, :func:`ellipse`).

A star-shaped section ``r < R(theta)`` is meshed as closed curves around the centre (layers)
joined by strips of triangles ("zipped" in increasing angle), optionally with

- ``ring=r0``: a layer exactly on the circle ``r = r0``, so that a ring source sits on mesh
  facets (its kink in the solution is then resolved and P1 converges at ``O(h^2)``, instead
  of ``O(h^1.5)`` when the ring cuts through elements);
- ``wall_layer=t``: layers graded geometrically from thickness ``t`` at the wall up to ``h``
  (thin quads split in two, largest angle about 90 degrees), for wall layers of width
  ``D/k`` in advection-dominated transport (:func:`tissue.wall_layer` gives the thickness
  the drift problem of SI Eq. 27 needs).

Every layer has a multiple of 4 nodes starting at angle 0, so the mesh is mirror-symmetric in
both axes; all nodes of a layer lie on its exact curve. Sizes are checked before anything is
allocated: a request whose estimated node count exceeds :data:`MAX_NODES` is refused with a
:class:`~tissue.TissueError` naming ``h`` (or ``wall_layer``/``wall_ratio`` when the graded
layers are what explodes), instead of a ``MemoryError`` or a numpy ``ValueError`` later.
"""

from __future__ import annotations

import math

import numpy as np

from ._errors import TissueError, as_number
from ._section import Section, from_triangles

__all__ = ["MAX_NODES", "disk", "ellipse", "wall_layer"]

#: Largest mesh the mesher builds: the section arrays and scikit-fem's facet tables take
#: about 0.5 kB per node, so 2 million nodes are about 1 GB (h ~ a/800 on a disk).
MAX_NODES = 2_000_000
# Lengths outside this range overflow or underflow the fourth powers in I1, I2 (SI Eq. 16).
_LENGTH_RANGE = (1e-30, 1e30)
# A first wall layer thinner than this fraction of h makes triangles of aspect ratio > 1e6:
# the stiffness matrix then loses 12 of its 16 digits.
_MIN_LAYER_RATIO = 1e-6
# Smallest diffusivity a wall-graded mesh resolves for the drift problem (tissue._drift's
# D_res): wall layer D/k at least twice the first layer thickness (normal mesh Peclet
# k t_w/(2D) <= 1/4) and tangential mesh Peclet k h_w/D <= 40: with these, plain Galerkin
# matched the D -> 0+ characteristic limit to ~1e-4 (relative).
_LAYER_FACTOR = 2.0
_PECLET_WALL = 40.0


def _check_positive(key: str, value) -> float:
    return as_number(key, value, minimum=0.0, strict=True)


def _check_length(key: str, value) -> float:
    value = _check_positive(key, value)
    lo, hi = _LENGTH_RANGE
    if not lo <= value <= hi:
        raise TissueError(key, f"{value:g} is outside [{lo:g}, {hi:g}] (its fourth power, "
                               "in the second moments I1, I2, would over- or underflow)")
    return value


def _even4(x: float, minimum: int = 8) -> int:
    """The multiple of 4 at least ``x`` (and ``minimum``): layers symmetric in both axes."""
    return max(minimum, 4 * math.ceil(x / 4 - 1e-9))


def _curve_points(radius, n: int) -> np.ndarray:
    """``n`` points (a multiple of 4) equally spaced in arc length on the star-shaped curve
    ``r = radius(theta)``, from ``theta = 0``, mirror-symmetric in both axes: ``(2, n)``."""
    q = n // 4
    th = np.linspace(0.0, np.pi / 2, 2049)
    xy = radius(th) * np.stack([np.cos(th), np.sin(th)])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=1), axis=0))])
    tq = np.interp(np.linspace(0.0, s[-1], q + 1)[:-1], s, th)  # 0 = tq[0] < ... < pi/2
    back = tq[1:][::-1]
    t_all = np.concatenate([tq, [np.pi / 2], np.pi - back, np.pi + tq, [1.5 * np.pi],
                            2 * np.pi - back])
    return radius(t_all) * np.stack([np.cos(t_all), np.sin(t_all)])


def _zipper_loop(ia, ta, ib, tb) -> np.ndarray:
    """The reference zipper, one triangle per step (kept for :func:`_zipper`'s fallback and
    its test)."""
    na, nb = ia.size, ib.size
    ta = np.append(ta, ta[0] + 2 * np.pi)
    tb = np.append(tb, tb[0] + 2 * np.pi)
    tris, i, j = [], 0, 0
    while i < na or j < nb:
        if j == nb or (i < na and ta[i + 1] <= tb[j + 1] + 1e-12):
            tris.append((ia[i], ia[(i + 1) % na], ib[j % nb]))
            i += 1
        else:
            tris.append((ia[i % na], ib[(j + 1) % nb], ib[j]))
            j += 1
    return np.array(tris, dtype=np.int64).reshape(-1, 3)


def _zipper(ia: np.ndarray, ta: np.ndarray, ib: np.ndarray, tb: np.ndarray) -> np.ndarray:
    """Triangles ``(na + nb, 3)`` joining two closed layers ``ia`` (inner) and ``ib``
    (outer), each ordered by increasing angle ``ta``, ``tb`` from the same start.

    A merge of the two angle sequences: advancing along the inner layer at node ``i`` makes
    the triangle ``(ia[i], ia[i+1], ib[j])``, along the outer layer ``(ia[i], ib[j+1],
    ib[j])``, whichever next node comes first in angle (the inner one on a tie, within
    1e-12). Vectorised: the inner step ``i`` comes after the ``j_i`` outer steps whose next
    angle is smaller, so it is triangle number ``i + j_i``; the same triangles in the same
    order as the one-step-at-a-time loop :func:`_zipper_loop`.
    """
    na, nb = ia.size, ib.size
    ta1 = np.append(ta, ta[0] + 2 * np.pi)[1:]  # next inner angle, (na,)
    tb1 = np.append(tb, tb[0] + 2 * np.pi)[1:]  # next outer angle, (nb,)
    i = np.arange(na)
    j = np.arange(nb)
    j_at_i = np.searchsorted(tb1 + 1e-12, ta1, side="left")  # outer steps before inner i
    i_at_j = np.searchsorted(ta1, tb1 + 1e-12, side="right")  # inner steps before outer j
    pos_i, pos_j = i + j_at_i, i_at_j + j
    pos = np.concatenate([pos_i, pos_j])
    if not np.array_equal(np.sort(pos), np.arange(na + nb)):  # angles not monotone
        return _zipper_loop(ia, ta, ib, tb)
    tris = np.empty((na + nb, 3), dtype=np.int64)
    tris[pos_i] = np.stack([ia, ia[(i + 1) % na], ib[j_at_i % nb]], axis=1)
    tris[pos_j] = np.stack([ia[i_at_j % na], ib[(j + 1) % nb], ib], axis=1)
    return tris


def _graded_count(t: float, h: float, ratio: float, span: float) -> float:
    """Upper bound of the number of graded layers, without building them."""
    by_ratio = math.log(h / t) / math.log(ratio) + 2.0 if ratio < math.inf else 2.0
    return min(by_ratio, 0.5 * span / t + 2.0)


def _estimated_nodes(r_in: float, span: float, perimeter: float, h: float,
                     n_graded: float) -> float:
    """Upper bound of the node count of :func:`_layered`, in floating point (no allocation):
    ``(span/h + graded) (perimeter/h + 8)`` outside the ring, ``(r0/h + 1)(2 pi r0/h + 8)``
    inside it."""
    outer = (span / h + 2.0 + n_graded) * (perimeter / h + 8.0)
    inner = (r_in / h + 1.0) * (2 * math.pi * r_in / h + 8.0) if r_in > 0 else 0.0
    return 1.0 + outer + inner


def _layered(radius, r_wall_min: float, r_wall_max: float, perimeter: float, h: float,
             ring: float | None, wall_layer: float | None, wall_ratio: float,
             kind: str) -> Section:
    """Layered mesh of the star-shaped region ``r < radius(theta)``.

    Raises
    ------
    TissueError
        (keys ``h``, ``ring``, ``wall_layer``, ``wall_ratio``) for values that are not
        positive and finite, a ring outside the section, ``h`` larger than the section, a
        first wall layer thinner than ``1e-6 h``, or a mesh above :data:`MAX_NODES`.
    """
    h = _check_length("h", h)
    if ring is not None:
        ring = _check_positive("ring", ring)
        if ring >= r_wall_min:
            raise TissueError("ring", f"the ring r0 = {ring} must lie inside the section "
                                      f"(nearest wall at {r_wall_min:.6g})")
        gap = _MIN_LAYER_RATIO * r_wall_min
        if ring < gap or r_wall_min - ring < gap:
            raise TissueError("ring", f"the ring r0 = {ring:g} is within {gap:g} (1e-6 of the "
                                      "section) of the centre or the wall: its layer of "
                                      "triangles would be degenerate")
    if wall_layer is not None:
        wall_layer = _check_positive("wall_layer", wall_layer)
        try:
            wall_ratio = float(wall_ratio)
        except (TypeError, ValueError):
            raise TissueError("wall_ratio", f"must be a number > 1, got {wall_ratio!r}") from None
        if not wall_ratio > 1.0:
            raise TissueError("wall_ratio", f"must be > 1, got {wall_ratio}")
        if wall_layer < _MIN_LAYER_RATIO * h:
            raise TissueError("wall_layer", f"{wall_layer:g} is below {_MIN_LAYER_RATIO:g} h "
                                            f"= {_MIN_LAYER_RATIO * h:g} (triangles of aspect "
                                            "ratio > 1e6)")
    if h > r_wall_min:
        raise TissueError("h", f"mesh size {h} larger than the section ({r_wall_min:.6g})")
    r_in = 0.0 if ring is None else ring
    span = r_wall_max - r_in  # longest radial segment of the outer zone
    n_g = 0.0 if wall_layer is None else _graded_count(min(wall_layer, h), h, wall_ratio,
                                                         span)
    est = _estimated_nodes(r_in, span, perimeter, h, n_g)
    if est > MAX_NODES:
        key = "h" if _estimated_nodes(r_in, span, perimeter, h, 0.0) > MAX_NODES / 2 else (
            "wall_ratio" if wall_ratio - 1.0 < 0.05 else "wall_layer")
        why = (f"h = {h:g} on a section of size {r_wall_max:g}" if key == "h" else
               f"about {n_g:.3g} graded wall layers from {wall_layer:g} by x{wall_ratio:g}")
        raise TissueError(key, f"the mesh would have about {est:.3g} nodes, above the limit "
                               f"of {MAX_NODES:,} (tissue._meshing.MAX_NODES, ~1 GB): {why}")
    # distances from the wall of the outer-zone layers, wall first
    dist = [0.0]
    if wall_layer is not None:
        step = min(wall_layer, h)
        while step < h and dist[-1] + step < 0.5 * span:
            dist.append(dist[-1] + step)
            step *= wall_ratio
    n_graded = len(dist)
    rest = span - dist[-1]
    n_u = max(1, math.ceil(rest / h - 1e-9))
    dist += list(dist[-1] + rest * np.arange(1, n_u + 1) / n_u)
    t_out = 1.0 - np.array(dist[::-1]) / span  # levels from the ring (0) to the wall (1)
    layers = []  # (2, n_j) point arrays, from the centre outwards
    curves = []  # (r_j, tau_j): layer j on r = (1 - tau_j) r_j + tau_j radius(theta)
    if ring is not None:
        n_in = max(1, math.ceil(ring / h - 1e-9))
        for rho in ring * np.arange(1, n_in + 1) / n_in:
            n = _even4(2 * np.pi * rho / h)
            th = 2 * np.pi * np.arange(n) / n
            layers.append(rho * np.stack([np.cos(th), np.sin(th)]))
            curves.append((rho, 0.0))
    ring_layer = len(layers) - 1 if ring is not None else None
    n_wall = _even4(perimeter / h)
    wall_pts = _curve_points(radius, n_wall)
    th_wall = np.arctan2(wall_pts[1], wall_pts[0])
    for lvl, tl in enumerate(t_out[1:], start=1):
        curves.append((r_in, float(tl)))
        if lvl >= t_out.size - n_graded:  # graded layers share the wall's angles
            rr_th = (1 - tl) * r_in + tl * radius(th_wall)
            layers.append(rr_th * np.stack([np.cos(th_wall), np.sin(th_wall)]))
            continue
        rr = lambda x, tl=tl: (1 - tl) * r_in + tl * radius(x)  # noqa: E731
        per = perimeter * tl + 2 * np.pi * r_in * (1 - tl)
        layers.append(_curve_points(rr, _even4(per / h)))
    sizes = np.array([L.shape[1] for L in layers])
    starts = 1 + np.concatenate([[0], np.cumsum(sizes)[:-1]])
    index = [np.array([0])] + [np.arange(a, a + n) for a, n in zip(starts, sizes, strict=True)]
    p = np.concatenate([np.zeros((2, 1)), *layers], axis=1)
    angles = [np.mod(np.arctan2(L[1], L[0]), 2 * np.pi) for L in layers]
    first = index[1]
    tris = [np.stack([np.zeros(first.size, dtype=np.int64), first, np.roll(first, -1)], axis=1)]
    for a in range(1, len(layers)):
        tris.append(_zipper(index[a], angles[a - 1], index[a + 1], angles[a]))
    ring_nodes = index[ring_layer + 1] if ring_layer is not None else None
    return from_triangles(p.T, np.concatenate(tris), kind=kind, ring=ring,
                          ring_nodes=ring_nodes, layers=index[1:], wall_curve=radius,
                          layer_curves=np.array(curves))


def disk(radius: float, h: float, *, ring: float | None = None,
         wall_layer: float | None = None, wall_ratio: float = 1.5) -> Section:
    """The disk ``r < radius`` with mesh size ``h``.

    Parameters
    ----------
    radius
        Radius ``a``.
    h
        Target edge length (nodes per layer ``~ 2 pi r / h``, layers ``h`` apart).
    ring
        Radius ``r0`` of a layer of nodes on the circle ``r = r0`` (mesh-aligned ring source).
    wall_layer
        Thickness of the first layer at the wall; layers grow by ``wall_ratio`` up to ``h``
        (:func:`tissue.wall_layer` gives the one the drift problem needs).
    wall_ratio
        Growth factor of the graded layers, ``> 1``.

    Raises
    ------
    TissueError
        Naming ``radius``, ``h``, ``ring``, ``wall_layer`` or ``wall_ratio``; a mesh above
        :data:`MAX_NODES` nodes is refused before it is built.

    Notes
    -----
    Exact values: ``area = pi a^2``, ``I1 = I2 = pi a^4/4``.
    """
    a = _check_length("radius", radius)

    def circle(th):
        return a * np.ones_like(th)

    return _layered(circle, a, a, 2 * np.pi * a, h, ring, wall_layer, wall_ratio, "disk")


def ellipse(a: float, b: float, h: float, *, ring: float | None = None,
            wall_layer: float | None = None, wall_ratio: float = 1.5) -> Section:
    """The ellipse ``(x1/a)^2 + (x2/b)^2 < 1`` with mesh size ``h``.

    Semi-axis ``a`` lies along ``x1`` (``d1``), ``b`` along ``x2``; other parameters as for
    :func:`disk`.

    Notes
    -----
    Exact values: ``area = pi a b``, ``I1 = int x2^2 = pi a b^3/4``, ``I2 = pi a^3 b/4``.
    """
    a = _check_length("a", a)
    b = _check_length("b", b)

    def radius(th):
        return a * b / np.sqrt((b * np.cos(th)) ** 2 + (a * np.sin(th)) ** 2)

    th = np.linspace(0, 2 * np.pi, 8193)
    xy = radius(th) * np.stack([np.cos(th), np.sin(th)])
    per = float(np.linalg.norm(np.diff(xy, axis=1), axis=0).sum())  # polyline length
    return _layered(radius, min(a, b), max(a, b), per, h, ring, wall_layer, wall_ratio,
                    "ellipse")


def wall_layer(D: float, k: float, h: float) -> float | None:
    """Thickness of the first element layer at the wall for the drift problem (SI Eq. 27).

    ``min(h, max(D, k h/40)/(2 k))``, or ``None`` when ``k == 0`` (no drift, no wall layer:
    a uniform mesh). Pass it as ``wall_layer=`` to :func:`tissue.disk` or
    :func:`tissue.ellipse`.

    Why: the drift ``k A f`` piles auxin against the outflow wall in a layer of width
    ``D/k``; plain Galerkin resolves it when the first layer is thinner than half of it
    (normal mesh Peclet number ``k t/(2 D) <= 1/4``). A mesh of wall edges ``h`` resolves
    diffusivities down to ``D_res ~ k h/40`` only (tangential mesh Peclet number
    ``k h/D <= 40``, :attr:`DriftOperator.D_res`); below it, ``D = 0`` included, the
    solution is extrapolated from ``D_res`` and ``2 D_res``, whose layer ``D_res/k`` then
    sets the thickness. The rule is the inverse of ``D_res = k max(2 t, h/40)``, so a mesh
    built with it resolves ``max(D, k h/40)``.

    Parameters
    ----------
    D
        Diffusivity across the section, ``>= 0``.
    k
        Drift rate, ``>= 0``.
    h
        Mesh size, ``> 0``.

    Raises
    ------
    TissueError
        (keys ``D``, ``k``, ``h``) for negative or non-finite values.
    """
    vals = {}
    for key, v in (("D", D), ("k", k), ("h", h)):
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise TissueError(key, f"must be a finite number, got {v!r}") from None
        if not math.isfinite(v) or v < 0 or (key == "h" and v == 0):
            raise TissueError(key, f"must be {'positive' if key == 'h' else '>= 0'} and "
                                   f"finite, got {v}")
        vals[key] = v
    D, k, h = vals["D"], vals["k"], vals["h"]
    if k == 0.0:
        return None
    if not math.isfinite(_LAYER_FACTOR * k * h):  # (k near the float range: divide first)
        return min(h, max(D / k, h / _PECLET_WALL) / _LAYER_FACTOR)
    return min(h, max(D, k * h / _PECLET_WALL) / (_LAYER_FACTOR * k))
