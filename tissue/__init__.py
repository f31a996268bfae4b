"""tissue: auxin transport on plant-stem cross-sections and along the stem (finite elements).

Knows meshes and PDEs; never the rod.
"""

from ._drift import DriftOperator as DriftOperator
from ._drift import DriftParams as DriftParams
from ._drift import DriftSolution as DriftSolution
from ._drift import solve_drift as solve_drift
from ._errors import TissueError as TissueError
from ._response import DriftResponse as DriftResponse
from ._section import Section as Section
from ._section import disk as disk
from ._section import ellipse as ellipse
from ._section import from_mesh as from_mesh
from ._section import from_triangles as from_triangles

__all__ = [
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
]
