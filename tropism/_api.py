"""The entry points: load a scenario and run it, in memory or into a run folder."""

from __future__ import annotations

from pathlib import Path

from coupling import Result, Scenario, Simulation

from ._progress import ProgressBar
from ._run_folder import RunWriter, prepare_run_folder
from ._scenario_io import load_scenario

__all__ = ["simulate", "run"]


def simulate(scenario: Scenario, outdir: str | Path | None = None,
             progress: bool | None = None, observers=(), *, overwrite: bool = False
             ) -> Result:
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

    Returns
    -------
    Result
        The stem at every output time.
    """
    if outdir is not None:
        prepare_run_folder(outdir, overwrite)
    sim = Simulation(scenario)
    obs = [ProgressBar(progress, label=sim.sc.name), *observers]
    if outdir is not None:
        obs.insert(0, RunWriter(outdir, sim.sc))
    return sim.run(obs, outdir=outdir)


def run(source, overrides=None, outdir: str | Path | None = None,
        progress: bool | None = None, *, overwrite: bool = False) -> Result:
    """Load (file, preset name or table, with overrides) and run: ``run("fig5-Q1-C2.5")``."""
    return simulate(load_scenario(source, overrides), outdir, progress, overwrite=overwrite)
