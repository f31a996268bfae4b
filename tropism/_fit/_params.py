"""The fitted parameters and the fit's error: :class:`Parameter`, :class:`FitError`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coupling import ScenarioError

from .._options import finite

__all__ = ["FitError", "Parameter"]


class FitError(ScenarioError):
    """Bad input to a fit; ``key`` names the offending parameter, option or file.

    A :class:`coupling.ScenarioError` (so a ``ValueError``): the command line prints it as
    one line and exits with status 2, as every user error.
    """

    def __reduce__(self):  # raised in a Dask worker, re-raised in the client
        return (type(self), (self.key, self.detail))


def _finite(key: str, name: str, v) -> float:
    return finite(key, v, name, FitError)


@dataclass(frozen=True)
class Parameter:
    """A fitted parameter: its key, bounds, optional log scale and start.

    The optimiser works in the internal coordinate ``z = log(value)`` when ``log`` is
    true, else ``z = value``; the Latin hypercube / Sobol starts are spread uniformly in
    ``z`` (so log-uniformly for log parameters).
    """

    key: str
    lower: float
    upper: float
    log: bool = False
    start: float | None = None

    def __post_init__(self):
        k = self.key
        if not isinstance(k, str) or not k:
            raise FitError(str(k), "a parameter key must be a non-empty string")
        lo = _finite(k, "lower bound", self.lower)
        hi = _finite(k, "upper bound", self.upper)
        if lo >= hi:
            raise FitError(k, f"bounds must satisfy lower < upper, got [{lo:g}, {hi:g}]")
        if self.log and lo <= 0:
            raise FitError(k, f"log = true needs a positive lower bound, got {lo:g}")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "log", bool(self.log))
        if self.start is not None:
            s = _finite(k, "start", self.start)
            if not lo <= s <= hi:
                raise FitError(k, f"start {s:g} lies outside the bounds [{lo:g}, {hi:g}]")
            object.__setattr__(self, "start", s)

    @property
    def bounds_internal(self) -> tuple[float, float]:
        """Bounds of the internal coordinate ``z``."""
        return self.to_internal(self.lower), self.to_internal(self.upper)

    def to_internal(self, value):
        """``z`` of a value (``log`` applied for log parameters)."""
        return np.log(value) if self.log else value

    def from_internal(self, z):
        """The value of an internal coordinate ``z``."""
        return np.exp(z) if self.log else z

    def dvalue_dz(self, z):
        """``d value / d z`` (the delta method's factor: the value itself on a log scale)."""
        return np.exp(z) if self.log else np.ones_like(np.asarray(z, float))

