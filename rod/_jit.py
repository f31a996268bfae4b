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
           "CONTACT_THRESHOLD_UNCACHED", "kernels", "available", "contact",
           "contact_threshold"]

ENABLED: bool = os.environ.get("TROPISM_NO_JIT", "").strip().lower() not in (
    "1", "true", "yes", "on")

# Node-calls (nodes x calls) of the numpy path after which an auto integrator switches:
# the warm start-up (~0.5 s) over the time the compiled kernel saves per node-call
# (~1.3 us at n = 101, ~0.6 us at n = 1001), see benchmarks/bench_frames.py.
THRESHOLD: int = 400_000
# The same rule when every process compiles (~6 s over ~1.3 us saved per node-call).
THRESHOLD_UNCACHED: int = 5_000_000

_kernels = None
_tried = False
reason: str | None = None


def _import(name: str):
    """``(module, None)``: the kernel module ``rod.<name>`` imported, or ``(None, why)``
    when numba is missing or broken."""
    try:
        return importlib.import_module(f"{__package__}.{name}"), None
    except Exception as err:  # noqa: BLE001 - numba missing or broken: fall back
        return None, f"{type(err).__name__}: {err}"


def kernels():
    """The compiled kernel module :mod:`rod._kernels`, imported on first use; ``None`` when
    disabled (``ENABLED`` false) or when numba cannot be imported."""
    global _kernels, _tried, reason
    if not ENABLED:
        return None
    if not _tried:
        _tried = True
        _kernels, reason = _import("_kernels")
    return _kernels


def available() -> bool:
    """Whether the compiled kernel can be used (imports numba if not done yet)."""
    return kernels() is not None


def threshold() -> int:
    """Node-calls after which an auto integrator switches, given the cache (imports
    numba: call it only once the numpy path has done ``THRESHOLD`` node-calls)."""
    k = kernels()
    if k is None:
        return THRESHOLD
    return THRESHOLD if k.CACHED else THRESHOLD_UNCACHED


# Breakpoint steps of the contact tangent's numpy recursion (~12 us each at 201 nodes,
# benchmarks/bench_contact.py) after which an auto solver loads the compiled one: ~0.35 s
# of numpy work, numba's warm start-up (the ski-rental rule above).
CONTACT_THRESHOLD: int = 30_000
# The same rule when every process compiles them (~3.8 s measured with an empty cache).
CONTACT_THRESHOLD_UNCACHED: int = 330_000

_contact = None
_contact_tried = False
contact_reason: str | None = None


def contact():
    """The compiled contact-tangent kernel module :mod:`rod._contact_kernel`, imported on
    first use (which compiles nothing: numba compiles or loads at the first call);
    ``None`` when disabled or when numba cannot be imported (``contact_reason`` says
    why)."""
    global _contact, _contact_tried, contact_reason
    if not ENABLED:
        return None
    if not _contact_tried:
        _contact_tried = True
        _contact, contact_reason = _import("_contact_kernel")
    return _contact


def contact_threshold() -> int:
    """Breakpoint steps after which an auto solver switches to the compiled contact
    tangent, given the cache (imports numba: call it only past ``CONTACT_THRESHOLD``)."""
    k = contact()
    if k is None:
        return CONTACT_THRESHOLD
    return CONTACT_THRESHOLD if k.CACHED else CONTACT_THRESHOLD_UNCACHED
