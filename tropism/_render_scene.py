"""The scene of a render (:class:`Scene`): every object drawn once in one off-screen window
(:mod:`tropism._render_gl`), the camera fitted to every frame, each output time shown by
moving points and scalars in place. Entry points in :mod:`tropism.render`, encoders in
:mod:`tropism._movie`, the pieces (geometry, lights, tissue frames) in
:mod:`tropism._render_parts`. This module is ~450 lines because it is one class, whose
methods share the window and its meshes.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from coupling import ScenarioError

from ._options import check_count, check_output_file, check_size, check_times, no_tissue_frames
from ._render_parts import (
    _SIDES,
    _Lights,
    _nice,
    _pv,
    _read_tissue_grid,
    _robust_limits,
    _rotation_between,
    _surface_of,
    _tissue_frames,
    _tube_faces,
    _tube_points,
    _with_auxin,
)

__all__ = ["Scene", "ROD_ARRAYS", "TISSUE_ARRAYS", "PNG", "MOVIES"]

ROD_ARRAYS = ("kappa", "tau", "gamma", "S")
# the file names a still and a movie are written to (by suffix: GIF or MP4)
PNG = (".png",)
MOVIES = (".gif", ".mp4")
TISSUE_ARRAYS = ("auxin", "g")
_TITLES = {"kappa": "curvature kappa", "tau": "torsion tau", "gamma": "stretch gamma",
           "S": "material S", "auxin": "auxin A", "g": "growth field g"}


class Scene:
    """Everything a render draws, built once in one off-screen window; :meth:`show` moves it
    to an output time by updating points and scalars in place.

    Parameters
    ----------
    res
        The run (:func:`tropism.load_run`; fem arrays need its run folder's tissue.pvd).
    scalars
        ``kappa, tau, gamma, S`` (the tube) or ``auxin, g`` (the 3D stem, fem mode).
    size
        Image size ``(width, height)`` in pixels.
    clip
        Fem arrays: cut the stem lengthwise, removing the half facing the camera.
    sections
        Fem arrays: draw this many cross-sections, evenly spread in ``S``, magnified
        beside the stem and turned to face the camera (0: none).
    antialias
        4x multisampling: smoother edges, and 8 times the rendering time of a frame with
        Mesa's software renderer (a still has it, movie frames do not).
    """

    def __init__(self, res, scalars: str = "kappa", size=(800, 600), clip: bool = False,
                 sections: int = 0, antialias: bool = True):
        if scalars not in ROD_ARRAYS + TISSUE_ARRAYS:
            raise ScenarioError("scalars", f"unknown array {scalars!r} (kappa, tau, gamma, S; "
                                         "auxin, g in fem mode)")
        size = check_size("size", size)
        sections = check_count("sections", sections, 0)
        self.tissue = _tissue_frames(res) if scalars in TISSUE_ARRAYS else None
        self._n_points = None  # of the tissue frames, once one is read
        if (clip or sections) and self.tissue is None:
            cut = "clip" if clip else "sections"
            raise ScenarioError(cut, "cuts the 3D stem of a fem run (with tissue.pvd), "
                                     "coloured by auxin or g" + (
                                         "" if scalars in TISSUE_ARRAYS else
                                         f", not by {scalars!r}"))
        if scalars in TISSUE_ARRAYS and self.tissue is None:
            raise ScenarioError("scalars", f"{scalars!r} " + no_tissue_frames(res))
        self.pv = _pv()
        self.res, self.scalars, self.size = res, scalars, size
        self.clip, self.n_sections = clip, sections
        sc = res.scenario
        self.up = -sc.mechanics.g
        self.radius = sc.rod.radius
        if self.n_sections:
            self._section_layout()
        self._fit()
        from ._render_gl import Window

        pl = self.window = Window(self.size, multisamples=4 if antialias else 0)
        try:
            self._draw_props()
            if self.tissue is None:
                self._draw_tube()
            else:
                self._draw_tissue()  # (a damaged tissue frame is refused here)
            self._label = pl.add_text("", (10, self.size[1] - 28), font_size=11,
                                      color="black")
            self._camera()
        except BaseException:
            pl.close()  # the window is the caller's only once the scene is made
            raise

    # -- fitting the camera ---------------------------------------------------------------

    def _fit(self) -> None:
        res = self.res
        stem = res.r.reshape(-1, 3)
        lo, hi = stem.min(0), stem.max(0)
        centre = 0.5 * (lo + hi)
        reach = max(0.5 * float(np.linalg.norm(hi - lo)), 0.5 * res.scenario.rod.length)
        self.lights = _Lights(res, centre, reach)
        pts = [stem]
        pts += self.lights.tracks
        for ob in res.scenario.obstacle:
            pts.append(np.asarray(ob.point, float)[None, :])
        self.points = np.vstack(pts)
        self.reach = reach
        # the view: planar scenes face-on (their plane seen true), others from the side
        # across their widest horizontal spread; a little from above in both
        up = self.up
        c = stem - stem.mean(0)
        _, sv, vt = np.linalg.svd(c, full_matrices=False) if len(c) > 2 else (0, [0], None)
        planar = vt is not None and sv[-1] < 1e-6 * max(sv[0], 1e-300)
        if planar:
            normal = vt[-1]
            side = normal - (normal @ up) * up
            elevation, azimuth = 0.2, 0.0
        else:
            hor = c - np.outer(c @ up, up)
            _, _, hv = np.linalg.svd(hor, full_matrices=False)
            side = hv[-1] - (hv[-1] @ up) * up  # least horizontal spread
            elevation, azimuth = 0.35, 0.5
        if np.linalg.norm(side) < 1e-9:  # a scene seen along up: any horizontal
            side = np.cross(up, [1.0, 0.0, 0.0])
            if np.linalg.norm(side) < 1e-9:
                side = np.cross(up, [0.0, 1.0, 0.0])
        side /= np.linalg.norm(side)
        # face so that the first global axis across the view points right
        right = np.cross(-side, up)
        axis = np.eye(3)[int(np.argmax(np.abs(right)))]
        if right @ axis < 0:
            side = -side
        across = np.cross(up, side)
        view = math.cos(azimuth) * side + math.sin(azimuth) * across
        self.eye_dir = math.cos(elevation) * view + math.sin(elevation) * up
        self.eye_dir /= np.linalg.norm(self.eye_dir)
        self.planar = planar

    def _camera(self) -> None:
        """Parallel projection fitted to every frame, leaving room for the title (top)
        and the colour bar (right)."""
        pl, e, up = self.window, self.eye_dir, self.up
        cam_up = up - (up @ e) * e
        cam_up /= np.linalg.norm(cam_up)
        right = np.cross(-e, cam_up)
        pts = [self.points, self._ground_pts]
        if self.n_sections:  # the section glyphs, at every frame
            for i in self.frames:
                c, rad = self._glyph_centres(i)
                pts += [c + rad * right, c - rad * right, c + rad * cam_up, c - rad * cam_up]
        pts = np.vstack(pts)
        x, y = pts @ right, pts @ cam_up
        pad = 2.5 * self.radius
        x0, x1, y0, y1 = x.min() - pad, x.max() + pad, y.min() - pad, y.max() + pad
        w, h = self.size
        use_w, use_h = 0.80 * w, 0.86 * h  # the colour bar's and the title's room
        scale = max((y1 - y0) / use_h, (x1 - x0) / use_w)  # world units per pixel
        # the scene's middle at the middle of the usable area (left part, below the title)
        cx = 0.5 * (x0 + x1) + scale * (0.5 * w - 0.5 * use_w - 0.02 * w)
        cy = 0.5 * (y0 + y1) + scale * (0.5 * h - 0.5 * use_h - 0.02 * h)
        depth = pts @ e
        focal = cx * right + cy * cam_up + 0.5 * (depth.min() + depth.max()) * e
        dist = 4.0 * max(self.reach, float(np.ptp(depth)))
        pl.set_camera(tuple(focal + dist * e), tuple(focal), tuple(cam_up),
                      parallel_scale=0.5 * h * scale, clipping_range=(1e-3 * dist, 10.0 * dist))

    # -- the props ------------------------------------------------------------------------

    def _draw_props(self) -> None:
        pv, pl, res, up = self.pv, self.window, self.res, self.up
        sc = res.scenario
        base = res.r[0, 0]
        # ground: an opaque disc (translucency costs a fifth of a frame in software GL) at
        # the base, or just below the lowest point of the stem, spanning the scene
        hor = self.points - base - np.outer((self.points - base) @ up, up)
        rg = 1.15 * max(float(np.linalg.norm(hor, axis=1).max()), 0.3 * self.reach)
        low = min(0.0, float(((res.r.reshape(-1, 3) - base) @ up).min())) - 3 * self.radius
        ground = pv.Disc(center=base + low * up, inner=0.0, outer=rg, normal=up, c_res=72)
        pl.add_mesh(ground, color="#ece6dc", lighting=False)
        th = np.linspace(0, 2 * np.pi, 8, endpoint=False)
        e1 = np.cross(up, self.eye_dir)
        e1 /= max(np.linalg.norm(e1), 1e-300)
        e2 = np.cross(up, e1)
        self._ground_pts = base + rg * (np.cos(th)[:, None] * e1 + np.sin(th)[:, None] * e2)
        # base marker
        pl.add_mesh(pv.Sphere(radius=2.2 * self.radius, center=base), color="#4b3621")
        # a scale bar on the ground, in front of the base
        L = _nice(0.4 * self.reach)
        mid = base + 0.75 * rg * self._front()
        bar = pv.Line(mid - 0.5 * L * e1, mid + 0.5 * L * e1)
        pl.add_mesh(bar, color="black", line_width=3)
        pl.add_point_label(mid + 0.5 * L * e1, f"{L:g}", font_size=12, color="black")
        # lights and their paths
        for p in self.lights.tracks:
            if np.ptp(p, axis=0).max() > 1e-9:
                pl.add_mesh(pv.lines_from_points(p), color="goldenrod", line_width=2)
        self._light_meshes = []
        for p in self.lights.tracks:
            sph = pv.Sphere(radius=0.05 * self.reach, center=(0.0, 0.0, 0.0))
            ref = np.asarray(sph.points).copy()
            sph.points = ref + p[-1]
            pl.add_mesh(sph, color="gold")
            self._light_meshes.append((sph, ref, p))
        for d in self.lights.directions:
            c = self.points.mean(0) + 1.2 * self.reach * d
            pl.add_mesh(pv.Arrow(start=c, direction=-d, scale=0.4 * self.reach), color="gold")
        # obstacles
        for ob in sc.obstacle:
            p = np.asarray(ob.point, float)
            if ob.type == "pole":
                top = float((self.points - p).max(axis=0) @ np.abs(up)) + 0.2 * self.reach
                h = max(top, self.reach)
                pl.add_mesh(pv.Cylinder(center=p + 0.5 * h * up, direction=up,
                                        radius=ob.radius, height=h, resolution=48),
                            color="#a0714f")
            elif ob.type == "corner":  # the canopy x <= px, y >= py (SI Sec. 6)
                lo, hi = self.points.min(0), self.points.max(0)
                pad = 0.3 * self.reach
                box = pv.Box(bounds=(lo[0] - pad, p[0], p[1], hi[1] + pad,
                                     -0.3 * self.reach, 0.3 * self.reach))
                pl.add_mesh(box, color="gray", opacity=0.5)
        # tip trace (all tips; points after the frame shown collapse onto its tip)
        self._trace = pv.lines_from_points(res.tip.copy())
        pl.add_mesh(self._trace, color="#7a7a7a", line_width=1.5)
        if self.lights.far:
            pl.add_text("light drawn in its direction (it is farther away)", (10, 8),
                        font_size=9, color="#806000")

    def _front(self) -> np.ndarray:
        f = self.eye_dir - (self.eye_dir @ self.up) * self.up
        return f / max(np.linalg.norm(f), 1e-300)

    def _bar_args(self) -> dict:
        return {"title": _TITLES[self.scalars], "color": "black", "vertical": True,
                "position_x": 0.86, "position_y": 0.12, "height": 0.7, "width": 0.05,
                "fmt": "%.3g", "n_labels": 5, "title_font_size": 13, "label_font_size": 11}

    def _draw_tube(self) -> None:
        res, name = self.res, self.scalars
        vals = res.S[None, :].repeat(len(res.t), 0) if name == "S" else getattr(res, name)
        self._values = np.asarray(vals, float)
        clim = [float(self._values.min()), float(self._values.max())]
        if clim[1] - clim[0] < 1e-12:
            clim[1] = clim[0] + 1.0
        # a tube thick enough to be seen: the stem radius, no thinner than 1.5% of the
        # scene's reach
        self._tube_radius = max(self.radius, 0.015 * self.reach)
        pts, normals = _tube_points(res.r[-1], res.R[-1], self._tube_radius)
        mesh = self.pv.PolyData(pts, faces=_tube_faces(res.S.size))
        mesh.point_data["Normals"] = normals
        mesh.point_data.active_normals_name = "Normals"
        mesh.point_data[name] = self._tube_scalars(len(res.t) - 1)
        self.window.add_mesh(mesh, scalars=name, cmap="viridis", clim=clim,
                             smooth_shading=True, scalar_bar=self._bar_args())
        self._mesh = mesh

    def _tube_scalars(self, i: int) -> np.ndarray:
        v = self._values[i]
        return np.concatenate([np.repeat(v, _SIDES), [v[0], v[-1]]])

    # -- fem: the 3D stem -----------------------------------------------------------------

    def _read(self, k: int):
        grid = _read_tissue_grid(self.tissue[1][k], self._n_points)
        self._n_points = grid.n_points  # every frame of the run has the first one's
        if self.scalars == "auxin":
            _with_auxin(grid)
        return grid

    def _draw_tissue(self) -> None:
        pv, pl = self.pv, self.window
        times, files = self.tissue
        first, last = self._read(0), self._read(len(files) - 1)
        both = np.concatenate([np.asarray(first[self.scalars]), np.asarray(last[self.scalars])])
        self._clim = _robust_limits(both)
        self._grid = last
        if self.n_sections:
            faces = np.concatenate([np.hstack([np.full((len(self._tri), 1), 3),
                                               self._tri + m * self._n_sec])
                                    for m in range(len(self._pick))]).reshape(-1)
            self._sections = pv.PolyData(self._glyph_points(last, len(self.res.t) - 1),
                                         faces=faces)
            self._sections.point_data[self.scalars] = np.asarray(last[self.scalars])[self._sec_ids]
            pl.add_mesh(self._sections, scalars=self.scalars, cmap="coolwarm", clim=self._clim,
                        scalar_bar=self._bar_args(), lighting=False)
            self._leaders = pv.PolyData(np.zeros((2 * len(self._pick), 3)),
                                        lines=np.hstack([[2, 2 * m, 2 * m + 1]
                                                         for m in range(len(self._pick))]))
            pl.add_mesh(self._leaders, color="#555555", line_width=1)
            self._update_leaders(len(self.res.t) - 1)
        if self.clip:
            surf = self._surface(last)
        else:  # one topology for every frame: map the surface's points once
            surf = _surface_of(last, pass_pointid=True)
            self._surf_ids = np.asarray(surf["vtkOriginalPointIds"])
            surf.set_active_scalars(self.scalars)
        self._mesh = surf
        pl.add_mesh(surf, scalars=self.scalars, cmap="coolwarm", clim=self._clim,
                    scalar_bar=None if self.n_sections else self._bar_args())

    # -- fem: cross-sections beside the stem ----------------------------------------------

    def _section_layout(self) -> None:
        """Which tissue stations get a glyph, and the section's triangles."""
        grid = self._read(0)
        S = np.asarray(grid["S"], float)
        levels = np.unique(S)
        n = min(self.n_sections, len(levels))
        pick = np.unique(np.linspace(0, len(levels) - 1, n).round().astype(int))
        self._n_sec = int(np.count_nonzero(S == levels[0]))
        cells = np.asarray(grid.cell_connectivity).reshape(-1, 6)
        self._tri = cells[: cells.shape[0] // (len(levels) - 1), :3]
        self._pick = pick
        self._sec_S = levels[pick]
        res = self.res
        self._sec_nodes = np.clip(np.searchsorted(res.S, self._sec_S - 1e-9 * res.S[-1]), 0,
                                  res.S.size - 1)
        self._sec_ids = np.concatenate([np.arange(self._n_sec) + j * self._n_sec
                                        for j in pick])
        self._local = np.stack([np.asarray(grid["x1"]), np.asarray(grid["x2"])],
                               1)[self._sec_ids]

    def _glyph_centres(self, i: int) -> tuple[np.ndarray, float]:
        """Centres ``(k, 3)`` and radius of the section glyphs at output time ``i``: the
        sections magnified to 6 % of the scene, beside the stem on the side away from
        the scene's middle, facing the camera."""
        res, e = self.res, self.eye_dir
        rad = 0.06 * self.reach
        r = res.r[i][self._sec_nodes]
        d3 = res.R[i][self._sec_nodes][:, :, 2]
        ts = d3 - np.outer(d3 @ e, e)
        ts /= np.maximum(np.linalg.norm(ts, axis=1), 1e-300)[:, None]
        side = np.cross(e, ts)
        mid = self.points.mean(0)
        flip = np.einsum("ij,ij->i", side, r - mid) < 0
        side[flip] *= -1
        return r + (1.5 * rad + 3 * self.radius) * side, rad

    def _glyph_points(self, grid, i: int) -> np.ndarray:
        """The chosen sections, each turned so that its tangent ``d3`` points at the
        camera (seen from the tip's side, d1 and d2 as in the stem), magnified, moved
        beside the stem."""
        res, e = self.res, self.eye_dir
        centres, rad = self._glyph_centres(i)
        scale = rad / max(float(np.abs(self._local).max()), 1e-300)
        out = np.empty((len(self._sec_ids), 3))
        for m, node in enumerate(self._sec_nodes):
            R = res.R[i][node]
            rot = _rotation_between(R[:, 2], e) @ R[:, :2]  # d1, d2 turned, (3, 2)
            sl = slice(m * self._n_sec, (m + 1) * self._n_sec)
            out[sl] = centres[m] + scale * self._local[sl] @ rot.T
        return out

    def _update_leaders(self, i: int) -> None:
        centres, rad = self._glyph_centres(i)
        r = self.res.r[i][self._sec_nodes]
        d = centres - r
        d /= np.maximum(np.linalg.norm(d, axis=1), 1e-300)[:, None]
        pts = np.empty((2 * len(r), 3))
        pts[0::2] = r + 1.5 * self.radius * d
        pts[1::2] = centres - rad * d
        self._leaders.points = pts

    def _surface(self, grid, i: int | None = None):
        """The surface of the far half of a tissue frame, cut (``clip``) along the
        surface through the centreline that faces the camera."""
        i = len(self.res.t) - 1 if i is None else i
        grid = grid.copy()
        grid.point_data["cut"] = self._cut(grid, i)
        grid = grid.clip_scalar(scalars="cut", value=0.0, invert=True)
        surf = _surface_of(grid)
        surf.set_active_scalars(self.scalars)
        return surf

    def _cut(self, grid, i: int) -> np.ndarray:
        """``c = x1 (d1.e) + x2 (d2.e)`` per point, ``e`` the direction to the camera: the
        cut ``c = 0`` is the surface through the centreline facing the camera."""
        res = self.res
        S = np.asarray(grid["S"], float)
        node = np.clip(np.searchsorted(res.S, S - 1e-9 * res.S[-1]), 0, res.S.size - 1)
        R = res.R[i][node]  # (n_points, 3, 3)
        e = self.eye_dir
        return (np.asarray(grid["x1"]) * (R[:, :, 0] @ e)
                + np.asarray(grid["x2"]) * (R[:, :, 1] @ e))

    # -- frames ---------------------------------------------------------------------------

    @property
    def frames(self) -> np.ndarray:
        """Output-time indices a movie shows: every output time, or in fem mode the times
        of the tissue frames (nearest output time of each)."""
        if self.tissue is None:
            return np.arange(len(self.res.t))
        return np.array([int(np.argmin(np.abs(self.res.t - t))) for t in self.tissue[0]])

    def index(self, time: float | None) -> int:
        """The output time nearest ``time`` (``None``: the last) that has a frame."""
        fr = self.frames
        if time is None:
            return int(fr[-1])
        check_times(self.res, "time", time)
        return int(fr[np.argmin(np.abs(self.res.t[fr] - time))])

    def show(self, i: int) -> None:
        """Move every object to output time ``i``."""
        res = self.res
        if self.tissue is None:
            pts, normals = _tube_points(res.r[i], res.R[i], self._tube_radius)
            self._mesh.points = pts
            self._mesh.point_data["Normals"] = normals
            self._mesh.point_data[self.scalars] = self._tube_scalars(i)
        else:
            k = int(np.argmin(np.abs(self.tissue[0] - res.t[i])))
            grid = self._read(k)
            if self.n_sections:
                self._sections.points = self._glyph_points(grid, i)
                self._sections.point_data[self.scalars] = \
                    np.asarray(grid[self.scalars])[self._sec_ids]
                self._update_leaders(i)
            if self.clip:
                self._mesh.copy_from(self._surface(grid, i))
            else:
                self._mesh.points = np.asarray(grid.points)[self._surf_ids]
                self._mesh.point_data[self.scalars] = \
                    np.asarray(grid[self.scalars])[self._surf_ids]
        tips = res.tip.copy()
        tips[i + 1:] = tips[i]
        self._trace.points = tips
        for sph, ref, p in self._light_meshes:
            sph.points = ref + p[i]
        self._label.SetInput(f"{res.scenario.name}   t = {res.t[i]:.4g}")

    def image(self) -> np.ndarray:
        """The current picture, ``(height, width, 3)`` uint8."""
        return self.window.image()

    def to_pixels(self, points: np.ndarray) -> np.ndarray:
        """Image coordinates ``(k, 2)`` (column, row from the top) of world ``points``
        ``(k, 3)`` under the scene's camera."""
        cam = self.window.renderer.GetActiveCamera()
        w, h = self.size
        M = cam.GetCompositeProjectionTransformMatrix(w / h, -1.0, 1.0)
        A = np.array([[M.GetElement(i, j) for j in range(4)] for i in range(4)])
        p = np.column_stack([points, np.ones(len(points))]) @ A.T
        ndc = p[:, :2] / p[:, 3:4]
        return np.column_stack([(ndc[:, 0] + 1) * 0.5 * w, (1 - ndc[:, 1]) * 0.5 * h])

    def save(self, path: str | Path) -> Path:
        """The current picture as a PNG (``path``: a ``.png`` name; its folder is made
        if missing; anything else a ScenarioError naming ``path``)."""
        from PIL import Image

        path = check_output_file("path", path, PNG, "a PNG")
        Image.fromarray(self.image()).save(path)
        return path

    def close(self) -> None:
        self.window.close()
