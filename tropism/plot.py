"""Figures of a finished run (matplotlib): shapes, tip trajectory, metrics (as SI Fig. 4),
tip curvature against time (Fig. 9A), tip patterns seen from above (Figs. 8, 9B), and in
fem mode the auxin or growth field on one cross-section.

Every function returns the figure and never shows it; :func:`plot_run` writes them all.
The scene is drawn in its own frame: "up" is minus gravity, so a planar scene in the
x-y plane (gravity ``-y``) and a 3D scene with gravity ``-z`` are both seen upright; a
planar run (every node at every time in one vertical plane) is drawn in that plane
only. All quantities are nondimensional, as in the scenario.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coupling import Phototropism, ScenarioError

from ._options import (
    check_material_points,
    check_output_folder,
    check_times,
    no_tissue_frames,
    renamed_keys,
    takes_result,
)
from ._plot_scene import (
    _draw_scene_2d,
    _equal_3d,
    _mpl,
    _poles_3d,
    _project,
    run_plane,
    scene_axes,
)

__all__ = [
    "scene_axes",
    "run_plane",
    "fig_shapes",
    "fig_tip",
    "fig_metrics",
    "fig_tip_curvature",
    "fig_tip_pattern",
    "fig_section",
    "plot_run",
]

_NOTE = "all quantities nondimensional"
# the SI Sec. 5 metrics: averages over S of (d3 . up)^2, |(u1, u2)| and the squared
# Frenet torsion (u2' u1 - u1' u2)/(u1^2 + u2^2)
_LABEL = {"length": r"length $\ell$",
          "alignment": r"alignment $\langle (d_3\cdot e_z)^2\rangle$",
          "curvature": r"curvature $\langle |(u_1, u_2)| \rangle$",
          "torsion": r"torsion $\langle \tau^2 \rangle$"}


def _note(fig) -> None:
    fig.text(0.995, 0.005, _NOTE, ha="right", va="bottom", fontsize=7, color="0.4")


def _pick_times(res, times, count: int = 6) -> list[int]:
    """The output times nearest ``times`` (checked: within the run's), or ``count``
    evenly spread."""
    check_times(res, "times", times)
    if times is not None and np.size(times):
        return sorted({int(np.argmin(np.abs(res.t - t))) for t in np.atleast_1d(times)})
    return sorted(set(np.linspace(0, len(res.t) - 1, count).round().astype(int).tolist()))


@takes_result
def fig_shapes(res, times=None):
    """Shapes at chosen output times: a planar run in its plane, else 3D and three
    projections (two side views and the view from above), each titled.

    ``times``: the output times nearest these are drawn (default six, evenly spread);
    a time outside the run's output times is refused (a ScenarioError naming
    ``times``; ``tropism plot`` names it ``--times``).
    """
    plt = _mpl()
    h1, h2, up, lab = scene_axes(res.scenario.mechanics.gravity)
    axes = (h1, h2, up)
    idx = _pick_times(res, times)
    colors = plt.cm.viridis(np.linspace(0, 1, len(idx)))
    plane = run_plane(res)
    if plane is not None:
        h, hname = plane
        fig, ax = plt.subplots(figsize=(7, 6.5))
        for c, i in zip(colors, idx, strict=True):
            ax.plot(res.r[i] @ h, res.r[i] @ up, color=c, label=f"$t$ = {res.t[i]:.3g}")
        pax = (h, np.cross(up, h), up)
        _draw_scene_2d(ax, res, pax, (0, 2), [hname, "", lab[2]])
        ax.set_xlabel(f"${hname}$")
        ax.set_ylabel(f"${lab[2]}$ (up)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
        ax.set_title(f"{res.scenario.name}: shapes in the plane of the run")
        _note(fig)
        fig.tight_layout()
        return fig
    fig = plt.figure(figsize=(12, 9.5))
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    views = [(fig.add_subplot(2, 2, 2), (0, 2), f"side view (${lab[0]}$, up)"),
             (fig.add_subplot(2, 2, 3), (1, 2), f"side view (${lab[1]}$, up)"),
             (fig.add_subplot(2, 2, 4), (0, 1), f"seen from above (${lab[0]}$, ${lab[1]}$)")]
    allq = _project(res.r[idx].reshape(-1, 3), axes)
    for c, i in zip(colors, idx, strict=True):
        q = _project(res.r[i], axes)
        ax3.plot(q[:, 0], q[:, 1], q[:, 2], color=c, label=f"$t$ = {res.t[i]:.3g}")
        for ax, (a, b), _ in views:
            ax.plot(q[:, a], q[:, b], color=c)
    _poles_3d(ax3, res, axes, float(allq[:, 2].max()))
    _equal_3d(ax3, allq)
    ax3.set_xlabel(f"${lab[0]}$")
    ax3.set_ylabel(f"${lab[1]}$")
    ax3.set_zlabel(f"${lab[2]}$ (up)")
    ax3.set_title("3D")
    ax3.locator_params(nbins=4)
    for ax, (a, b), title in views:
        _draw_scene_2d(ax, res, axes, (a, b), lab)
        ax.set_xlabel(f"${lab[a]}$")
        ax.set_ylabel(f"${lab[b]}$" + (" (up)" if b == 2 else ""))
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.set_title(title)
    handles, labels = ax3.get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=min(len(labels), 6), fontsize=8,
               bbox_to_anchor=(0.5, 0.955), frameon=False)
    fig.suptitle(f"{res.scenario.name}: shapes")
    _note(fig)
    fig.tight_layout(rect=(0, 0.01, 1, 0.93))
    return fig


@takes_result
def fig_tip(res):
    """Tip trajectory: a planar run in its plane, else in 3D and in a side view and from
    above; coloured by time."""
    plt = _mpl()
    h1, h2, up, lab = scene_axes(res.scenario.mechanics.gravity)
    axes = (h1, h2, up)
    plane = run_plane(res)
    if plane is not None:
        h, hname = plane
        fig, ax = plt.subplots(figsize=(7, 6))
        x, y = res.tip @ h, res.tip @ up
        sc = ax.scatter(x, y, c=res.t, s=6, cmap="viridis")
        ax.plot(x, y, color="0.5", lw=0.5)
        _draw_scene_2d(ax, res, (h, np.cross(up, h), up), (0, 2), [hname, "", lab[2]])
        ax.set_xlabel(f"${hname}$")
        ax.set_ylabel(f"${lab[2]}$ (up)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        fig.colorbar(sc, ax=ax, label="$t$")
        ax.set_title(f"{res.scenario.name}: tip trajectory in the plane of the run")
        _note(fig)
        fig.tight_layout()
        return fig
    q = _project(res.tip, axes)
    fig = plt.figure(figsize=(13, 4.4))
    ax3 = fig.add_subplot(1, 3, 1, projection="3d")
    ax3.plot(q[:, 0], q[:, 1], q[:, 2], color="C3")
    _poles_3d(ax3, res, axes, float(q[:, 2].max()))
    _equal_3d(ax3, np.vstack([q, _project(res.r[0, :1], axes)]))
    ax3.set_xlabel(f"${lab[0]}$")
    ax3.set_ylabel(f"${lab[1]}$")
    ax3.set_zlabel(f"${lab[2]}$ (up)")
    ax3.set_title("3D")
    ax3.locator_params(nbins=4)
    for k, ((a, b), title) in enumerate([((0, 2), f"side view (${lab[0]}$, up)"),
                                         ((0, 1), f"seen from above (${lab[0]}$, ${lab[1]}$)")]):
        ax = fig.add_subplot(1, 3, 2 + k)
        sc = ax.scatter(q[:, a], q[:, b], c=res.t, s=4, cmap="viridis")
        ax.plot(q[:, a], q[:, b], color="0.5", lw=0.5)
        _draw_scene_2d(ax, res, axes, (a, b), lab)
        ax.set_xlabel(f"${lab[a]}$")
        ax.set_ylabel(f"${lab[b]}$" + (" (up)" if b == 2 else ""))
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.set_title(title)
    fig.colorbar(sc, ax=ax, label="$t$")
    fig.suptitle(f"{res.scenario.name}: tip trajectory")
    _note(fig)
    fig.tight_layout()
    return fig


@takes_result
def fig_metrics(res):
    """SI Sec. 5 metrics against time (as in SI Fig. 4)."""
    plt = _mpl()
    fig, axs = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    for ax, key in zip(axs.ravel(), ("alignment", "curvature", "torsion", "length"),
                       strict=True):
        ax.plot(res.t, res.metrics[key])
        ax.set_ylabel(_LABEL[key])
        ax.grid(alpha=0.3)
    for ax in axs[1]:
        ax.set_xlabel("$t$")
    fig.suptitle(f"{res.scenario.name}: metrics (SI Sec. 5)")
    _note(fig)
    fig.tight_layout()
    return fig


@takes_result
def fig_tip_curvature(res):
    """Curvature at the tip and tip angle from the vertical against time (SI Fig. 9A)."""
    plt = _mpl()
    up = -res.scenario.mechanics.g
    ang = np.degrees(np.arccos(np.clip(res.R[:, -1, :, 2] @ up, -1, 1)))
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8))
    a1.plot(res.t, res.kappa[:, -1])
    a1.set_xlabel("$t$")
    a1.set_ylabel(r"tip curvature $\kappa(L)$")
    a2.plot(res.t, ang)
    a2.set_xlabel("$t$")
    a2.set_ylabel(r"tip angle from the vertical [deg]")
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
    fig.suptitle(f"{res.scenario.name}: tip")
    _note(fig)
    fig.tight_layout()
    return fig


@takes_result
def fig_tip_pattern(res):
    """Tip pattern seen from above (SI Figs. 8, 9B)."""
    plt = _mpl()
    h1, h2, up, lab = scene_axes(res.scenario.mechanics.gravity)
    q = _project(res.tip, (h1, h2, up))
    fig, ax = plt.subplots(figsize=(6, 5.4))
    ax.plot(q[:, 0], q[:, 1], color="C0", label="tip")
    ax.plot(q[0, 0], q[0, 1], "o", color="C2", label=f"start, $t$ = {res.t[0]:.3g}")
    ax.plot(q[-1, 0], q[-1, 1], "s", color="C3", label=f"end, $t$ = {res.t[-1]:.3g}")
    base = _project(res.r[0, 0], (h1, h2, up))
    ax.plot(base[0], base[1], "k+", ms=10, label="base")
    _draw_scene_2d(ax, res, (h1, h2, up), (0, 1), lab)
    ax.set_xlabel(f"${lab[0]}$")
    ax.set_ylabel(f"${lab[1]}$")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title(f"{res.scenario.name}: tip seen from above")
    _note(fig)
    fig.tight_layout()
    return fig


def _tissue_section(res, S: float, time: float | None):
    """``(t, S_section, x1x2 (n_sec, 2), triangles (m, 3), fields {name: (n_sec,)})`` of
    the section nearest material point ``S`` in the tissue frame nearest ``time``."""
    from coupling import ScenarioError

    from ._run_folder import read_tissue_frame, tissue_frames

    frames = tissue_frames(res.outdir)
    if frames is None:
        raise ScenarioError("S", no_tissue_frames(res))
    times, files = frames
    k = len(times) - 1 if time is None else int(np.argmin(np.abs(times - time)))
    mesh = read_tissue_frame(files[k])
    pd = mesh.point_data
    levels = np.unique(pd["S"])
    s_sec = float(levels[np.argmin(np.abs(levels - S))])
    on = np.flatnonzero(pd["S"] == s_sec)
    n_sec = int(np.count_nonzero(pd["S"] == levels[0]))
    wedges = mesh.cells_dict["wedge"]
    per_layer = len(wedges) // (len(levels) - 1)
    tri = wedges[:per_layer, :3]
    xy = np.column_stack([pd["x1"][on], pd["x2"][on]]).astype(float)
    fields = {name: np.asarray(v[on], float) for name, v in pd.items()
              if name not in ("S", "x1", "x2")}
    auxin = [v for name, v in fields.items() if name.startswith("auxin_")]
    if auxin:
        fields["auxin"] = np.sum(auxin, axis=0)
    assert len(on) == n_sec
    return float(times[k]), s_sec, xy, tri, fields


@takes_result
def fig_section(res, S: float, time: float | None = None, field: str = "auxin"):
    """The auxin (or ``g``) on the cross-section at material point ``S`` (fem mode).

    Read from the run's ``tissue.pvd`` (the section nearest ``S`` among the written
    stations, in the frame nearest ``time``, default the last), drawn in the section's
    principal axes ``x1`` (along ``d1``) and ``x2`` (along ``d2``), with the directions
    that drive the auxin there: gravity in the section ``f = (g.d1, g.d2)`` (the drift
    of SI Eq. 27) and, for each light, ``e = (e.d1, e.d2)`` with ``e`` the unit vector
    from the section's centre towards the light.

    Parameters
    ----------
    res
        A fem run read back with :func:`tropism.load_run`.
    S
        Material arc length of the section, on the stem (``0 <= S <= L``).
    time
        The time (nearest tissue frame), within the run's output times.
    field
        ``"auxin"`` (the sum of the ``auxin_<type>`` arrays), ``"g"``, or one
        ``auxin_<type>`` array.

    Raises
    ------
    ScenarioError
        Naming the argument at fault (``S``, ``time``, ``field``; ``tropism plot``
        names them ``--section``, ``--time``, ``--field``), or a tissue frame that
        cannot be read.
    """
    from coupling import ScenarioError

    plt = _mpl()
    check_material_points(res, "S", [S])
    check_times(res, "time", time)
    t, s_sec, xy, tri, fields = _tissue_section(res, S, time)
    if field not in fields:
        raise ScenarioError("field", f"unknown field {field!r}; this run has "
                                       f"{', '.join(sorted(fields))}")
    v = fields[field]
    i = int(np.argmin(np.abs(res.t - t)))
    node = int(np.argmin(np.abs(res.S - s_sec)))
    R = res.R[i, node]  # columns d1, d2, d3
    fig, ax = plt.subplots(figsize=(6.6, 5.6))
    lo, hi = np.percentile(v, [2, 98])
    big = max(abs(lo), abs(hi)) or 1.0
    sym = lo < -0.02 * big and hi > 0.02 * big
    vmin, vmax = (-big, big) if sym else (lo, hi if hi > lo else lo + 1.0)
    tpc = ax.tripcolor(xy[:, 0], xy[:, 1], tri, v, shading="gouraud",
                       cmap="coolwarm" if sym else "viridis", vmin=vmin, vmax=vmax)
    label = {"auxin": "auxin $A$", "g": "growth field $g$"}.get(field, field)
    fig.colorbar(tpc, ax=ax, label=label + " (2-98 % range; extremes clipped)")
    a = float(np.hypot(xy[:, 0], xy[:, 1]).max())
    arrows = []
    kinds = {st.type for st in res.scenario.stimulus}
    if "gravitropism" in kinds:
        g = res.scenario.mechanics.g
        arrows.append(("gravity $f$", np.array([g @ R[:, 0], g @ R[:, 1]]), "k"))
    for st in res.scenario.stimulus:
        if isinstance(st, Phototropism):
            p = st.light.position_at(t)
            e = np.asarray(st.light.direction if p is None else p - res.r[i, node], float)
            e = e / np.linalg.norm(e)
            arrows.append(("light $e$", np.array([e @ R[:, 0], e @ R[:, 1]]), "goldenrod"))
    # the part of the field that bends the stem: its first moments (SI Eqs. 16, 24),
    # integrated over the triangles (vertex means of x_i v times the area)
    p0, p1, p2 = xy[tri[:, 0]], xy[tri[:, 1]], xy[tri[:, 2]]
    area = 0.5 * np.abs((p1[:, 0] - p0[:, 0]) * (p2[:, 1] - p0[:, 1])
                        - (p2[:, 0] - p0[:, 0]) * (p1[:, 1] - p0[:, 1]))
    moment = np.array([(area * (xy[tri, k] * v[tri]).mean(axis=1)).sum() for k in (0, 1)])
    if np.hypot(*moment) > 0:
        sym_ = "A" if field.startswith("auxin") else "g"
        arrows.append((rf"first moments $(\int x_1 {sym_}, \int x_2 {sym_})$",
                       moment / np.hypot(*moment), "purple"))
    from matplotlib.lines import Line2D

    handles = []
    for k, (name, d, color) in enumerate(arrows):
        n = float(np.hypot(*d))
        text = name if color == "purple" else f"{name}, in-plane part {n:.2f}"
        if n < 1e-9:
            text = f"{name}: along the stem"
        else:  # from the wall outwards; shorter for each next one, so parallel ones show
            u = d / n
            ax.annotate("", xy=tuple((1.7 - 0.2 * k) * a * u), xytext=tuple(1.05 * a * u),
                        arrowprops={"arrowstyle": "-|>", "color": color, "lw": 2.0 - 0.3 * k})
        handles.append(Line2D([], [], color=color, lw=2, label=text))
    if handles:
        ax.legend(handles=handles, loc="lower left", fontsize=8, framealpha=0.9)
    ax.set_xlim(-2.0 * a, 2.0 * a)
    ax.set_ylim(-2.0 * a, 2.0 * a)
    ax.set_aspect("equal")
    ax.set_xlabel("$x_1$ (along $d_1$)")
    ax.set_ylabel("$x_2$ (along $d_2$)")
    ax.set_title(f"{res.scenario.name}: {label} on the section $S$ = {s_sec:.3g}, "
                 f"$t$ = {t:.3g}", fontsize=10)
    _note(fig)
    fig.tight_layout()
    return fig


@takes_result
def plot_run(res, outdir: str | Path, times=None, formats=("png", "pdf"),
             sections=None, section_time: float | None = None,
             field: str = "auxin") -> list[Path]:
    """Write the figures of a run into ``outdir`` (PNG and PDF by default).

    Without ``sections``: shapes, tip, metrics, tip_curvature, tip_pattern. With
    ``sections`` (material points ``S``, fem mode): only ``section_S<S>`` per point
    (``section_S<S>_<field>_t<time>`` for another field or a time given), the
    ``field`` on that cross-section at ``section_time`` (:func:`fig_section`).

    Returns
    -------
    list of Path
        The files written.
    """
    outdir = check_output_folder("outdir", outdir, "name the figures' folder")
    if isinstance(formats, str):  # (one format: iterated, "png" was "p", "n", "g")
        formats = (formats,)
    check_times(res, "times", times)
    check_material_points(res, "sections", sections)
    check_times(res, "section_time", section_time)
    plt = _mpl()
    from matplotlib.backend_bases import FigureCanvasBase

    known = FigureCanvasBase.get_supported_filetypes()  # (what savefig writes)
    for fmt in formats:
        if fmt not in known:
            raise ScenarioError("formats", f"{fmt!r} is not a format matplotlib writes "
                                           f"({', '.join(sorted(known))})")
    written = []
    if sections:  # (fig_section's arguments named as plot_run's)
        # the field and the time in the name when not the defaults: a plot of g at 0.2
        # replaced the auxin plot of the same S
        tag = ("" if field == "auxin" else f"_{field}") + (
            "" if section_time is None else f"_t{float(section_time):g}")
        makers = [(f"section_S{S:g}{tag}",
                   lambda S=S: renamed_keys(fig_section, S="sections", time="section_time")(
                       res, S, section_time, field))
                  for S in sections]
    else:
        makers = [("shapes", lambda: fig_shapes(res, times)), ("tip", lambda: fig_tip(res)),
                  ("metrics", lambda: fig_metrics(res)),
                  ("tip_curvature", lambda: fig_tip_curvature(res)),
                  ("tip_pattern", lambda: fig_tip_pattern(res))]
    for name, make in makers:
        fig = make()
        outdir.mkdir(parents=True, exist_ok=True)  # (once a figure is drawn: none refused)
        for fmt in formats:
            path = outdir / f"{name}.{fmt}"
            fig.savefig(path, dpi=120)
            written.append(path)
        plt.close(fig)
    return written
