"""tropism: plant tropism as a growing Kirchhoff rod driven by auxin transport.

The application and public face of the project (Moulton, Oliveri & Goriely, PNAS 2020):
scenario files and presets, runs in memory or into run folders, and the ``tropism``
command.

>>> import tropism
>>> res = tropism.run("fig5-Q1-C2.5")              # doctest: +SKIP
>>> res.tip[-1]                                    # doctest: +SKIP

Plots (:mod:`tropism.plot`), renders (:mod:`tropism.render`) and sweeps
(:mod:`tropism.sweep`) are imported on use (they need matplotlib, pyvista, dask).
"""

from importlib.metadata import PackageNotFoundError, version

from coupling import Result as Result
from coupling import Scenario as Scenario
from coupling import ScenarioError as ScenarioError
from coupling import SimulationError as SimulationError
from coupling import TropismError as TropismError

from ._api import run as run
from ._api import simulate as simulate
from ._export import export_result as export_result
from ._run_folder import load_run as load_run
from ._scenario_io import apply_overrides as apply_overrides
from ._scenario_io import load_scenario as load_scenario
from ._scenario_io import preset_names as preset_names
from ._scenario_io import scenario_table as scenario_table
from ._scenario_io import scenario_to_toml as scenario_to_toml

try:
    __version__ = version("tropism")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

__all__ = [
    "Result",
    "Scenario",
    "ScenarioError",
    "SimulationError",
    "TropismError",
    "apply_overrides",
    "export_result",
    "load_run",
    "load_scenario",
    "preset_names",
    "run",
    "scenario_table",
    "scenario_to_toml",
    "simulate",
]
