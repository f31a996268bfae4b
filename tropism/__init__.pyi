"""The names :mod:`tropism` exports, each loaded from its module on first use.

``lazy_loader.attach_stub`` reads this file at import time; type checkers and the API
reference read it as the package's interface.
"""

from ._api import run as run
from ._api import simulate as simulate
from ._api import simulate_many as simulate_many
from ._export import export_result as export_result
from ._fit import FitResult as FitResult
from ._fit import fit as fit
from ._model import Result as Result
from ._model import Scenario as Scenario
from ._model import ScenarioError as ScenarioError
from ._model import SimulationError as SimulationError
from ._model import TropismError as TropismError
from ._run_folder import load_run as load_run
from ._scenario_io import apply_overrides as apply_overrides
from ._scenario_io import load_scenario as load_scenario
from ._scenario_io import preset_names as preset_names
from ._scenario_io import scenario_table as scenario_table
from ._scenario_io import scenario_to_toml as scenario_to_toml

__version__: str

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
