"""Off-screen 3D render: the stem is in the picture."""

import numpy as np
import pytest

from tropism import load_scenario, simulate

pv = pytest.importorskip("pyvista")


@pytest.fixture(scope="module")
def light_run():
    return simulate(load_scenario("fig5-Q1-C2.5", {"time.end": 2.0, "rod.nodes": 41}))


def test_still_shows_the_stem(light_run, tmp_path):
    from tropism.render import render_still

    path = render_still(light_run, tmp_path / "still.png", size=(320, 240))
    import matplotlib.image as mpimg

    img = mpimg.imread(path)[..., :3]
    assert img.shape[:2] == (240, 320)
    # coloured pixels (the tube and the gold light): saturated, not grey text or white
    sat = img.max(axis=-1) - img.min(axis=-1)
    coloured = sat > 0.25
    assert coloured.mean() > 0.003, "nothing coloured in the picture"
    rows, cols = np.nonzero(coloured[:200])  # above the colour bar
    assert rows.size > 50
    # the stem is a connected, elongated object: it spans a good part of the height
    assert np.ptp(rows) > 0.2 * 240


def test_movie_is_written(light_run, tmp_path):
    from tropism.render import render_movie

    path = render_movie(light_run, tmp_path / "m.gif", size=(160, 120), max_frames=4)
    assert path.stat().st_size > 2000


def test_fem_still_coloured_by_auxin(tmp_path):
    """Fem mode: the 3D stem of tissue.pvd, coloured by auxin, is in the picture."""
    from tropism import load_run
    from tropism.render import render_still

    simulate(load_scenario("fig5-Q1-C2.5", {"transport.model": "fem", "time.end": 0.5,
                                            "rod.nodes": 21}), tmp_path / "run")
    path = render_still(load_run(tmp_path / "run"), tmp_path / "aux.png", scalars="auxin",
                        size=(320, 240))
    import matplotlib.image as mpimg

    img = mpimg.imread(path)[..., :3]
    # the colour bar spans the bottom rows: look above it for the shaded stem
    top = img[:190]
    ink = top.min(axis=-1) < 0.8
    assert ink.mean() > 0.003
    rows, _ = np.nonzero(ink)
    assert np.ptp(rows) > 0.2 * 240
