"""The names :mod:`tissue` exports, each loaded from its module on first use.

``lazy_loader.attach_stub`` reads this file at import time; type checkers and the API
reference read it as the package's interface.
"""

from ._axial import AxialTransport as AxialTransport
from ._axial import axial_grid as axial_grid
from ._drift import DriftOperator as DriftOperator
from ._drift import DriftParams as DriftParams
from ._drift import DriftSolution as DriftSolution
from ._drift import solve_drift as solve_drift
from ._errors import TissueError as TissueError
from ._meshing import disk as disk
from ._meshing import ellipse as ellipse
from ._meshing import wall_layer as wall_layer
from ._modes import SectionModes as SectionModes
from ._modes import SectionOperators as SectionOperators
from ._modes import section_modes as section_modes
from ._modes import section_operators as section_operators
from ._response import DriftResponse as DriftResponse
from ._section import Section as Section
from ._section import from_mesh as from_mesh
from ._section import from_triangles as from_triangles
from ._tube import TubeTransport as TubeTransport
from ._tube import tube_mesh as tube_mesh

__all__ = [
    "AxialTransport",
    "SectionModes",
    "SectionOperators",
    "TubeTransport",
    "axial_grid",
    "section_modes",
    "section_operators",
    "tube_mesh",
    "DriftOperator",
    "DriftParams",
    "DriftResponse",
    "DriftSolution",
    "Section",
    "TissueError",
    "disk",
    "ellipse",
    "from_mesh",
    "from_triangles",
    "solve_drift",
    "wall_layer",
]
