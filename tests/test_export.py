"""Data out: Result.to_xarray / to_dataframe round-trip through netCDF, CSV and Parquet,
and `tropism export` writes what they hold; repr(Result) is one short line."""

import numpy as np
import pytest

from tropism import load_run, load_scenario, simulate
from tropism._scenario_io import tomllib

xr = pytest.importorskip("xarray")
pd = pytest.importorskip("pandas")


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    res = simulate(load_scenario("fig8a-nutation", {"time.end": 1.0, "rod.nodes": 41}), out)
    return out, res


def test_dataset_layout(run_folder):
    _, res = run_folder
    ds = res.to_xarray()
    m, n = len(res.t), res.S.size
    assert dict(ds.sizes) == {"t": m, "S": n, "xyz": 3}
    for k in ("r", "d1", "d2", "d3", "u", "uhat"):
        assert ds[k].dims == ("t", "S", "xyz")
    for k in ("s", "gamma", "kappa", "tau"):
        assert ds[k].dims == ("t", "S")
    for k in ("length", "alignment", "curvature", "torsion"):
        assert ds[k].dims == ("t",)
    # the frame's columns are the directors: R[..., :, j] is d_{j+1}
    assert np.array_equal(ds["d3"].values, res.R[..., 2])
    assert np.array_equal(ds["r"].sel(S=res.S[-1]).values, res.tip)
    assert ds.attrs["name"] == "fig8a-nutation"
    assert ds.attrs["version"]


def test_netcdf_round_trip(run_folder, tmp_path):
    """Values written and read back are equal (float64 throughout, no tolerance), and the
    scenario attribute reloads to the same Scenario."""
    _, res = run_folder
    ds = res.to_xarray()
    path = tmp_path / "run.nc"
    ds.to_netcdf(path)
    with xr.open_dataset(path) as back:
        back.load()
    for k in ds.data_vars:
        assert np.array_equal(back[k].values, ds[k].values), k
    assert np.array_equal(back["t"].values, res.t)
    assert list(back["xyz"].values) == ["x", "y", "z"]
    again = load_scenario(tomllib.loads(back.attrs["scenario"]))
    assert again == res.scenario


def test_loaded_run_exports_the_same(run_folder):
    """A run folder read back (load_run) gives the same dataset as the run in memory, up
    to the 12 significant digits of the CSV metrics (the VTK arrays are exact)."""
    out, res = run_folder
    a, b = res.to_xarray(), load_run(out).to_xarray()
    for k in ("r", "d3", "u", "kappa"):
        assert np.array_equal(a[k].values, b[k].values), k
    assert np.allclose(a["curvature"].values, b["curvature"].values, rtol=1e-11)
    assert a.attrs["scenario"] == b.attrs["scenario"]


def test_dataframe_is_the_tip_and_metrics_table(run_folder):
    out, res = run_folder
    df = res.to_dataframe()
    assert list(df.columns) == ["t", "x", "y", "z", "d3x", "d3y", "d3z", "length",
                                "alignment", "curvature", "torsion"]
    assert len(df) == len(res.t)
    tip = np.genfromtxt(out / "tip.csv", delimiter=",", names=True)
    # tip.csv holds 12 significant digits
    assert np.allclose(df["x"], tip["x"], rtol=1e-11, atol=1e-13)
    assert np.allclose(df["d3z"], tip["d3z"], rtol=1e-11, atol=1e-13)


def test_equilibrium_log_is_exported(tmp_path):
    """The equilibrium log is in the dataset on ``step``, the same from a run folder
    (tropism export) as in memory, to the 12 digits equilibrium.csv prints."""
    from tropism.cli import main

    res = simulate(load_scenario("fig7-G0.25-Cgrav1", {"time.end": 0.2, "rod.nodes": 21}),
                   tmp_path / "run")
    ds = res.to_xarray()
    assert ds["residual"].dims == ("step",)
    assert ds.sizes["step"] == res.equilibrium["t"].size
    assert main(["export", str(tmp_path / "run"), "--format", "netcdf",
                 "-o", str(tmp_path / "a.nc")]) == 0
    with xr.open_dataset(tmp_path / "a.nc") as back:
        back.load()
    for k in ("equilibrium_t", "residual", "iterations", "contact_S", "contact_force"):
        assert back[k].dims == ("step",), k
        assert np.allclose(back[k].values, ds[k].values, rtol=5e-12, atol=0.0,
                           equal_nan=True), k
    assert back.attrs["events"] == ds.attrs["events"]


def test_repr_is_short(run_folder):
    _, res = run_folder
    text = repr(res)
    assert len(text) < 200 and "\n" not in text
    m = len(res.t)
    assert text.startswith(f"Result('fig8a-nutation', {m} times in [0, 1], 41 nodes, closed-form")
    assert "tip at t=1:" in text
    assert "<table>" in res._repr_html_()
def test_export_command(run_folder, tmp_path):
    from tropism.cli import main

    out, res = run_folder
    assert main(["export", str(out), "--format", "netcdf", "-o", str(tmp_path / "a.nc")]) == 0
    with xr.open_dataset(tmp_path / "a.nc") as ds:
        assert np.array_equal(ds["r"].values, load_run(out).r)
    assert main(["export", str(out), "--format", "csv", "-o", str(tmp_path / "a.csv")]) == 0
    df = pd.read_csv(tmp_path / "a.csv")
    assert np.allclose(df["curvature"], res.metrics["curvature"], rtol=1e-11)
    pytest.importorskip("pyarrow")
    assert main(["export", str(out), "--format", "parquet"]) == 0
    back = pd.read_parquet(out / "fig8a-nutation.parquet")
    assert np.array_equal(back["t"].values, load_run(out).t)


@pytest.mark.parametrize("target", ["scenario.toml", "tip.csv", "rod.pvd",
                                    "rod/rod_00000.vtp"])
def test_an_export_does_not_write_over_the_run_itself(run_folder, target, capsys):
    """``export -o RUN/scenario.toml`` wrote the table over the run's own file and the
    folder no longer loaded; now it is refused naming --output, the file untouched."""
    from tropism.cli import main

    folder, _ = run_folder
    path = folder / target
    before = path.read_bytes()
    assert main(["export", str(folder), "--format", "csv", "-o", str(path)]) == 2
    assert "--output" in capsys.readouterr().err
    assert path.read_bytes() == before


def test_an_export_onto_a_fifo_is_refused_and_through_a_link_keeps_the_link(run_folder,
                                                                           tmp_path, capsys):
    """``export -o`` wrote a temporary file and renamed it onto the target whatever it
    was: a FIFO (or, as root, /dev/null) became a plain file, a link was replaced by one.
    Now what is not a regular file is refused naming --output and left as it was, and a
    link's file is written, the link kept (a link into the run's own files is refused)."""
    import os
    import stat

    from tropism.cli import main

    folder, _ = run_folder
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    assert main(["export", str(folder), "--format", "csv", "-o", str(fifo)]) == 2
    assert "not a regular file" in capsys.readouterr().err
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    link = tmp_path / "link.csv"
    link.symlink_to(tmp_path / "target.csv")
    assert main(["export", str(folder), "--format", "csv", "-o", str(link)]) == 0
    assert link.is_symlink() and (tmp_path / "target.csv").is_file()
    into_run = tmp_path / "into-run.csv"
    into_run.symlink_to(folder / "tip.csv")
    before = (folder / "tip.csv").read_bytes()
    assert main(["export", str(folder), "--format", "csv", "-o", str(into_run)]) == 2
    assert (folder / "tip.csv").read_bytes() == before


def test_a_failing_write_leaves_no_partial_file(run_folder, tmp_path, monkeypatch):
    """A full disk made netCDF4 raise "NetCDF: HDF error" (an internal error) after
    writing part of the file, which stayed under its name. Now the file is written
    beside it and renamed: the failure is one line naming --output, and no file is left."""
    from coupling import ScenarioError
    from tropism._export import export_result

    folder, res = run_folder

    def half_written(self, path, **kw):
        open(path, "wb").write(b"CDF\\x01 partial")
        raise RuntimeError("NetCDF: HDF error")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", half_written)
    target = tmp_path / "a.nc"
    with pytest.raises(ScenarioError) as info:
        export_result(res, "netcdf", target)
    assert info.value.key == "path" and "HDF error" in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_a_picture_or_movie_onto_a_fifo_is_refused_by_the_same_rule(tmp_path):
    """render_movie onto a FIFO replaced it with a plain GIF, render_still raised PIL's
    UnsupportedOperation: the pictures now pass the export's rule (tropism._options.
    output_target), links written through."""
    import os

    from coupling import ScenarioError
    from tropism._options import check_output_file

    fifo = tmp_path / "f.gif"
    os.mkfifo(fifo)
    for suffixes, what in (((".gif", ".mp4"), "a movie"), ((".png",), "a PNG")):
        target = fifo if ".gif" in suffixes else fifo.with_suffix(".png")
        if not target.exists():
            os.mkfifo(target)
        with pytest.raises(ScenarioError, match="not a regular file"):
            check_output_file("path", target, suffixes, what)
    link = tmp_path / "still.png"
    link.symlink_to(tmp_path / "real.png")
    assert check_output_file("path", link, (".png",), "a PNG") == tmp_path / "real.png"


def test_a_run_folder_reads_back_its_results_exactly(tmp_path):
    """The CSV files held 12 significant digits, so a folder read back (and exported)
    differed from its run's Result by up to 5e-12 relative (the metrics, the equilibrium
    log, the CSV export's tip). They hold each float's shortest exact text now: the
    metrics, the log and the times (rod.pvd's) read back bit for bit, and the CSV export
    is the run's table."""
    import pandas as pd

    from tropism import export_result

    sc = load_scenario("pole-dance", {"time.end": 3.0})  # (loads: an equilibrium log)
    run = simulate(sc, tmp_path / "run")
    back = load_run(tmp_path / "run")
    for k, v in run.metrics.items():
        assert np.array_equal(back.metrics[k], v), k
    for k, v in run.equilibrium.items():
        assert np.array_equal(back.equilibrium[k], v, equal_nan=True), k
    assert np.array_equal(back.t, run.t)  # (rod.pvd's times are exact too)
    table = pd.read_csv(export_result(back, "csv", tmp_path / "t.csv"))
    ref = run.to_dataframe()
    for col in ref.columns:
        assert np.array_equal(table[col].to_numpy(), ref[col].to_numpy()), col


def test_csv_numbers_are_exact_and_whole_numbers_plain():
    """The CSV text of a float reads back as the same float; a whole number has no
    ".0" (mechanics.csv's contact_count read "1" before and must go on reading as an
    integer)."""
    from tropism._vtk import exact_text as _exact

    for v in (0.1, 1 / 3, -2.5e-300, 1e16, 123456789.123456789, np.float64(7.0), -0.0,
              float("nan"), float("inf")):
        text = _exact(v)
        back = float(text)
        assert back == v or (np.isnan(v) and np.isnan(back)), (v, text)
        assert np.signbit(back) == np.signbit(v)
    assert [_exact(v) for v in (1.0, 3.0, 0.0, 0.1)] == ["1", "3", "0", "0.1"]
