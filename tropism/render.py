"""3D renders of a run, off screen: a still and a movie (GIF, or MP4 when imageio-ffmpeg is
installed).

The stem is a tube coloured by a point array of the rod (``kappa``, ``tau``, ``gamma``,
``S``) or, in fem mode, the 3D stem of ``tissue.pvd`` coloured by ``auxin`` or the growth
field ``g``: whole, cut lengthwise (``clip``: the half facing the camera removed, the cut
face showing the inside) or as cross-sections (``sections``) inside a see-through stem.
The scene has the ground at the base, a base marker, a scale, the light (and its path),
poles and corners, and the tip's trace; the camera is fitted once to every frame, so the
stem never leaves the picture and still and movie agree.

Speed: one plotter and one mesh per object for the whole movie; each frame moves the
points in place and is encoded as it comes (GIF: mapped onto one palette, only the
rectangle that changed written; MP4: streamed to ffmpeg). ``benchmarks/bench_render.py``
measures it. Needs the ``viz`` extra (pyvista, imageio). Works on a machine with no
display: without ``DISPLAY`` VTK is asked for its EGL (or OSMesa) window, so it does not
try X first and warn (``VTK_DEFAULT_OPENGL_WINDOW``, set only when the user has not).

Memory: the meshes are pyvista's, but the scene is drawn with VTK's own renderer and
actors (:mod:`tropism._render_gl`, set up as pyvista's ``Plotter`` would set them up, to
the byte): importing ``pyvista.plotting`` imports ``matplotlib.pyplot`` and every plotting
module, ~75 MB of a render's peak. No Mesa variable is set: ``LP_NUM_THREADS``,
``LP_NATIVE_VECTOR_WIDTH`` and ``GALLIUM_DRIVER=softpipe`` were measured and do not lower
the peak (softpipe raises it by ~150 MB and is 10 times slower); what remains is mostly
Mesa's llvmpipe context with libLLVM (~120 MB) and VTK's libraries.
"""

from __future__ import annotations

import numbers
from pathlib import Path

import numpy as np

from coupling import ScenarioError

from ._movie import _gif_palette, _write_gif, _write_mp4
from ._options import check_count, check_output_file, check_output_folder, takes_result
from ._render_scene import MOVIES, PNG, Scene
from ._render_scene import ROD_ARRAYS as ROD_ARRAYS
from ._render_scene import TISSUE_ARRAYS as TISSUE_ARRAYS
from ._vtk import atomic_path

__all__ = ["render_still", "render_movie", "render_run", "Scene"]

# A GIF's frame delay is whole hundredths of a second: 100 frames per second is its limit.
MAX_FPS = 100


# -- the entry points ---------------------------------------------------------------------


@takes_result
def render_still(res, path: str | Path, index: int | None = None, scalars: str = "kappa",
                 size=(800, 600), time: float | None = None, clip: bool = False,
                 sections: int = 0) -> Path:
    """One PNG of the stem at one output time.

    Parameters
    ----------
    res
        The run.
    path
        The PNG file (a ``.png`` name; its folder is made if missing, as ``tropism
        render`` makes its ``-o`` folder).
    index, time
        The output time: its index, or the time nearest ``time`` (in fem mode, of the
        tissue frames); default the last.
    scalars, size, clip, sections
        As for :class:`Scene`.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ScenarioError
        Naming ``path`` (not a ``.png`` name, a folder) or the option at fault, before
        anything is drawn.
    """
    path = check_output_file("path", path, PNG, "a PNG", make=False)  # (save makes it)
    scene = Scene(res, scalars, size, clip=clip, sections=sections)
    try:
        i = scene.index(time) if index is None else _output_index(index, time, len(res.t))
        scene.show(i)
        path = scene.save(path)
    finally:
        scene.close()
    return path


@takes_result
def render_movie(res, path: str | Path, scalars: str = "kappa", size=(640, 480),
                 fps: int = 15, max_frames: int = 200, clip: bool = False,
                 sections: int = 0) -> Path:
    """A movie of the run: GIF, or MP4 by suffix (needs imageio-ffmpeg).

    Every output time (in fem mode every tissue frame), evenly subsampled to at most
    ``max_frames``; the frames are encoded as they are drawn. ``path`` must end in
    ``.gif`` or ``.mp4``; its folder is made if missing.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ScenarioError
        Naming ``path`` (another suffix, a folder) or the option at fault, before
        anything is drawn.
    """
    path = check_output_file("path", path, MOVIES, "a movie (GIF or MP4)", make=False)
    fps, max_frames = _movie_options(fps, max_frames)
    scene = Scene(res, scalars, size, clip=clip, sections=sections, antialias=False)
    try:
        path = check_output_file("path", path, MOVIES, "a movie (GIF or MP4)")
        return _movie(scene, path, fps, max_frames)
    finally:
        scene.close()


@takes_result
def render_run(res, outdir: str | Path, scalars: str = "kappa", size=(800, 600),
               time: float | None = None, movie: str | None = "gif", fps: int = 15,
               max_frames: int = 200, clip: bool = False, sections: int = 0) -> list[Path]:
    """``still.png`` and ``movie.gif`` (or ``.mp4``) of a run from one scene, as
    ``tropism render`` writes them (one plotter: half the set-up of two calls; no
    multisampling, which would cost 8 times a frame's rendering in software GL).

    Parameters
    ----------
    res
        The run.
    outdir
        Folder for ``still.png`` and ``movie.<movie>`` (created).
    time
        The still's time (nearest frame; default the last).
    movie
        ``"gif"``, ``"mp4"`` or ``None`` (or ``False``: the still only).
    scalars, size, fps, max_frames, clip, sections
        As for :func:`render_still` and :func:`render_movie`.

    Returns
    -------
    list of Path
        The files written.
    """
    if movie is False:  # (read as "no movie" before names were checked: kept)
        movie = None
    if movie not in (None, "gif", "mp4"):
        raise ScenarioError("movie", f"must be 'gif', 'mp4' or None, got {movie!r}")
    if movie:
        fps, max_frames = _movie_options(fps, max_frames)
    outdir = check_output_folder("outdir", outdir, "name the renders' folder")
    scene = Scene(res, scalars, size, clip=clip, sections=sections, antialias=False)
    try:
        outdir.mkdir(parents=True, exist_ok=True)
        scene.show(scene.index(time))
        files = [scene.save(outdir / "still.png")]
        if movie:
            files.append(_movie(scene, outdir / f"movie.{movie}", fps, max_frames))
    finally:
        scene.close()
    return files


def _output_index(index, time, n: int) -> int:
    """``index`` of one of ``n`` output times (negative from the end), without ``time``:
    999 was taken modulo n, 1.5 was numpy's IndexError, both with a time silently."""
    if time is not None:
        raise ScenarioError("index", "give index or time, not both")
    if isinstance(index, bool) or not isinstance(index, numbers.Integral) \
            or not -n <= index < n:
        raise ScenarioError("index", f"must be the index of an output time, an integer from "
                                     f"{-n} to {n - 1}, got {index!r}")
    return int(index) % n


def _movie_options(fps, max_frames) -> tuple[int, int]:
    """``fps`` from 1 to ``MAX_FPS`` and ``max_frames`` >= 1, checked before any drawing."""
    return check_count("fps", fps, 1, MAX_FPS), check_count("max_frames", max_frames, 1)


def _movie(scene: Scene, path: Path, fps: int, max_frames: int) -> Path:
    fr = scene.frames
    fr = fr[np.unique(np.linspace(0, len(fr) - 1, min(max_frames, len(fr))).astype(int))]

    def images():
        for i in fr:
            scene.show(int(i))
            yield scene.image()

    # written beside its name and renamed into place at the end: a frame that cannot be
    # read (a damaged tissue frame) or an interrupt leaves no half movie under the name
    with atomic_path(path, path.suffix) as tmp:
        if path.suffix.lower() == ".mp4":
            _write_mp4(tmp, images(), fps)
        else:
            def probe():
                for k in np.unique(np.linspace(0, len(fr) - 1, 4).astype(int)):
                    scene.show(int(fr[k]))
                    yield scene.image()

            _write_gif(tmp, images(), fps, _gif_palette(probe()))
    return path
