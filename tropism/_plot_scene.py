"""The scene of :mod:`tropism.plot`'s figures, in its own frame: the axes ("up" is minus
gravity), the vertical plane of a planar run, equal 3D scales, and the lights, poles and
corners drawn in 3D panels and 2D projections; and matplotlib loaded on a non-interactive
backend. Split from :mod:`tropism.plot` to keep it under ~450 lines.
"""

from __future__ import annotations

import numpy as np

from coupling import Phototropism

__all__ = ["scene_axes", "run_plane"]


def _mpl():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "cairo"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def scene_axes(gravity) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """Horizontal axes ``h1, h2`` and ``up = -g`` with their labels: the two global axes
    other than the one closest to ``up``, in order (x-y scenes with gravity -y are seen
    in their own plane by the first side view)."""
    up = -np.asarray(gravity, float)
    up /= np.linalg.norm(up)
    k = int(np.argmax(np.abs(up)))
    names = ["x", "y", "z"]
    i, j = [m for m in range(3) if m != k]
    h1 = np.eye(3)[i] - (np.eye(3)[i] @ up) * up
    h1 /= np.linalg.norm(h1)
    h2 = np.eye(3)[j] - (np.eye(3)[j] @ up) * up - (np.eye(3)[j] @ h1) * h1
    h2 /= np.linalg.norm(h2)
    return h1, h2, up, [names[i], names[j], names[k]]


def _project(p, axes):
    return np.stack([p @ a for a in axes], axis=-1)


def run_plane(res) -> tuple[np.ndarray, str] | None:
    """The horizontal axis ``h`` ``(3,)`` and its label of the vertical plane holding
    every node at every output time, or ``None`` when the run is not planar (nodes more
    than ``1e-9`` of the scene's size off the best plane)."""
    _, _, up, lab = scene_axes(res.scenario.mechanics.gravity)
    pts = res.r.reshape(-1, 3)
    c = pts - pts.mean(axis=0)
    span = float(np.ptp(pts, axis=0).max()) or 1.0
    hor = c - np.outer(c @ up, up)
    _, sv, vt = np.linalg.svd(hor, full_matrices=False)
    if sv[1] > 1e-9 * span * np.sqrt(len(pts)):
        return None
    h = vt[0] - (vt[0] @ up) * up
    h /= np.linalg.norm(h)
    k = int(np.argmax(np.abs(h)))
    if h[k] < 0:
        h = -h
    name = "xyz"[k] if abs(h[k]) > 1 - 1e-9 else "horizontal"
    return h, name


def _equal_3d(ax, q: np.ndarray) -> None:
    """Equal scales on the three axes of a 3D plot: a cube about the points ``(k, 3)``."""
    lo, hi = q.min(axis=0), q.max(axis=0)
    half = 0.5 * float((hi - lo).max()) or 0.5
    mid = 0.5 * (lo + hi)
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1, 1, 1))


def _poles_3d(ax, res, axes, top: float) -> None:
    """Each pole as a vertical cylinder (its outline) in a 3D panel."""
    th = np.linspace(0, 2 * np.pi, 41)
    for ob in res.scenario.obstacle:
        if ob.type != "pole":
            continue
        p = _project(np.asarray(ob.point, float), axes)
        x = p[0] + ob.radius * np.cos(th)
        y = p[1] + ob.radius * np.sin(th)
        for z in (p[2], top):
            ax.plot(x, y, np.full_like(x, z), color="saddlebrown", lw=0.8)
        for k in range(0, 40, 5):
            ax.plot([x[k], x[k]], [y[k], y[k]], [p[2], top], color="saddlebrown", lw=0.6)


def _lights(res):
    """Light positions per output time ``(m, 3)`` (or direction arrows), per stimulus."""
    out = []
    for st in res.scenario.stimulus:
        if isinstance(st, Phototropism):
            if st.light.direction is not None:
                out.append(("direction", np.asarray(st.light.direction, float)))
            else:
                out.append(("points", np.array([st.light.position_at(t) for t in res.t])))
    return out


def _draw_scene_2d(ax, res, axes, which: tuple[int, int], labels):
    """Lights, poles and corner obstacles in a projection ``(axes[which[0]], axes[which[1]])``."""
    for kind, val in _lights(res):
        if kind == "points":
            q = _project(val, axes)
            if np.ptp(q, axis=0).max() > 1e-12:
                ax.plot(q[:, which[0]], q[:, which[1]], ":", color="goldenrod", lw=1)
            ax.plot(q[-1, which[0]], q[-1, which[1]], "*", color="gold", ms=14, mec="k",
                    label="light")
        else:
            d = _project(val / np.linalg.norm(val), axes)
            ax.annotate("", xy=(0.9 * 0 + d[which[0]] * 0.3, d[which[1]] * 0.3), xytext=(0, 0),
                        xycoords="data", arrowprops={"arrowstyle": "->", "color": "goldenrod"})
    for ob in res.scenario.obstacle:
        p = _project(np.asarray(ob.point, float), axes)
        if ob.type == "pole":
            if which == (0, 1):  # seen from above: a disk
                circ = _mpl().Circle((p[0], p[1]), ob.radius, color="saddlebrown", alpha=0.5)
                ax.add_patch(circ)
            else:
                c = p[which[0]]
                ax.axvspan(c - ob.radius, c + ob.radius, color="saddlebrown", alpha=0.3)
        elif ob.type == "corner" and which == (0, 2):
            # the canopy x <= px, y >= py (SI Sec. 6), drawn over a scene-sized patch
            span = float(np.ptp(res.r.reshape(-1, 3), axis=0).max()) or 1.0
            ax.plot(p[0], p[2], "s", color="k", ms=5)
            ax.fill_between([p[0] - 0.6 * span, p[0]], p[2], p[2] + 0.6 * span, color="0.6",
                            alpha=0.5, zorder=0)
