"""Fitting scenarios to data: ``tropism fit`` and :func:`fit`.

- the fit file and its data (:mod:`._spec`), the observables and output times
  (:mod:`._observables`), the scenario as a prediction function (:mod:`._model`);
- the least-squares engine, which knows nothing of scenarios (:func:`fit_least_squares`:
  :mod:`._engine`, :mod:`._problem`, :mod:`._profiles`, :mod:`._serial`, :mod:`._stats`);
- the run over series and workers (:mod:`._run`), the result and its files
  (:mod:`._outputs`, :mod:`._report`, :mod:`._figures`), the template (:mod:`._template`).
"""

from ._engine import LOSSES as LOSSES
from ._engine import fit_least_squares as fit_least_squares
from ._outputs import FitResult as FitResult
from ._params import FitError as FitError
from ._params import Parameter as Parameter
from ._run import SeriesFit as SeriesFit
from ._run import fit as fit
from ._serial import ar1_inflation as ar1_inflation
from ._serial import serial_correlation as serial_correlation
from ._spec import FitSpec as FitSpec
from ._spec import load_fit as load_fit
from ._stats import FitStats as FitStats
from ._stats import ParamEstimate as ParamEstimate
from ._stats import ProfileTrace as ProfileTrace
from ._stats import StartReport as StartReport
from ._template import EXAMPLE as EXAMPLE

__all__ = ["EXAMPLE", "LOSSES", "FitError", "FitResult", "FitSpec", "FitStats",
           "ParamEstimate", "Parameter", "ProfileTrace", "SeriesFit", "StartReport",
           "ar1_inflation", "fit", "fit_least_squares", "load_fit", "serial_correlation"]
