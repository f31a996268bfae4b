"""rod: the growing Kirchhoff rod (SI Sec. 1), its frames, metrics and mechanics.

Knows frames, curvature and loads; never auxin. What a user of the rod needs: frames
(:class:`FrameIntegrator`, :class:`RodShape`, :func:`frenet`, rotations), the equilibrium
(:class:`Equilibrium`, :class:`EquilibriumState`), contact (:class:`Corner`, :class:`Pole`,
:class:`ContactSet`, :func:`proximity`, :func:`clearance`) and the SI Sec. 5 metrics. The
numerical helpers (hat maps, SE(3) exponentials, scans, quadratures, Hermite points) stay
in the private modules.
"""

from ._contact import Contact as Contact
from ._contact import ContactSet as ContactSet
from ._contact import Proximity as Proximity
from ._contact import clearance as clearance
from ._contact import proximity as proximity
from ._equilibrium import Equilibrium as Equilibrium
from ._equilibrium import EquilibriumState as EquilibriumState
from ._errors import ContactError as ContactError
from ._errors import EquilibriumError as EquilibriumError
from ._errors import RodError as RodError
from ._frames import FrameIntegrator as FrameIntegrator
from ._frames import RodShape as RodShape
from ._frames import RodShapes as RodShapes
from ._frames import frenet as frenet
from ._lie import rodrigues as rodrigues
from ._lie import rotation_about as rotation_about
from ._metrics import Metrics as Metrics
from ._metrics import metrics as metrics
from ._obstacles import Corner as Corner
from ._obstacles import Pole as Pole
from ._residual import disk_stiffness as disk_stiffness

__all__ = [
    "Contact",
    "ContactError",
    "ContactSet",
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
    "clearance",
    "disk_stiffness",
    "frenet",
    "metrics",
    "proximity",
    "rodrigues",
    "rotation_about",
]
