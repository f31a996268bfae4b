"""The run folder: ``scenario.toml``, ``tip.csv``, ``metrics.csv``, ``mechanics.csv``,
``equilibrium.csv``, ``events.json``, ``rod.pvd`` (and ``tissue.pvd`` in fem mode),
written by an observer of the time loop, and read back by :func:`load_run`.

Rows are flushed and VTK files written atomically as the run goes, so that a run that is
killed keeps every output time it finished.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import xml.etree.ElementTree as ET
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from coupling import (
    EQUILIBRIUM_LOG,
    Frame,
    Result,
    Scenario,
    ScenarioError,
    Simulation,
    contact_summary,
    stem_grid,
)
from coupling import output_times as _output_times
from tissue import TissueError

from ._options import check_not_empty
from ._scenario_io import load_scenario, plain_name, scenario_to_toml, tomllib
from ._vtk import (
    atomic_write_text,
    encode_cells,
    encode_point_data,
    exact_text,
    read_pvd,
    read_vtp_frame,
    read_vtu,
    write_pvd,
    write_vtp_polyline,
    write_vtu,
)

__all__ = ["RunWriter", "check_run_folder", "is_run_file", "load_run", "prepare_run_folder",
           "read_tissue_frame", "release_run_folder", "tissue_frames", "write_tissue"]

# what a run writes into its folder (removed before a run that overwrites it)
_RUN_FILES = ("tip.csv", "metrics.csv", "mechanics.csv", "equilibrium.csv", "events.json",
              "warnings.json", "rod.pvd", "tissue.pvd", "status.json")
_RUN_FRAMES = (("rod", "rod_*.vtp"), ("tissue", "tissue_*.vtu"))
_RUN_FOLDERS = ("plots", "render")  # written from a run by tropism plot / render
# tropism export's default files, RUN/<plain name>.<suffix> (tropism._export.FORMATS)
EXPORT_SUFFIXES = (".nc", ".csv", ".parquet")
# temporary files of the atomic writes (tropism._vtk): ".NAME.tmpPID" and ".STEM.tmpPID.vtu"
_TEMPORARY = re.compile(r"^\..+\.tmp(\d+)(\.\w+)?$")


def _alive(pid: int) -> bool:
    """Whether a process ``pid`` exists (its temporary files may be in use)."""
    if pid == os.getpid():
        return False  # ours from an earlier run in this process: finished
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True  # someone else's process, or no way to tell: keep its files
    return True


def remove_stale_temporaries(folder: Path) -> list[Path]:
    """Remove the temporary files killed runs left in ``folder`` and its ``rod/`` and
    ``tissue/`` (``.rod.pvd.tmp1234``: written by a process that no longer exists)."""
    removed = []
    for d in (folder, folder / "rod", folder / "tissue"):
        if not d.is_dir():
            continue
        for f in d.iterdir():
            m = _TEMPORARY.match(f.name)
            if m and f.is_file() and not _alive(int(m.group(1))):
                f.unlink(missing_ok=True)
                removed.append(f)
    return removed


# A run holds its folder by this file, holding its process id: a second run into the
# folder while the first is alive is refused (two runs interleaved their files).
_LOCK = ".tropism-run.lock"


def _hold(outdir: Path) -> None:
    """Take ``outdir`` for this process (``_LOCK``), or refuse it if a live process
    holds it; a lock whose process is gone (a killed run) is taken over."""
    outdir.mkdir(parents=True, exist_ok=True)
    lock = outdir / _LOCK
    for _ in range(3):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            try:
                pid = int(lock.read_text().strip() or "0")
            except (OSError, ValueError):
                pid = 0
            if pid > 0 and _alive(pid):
                raise ScenarioError(str(outdir), f"is in use by another run (process {pid}): "
                                                 "wait for it to end, or choose another "
                                                 "folder") from None
            lock.unlink(missing_ok=True)  # a killed run's, or this process's earlier one
            continue
        with os.fdopen(fd, "w") as f:
            f.write(str(os.getpid()))
        return
    raise ScenarioError(str(outdir), "could not be taken for the run (another run is "
                                     "starting in it)")


def is_run_file(outdir: Path, path: Path) -> bool:
    """Whether ``path`` is one of the files a run wrote into ``outdir`` (its
    ``scenario.toml``, csv and json outputs, ``.pvd`` indexes, frames), which an export
    must not write over."""
    try:
        rel = path.resolve().relative_to(outdir.resolve())
    except ValueError:
        return False
    if len(rel.parts) == 1:
        return rel.name in (*_RUN_FILES, "scenario.toml", _LOCK)
    return rel.parts[0] in {sub for sub, _ in _RUN_FRAMES}


def release_run_folder(outdir: str | Path) -> None:
    """Give up ``outdir`` (its ``_LOCK``, if this process holds it): at a run's end."""
    lock = Path(outdir) / _LOCK
    try:
        if lock.read_text().strip() == str(os.getpid()):
            lock.unlink(missing_ok=True)
    except OSError:
        pass


def check_run_folder(outdir: str | Path, overwrite: bool = False) -> Path:
    """Refuse ``outdir`` as a run folder, changing nothing, if it is not a folder or
    holds a previous run (its ``scenario.toml``) and not ``overwrite``: called before a
    run's set-up, so that a scenario refused there leaves the previous run whole.

    Raises
    ------
    ScenarioError
        Naming the folder.
    """
    outdir = Path(outdir)
    if outdir.exists() and not outdir.is_dir():
        raise ScenarioError(str(outdir), "exists and is not a folder")
    if (outdir / "scenario.toml").exists() and not overwrite:
        raise ScenarioError(str(outdir), "holds a previous run (scenario.toml): rerun with "
                                         "--overwrite (simulate(..., overwrite=True)) to "
                                         "replace it, or choose another folder")
    return outdir


def prepare_run_folder(outdir: str | Path, overwrite: bool = False) -> Path:
    """Make ``outdir`` ready for a run: refuse it as :func:`check_run_folder` does, then
    clear a previous run's outputs (csv, json, frames, plots, renders, the default
    exports) and the temporary files of killed runs.

    The folder is then held for this process until :func:`release_run_folder`.

    Raises
    ------
    ScenarioError
        Naming the folder: not a folder, a previous run's without ``overwrite``, or one
        a live run holds.
    """
    outdir = check_run_folder(outdir, overwrite=True)  # a folder, or none yet
    _hold(outdir)  # (until release_run_folder, at the run's end)
    try:  # the previous run judged under the hold: a run that ended meanwhile left one
        check_run_folder(outdir, overwrite)
    except ScenarioError:
        release_run_folder(outdir)
        raise
    previous = (outdir / "scenario.toml").exists()
    if previous:
        for f in _default_exports(outdir):
            f.unlink(missing_ok=True)
        for name in _RUN_FILES:
            (outdir / name).unlink(missing_ok=True)
        for sub, pattern in _RUN_FRAMES:
            if (outdir / sub).is_dir():
                for f in (outdir / sub).glob(pattern):
                    f.unlink(missing_ok=True)
        for sub in _RUN_FOLDERS:
            if (outdir / sub).is_dir():
                shutil.rmtree(outdir / sub)
    remove_stale_temporaries(outdir)
    return outdir


def _default_exports(outdir: Path) -> list[Path]:
    """The files ``tropism export`` writes into the previous run's folder by default,
    named after its scenario (none when its ``scenario.toml`` does not read)."""
    try:
        name = tomllib.loads((outdir / "scenario.toml").read_text("utf-8"))["name"]
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, KeyError, TypeError):
        return []
    if not isinstance(name, str):
        return []
    stem = plain_name(name)
    return [outdir / f"{stem}{suffix}" for suffix in EXPORT_SUFFIXES
            if not is_run_file(outdir, outdir / f"{stem}{suffix}")]


def _row(values) -> str:
    """A CSV row of floats, each exact (:func:`tropism._vtk.exact_text`)."""
    return ",".join(exact_text(v) for v in values) + "\n"


class RunWriter:
    """Writes one run folder incrementally: an observer of :class:`coupling.Simulation`.

    Parameters
    ----------
    outdir
        The run folder (created).
    scenario
        The scenario (written resolved to ``scenario.toml`` at once).
    """

    def __init__(self, outdir: str | Path, scenario: Scenario):
        self.outdir = Path(outdir)
        self.outdir.mkdir(parents=True, exist_ok=True)
        self.vtk = scenario.output.vtk
        atomic_write_text(self.outdir / "scenario.toml", scenario_to_toml(scenario))
        self._tip = open(self.outdir / "tip.csv", "w", buffering=1)
        self._tip.write("t,x,y,z,d3x,d3y,d3z\n")
        self._met = open(self.outdir / "metrics.csv", "w", buffering=1)
        self._met.write("t,length,alignment,curvature,torsion\n")
        self._pvd: list[tuple[float, str]] = []
        self._mech = None
        self._log = None
        self._logged = 0  # entries of the equilibrium log written to equilibrium.csv
        self._n_events = 0
        self._n_warnings = 0
        self._tissue_pvd: list[tuple[float, str]] = []
        # the tissue frames are VTK frames too: output.vtk = false writes none (they are
        # listed against rod.pvd's output times, and plot and render need rod.pvd)
        self.tissue = (self.vtk and scenario.output.tissue
                       and scenario.transport.model == "fem")
        # tissue frames are compressed on one writer thread (zlib releases the GIL) while
        # the run goes on; at most one frame is in flight, and close() waits for it
        self._writer: ThreadPoolExecutor | None = None
        self._pending = None
        self.stations = scenario.output.tissue_stations
        self._tissue_calls = 0
        # at most output.tissue_frames 3D frames over the run (they are large): every k-th
        # output time from t = 0, and the last (renders and plots default to it: a last
        # frame before the end showed an earlier state as the run's last)
        n_out = len(_output_times(scenario.time.end, scenario.time.output_interval))
        frames = scenario.output.tissue_frames
        self._n_out = n_out
        self.tissue_every = (n_out if frames == 1 else
                             max(1, math.ceil((n_out - 1) / (frames - 1))))
        self.radius = scenario.rod.radius
        if self.vtk:
            (self.outdir / "rod").mkdir(exist_ok=True)

    # -- the observer -------------------------------------------------------------------

    def output(self, sim: Simulation, frame: Frame) -> None:
        """Everything of one output time."""
        self.write(frame)
        if sim.mechanics.loaded:
            self.write_mechanics(frame.t, sim.mechanics.last)
            self.write_log(sim.mechanics.log)
        self.write_events(sim.events)
        self.write_warnings(sim.guard.warnings)
        if sim.sources and self.tissue_due():
            st = self.stations_of(frame.shape)
            self.write_tissue(frame.t, sim.growth_field.section_mesh, frame.shape, st,
                              sim.tissue_fields(frame, st))

    def close(self, sim=None, result=None) -> None:
        if sim is not None:  # the log's last entry, at the end time; a last event
            if sim.mechanics.loaded:
                self.write_log(sim.mechanics.log)
            self.write_events(sim.events)
            self.write_warnings(sim.guard.warnings)
        try:
            self._wait_tissue()
        finally:
            if self._writer is not None:
                self._writer.shutdown(wait=True)
                self._writer = None
        self._tip.close()
        self._met.close()
        for f in (self._mech, self._log):
            if f is not None:
                f.close()

    # -- the files ----------------------------------------------------------------------

    def write(self, frame: Frame) -> None:
        """A row of ``tip.csv`` and ``metrics.csv``, and a ``rod/rod_NNNNN.vtp``."""
        t, shape, m = frame.t, frame.shape, frame.metrics
        r, d3 = shape.r[-1], shape.R[-1][:, 2]
        self._tip.write(_row((t, *r, *d3)))
        self._met.write(_row((t, m.length, m.alignment, m.curvature, m.torsion)))
        if self.vtk:
            k = len(self._pvd)
            name = f"rod/rod_{k:05d}.vtp"
            write_vtp_polyline(
                self.outdir / name,
                shape.r,
                {
                    "S": shape.S,
                    "s": shape.s,
                    "u": frame.u,
                    "uhat": frame.uhat,
                    "gamma": frame.gamma,
                    "kappa": frame.kappa,
                    "tau": frame.tau,
                    "d1": shape.R[:, :, 0],
                    "d2": shape.R[:, :, 1],
                    "d3": shape.R[:, :, 2],
                    "radius": np.full(shape.S.size, self.radius),
                },
                field_data={"TimeValue": t},
            )
            self._pvd.append((t, name))
            write_pvd(self.outdir / "rod.pvd", self._pvd)

    def tissue_due(self) -> bool:
        """Whether this output time gets a tissue frame (every ``tissue_every``-th from the
        first, and the last; only the last with ``output.tissue_frames = 1``)."""
        if not self.tissue:
            return False
        self._tissue_calls += 1
        i = self._tissue_calls - 1
        if i == self._n_out - 1:
            return True
        return self.tissue_every < self._n_out and i % self.tissue_every == 0

    def stations_of(self, shape) -> np.ndarray:
        n = shape.S.size
        return np.unique(np.linspace(0, n - 1, min(n, self.stations)).round().astype(int))

    def write_tissue(self, t: float, section, shape, stations: np.ndarray,
                     fields: dict) -> None:
        """``tissue.pvd`` and ``tissue/tissue_NNNNN.vtu``: the 3D stem in its current shape
        with ``fields`` ``(len(stations), n_dofs)`` on the sections of ``stations``."""
        (self.outdir / "tissue").mkdir(exist_ok=True)
        self._wait_tissue()  # the previous frame written (and its error, if any, raised)
        name = f"tissue/tissue_{len(self._tissue_pvd):05d}.vtu"
        args = (self.outdir / name, np.stack([section.x1, section.x2], 1),
                np.array(section.mesh.t.T), shape, np.array(stations),
                {k: np.array(v) for k, v in fields.items()})
        if self._writer is None:
            self._writer = ThreadPoolExecutor(max_workers=1, thread_name_prefix="tissue")
        self._pending = self._writer.submit(self._write_tissue_frame, t, name, args)

    def _write_tissue_frame(self, t: float, name: str, args) -> None:
        """On the writer thread: the frame, then ``tissue.pvd`` listing it (so the pvd
        never names a frame not yet complete)."""
        write_tissue(*args, t=t)
        self._tissue_pvd.append((t, name))
        every = ("every output time of rod.pvd" if self.tissue_every == 1 else
                 "the last output time of rod.pvd" if self.tissue_every >= self._n_out else
                 f"every k-th output time of rod.pvd from t = 0, k = {self.tissue_every}, "
                 "and the last")
        write_pvd(self.outdir / "tissue.pvd", self._tissue_pvd,
                  note=f"tissue frames at {every} (output.tissue_frames)")

    def _wait_tissue(self) -> None:
        pending, self._pending = self._pending, None
        if pending is not None:
            pending.result()

    def write_mechanics(self, t: float, st) -> None:
        """``mechanics.csv``: equilibrium residual, Newton iterations and the contact
        (the strongest contact's ``S`` and force; all contacts' count, ``S`` range, total
        force and winding angle about the pole), one row per output time."""
        if self._mech is None:
            self._mech = self._csv("mechanics.csv")
        row = (t, *contact_summary(st))
        self._mech.write(_row(row))

    def write_log(self, log: list[tuple]) -> None:
        """``equilibrium.csv``: the equilibrium log (``Result.equilibrium``, the columns of
        ``mechanics.csv``), a row per accepted step (the equilibrium at its start) and one
        at the end time; the entries of ``log`` not yet written are appended."""
        if self._log is None:
            self._log = self._csv("equilibrium.csv")
        for row in log[self._logged:]:
            self._log.write(_row(row))
        self._logged = len(log)

    def _csv(self, name: str):
        """A line-buffered CSV file of the run folder with the equilibrium log's header."""
        f = open(self.outdir / name, "w", buffering=1)
        f.write(",".join(EQUILIBRIUM_LOG) + "\n")
        return f

    def write_warnings(self, warned: list) -> None:
        """``warnings.json``: the run's resolution warnings so far, one line each
        (:attr:`Result.warnings`; rewritten when one is added, none without any)."""
        if len(warned) != self._n_warnings:
            atomic_write_text(self.outdir / "warnings.json", json.dumps(list(warned),
                                                                        indent=1))
            self._n_warnings = len(warned)

    def write_events(self, events: list) -> None:
        """``events.json``: contact events so far (rewritten when one is added)."""
        if len(events) != self._n_events:
            atomic_write_text(self.outdir / "events.json", json.dumps(events, indent=1))
            self._n_events = len(events)


def write_tissue(path, section_points, triangles, shape, stations,
                 fields: dict[str, np.ndarray], t: float | None = None) -> None:
    """``tissue_NNNNN.vtu``: the 3D stem in its current shape.

    Parameters
    ----------
    path
        The ``.vtu`` file.
    section_points, triangles
        The section mesh: nodes ``(n_sec, 2)`` in the principal axes, triangles ``(m, 3)``.
    shape
        The rod (:class:`rod.RodShape`).
    stations
        Rod nodes carrying a section, ``(k,)`` increasing.
    fields
        Point data given on the sections, ``(k, n_sec)`` each (``g``, ``auxin_<type>``).
    t
        The time, written as the field data ``TimeValue`` (as ParaView reads it).

    Besides ``fields`` every point carries ``S`` (the material arc length of its section)
    and ``x1, x2`` (its coordinates in the section's principal axes, along ``d1, d2``),
    so that a section or a half of the stem can be cut out by value.
    """
    pts, wedges = stem_grid(section_points, triangles, shape, stations)
    data = {name: np.asarray(v).reshape(-1) for name, v in fields.items()}
    x = np.ascontiguousarray(section_points, dtype=float)
    S = np.ascontiguousarray(np.asarray(shape.S, dtype=float)[stations])
    cells, static = _tissue_static(x, S, wedges)
    write_vtu(path, pts, cells, "wedge", {**data, **static}, compact=True,
              field_data=None if t is None else {"TimeValue": t})


# (section nodes, stations' S, wedges, encoded) of the last frame written: a run's
# frames share them (the encoding of 0.6 MB of cells and coordinates, hashed each frame
# by _zlib_base64's cache before, ~1 ms of a ~6 ms frame)
_STATIC: list = [None]


def _tissue_static(x: np.ndarray, S: np.ndarray, wedges: np.ndarray):
    """The encoded arrays of :func:`write_tissue` that are the same in every frame of a
    run: the cells and the point data ``S``, ``x1``, ``x2``. ``wedges`` is
    :func:`~coupling.stem_grid`'s cached read-only array, the same object for the same
    mesh and stations (kept here, so that its identity stays its own)."""
    last = _STATIC[0]
    if (last is not None and last[2] is wedges and np.array_equal(last[0], x)
            and np.array_equal(last[1], S)):
        return last[3]
    n_sec = x.shape[0]
    static = {"S": np.repeat(S, n_sec), "x1": np.tile(x[:, 0], S.size),
              "x2": np.tile(x[:, 1], S.size)}
    encoded = (encode_cells(wedges, "wedge", compact=True),
               {k: encode_point_data(k, v, compact=True) for k, v in static.items()})
    _STATIC[0] = (x.copy(), S.copy(), wedges, encoded)
    return encoded


def load_run(outdir: str | Path) -> Result:
    """Read a run folder back into a :class:`~coupling.Result` (from ``scenario.toml``,
    ``metrics.csv`` and the ``rod.pvd`` series; needs ``output.vtk = true``), with its
    contact events (``events.json``) and, with loads, its equilibrium log
    (``equilibrium.csv``).

    The output times are those ``rod.pvd`` lists (``N``). Every per-time CSV is checked
    against them: ``tip.csv`` and ``metrics.csv`` must hold ``N`` or ``N + 1`` rows,
    ``mechanics.csv`` (with loads) ``N - 1`` or ``N``, and their first ``N`` rows (those
    there) the times of ``rod.pvd``. That is what the writer leaves at any moment: per
    output time it appends the rows of ``tip.csv`` and ``metrics.csv``, writes the frame,
    lists it in ``rod.pvd``, then appends the row of ``mechanics.csv``, so a run killed
    between two of these (SIGKILL, Ctrl-C) is read back with its ``N`` finished output
    times; a last row without its newline (cut mid-write) is not counted. Anything else
    (fewer rows, more, a row that is not numbers, other times: a file truncated, edited
    or from another run) is refused naming the file and both counts. Each rod frame must
    be this run's at the time rod.pvd lists it: its arrays, ``rod.nodes`` points, its
    own ``TimeValue`` that time, and its last node the tip ``tip.csv`` holds then; else
    it (or ``tip.csv``) is refused by name.

    Raises
    ------
    ScenarioError
        Naming the folder (no ``scenario.toml``, no ``rod.pvd``, a file that cannot be
        read) or the CSV file that does not match ``rod.pvd``.
    """
    if not isinstance(outdir, str | os.PathLike):
        raise TypeError(f"load_run takes a run folder's path, got {outdir!r}")
    check_not_empty(outdir, "outdir", "name the run folder")
    outdir = Path(outdir)
    if not (outdir / "scenario.toml").is_file():
        raise ScenarioError(str(outdir), "is not a run folder (no scenario.toml)")
    if not (outdir / "rod.pvd").is_file():
        raise ScenarioError(str(outdir), "has no rod.pvd (run with output.vtk = true)")
    sc = load_scenario(outdir / "scenario.toml")
    try:
        return _read_frames(outdir, sc)
    except ScenarioError:
        raise  # names its file already
    except (ET.ParseError, OSError, ValueError, KeyError, IndexError, TypeError) as err:
        # a file edited, truncated or from elsewhere: the folder is named, not a traceback
        raise ScenarioError(str(outdir), f"its run files cannot be read ({type(err).__name__}: "
                                         f"{err})") from None


# The per-time CSV files (RunWriter.output writes, per output time: the rows of tip.csv
# and metrics.csv, the rod frame, rod.pvd listing it, the row of mechanics.csv) with their
# header and the rows a run killed at any moment leaves for the N times rod.pvd lists,
# (N + first, N + last); a file marked optional is written with loads only.
_PER_TIME = {
    "tip.csv": (("t", "x", "y", "z", "d3x", "d3y", "d3z"), (0, 1), False),
    "metrics.csv": (("t", "length", "alignment", "curvature", "torsion"), (0, 1), False),
    "mechanics.csv": (EQUILIBRIUM_LOG, (-1, 0), True),
}
# a CSV row's time and rod.pvd's are the same float printed to 12 digits by the writer:
# they agree to this fraction of the run's span (as an option's time does, _options)
_TIME_TOL = 1e-9


def _read_frames(outdir: Path, sc: Scenario) -> Result:
    pvd = outdir / "rod.pvd"
    try:
        entries = read_pvd(pvd)
    except (ET.ParseError, OSError, ValueError) as err:
        raise ScenarioError(str(pvd), f"cannot be read ({type(err).__name__}: {err})") \
            from None
    if not entries:
        raise ScenarioError(str(pvd), "cannot be read: it lists no output time")
    t = np.array([e[0] for e in entries])
    tol = _TIME_TOL * max(float(t[-1] - t[0]), 1.0)
    frames = [_rod_frame(outdir / f, ti, sc.rod.nodes, tol) for ti, f in entries]
    data = {k: np.array([d[k] for _, d in frames]) for k in _ROD_ARRAYS}
    R = np.stack([data["d1"], data["d2"], data["d3"]], axis=-1)
    tables = {name: _read_per_time(outdir / name, t) for name in _PER_TIME}
    _check_tips(outdir / "tip.csv", tables["tip.csv"], frames)
    met = tables["metrics.csv"]
    return Result(
        scenario=sc, t=t, S=data["S"][0], s=data["s"], r=np.array([p for p, _ in frames]),
        R=R, u=data["u"], uhat=data["uhat"], gamma=data["gamma"], kappa=data["kappa"],
        tau=data["tau"],
        metrics={k: met[:, i + 1] for i, k in enumerate(("length", "alignment",
                                                          "curvature", "torsion"))},
        outdir=outdir, equilibrium=_read_equilibrium(outdir / "equilibrium.csv"),
        events=_read_list(outdir / "events.json", dict, "events"),
        warnings=_read_list(outdir / "warnings.json", str, "warnings"),
    )


# the point data of a rod frame (RunWriter.output) that load_run reads
_ROD_ARRAYS = ("S", "s", "d1", "d2", "d3", "u", "uhat", "gamma", "kappa", "tau")


def _rod_frame(path: Path, t: float, nodes: int, tol: float):
    """The points and point data of the rod frame ``path`` that rod.pvd lists at ``t``,
    refused naming it unless it is a frame of this run's: its arrays, ``nodes`` points
    (scenario.toml's ``rod.nodes``) and its own time (``TimeValue``) that time."""
    try:
        points, data, field = read_vtp_frame(path)
    except (ET.ParseError, OSError, ValueError, KeyError, AttributeError, TypeError) as err:
        raise ScenarioError(str(path), f"cannot be read as a rod frame ({type(err).__name__}: "
                                       f"{err})") from None
    missing = [k for k in _ROD_ARRAYS if k not in data]
    if missing:
        raise ScenarioError(str(path), f"has no point data {missing[0]!r}: not a rod frame "
                                       "of this project's")
    if points.shape != (nodes, 3) or any(len(data[k]) != nodes for k in _ROD_ARRAYS):
        raise ScenarioError(str(path), f"has {len(points)} points where scenario.toml has "
                                       f"rod.nodes = {nodes}: damaged, or from another run")
    own = field.get("TimeValue")
    if own is not None and not (own.size == 1 and abs(float(own[0]) - t) <= tol):
        shown = f"{float(own[0]):.12g}" if own.size == 1 else repr(own.tolist())
        raise ScenarioError(str(path), f"is the frame of t = {shown} (its TimeValue) where "
                                       f"rod.pvd lists it at t = {t:.12g}: not this time's "
                                       "frame")
    return points, data


def _check_tips(path: Path, rows: np.ndarray, frames) -> None:
    """tip.csv's tip (x, y, z, d3; 12 significant digits in older folders) must be each rod
    frame's last node: a frame of the same size and times from another run is refused,
    naming ``path`` and the time."""
    for i, (points, data) in enumerate(frames):
        tip = np.concatenate([points[-1], data["d3"][-1]])
        scale = max(float(np.max(np.abs(points))), 1.0)
        if not np.all(np.abs(rows[i, 1:] - tip) <= 1e-9 * scale):
            raise ScenarioError(str(path), f"line {i + 2} (t = {rows[i, 0]:.12g}) is not the "
                                           "tip of the rod frame rod.pvd lists then: the "
                                           "frames are from another run, or damaged")


def _read_per_time(path: Path, t: np.ndarray) -> np.ndarray | None:
    """The rows of a per-time CSV (:data:`_PER_TIME`) for the output times ``t`` of
    rod.pvd (``None``: an optional file that is not there); refused naming ``path``
    unless its rows are what the writer leaves (:func:`load_run`)."""
    header, (first, last), optional = _PER_TIME[path.name]
    if optional and not path.is_file():
        return None
    rows = _read_csv(path, header)
    n, k = len(t), len(rows)
    if not n + first <= k <= n + last:
        allowed = " or ".join(str(n + d) for d in range(first, last + 1) if n + d >= 0)
        raise ScenarioError(str(path), f"has {k} rows for the {n} output times of rod.pvd "
                                       f"(a run leaves {allowed}, even one killed "
                                       "mid-write): damaged, or from another run")
    m = min(k, n)
    tol = _TIME_TOL * max(float(t[-1] - t[0]), 1.0)
    bad = np.flatnonzero(~(np.abs(rows[:m, 0] - t[:m]) <= tol))
    if bad.size:
        i = int(bad[0])
        raise ScenarioError(str(path), f"line {i + 2} is at t = {rows[i, 0]:.12g} where "
                                       f"rod.pvd has t = {t[i]:.12g}: its rows are not this "
                                       "run's output times")
    return rows[:n]


def _read_csv(path: Path, header) -> np.ndarray:
    """The numbers of a CSV the run writes, ``(rows, len(header))``, refused naming
    ``path`` if its header is not ``header`` or a row is not that many numbers; a last
    row without its newline (a killed run's, cut mid-write) is dropped."""
    text = path.read_text()
    lines = text.splitlines()
    if lines and not text.endswith("\n"):
        lines.pop()  # a row a killed run left half written
    if not lines or lines[0].split(",") != list(header):
        raise ScenarioError(str(path), f"does not start with the header {','.join(header)}")
    rows = []
    for i, line in enumerate(lines[1:], 1):
        if not line:
            continue  # (an empty line is no row)
        try:
            row = [float(v) for v in line.split(",")]
        except ValueError:
            row = []
        if len(row) != len(header):
            shown = line if len(line) <= 40 else line[:37] + "..."
            raise ScenarioError(str(path), f"line {i + 1} is not {len(header)} numbers: "
                                           f"{shown!r}")
        rows.append(row)
    return np.array(rows, dtype=float).reshape(-1, len(header))


# -- the tissue frames (fem mode), read by plot --section and render ----------------------

# point data every tissue frame carries (write_tissue), besides one auxin_<type> or more
_TISSUE_ARRAYS = ("S", "x1", "x2", "g")


def tissue_frames(outdir: str | Path | None) -> tuple[np.ndarray, list[Path]] | None:
    """The tissue frames of a run folder (fem mode): the times and the files
    ``tissue.pvd`` lists, or ``None`` without a ``tissue.pvd`` (a closed-form run, one with
    ``output.tissue`` or ``output.vtk`` false, a run in memory: ``outdir`` ``None``).

    Raises
    ------
    ScenarioError
        Naming ``tissue.pvd`` if it cannot be read or lists no frame, or naming a frame it
        lists that is not there.
    """
    if outdir is None or not (Path(outdir) / "tissue.pvd").is_file():
        return None
    pvd = Path(outdir) / "tissue.pvd"
    try:
        entries = read_pvd(pvd)
    except (ET.ParseError, OSError, ValueError) as err:
        raise ScenarioError(str(pvd), f"cannot be read ({type(err).__name__}: {err})") \
            from None
    if not entries:
        raise ScenarioError(str(pvd), "lists no tissue frame")
    files = [Path(outdir) / f for _, f in entries]
    for f in files:
        if not f.is_file():
            raise ScenarioError(str(f), "is listed in tissue.pvd but is not there (the run "
                                        "folder is incomplete)")
    return np.array([t for t, _ in entries]), files


def read_tissue_frame(path: str | Path, n_points: int | None = None):
    """One tissue frame (``tissue/tissue_NNNNN.vtu``) as a ``meshio.Mesh``, checked: the
    wedge cells of the 3D stem, the point data ``S, x1, x2, g`` and ``auxin_<type>`` on
    every point, the same number of points on every section (and ``n_points`` in all,
    when given: the run's other frames').

    meshio's cell order is its own: the wedges come back as meshio orders them (gmsh's
    prism, nodes ``0, 2, 1, 3, 5, 4`` of VTK's).

    Raises
    ------
    ScenarioError
        Naming the file: it cannot be read (missing, truncated, damaged: meshio's prints
        and exit are caught, :func:`~tropism._vtk.read_vtu`) or is not a tissue frame.
    """
    try:
        mesh = read_vtu(path)
    except TissueError as err:
        raise ScenarioError(err.key, err.detail) from None
    pd = mesh.point_data
    missing = [k for k in _TISSUE_ARRAYS if k not in pd]
    if not any(k.startswith("auxin_") for k in pd):
        missing.append("auxin_<type>")
    if missing:
        raise ScenarioError(str(path), f"has no {', '.join(missing)} point data: not a "
                                       "tissue frame of this version of tropism (run it "
                                       "again)")
    n = len(mesh.points)
    wedges = mesh.cells_dict.get("wedge")
    S = np.asarray(pd["S"])
    levels, per = np.unique(S, return_counts=True)
    why = None
    if any(np.shape(v)[:1] != (n,) for v in pd.values()):
        why = "point data of another length than its points"
    elif wedges is None or len(wedges) == 0 or np.shape(wedges)[1:] != (6,):
        why = "no wedge cells"
    elif wedges.min() < 0 or wedges.max() >= n:
        why = "cells naming points it does not have"
    elif (len(levels) < 2 or np.any(per != per[0]) or len(wedges) % (len(levels) - 1)
          or wedges[: len(wedges) // (len(levels) - 1), :3].max() >= per[0]):
        why = "sections of unequal sizes"
    elif n_points is not None and n != n_points:
        why = f"{n} points where the run's other tissue frames have {n_points}"
    if why:
        raise ScenarioError(str(path), f"is not a tissue frame of this run ({why})")
    return mesh


def _read_equilibrium(path: Path) -> dict[str, np.ndarray] | None:
    """The equilibrium log of ``equilibrium.csv`` as columns (``None`` without the file:
    a run without loads)."""
    if not path.is_file():
        return None
    log = _read_csv(path, EQUILIBRIUM_LOG)
    return {k: log[:, i] for i, k in enumerate(EQUILIBRIUM_LOG)}


def _read_list(path: Path, item: type, what: str) -> list:
    """The JSON list of ``item`` in ``path`` (none without the file): the contact events
    of ``events.json`` (dicts), the resolution warnings of ``warnings.json`` (strings)."""
    if not path.is_file():
        return []
    entries = json.loads(path.read_text())
    if not isinstance(entries, list) or not all(isinstance(e, item) for e in entries):
        raise ValueError(f"{path.name}: not a list of {what}")
    return entries
