"""The entry points: load a scenario and run it, in memory or into a run folder."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from coupling import (
    Result,
    Scenario,
    ScenarioError,
    Simulation,
    SimulationError,
    batch_key,
    batchable,
    run_batch,
)

from ._options import check_not_empty
from ._progress import ProgressBar
from ._run_folder import RunWriter, check_run_folder, prepare_run_folder, release_run_folder
from ._scenario_io import load_scenario

__all__ = ["simulate", "simulate_many", "run"]


def simulate(scenario: Scenario, outdir: str | Path | None = None,
             progress: bool | None = None, observers=(), *, overwrite: bool = False,
             compiled: bool | None = None) -> Result:
    """Run a scenario to ``time.end``; write the run folder to ``outdir`` if given.

    Parameters
    ----------
    scenario
        A validated :class:`~coupling.Scenario` (see :func:`load_scenario`).
    outdir
        Run folder for ``scenario.toml``, ``tip.csv``, ``metrics.csv``, ``rod.pvd``, ...
        (written as the run goes).
    progress
        Show a progress bar (default: only on a terminal, for runs longer than 2 s).
    observers
        More observers of the time loop (:class:`coupling.Observer`).
    overwrite
        Replace the previous run in ``outdir`` (its outputs are removed first); without
        it a folder holding a ``scenario.toml`` is refused (:class:`ScenarioError`).
        Temporary files that killed runs left there are removed either way.
    compiled
        The compiled path of the time loop for a closed-form run without loads
        (:class:`coupling.Simulation`): ``None`` when the run is long enough to pay for
        numba's start-up, ``True`` whenever eligible (many runs: fits, sweeps),
        ``False`` never. The results agree to round-off.

    Returns
    -------
    Result
        The stem at every output time.
    """
    _check_scenario(scenario)
    _check_flag("overwrite", overwrite)
    _check_flag("compiled", compiled, none=True)
    _check_flag("progress", progress, none=True)
    observers = _check_observers(observers)
    _check_outdir("outdir", outdir)
    if outdir is not None:
        check_run_folder(outdir, overwrite)
    # set up before the folder is cleared: a scenario refused here (a mesh that does not
    # read, a source the section cannot hold) leaves a previous run in it whole
    sim = Simulation(scenario, compiled=compiled)
    if outdir is not None:
        prepare_run_folder(outdir, overwrite)
    try:
        obs = [ProgressBar(progress, label=sim.sc.name), *observers]
        if outdir is not None:
            obs.insert(0, RunWriter(outdir, sim.sc))
        return sim.run(obs, outdir=outdir)
    finally:
        if outdir is not None:
            release_run_folder(outdir)


def simulate_many(scenarios: Sequence[Scenario], outdirs: Sequence | None = None, *,
                  errors: str = "raise", batch: bool = True, overwrite: bool = False,
                  on_done=None) -> list:
    """Run many scenarios; those that share structure are stepped together.

    Closed-form scenarios without loads that share the grid (nodes, length, Magnus
    order), the time steps and output times and the kinds and latencies of their
    stimuli (:func:`coupling.batch_key`) run as one batch through the compiled
    kernels (numba, the ``jit`` extra), each call taking the whole batch through many
    steps and output times; every other scenario (FEM, loads, obstacles, or numba missing) runs on
    its own, as :func:`simulate` runs it with ``compiled=True``. Each result equals
    :func:`simulate`'s to round-off.

    Parameters
    ----------
    scenarios
        Validated scenarios (:func:`load_scenario`).
    outdirs
        One run folder (or ``None``: none written) per scenario.
    errors
        ``"raise"``: the first :class:`~coupling.SimulationError` (in the order of
        ``scenarios``) is raised after every scenario has run; ``"return"``: it takes
        the scenario's place in the list.
    batch
        ``False``: one by one (the same results; for comparison).
    overwrite
        As :func:`simulate`, for every run folder.
    on_done
        Called as ``on_done(indices, results)`` as soon as scenarios finish (a batch
        together, the others one by one), before the next start: a caller can record
        them while the rest still run (``tropism sweep`` marks its points done).

    Returns
    -------
    list of Result
        One per scenario, in order.
    """
    if errors not in ("raise", "return"):
        raise ValueError(f"errors must be 'raise' or 'return', not {errors!r}")
    scenarios = list(scenarios)
    if isinstance(outdirs, str | os.PathLike):  # (a string is a sequence of characters)
        raise TypeError(f"outdirs must be a sequence of run folders (one per scenario, or "
                        f"None each), got the single path {str(outdirs)!r}")
    if on_done is not None and not callable(on_done):  # (found only when a batch ended)
        raise TypeError(f"on_done must be callable as on_done(indices, results), got "
                        f"{on_done!r}")
    outdirs = list(outdirs) if outdirs is not None else [None] * len(scenarios)
    if len(outdirs) != len(scenarios):
        raise ValueError(f"{len(outdirs)} outdirs for {len(scenarios)} scenarios")
    for sc in scenarios:
        _check_scenario(sc)
    _check_flag("overwrite", overwrite)
    _check_flag("batch", batch)
    seen: dict[Path, int] = {}
    for i, d in enumerate(outdirs):
        _check_outdir(f"outdirs.{i}", d)
        if d is None:
            continue
        key = Path(d).resolve()
        if key in seen:
            raise ScenarioError("outdirs", f"scenarios {seen[key]} and {i} would write the "
                                           f"same run folder {d}")
        seen[key] = i
    for d in outdirs:
        if d is not None:
            check_run_folder(d, overwrite)
    sims = [Simulation(sc, compiled=True) for sc in scenarios]  # (before any folder clears)
    held = []  # the run folders this call holds (released at its end, however it ends)
    try:
        for d in outdirs:
            if d is not None:
                prepare_run_folder(d, overwrite)
                held.append(d)
        return _run_many(sims, outdirs, errors, batch, on_done)
    finally:
        for d in held:
            release_run_folder(d)


def _run_many(sims, outdirs, errors, batch, on_done) -> list:
    """:func:`simulate_many` once its simulations are set up and its folders held."""
    groups: dict[tuple, list[int]] = {}
    alone = []
    for i, sim in enumerate(sims):
        if batch and batchable(sim):
            groups.setdefault(batch_key(sim), []).append(i)
        else:
            alone.append(i)
    out: list = [None] * len(sims)
    for idx in groups.values():
        if len(idx) == 1:
            alone.extend(idx)
            continue
        obs = [[RunWriter(outdirs[i], sims[i].sc)] if outdirs[i] is not None else []
               for i in idx]
        for i, res in zip(idx, run_batch([sims[i] for i in idx], obs,
                                               [outdirs[i] for i in idx]), strict=True):
            out[i] = res
        if on_done is not None:
            on_done(list(idx), [out[i] for i in idx])
    for i in sorted(alone):
        obs = [RunWriter(outdirs[i], sims[i].sc)] if outdirs[i] is not None else []
        try:
            out[i] = sims[i].run(obs, outdir=outdirs[i])
        except SimulationError as err:
            out[i] = err
        if on_done is not None:
            on_done([i], [out[i]])
    if errors == "raise":
        first = next((r for r in out if isinstance(r, SimulationError)), None)
        if first is not None:
            raise first
    return out


def _check_flag(name: str, value, none: bool = False) -> None:
    """``value`` a bool (or ``None`` where ``none``): a string such as ``"no"`` is true."""
    if not (isinstance(value, bool) or (none and value is None)):
        raise TypeError(f"{name} must be True or False{' or None' if none else ''}, "
                        f"got {value!r}")


# what the time loop calls on an observer (coupling.Observer)
_HOOKS = ("start", "step", "steps", "output", "close")


def _check_observers(observers) -> list:
    """``observers`` as a list, each with at least one of the hooks (:data:`_HOOKS`): an
    object with none (a number, a function) would be called never, silently."""
    try:
        obs = list(observers)
    except TypeError:
        raise TypeError(f"observers must be a list of observers (objects with "
                        f"{', '.join(_HOOKS)} methods), got {observers!r}") from None
    for ob in obs:
        if not any(callable(getattr(ob, h, None)) for h in _HOOKS):
            raise TypeError(f"observer {ob!r} has none of the methods {', '.join(_HOOKS)} "
                            "(coupling.Observer)")
    return obs


def _check_outdir(name: str, outdir) -> None:
    """A run folder given as an empty path would be the current folder: refused, as
    ``run -o ""`` is."""
    if outdir is not None and not isinstance(outdir, str | os.PathLike):
        raise TypeError(f"{name} must be a run folder's path or None, got {outdir!r}")
    check_not_empty(outdir, name, "name the run folder, or None for none")


def _check_scenario(sc) -> None:
    """A :class:`Scenario` (a file, a preset name or a table goes through :func:`run` or
    :func:`load_scenario` first)."""
    if not isinstance(sc, Scenario):
        hint = (f"; for a file, preset or table use tropism.run({sc!r}) or "
                "tropism.load_scenario") if isinstance(sc, (str, Path, dict)) else ""
        raise TypeError(f"simulate takes a Scenario, got {type(sc).__name__}{hint}")


def run(source, overrides=None, outdir: str | Path | None = None,
        progress: bool | None = None, *, overwrite: bool = False) -> Result:
    """Load (file, preset name or table, with overrides) and run: ``run("fig5-Q1-C2.5")``."""
    return simulate(load_scenario(source, overrides), outdir, progress, overwrite=overwrite)
