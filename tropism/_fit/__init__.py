"""Fitting scenarios to data: the least-squares engine and the ``tropism fit`` wiring.

The engine (:func:`fit_least_squares`) knows nothing of scenarios: a prediction function,
the data and :class:`Parameter` objects in, a :class:`FitStats` out.
"""

from ._engine import LOSSES as LOSSES
from ._engine import fit_least_squares as fit_least_squares
from ._params import FitError as FitError
from ._params import Parameter as Parameter
from ._stats import FitStats as FitStats
from ._stats import ParamEstimate as ParamEstimate
from ._stats import ProfileTrace as ProfileTrace
from ._stats import StartReport as StartReport

__all__ = ["LOSSES", "FitError", "FitStats", "ParamEstimate", "Parameter", "ProfileTrace",
           "StartReport", "fit_least_squares"]
