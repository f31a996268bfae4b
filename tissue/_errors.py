"""The error of ``tissue``: bad input to a section or a transport problem.

``tissue`` knows nothing of scenarios or the command line; callers (``coupling``) turn a
:class:`TissueError` into their own error, naming ``key`` as the option the user gave.
"""

from __future__ import annotations

__all__ = ["TissueError", "as_count", "as_number"]


class TissueError(ValueError):
    """Invalid input to a section or a solver; ``key`` names the offending parameter."""

    def __init__(self, key: str, message: str):
        self.key = key
        self.detail = message
        super().__init__(f"{key}: {message}" if key else message)


def as_number(key: str, value, *, minimum: float | None = None, strict: bool = False,
              maximum: float | None = None) -> float:
    """``float(value)``, checked: finite, ``>= minimum`` (``>`` if ``strict``), ``<=
    maximum``; anything else (a string, ``None``, a list, NaN, inf) is a
    :class:`TissueError` naming ``key``: ``float`` would read ``"1"`` and ``True``."""
    if isinstance(value, str | bytes | bool):
        raise TissueError(key, f"must be a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TissueError(key, f"must be a number, got {value!r}") from None
    if v != v or v in (float("inf"), float("-inf")):
        raise TissueError(key, f"must be finite, got {v}")
    if minimum is not None and (v < minimum or (strict and v == minimum)):
        raise TissueError(key, f"must be {'>' if strict else '>='} {minimum:g}, got {v:g}")
    if maximum is not None and v > maximum:
        raise TissueError(key, f"must be <= {maximum:g}, got {v:g}")
    return v


def as_count(key: str, value, *, minimum: int, maximum: int) -> int:
    """An integer in ``[minimum, maximum]`` (an integral float is accepted), else a
    :class:`TissueError` naming ``key``."""
    v = as_number(key, value)
    if v != int(v) or not minimum <= v <= maximum:
        raise TissueError(key, f"must be an integer in [{minimum}, {maximum:,}], got {value!r}")
    return int(v)
