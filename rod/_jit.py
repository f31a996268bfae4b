"""When the compiled frame kernel is used: the switch, and the price of numba.

numba costs a fixed start-up before the first compiled call saves anything (measured by
``benchmarks/bench_frames.py``, 2-core Xeon VM): ``import numba`` ~0.2 s, loading the
cached kernels and numba's first dispatch ~0.3-0.5 s more, and on a machine whose cache
is cold (a fresh CI clone, a new numba) ~5 s of compilation, once. A short run must
not pay that: :class:`rod.FrameIntegrator` with ``jit=None`` (the default) runs the numpy
path first and loads the compiled kernel only after ``THRESHOLD`` node-calls, a count at
which the numpy path has spent about the warm start-up cost (~0.5 s at n = 101: the
ski-rental rule, at most twice the better of the two choices made in hindsight). The
count is deterministic, so two runs of one scenario switch at the same call and agree
bit for bit. Long runs known in advance (sweeps, fits, ensembles) pass ``jit=True``.

Switches
--------
- the environment variable ``TROPISM_NO_JIT=1`` (read at import) and the module
  attribute ``ENABLED`` (read at every call) turn the compiled path off everywhere;
- numba missing, or failing to import: the numpy path, silently (``kernels()`` is
  ``None``; ``reason`` says why);
- no writable cache directory (a read-only install without a user cache, measured:
  the kernels then compile in every process, ~5-10 s): an auto integrator waits for
  ``THRESHOLD_UNCACHED`` node-calls instead. ``NUMBA_CACHE_DIR`` points numba at a
  writable one; :func:`warm` fills the cache ahead of time (an image or CI step:
  ``python -c "import rod._frames as f; print(f.warm())"``).
"""

from __future__ import annotations

import importlib
import os

__all__ = ["ENABLED", "THRESHOLD", "THRESHOLD_UNCACHED", "CONTACT_THRESHOLD",
           "CONTACT_THRESHOLD_UNCACHED", "kernels", "available", "contact", "Switch"]

ENABLED: bool = os.environ.get("TROPISM_NO_JIT", "").strip().lower() not in (
    "1", "true", "yes", "on")

# Node-calls (nodes x calls) of the numpy path after which an auto integrator switches:
# the warm start-up (~0.5 s) over the time the compiled kernel saves per node-call
# (~1.3 us at n = 101, ~0.6 us at n = 1001), see benchmarks/bench_frames.py.
THRESHOLD: int = 400_000
# The same rule when every process compiles (~6 s over ~1.3 us saved per node-call).
THRESHOLD_UNCACHED: int = 5_000_000

reason: str | None = None  # why the frame kernels could not be imported
contact_reason: str | None = None  # the same for the contact tangent's
_loaded: dict[str, object] = {}  # kernel module name -> the module, or None


def _load(name: str):
    """The kernel module ``rod.<name>``, imported once; ``None`` when disabled or when
    numba is missing or broken (then ``(None, why)`` is remembered)."""
    if not ENABLED:
        return None
    if name not in _loaded:
        try:
            _loaded[name] = importlib.import_module(f"{__package__}.{name}")
        except Exception as err:  # noqa: BLE001 - numba missing or broken: fall back
            _loaded[name] = None
            globals()["reason" if name == "_kernels" else "contact_reason"] = (
                f"{type(err).__name__}: {err}")
    return _loaded[name]


def kernels():
    """The compiled kernel module :mod:`rod._kernels`, imported on first use; ``None`` when
    disabled (``ENABLED`` false) or when numba cannot be imported (``reason`` says why)."""
    return _load("_kernels")


def available() -> bool:
    """Whether the compiled kernel can be used (imports numba if not done yet)."""
    return kernels() is not None


# Breakpoint steps of the contact tangent's numpy recursion (~12 us each at 201 nodes,
# benchmarks/bench_contact.py) after which an auto solver loads the compiled one: ~0.35 s
# of numpy work, numba's warm start-up (the ski-rental rule above).
CONTACT_THRESHOLD: int = 30_000
# The same rule when every process compiles them (~3.8 s measured with an empty cache).
CONTACT_THRESHOLD_UNCACHED: int = 330_000

def contact():
    """The compiled contact-tangent kernel module :mod:`rod._contact_kernel`, imported on
    first use (which compiles nothing: numba compiles or loads at the first call);
    ``None`` when disabled or when numba cannot be imported (``contact_reason`` says
    why)."""
    return _load("_contact_kernel")


class Switch:
    """When one user of a compiled kernel module (a frame integrator, a contact solver)
    loads it: ``jit`` ``True`` at the first call, ``False`` never, ``None`` once the numpy
    path has done ``threshold`` units of work (the module attribute named, read at every
    call; its ``_UNCACHED`` twin where numba has no writable cache). Calling it with the
    work a call would do returns the module, or ``None`` for the numpy path. The module
    is not pickled (dask ships its users between processes): the receiver looks it up
    again at its next call."""

    def __init__(self, load, threshold: str, jit: bool | None = None):
        self.load, self.threshold, self.jit = load, threshold, jit
        self.work = 0  # units of numpy work so far (jit=None)
        self.module = None  # None: not decided yet; False: unavailable

    def _limit(self) -> int:
        base = globals()[self.threshold]
        if self.work < base:
            return base
        k = self.load()  # imports numba: only once the numpy path has done `base`
        return base if k is None or k.CACHED else globals()[self.threshold + "_UNCACHED"]

    def __call__(self, work: int):
        if self.jit is False or not ENABLED:
            return None
        if self.module is None:
            if self.jit is None and self.work < self._limit():
                self.work += work
                return None
            self.module = self.load() or False
        return self.module or None

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["module"] = None
        return state
