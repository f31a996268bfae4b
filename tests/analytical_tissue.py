"""Exact answers for the cross-section (``tissue``) tests, each derived in its docstring."""

from __future__ import annotations

import math


def disk_geometry(a: float) -> dict:
    """Disk of radius ``a``: ``area = pi a^2``, ``I1 = int x2^2 = pi a^4/4 = I2``.

    ``int x2^2 = int_0^a int_0^{2 pi} r^2 sin^2(t) r dt dr = pi a^4/4``.
    """
    return {"area": math.pi * a**2, "I1": math.pi * a**4 / 4, "I2": math.pi * a**4 / 4}


def ellipse_geometry(a: float, b: float) -> dict:
    """Ellipse with semi-axes ``a`` (along x1) and ``b`` (along x2).

    With ``x1 = a r cos t``, ``x2 = b r sin t`` (Jacobian ``a b r``): ``area = pi a b``,
    ``I1 = int x2^2 = a b^3 pi/4``, ``I2 = int x1^2 = a^3 b pi/4``.
    """
    return {"area": math.pi * a * b, "I1": math.pi * a * b**3 / 4,
            "I2": math.pi * a**3 * b / 4}


def inscribed_polygon_area(a: float, n: int) -> float:
    """Area of the regular ``n``-gon inscribed in the circle of radius ``a``:
    ``n`` triangles of area ``a^2 sin(2 pi/n)/2``."""
    return 0.5 * n * a**2 * math.sin(2 * math.pi / n)
