"""tissue: auxin transport on plant-stem cross-sections and along the stem (finite elements).

Knows meshes and PDEs; never the rod.
"""

__all__: list[str] = []
