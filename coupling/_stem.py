"""The 3D stem: cross-sections placed along the rod in its current shape."""

from __future__ import annotations

import functools

import numpy as np

from rod import RodShape

__all__ = ["stem_grid"]


def stem_grid(section_points: np.ndarray, triangles: np.ndarray, shape: RodShape,
              stations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The 3D stem in its current shape as prisms between cross-sections.

    Parameters
    ----------
    section_points
        Section node coordinates ``(n_sec, 2)`` in the principal axes ``(x1, x2)``.
    triangles
        Section triangles ``(m, 3)``.
    shape
        The rod; the section at node ``j`` sits at ``r_j + x1 d1_j + x2 d2_j``.
    stations
        Indices of the rod nodes that carry a section, increasing, ``(k,)``.

    Returns
    -------
    points, wedges
        ``(k n_sec, 3)`` and ``((k - 1) m, 6)`` (VTK wedge order: a triangle, then the same
        triangle on the next section).
    """
    x = np.asarray(section_points, float)
    r = shape.r[stations]
    R = shape.R[stations]
    pts = (r[:, None, :] + x[None, :, 0, None] * R[:, None, :, 0]
           + x[None, :, 1, None] * R[:, None, :, 1]).reshape(-1, 3)
    tri = np.asarray(triangles, np.int64)
    return pts, _wedges(x.tobytes(), x.shape, tri.tobytes(), tri.shape, len(stations))


@functools.lru_cache(maxsize=4)
def _wedges(x: bytes, x_shape: tuple, tri: bytes, tri_shape: tuple, k: int) -> np.ndarray:
    """The wedges of :func:`stem_grid` (read-only): they depend on the section mesh and
    the number of stations only, the same for every frame of a run."""
    x = np.frombuffer(x, dtype=float).reshape(x_shape)
    tri = np.frombuffer(tri, dtype=np.int64).reshape(tri_shape).copy()
    n_sec = x.shape[0]
    # positive VTK wedge volumes need each base triangle counter-clockwise about the
    # direction towards its top face (d3 = d1 x d2): orient every triangle so
    e1 = x[tri[:, 1]] - x[tri[:, 0]]
    e2 = x[tri[:, 2]] - x[tri[:, 0]]
    ccw = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] > 0
    tri[~ccw] = tri[~ccw][:, ::-1]
    base = (np.arange(k - 1) * n_sec)[:, None, None]
    wedges = np.concatenate([tri[None] + base, tri[None] + base + n_sec], axis=2)
    wedges = wedges.reshape(-1, 6)
    wedges.flags.writeable = False
    return wedges
