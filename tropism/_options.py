"""Checks of the options of a plot or a render of a run (a time, a material point, the
picture's size, the movie's rate and frames) and of the paths every command reads and
writes, each refused with a :class:`~coupling.ScenarioError` naming the option: one line
and exit status 2 at the command line, never a silent fallback to the nearest frame or a
hang in VTK."""

from __future__ import annotations

import functools
import math
import os
from pathlib import Path

import numpy as np

from coupling import ScenarioError

__all__ = ["MAX_SIDE", "check_count", "check_material_points", "check_not_empty",
           "check_output_folder", "check_output_file", "check_size", "check_times",
           "file_problem", "finite", "output_target", "takes_result"]

# The largest side of a picture: 4096 x 4096 RGB is 50 MB per frame held in memory (a
# render's peak is ~280 MB at 800 x 600); the smallest that fits the title and colour bar.
MAX_SIDE, MIN_SIDE = 4096, 16


def finite(key: str, v, what: str = "", error: type[ScenarioError] = ScenarioError) -> float:
    """``v`` as a finite float, or ``error(key, ...)`` saying what it is (``what``: the
    part of ``key`` it is, e.g. a fit parameter's "lower bound")."""
    name = f"{what} " if what else ""
    if isinstance(v, str | bytes | bool):  # (float("0.5") and float(True) would take them,
        raise error(key, f"{name}must be a number, got {v!r}")  # as scenarios do not)
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise error(key, f"{name}must be a number, got {v!r}") from None
    if not math.isfinite(x):
        raise error(key, f"{name}must be finite, got {v!r}")
    return x


def check_times(res, key: str, times) -> None:
    """Every time of ``times`` (a number or a sequence; ``None`` passes) finite and within
    the run's output times (to 1e-9 of its span: times printed with a few digits)."""
    if times is None:
        return
    t0, t1 = float(res.t[0]), float(res.t[-1])
    tol = 1e-9 * max(t1 - t0, 1.0)
    one = isinstance(times, str) or np.ndim(times) == 0  # (a 0-d array has __len__)
    for v in ([times] if one else times):
        x = finite(key, v)
        if not t0 - tol <= x <= t1 + tol:
            raise ScenarioError(key, f"{x:g} is outside the run's output times "
                                     f"[{t0:g}, {t1:g}]")


def check_material_points(res, key: str, points) -> None:
    """Every material point ``S`` finite and on the stem, ``0 <= S <= L``."""
    if points is None:
        return
    L = float(res.S[-1])
    for v in points:
        x = finite(key, v)
        if not 0.0 <= x <= L * (1 + 1e-12):
            raise ScenarioError(key, f"S = {x:g} is not on the stem (0 <= S <= {L:g})")


def check_size(key: str, size) -> tuple[int, int]:
    """A picture's ``(width, height)``: two integers from ``MIN_SIDE`` to ``MAX_SIDE``."""
    try:
        w, h = size
    except (TypeError, ValueError):
        raise ScenarioError(key, f"must be (width, height), got {size!r}") from None
    out = []
    for v in (w, h):
        if isinstance(v, bool) or not float(finite(key, v)).is_integer():
            raise ScenarioError(key, f"must be whole pixels, got {size!r}")
        if not MIN_SIDE <= int(v) <= MAX_SIDE:
            raise ScenarioError(key, f"each side from {MIN_SIDE} to {MAX_SIDE} pixels, "
                                     f"got {int(w)} x {int(h)}")
        out.append(int(v))
    return out[0], out[1]


def check_count(key: str, n, lo: int, hi: int | None = None) -> int:
    """An integer option from ``lo`` (to ``hi``)."""
    if isinstance(n, bool) or not float(finite(key, n)).is_integer():
        raise ScenarioError(key, f"must be an integer, got {n!r}")
    if n < lo or (hi is not None and n > hi):
        rng = f">= {lo}" if hi is None else f"from {lo} to {hi}"
        raise ScenarioError(key, f"must be {rng}, got {int(n)}")
    return int(n)


# -- paths: one rule each, for every command and the Python API -----------------------


def check_not_empty(value, key: str, what: str, error=ScenarioError) -> None:
    """Refuse a path given as an empty string (``-o ""``, ``simulate(sc, "")``):
    ``Path("")`` is the working folder, so it silently wrote there or took the default.
    ``what`` says what to give instead."""
    if value is not None and not str(value).strip():
        raise error(key, f"is empty: {what}")


def renamed_keys(fn, **names):
    """``fn`` whose ScenarioErrors naming a key of ``names`` name ``names[key]`` instead,
    the rest of the message kept: the Python API names its arguments (``size``), a
    command its flags (``--size``), and a caller its own arguments."""

    @functools.wraps(fn)
    def call(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except ScenarioError as err:
            if err.key not in names:
                raise
            err.key = names[err.key]
            err.args = (f"{err.key}: {err.detail}",)
            raise

    return call


def takes_result(fn):
    """``fn(res, ...)`` refusing, with a TypeError naming it, a first argument that is not
    a :class:`coupling.Result` (``fig_shapes(None)`` was an AttributeError deep in)."""

    @functools.wraps(fn)
    def checked(res, *args, **kwargs):
        from coupling import Result

        if not isinstance(res, Result):
            raise TypeError(f"{fn.__name__} takes a Result (tropism.run, simulate or "
                            f"load_run gives one), got {type(res).__name__}")
        return fn(res, *args, **kwargs)

    return checked


def check_output_folder(key: str, path, what: str) -> Path:
    """The folder figures or renders are written to: a path (not a number), not empty
    (``Path("")`` is the working folder) and not an existing file. Not made here: the
    caller makes it when it writes, after its other checks."""
    if not isinstance(path, str | os.PathLike):
        raise ScenarioError(key, f"must be a folder name, got {path!r}")
    check_not_empty(path, key, what)
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ScenarioError(key, f"{str(path)!r} exists and is not a folder")
    return path


def file_problem(path: Path, what: str) -> str | None:
    """Why ``path`` cannot be read as ``what`` (``"a data file"``), else ``None``: a
    folder, something that is not a regular file (a FIFO would block the read for ever,
    a device such as /dev/zero never end it), or nothing there."""
    path = Path(path)
    if path.is_file():
        return None
    if path.is_dir():
        return f"is a folder, not {what}"
    if path.exists():
        return f"is not a regular file, not {what}"
    return f"no such {what.split(' ', 1)[-1]}"


def output_target(key: str, path, what: str = "a") -> Path:
    """Where a file named ``path`` is written (beside it, then renamed onto it): the file
    a link names, the link kept; refused if it is a folder or not a regular file (a
    device such as /dev/null, a FIFO: the rename would put a plain file in its place).
    ``what`` names the file in the message (``"a PNG"``)."""
    given = Path(path)
    target = given.resolve() if given.is_symlink() else given
    if target.is_dir():
        raise ScenarioError(key, f"{str(given)!r} is a folder, not {what} file")
    if target.exists() and not target.is_file():
        raise ScenarioError(key, f"{str(given)!r} is not a regular file (a device, a FIFO "
                                 f"or a socket): name {what} file to write")
    return target


def check_output_file(key: str, path, suffixes: tuple[str, ...], what: str, *,
                      make: bool = True) -> Path:
    """The file a picture or a movie is written to: a name ending in one of ``suffixes``
    (``what`` the file is, e.g. "a PNG") that is not a folder. With ``make``, its folder
    is created if missing (as ``tropism render`` creates its ``-o`` folder): a caller
    with more checks to make checks with ``make=False`` first, so that a refusal leaves
    no folder behind, and makes it when it writes."""
    try:
        path = Path(path)
    except TypeError:
        raise ScenarioError(key, f"must be a file name, got {path!r}") from None
    if path.suffix.lower() not in suffixes:
        raise ScenarioError(key, f"{str(path)!r} is not {what} file name: end it in "
                                 f"{' or '.join(suffixes)}")
    path = output_target(key, path, what)
    if not make:
        return path
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ScenarioError(key, f"cannot make the folder of {str(path)!r} "
                                 f"({err.strerror or err})") from None
    return path


def no_tissue_frames(res) -> str:
    """Why run ``res`` has no ``tissue.pvd``, and what writes one: a closed-form run, or a
    fem run with ``output.tissue = false`` (the advice to use fem mode misled there)."""
    sc = res.scenario
    if sc.transport.model != "fem":
        return "needs a fem run with tissue.pvd (--set transport.model=fem)"
    return ("needs tissue.pvd, which this fem run did not write (output.tissue = false): "
            "rerun it with --set output.tissue=true")
