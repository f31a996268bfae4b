"""The helix wound on a pole: the curvature at which SI Sec. 8F freezes a stem's growth.

A helix of radius ``rho`` and angle ``phi`` (the angle of its tangent with the planes
normal to its axis: ``tan phi`` = pitch / (2 pi rho)),

    r(s) = (rho cos t, rho sin t, s sin phi),    t = s cos(phi) / rho,

has curvature ``kappa = cos^2(phi) / rho`` and torsion ``tau = sin(phi) cos(phi) / rho =
sin(2 phi) / (2 rho)``; conversely a curve of constant ``kappa, tau`` is a helix of radius
``kappa / (kappa^2 + tau^2)`` and angle ``atan(tau / kappa)``. A rod with ``u3 = 0`` whose
curvature vector turns at the rate ``psi'`` in the cross-section,
``u = kappa (-sin psi, cos psi, 0)``, has torsion ``tau = psi'`` (its frame is the
parallel-transport frame, twist-free), which the thigmotropic response makes ``omega / U``
(SI Eq. 60).
"""

from __future__ import annotations

import math

__all__ = ["helix_on_pole", "helix_radius"]


def helix_radius(kappa: float, tau: float) -> float:
    """Radius ``kappa / (kappa^2 + tau^2)`` of the helix of curvature ``kappa`` and
    torsion ``tau`` (``kappa > 0``)."""
    return kappa / (kappa * kappa + tau * tau)


def helix_on_pole(a: float, c: float, omega: float, U: float) -> tuple[float, float]:
    """Curvature ``khat`` and angle ``phi`` of the helix of torsion ``omega / U`` (SI Eq.
    60) whose centreline winds at ``rho = a + c`` from the axis of a pole of radius ``c``,
    for a stem of radius ``a`` (SI Sec. 8F).

    The SI writes ``sin(2 phi) = omega (a + c) / U`` and ``khat = cos^2(phi) / (a + c)``.
    The first is a factor 2 short: a helix of radius ``rho`` and angle ``phi`` has
    torsion ``sin(2 phi) / (2 rho)``, so that ``tau = omega / U`` gives

        sin(2 phi) = 2 omega (a + c) / U,        khat = cos^2(phi) / (a + c).

    With the SI's angle, ``khat`` and ``omega / U`` describe a helix of radius
    ``(a + c) / (1 + 3 sin^2 phi)``, inside the pole (the pole dance, SI Sec. 8G:
    0.07481 for ``a + c = 0.075``).

    Parameters
    ----------
    a, c
        Stem and pole radii, ``a >= 0``, ``c > 0``.
    omega, U
        Angular and axial velocities of the auxin flux (SI Eqs. 46-47), ``U > 0``;
        ``omega`` of either sign (the helix's handedness), ``omega = 0`` a circle.

    Returns
    -------
    khat, phi
        The curvature (``> 0``) and the angle, ``|phi|`` in ``[0, pi/4]``: the coil wound
        around the pole, the SI's (its steep twin, angle ``pi/2 - phi`` and curvature
        ``sin^2(phi) / rho``, has the same radius and torsion: a nearly straight stem);
        ``phi`` carries the sign of ``omega``.

    Raises
    ------
    ValueError
        If ``2 |omega| (a + c) / U > 1``: no helix of radius ``a + c`` has that torsion
        (at most ``1 / (2 rho)``, at ``phi = pi/4``).
    """
    rho = a + c
    if not (c > 0 and a >= 0 and U > 0):
        raise ValueError(f"need c > 0, a >= 0, U > 0; got a={a!r}, c={c!r}, U={U!r}")
    s = 2.0 * abs(omega) * rho / U
    if s > 1.0:
        raise ValueError(f"no helix of radius a + c = {rho:.6g} has torsion omega/U = "
                         f"{omega / U:.6g} (at most 1/(2 (a + c)) = {0.5 / rho:.6g})")
    phi = 0.5 * math.asin(s)
    return math.cos(phi) ** 2 / rho, math.copysign(phi, omega)
