"""The error of ``tissue``: bad input to a section or a transport problem.

``tissue`` knows nothing of scenarios or the command line; callers (``coupling``) turn a
:class:`TissueError` into their own error, naming ``key`` as the option the user gave.
"""

from __future__ import annotations

__all__ = ["TissueError"]


class TissueError(ValueError):
    """Invalid input to a section or a solver; ``key`` names the offending parameter."""

    def __init__(self, key: str, message: str):
        self.key = key
        self.detail = message
        super().__init__(f"{key}: {message}" if key else message)
