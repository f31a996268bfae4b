"""rod: the growing Kirchhoff rod (SI Sec. 1), its frames, metrics and mechanics.

Knows frames, curvature and loads; never auxin.
"""

from ._frames import FrameIntegrator as FrameIntegrator
from ._frames import RodShape as RodShape
from ._frames import frenet as frenet
from ._lie import hat as hat
from ._lie import prefix_compose as prefix_compose
from ._lie import rodrigues as rodrigues
from ._lie import rotation_about as rotation_about
from ._lie import se3_exp as se3_exp
from ._metrics import Metrics as Metrics
from ._metrics import metrics as metrics
from ._metrics import trapezoid as trapezoid

__all__ = [
    "FrameIntegrator",
    "Metrics",
    "RodShape",
    "frenet",
    "hat",
    "metrics",
    "prefix_compose",
    "rodrigues",
    "rotation_about",
    "se3_exp",
    "trapezoid",
]
