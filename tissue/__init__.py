"""tissue: auxin transport on plant-stem cross-sections and along the stem (finite elements).

Knows meshes and PDEs; never the rod.
"""

# Every name is loaded from its module on first use (the stub ``__init__.pyi`` lists them):
# a single section solve (``tropism section``) imports only what it runs.
import lazy_loader as _lazy

__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
