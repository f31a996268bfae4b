"""coupling: growth laws, moment integrals, closed-form tropism laws, the time loop,
scenarios, outputs and the ``tropism`` command.

>>> from coupling import run
>>> result = run("fig5-Q1-C2.5")            # doctest: +SKIP
>>> result.tip[-1]                          # doctest: +SKIP
"""

from importlib.metadata import PackageNotFoundError, version

from ._errors import ScenarioError as ScenarioError
from ._errors import SimulationError as SimulationError
from ._errors import TropismError as TropismError
from ._laws import pole_limited_curvature as pole_limited_curvature
from ._scenario import Scenario as Scenario
from ._scenario import apply_overrides as apply_overrides
from ._scenario import load_scenario as load_scenario
from ._scenario import preset_names as preset_names
from ._scenario import scenario_table as scenario_table
from ._scenario import scenario_to_toml as scenario_to_toml
from ._simulate import Result as Result
from ._simulate import Simulation as Simulation
from ._simulate import run as run
from ._simulate import simulate as simulate

try:
    __version__ = version("tropism")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

__all__ = [
    "Result",
    "Scenario",
    "ScenarioError",
    "Simulation",
    "SimulationError",
    "TropismError",
    "apply_overrides",
    "load_scenario",
    "pole_limited_curvature",
    "preset_names",
    "run",
    "scenario_table",
    "scenario_to_toml",
    "simulate",
]
