"""Off-screen 3D render: the stem is in the picture at every frame, movie frames move,
the fem cut shows the field inside."""

import numpy as np
import pytest

from tropism import load_run, load_scenario, simulate

pv = pytest.importorskip("pyvista")

# a pixel counts as drawn when it is visibly darker or more coloured than the white
# background (the ground is light beige, 0.93 grey: below this on its own)
_INK = 0.9


def _ink(img: np.ndarray) -> np.ndarray:
    f = img[..., :3].astype(float) / (255.0 if img.dtype == np.uint8 else 1.0)
    return (f.min(axis=-1) < _INK) | (f.max(axis=-1) - f.min(axis=-1) > 0.2)


@pytest.fixture(scope="module")
def light_run(tmp_path_factory):
    """Fig. 5: the stem starts vertical and bends towards a lamp at (1, 1)."""
    out = tmp_path_factory.mktemp("light")
    simulate(load_scenario("fig5-Q1-C2.5", {"time.end": 4.0, "rod.nodes": 41}), out)
    return load_run(out)


@pytest.fixture(scope="module")
def fem_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("fem")
    simulate(load_scenario("fig5-Q1-C2.5", {"transport.model": "fem", "time.end": 1.0,
                                            "rod.nodes": 21, "output.tissue_frames": 3}), out)
    return load_run(out)


def test_the_stem_is_in_the_picture_at_first_and_last_time(light_run):
    """Project the centreline with the scene's camera: every node falls inside the image
    (the camera is fitted to all frames) and on drawn pixels (the tube is there)."""
    from tropism.render import Scene

    scene = Scene(light_run, size=(320, 240), antialias=False)
    try:
        for i in (0, len(light_run.t) - 1):
            scene.show(i)
            img = scene.image()
            px = scene.to_pixels(light_run.r[i])
            assert (px[:, 0] > 2).all() and (px[:, 0] < 318).all()
            assert (px[:, 1] > 2).all() and (px[:, 1] < 238).all()
            ink = _ink(img)
            c, r = px[:, 0].round().astype(int), px[:, 1].round().astype(int)
            # each node within a pixel of a drawn one (the tube is >= 2 px wide)
            hit = [ink[max(y - 1, 0): y + 2, max(x - 1, 0): x + 2].any()
                   for x, y in zip(c, r, strict=True)]
            assert np.mean(hit) == 1.0, i
            # and the stem is not hidden behind the colour bar (right 15 %)
            assert px[:, 0].max() < 0.85 * 320
    finally:
        scene.close()


def test_still_at_a_time(light_run, tmp_path):
    import matplotlib.image as mpimg

    from tropism.render import render_still

    a = render_still(light_run, tmp_path / "a.png", time=0.0, size=(320, 240))
    b = render_still(light_run, tmp_path / "b.png", time=4.0, size=(320, 240))
    ia, ib = mpimg.imread(a), mpimg.imread(b)
    assert ia.shape[:2] == (240, 320)
    assert np.abs(ia - ib).max() > 0.2  # the stem moved


def test_movie_frames_move(light_run, tmp_path):
    from PIL import Image

    from tropism.render import render_movie

    path = render_movie(light_run, tmp_path / "m.gif", size=(160, 120), max_frames=5)
    gif = Image.open(path)
    assert gif.n_frames == 5
    first = np.asarray(gif.convert("RGB"))
    gif.seek(4)
    last = np.asarray(gif.convert("RGB"))
    assert np.abs(first.astype(int) - last).max() > 50


def test_clipped_fem_render_shows_the_field_inside(fem_run, tmp_path):
    """The light's auxin is a gradient across the stem (SI Eq. 37): the cut face shows
    both ends of the colour map, the whole stem's surface as well, in fewer pixels."""
    from tropism.render import Scene

    scene = Scene(fem_run, "auxin", size=(480, 360), clip=True, antialias=False)
    try:
        scene.show(len(fem_run.t) - 1)
        img = scene.image().astype(float) / 255
    finally:
        scene.close()
    red = (img[..., 0] - img[..., 2] > 0.3)
    blue = (img[..., 2] - img[..., 0] > 0.3)
    assert red.sum() > 20 and blue.sum() > 20, (red.sum(), blue.sum())


def test_fem_sections_are_drawn(fem_run, tmp_path):
    import matplotlib.image as mpimg

    from tropism.render import render_still

    path = render_still(fem_run, tmp_path / "s.png", scalars="auxin", sections=3,
                        size=(320, 240))
    img = mpimg.imread(path)[..., :3]
    red = img[..., 0] - img[..., 2] > 0.3
    blue = img[..., 2] - img[..., 0] > 0.3
    assert red.sum() > 10 and blue.sum() > 10


def test_cuts_need_a_fem_run(light_run):
    from coupling import ScenarioError
    from tropism.render import Scene

    with pytest.raises(ScenarioError, match="clip"):
        Scene(light_run, "kappa", clip=True)
    with pytest.raises(ScenarioError, match="scalars"):  # (tropism render: --color)
        Scene(light_run, "auxin")


def test_no_x_server_warning(tmp_path, light_run):
    """Without a display the render asks VTK for its EGL window: no 'bad X server'."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY",
                                                            "VTK_DEFAULT_OPENGL_WINDOW")}
    p = subprocess.run([sys.executable, "-m", "tropism.cli", "render", str(light_run.outdir),
                        "--no-movie", "--size", "160", "120", "-o", str(tmp_path)],
                       capture_output=True, text=True, env=env)
    assert p.returncode == 0, p.stderr
    assert "X server" not in p.stderr and "WARN" not in p.stderr, p.stderr
    assert (tmp_path / "still.png").is_file()


def test_colour_maps_are_matplotlibs():
    """The render's tables are matplotlib's viridis and coolwarm at 256 steps, in bytes
    as pyvista makes its lookup tables (the render itself imports no matplotlib)."""
    mpl = pytest.importorskip("matplotlib")
    from tropism._colormaps import table

    for name in ("viridis", "coolwarm"):
        want = (mpl.colormaps[name](np.linspace(0, 1, 256)) * 255).astype(np.uint8)
        assert np.array_equal(table(name), want), name


def test_render_loads_no_plotting_layer(tmp_path, light_run):
    """A render draws with VTK itself: neither matplotlib nor pyvista's plotting layer
    (with matplotlib.pyplot, ~75 MB of its peak memory) is imported."""
    import subprocess
    import sys

    code = ("import sys\nfrom tropism import load_run\nfrom tropism.render import render_run\n"
            f"render_run(load_run({str(light_run.outdir)!r}), {str(tmp_path)!r}, "
            "size=(160, 120), movie=None)\n"
            "print(sorted(m for m in sys.modules if m.startswith(('matplotlib', "
            "'pyvista.plotting'))))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "[]", p.stdout
    assert (tmp_path / "still.png").is_file()


def test_a_still_or_movie_file_name_is_checked_and_its_folder_made(light_run, tmp_path,
                                                                   monkeypatch):
    """render_still(res, "x") raised Pillow's ValueError ("unknown file extension"), a
    missing folder FileNotFoundError, and render_movie wrote a GIF under any name: now a
    ScenarioError naming ``path`` before anything is drawn, and the folder is made (as
    ``tropism render -o`` makes its folder)."""
    from coupling import ScenarioError
    from tropism.render import render_movie, render_run, render_still

    monkeypatch.chdir(tmp_path)  # (where render_run(res, "") wrote: kept out of the tree)
    (tmp_path / "a.png").mkdir()
    for bad in ("x", tmp_path / "x.jpg", tmp_path / "a.png", None):
        err = pytest.raises(ScenarioError, render_still, light_run, bad).value
        assert err.key == "path" and (bad is None or str(bad) in err.detail), err
    for bad in ("m", tmp_path / "m.avi"):
        err = pytest.raises(ScenarioError, render_movie, light_run, bad).value
        assert err.key == "path" and ".gif or .mp4" in err.detail, err
    assert pytest.raises(ScenarioError, render_run, light_run, tmp_path / "r",
                         movie="avi").value.key == "movie"
    assert not (tmp_path / "r").exists()
    for bad in ("", tmp_path / "a.txt"):  # (render_run("") wrote into the working folder)
        (tmp_path / "a.txt").write_text("not a folder")
        assert pytest.raises(ScenarioError, render_run, light_run, bad).value.key == "outdir"
    # an output time's index: 999 was taken modulo the count, 1.5 was numpy's IndexError,
    # and an index beside a time was silently preferred
    n = len(light_run.t)
    for bad in (n, -n - 1, 1.5, True):
        assert pytest.raises(ScenarioError, render_still, light_run, tmp_path / "i.png",
                             index=bad, size=(64, 48)).value.key == "index"
    assert pytest.raises(ScenarioError, render_still, light_run, tmp_path / "i.png", index=1,
                         time=0.0, size=(64, 48)).value.key == "index"
    assert not (tmp_path / "i.png").exists()
    # a refusal after the name's check leaves no folder behind (one was made first)
    for call in (render_still, render_movie):
        name = "s.png" if call is render_still else "m.gif"
        assert pytest.raises(ScenarioError, call, light_run, tmp_path / "no" / name,
                             size=(0, 48)).value.key == "size"
        assert not (tmp_path / "no").exists()
    assert pytest.raises(ScenarioError, render_movie, light_run, tmp_path / "no" / "m.gif",
                         fps=0).value.key == "fps"
    assert not (tmp_path / "no").exists()
    still = render_still(light_run, tmp_path / "new" / "deep" / "s.PNG", size=(64, 48))
    assert still.is_file() and still.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    movie = render_movie(light_run, tmp_path / "new2" / "m.gif", size=(64, 48),
                         max_frames=2)
    assert movie.read_bytes()[:6] == b"GIF89a"


def test_an_mp4_movie_is_written_and_reads_back(light_run, tmp_path):
    """The MP4 path (imageio-ffmpeg, in the viz and test extras): every frame drawn is
    in the file, at the size asked for, and the file is an ISO media file."""
    import imageio.v2 as imageio

    from tropism.render import render_movie

    path = render_movie(light_run, tmp_path / "m.mp4", size=(64, 48), max_frames=3, fps=5)
    assert path.read_bytes()[4:8] == b"ftyp"
    with imageio.get_reader(str(path)) as reader:
        frames = np.stack([f for f in reader])  # (list() sizes itself by len(): inf)
    assert frames.shape == (3, 48, 64, 3)
    assert frames.std() > 1.0  # (a picture of the stem, not a blank frame)
