"""Figures of a run: every file written, non-blank, of the requested size."""

import numpy as np
import pytest

from tropism import load_run, load_scenario, simulate
from tropism.plot import fig_shapes, plot_run, scene_axes


@pytest.fixture(scope="module")
def nutation_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    simulate(load_scenario("fig8a-nutation", {"time.end": 1.0}), out)
    return out


def _ink(path):
    """Fraction of non-white pixels of a PNG."""
    import matplotlib.image as mpimg

    img = mpimg.imread(path)[..., :3]
    return float(np.mean(img.min(axis=-1) < 0.95)), img.shape


def test_run_folder_round_trip(nutation_run):
    res = load_run(nutation_run)
    direct = simulate(load_scenario(nutation_run / "scenario.toml"))
    assert np.allclose(res.r, direct.r, atol=1e-12)
    assert np.allclose(res.t, direct.t)
    assert np.allclose(res.metrics["curvature"], direct.metrics["curvature"], rtol=1e-10)


def test_plot_run_writes_non_blank_figures(nutation_run, tmp_path):
    files = plot_run(load_run(nutation_run), tmp_path, formats=("png", "pdf"))
    names = {f.name for f in files}
    for stem in ("shapes", "tip", "metrics", "tip_curvature", "tip_pattern"):
        assert f"{stem}.png" in names and f"{stem}.pdf" in names
    for f in files:
        assert f.stat().st_size > 1000
        if f.suffix == ".png":
            ink, shape = _ink(f)
            assert 0.01 < ink < 0.9, (f.name, ink)  # something drawn, not all black
            assert shape[0] >= 400 and shape[1] >= 400


def test_scene_axes_put_up_last():
    for g in ([0, 0, -1.0], [0, -1.0, 0], [1.0, 0, 0], [0.3, -1, 0.2]):
        h1, h2, up, _ = scene_axes(g)
        M = np.array([h1, h2, up])
        assert np.allclose(M @ M.T, np.eye(3), atol=1e-12)
        assert np.allclose(up, -np.asarray(g) / np.linalg.norm(g))


def test_figure_functions_return_figures(nutation_run):
    fig = fig_shapes(load_run(nutation_run), times=[0.0, 0.5, 1.0])
    assert len(fig.axes) == 4
