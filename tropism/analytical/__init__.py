"""Exact solutions the tests and the validation scripts check against.

Each function derives its answer in its docstring, independently of the code it checks
(closed forms of the SI's laws, beam theory, Bessel and Fourier series, collocation
references with ``scipy.integrate.solve_bvp``):

- :mod:`tropism.analytical.laws`: rod kinematics (helix, Euler spiral) and the closed
  forms of the tropism laws (SI Eqs. 33-34, 57-61);
- :mod:`tropism.analytical.rod`: the loaded rod (SI Eqs. 3-13, 51, 56) and helices on a
  pole (SI Sec. 8F);
- :mod:`tropism.analytical.tissue`: section geometry and the drift problem (SI Eq. 27);
- :mod:`tropism.analytical.axial`: transport along the stem (SI Eqs. 36-47);

and :func:`fitted_order`, the convergence rate every convergence check fits.
"""

from __future__ import annotations

import numpy as np

__all__ = ["fitted_order"]


def fitted_order(h, err) -> float:
    """The slope of ``log(err)`` against ``log(h)``: the observed order of convergence when
    ``h`` is a mesh size or a time step (``err ~ h^p``); pass ``1/n`` for a node count."""
    return float(np.polyfit(np.log(np.asarray(h, float)), np.log(np.asarray(err, float)), 1)[0])
