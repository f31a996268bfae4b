"""Parameter sweeps on Dask: one scenario run over a grid or a list of overrides.

A sweep file (TOML)::

    scenario = "fig5-Q1-C2.5"          # a preset name or a path (relative to this file)
    output = "runs/light-sweep"        # default: runs/<sweep file stem>
    [set]                              # overrides applied to every point
    "time.end" = 5.0
    [grid]                             # Cartesian product of these values ...
    "stimulus.0.C" = [0.5, 1.0, 2.5]
    "stimulus.0.Q" = [1.0, 5.0]
    # ... or an explicit list of points:
    # [[points]]
    # "stimulus.0.C" = 0.5

Each point runs in its own folder ``OUT/points/pNNNN`` (the usual run outputs plus
``status.json``); a failed point is recorded there, not fatal. Running the sweep again
skips every point whose folder says ``done`` with the same overrides and the same resolved
scenario (resume: ``status.json`` holds the SHA-256 of the resolved scenario's TOML the
point ran; an edited scenario file, another ``scenario`` or ``[set]`` reruns it). The tidy
table ``OUT/table.csv`` has one row per point and output time: the point id, its status,
the overrides as columns, then ``t``, the tip (``x, y, z, d3x, d3y, d3z``) and the SI
Sec. 5 metrics; a failed point has one row with its error.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import itertools
import json
import math
import os
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from coupling import STARTUP_COLD, ResolutionWarning, ScenarioError, cache_is_warm, one_line

from ._api import simulate, simulate_many
from ._dask import check_scheduler, check_workers, local_client
from ._dask import close_quietly as _close_quietly
from ._dask import dashboard_address as dashboard_address
from ._options import check_not_empty
from ._scenario_io import (
    load_scenario,
    override_paths,
    parse_toml,
    read_text_file,
    scenario_to_toml,
)
from ._schema import show, toml_key
from ._vtk import atomic_write_text

__all__ = ["EXAMPLE", "Sweep", "load_sweep", "run_sweep", "run_point", "run_points"]

EXAMPLE = """\
# A sweep: one scenario run at every point of a grid of overrides (tropism sweep FILE).
# Keys are the dotted keys of --set (tropism show SCENARIO --resolved lists them all).

# the scenario: a preset name or a path to a .toml file (relative to this file)
scenario = "fig5-Q1-C2.5"
# the sweep folder (default: runs/<this file's name without .toml>)
output = "runs/light-sweep"

# overrides applied to every point
[set]
"time.end" = 5.0
"rod.nodes" = 51

# the points: the Cartesian product of these lists (here 3 x 2 = 6 runs) ...
[grid]
"stimulus.0.C" = [0.5, 1.0, 2.5]
"stimulus.0.Q" = [1.0, 5.0]

# ... or, instead of [grid], an explicit list of points, one table each:
# [[points]]
# "stimulus.0.C" = 0.5
# [[points]]
# "stimulus.0.C" = 2.5
# "transport.model" = "fem"

# Outputs: OUT/points/pNNNN/ (a run folder and status.json per point) and OUT/table.csv
# (one row per point and output time: point, status, the overrides, t, tip, metrics).
# Running the sweep again skips the points already done (and reruns those whose
# resolved scenario changed since: an edited scenario file, another [set]).
"""

# most points a sweep may have: each is a run folder, validated up front
_MAX_POINTS = 100_000

_SWEEP_KEYS = {"scenario", "output", "set", "grid", "points", "name", "description"}


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: the base scenario source, shared overrides and the points."""

    scenario: str
    output: Path
    common: dict = field(default_factory=dict)
    points: tuple[dict, ...] = ()
    # each point's scenario_digest, filled in by load_sweep as it validates the points
    # (run_sweep computes it when it is empty); not an argument, so that a sweep made or
    # changed by hand (dataclasses.replace) never carries another sweep's digests
    digests: tuple[str, ...] = field(default=(), init=False, compare=False, repr=False)

    @property
    def columns(self) -> list[str]:
        keys: list[str] = []
        for p in self.points:
            for k in p:
                if k not in keys:
                    keys.append(k)
        return keys


def load_sweep(path: str | Path, output: str | Path | None = None) -> Sweep:
    """Read and validate a sweep file; every point's scenario is validated up front so a
    typo fails at once, with the key named, before any work is sent out."""
    path = Path(path)
    if not path.exists():
        raise ScenarioError(str(path), "no sweep file at this path")
    table = parse_toml(read_text_file(path, "sweep file"), str(path))
    for k in table:
        if k not in _SWEEP_KEYS:
            raise ScenarioError(toml_key(k), "unknown sweep key (known: "
                                             f"{', '.join(sorted(_SWEEP_KEYS))})")
    if "scenario" not in table:
        raise ScenarioError("scenario", "missing required key")
    for k in ("scenario", "output"):
        if k in table and not isinstance(table[k], str):
            raise ScenarioError(k, f"must be a string, got {show(table[k])}")
    src = table["scenario"]
    if (path.parent / src).is_file():
        src = str((path.parent / src).resolve())
    common = table.get("set", {})
    grid = table.get("grid", {})
    listed = table.get("points", [])
    for k, v, kind in (("set", common, dict), ("grid", grid, dict), ("points", listed, list)):
        if not isinstance(v, kind):
            raise ScenarioError(k, f"must be {'a table' if kind is dict else 'an array of tables'}"
                                   f", got {show(v)}")
    common = dict(common)
    for table_name, sub in (("set", common), ("grid", grid)):
        misplaced = {"scenario", "set", "grid", "points"} & set(sub)  # (no scenario's keys:
        if isinstance(sub.get("output"), str):  # points = [...] after [set] is set.points;
            misplaced.add("output")  # a scenario's output is a table, the sweep's a name)
        for k in sorted(misplaced):
            raise ScenarioError(f"{table_name}.{toml_key(k)}",
                                f"is a sweep key inside [{table_name}]: TOML puts every key "
                                f"after a [{table_name}] header into that table; write "
                                f"{toml_key(k)} above it")
    if grid and listed:
        raise ScenarioError("grid", "give either [grid] or [[points]], not both")
    if "points" in table and not listed:
        raise ScenarioError("points", "is empty: list at least one point (or leave it out "
                                      "to run the scenario alone)")
    # by the keys they set, as applied (rod.nodes = 21 unquoted is the table rod): a key
    # of [set] that a swept key equals or contains, or lies inside, would be replaced
    fixed = override_paths(common)
    swept = override_paths(grid) if isinstance(grid, dict) else []
    for p in listed:
        if isinstance(p, dict):
            swept += override_paths(p)
    for c in fixed:
        for k in swept:
            n = min(len(c), len(k))
            if c[:n] == k[:n]:
                raise ScenarioError(f"set.{'.'.join(toml_key(x) for x in c)}",
                                    "is also swept ([grid] or [[points]]): the sweep's "
                                    "value would replace it")
    # within a point: a key and one inside it (a vector and its component) -- whichever
    # came later replaced the other, and table.csv showed a value the point did not run
    tables = [("grid", grid)] if isinstance(grid, dict) else []
    tables += [(f"points.{i}", p) for i, p in enumerate(listed) if isinstance(p, dict)]
    for where, tab in tables:
        paths = override_paths(tab)
        for outer in paths:
            inner = next((k for k in paths if len(k) > len(outer) and
                          k[:len(outer)] == outer), None)
            if inner is not None:
                name = ".".join(toml_key(x) for x in outer)
                raise ScenarioError(f"{where}.{'.'.join(toml_key(x) for x in inner)}",
                                    f"lies inside {name}, which {where} sets too: one would "
                                    f"replace the other in each point; give {name} whole, "
                                    "or its entries one by one")
    if grid:
        leaves = list(_grid_leaves(grid))  # (stimulus.0.C unquoted is the table stimulus)
        grid = dict(leaves)
        if len(grid) < len(leaves):  # (quoted and unquoted: the last would replace the first)
            seen = [k for k, _ in leaves]
            twice = next(k for k in seen if seen.count(k) > 1)
            raise ScenarioError(f"grid.{twice}", "is given twice (quoted and unquoted): give "
                                                 "its values once")
        for k, v in grid.items():
            if not isinstance(v, list) or not v:
                raise ScenarioError(f"grid.{k}", "must be a non-empty list of values")
        keys = list(grid)
        n = math.prod(len(grid[k]) for k in keys)
        if n > _MAX_POINTS:
            raise ScenarioError("grid", f"has {n:.3g} points, more than {_MAX_POINTS} (each "
                                        "point is a run folder)")
        points = tuple(dict(zip(keys, vals, strict=True))
                       for vals in itertools.product(*(grid[k] for k in keys)))
    elif listed:
        for i, p in enumerate(listed):
            if not isinstance(p, dict):
                raise ScenarioError(f"points.{i}", f"must be a table, got {show(p)}")
        if len(listed) > _MAX_POINTS:
            raise ScenarioError("points", f"has {len(listed)} points, more than {_MAX_POINTS} "
                                          "(each point is a run folder)")
        points = tuple(dict(p) for p in listed)
    else:
        points = ({},)
    given = output if output is not None else table.get("output")
    check_not_empty(given, "output", "name the sweep folder (or leave it out for "
                    f"{Path('runs') / path.stem})")
    out = Path(given) if given is not None else Path("runs") / path.stem
    sweep = Sweep(scenario=src, output=out, common=common, points=points)
    object.__setattr__(sweep, "digests", _digests(src, common, points,
                                                  "grid" if grid else "points"))  # (frozen)
    return sweep


def _grid_leaves(table: dict, prefix: str = ""):
    """``(dotted key, value)`` of a [grid] table: TOML reads an unquoted dotted key
    (``stimulus.0.C = [1.0, 2.0]``) as nested tables, whose leaves are the swept keys."""
    for k, v in table.items():
        key = f"{prefix}{k}"  # (an override's dotted key, as a quoted one is written)
        if isinstance(v, dict) and v:
            yield from _grid_leaves(v, key + ".")
        else:
            yield key, v


def _digests(src: str, common: dict, points, key: str = "points") -> tuple[str, ...]:
    """Each point's :func:`scenario_digest`, validating it (a bad point is refused naming
    it and the key), and refusing two points that are the same scenario (a grid value or
    a point given twice would run twice), naming ``key``."""
    out: list[str] = []
    first: dict[str, int] = {}
    for i, p in enumerate(points):
        try:
            d = scenario_digest(load_scenario(src, {**common, **p}))
        except ScenarioError as err:
            raise ScenarioError(f"point {i} ({_label(p)}): {err.key}", err.detail) from None
        if d in first:
            j = first[d]
            raise ScenarioError(key, f"points {j} ({_label(points[j])}) and {i} ({_label(p)}) "
                                     "are the same scenario: it would run twice")
        first[d] = i
        out.append(d)
    return tuple(out)


def scenario_digest(sc) -> str:
    """The SHA-256 of a scenario's resolved TOML (:func:`scenario_to_toml`, every default
    filled in, floats written as ``repr`` does: the same text for the same scenario in
    every process): what a point ran, recorded in its ``status.json``. A point counts as
    done only if it ran the scenario it would run now. A meshed section's file is part of
    the scenario: its bytes are hashed too, so a mesh rewritten under the same name runs
    the points again (a file that is not a regular file is left to the run to refuse)."""
    digest = hashlib.sha256(scenario_to_toml(sc).encode())
    mesh = sc.rod.section.mesh
    if mesh is not None and os.path.isfile(mesh):
        digest.update(b"\0mesh\0")
        with contextlib.suppress(OSError), open(mesh, "rb") as fh:  # (unreadable: the run says)
            for block in iter(lambda: fh.read(1 << 20), b""):
                digest.update(block)
    return digest.hexdigest()


def _label(point: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in point.items()) or "base"


def _record(folder, overrides: dict, err: BaseException | None, seconds: float,
            warned=(), digest: str = "") -> dict:
    """Write a point's ``status.json`` (done, or failed with ``err``, the resolution
    warnings of its run ``warned``, the :func:`scenario_digest` of the scenario it ran)
    and return the status."""
    status = {"overrides": overrides, "status": "failed" if err else "done",
              "error": f"{type(err).__name__}: {one_line(str(err))}" if err else "",
              "scenario_sha256": digest}
    if err is None:
        status["warnings"] = [one_line(w) for w in warned]
    status["seconds"] = seconds
    atomic_write_text(Path(folder) / "status.json", json.dumps(status, indent=1))
    return status


def run_point(scenario: str, overrides: dict, folder: str) -> dict:
    """Run one point into ``folder``; never raises: the status says what happened."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    (folder / "status.json").unlink(missing_ok=True)  # a killed rerun must not look done
    err, caught, digest = None, [], ""
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ResolutionWarning)
            sc = load_scenario(scenario, overrides)
            digest = scenario_digest(sc)
            # the sweep reruns its own points (not done, or done with another scenario)
            simulate(sc, folder, progress=False, overwrite=True)
    except Exception as e:  # a failed point is a result, not a crash of the sweep
        err = e
    return _record(folder, overrides, err, time.perf_counter() - t0,
                   [str(w.message) for w in caught], digest)


def run_points(scenario: str, points: list[tuple[dict, str]]) -> list[dict]:
    """Run several points, ``(overrides, folder)`` each, as one batch where they share
    structure (:func:`tropism.simulate_many`: one compiled call for many steps of all of
    them), each into its folder; never raises. Should the batch fail as a whole (not a
    point's :class:`~coupling.SimulationError`), the points run one by one
    (:func:`run_point`). A point's ``seconds`` is its share of the batch's time; its
    ``warnings`` are its run's resolution warnings."""
    t0 = time.perf_counter()
    todo, out = [], [None] * len(points)
    for i, (overrides, folder) in enumerate(points):
        Path(folder).mkdir(parents=True, exist_ok=True)
        (Path(folder) / "status.json").unlink(missing_ok=True)  # a killed rerun: not done
        try:
            todo.append((i, load_scenario(scenario, overrides)))
        except Exception as err:  # noqa: BLE001 - recorded in the point's status
            out[i] = _record(folder, overrides, err, 0.0)
    last = [t0]
    ran = [scenario_digest(sc) for _, sc in todo]  # (before the runs: the mesh they read)

    def done(ks, results):  # each point's status as soon as it finished (an interrupt
        now = time.perf_counter()  # then keeps every finished point done)
        for k, res in zip(ks, results, strict=True):
            i = todo[k][0]
            err = res if isinstance(res, Exception) else None
            out[i] = _record(points[i][1], points[i][0], err, (now - last[0]) / len(ks),
                             () if err else getattr(res, "warnings", []), ran[k])
        last[0] = now

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ResolutionWarning)  # kept per point below
            # the sweep reruns its own points (not done, or done with another scenario)
            simulate_many([sc for _, sc in todo], [points[i][1] for i, _ in todo],
                          errors="return", overwrite=True, on_done=done)
    except Exception:  # noqa: BLE001 - the batch as a whole failed: point by point
        return [st if st is not None and st["status"] == "done" else
                run_point(scenario, overrides, folder)
                for st, (overrides, folder) in zip(out, points, strict=True)]
    return out


def _chunks(todo: list[int], workers: int, size: int = 16) -> list[list[int]]:
    """Consecutive points (a grid's neighbours share structure) in chunks of at most
    ``size``, at least two per worker when there are enough (so that the workers stay
    busy to the end)."""
    n = max(1, min(size, -(-len(todo) // (2 * max(1, workers)))))
    return [todo[i:i + n] for i in range(0, len(todo), n)]


def _status(folder: Path) -> dict:
    """A point folder's ``status.json`` (``{}``: none, or unreadable)."""
    try:
        st = json.loads((folder / "status.json").read_text())
    except (OSError, ValueError):  # missing, a folder, not UTF-8 or not JSON
        return {}
    return st if isinstance(st, dict) else {}


def _ran(folder: Path, st: dict) -> str:
    """The :func:`scenario_digest` of what a done point ran: its ``status.json``'s, or for
    a status written before it held one, that of the folder's ``scenario.toml`` (the
    resolved scenario its run wrote)."""
    digest = st.get("scenario_sha256")
    if digest:
        return digest
    try:
        return hashlib.sha256((folder / "scenario.toml").read_bytes()).hexdigest()
    except OSError:
        return ""


def _is_done(folder: Path, overrides: dict, digest: str | None = None) -> bool:
    """Whether the point in ``folder`` is done with ``overrides`` and, given its
    :func:`scenario_digest` ``digest``, with that very scenario."""
    st = _status(folder)
    return (st.get("status") == "done" and st.get("overrides") == overrides
            and (digest is None or _ran(folder, st) == digest))


def _client(scheduler: str | None, workers: int):
    """The sweep's Dask client (:func:`tropism._dask.local_client`): ``(client, cluster)``."""
    return local_client(scheduler, workers, "tropism.sweep",
                        ScenarioError("sweep", "needs dask: pip install 'tropism[sweep]'"))


def run_sweep(sweep: Sweep, scheduler: str | None = None, workers: int = 2,
              progress: bool = True) -> Path:
    """Run every unfinished point on Dask and write ``OUT/table.csv``; return its path.

    ``scheduler`` is the address of a running Dask scheduler (else ``workers`` local
    worker processes, at most :func:`tropism._dask.max_local_workers`); a malformed
    address, or one where no scheduler answers within Dask's connect timeout, is a
    :class:`ScenarioError` naming ``scheduler``."""
    check_scheduler(scheduler)  # (these three before anything is written)
    check_workers(workers, scheduler)
    digests = sweep.digests if len(sweep.digests) == len(sweep.points) else \
        _digests(sweep.scenario, sweep.common, sweep.points)  # (a sweep made by hand)
    out = sweep.output
    (out / "points").mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "sweep.json", json.dumps(
        {"scenario": sweep.scenario, "set": sweep.common, "points": list(sweep.points)},
        indent=1))
    folders = [out / "points" / f"p{i:04d}" for i in range(len(sweep.points))]
    todo = [i for i, (p, f, d) in enumerate(zip(sweep.points, folders, digests, strict=True))
            if not _is_done(f, {**sweep.common, **p}, d)]
    # done before, but with another scenario or other overrides: rerun
    changed = sum(_status(folders[i]).get("status") == "done" for i in todo)
    n_total, n_done = len(sweep.points), len(sweep.points) - len(todo)
    if progress:
        print(f"sweep: {n_total} points, {n_done} already done, {len(todo)} to run"
              + (f" ({changed} point{'s' * (changed != 1)} changed since the last run)"
                 if changed else ""), file=sys.stderr)
    if todo:
        from dask.distributed import as_completed

        client, cluster = _client(scheduler, workers)
        futures = {}
        interrupted = False
        if progress:
            link = dashboard_address(client)
            print(f"sweep: Dask dashboard at {link}" if link else
                  "sweep: no Dask dashboard (pip install bokeh for one)", file=sys.stderr)
            if not cache_is_warm():
                print(f"sweep: numba's cache looks cold: a worker's first points may take "
                      f"~{STARTUP_COLD:.0f} s longer (compiling the kernels, once per "
                      "machine)", file=sys.stderr)
        try:
            futures = {client.submit(run_points, sweep.scenario,
                                     [({**sweep.common, **sweep.points[i]}, str(folders[i]))
                                      for i in chunk], pure=False): chunk
                       for chunk in _chunks(todo, workers)}
            for fut in as_completed(futures):
                for i, st in zip(futures[fut], fut.result(), strict=True):
                    n_done += 1
                    if progress:
                        print(f"  [{n_done}/{n_total}] p{i:04d} {st['status']} "
                              f"({st['seconds']:.1f} s) {_label(sweep.points[i])}"
                              + (f": {st['error']}" if st["error"] else ""),
                              file=sys.stderr)
        except KeyboardInterrupt:
            interrupted = True
            _close_quietly(client, cluster, futures)
            try:  # the table of what is done (the points not done say "missing")
                write_table(sweep, folders)
            except Exception:  # noqa: BLE001 - the interrupt is what is reported
                pass
            raise
        finally:
            if not interrupted:
                client.close()
                if cluster is not None:
                    cluster.close()
    return write_table(sweep, folders)


def write_table(sweep: Sweep, folders: list[Path]) -> Path:
    """The tidy table: one row per point and output time."""
    cols = sweep.columns
    header = ["point", "status", *cols, "t", "x", "y", "z", "d3x", "d3y", "d3z",
              "length", "alignment", "curvature", "torsion", "error"]
    path = sweep.output / "table.csv"
    tmp = path.with_name(".table.csv.tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for i, (p, f) in enumerate(zip(sweep.points, folders, strict=True)):
            st_file = f / "status.json"
            st = json.loads(st_file.read_text()) if st_file.is_file() else {"status": "missing"}
            vals = [p.get(k, "") for k in cols]
            if st["status"] != "done":
                w.writerow([f"p{i:04d}", st["status"], *vals, *[""] * 11, st.get("error", "")])
                continue
            with open(f / "tip.csv") as a, open(f / "metrics.csv") as b:
                tips = list(csv.reader(a))[1:]
                mets = list(csv.reader(b))[1:]
            for tip, met in zip(tips, mets, strict=False):
                w.writerow([f"p{i:04d}", "done", *vals, *tip, *met[1:], ""])
    tmp.replace(path)
    return path

