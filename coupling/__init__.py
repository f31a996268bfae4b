"""coupling: the model that joins the tissue and the rod.

Specs (the model's parameters, defaults and cross-checks), the signals each stimulus
presents to the stem, the closed-form laws, the FEM auxin sources, the growth field and
its moments, the time loop and its :class:`Result`. No files, no command line: those are
the application's (:mod:`tropism`).

>>> from coupling import Simulation
>>> import tropism
>>> result = Simulation(tropism.load_scenario("fig5-Q1-C2.5")).run()   # doctest: +SKIP
"""

# Every name is loaded from its module on first use (the stub ``__init__.pyi`` lists them):
# a command that needs only the errors, or the section solver, does not pay for the rod,
# the time loop and scipy.sparse, and a closed-form run never imports scikit-fem.
import lazy_loader as _lazy

from ._siblings import pin_siblings as _pin_siblings

_pin_siblings()  # (a run folder's rod/ and tissue/ are not the packages: see the module)
__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
