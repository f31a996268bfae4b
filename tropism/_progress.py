"""A progress bar for runs (``tqdm``): steps, rate and time left, on a terminal or in
Jupyter (``tqdm.auto``), silent in logs and for runs shorter than two seconds."""

from __future__ import annotations

import math
import sys

from coupling import Simulation, output_times

__all__ = ["ProgressBar", "tqdm_auto"]


def tqdm_auto():
    """``tqdm.auto.tqdm``: the notebook bar in Jupyter, the text bar elsewhere. (In
    Jupyter without ipywidgets it falls back to the text bar, which works there, and
    warns about it on every import: silenced.)"""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=Warning)
        from tqdm.auto import tqdm
    return tqdm


def _n_steps(sim: Simulation) -> int:
    """Steps the loop will take (equal sub-steps landing on every output time)."""
    sc = sim.sc
    times = output_times(sc.time.end, sc.time.output_interval)
    dt = sc.time.dt
    return int(sum(max(1, math.ceil((b - a) / dt - 1e-9)) for a, b in zip(times[:-1], times[1:],
                                                                          strict=True)))


class ProgressBar:
    """An observer of :class:`coupling.Simulation` drawing a ``tqdm`` bar.

    Parameters
    ----------
    enabled
        ``True``/``False``, or ``None``: only when stderr is a terminal.
    delay
        Seconds before the bar appears (short runs show none).
    label
        Text before the bar (the scenario's name by default).
    """

    def __init__(self, enabled: bool | None = None, delay: float = 2.0, label: str | None = None):
        self.enabled = sys.stderr.isatty() if enabled is None else bool(enabled)
        self.delay = delay
        self.label = label
        self._bar = None

    def start(self, sim: Simulation) -> None:
        if not self.enabled:
            return
        tqdm = tqdm_auto()
        self._bar = tqdm(total=_n_steps(sim), desc=self.label or sim.sc.name, unit="step",
                         delay=self.delay, leave=True, dynamic_ncols=True)

    def step(self, sim: Simulation) -> None:
        if self._bar is not None:
            self._bar.update(1)

    def steps(self, sim: Simulation, count: int) -> None:
        """``count`` steps at once (the compiled path reports a stretch of steps)."""
        if self._bar is not None:
            self._bar.update(count)

    def close(self, sim: Simulation, result=None) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
