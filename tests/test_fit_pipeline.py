"""``tropism fit`` end to end on synthetic data: the model with known parameters plus
Gaussian noise, written to CSV with a fit file, fitted through the command line or
``tropism.fit``; the parameters come back within their standard errors, the outputs
have the contract's shape, ``fitted.toml`` reproduces the fitted curve, a degenerate pair
is flagged, and each observable (tip angle, tip, shape) and data layout (replicates,
sigma, series, relative, time scale, off-grid times) goes through.
"""

from __future__ import annotations

import csv
import json
import math
import re

import numpy as np
import pytest

import tropism
from rod import nearest_on_polyline
from tropism._fit._observables import TimePlan, curve_at, plan_times
from tropism.cli import main

from .synthetic_fit import angle_data, run_angle, shoot, write_csv, write_fit

# Recovery: an estimate within this many standard errors of the truth (a Gaussian
# estimator misses by more with probability 0.3% per parameter).
N_SE = 3.0
# Two runs of the same scenario (the fit's and 'tropism run fitted.toml') differ by
# round-off only: the TOML floats are written in full (repr) precision.
RERUN_ATOL = 1e-9
NOISE = 0.5  # degrees

CONTRACT_KEYS = {"params", "r2", "rmse", "n", "dof", "aic", "bic", "nfev", "converged",
                 "correlation"}


def _read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_recovery_through_the_cli(tmp_path, rng):
    """C, xi and the latency of gravitropism come back within 3 SE from 21 times x 2
    replicates of the tip angle (noise 0.5 deg); fit.json has the contract's keys;
    residuals.csv has one row per datum; 'tropism run fitted.toml' repeats the model
    column; fit.png is drawn."""
    table = shoot()
    truth = {"stimulus.0.C": 1.2, "growth.autotropism": 0.6, "stimulus.0.latency": 0.3}
    t, y = angle_data(rng, table, truth, NOISE, replicates=2)
    write_csv(tmp_path / "data.csv", {"t": t, "value": y})
    fit_file = write_fit(tmp_path, table, [
        {"key": "stimulus.0.C", "bounds": [0.1, 5.0], "log": True},
        {"key": "growth.autotropism", "bounds": [0.0, 3.0]},
        {"key": "stimulus.0.latency", "bounds": [0.0, 1.0], "start": 0.5},
    ], options={"starts": 2})
    out = tmp_path / "out"
    assert main(["fit", str(fit_file), "-o", str(out), "-q"]) == 0
    d = json.loads((out / "fit.json").read_text())
    assert CONTRACT_KEYS <= set(d) and d["converged"]
    assert d["n"] == t.size and d["dof"] == t.size - 3
    for key, value in truth.items():
        p = d["params"][key]
        assert p["identifiable"], p
        assert abs(p["value"] - value) < N_SE * p["stderr"], (key, p["value"], p["stderr"])
        assert p["ci95"][0] < p["value"] < p["ci95"][1]
    # the residual scale estimates the noise: relative SE of s is 1/sqrt(2 dof) ~ 0.11
    assert abs(math.sqrt(d["ssr"] / d["dof"]) / NOISE - 1) < 3 / math.sqrt(2 * d["dof"])
    rows = _read_csv(out / "residuals.csv")
    assert list(rows[0]) == ["series", "t", "data", "model", "residual"]
    assert len(rows) == t.size
    model = np.array([float(r["model"]) for r in rows])
    resid = np.array([float(r["residual"]) for r in rows])
    assert np.allclose(resid, np.array([float(r["data"]) for r in rows]) - model,
                       rtol=0, atol=1e-12)
    assert (out / "fit.png").stat().st_size > 0
    # the fitted scenario, run as any scenario, gives the model column
    assert main(["run", str(out / "fitted.toml"), "-o", str(tmp_path / "rerun"), "-q"]) == 0
    tip = np.loadtxt(tmp_path / "rerun" / "tip.csv", delimiter=",", skiprows=1)
    d3 = tip[:, 4:7]
    angle = np.degrees(np.unwrap(np.arctan2(d3[:, 2], d3[:, 0])))
    tt = np.array([float(r["t"]) for r in rows])
    at = angle[np.rint(tt / 0.2).astype(int)]
    assert np.abs(at - model).max() < RERUN_ATOL


def test_length_and_C_are_flagged_non_identifiable(tmp_path, rng):
    """Only C L enters the tip angle (S = L sigma scales every law), so fitting both
    rod.length and C leaves an exact null direction of the Jacobian: both flagged, with
    the Jacobian's rank as the reason, while xi stays identified."""
    table = shoot()
    t, y = angle_data(rng, table, {"stimulus.0.C": 1.0}, NOISE)
    write_csv(tmp_path / "data.csv", {"t": t, "value": y})
    fit_file = write_fit(tmp_path, table, [
        {"key": "stimulus.0.C", "bounds": [0.1, 10.0], "log": True},
        {"key": "rod.length", "bounds": [0.2, 5.0], "log": True, "start": 0.8},
        {"key": "growth.autotropism", "bounds": [0.0, 3.0]},
    ], options={"profile": False})
    res = tropism.fit(fit_file)
    s = res.stats
    assert s.rank == 2
    for key in ("stimulus.0.C", "rod.length"):
        pe = s.params[key]
        assert not pe.identifiable and "rank 2 < 3" in pe.reason, pe.reason
        assert math.isinf(pe.stderr)
    assert s.params["growth.autotropism"].identifiable
    # the identified combination is C L = 1
    assert abs(s.values()["stimulus.0.C"] * s.values()["rod.length"] - 1.0) < 0.05
    assert "not identifiable" in res.summary()


def test_series_are_fitted_separately_on_dask(tmp_path, rng):
    """Three series with different C, fitted on two Dask workers: each within 3 SE of
    its own truth; series.csv has a row per series, fitted/LABEL.toml one file each, and
    fit.json the two-stage summary (mean of the estimates) and every series' block."""
    table = shoot(**{"rod.nodes": 11, "time.dt": 0.4, "time.output_every": 0.4})
    truths = {"a": 0.6, "b/1": 1.0, "c": 1.6}
    cols = {"series": [], "t": [], "value": []}
    for label, C in truths.items():
        t, y = angle_data(rng, table, {"stimulus.0.C": C}, NOISE)
        cols["series"] += [label] * t.size
        cols["t"] += list(t)
        cols["value"] += list(y)
    write_csv(tmp_path / "data.csv", cols)
    fit_file = write_fit(tmp_path, table, [
        {"key": "stimulus.0.C", "bounds": [0.1, 5.0]}], options={"profile": False})
    out = tmp_path / "out"
    assert main(["fit", str(fit_file), "-o", str(out), "--workers", "2", "-q"]) == 0
    d = json.loads((out / "fit.json").read_text())
    assert set(d["series"]) == set(truths)
    for label, C in truths.items():
        p = d["series"][label]["params"]["stimulus.0.C"]
        assert abs(p["value"] - C) < N_SE * p["stderr"]
    est = [d["series"][lb]["params"]["stimulus.0.C"]["value"] for lb in truths]
    assert d["params"]["stimulus.0.C"]["value"] == pytest.approx(np.mean(est), rel=1e-12)
    assert d["params"]["stimulus.0.C"]["n_series"] == 3
    rows = _read_csv(out / "series.csv")
    assert [r["series"] for r in rows] == list(truths)
    assert {"stimulus.0.C", "stimulus.0.C_stderr", "r2", "rmse", "converged"} <= set(rows[0])
    assert sorted(p.name for p in (out / "fitted").iterdir()) == ["a.toml", "b_1.toml",
                                                                  "c.toml"]
    assert (out / "params.png").is_file() and (out / "fit.png").is_file()


def test_tip_positions_with_sigma_and_relative(tmp_path, rng):
    """kind = "tip": x, y, z of the tip with a known sigma per row, compared as changes
    from the first time (relative; the data offset by (5, 0, -2)): C within 3 SE, and
    with sigma the reduced chi-square (chi2/dof, dof = 3 x 21 - 1) within 3 of its SDs
    sqrt(2/dof) of 1. The first time's rows are the reference every datum is measured
    from, so their noise would be shared by all (a bias the fit cannot see): they are
    exact here."""
    table = shoot()
    res = tropism.simulate(tropism.load_scenario(table, {"stimulus.0.C": 0.8}))
    sigma = 0.004
    noise = rng.normal(0.0, sigma, res.tip.shape)
    noise[0] = 0.0
    tip = res.tip + noise + np.array([5.0, 0.0, -2.0])
    write_csv(tmp_path / "data.csv", {"t": res.t, "x": tip[:, 0], "y": tip[:, 1],
                                      "z": tip[:, 2], "sigma": np.full(res.t.size, sigma)})
    fit_file = write_fit(tmp_path, table, [{"key": "stimulus.0.C", "bounds": [0.1, 5.0]}],
                         observable={"kind": "tip", "relative": True},
                         options={"profile": False})
    s = tropism.fit(fit_file).stats
    assert abs(s.values()["stimulus.0.C"] - 0.8) < N_SE * s.params["stimulus.0.C"].stderr
    assert s.n == 3 * res.t.size
    assert abs(s.reduced_chi2 - 1.0) < 3 * math.sqrt(2 / s.dof)
    # the intervals leave out the reference's shared noise: the fit says so, and so does
    # its trust line (which said "use ci95")
    from tropism._fit._report import trust_text

    assert any(w.startswith("relative = true:") for w in s.warnings)
    assert "relative = true" in trust_text(s)


def test_shape_points_by_distance_to_the_centreline(tmp_path, rng):
    """kind = "shape": 12 points digitised (noise 0.005 in x and z) along the centreline
    at t = 1, 2, 4, each compared by its distance to the model's polyline: C and xi
    within 3 SE; the model column of residuals.csv is the distance."""
    table = shoot()
    truth = {"stimulus.0.C": 1.1, "growth.autotropism": 0.4}
    res = tropism.simulate(tropism.load_scenario(table, truth))
    cols = {"t": [], "x": [], "y": [], "z": []}
    for t in (1.0, 2.0, 4.0):
        r = res.r[int(round(t / 0.2))]
        s = np.sort(rng.uniform(0.05, 1.0, 12)) * (r.shape[0] - 1)
        k = np.minimum(s.astype(int), r.shape[0] - 2)
        pts = r[k] + (s - k)[:, None] * (r[k + 1] - r[k])
        pts[:, [0, 2]] += rng.normal(0.0, 0.005, (12, 2))
        cols["t"] += [t] * 12
        for j, c in enumerate("xyz"):
            cols[c] += list(pts[:, j])
    write_csv(tmp_path / "data.csv", cols)
    fit_file = write_fit(tmp_path, table, [
        {"key": "stimulus.0.C", "bounds": [0.1, 5.0]},
        {"key": "growth.autotropism", "bounds": [0.0, 3.0]}],
        observable={"kind": "shape"}, options={"profile": False})
    out = tmp_path / "out"
    fr = tropism.fit(fit_file, out)
    s = fr.stats
    for k, v in truth.items():
        assert abs(s.values()[k] - v) < N_SE * s.params[k].stderr, (k, s.values()[k])
    assert s.r2 > 0.99
    rows = _read_csv(out / "residuals.csv")
    assert list(rows[0]) == ["series", "t", "data", "model", "residual", "component", "x",
                             "y", "z"]
    fitted = tropism.simulate(fr.scenario)
    for row in rows[:3]:
        p = np.array([[float(row[c]) for c in "xyz"]])
        i = int(np.argmin(np.abs(fitted.t - float(row["t"]))))
        assert float(row["model"]) == pytest.approx(nearest_on_polyline(fitted.r[i], p)[1][0],
                                                    abs=1e-12)


def test_time_scale_and_off_grid_times(tmp_path, rng):
    """Data in minutes (time_scale = 60) at irregular times: the observable is
    interpolated between output times, and C still comes back within 3 SE."""
    table = shoot(**{"time.dt": 0.05})
    t_model = np.sort(rng.uniform(0.05, 4.0, 30))
    res = tropism.simulate(tropism.load_scenario(table, {"stimulus.0.C": 1.3,
                                                         "time.output_every": 0.05}))
    from tropism._fit._observables import tip_angle

    a = np.interp(t_model, res.t, tip_angle(res, [1, 0, 0], [0, 0, 1]))
    write_csv(tmp_path / "data.csv", {"t": 60 * t_model,
                                      "value": a + rng.normal(0, NOISE, a.size)})
    fit_file = write_fit(tmp_path, table, [{"key": "stimulus.0.C", "bounds": [0.1, 5.0]}],
                         observable={"time_scale": 60.0}, options={"profile": False})
    fr = tropism.fit(fit_file)
    s = fr.stats
    assert abs(s.values()["stimulus.0.C"] - 1.3) < N_SE * s.params["stimulus.0.C"].stderr
    assert "interpolated" in fr.to_json()["time_grid"]
    assert fr.scenario.time.output_interval == pytest.approx(0.05, rel=0.02)


def test_plan_times_lands_on_a_rounded_grid():
    """Times written with 6 decimals (0.033333 for 1/30, as the Moore data) are on the
    grid h = end/K, K = 240: grid mode, no interpolation, every index exact."""
    t = np.round(np.arange(241) / 30.0, 6)
    plan = plan_times(t, 1.0, 1 / 30, 1 / 30)
    assert plan.mode == "grid" and plan.end == 8.0
    assert plan.output_every == 8.0 / 240
    assert np.array_equal(plan.index, np.arange(241))


def test_plan_times_caps_the_output_times_as_documented():
    """A span of 10000 smallest gaps (a grid past MAX_OUTPUTS = 5000): interpolated from
    output times every end / 5000, coarser than min(dt, output_every) = 1e-4; the docs'
    "Model times" (docs/fitting.md) state the cap (they did not)."""
    from pathlib import Path

    from tropism._fit._observables import MAX_OUTPUTS

    plan = plan_times(np.array([0.0, 1e-3, 10.0]), 1.0, 1e-4, 1e-4)
    assert plan.mode == "interpolate"
    assert plan.output_every == pytest.approx(10.0 / MAX_OUTPUTS, rel=1e-12)
    doc = " ".join((Path(__file__).parents[1] / "docs" / "fitting.md").read_text().split())
    assert f"at most {MAX_OUTPUTS} output times (`MAX_OUTPUTS`" in doc
    assert f"at least `time.end / {MAX_OUTPUTS}`" in doc


def test_cubic_spline_in_time_is_fourth_order():
    """curve_at in interpolate mode: the largest error of the cubic spline of sin(3t)
    between outputs every h (over 4001 points, so the largest is seen) falls as h^4:
    fitted slope within 0.2 of 4 over h = 0.025 ... 0.003125 (coarser, the not-a-knot
    ends are not yet asymptotic: slope 4.6 from h = 0.1)."""
    tau = np.linspace(0.013, 3.9, 4001)
    errs = []
    hs = np.array([0.025, 0.0125, 0.00625, 0.003125])
    for h in hs:
        t = np.arange(0.0, 4.0 + h / 2, h)
        plan = TimePlan(end=4.0, output_every=h, mode="interpolate", tau=tau, index=None)
        errs.append(np.abs(curve_at(plan, t, np.sin(3 * t)) - np.sin(3 * tau)).max())
    rate = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert abs(rate - 4.0) < 0.2, rate


def test_the_example_template_fits(tmp_path, rng, capsys):
    """'tropism fit --example' prints a fit file that, next to its data file, fits
    (starts and profiles cut down for time): C and xi of the cucumber within 3 SE."""
    from tropism._scenario_io import tomllib

    assert main_exit(["fit", "--example"]) == 0
    text = capsys.readouterr().out
    table = tomllib.loads(text)
    table["options"] = {"starts": 1, "profile": False, "band": False}
    truth = {"stimulus.0.C": 0.04, "growth.autotropism": 0.15}
    sc = tropism.load_scenario(table["scenario"], {**table["set"], **truth,
                                                   "time.output_every": 1.0})
    res = tropism.simulate(sc)
    from tropism._fit._observables import tip_angle

    a = tip_angle(res, table["observable"]["zero"], table["observable"]["towards"])
    write_csv(tmp_path / "angles.csv", {"t": res.t, "value": a + rng.normal(0, 1.0, a.size)})
    s = tropism.fit(table, base=tmp_path).stats
    for k, v in truth.items():
        assert abs(s.values()[k] - v) < N_SE * s.params[k].stderr


def main_exit(argv) -> int:
    """main(argv), with an argparse exit turned into its status."""
    try:
        return main(argv)
    except SystemExit as e:
        return int(e.code or 0)


def test_progress_bar_counts_model_runs(tmp_path, rng, capsys):
    """progress=True draws one bar over model runs (tqdm on stderr) that ends at the
    fit's count of runs (the engine's; the curve drawn afterwards is not counted)."""
    table = shoot(**{"rod.nodes": 11})
    t, y = angle_data(rng, table, {"stimulus.0.C": 1.0}, NOISE)
    write_csv(tmp_path / "data.csv", {"t": t, "value": y})
    fit_file = write_fit(tmp_path, table, [{"key": "stimulus.0.C", "bounds": [0.1, 5.0]}],
                         options={"profile": False})
    fr = tropism.fit(fit_file, progress=True)
    err = capsys.readouterr().err
    counts = re.findall(r"(\d+)run \[", err)
    assert counts and int(counts[-1]) == fr.stats.nfev_total, err[-300:]


def test_model_at_the_truth_is_the_run(tmp_path):
    """The prediction function at given values is the scenario run with them (no
    hidden state between calls): two calls agree, and agree with a direct run."""
    from tropism._fit._model import prepare
    from tropism._fit._spec import load_fit

    table = shoot()
    t, a = run_angle(table, {"stimulus.0.C": 0.7})
    write_csv(tmp_path / "data.csv", {"t": t, "value": a})
    spec = load_fit(write_fit(tmp_path, table, [{"key": "stimulus.0.C",
                                                 "bounds": [0.1, 5.0]}]))
    model, y, *_ = prepare(spec, spec.series[""])
    assert np.array_equal(model([0.7]), model([0.7]))
    assert np.abs(model([0.7]) - a).max() < 1e-12


@pytest.mark.filterwarnings("ignore:Port .* is already in use")
def test_starts_and_profiles_on_a_dask_scheduler_match_the_serial_fit(tmp_path, rng):
    """A single series with 2 starts and profiles, sent to a running Dask scheduler
    (--scheduler ADDR): the starts and the 2p profile sides run there, and the estimate,
    standard error and interval equal the serial fit's (the same deterministic tasks)."""
    from dask.distributed import LocalCluster

    table = shoot(**{"rod.nodes": 11, "time.dt": 0.4, "time.output_every": 0.4})
    t, y = angle_data(rng, table, {"stimulus.0.C": 1.0}, NOISE)
    write_csv(tmp_path / "data.csv", {"t": t, "value": y})
    fit_file = write_fit(tmp_path, table, [{"key": "stimulus.0.C", "bounds": [0.1, 5.0]}],
                         options={"starts": 2, "band": False})
    serial = tropism.fit(fit_file).stats.params["stimulus.0.C"]
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        out = tmp_path / "out"
        assert main(["fit", str(fit_file), "-o", str(out), "-q", "--scheduler",
                     cluster.scheduler_address]) == 0
    d = json.loads((out / "fit.json").read_text())["params"]["stimulus.0.C"]
    assert d["value"] == pytest.approx(serial.value, rel=1e-12)
    assert d["stderr"] == pytest.approx(serial.stderr, rel=1e-9)
    assert d["ci95"] == pytest.approx(list(serial.ci95), rel=1e-9)


def test_ctrl_c_stops_a_fit_on_dask_with_one_line(tmp_path, rng, at_a_terminal):
    """Ctrl-C at the terminal (SIGINT to the whole process group) while a fit's starts
    run on two local workers: one line, exit status 130, no Dask log or traceback (the
    fit's cluster is the sweep's: workers that never see the signal, a quiet close)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    table = shoot(**{"rod.nodes": 11, "time.dt": 0.4, "time.output_every": 0.4})
    t, y = angle_data(rng, table, {"stimulus.0.C": 1.0}, NOISE)
    write_csv(tmp_path / "data.csv", {"t": t, "value": y})
    fit_file = write_fit(tmp_path, table, [{"key": "stimulus.0.C", "bounds": [0.1, 5.0]}],
                         options={"starts": 10_000})  # (the most)
    p = subprocess.Popen([sys.executable, "-m", "tropism.cli", "fit", str(fit_file), "-o",
                          str(tmp_path / "out"), "--workers", "2", "--no-progress"],
                         cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         text=True, start_new_session=True, preexec_fn=at_a_terminal)
    # the cluster up and the starts running. 400 starts ended in under 8 s on a faster
    # machine: 10,000 (25 times as many) last minutes more than the wait
    time.sleep(8.0)
    assert p.poll() is None, p.stderr.read()
    os.killpg(p.pid, signal.SIGINT)
    rest = p.stderr.read()
    assert p.wait(timeout=120) == 130
    assert rest.splitlines() == ["tropism: interrupted (a fit writes its outputs when it ends: "
                                 "none were written)"], rest
