"""A run folder damaged after the run (a file truncated, deleted, replaced, one from
elsewhere): every command and API call that reads it refuses it in one line naming the
file (exit status 2, a ScenarioError), never a traceback, an exit of the interpreter or
pages of a library's log."""

import shutil

import pytest

from coupling import ScenarioError
from tropism import load_run, load_scenario, simulate
from tropism.cli import main


@pytest.fixture(scope="module")
def fem_folder(tmp_path_factory):
    """A small fem run with three tissue frames (``tissue.pvd``, ``tissue/*.vtu``)."""
    out = tmp_path_factory.mktemp("fem") / "run"
    simulate(load_scenario("fig5-Q1-C2.5", {"transport.model": "fem", "time.end": 0.2,
                                            "rod.nodes": 21}), out)
    assert len(list((out / "tissue").glob("tissue_*.vtu"))) == 3
    return out


def _copy(folder, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(folder, out)
    return out


# each damage of the tissue frames, and the file the message must name
TISSUE_DAMAGE = {
    # the first 2000 bytes of a frame: meshio printed and called sys.exit(1), VTK logged
    # ~40 lines and handed back an empty grid
    "truncated frame": ("tissue/tissue_00002.vtu",
                        lambda f: f.write_bytes(f.read_bytes()[:2000])),
    "deleted frame": ("tissue/tissue_00002.vtu", lambda f: f.unlink()),
    "garbage frame": ("tissue/tissue_00002.vtu", lambda f: f.write_bytes(b"\x00garbage")),
    "garbage tissue.pvd": ("tissue.pvd", lambda f: f.write_text("garbage")),
    "tissue.pvd without times": ("tissue.pvd", lambda f: f.write_text(
        f.read_text().replace('timestep="0.2"', ""))),
    # a readable .vtu that is not a tissue frame (a section mesh, no S, x1, x2)
    "a mesh from elsewhere": ("tissue/tissue_00002.vtu", lambda f: _foreign_vtu(f)),
}


def _foreign_vtu(path):
    import meshio
    import numpy as np

    meshio.write_points_cells(path, np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]),
                              [("triangle", np.array([[0, 1, 2]]))])


@pytest.mark.parametrize("command", [["plot", "--section", "0.5"],
                                     ["render", "--clip", "--no-movie", "--size", "64", "48"],
                                     ["render", "--sections", "2", "--no-movie", "--size",
                                      "64", "48"]])
@pytest.mark.parametrize("damage", list(TISSUE_DAMAGE))
def test_a_damaged_tissue_frame_is_one_line_naming_it(fem_folder, tmp_path, capfd, damage,
                                                      command):
    """Status 2 and exactly one line on stderr (captured at the file descriptors: VTK's
    and meshio's own prints included), naming the damaged file; nothing on stdout."""
    pytest.importorskip("pyvista")
    out = _copy(fem_folder, tmp_path)
    name, damage_it = TISSUE_DAMAGE[damage]
    damage_it(out / name)
    code = main([command[0], str(out), *command[1:]])
    got = capfd.readouterr()
    assert code == 2, (code, got.err)
    assert got.err.splitlines() == [got.err.strip()], got.err
    assert got.err.startswith(f"tropism: error: {out / name}: "), got.err
    assert got.out == ""


@pytest.mark.parametrize("damage", ["truncated frame", "deleted frame", "garbage tissue.pvd"])
def test_a_damaged_tissue_frame_is_a_scenario_error_in_python(fem_folder, tmp_path, capfd,
                                                              damage):
    """``fig_section`` raised SystemExit(1) (meshio's exit), ``render_still`` a KeyError
    after VTK's log: both now a ScenarioError naming the file, with nothing printed."""
    from tropism.plot import fig_section

    out = _copy(fem_folder, tmp_path)
    name, damage_it = TISSUE_DAMAGE[damage]
    damage_it(out / name)
    res = load_run(out)  # the rod files are whole: the run loads
    err = pytest.raises(ScenarioError, fig_section, res, S=0.5).value
    assert err.key == str(out / name)
    pytest.importorskip("pyvista")
    from tropism.render import render_still

    err = pytest.raises(ScenarioError, render_still, res, tmp_path / "x.png",
                        scalars="auxin", clip=True, size=(64, 48)).value
    assert err.key == str(out / name)
    assert not (tmp_path / "x.png").exists()
    assert capfd.readouterr() == ("", "")


def test_a_damaged_middle_frame_leaves_no_half_movie(fem_folder, tmp_path, capfd):
    """The still (the last frame) is written; the movie reaches the damaged frame and is
    refused, leaving no partial file under its name."""
    pytest.importorskip("pyvista")
    out = _copy(fem_folder, tmp_path)
    bad = out / "tissue" / "tissue_00001.vtu"
    bad.write_bytes(bad.read_bytes()[:2000])
    code = main(["render", str(out), "--clip", "--size", "64", "48", "-o",
                 str(tmp_path / "r")])
    err = capfd.readouterr().err
    assert code == 2 and err.startswith(f"tropism: error: {bad}: "), err
    assert sorted(p.name for p in (tmp_path / "r").iterdir()) == ["still.png"]


def test_tissue_frames_read_through_meshio_match_vtk_s_reader(fem_folder):
    """The render reads a tissue frame through meshio (the reader plot uses) and puts the
    wedges back in VTK's node order: the grid is VTK's own, cell for cell, bit for bit."""
    import numpy as np

    pv = pytest.importorskip("pyvista")
    from tropism._render_parts import _read_tissue_grid

    f = fem_folder / "tissue" / "tissue_00002.vtu"
    ours, vtk = _read_tissue_grid(f), pv.read(f)
    assert np.array_equal(ours.celltypes, vtk.celltypes)
    assert np.array_equal(ours.cell_connectivity, vtk.cell_connectivity)
    assert np.array_equal(ours.points, vtk.points) and ours.points.dtype == vtk.points.dtype
    assert sorted(ours.point_data.keys()) == sorted(vtk.point_data.keys())
    for k in vtk.point_data.keys():
        assert np.array_equal(ours[k], vtk[k]), k


# -- the per-time CSV files against rod.pvd -----------------------------------------------


@pytest.fixture(scope="module")
def loads_folder(tmp_path_factory):
    """A run with loads (pole-dance: mechanics.csv too), 11 output times."""
    out = tmp_path_factory.mktemp("loads") / "run"
    simulate(load_scenario("pole-dance", {"time.end": 0.2, "rod.nodes": 21}), out)
    return out


def _lines(path):
    return path.read_text().splitlines(keepends=True)


def _keep(path, n_rows: int, partial: str = "") -> None:
    """Keep the header and the first ``n_rows`` rows of a CSV (then ``partial``, a row
    cut mid-write, without its newline)."""
    path.write_text("".join(_lines(path)[: 1 + n_rows]) + partial)


def _keep_frames(out, k: int) -> None:
    """rod.pvd listing its first ``k`` frames only (as before the next was listed)."""
    import xml.etree.ElementTree as ET

    tree = ET.parse(out / "rod.pvd")
    coll = tree.getroot().find("Collection")
    for d in coll.findall("DataSet")[k:]:
        coll.remove(d)
    tree.write(out / "rod.pvd")


# the states a run killed at any moment leaves (RunWriter.output writes, per output time,
# the tip.csv row, the metrics.csv row, the frame, rod.pvd, the mechanics.csv row), with
# rod.pvd listing K = 6 frames: rows of tip.csv, metrics.csv and mechanics.csv, each with
# the start of a row cut mid-write (no newline) or ""
K = 6
KILLED = {
    "in the middle of the tip row": ((K, "0.6,0.01"), (K, ""), (K, "")),
    "after the tip row": ((K + 1, ""), (K, ""), (K, "")),
    "in the middle of the metrics row": ((K + 1, ""), (K, "0.6,1.0"), (K, "")),
    "after the metrics row or the frame, before rod.pvd": ((K + 1, ""), (K + 1, ""),
                                                           (K, "")),
    "after rod.pvd, before the mechanics row": ((K, ""), (K, ""), (K - 1, "")),
    "in the middle of the mechanics row": ((K, ""), (K, ""), (K - 1, "0.5,1e-1")),
}


@pytest.mark.parametrize("moment", list(KILLED))
def test_a_run_killed_at_any_moment_loads_its_finished_output_times(loads_folder, tmp_path,
                                                                    moment):
    """Each state the writer can leave loads with rod.pvd's K output times, their
    metrics those of the whole run's first K (the CSV's 12 digits, as written)."""
    out = _copy(loads_folder, tmp_path)
    whole = load_run(out)
    _keep_frames(out, K)
    for name, (rows, partial) in zip(("tip.csv", "metrics.csv", "mechanics.csv"),
                                     KILLED[moment], strict=True):
        _keep(out / name, rows, partial)
    res = load_run(out)
    assert len(res.t) == K and res.r.shape[0] == K
    for k, v in res.metrics.items():
        assert v.shape == (K,) and (v == whole.metrics[k][:K]).all(), k


# damage to a per-time CSV: (file, how, words of the message)
CSV_DAMAGE = {
    "metrics cut to 4 rows": ("metrics.csv", lambda f: _keep(f, 4), "has 4 rows for the 11"),
    "metrics header only": ("metrics.csv", lambda f: _keep(f, 0), "has 0 rows for the 11"),
    "metrics 2 rows too many": ("metrics.csv", lambda f: f.write_text(
        f.read_text() + "".join(_lines(f)[-2:])), "has 13 rows for the 11"),
    "metrics garbage row": ("metrics.csv", lambda f: f.write_text(
        f.read_text() + "a,b,c\n"), "line 13 is not 5 numbers"),
    "metrics row of words": ("metrics.csv", lambda f: f.write_text(
        "".join(_lines(f)[:3]) + "x,y,z,w,v\n" + "".join(_lines(f)[4:])),
        "line 4 is not 5 numbers"),
    "metrics without header": ("metrics.csv", lambda f: f.write_text(
        "".join(_lines(f)[1:])), "header"),
    "metrics of other times": ("metrics.csv", lambda f: f.write_text(
        f.read_text().replace("\n0.02,", "\n0.025,", 1)), "line 3 is at t = 0.025"),
    "tip cut to 5 rows": ("tip.csv", lambda f: _keep(f, 5), "has 5 rows for the 11"),
    "tip deleted": ("tip.csv", lambda f: f.unlink(), "No such file"),
    "mechanics cut to 9 rows": ("mechanics.csv", lambda f: _keep(f, 9),
                                "has 9 rows for the 11"),
    "mechanics 1 row too many": ("mechanics.csv", lambda f: f.write_text(
        f.read_text() + _lines(f)[-1]), "has 12 rows for the 11"),
}


@pytest.mark.parametrize("damage", list(CSV_DAMAGE))
def test_a_per_time_csv_that_does_not_match_rod_pvd_is_refused(loads_folder, tmp_path,
                                                                capsys, damage):
    """load_run refuses it naming the file (and, for a count, both counts); export and
    plot, which crashed on the arrays' lengths (status 3), are status 2 with that line."""
    out = _copy(loads_folder, tmp_path)
    name, damage_it, words = CSV_DAMAGE[damage]
    damage_it(out / name)
    err = pytest.raises(ScenarioError, load_run, out).value
    assert str(out / name) in str(err) and words in str(err), err
    for command in (["export", str(out), "--format", "csv"], ["plot", str(out)]):
        assert main(command) == 2
        lines = capsys.readouterr().err.splitlines()
        assert lines == [f"tropism: error: {err}"], lines


def _relist(out, old: str, new: str) -> None:
    """rod.pvd listing the frame ``new`` where it listed ``old``."""
    pvd = out / "rod.pvd"
    pvd.write_text(pvd.read_text().replace(f'"{old}"', f'"{new}"'))


def _nudge_tip(path) -> None:
    """tip.csv's row of t = 0.1 with its x moved by 1e-3 (a frame from another run)."""
    lines = _lines(path)
    cells = lines[6].split(",")
    cells[1] = repr(float(cells[1]) + 1e-3)
    lines[6] = ",".join(cells)
    path.write_text("".join(lines))


# damage to the rod frames: (how, the file the message names, words of the message)
ROD_DAMAGE = {
    # load_run took the frame of t = 0.08 for t = 0.1 (the row beside it: t = 0.1's tip)
    "a frame listed at another time": (
        lambda out: _relist(out, "rod/rod_00005.vtp", "rod/rod_00004.vtp"),
        "rod/rod_00004.vtp", "is the frame of t = 0.08 (its TimeValue) where rod.pvd lists "
                             "it at t = 0.1"),
    # Result.scenario said 31 nodes, its arrays held 21
    "scenario.toml of another node count": (
        lambda out: (out / "scenario.toml").write_text(
            (out / "scenario.toml").read_text().replace("nodes = 21", "nodes = 31")),
        "rod/rod_00000.vtp", "has 21 points where scenario.toml has rod.nodes = 31"),
    # a frame of the same size and times from another run: its tip is not tip.csv's
    "tip.csv not the frames' tips": (
        lambda out: _nudge_tip(out / "tip.csv"), "tip.csv",
        "line 7 (t = 0.1) is not the tip of the rod frame"),
    # "its run files cannot be read (ParseError: no element found ...)" named the folder
    "an empty frame": (lambda out: (out / "rod/rod_00005.vtp").write_bytes(b""),
                       "rod/rod_00005.vtp", "cannot be read as a rod frame"),
    "a frame without its curvatures": (
        lambda out: (out / "rod/rod_00005.vtp").write_text(
            (out / "rod/rod_00005.vtp").read_text().replace('Name="kappa"', 'Name="k"')),
        "rod/rod_00005.vtp", "has no point data 'kappa'"),
}


@pytest.mark.parametrize("damage", list(ROD_DAMAGE))
def test_a_rod_frame_that_is_not_this_runs_is_refused_naming_it(loads_folder, tmp_path,
                                                                capsys, damage):
    """load_run read any frame rod.pvd listed: one of another time or run loaded (export
    wrote the t = 0.08 tip beside the t = 0.1 metrics, exit 0), a damaged one named the
    folder only. Each frame must be this run's at its time: refused naming the file."""
    out = _copy(loads_folder, tmp_path)
    damage_it, name, words = ROD_DAMAGE[damage]
    damage_it(out)
    err = pytest.raises(ScenarioError, load_run, out).value
    assert str(out / name) in str(err) and words in str(err), err
    assert main(["export", str(out), "--format", "csv"]) == 2
    assert capsys.readouterr().err.splitlines() == [f"tropism: error: {err}"]
