"""Small pieces shared by the P1 section (:mod:`tissue._section`) and its P2 space
(:mod:`tissue._quadratic`): a point given by a user, and the quadrature of arcs."""

from __future__ import annotations

import numpy as np

from ._errors import TissueError

__all__ = ["GL_X", "GL_W", "as_point"]

# Gauss-Legendre rule on [0, 1] for arcs of a circle (smooth integrand on each arc).
GL_X, GL_W = np.polynomial.legendre.leggauss(4)
GL_X, GL_W = 0.5 * (GL_X + 1.0), 0.5 * GL_W


def as_point(x) -> np.ndarray:
    """Two finite coordinates as a ``(2, 1)`` array, or a :class:`TissueError` (``point``)."""
    try:
        x = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise TissueError("point", f"need two finite coordinates, got {x!r}") from None
    if x.size != 2 or not np.all(np.isfinite(x)):
        raise TissueError("point", f"need two finite coordinates, got {x.tolist()}")
    return x.reshape(2, 1)
