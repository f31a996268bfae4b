"""Project errors. The command line turns each into one line and exit status 2 (user input)
or 1 (a run that could not be completed)."""

from __future__ import annotations

__all__ = ["TropismError", "ScenarioError", "SimulationError"]


class TropismError(Exception):
    """Base class of the errors a user can cause or meet."""


class ScenarioError(TropismError, ValueError):
    """A scenario (file, preset or override) is invalid; the message names the key."""

    def __init__(self, key: str, message: str):
        self.key = key
        self.detail = message
        super().__init__(f"{key}: {message}" if key else message)


class SimulationError(TropismError, RuntimeError):
    """A run could not continue (a solver failed, the rod hit a light, ...)."""
