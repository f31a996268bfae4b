"""rod: the growing Kirchhoff rod (SI Sec. 1), its frames, metrics and mechanics.

Knows frames, curvature and loads; never auxin. What a user of the rod needs: frames
(:class:`FrameIntegrator`, :class:`RodShape`, :func:`frenet`, rotations), the equilibrium
(:class:`Equilibrium`, :class:`EquilibriumState`), contact (:class:`Corner`, :class:`Pole`,
:class:`ContactSet`, :func:`proximity`, :func:`clearance`), the helix wound on a pole
(:func:`helix_on_pole`, SI Sec. 8F) and the SI Sec. 5 metrics. The numerical helpers
(hat maps, SE(3) exponentials, scans, quadratures, Hermite points) stay in the private
modules.
"""

# Every name is loaded from its module on first use (the stub ``__init__.pyi`` lists them):
# the errors and the obstacles load without the equilibrium solver and scipy.
import lazy_loader as _lazy

__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
