"""Declaring the fields of the model's spec dataclasses: default, check, length, doc.

Each field of a spec (:mod:`coupling._specs`, :mod:`coupling._stimulus_specs`) declares its
type in the annotation and, in its metadata, an optional check (``positive``,
``at_least(3)``, ``one_of(...)``), a fixed length for vectors (``Vec3``) and a one-line
doc. The application reads these declarations to
validate scenario files (``tropism._schema``); the model only declares them.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

from ._limits import MIN_POSITIVE

__all__ = [
    "spec_field", "positive", "nonnegative", "at_least", "in_range", "one_of", "Check", "Vec3"
]

Check = Callable[[Any], "str | None"]
Vec3 = tuple[float, ...]


def spec_field(default: Any = dataclasses.MISSING, *, check: Check | None = None,
               length: int | None = None, doc: str = "", key: str | None = None,
               direction: bool = False, si: str = "", computed: str = ""):
    """A dataclass field with its check, fixed length (for vectors) and TOML key.

    ``direction``: a vector used only as a direction (normalised by
    :func:`coupling._limits.unit`), exempt from the magnitude bound on numbers.
    ``doc``, ``si``, ``computed``: what the key means, where the SI defines it (``"Eq.
    27"``; else read from a ``"SI Eq. N"`` in ``doc``) and, for a default computed from
    other keys when the scenario is resolved, how (``"40 k/a"``): the scenario key
    reference of the documentation is generated from them (``docs/hooks.py``).
    """
    meta = {"check": check, "length": length, "doc": doc, "key": key, "direction": direction,
            "si": si, "computed": computed}
    if isinstance(default, (list, dict)):
        raise TypeError("use tuples for defaults")
    return dataclasses.field(default=default, metadata=meta)


# longest text of a value quoted in a message
_SHOW_MAX = 60


def _show(v) -> str:
    text = repr(v)
    return text if len(text) <= _SHOW_MAX else text[: _SHOW_MAX - 3] + "..."


def positive(v) -> str | None:
    if not v > 0:
        return f"must be > 0, got {v!r}"
    if v < MIN_POSITIVE:
        return (f"must be >= {MIN_POSITIVE:g} (smaller is beyond what the computation "
                f"resolves), got {v!r}")
    return None


def nonnegative(v) -> str | None:
    return None if v >= 0 else f"must be >= 0, got {v!r}"


def _nonzero3(v) -> str | None:
    return None if math.hypot(*v) > 0 else "must be a nonzero vector"


def at_least(lo) -> Check:
    def check(v):
        return None if v >= lo else f"must be >= {lo}, got {v!r}"

    return check


def in_range(lo, hi, why: str = "") -> Check:
    """``lo <= v <= hi``; ``why`` says what the upper bound protects."""
    def check(v):
        if v < lo:
            return f"must be >= {lo}, got {v!r}"
        if v > hi:
            return f"must be <= {hi}{f' ({why})' if why else ''}, got {v!r}"
        return None

    return check


def one_of(*choices) -> Check:
    def check(v):
        try:
            if v in choices:
                return None
        except TypeError:  # an unhashable or incomparable value is none of them
            pass
        return f"must be one of {', '.join(repr(c) for c in choices)}; got {_show(v)}"

    return check
