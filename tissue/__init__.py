"""tissue: auxin transport on plant-stem cross-sections and along the stem (finite elements).

Knows meshes and PDEs; never the rod.
"""

from ._drift import DriftOperator as DriftOperator
from ._drift import DriftParams as DriftParams
from ._drift import DriftSolution as DriftSolution
from ._drift import solve_drift as solve_drift
from ._errors import TissueError as TissueError
from ._meshing import disk as disk
from ._meshing import ellipse as ellipse
from ._meshing import wall_layer as wall_layer
from ._section import Section as Section
from ._section import from_mesh as from_mesh
from ._section import from_triangles as from_triangles

# Transport along the stem and the drift response load on first use (PEP 562): a single
# section solve (``tropism section``) then imports only what it runs.
_LAZY = {
    "AxialTransport": "_axial", "axial_grid": "_axial",
    "SectionModes": "_modes", "SectionOperators": "_modes", "section_modes": "_modes",
    "section_operators": "_modes",
    "DriftResponse": "_response",
    "TubeTransport": "_tube", "tube_mesh": "_tube",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))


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
