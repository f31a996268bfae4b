"""rod: the growing Kirchhoff rod (SI Sec. 1), its frames, metrics and mechanics.

Knows frames, curvature and loads; never auxin.
"""

from ._contact import Contact as Contact
from ._contact import Corner as Corner
from ._contact import Pole as Pole
from ._contact import Proximity as Proximity
from ._contact import point_at as point_at
from ._contact import proximity as proximity
from ._equilibrium import Equilibrium as Equilibrium
from ._equilibrium import EquilibriumState as EquilibriumState
from ._equilibrium import disk_stiffness as disk_stiffness
from ._equilibrium import tail_quadrature as tail_quadrature
from ._errors import ContactError as ContactError
from ._errors import EquilibriumError as EquilibriumError
from ._errors import RodError as RodError
from ._frames import FrameIntegrator as FrameIntegrator
from ._frames import RodShape as RodShape
from ._frames import RodShapes as RodShapes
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
    "Contact",
    "ContactError",
    "Corner",
    "Equilibrium",
    "EquilibriumError",
    "EquilibriumState",
    "FrameIntegrator",
    "Metrics",
    "Pole",
    "Proximity",
    "RodError",
    "RodShape",
    "RodShapes",
    "disk_stiffness",
    "frenet",
    "hat",
    "metrics",
    "point_at",
    "prefix_compose",
    "proximity",
    "rodrigues",
    "rotation_about",
    "se3_exp",
    "tail_quadrature",
    "trapezoid",
]
