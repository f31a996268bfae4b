"""Figures of a finished run (matplotlib): shapes, tip trajectory, metrics (as SI Fig. 4),
tip curvature against time (Fig. 9A), tip patterns seen from above (Figs. 8, 9B).

Every function returns the figure and never shows it; :func:`plot_run` writes them all.
The scene is drawn in its own frame: "up" is minus gravity, so a planar scene in the
x-y plane (gravity ``-y``) and a 3D scene with gravity ``-z`` are both seen upright.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coupling import Phototropism

__all__ = [
    "scene_axes",
    "fig_shapes",
    "fig_tip",
    "fig_metrics",
    "fig_tip_curvature",
    "fig_tip_pattern",
    "plot_run",
]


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


def _pick_times(res, times, count: int = 6) -> list[int]:
    if times:
        return sorted({int(np.argmin(np.abs(res.t - t))) for t in times})
    return sorted(set(np.linspace(0, len(res.t) - 1, count).round().astype(int).tolist()))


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


def fig_shapes(res, times=None):
    """Shapes at chosen output times: 3D and three projections."""
    plt = _mpl()
    h1, h2, up, lab = scene_axes(res.scenario.mechanics.gravity)
    axes = (h1, h2, up)
    idx = _pick_times(res, times)
    colors = plt.cm.viridis(np.linspace(0, 1, len(idx)))
    fig = plt.figure(figsize=(11, 9))
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    views = [(fig.add_subplot(2, 2, 2), (0, 2)), (fig.add_subplot(2, 2, 3), (1, 2)),
             (fig.add_subplot(2, 2, 4), (0, 1))]
    for c, i in zip(colors, idx, strict=True):
        q = _project(res.r[i], axes)
        ax3.plot(q[:, 0], q[:, 1], q[:, 2], color=c, label=f"t = {res.t[i]:.3g}")
        for ax, (a, b) in views:
            ax.plot(q[:, a], q[:, b], color=c)
    ax3.set_xlabel(lab[0])
    ax3.set_ylabel(lab[1])
    ax3.set_zlabel(lab[2] + " (up)")
    ax3.legend(fontsize=7, loc="upper left")
    for ax, (a, b) in views:
        _draw_scene_2d(ax, res, axes, (a, b), lab)
        ax.set_xlabel(lab[a])
        ax.set_ylabel(lab[b] + (" (up)" if b == 2 else ""))
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    fig.suptitle(f"{res.scenario.name}: shapes")
    fig.tight_layout()
    return fig


def fig_tip(res):
    """Tip trajectory in 3D and in side and top views."""
    plt = _mpl()
    h1, h2, up, lab = scene_axes(res.scenario.mechanics.gravity)
    axes = (h1, h2, up)
    q = _project(res.tip, axes)
    fig = plt.figure(figsize=(12, 4))
    ax3 = fig.add_subplot(1, 3, 1, projection="3d")
    ax3.plot(q[:, 0], q[:, 1], q[:, 2], color="C3")
    ax3.set_xlabel(lab[0])
    ax3.set_ylabel(lab[1])
    ax3.set_zlabel(lab[2])
    for k, (a, b) in enumerate([(0, 2), (0, 1)]):
        ax = fig.add_subplot(1, 3, 2 + k)
        sc = ax.scatter(q[:, a], q[:, b], c=res.t, s=4, cmap="viridis")
        ax.plot(q[:, a], q[:, b], color="0.5", lw=0.5)
        _draw_scene_2d(ax, res, axes, (a, b), lab)
        ax.set_xlabel(lab[a])
        ax.set_ylabel(lab[b])
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    fig.colorbar(sc, ax=ax, label="t")
    fig.suptitle(f"{res.scenario.name}: tip trajectory")
    fig.tight_layout()
    return fig


def fig_metrics(res):
    """SI Sec. 5 metrics against time (as in SI Fig. 4)."""
    plt = _mpl()
    fig, axs = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    for ax, key in zip(axs.ravel(), ("alignment", "curvature", "torsion", "length"),
                       strict=True):
        ax.plot(res.t, res.metrics[key])
        ax.set_ylabel(key)
        ax.grid(alpha=0.3)
    for ax in axs[1]:
        ax.set_xlabel("t")
    fig.suptitle(f"{res.scenario.name}: metrics (SI Sec. 5)")
    fig.tight_layout()
    return fig


def fig_tip_curvature(res):
    """Curvature at the tip and tip angle from the vertical against time (SI Fig. 9A)."""
    plt = _mpl()
    up = -res.scenario.mechanics.g
    ang = np.degrees(np.arccos(np.clip(res.R[:, -1, :, 2] @ up, -1, 1)))
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8))
    a1.plot(res.t, res.kappa[:, -1])
    a1.set_xlabel("t")
    a1.set_ylabel("tip curvature kappa(L)")
    a2.plot(res.t, ang)
    a2.set_xlabel("t")
    a2.set_ylabel("tip angle from vertical [deg]")
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
    fig.suptitle(f"{res.scenario.name}: tip")
    fig.tight_layout()
    return fig


def fig_tip_pattern(res):
    """Tip pattern seen from above (SI Figs. 8, 9B)."""
    plt = _mpl()
    h1, h2, up, lab = scene_axes(res.scenario.mechanics.gravity)
    q = _project(res.tip, (h1, h2, up))
    fig, ax = plt.subplots(figsize=(5, 5))
    ax.plot(q[:, 0], q[:, 1], color="C0")
    ax.plot(q[0, 0], q[0, 1], "o", color="C2", label="start")
    ax.plot(q[-1, 0], q[-1, 1], "s", color="C3", label="end")
    base = _project(res.r[0, 0], (h1, h2, up))
    ax.plot(base[0], base[1], "k+", ms=10, label="base")
    _draw_scene_2d(ax, res, (h1, h2, up), (0, 1), lab)
    ax.set_xlabel(lab[0])
    ax.set_ylabel(lab[1])
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{res.scenario.name}: tip seen from above")
    fig.tight_layout()
    return fig


def plot_run(res, outdir: str | Path, times=None, formats=("png", "pdf")) -> list[Path]:
    """Write every figure of a run into ``outdir`` (PNG and PDF by default)."""
    plt = _mpl()
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, make in (("shapes", lambda: fig_shapes(res, times)), ("tip", lambda: fig_tip(res)),
                       ("metrics", lambda: fig_metrics(res)),
                       ("tip_curvature", lambda: fig_tip_curvature(res)),
                       ("tip_pattern", lambda: fig_tip_pattern(res))):
        fig = make()
        for fmt in formats:
            path = outdir / f"{name}.{fmt}"
            fig.savefig(path, dpi=120)
            written.append(path)
        plt.close(fig)
    return written
