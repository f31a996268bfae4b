"""The fit file and its data refused, when bad, with one line naming the key (exit status
2 through the command line, as every user error); generated documents either refused
with a named key or evaluated to finite predictions; vector components set by index."""

from __future__ import annotations

import copy
import os

import numpy as np
import pytest
import tomli_w

import tropism
from tropism._fit import FitError, load_fit
from tropism._fit._model import prepare
from tropism.cli import main

from .synthetic_fit import shoot, write_csv

TABLE = shoot(**{"rod.nodes": 11, "time.dt": 0.4, "time.output_every": 0.4})
GOOD = {
    "scenario": "scenario.toml",
    "data": "data.csv",
    "observable": {"kind": "tip_angle", "zero": [1.0, 0.0, 0.0], "towards": [0.0, 0.0, 1.0]},
    "param": [{"key": "stimulus.0.C", "bounds": [0.1, 5.0]},
              {"key": "growth.autotropism", "bounds": [0.0, 2.0]}],
    "options": {"starts": 1, "profile": False},
}
ROWS = "t,value,series\n" + "".join(f"{0.4 * i:g},{9.0 * i:g},a\n" for i in range(11))


def _folder(tmp_path, fit=None, rows=ROWS, raw: bytes | None = None):
    (tmp_path / "scenario.toml").write_text(tomli_w.dumps(TABLE))
    (tmp_path / "data.csv").write_text(rows)
    path = tmp_path / "fit.toml"
    if raw is not None:
        path.write_bytes(raw)
    else:
        path.write_text(tomli_w.dumps(fit if fit is not None else GOOD))
    return path


def _edit(**changes):
    fit = copy.deepcopy(GOOD)
    for k, v in changes.items():
        node = fit
        parts = k.split("__")
        for p in parts[:-1]:
            node = node[int(p)] if isinstance(node, list) else node.setdefault(p, {})
        node[parts[-1]] = v
    return fit


def _param(**kw):
    return _edit(param=[{"key": "stimulus.0.C", "bounds": [0.1, 5.0], **kw}])


CASES = {
    "unknown top key": (_edit(colour=1), None, "colour"),
    "unknown option": (_edit(options__strats=3), None, "options.strats"),
    "unknown param key": (_edit(param__0__kee="x"), None, "param.0.kee"),
    "not a scenario key": (_edit(param__0__key="stimulus.0.Cx"), None, "stimulus.0.Cx"),
    "no such stimulus": (_edit(param__0__key="stimulus.3.C"), None, "stimulus.3.C"),
    "start outside bounds": (_param(start=20.0), None, "stimulus.0.C"),
    "bounds invalid for the scenario": (_edit(param__1__bounds=[-1.0, 1.0]), None,
                                        "growth.autotropism"),
    "bounds reversed": (_param(bounds=[5.0, 1.0]), None, "stimulus.0.C"),
    "log with lower 0": (_edit(param__1__log=True), None, "growth.autotropism"),
    "integer key": (_edit(param__0__key="rod.nodes"), None, "rod.nodes"),
    "boolean key": (_edit(param__0__key="output.vtk"), None, "output.vtk"),
    "time set by the fit": (_edit(param__0__key="time.end"), None, "time.end"),
    "fitted twice": (_edit(param__1__key="stimulus.0.C"), None, "stimulus.0.C"),
    "an index with a leading zero": (_edit(param__1__key="stimulus.00.C"), None,
                                     "stimulus.00.C: write the index 00 as 0"),
    "no params": (_edit(param=[]), None, "param"),
    "missing scenario": ({k: v for k, v in GOOD.items() if k != "scenario"}, None,
                         "scenario"),
    "no such preset": (_edit(scenario="no-such-preset"), None, "scenario"),
    "bad set key": (_edit(set={"rod.lenght": 2.0}), None, "rod.lenght"),
    "bad kind": (_edit(observable__kind="angle"), None, "observable.kind"),
    "towards parallel to zero": (_edit(observable__towards=[2.0, 0.0, 0.0]), None,
                                 "observable.towards"),
    "zero for tips": (_edit(observable__kind="tip"), None, "observable.zero"),
    "relative shape": (_edit(observable={"kind": "shape", "relative": True}), None,
                       "observable.relative"),
    "time_scale zero": (_edit(observable__time_scale=0.0), None, "observable.time_scale"),
    "bad loss": (_edit(options__loss="l2"), None, "options.loss"),
    "absurd starts": (_edit(options__starts=100_000_000), None, "options.starts"),
    "time.end in set": (_edit(set={"time.end": 3.0}), None, "set.time.end"),
    "time table in set": (_edit(set={"time": {"output_every": 0.1}}), None,
                          "set.time.output_every"),
    "absurd max_nfev": (_edit(options__max_nfev=10**12), None, "options.max_nfev"),
    "bad errors": (_edit(options__errors="ar2"), None, "options.errors"),
    "unknown series": (_edit(options__series=["zz"]), None, "options.series"),
    "missing data file": (_edit(data="none.csv"), None, "no such data file"),
    "data a folder": (_edit(data="."), None, "is a folder, not a data file"),
    "data a device": (_edit(data="/dev/null"), None, "is not a regular file"),
    "missing column": (None, "t,angle\n0,1\n1,2\n", "column value"),
    "non-finite value": (None, "t,value\n0,1\n1,nan\n2,3\n", "line 3, column value"),
    "not a number": (None, "t,value\n0,1\n1,abc\n2,3\n", "line 3, column value"),
    # Python's float reads "5_4" as 54
    "digits with an underscore": (None, "t,value\n0,1\n1,5_4\n2,3\n",
                                  "line 3, column value: '5_4' is not a number"),
    "negative time": (None, "t,value\n-1,1\n1,2\n2,3\n", "line 2, column t"),
    "ragged row": (None, "t,value\n0,1\n1,2,3\n", "line 3"),
    "sigma zero": (None, "t,value,sigma\n0,1,1\n1,2,0\n2,3,1\n", "column sigma"),
    # |value| > 1e12 and sigma < 1e-12, as no scenario number may be: RuntimeWarnings,
    # then an internal LinAlgError (1e155) or "every start failed" (sigma 1e-300)
    "value beyond 1e12": (None, "t,value\n0,0\n1,1e155\n2,17\n3,24\n4,30\n",
                          "line 3, column value: '1e155' is beyond 1e+12"),
    "value below -1e12": (None, "t,value\n0,0\n1,-2e12\n2,17\n3,24\n4,30\n",
                          "line 3, column value"),
    "time beyond 1e12": (None, "t,value\n0,0\n1e13,1\n2,17\n3,24\n4,30\n",
                         "line 3, column t"),
    "sigma below 1e-12": (None, "t,value,sigma\n0,0,1\n1,10,1e-300\n2,17,1\n3,24,1\n",
                          "line 3, column sigma: '1e-300' is below 1e-12"),
    "sigma beyond 1e12": (None, "t,value,sigma\n0,0,1\n1,10,1e13\n2,17,1\n3,24,1\n",
                          "line 3, column sigma"),
    "too few points in a series": (None, ROWS + "0.4,1,b\n0.8,2,b\n", "series 'b'"),
    "empty data": (None, "", "data.csv"),
    # data times / time_scale beyond what a run may last: "every start failed ...
    # (time.end: ...)", naming a key the fit sets, not the user
    "time_scale too small": (_edit(observable__time_scale=1e-13), None,
                             "observable.time_scale: the data's times / time_scale"),
}


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_bad_input_is_one_line_naming_the_key(case, tmp_path, capsys):
    fit, rows, key = CASES[case]
    path = _folder(tmp_path, fit, rows if rows is not None else ROWS)
    assert main(["fit", str(path), "-o", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("tropism: error: "), err
    assert key in err, err
    assert "Traceback" not in err


@pytest.mark.parametrize("raw, what", [(b"scenario = \n", "not valid TOML"),
                                       (b"scenario = '\xff\xfe'\n", "not UTF-8"),
                                       # was an internal error (RecursionError), exit 3
                                       (b"a = " + b"[" * 100_000 + b"]" * 100_000 + b"\n",
                                        "nested too deeply")])
def test_a_fit_file_that_is_not_utf8_toml(raw, what, tmp_path, capsys):
    path = _folder(tmp_path, raw=raw)
    assert main(["fit", str(path), "-q"]) == 2
    err = capsys.readouterr().err
    assert what in err and "fit.toml" in err and err.count("\n") == 1, err


def test_data_at_the_limits_are_fitted_without_numpy_warnings(tmp_path, capsys):
    """A value of 1e12 (the largest a data file holds) and a log parameter: the Wald
    interval exp(z + q se) overflowed, a raw "RuntimeWarning: overflow encountered in
    exp" line (an internal error under np.seterr(all="raise"), as in these tests)."""
    import warnings

    rows = "t,value\n" + "".join(f"{0.4 * i:g},{1e12 if i == 3 else 9.0 * i:g}\n"
                                  for i in range(11))
    path = _folder(tmp_path, _edit(param__0__log=True), rows)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        assert main(["fit", str(path), "-o", str(tmp_path / "out"), "-q"]) == 0
    assert "RuntimeWarning" not in capsys.readouterr().err


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_or_a_folder_as_the_fit_file_or_its_scenario_is_named(tmp_path, capsys):
    """tropism fit FIFO.toml said 'no such fit file' of a file that exists."""
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    assert main(["fit", str(fifo), "-q"]) == 2
    assert capsys.readouterr().err == (f"tropism: error: {fifo}: is not a regular file, "
                                       "not a fit file\n")
    assert main(["fit", str(tmp_path), "-q"]) == 2
    assert "is a folder, not a fit file" in capsys.readouterr().err
    (tmp_path / "f").mkdir()
    path = _folder(tmp_path / "f", _edit(scenario="../fifo.toml"))
    assert main(["fit", str(path), "-q"]) == 2
    err = capsys.readouterr().err
    assert "scenario: " in err and "is not a regular file" in err, err


def test_workers_must_be_positive(tmp_path):
    path = _folder(tmp_path)
    with pytest.raises(FitError, match="workers"):
        tropism.fit(path, workers=0)


def test_fit_error_is_a_scenario_error():
    """So every caller that handles user errors handles it (the CLI prints one line)."""
    assert issubclass(FitError, tropism.ScenarioError)


def _mutations(rng, n: int):
    """Valid and invalid fit tables: GOOD with keys dropped, values of the wrong type or
    range, unknown keys added (a seeded generator in place of Hypothesis, which the
    project does not depend on)."""
    values = [None, True, -1, 0, 0.5, 3, 1e9, float("inf"), "x", "tip", [], [1.0],
              [0.1, 5.0], [5.0, 0.1], [1.0, 0.0, 0.0], {"a": 1}]
    paths = [("scenario",), ("data",), ("observable", "kind"), ("observable", "zero"),
             ("observable", "towards"), ("observable", "relative"),
             ("observable", "time_scale"), ("param", 0, "key"), ("param", 0, "bounds"),
             ("param", 0, "start"), ("param", 0, "log"), ("param", 1, "bounds"),
             ("options", "starts"), ("options", "loss"), ("options", "confidence"),
             ("options", "seed"), ("unknown",), ("options", "unknown")]
    for _ in range(n):
        fit = copy.deepcopy(GOOD)
        for _ in range(int(rng.integers(1, 3))):
            path = paths[int(rng.integers(len(paths)))]
            node = fit
            for p in path[:-1]:
                node = node[p]
            if rng.random() < 0.2:
                node.pop(path[-1], None)
            else:
                v = values[int(rng.integers(len(values)))]
                if v is None:
                    node.pop(path[-1], None)
                else:
                    node[path[-1]] = copy.deepcopy(v)
        yield fit


def test_generated_fit_files_are_refused_by_key_or_evaluate(tmp_path, rng):
    """150 generated fit tables: each raises a FitError with a non-empty key, or loads
    and its model evaluates at the parameters' starts to finite predictions."""
    _folder(tmp_path)
    refused = evaluated = 0
    for fit in _mutations(rng, 150):
        try:
            spec = load_fit(fit, base=tmp_path)
        except FitError as err:
            assert err.key, err
            refused += 1
            continue
        model, y, *_ = prepare(spec, next(iter(spec.series.values())))
        start = [q.start if q.start is not None else 0.5 * (q.lower + q.upper)
                 for q in spec.params]
        pred = model(start)
        assert pred.shape == y.shape and np.all(np.isfinite(pred)), fit
        evaluated += 1
    assert refused > 20 and evaluated > 5, (refused, evaluated)


def test_vector_components_by_index():
    """rod.initial_curvature.1 sets the second component; an index past the end or a
    whole table entry is refused naming the key."""
    t = tropism.scenario_table(tropism.load_scenario(TABLE))
    out = tropism.apply_overrides(t, {"rod.initial_curvature.1": -0.2})
    assert out["rod"]["initial_curvature"] == [0.0, -0.2]
    assert t["rod"]["initial_curvature"] == [0.0, 0.0]  # a copy
    sc = tropism.load_scenario(t, ["rod.initial_curvature.0=0.3"])
    assert tuple(sc.rod.initial_curvature) == (0.3, 0.0)
    with pytest.raises(tropism.ScenarioError, match=r"rod.initial_curvature.2"):
        tropism.apply_overrides(t, {"rod.initial_curvature.2": 1.0})
    with pytest.raises(tropism.ScenarioError, match=r"^stimulus.0: cannot replace"):
        tropism.apply_overrides(t, {"stimulus.0": 1.0})


def test_an_indexed_key_of_a_default_vector_can_be_fitted(tmp_path):
    """A fit of rod.initial_curvature.1 on a scenario file that leaves the vector to its
    default: the list is taken from the resolved scenario, the component set."""
    path = _folder(tmp_path, _edit(param=[{"key": "rod.initial_curvature.1",
                                           "bounds": [-1.0, 1.0], "start": 0.1}]))
    spec = load_fit(path)
    assert spec.table["rod"]["initial_curvature"] == [0.0, 0.0]
    model, *_ = prepare(spec, spec.series["a"])
    assert model.scenario([0.25]).rod.initial_curvature[1] == 0.25


def test_example_template_is_valid(tmp_path, capsys):
    """The template's keys are the fit file's (it loads once its data file exists)."""
    from tropism._fit import EXAMPLE
    from tropism._scenario_io import tomllib

    table = tomllib.loads(EXAMPLE)
    write_csv(tmp_path / "angles.csv", {"t": np.arange(5.0), "value": np.arange(5.0)})
    spec = load_fit(table, base=tmp_path)
    assert spec.keys == ["stimulus.0.C", "growth.autotropism"]
    assert spec.observable.kind == "tip_angle"


def test_a_start_that_fails_in_the_model_says_why(tmp_path, capsys):
    """A data time far beyond what a run can reach (1e7: 4e7 time steps) made every start
    fail with least_squares' 'Residuals are not finite in the initial point', naming
    neither the data nor the limit; then "the model run failed (time.dt: ...)" named a key
    the fit sets; now the data, before any start."""
    from tropism._fit import EXAMPLE

    (tmp_path / "fit.toml").write_text(EXAMPLE)
    write_csv(tmp_path / "angles.csv", {"t": np.array([0.0, 1.0, 2.0, 1e7]),
                                        "value": np.array([0.0, 5.0, 9.0, 10.0])})
    assert main(["fit", str(tmp_path / "fit.toml"), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "data: the data's times" in err[0] and "time steps" in err[0], err


def test_a_relative_mesh_of_the_fitted_scenario_file_is_read_next_to_it(tmp_path,
                                                                        monkeypatch):
    """The scenario file a fit names keeps its relative rod.section.mesh pointing next to
    itself, not to the folder the fit is started from."""
    table = copy.deepcopy(TABLE)
    table.setdefault("rod", {})["section"] = {"shape": "mesh", "mesh": "sec.vtu"}
    (tmp_path / "fit").mkdir()
    path = _folder(tmp_path / "fit")
    (tmp_path / "fit" / "scenario.toml").write_text(tomli_w.dumps(table))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    spec = load_fit(path)
    assert spec.table["rod"]["section"]["mesh"] == str(tmp_path / "fit" / "sec.vtu")


def test_series_whose_labels_clean_up_alike_get_a_file_each(tmp_path):
    """Labels "a,b" and a_b both cleaned up to a_b.toml, é and ü to _.toml: fit.json held
    four series, fitted/ two files. Every series has its own file now, named in fit.json;
    a label that is a plain file name keeps it."""
    import json

    labels = ["a,b", "a_b", "é", "ü"]
    rows = "t,value,series\n" + "".join(f'{0.4 * i:g},{9.0 * i + j:g},"{lab}"\n'
                                        for j, lab in enumerate(labels) for i in range(11))
    path = _folder(tmp_path, None, rows)
    assert main(["fit", str(path), "-o", str(tmp_path / "out"), "-q"]) == 0
    out = tmp_path / "out"
    files = sorted(p.name for p in (out / "fitted").iterdir())
    assert len(files) == 4 and "a_b.toml" in files, files
    series = json.loads((out / "fit.json").read_text())["series"]
    assert sorted(s["fitted"] for s in series.values()) == [f"fitted/{f}" for f in files]
    for label, s in series.items():
        assert f"series {label}" in (out / s["fitted"]).read_text().splitlines()[0]
    # deterministic (whatever the order), distinct ignoring case, no hidden file or path
    from tropism._fit._outputs import series_files

    assert series_files(labels[::-1]) == series_files(labels)
    assert series_files(["b/1", "c"]) == {"b/1": "b_1", "c": "c"}  # no clash: readable
    names = series_files(["A", "a", ".", "..", "x/../y", "x_.._y", "", "series"]).values()
    assert len({n.casefold() for n in names}) == 8
    assert not any(n.startswith(".") or "/" in n for n in names)


def test_a_series_label_with_a_control_character_gives_a_valid_fitted_toml(tmp_path):
    """The label, in the fitted file's first comment, made it invalid TOML (TOML allows
    no control character but tab in a comment): 'tropism run' on it failed."""
    rows = "t,value,series\n" + "".join(f"{0.4 * i:g},{9.0 * i + j:g},{lab}\n"
                                        for j, lab in enumerate(["a\x07", "b"])
                                        for i in range(11))
    path = _folder(tmp_path, None, rows)
    assert main(["fit", str(path), "-o", str(tmp_path / "out"), "-q"]) == 0
    for f in (tmp_path / "out" / "fitted").iterdir():
        assert tropism.load_scenario(str(f)).name == "synthetic-shoot"
    assert "series a\\u0007" in (tmp_path / "out" / "fitted" / "a_.toml").read_text()


def test_a_fit_into_a_folder_holding_a_fit_is_refused_unless_overwrite(tmp_path, capsys):
    """A fit of one series into the folder of a fit of several left the first fit's
    series.csv, params.png and fitted/*.toml beside the new fit.json. As tropism run
    does with a previous run: refused (one line, before the fit runs, the folder as it
    was) unless --overwrite, which removes the previous fit's outputs first."""
    import json

    two = ROWS + "".join(f"{0.4 * i:g},{8.0 * i:g},b\n" for i in range(11))
    path = _folder(tmp_path, None, two)
    out = tmp_path / "out"
    assert main(["fit", str(path), "-o", str(out), "-q"]) == 0
    assert {"series.csv", "params.png", "fitted"} <= {p.name for p in out.iterdir()}
    (out / "notes.txt").write_text("mine")  # not the fit's: kept
    one = "t,value\n" + "".join(f"{0.4 * i:g},{9.0 * i:g}\n" for i in range(11))
    (tmp_path / "data.csv").write_text(one)
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    assert main(["fit", str(path), "-o", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds a previous fit" in err and "--overwrite" in err
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
    assert main(["fit", str(path), "-o", str(out), "-q", "--overwrite"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "fit.json", "fit.png", "fitted.toml", "notes.txt", "residuals.csv", "summary.txt"]
    assert "series" not in json.loads((out / "fit.json").read_text())
    # from Python: refused before the fit runs, unless overwrite
    with pytest.raises(FitError, match="holds a previous fit"):
        tropism.fit(path, out)
    assert tropism.fit(path, out, overwrite=True).stats.n == 11


def test_a_fit_into_an_empty_path_is_refused(tmp_path, monkeypatch):
    """tropism.fit(src, "") and FitResult.write("") wrote the fit into the working folder
    (Path("") is "."); -o "" and simulate(sc, "") were refused. (Run in tmp_path: where a
    regression writes.)"""
    import tropism

    monkeypatch.chdir(tmp_path)

    path = _folder(tmp_path)
    with pytest.raises(FitError) as info:
        tropism.fit(path, "")
    assert info.value.key == "outdir" and "is empty" in info.value.detail
    result = tropism.fit(path)  # (written nowhere)
    for bad in ("", " "):  # FitResult.write("") wrote into the working folder
        with pytest.raises(FitError) as info:
            result.write(bad)
        assert info.value.key == "outdir" and "is empty" in info.value.detail


def test_fit_arguments_of_the_wrong_type_are_refused_naming_them(tmp_path):
    """fit(..., overwrite="no") replaced a previous fit (a string is true; simulate
    refuses it); a number or None for a path was pathlib's TypeError."""
    import tropism

    path = _folder(tmp_path)
    out = tmp_path / "out"
    for kwargs, key in (({"overwrite": "no"}, "overwrite"), ({"base": 5}, "base")):
        with pytest.raises(FitError) as info:
            tropism.fit(path, out, **kwargs)
        assert info.value.key == key, info.value
    assert not out.exists()
    for source, outdir, key in ((None, out, "source"), (path, 5, "outdir")):
        with pytest.raises(FitError) as info:
            tropism.fit(source, outdir)
        assert info.value.key == key, info.value
    with pytest.raises(FitError) as info:
        tropism.fit(path).write(out, overwrite="no")
    assert info.value.key == "overwrite" and not out.exists()
    from tropism._fit._outputs import prepare_fit_folder

    assert prepare_fit_folder(out, np.True_) == out  # (numpy's bool is a bool)


def test_a_fit_table_from_python_takes_tuples_arrays_numpy_scalars_and_paths(tmp_path):
    """load_scenario takes them; the fit table refused them ("bounds: must be [lower,
    upper] ..., got (0.01, 2.0)", "starts: must be an integer ..., got np.int64(2)", "data:
    must be the name of a CSV file, got PosixPath(...)"). The same fit as with lists."""
    from pathlib import Path

    _folder(tmp_path)
    want = load_fit(copy.deepcopy(GOOD), base=tmp_path)
    given = copy.deepcopy(GOOD)
    given["data"] = Path("data.csv")
    given["observable"]["zero"] = np.array([1.0, 0.0, 0.0])
    given["param"][0]["bounds"] = (0.1, 5.0)
    given["param"][1]["bounds"] = [np.float64(0.0), np.float32(2.0)]
    given["param"][1]["log"] = np.bool_(False)
    given["options"]["starts"] = np.int64(1)
    got = load_fit(given, base=tmp_path)
    assert got.params == want.params and got.options == want.options
    assert got.data_path == want.data_path and got.observable == want.observable
