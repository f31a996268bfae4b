"""The 3D stem of tissue.pvd: prisms between sections along the current centreline."""

import numpy as np
import pytest

import tissue
from coupling import stem_grid
from rod import FrameIntegrator
from tropism._run_folder import write_tissue

pv = pytest.importorskip("pyvista")


@pytest.mark.parametrize("k", [0.0, 2.0])
def test_stem_volume_is_area_times_length(k, tmp_path):
    """A tube swept along a centreline with the section normal to it has volume A l
    (Pappus). The straight prisms between sections turned by d = k h lose a fraction
    d^2/6 to second order: the chord between matching points is (1 - d^2/24) of the arc
    and leans d/2 off the normal, cos(d/2) ~ 1 - d^2/8. Exact up to the single-precision
    coordinates of the file (relative ~1e-7) when straight; the d^2/6 law to 5 % (next
    order d^4) when curved."""
    sec = tissue.disk(0.05, 0.01)
    S = np.linspace(0, 1, 81)
    u = np.zeros((S.size, 3))
    u[:, 1] = k
    shape = FrameIntegrator(S)(u)
    pts = np.stack([sec.x1, sec.x2], 1)
    write_tissue(tmp_path / "t.vtu", pts, sec.mesh.t.T, shape, np.arange(S.size),
                 {"g": np.ones((S.size, sec.n_dofs))})  # every node a station
    vol = pv.read(tmp_path / "t.vtu").compute_cell_sizes()["Volume"]
    assert vol.min() > 0
    deficit = 1.0 - vol.sum() / sec.area
    d = k * (S[1] - S[0])
    if k == 0:
        assert abs(deficit) < 1e-6
    else:
        assert abs(deficit / (d**2 / 6) - 1) < 0.05


def test_stations_subset_and_shapes():
    sec = tissue.disk(0.02, 0.005)
    S = np.linspace(0, 1, 11)
    shape = FrameIntegrator(S)(np.zeros((11, 3)))
    pts, w = stem_grid(np.stack([sec.x1, sec.x2], 1), sec.mesh.t.T, shape, np.array([0, 5, 10]))
    assert pts.shape == (3 * sec.n_dofs, 3)
    assert w.shape == (2 * sec.mesh.t.shape[1], 6)
    assert np.allclose(pts[sec.n_dofs :: sec.n_dofs][:, 2], [0.5, 1.0])


def test_tissue_frames_carry_their_time_and_section_coordinates(tmp_path):
    """A fem run's tissue.pvd lists frames at rod output times, each .vtu carries its
    time as the field data TimeValue (as the .vtp do), and every point its section's S
    and its coordinates x1, x2 in that section (so a section is cut out by value)."""
    from tropism import load_scenario, simulate
    from tropism._vtk import read_pvd

    out = tmp_path / "run"
    res = simulate(load_scenario("fig4-s2-C1", {"transport.model": "fem", "time.end": 0.2,
                                                "rod.nodes": 11, "output.tissue_frames": 3,
                                                "time.output_every": 0.05}), out)
    entries = read_pvd(out / "tissue.pvd")
    assert [e[0] for e in entries] == pytest.approx(list(res.t[::2]), abs=1e-12)
    assert "every k-th output time of rod.pvd from t = 0, k = 2, and the last" in \
        (out / "tissue.pvd").read_text()
    rod = read_pvd(out / "rod.pvd")
    for t, f in entries:
        grid = pv.read(out / f)
        assert grid.field_data["TimeValue"][0] == pytest.approx(t, abs=1e-12)
        S = np.unique(grid["S"])
        assert S[0] == 0 and S[-1] == pytest.approx(1.0)
        r = np.hypot(grid["x1"], grid["x2"])
        assert r.max() == pytest.approx(0.02, rel=1e-6)  # the disk's wall, single precision
    assert pv.read(out / rod[-1][1]).field_data["TimeValue"][0] == pytest.approx(res.t[-1])


def test_an_error_of_the_tissue_writer_thread_reaches_the_caller(tmp_path, monkeypatch):
    """Tissue frames are written on a thread; its failure (a full disk, say) is raised in
    the run, not lost, and the frames finished before it stay listed."""
    from tropism import _run_folder, load_scenario, simulate
    from tropism._vtk import read_pvd

    real, calls = _run_folder.write_tissue, []

    def failing(*args, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(*args, **kw)

    monkeypatch.setattr(_run_folder, "write_tissue", failing)
    out = tmp_path / "run"
    with pytest.raises(OSError, match="No space left"):
        simulate(load_scenario("fig4-s2-C1", {"transport.model": "fem", "time.end": 0.2,
                                              "rod.nodes": 11, "time.output_every": 0.05}),
                 out)
    assert len(read_pvd(out / "tissue.pvd")) == 1


def test_output_vtk_false_writes_no_tissue_frames_either(tmp_path, monkeypatch, capsys):
    """output.vtk = false writes no VTK frames: no rod.pvd, and in fem mode no tissue.pvd
    either (it wrote one, which nothing could read: plot and render need rod.pvd, and its
    frames are listed against rod.pvd's times), nor computes their fields. The folder is
    refused by plot and render in one line, status 2, as a closed-form one is."""
    from tropism import _run_folder, load_scenario, simulate
    from tropism.cli import main

    wrote = []
    monkeypatch.setattr(_run_folder, "write_tissue", lambda *a, **kw: wrote.append(1))
    out = tmp_path / "run"
    simulate(load_scenario("fig4-s2-C1", {"transport.model": "fem", "time.end": 0.1,
                                          "rod.nodes": 11, "output.vtk": False}), out)
    assert sorted(p.name for p in out.iterdir()) == ["metrics.csv", "scenario.toml",
                                                     "tip.csv"]
    assert wrote == []
    for command in (["plot", str(out), "--section", "0.5"], ["render", str(out), "--clip"]):
        assert main(command) == 2
        assert capsys.readouterr().err.splitlines() == [
            f"tropism: error: {out}: has no rod.pvd (run with output.vtk = true)"]


def test_a_fem_run_without_tissue_frames_is_told_how_to_write_them(tmp_path, capsys):
    """A fem run with output.tissue = false was told it "needs a fem run with tissue.pvd
    (--set transport.model=fem)" by plot --section and render --color auxin: it is one.
    The message now names output.tissue."""
    from tropism import load_scenario, simulate
    from tropism.cli import main

    out = tmp_path / "run"
    simulate(load_scenario("fig4-s2-C1", {"transport.model": "fem", "time.end": 0.1,
                                          "rod.nodes": 11, "output.tissue": False}), out)
    for command, flag in ((["plot", str(out), "--section", "0.5"], "--section"),
                          (["render", str(out), "--color", "auxin", "--no-movie"],
                           "--color")):
        assert main(command) == 2
        (line,) = capsys.readouterr().err.splitlines()
        assert line.startswith(f"tropism: error: {flag}: ") and \
            "--set output.tissue=true" in line and "transport.model" not in line, line


@pytest.mark.parametrize("frames", [1, 2, 3, 4, 7])
def test_the_tissue_frames_end_at_the_runs_end(tmp_path, frames):
    """Every k-th output time from t = 0 ended short of the run's end (tissue_frames = 1:
    t = 0 only; 3 of 11 output times: the last at t = 0.8 of 1), and renders and plots,
    which default to the last frame, showed an earlier state as the last. The last output
    time now always has a frame, within output.tissue_frames."""
    from tropism import load_scenario, simulate
    from tropism._vtk import read_pvd

    out = tmp_path / "run"
    res = simulate(load_scenario("fig4-s2-C1", {
        "transport.model": "fem", "time.end": 0.5, "time.output_every": 0.05,
        "rod.nodes": 11, "output.tissue_frames": frames}), out)
    times = [e[0] for e in read_pvd(out / "tissue.pvd")]
    assert times[-1] == pytest.approx(res.t[-1], abs=1e-12)
    assert len(times) <= frames and (frames == 1 or times[0] == 0.0)
    if frames == 2:
        assert times[0] == 0.0 and len(times) == 2  # (the two ends)
