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


def test_planar_run_is_drawn_in_its_plane_only(tmp_path):
    """Fig. 5 moves in the x-y plane (gravity -y): one panel, x across, y up."""
    from tropism.plot import fig_tip, run_plane

    res = simulate(load_scenario("fig5-Q1-C2.5", {"time.end": 1.0, "rod.nodes": 21}))
    h, name = run_plane(res)
    assert name == "x" and np.allclose(h, [1, 0, 0])
    for fig in (fig_shapes(res), fig_tip(res)):
        panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
        assert len(panels) == 1
        assert panels[0].get_xlabel() == "$x$" and "y" in panels[0].get_ylabel()
        assert "plane" in panels[0].get_title()


def test_3d_panels_are_titled_equal_and_show_the_pole(tmp_path):
    res = simulate(load_scenario("pole-dance", {"time.end": 0.5, "rod.nodes": 21}))
    fig = fig_shapes(res)
    ax3 = fig.axes[0]
    spans = [np.ptp(lim) for lim in (ax3.get_xlim(), ax3.get_ylim(), ax3.get_zlim())]
    assert np.allclose(spans, spans[0])  # equal scales
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[0] == "3D" and all(titles), titles
    assert len(ax3.lines) > 6  # the six shapes and the pole's outline
    assert fig.legends  # the legend outside the 3D panel


def test_section_figure_of_a_fem_run(tmp_path):
    from coupling import ScenarioError
    from tropism.plot import fig_section

    out = tmp_path / "run"
    simulate(load_scenario("fig4-s2-C1", {"transport.model": "fem", "time.end": 0.2,
                                          "rod.nodes": 11, "output.tissue_frames": 2}), out)
    files = plot_run(load_run(out), tmp_path / "p", formats=("png",), sections=[0.5])
    assert [f.name for f in files] == ["section_S0.5.png"]
    ink, _ = _ink(files[0])
    assert ink > 0.05
    # another field, or a time, is another file (a plot of g replaced the auxin one)
    more = plot_run(load_run(out), tmp_path / "p", formats=("png",), sections=[0.5],
                    field="g", section_time=0.1)
    assert [f.name for f in more] == ["section_S0.5_g_t0.1.png"] and files[0].is_file()
    fig = fig_section(load_run(out), 0.52, field="g")
    assert "S$ = 0.5" in fig.axes[0].get_title()
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any("gravity" in t for t in legend)
    with pytest.raises(ScenarioError, match="field"):
        fig_section(load_run(out), 0.5, field="nope")
    with pytest.raises(ScenarioError, match="fem"):
        fig_section(simulate(load_scenario("fig4-s2-C1", {"time.end": 0.1}), tmp_path / "c"),
                    0.5)


def test_the_api_refuses_times_and_points_outside_the_run_as_the_cli_does(nutation_run,
                                                                          tmp_path):
    """fig_shapes drew the nearest output time of t = 5 or 10 in a run to t = 1 without a
    word (the CLI's --times refused it); now the same check refuses it, naming the
    argument (``times``; the command's flags are named in tests/test_cli.py).
    A numpy array of times is taken (it raised numpy's "truth value is ambiguous")."""
    from coupling import ScenarioError

    res = load_run(nutation_run)
    t1 = float(res.t[-1])
    # a string was iterated ("must be a number, got '.'"); True was taken as 1
    for bad in ([0, 5, 10], [t1 * (1 + 1e-6) + 1e-6], [float("nan")], -1.0, "0.5", [True]):
        err = pytest.raises(ScenarioError, fig_shapes, res, times=bad).value
        assert err.key == "times", err
    import matplotlib.pyplot as plt

    plt.close(fig_shapes(res, times=np.array([0.0, t1])))  # the ends (to 1e-9 of the span)
    plt.close(fig_shapes(res, times=0.0))
    plt.close(fig_shapes(res, times=np.array(0.0)))  # (a 0-d array: "iteration over" it)
    from tropism.plot import fig_section

    for kw, key in (({"S": 2.0}, "S"), ({"S": 0.5, "time": t1 + 1.0}, "time")):
        assert pytest.raises(ScenarioError, fig_section, res, **kw).value.key == key
    # plot_run names its own arguments (and tropism plot its flags: tests/test_cli.py)
    for kw, key in (({"sections": [2.0]}, "sections"), ({"times": [-1.0]}, "times"),
                    ({"sections": [0.5], "section_time": t1 + 1.0}, "section_time"),
                    ({"sections": [0.5]}, "sections")):  # (not a fem run: fig_section's S)
        assert pytest.raises(ScenarioError, plot_run, res, tmp_path / "p", **kw).value.key == key
    assert not (tmp_path / "p").exists()  # (made before the first figure: left empty)


def test_the_figures_folder_and_formats_are_checked(nutation_run, tmp_path, monkeypatch,
                                                    capsys):
    """plot_run(res, "") wrote its figures into the working folder (and tropism plot
    -o "" into RUN/plots), a file for the folder was FileExistsError, and formats="png"
    was iterated ("p": matplotlib's ValueError). Now: refused naming the argument,
    before anything is drawn; one format may be given as a string."""
    from coupling import ScenarioError
    from tropism.cli import main

    res = load_run(nutation_run)
    monkeypatch.chdir(tmp_path)
    for bad, key in (("", "outdir"), (" ", "outdir"), (5, "outdir"),
                     (nutation_run / "tip.csv", "outdir")):
        assert pytest.raises(ScenarioError, plot_run, res, bad).value.key == key
    assert pytest.raises(ScenarioError, plot_run, res, tmp_path / "f",
                         formats=("png", "docx")).value.key == "formats"
    assert list(tmp_path.iterdir()) == []
    files = plot_run(res, tmp_path / "f", formats="png")
    assert sorted(f.suffix for f in files) == [".png"] * 5
    for command in ("plot", "render"):
        assert main([command, str(nutation_run), "-o", ""]) == 2
        err = capsys.readouterr().err
        assert err.startswith("tropism: error: -o: is empty") and err.count("\n") == 1, err
    assert not (nutation_run / "plots").exists() and not (nutation_run / "render").exists()
