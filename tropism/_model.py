"""The model's types that :mod:`tropism` names: the scenario, the result and the errors
(defined in :mod:`coupling`)."""

from coupling import Result as Result
from coupling import Scenario as Scenario
from coupling import ScenarioError as ScenarioError
from coupling import SimulationError as SimulationError
from coupling import TropismError as TropismError
