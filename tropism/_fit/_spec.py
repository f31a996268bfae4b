"""The fit file (TOML): what to fit to which data, validated up front.

Every problem is refused with a :class:`FitError` naming the key (or the file, row and
column) before any model runs; see :data:`~tropism._fit._template.EXAMPLE` for the
format.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from coupling import ScenarioError

from .._options import check_not_empty, file_problem
from .._scenario_io import (
    anchor_paths,
    apply_overrides,
    default_folder,
    load_scenario,
    parse_toml,
    preset_text,
    scenario_table,
    tomllib,
)
from ._data import Data, read_data
from ._engine import LOSSES
from ._params import FitError, Parameter

__all__ = ["FitSpec", "Observable", "Options", "load_fit", "KINDS"]

KINDS = ("tip_angle", "tip", "shape")
_TOP = ("scenario", "data", "set", "observable", "param", "options", "name", "description",
        "output")
_OBS = ("kind", "zero", "towards", "relative", "time_scale")
_PARAM = ("key", "bounds", "log", "start")
_OPTIONS = ("starts", "loss", "f_scale", "sampler", "seed", "profile", "profile_test",
            "confidence", "errors", "max_nfev", "series", "corr_max", "band")


@dataclass(frozen=True)
class Observable:
    """What is compared: ``kind`` (``tip_angle``, ``tip``, ``shape``), the angle's plane
    (``zero``, ``towards``: unit, orthogonal), ``relative``, ``time_scale``."""

    kind: str = "tip_angle"
    zero: tuple[float, float, float] | None = None
    towards: tuple[float, float, float] | None = None
    relative: bool = False
    time_scale: float = 1.0

    @property
    def columns(self) -> tuple[str, ...]:
        return ("value",) if self.kind == "tip_angle" else ("x", "y", "z")


@dataclass(frozen=True)
class Options:
    """``[options]`` of the fit file (see :func:`tropism._fit.fit_least_squares`)."""

    starts: int = 4
    loss: str = "linear"
    f_scale: float = 1.0
    sampler: str = "lhs"
    seed: int = 0
    profile: bool = True
    profile_test: str = "f"
    confidence: float = 0.95
    errors: str = "iid"
    max_nfev: int | None = None
    series: tuple[str, ...] | None = None  # fit only these series
    corr_max: float = 0.99
    band: bool = True  # the model's 95% band in fit.png (p more model runs)


@dataclass(frozen=True)
class FitSpec:
    """A validated fit file.

    ``table`` is the scenario's table as written (a file or a preset) with ``[set]``
    applied: the fit sets its parameters (and the output times) on it, so that the
    defaults the scenario derives (e.g. the FEM tissue parameters) follow.
    """

    scenario: str
    table: dict
    params: tuple[Parameter, ...]
    observable: Observable
    options: Options
    series: dict[str, Data]
    data_path: Path | None
    name: str
    source: Path | None = None
    output: Path | None = None
    overrides: dict = field(default_factory=dict)

    @property
    def has_series(self) -> bool:
        return list(self.series) != [""]

    @property
    def keys(self) -> list[str]:
        return [p.key for p in self.params]


def _read_toml(path: Path) -> dict:
    problem = file_problem(path, "a fit file")
    if problem is not None:
        raise FitError(str(path), problem)
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as err:
        raise FitError(str(path), f"not UTF-8 text ({err.reason} at byte {err.start})") from None
    try:
        return parse_toml(text, str(path))
    except ScenarioError as err:  # invalid TOML, or nested too deeply
        raise FitError(err.key, err.detail) from None


def _unknown(table: dict, known: tuple[str, ...], where: str) -> None:
    for k in table:
        if k not in known:
            raise FitError(f"{where}{k}", f"unknown fit-file key (known: {', '.join(known)})")


def _table(v, key: str) -> dict:
    if not isinstance(v, dict):
        raise FitError(key, f"must be a table, got {v!r}")
    return v


def _bool(v, key: str) -> bool:
    if not isinstance(v, bool):
        raise FitError(key, f"must be true or false, got {v!r}")
    return v


# The most starts a fit takes (each a least-squares solve of its own: 10,000 of them is
# already days of model runs), and the most model evaluations one solve may take.
MOST_STARTS = 10_000
MOST_NFEV = 10_000_000


def _int(v, key: str, least: int, most: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < least or (
            most is not None and v > most):
        bound = f">= {least}" if most is None else f"in [{least}, {most}]"
        raise FitError(key, f"must be an integer {bound}, got {v!r}")
    return v


def _positive(v, key: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(v) and v > 0):
        raise FitError(key, f"must be a finite number > 0, got {v!r}")
    return float(v)


def _vector(v, key: str) -> tuple[float, float, float]:
    if (not isinstance(v, list) or len(v) != 3
            or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)):
        raise FitError(key, f"must be a list of 3 numbers, got {v!r}")
    a = np.asarray(v, float)
    if not np.all(np.isfinite(a)) or np.linalg.norm(a) == 0:
        raise FitError(key, f"must be a finite, non-zero vector, got {v!r}")
    return tuple(float(x) for x in a)


def _observable(tab: dict) -> Observable:
    _unknown(tab, _OBS, "observable.")
    kind = tab.get("kind", "tip_angle")
    if kind not in KINDS:
        raise FitError("observable.kind", f"must be one of {', '.join(KINDS)}, got {kind!r}")
    relative = _bool(tab.get("relative", False), "observable.relative")
    ts = _positive(tab.get("time_scale", 1.0), "observable.time_scale")
    zero = towards = None
    if kind == "tip_angle":
        for k in ("zero", "towards"):
            if k not in tab:
                raise FitError(f"observable.{k}", "missing: kind = 'tip_angle' needs the "
                                                  "directions zero and towards")
        zero = _vector(tab["zero"], "observable.zero")
        z = np.asarray(zero) / np.linalg.norm(zero)
        w = np.asarray(_vector(tab["towards"], "observable.towards"), float)
        w = w - (w @ z) * z
        if np.linalg.norm(w) < 1e-9 * np.linalg.norm(tab["towards"]):
            raise FitError("observable.towards", "is parallel to observable.zero: the two "
                                                 "must span the plane of the angle")
        zero, towards = tuple(z), tuple(w / np.linalg.norm(w))
    else:
        for k in ("zero", "towards"):
            if k in tab:
                raise FitError(f"observable.{k}", "is for kind = 'tip_angle' only")
        if kind == "shape" and relative:
            raise FitError("observable.relative", "is not defined for kind = 'shape' (the "
                                                  "points are compared with the centreline)")
    return Observable(kind=kind, zero=zero, towards=towards, relative=relative, time_scale=ts)


def _options(tab: dict) -> Options:
    _unknown(tab, _OPTIONS, "options.")
    o = Options()
    kw = {}
    if "starts" in tab:
        kw["starts"] = _int(tab["starts"], "options.starts", 1, MOST_STARTS)
    if "loss" in tab:
        if tab["loss"] not in LOSSES:
            raise FitError("options.loss", f"must be one of {', '.join(LOSSES)}, got "
                                           f"{tab['loss']!r}")
        kw["loss"] = tab["loss"]
    for k, choices in (("sampler", ("lhs", "sobol")), ("profile_test", ("lr", "f")),
                       ("errors", ("iid", "ar1"))):
        if k in tab:
            if tab[k] not in choices:
                raise FitError(f"options.{k}", f"must be one of {', '.join(choices)}, got "
                                               f"{tab[k]!r}")
            kw[k] = tab[k]
    if "f_scale" in tab:
        kw["f_scale"] = _positive(tab["f_scale"], "options.f_scale")
    if "seed" in tab:
        kw["seed"] = _int(tab["seed"], "options.seed", 0)
    if "max_nfev" in tab:
        kw["max_nfev"] = _int(tab["max_nfev"], "options.max_nfev", 1, MOST_NFEV)
    for k in ("profile", "band"):
        if k in tab:
            kw[k] = _bool(tab[k], f"options.{k}")
    for k in ("confidence", "corr_max"):
        if k in tab:
            v = _positive(tab[k], f"options.{k}")
            if v >= 1:
                raise FitError(f"options.{k}", f"must lie in (0, 1), got {v!r}")
            kw[k] = v
    if "series" in tab:
        s = tab["series"]
        if not isinstance(s, list) or not s or not all(isinstance(x, str) for x in s):
            raise FitError("options.series", f"must be a non-empty list of series labels, "
                                             f"got {s!r}")
        kw["series"] = tuple(s)
    return Options(**{**o.__dict__, **kw})


def _scenario_source(src, base: Path) -> tuple[str, dict]:
    """The scenario's own table (a file relative to the fit file, or a preset)."""
    if not isinstance(src, str) or not src:
        raise FitError("scenario", f"must be a file name or a preset name, got {src!r}")
    path = base / src
    if path.is_file():
        try:
            text = path.read_bytes().decode("utf-8")
        except UnicodeDecodeError as err:
            raise FitError("scenario", f"{path}: not a UTF-8 TOML file ({err})") from None
        try:
            return str(path.resolve()), anchor_paths(parse_toml(text, str(path)), path.parent)
        except ScenarioError as err:
            raise FitError("scenario", f"{path}: {err.detail}") from None
    if path.exists() and not path.is_dir():  # a FIFO, a device: not to be read
        raise FitError("scenario", f"{str(path)!r} {file_problem(path, 'a scenario file')}")
    if path.suffix == ".toml" or os.sep in src or "/" in src:
        raise FitError("scenario", f"no scenario file {str(path)!r}")
    try:
        return src, tomllib.loads(preset_text(src))
    except ScenarioError as err:
        raise FitError("scenario", err.detail) from None


def _lookup(table: dict, key: str):
    """The value of a dotted key in a resolved scenario table, or a FitError naming it."""
    node = table
    parts = key.split(".")
    for j, part in enumerate(parts):
        where = ".".join(parts[:j]) or "the scenario"
        if isinstance(node, list):
            if part.isascii() and part.isdigit() and part != str(int(part)):
                # one key per entry, as the overrides write it: stimulus.00.C passed the
                # duplicate check beside stimulus.0.C
                raise FitError(key, f"write the index {part} as {int(part)}")
            if not part.isdigit() or int(part) >= len(node):
                raise FitError(key, f"not a scenario key: {where} has {len(node)} entries")
            node = node[int(part)]
        elif isinstance(node, dict):
            if part not in node:
                raise FitError(key, f"not a scenario key: {where} has "
                                    f"{', '.join(map(str, node)) or 'no keys'}")
            node = node[part]
        else:
            raise FitError(key, f"not a scenario key: {where} is a value")
    return node


def _param(item, i: int, resolved: dict, table: dict) -> Parameter:
    where = f"param.{i}"
    item = _table(item, where)
    _unknown(item, _PARAM, f"{where}.")
    key = item.get("key")
    if not isinstance(key, str) or not key:
        raise FitError(f"{where}.key", f"must be a dotted scenario key, got {key!r}")
    if key in ("time.end", "time.output_every"):
        raise FitError(key, "is set by the fit (the output times hit the data's times)")
    value = _lookup(resolved, key)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise FitError(key, f"is {value!r}, not a number: only numeric keys can be fitted")
    if isinstance(value, int):
        raise FitError(key, f"is an integer setting ({value}), not a continuous parameter")
    b = item.get("bounds")
    if (not isinstance(b, list) or len(b) != 2
            or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in b)):
        raise FitError(f"{where}.bounds", f"must be [lower, upper] for {key}, got {b!r}")
    log = _bool(item.get("log", False), f"{where}.log")
    start = item.get("start")
    if start is not None and (isinstance(start, bool) or not isinstance(start, int | float)):
        raise FitError(f"{where}.start", f"must be a number for {key}, got {start!r}")
    q = Parameter(key, b[0], b[1], log=log, start=start)
    if start is None and q.lower < value < q.upper:
        q = Parameter(key, q.lower, q.upper, log=log, start=float(value))
    for name, v in (("lower bound", q.lower), ("upper bound", q.upper)):
        try:
            load_scenario(_materialise(table, resolved, [key]), {key: v})
        except ScenarioError as err:
            raise FitError(key, f"the {name} {v:g} gives an invalid scenario: {err}") from None
    return q


def _materialise(table: dict, resolved: dict, keys) -> dict:
    """``table`` with every list that a fitted key indexes (``rod.initial_curvature.1``)
    copied from the resolved table when the file leaves it to its default."""
    out = table
    for key in keys:
        parts = key.split(".")
        for j in range(1, len(parts)):
            if parts[j].isdigit():
                prefix = ".".join(parts[:j])
                value = _lookup(resolved, prefix)
                if isinstance(value, list) and not isinstance(value[0], dict):
                    try:
                        _lookup(out, prefix)
                    except FitError:
                        out = apply_overrides(out, {prefix: list(value)})
    return out


def _plain(v):
    """A fit table given from Python in the types a TOML file gives: tuples and arrays
    as lists, numpy scalars as Python's, paths as strings (they were refused as "must be
    [lower, upper] ..., got (0.01, 2.0)")."""
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return _plain(v.tolist())
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, os.PathLike):
        return os.fspath(v)
    return v


def load_fit(source: str | os.PathLike | dict, output: str | os.PathLike | None = None,
             base: str | os.PathLike | None = None) -> FitSpec:
    """Read and validate a fit file (or its table) and its data.

    Parameters
    ----------
    source
        Path to ``FIT.toml``, or its table (then paths are relative to ``base``, default
        the working directory).
    output
        The output folder (default: the file's ``output``, else ``runs/fit-<name>``).

    Raises
    ------
    FitError
        Naming the key (or the file, row and column) of the first problem found.
    """
    if base is not None and not isinstance(base, str | os.PathLike):
        raise FitError("base", f"must be a folder name, got {base!r}")
    if isinstance(source, dict):
        spec_table, path = _plain(source), None
        root = Path(base) if base is not None else Path.cwd()
    elif not isinstance(source, str | os.PathLike):
        raise FitError("source", f"must be a fit file's name or its table, got {source!r}")
    else:
        path = Path(source)
        spec_table = _read_toml(path)
        root = path.parent
    _unknown(spec_table, _TOP, "")
    for k in ("scenario", "data"):
        if k not in spec_table:
            raise FitError(k, "missing required key")
    scen, raw = _scenario_source(spec_table["scenario"], root)
    overrides = _table(spec_table.get("set", {}), "set")
    time_set = overrides.get("time") if isinstance(overrides.get("time"), dict) else {}
    for key in ("time.end", "time.output_every"):  # (the fit replaced them, silently)
        if key in overrides or key.split(".")[1] in time_set:
            raise FitError(f"set.{key}", "is set by the fit (the output times hit the data's "
                                         "times)")
    try:
        table = apply_overrides(raw, overrides)
        sc = load_scenario(table)
    except ScenarioError as err:
        raise FitError(f"set: {err.key}" if overrides else f"scenario: {err.key}",
                       err.detail) from None
    resolved = scenario_table(sc)
    items = spec_table.get("param", [])
    if not isinstance(items, list) or not items:
        raise FitError("param", "at least one [[param]] table (key, bounds) is needed")
    params = tuple(_param(item, i, resolved, table) for i, item in enumerate(items))
    keys = [q.key for q in params]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise FitError(dup[0], "is fitted twice ([[param]] tables with the same key)")
    table = _materialise(table, resolved, keys)
    obs = _observable(_table(spec_table.get("observable", {}), "observable"))
    opts = _options(_table(spec_table.get("options", {}), "options"))
    data_src = spec_table["data"]
    if not isinstance(data_src, str) or not data_src:
        raise FitError("data", f"must be the name of a CSV file, got {data_src!r}")
    data_path = root / data_src
    series = read_data(data_path, obs)
    if opts.series is not None:
        missing = [s for s in opts.series if s not in series]
        if missing:
            raise FitError("options.series", f"no series {missing[0]!r} in {data_path}")
        series = {s: series[s] for s in opts.series}
    for label, d in series.items():
        n = d.values.size if obs.kind != "shape" else d.t.size
        if n <= len(params):
            what = f"series {label!r}" if label else str(data_path)
            raise FitError(what, f"{n} data for {len(params)} parameters: at least "
                                 f"{len(params) + 1} needed")
    name = spec_table.get("name", sc.name)
    if not isinstance(name, str) or not name:
        raise FitError("name", f"must be a non-empty string, got {name!r}")
    out = output if output is not None else spec_table.get("output")
    if out is not None and not isinstance(out, str | os.PathLike):
        raise FitError("output", f"must be a folder name, got {out!r}")
    check_not_empty(out, "output", "name the output folder (or leave it out for "
                    f"{default_folder(name, 'fit-')})", FitError)
    out = Path(out) if out is not None else default_folder(name, "fit-")
    return FitSpec(scenario=scen, table=table, params=params, observable=obs, options=opts,
                   series=series, data_path=data_path, name=name, source=path, output=out,
                   overrides=dict(overrides))
