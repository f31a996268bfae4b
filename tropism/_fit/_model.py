"""The scenario as a prediction function of the fitted parameters: set the keys, run,
read the observable at the data's times (:class:`ScenarioModel`, picklable for Dask)."""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable

import numpy as np

from coupling import ResolutionWarning, Result, Scenario, ScenarioError, TropismError, one_line
from rod import nearest_on_polyline

from .._api import simulate
from .._scenario_io import apply_overrides, load_scenario
from ._data import Data
from ._observables import TimePlan, curve_at, plan_times, tip_angle
from ._spec import Observable

__all__ = ["ScenarioModel", "prepare"]


class ScenarioModel:
    """``model(values) -> (n,)``: the prediction of every datum of one series.

    Parameters
    ----------
    table
        The scenario table (as written, with ``[set]``), the fitted keys set on it by
        :func:`apply_overrides` at each call, then the output times of ``plan``.
    keys
        The fitted keys, in the order of ``values``.
    observable
        What is compared (:class:`~tropism._fit._spec.Observable`).
    plan
        The output times (:class:`~tropism._fit._observables.TimePlan`).
    data
        The series; fixes the order of the predictions: by time (tip angle, shape), or
        component-major (``x`` at every time, then ``y``, then ``z``) for ``tip``.

    Notes
    -----
    A run that fails (a :class:`coupling.TropismError`: an invalid combination of
    values, a solver that does not converge) predicts ``nan`` everywhere: the optimiser
    then shortens its step, and a start there fails alone.
    """

    def __init__(self, table: dict, keys: list[str], observable: Observable, plan: TimePlan,
                 data: Data):
        self.keys = list(keys)
        self.observable = observable
        self.plan = plan
        dt = float(load_scenario(table).time.dt)
        self.table = apply_overrides(table, {"time.end": plan.end,
                                             "time.output_every": plan.output_every,
                                             "time.dt": min(dt, plan.end)})
        try:  # (else every start failed, naming time.end, which the user did not set)
            load_scenario(self.table)
        except ScenarioError as err:
            if not err.key.startswith("time."):
                raise
            from ._params import FitError

            key = "data" if observable.time_scale == 1.0 else "observable.time_scale"
            raise FitError(key, f"the data's times / time_scale ({observable.time_scale:g}) "
                                f"make a run to t = {plan.end:g}, which the scenario cannot "
                                f"hold ({err})") from None
        self.ti = np.searchsorted(plan.tau, data.t / observable.time_scale)
        self.points = data.values if observable.kind == "shape" else None
        self.rows = data.t.size
        self.on_eval: Callable[[], None] | None = None  # progress; not sent to workers
        self.failure: str | None = None  # the last model run's error, if it failed
        self.calls = 0
        # the resolution warnings of the last run (coupling's run guard); a search's
        # trial points are not reported one by one, the optimum's are (_run._curve)
        self.resolution: list[str] = []

    def __getstate__(self):
        state = dict(self.__dict__)
        state["on_eval"] = None
        return state

    @property
    def size(self) -> int:
        return self.rows * (3 if self.observable.kind == "tip" else 1)

    def scenario(self, values) -> Scenario:
        """The resolved scenario at ``values``."""
        ov = {k: float(v) for k, v in zip(self.keys, values, strict=True)}
        return load_scenario(self.table, ov)

    def run(self, values) -> Result:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ResolutionWarning)
            # many runs of one scenario: numba's start-up is paid once per process
            res = simulate(self.scenario(values), progress=False, compiled=True)
        self.resolution = [str(w.message) for w in caught
                           if issubclass(w.category, ResolutionWarning)]
        for w in caught:  # any other warning goes on as it came
            if not issubclass(w.category, ResolutionWarning):
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        return res

    def curve(self, res: Result) -> np.ndarray:
        """The observable at every output time: ``(m,)`` tip angle (degrees), ``(m, 3)``
        tip, ``(m, n, 3)`` centreline; relative ones less their ``t = 0`` value."""
        kind = self.observable.kind
        if kind == "tip_angle":
            y = tip_angle(res, self.observable.zero, self.observable.towards)
        elif kind == "tip":
            y = res.tip.copy()
        else:
            y = res.r
        return y - y[0] if self.observable.relative else y

    def predict(self, res: Result) -> np.ndarray:
        """The prediction of each datum from a run, ``(n,)``."""
        at = curve_at(self.plan, res.t, self.curve(res))[self.ti]
        kind = self.observable.kind
        if kind == "tip_angle":
            return at
        if kind == "tip":
            return at.T.ravel()
        dist = np.empty(self.rows)
        for k in np.unique(self.ti):
            sel = self.ti == k
            dist[sel] = nearest_on_polyline(at[np.argmax(sel)], self.points[sel])[1]
        return dist

    def __call__(self, values) -> np.ndarray:
        self.calls += 1
        try:
            out = self.predict(self.run(values))
        except (TropismError, ArithmeticError) as err:
            out = np.full(self.size, math.nan)
            self.failure = one_line(f"{err}")  # what a start that fails here reports
        if self.on_eval is not None:
            self.on_eval()
        return out


def prepare(spec, data: Data) -> tuple[ScenarioModel, np.ndarray, np.ndarray | None,
                                       np.ndarray, np.ndarray | None]:
    """The model of one series and what the engine compares it with: ``(model, y, sigma,
    times, blocks)``, all ``(n,)`` in the model's order (see :class:`ScenarioModel`).

    ``relative`` data are less the mean of the rows at the series' first time. For
    ``shape`` the datum is 0 and the model the point's distance to the centreline. When a
    latency is fitted every output interval is one time step (see :func:`plan_times`),
    so that the model is continuous in it.
    """
    obs = spec.observable
    sc = load_scenario(spec.table)
    latency = any(k.startswith("stimulus.") and k.endswith(".latency") for k in spec.keys)
    plan = plan_times(data.t, obs.time_scale, sc.time.dt, sc.time.output_interval,
                      one_step=latency)
    model = ScenarioModel(spec.table, spec.keys, obs, plan, data)
    vals = data.values
    if obs.relative:
        first = data.t == data.t.min()
        vals = vals - vals[first].mean(axis=0)
    if obs.kind == "tip_angle":
        y, sigma, times, blocks = vals[:, 0], data.sigma, data.t, None
    elif obs.kind == "tip":
        y = vals.T.ravel()
        sigma = None if data.sigma is None else np.tile(data.sigma, 3)
        times, blocks = np.tile(data.t, 3), np.repeat(np.arange(3), data.t.size)
    else:
        y, sigma, times, blocks = np.zeros(data.t.size), data.sigma, data.t, None
    return model, np.asarray(y, float), sigma, times, blocks
