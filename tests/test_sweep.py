"""Sweeps on Dask: the tidy table's schema, a failed point recorded, resume."""

import csv
import json

import pytest

from coupling import ScenarioError
from tropism import load_scenario
from tropism.sweep import load_sweep, run_sweep

pytest.importorskip("dask.distributed")

SWEEP = """
scenario = "fig8a-nutation"
[set]
"time.end" = 0.3
"rod.nodes" = 21
"output.vtk" = false
[[points]]
"stimulus.0.Q" = 1.0
[[points]]
"stimulus.0.Q" = 5.0
[[points]]
# the tip growth law with A_star = 10 drives gamma to zero at t = 0.1: a run-time failure
"growth.model" = "tip"
"growth.delta_C" = 1.0
"growth.Q" = 1.0
"growth.A_star" = 10.0
"""


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    f = d / "s.toml"
    f.write_text(SWEEP)
    sw = load_sweep(f, d / "out")
    table = run_sweep(sw, workers=2, progress=False)
    return sw, table


def _rows(table):
    with open(table) as fh:
        return list(csv.DictReader(fh))


def test_table_schema_and_failure(swept):
    sw, table = swept
    rows = _rows(table)
    cols = list(rows[0])
    assert cols[:2] == ["point", "status"]
    for k in ("stimulus.0.Q", "growth.model", "t", "x", "y", "z", "alignment", "torsion",
              "error"):
        assert k in cols
    done = [r for r in rows if r["status"] == "done"]
    assert {r["point"] for r in done} == {"p0000", "p0001"}
    # 0.3 / (2 pi / 200) output intervals, plus t = 0 and the end
    assert len([r for r in done if r["point"] == "p0000"]) == 11
    failed = [r for r in rows if r["status"] == "failed"]
    assert len(failed) == 1 and failed[0]["point"] == "p0002"
    assert "growth stretch" in failed[0]["error"]


def test_resume_runs_only_unfinished_points(swept, capsys, monkeypatch):
    """(With numba's cache taken as cold, the sweep says why the first points are slow:
    a first sweep printed nothing for minutes while every worker compiled.)"""
    import tropism.sweep

    sw, table = swept
    st0 = (sw.output / "points" / "p0000" / "status.json").stat().st_mtime_ns
    (sw.output / "points" / "p0001" / "status.json").unlink()
    monkeypatch.setattr(tropism.sweep, "cache_is_warm", lambda: False)
    run_sweep(sw, workers=1, progress=True)
    err = capsys.readouterr().err
    assert "1 already done, 2 to run" in err  # p0001 (removed) and p0002 (failed) rerun
    assert "numba's cache looks cold" in err
    assert (sw.output / "points" / "p0000" / "status.json").stat().st_mtime_ns == st0
    st1 = json.loads((sw.output / "points" / "p0001" / "status.json").read_text())
    assert st1["status"] == "done"


def test_bad_point_is_refused_up_front(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('scenario = "fig8a-nutation"\n[grid]\n"stimulus.0.U" = [1.0, 0.0]\n')
    with pytest.raises(ScenarioError, match=r"point 1 .*stimulus\.0\.U"):
        load_sweep(f)


@pytest.mark.parametrize("body, key", [
    ("points = []\n", "points"),  # ran the base scenario once, as if no points were given
    ('[set]\n"stimulus.0.C" = 1.0\n[grid]\n"stimulus.0.C" = [0.5, 2.0]\n',
     "set.stimulus.0.C"),  # the grid's values silently replaced the set's
    # the same, with the set's key unquoted (TOML's table rod): compared as applied
    ('[set]\nrod.nodes = 21\n[grid]\n"rod.nodes" = [11, 31]\n', "set.rod.nodes"),
    ('[set]\n"rod.base.d3" = [1.0, 0, 0]\n[grid]\n"rod.base.d3.2" = [0.0, 0.5]\n',
     "set.rod.base.d3"),  # the set's vector, one entry swept
])
def test_an_empty_or_contradictory_sweep_is_refused(tmp_path, body, key):
    f = tmp_path / "s.toml"
    f.write_text('scenario = "fig5-Q1-C2.5"\n' + body)
    with pytest.raises(ScenarioError) as info:
        load_sweep(f)
    assert info.value.key == key


# points of ~0.25 s of stepping each on a fast machine (0.07 s at dt = 0.002): the
# "running" case below is interrupted while they run, not after they have ended
LONG = """
scenario = "fig5-Q1-C2.5"
[set]
"time.dt" = 0.0005
"output.vtk" = false
[grid]
"stimulus.0.C" = [0.5, 1.0, 2.5, 3.0]
"""


@pytest.mark.parametrize("when,sig", [("starting", "SIGINT"), ("running", "SIGINT"),
                                      ("starting", "SIGTERM"), ("running", "SIGTERM")])
def test_ctrl_c_stops_the_sweep_with_one_line(tmp_path, when, sig, at_a_terminal):
    """Ctrl-C at the terminal (SIGINT to the whole process group) while the cluster
    starts or while points run: one line, exit status 130, no Dask log or traceback (the
    workers never see the signal; the cluster is closed with Dask's loggers silenced).
    SIGTERM to the group (a batch scheduler's time limit: the workers die of it) ends the
    sweep alike, with status 143."""
    import os
    import signal
    import subprocess
    import sys
    import time

    f = tmp_path / "long.toml"
    f.write_text(LONG)
    p = subprocess.Popen([sys.executable, "-m", "tropism.cli", "sweep", str(f), "-o",
                          str(tmp_path / "out"), "--workers", "2"], cwd=tmp_path,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                         start_new_session=True, preexec_fn=at_a_terminal)
    first = p.stderr.readline()  # "sweep: 4 points, ...": the cluster starts next
    assert first.startswith("sweep: 4 points"), first
    if when == "running":
        deadline = time.time() + 120
        while not list((tmp_path / "out" / "points").glob("p*/tip.csv")):
            assert time.time() < deadline and p.poll() is None
            time.sleep(0.05)
    os.killpg(p.pid, getattr(signal, sig))
    rest = p.stderr.read()
    assert p.wait(timeout=120) == {"SIGINT": 130, "SIGTERM": 143}[sig]
    # the sweep's own progress lines (its dashboard, finished points) may come first
    said = [ln for ln in rest.splitlines() if not ln.startswith(("sweep: ", "  ["))]
    what = {"SIGINT": "interrupted", "SIGTERM": "terminated by SIGTERM"}[sig]
    assert said == [f"tropism: {what} (the finished points are kept, and table.csv "
                    "lists them: run the sweep again for the rest)"], rest
    if when == "running":
        assert (tmp_path / "out" / "table.csv").is_file()


def test_a_point_is_marked_done_as_soon_as_it_finishes(tmp_path, monkeypatch):
    """An interrupt (here in the second point of a worker's chunk) keeps the points
    that finished before it: each one's status.json is written when it finishes, not
    when the chunk does (pole runs are not batched: they run one by one)."""
    from coupling import Simulation
    from tropism.sweep import _is_done, run_points

    run = Simulation.run
    calls = []

    def second_interrupted(self, *a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return run(self, *a, **k)

    monkeypatch.setattr(Simulation, "run", second_interrupted)
    pts = [({"time.end": 0.1, "stimulus.0.C": c}, str(tmp_path / f"p{i}"))
           for i, c in enumerate((0.5, 1.0))]
    with pytest.raises(KeyboardInterrupt):
        run_points("pole-dance", pts)
    assert _is_done(tmp_path / "p0", pts[0][0])
    assert not _is_done(tmp_path / "p1", pts[1][0])


def test_local_cluster_serves_a_dashboard_on_a_free_port():
    """With bokeh installed the sweep's LocalCluster has a dashboard, and its address is
    what the sweep prints when it starts."""
    pytest.importorskip("bokeh")
    from tropism.sweep import _client, dashboard_address

    client, cluster = _client(None, 1)
    try:
        link = dashboard_address(client)
        assert link is not None and link.startswith("http://") and ":8787/" not in link
    finally:
        client.close()
        cluster.close()


def test_points_run_as_a_batch_as_they_run_alone(tmp_path):
    """``run_points`` (a worker's chunk, batched through simulate_many) writes each
    point's folder and status as ``run_point`` does: the same tips to round-off, the
    same failure for the point whose stretch reaches zero."""
    import numpy as np

    from tropism.sweep import run_point, run_points

    f = tmp_path / "sweep.toml"
    f.write_text(SWEEP)
    sw = load_sweep(f)
    pts = [{**sw.common, **p} for p in sw.points]
    batch = run_points(sw.scenario, [(p, str(tmp_path / f"b{i}")) for i, p in enumerate(pts)])
    alone = [run_point(sw.scenario, p, str(tmp_path / f"a{i}")) for i, p in enumerate(pts)]
    assert [s["status"] for s in batch] == [s["status"] for s in alone]
    assert [s["error"] for s in batch] == [s["error"] for s in alone]
    for i, st in enumerate(alone):
        assert json.loads((tmp_path / f"b{i}" / "status.json").read_text())["status"] == \
            st["status"]
        if st["status"] == "done":
            a, b = (np.loadtxt(tmp_path / f"{k}{i}" / "tip.csv", delimiter=",", skiprows=1)
                    for k in "ab")
            assert np.allclose(a, b, rtol=0, atol=1e-12)


def test_a_changed_scenario_reruns_its_points(tmp_path, capsys):
    """A point counts as done only if it ran the resolved scenario it would run now: an
    edited scenario file (or another preset) reruns it and the table holds the new
    results (a rerun said "2 already done" and kept the old table, the resume compared
    the overrides alone). A status.json written before it held the digest falls back on
    the point's scenario.toml."""
    from tropism._scenario_io import preset_text
    from tropism.sweep import run_points

    text = preset_text("fig8a-nutation")
    scen = tmp_path / "my.toml"
    scen.write_text(text)
    f = tmp_path / "s.toml"
    f.write_text('scenario = "my.toml"\n[set]\n"time.end" = 0.3\n"rod.nodes" = 11\n'
                 '"output.vtk" = false\n[grid]\n"stimulus.0.Q" = [1.0, 5.0]\n')
    out = tmp_path / "out"
    sw = load_sweep(f, out)
    folders = [out / "points" / f"p{i:04d}" for i in range(2)]
    run_points(sw.scenario, [({**sw.common, **p}, str(d))
                             for p, d in zip(sw.points, folders, strict=True)])
    before = [r["x"] for r in _rows(run_sweep(sw, progress=True))]
    assert "2 points, 2 already done, 0 to run\n" in capsys.readouterr().err
    old = json.loads((folders[0] / "status.json").read_text())
    old.pop("scenario_sha256", None)  # as written before the status held it
    (folders[0] / "status.json").write_text(json.dumps(old))
    run_sweep(load_sweep(f, out), progress=True)
    assert "2 already done, 0 to run\n" in capsys.readouterr().err

    scen.write_text(text.replace("C = 2.0", "C = 3.0"))
    sw = load_sweep(f, out)
    after = [r["x"] for r in _rows(run_sweep(sw, workers=1, progress=True))]
    assert ("2 points, 0 already done, 2 to run (2 points changed since the last run)"
            in capsys.readouterr().err)
    assert len(after) == len(before) and after[-1] != before[-1]
    for d in folders:
        assert 'C = 3.0' in (d / "scenario.toml").read_text()
    run_sweep(load_sweep(f, out), progress=True)
    assert "2 already done, 0 to run\n" in capsys.readouterr().err
    # another scenario by name: a preset in place of the file
    f.write_text(f.read_text().replace('"my.toml"', '"fig8a-nutation"'))
    sw = load_sweep(f, out)
    assert not any(_is_done_now(sw, i) for i in range(2))


def test_a_meshed_sections_digest_covers_the_mesh_file(tmp_path):
    """A meshed section is part of the scenario a point ran: the digest hashes the mesh
    file's bytes, so a mesh rewritten under the same name (the resolved TOML unchanged)
    no longer counts as done; the same file keeps the same digest."""
    import meshio
    import numpy as np

    from tropism.sweep import scenario_digest

    mesh = tmp_path / "sec.vtu"

    def write(scale):
        meshio.write_points_cells(mesh, scale * np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]),
                                  [("triangle", np.array([[0, 1, 2]]))])

    write(0.02)
    over = {"transport.model": "fem", "rod.section.shape": "mesh",
            "rod.section.mesh": str(mesh)}
    first = scenario_digest(load_scenario("fig5-Q1-C2.5", over))
    assert scenario_digest(load_scenario("fig5-Q1-C2.5", over)) == first
    write(0.03)
    again = load_scenario("fig5-Q1-C2.5", over)
    assert scenario_digest(again) != first
    assert scenario_digest(again) != scenario_digest(load_scenario("fig5-Q1-C2.5"))


def test_an_unquoted_grid_key_sweeps_that_key(tmp_path):
    """TOML reads stimulus.0.C = [...] unquoted as the table stimulus: [grid] said
    "grid.stimulus: must be a non-empty list of values" ([set] took it); now its leaves
    are the swept keys, as the quoted key's."""
    f = tmp_path / "s.toml"
    f.write_text('scenario = "fig8a-nutation"\n[grid]\nstimulus.0.C = [1.0, 2.0]\n'
                 'rod.nodes = [11]\n')
    quoted = tmp_path / "q.toml"
    quoted.write_text('scenario = "fig8a-nutation"\n[grid]\n"stimulus.0.C" = [1.0, 2.0]\n'
                      '"rod.nodes" = [11]\n')
    assert load_sweep(f).points == load_sweep(quoted).points == (
        {"stimulus.0.C": 1.0, "rod.nodes": 11}, {"stimulus.0.C": 2.0, "rod.nodes": 11})


@pytest.mark.parametrize("body, key", [
    ('[grid]\n"stimulus.0.C" = [1.0, 2.0, 1]\n', "grid"),
    ('[[points]]\n"rod.nodes" = 11\n[[points]]\n"rod.nodes" = 21\n[[points]]\n'
     'rod.nodes = 11\n', "points"),
])
def test_a_point_given_twice_is_refused(tmp_path, body, key):
    """The same scenario twice (a grid value repeated, as 1 and 1.0 too; a point listed
    twice) ran twice into two folders, silently."""
    f = tmp_path / "s.toml"
    f.write_text('scenario = "fig8a-nutation"\n' + body)
    err = pytest.raises(ScenarioError, load_sweep, f).value
    assert err.key == key and "points 0 (" in err.detail and "and 2 (" in err.detail, err
    assert "the same scenario" in err.detail


@pytest.mark.parametrize("body, key", [
    ('[grid]\n"rod.initial_curvature.1" = [0.5]\n"rod.initial_curvature" = [[0.0, 0.1]]\n',
     "grid.rod.initial_curvature.1"),
    ('[[points]]\n"rod.initial_curvature" = [0.0, 0.1]\n"rod.initial_curvature.1" = 0.5\n',
     "points.0.rod.initial_curvature.1"),
])
def test_a_key_and_one_inside_it_in_a_point_are_refused(tmp_path, body, key):
    """A vector and its component in one point: whichever came later replaced the other,
    and table.csv showed the value the point did not run (as [set] against [grid] was
    refused already)."""
    f = tmp_path / "s.toml"
    f.write_text('scenario = "fig4-s2-C1"\n' + body)
    err = pytest.raises(ScenarioError, load_sweep, f).value
    assert err.key == key and "lies inside rod.initial_curvature" in err.detail, err
    f.write_text('scenario = "fig4-s2-C1"\n[grid]\n"rod.initial_curvature.0" = [0.1]\n'
                 '"rod.initial_curvature.1" = [0.5]\n')  # (entries one by one: fine)
    assert load_sweep(f).points == ({"rod.initial_curvature.0": 0.1,
                                     "rod.initial_curvature.1": 0.5},)


def test_a_grid_key_given_quoted_and_unquoted_is_refused(tmp_path):
    """rod.nodes = [21, 41] and "rod.nodes" = [61] in one [grid] kept the last: the 21 and
    41 points were dropped without a word."""
    f = tmp_path / "s.toml"
    f.write_text('scenario = "fig8a-nutation"\n[grid]\nrod.nodes = [21, 41]\n'
                 '"rod.nodes" = [61]\n')
    err = pytest.raises(ScenarioError, load_sweep, f).value
    assert err.key == "grid.rod.nodes" and "given twice" in err.detail, err


def test_a_sweep_made_by_hand_with_a_point_twice_is_refused_before_writing(tmp_path):
    """run_sweep recomputes the digests of a sweep made or changed by hand: a point given
    twice there ran twice too."""
    import dataclasses

    f = tmp_path / "s.toml"
    f.write_text('scenario = "fig8a-nutation"\n[[points]]\n"rod.nodes" = 11\n')
    sw = load_sweep(f, tmp_path / "out")
    twice = dataclasses.replace(sw, points=sw.points * 2)
    err = pytest.raises(ScenarioError, run_sweep, twice).value
    assert "points 0 (rod.nodes=11) and 1 (rod.nodes=11)" in err.detail, err
    assert not (tmp_path / "out").exists()


def test_a_sweep_key_written_after_set_is_named_as_such(tmp_path):
    """TOML puts a key written after [set] into it: points = [...] there was refused as
    "point 0 (base): points: unknown key", a scenario key."""
    f = tmp_path / "s.toml"
    f.write_text('scenario = "fig8a-nutation"\n[set]\n"rod.nodes" = 11\n'
                 'points = [{"time.end" = 0.1}]\n')
    err = pytest.raises(ScenarioError, load_sweep, f).value
    assert err.key == "set.points" and "write points above it" in err.detail, err
    # the sweep's output (a folder's name; a scenario's output is a table)
    f.write_text('scenario = "fig8a-nutation"\n[set]\n"rod.nodes" = 11\noutput = "runs/x"\n')
    err = pytest.raises(ScenarioError, load_sweep, f).value
    assert err.key == "set.output" and "write output above it" in err.detail, err
    f.write_text('scenario = "fig8a-nutation"\n[set]\noutput.vtk = false\n')
    assert load_sweep(f).common == {"output": {"vtk": False}}  # (the scenario's table)


def test_set_and_swept_keys_in_one_table_are_not_a_clash(tmp_path):
    """[set] rod.length (unquoted: the table rod) and a point's rod.nodes set different
    keys: accepted (they were refused as "set.rod is also swept")."""
    f = tmp_path / "s.toml"
    f.write_text('scenario = "fig8a-nutation"\n[set]\nrod.length = 2.0\n'
                 '[[points]]\n"rod.nodes" = 11\n')
    sw = load_sweep(f)
    assert load_scenario(sw.scenario, {**sw.common, **sw.points[0]}).rod.length == 2.0


def test_a_sweep_changed_by_hand_does_not_carry_its_digests(tmp_path):
    """load_sweep's digests of the points were trusted by run_sweep whenever their count
    matched, so dataclasses.replace(sweep, scenario=...) resumed the old points."""
    import dataclasses

    f = tmp_path / "s.toml"
    f.write_text('scenario = "fig8a-nutation"\n[set]\n"time.end" = 0.1\n"rod.nodes" = 11\n'
                 '"output.vtk" = false\n')
    sw = load_sweep(f, tmp_path / "out")
    assert len(sw.digests) == 1
    assert dataclasses.replace(sw, scenario="fig8b-nutation-Q1").digests == ()


def _is_done_now(sw, i):
    from tropism.sweep import _is_done

    return _is_done(sw.output / "points" / f"p{i:04d}", {**sw.common, **sw.points[i]},
                    sw.digests[i])


def test_a_sweep_and_the_api_work_inside_a_run_folder(tmp_path):
    """A run folder holds rod/ and tissue/ (its frames). Under the editable install the
    README prescribes, a working folder on sys.path made them namespace packages hiding
    the real ones: load_run('.') there raised "cannot import name 'Corner' from 'rod'",
    and a sweep started there hung for ever while its workers failed to read their
    tasks (coupling._siblings pins the names)."""
    import subprocess
    import sys

    from tropism import simulate

    run = tmp_path / "run"
    simulate(load_scenario("fig5-Q1-C2.5", {"time.end": 0.1, "transport.model": "fem",
                                            "transport.D": 1e-3}), run)
    assert (run / "rod").is_dir() and (run / "tissue").is_dir()
    code = ("import tropism, rod, tissue; r = tropism.load_run('.'); "
            "print(len(r.t), rod.__file__ is not None, tissue.__file__ is not None)")
    p = subprocess.run([sys.executable, "-c", code], cwd=run, capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.split() == ["2", "True", "True"], p.stderr
    (run / "s.toml").write_text('scenario = "fig5-Q1-C2.5"\noutput = "swept"\n[set]\n'
                                '"time.end" = 0.05\n[grid]\n"stimulus.0.C" = [1.0, 2.0]\n')
    p = subprocess.run([sys.executable, "-m", "tropism.cli", "sweep", "s.toml", "--workers",
                        "1"], cwd=run, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr and (run / "swept" / "table.csv").is_file()


def test_workers_that_cannot_import_the_project_are_one_error():
    """A worker that cannot import what the tasks need (another environment behind a
    scheduler) failed to read each task and the sweep waited for ever: the workers'
    import is checked first, and refused in one line naming the option."""
    from dask.distributed import Client, LocalCluster

    from tropism._dask import _check_workers_import

    # a worker process: the check's exec goes to it pickled, as to a remote one
    cluster = LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=None)
    client = Client(cluster)
    try:
        _check_workers_import(client, cluster, "tropism.sweep", "workers", ScenarioError)
        err = pytest.raises(ScenarioError, _check_workers_import, client, cluster,
                            "no_such_module_of_tropism", "scheduler", ScenarioError).value
        assert err.key == "scheduler" and "cannot import no_such_module_of_tropism" in str(err)
    finally:
        client.close()
        cluster.close()
