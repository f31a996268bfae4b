"""3D renders of a run with pyvista, off screen: a still and a movie (GIF, or MP4 when
imageio-ffmpeg is installed) of the stem as a tube coloured by curvature (or torsion,
stretch, S), or in fem mode the 3D stem of tissue.pvd coloured by auxin or the growth
field g, with the light, pole or obstacle in the scene.

Needs the ``viz`` extra (pyvista, imageio). Works on a machine with no display.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coupling import Phototropism, ScenarioError

from ._vtk import read_pvd

__all__ = ["render_still", "render_movie"]


def _pv():
    try:
        import pyvista as pv
    except ImportError as err:  # pragma: no cover - depends on the install
        raise ScenarioError("render", "needs pyvista: pip install 'tropism[viz]'") from err
    pv.OFF_SCREEN = True
    return pv


def _tube(pv, points, scalars, name, radius):
    poly = pv.lines_from_points(points)
    poly.point_data[name] = scalars
    return poly.tube(radius=radius, n_sides=16)


def _scene_points(res) -> np.ndarray:
    """Every point the scene must show: the rod at all times, lights, obstacle points."""
    pts = [res.r.reshape(-1, 3)]
    for st in res.scenario.stimulus:
        if isinstance(st, Phototropism) and st.light.direction is None:
            pts.append(np.array([st.light.position_at(t) for t in res.t]))
    for ob in res.scenario.obstacle:
        pts.append(np.asarray(ob.point, float)[None, :])
    return np.vstack(pts)


def _scene_extent(res) -> float:
    span = np.ptp(_scene_points(res), axis=0).max()
    return float(max(span, res.scenario.rod.length))


def _add_props(pv, pl, res, i, extent):
    for st in res.scenario.stimulus:
        if isinstance(st, Phototropism):
            p = st.light.position_at(res.t[i])
            if p is not None:
                pl.add_mesh(pv.Sphere(radius=0.03 * extent, center=p), color="gold")
    for ob in res.scenario.obstacle:
        p = np.asarray(ob.point, float)
        up = -res.scenario.mechanics.g
        if ob.type == "pole":
            h = 1.5 * extent
            pl.add_mesh(pv.Cylinder(center=p + 0.5 * h * up, direction=up, radius=ob.radius,
                                    height=h), color="saddlebrown", opacity=0.6)
        elif ob.type == "corner":
            big = 2 * extent
            pl.add_mesh(pv.Box(bounds=(p[0] - big, p[0], p[1], p[1] + big, -0.2 * extent,
                                       0.2 * extent)), color="gray", opacity=0.5)


def _plotter(pv, res, size):
    pl = pv.Plotter(off_screen=True, window_size=list(size))
    pl.set_background("white")
    return pl


def _camera(pl, res, extent):
    up = -res.scenario.mechanics.g
    pts = _scene_points(res)
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    side = np.cross(up, [0.3, 0.5, 0.8])
    if np.linalg.norm(side) < 1e-6:
        side = np.cross(up, [1.0, 0, 0])
    side /= np.linalg.norm(side)
    eye = centre + 1.9 * extent * (side + 0.45 * up)
    pl.camera_position = [tuple(eye), tuple(centre), tuple(up)]


_TISSUE = ("auxin", "g")


def _tissue_frames(res):
    """``(times, files)`` of the run's tissue.pvd (fem mode), or ``None``."""
    if res.outdir is None or not (Path(res.outdir) / "tissue.pvd").is_file():
        return None
    entries = read_pvd(Path(res.outdir) / "tissue.pvd")
    return np.array([e[0] for e in entries]), [Path(res.outdir) / e[1] for e in entries]


def _tissue_mesh(pv, res, i, scalars):
    """The 3D stem of the tissue frame nearest output time ``i``, with ``scalars``: ``g``,
    or ``auxin``, the sum of the ``auxin_<type>`` arrays."""
    times, files = _tissue_frames(res)
    grid = pv.read(files[int(np.argmin(np.abs(times - res.t[i])))])
    if scalars == "auxin":
        names = [k for k in grid.point_data.keys() if k.startswith("auxin_")]
        grid.point_data["auxin"] = np.sum([np.asarray(grid[k]) for k in names], axis=0)
    try:
        return grid.extract_surface(algorithm="dataset_surface")
    except TypeError:  # pyvista before the algorithm keyword
        return grid.extract_surface()


def _frame(pv, pl, res, i, scalars, clim, radius, extent):
    if scalars in _TISSUE:
        pl.add_mesh(_tissue_mesh(pv, res, i, scalars), scalars=scalars, cmap="coolwarm",
                    clim=clim, name="stem", scalar_bar_args={"title": scalars,
                                                              "color": "black"})
    else:
        values = getattr(res, scalars)[i] if scalars != "S" else res.S
        tube = _tube(pv, res.r[i], values, scalars, radius)
        pl.add_mesh(tube, scalars=scalars, cmap="viridis", clim=clim, name="stem",
                    scalar_bar_args={"title": scalars, "color": "black"})
    pl.add_text(f"{res.scenario.name}   t = {res.t[i]:.3g}", font_size=10, color="black",
                name="label")
    _add_props(pv, pl, res, i, extent)


def _setup(res, scalars):
    if scalars not in ("kappa", "tau", "gamma", "S", *_TISSUE):
        raise ScenarioError("color", f"unknown array {scalars!r} (kappa, tau, gamma, S; "
                                     "auxin, g in fem mode)")
    if scalars in _TISSUE:
        if _tissue_frames(res) is None:
            raise ScenarioError("color", f"{scalars!r} needs a fem run with tissue.pvd")
        pv = _pv()
        _, files = _tissue_frames(res)
        grid = _tissue_mesh(pv, res, len(res.t) - 1, scalars)
        # symmetric about 0 around the typical magnitude (robust to the sink's spike)
        big = float(np.percentile(np.abs(grid[scalars]), 99)) or 1.0
        clim = [-big, big]
    else:
        vals = getattr(res, scalars) if scalars != "S" else res.S
        clim = [float(np.min(vals)), float(np.max(vals))]
    if clim[1] - clim[0] < 1e-12:
        clim[1] = clim[0] + 1.0
    extent = _scene_extent(res)
    # a tube thick enough to be seen: the stem radius, but no thinner than 1% of the scene
    radius = max(res.scenario.rod.radius, 0.01 * extent)
    return clim, extent, radius


def render_still(res, path: str | Path, index: int = -1, scalars: str = "kappa",
                 size=(800, 600)) -> Path:
    """One PNG of output time ``index`` (default the last)."""
    pv = _pv()
    clim, extent, radius = _setup(res, scalars)
    i = index % len(res.t)
    pl = _plotter(pv, res, size)
    _frame(pv, pl, res, i, scalars, clim, radius, extent)
    _camera(pl, res, extent)
    path = Path(path)
    pl.screenshot(str(path))
    pl.close()
    return path


def render_movie(res, path: str | Path, scalars: str = "kappa", size=(640, 480),
                 fps: int = 15, max_frames: int = 200) -> Path:
    """A movie of all output times (subsampled to ``max_frames``): GIF, or MP4 by suffix."""
    pv = _pv()
    clim, extent, radius = _setup(res, scalars)
    path = Path(path)
    pl = _plotter(pv, res, size)
    if path.suffix.lower() == ".mp4":
        try:
            pl.open_movie(str(path), framerate=fps)
        except Exception as err:  # imageio-ffmpeg missing
            pl.close()
            raise ScenarioError("movie", "MP4 needs imageio-ffmpeg; write a .gif instead") from err
    else:
        pl.open_gif(str(path), fps=fps)
    idx = np.unique(np.linspace(0, len(res.t) - 1, min(max_frames, len(res.t))).astype(int))
    _camera(pl, res, extent)
    for i in idx:
        pl.clear_actors()
        _frame(pv, pl, res, i, scalars, clim, radius, extent)
        pl.write_frame()
    pl.close()
    return path
