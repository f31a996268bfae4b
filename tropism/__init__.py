"""tropism: plant tropism as a growing Kirchhoff rod driven by auxin transport.

The application and public face of the project (Moulton, Oliveri & Goriely, PNAS 2020):
scenario files and presets, runs in memory or into run folders, and the ``tropism``
command.

>>> import tropism
>>> res = tropism.run("fig5-Q1-C2.5")              # doctest: +SKIP
>>> res.tip[-1]                                    # doctest: +SKIP

Plots (:mod:`tropism.plot`), renders (:mod:`tropism.render`) and sweeps
(:mod:`tropism.sweep`) are imported on use (they need matplotlib, pyvista, dask); so are
``tropism.fit`` and ``tropism.FitResult`` (scipy's statistics take a second to import).

>>> fr = tropism.fit("my-fit.toml", "runs/my-fit")  # doctest: +SKIP
>>> fr.stats.params["stimulus.0.C"].ci95             # doctest: +SKIP
"""

from coupling import Result as Result
from coupling import Scenario as Scenario
from coupling import ScenarioError as ScenarioError
from coupling import SimulationError as SimulationError
from coupling import TropismError as TropismError

from ._api import run as run
from ._api import simulate as simulate
from ._api import simulate_many as simulate_many
from ._export import export_result as export_result
from ._run_folder import load_run as load_run
from ._scenario_io import apply_overrides as apply_overrides
from ._scenario_io import load_scenario as load_scenario
from ._scenario_io import preset_names as preset_names
from ._scenario_io import scenario_table as scenario_table
from ._scenario_io import scenario_to_toml as scenario_to_toml

# Loaded on first use, so that 'import tropism' and a run stay fast.
_LAZY = {"fit": "fit", "FitResult": "FitResult"}


def __getattr__(name: str):
    if name in _LAZY:
        from . import _fit

        return getattr(_fit, _LAZY[name])
    if name == "__version__":  # importlib.metadata costs ~50 ms of every command's start
        from importlib.metadata import PackageNotFoundError, version

        try:
            v = version("tropism")
        except PackageNotFoundError:  # pragma: no cover - running from a source tree
            v = "0+unknown"
        globals()["__version__"] = v
        return v
    raise AttributeError(f"module 'tropism' has no attribute {name!r}")


__all__ = [
    "FitResult",
    "Result",
    "Scenario",
    "ScenarioError",
    "SimulationError",
    "TropismError",
    "apply_overrides",
    "export_result",
    "fit",
    "load_run",
    "load_scenario",
    "preset_names",
    "run",
    "scenario_table",
    "scenario_to_toml",
    "simulate",
    "simulate_many",
]
