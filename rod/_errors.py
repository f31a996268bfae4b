"""Errors of the rod mechanics. ``rod`` never imports the coupling layer: the time loop
catches these and adds the time at which they happened."""

from __future__ import annotations

__all__ = ["RodError", "EquilibriumError", "ContactError"]


class RodError(RuntimeError):
    """Base class of the errors raised by :mod:`rod`."""


class EquilibriumError(RodError):
    """A static equilibrium (SI Eqs. 3-4, 8-13) could not be found.

    Attributes
    ----------
    reason
        Why, in one sentence (no convergence, singular tangent, ...).
    residual
        The equilibrium residual when the solver gave up (``nan`` if never evaluated).
    iterations
        Newton iterations spent.
    """

    def __init__(self, reason: str, residual: float = float("nan"), iterations: int = 0):
        self.reason = reason
        self.residual = residual
        self.iterations = iterations
        solved = residual == residual or iterations  # (not before a first residual)
        super().__init__(f"rod equilibrium failed: {reason}" + (
            f" (residual {residual:.3g} after {iterations} Newton iterations)"
            if solved else ""))


class ContactError(EquilibriumError):
    """No admissible contact set was found (SI Sec. 6, 8F): the clamped base inside an
    obstacle, an active set that does not settle, a rod tangent to the corner edge (no
    contact normal)."""
