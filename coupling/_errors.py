"""Project errors. The command line turns each into one line: exit status 2 for bad input
(:class:`ScenarioError`), 1 for a run that could not be completed
(:class:`SimulationError`).

Every message is one line: control characters, line and paragraph separators in a key
or a message (a key typed with a newline, a name with a tab, a multi-line solver
message) are shown escaped, so that the command line prints exactly one line per error.
"""

from __future__ import annotations

__all__ = ["TropismError", "ScenarioError", "SimulationError", "one_line"]


def one_line(text: str) -> str:
    """``text`` with every character that is not printable escaped (``\\n``, ``\\x1b``,
    ``\\xa0``, ``\\u2028``, ...): controls, line and paragraph separators, spaces other
    than the ASCII space, surrogates; printable text, emoji included, unchanged."""
    text = str(text)
    if text.isprintable():  # the common case, fast
        return text
    return "".join(ch if ch.isprintable() else
                   ch.encode("unicode_escape", "backslashreplace").decode("ascii")
                   for ch in text)


class TropismError(Exception):
    """Base class of the errors a user can cause or meet."""


class ScenarioError(TropismError, ValueError):
    """A scenario (file, preset or override) is invalid; the message names the key.

    Attributes
    ----------
    key
        The dotted key (or the file, the option) the problem is about, as shown in the
        message: never empty for a key of a scenario.
    detail
        What is wrong with it (one line).
    """

    def __init__(self, key: str, message: str):
        self.key = one_line(key)
        self.detail = one_line(message)
        super().__init__(f"{self.key}: {self.detail}" if self.key else self.detail)


class SimulationError(TropismError, RuntimeError):
    """A run could not continue (a solver failed, the state turned non-finite, the rod
    hit a light, ...): the message names the time, the quantity and the likely cause."""

    def __init__(self, message: str):
        super().__init__(one_line(message))
