"""The compiled contact tangent agrees with the numpy reference.

``rod._contact_kernel`` computes the tangent's segment products, breakpoint recursion,
exact kinematics and curvature maps in loops instead of numpy's batched products: the
same operations, summed in another order, so the maps differ by a few ulps. The dense
contact solve multiplies that by the condition number of the contact system, which for
a wrap grows like ``n^4`` (its gap rows respond to the nodal forces through the rod's
fourth-order bending operator; measured ``cond`` 1.9e9 at 41 nodes, 8.2e10 at 101, the
differences ~1e-3 ``eps cond``). Hence the named tolerance ``PATHS = n^4 eps``, relative
to the size of the Newton step (its largest entry, of ``du``, ``dlambda`` or a sliding
contact's ``(dS_c, df_c)``: a late step's ``du`` is a cancellation of contact-force
responses of the size of ``dlambda``). Measured: 7.2e-11 and 2.5e-9 of that scale for
the wrap at 41 and 101 nodes (``PATHS`` 6.2e-10 and 2.3e-8), 4e-15 for the others.
"""

import numpy as np
import pytest

import rod._tangent as tangent_module
from rod import Corner, Equilibrium, Pole, _jit

EPS = np.finfo(float).eps

needs_numba = pytest.mark.skipif(not _jit.available(),
                                 reason=f"compiled kernel unavailable: {_jit.reason}")

ALONG_X = np.column_stack([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
UP = np.column_stack([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
WRAP_BASE = np.column_stack([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])


def PATHS(n):  # noqa: N802 - a named tolerance
    return n ** 4 * EPS


CONTACT = tangent_module._contact


def _solve_recording(monkeypatch, solve):
    """Run ``solve`` and return the arguments of every contact tangent it called."""
    calls = []
    orig = CONTACT

    def spy(eq, p, ev, *rhs):
        calls.append((eq, p, ev, rhs))
        return orig(eq, p, ev, *rhs)

    monkeypatch.setattr(tangent_module, "_contact", spy)
    solve()
    return calls


def _cases(n):
    S = np.linspace(0.0, 1.0, n)
    g = (0.0, 0.0, -1.0)
    step = 1e-3 * np.stack([np.sin(3 * S), np.cos(2 * S), S], axis=1)

    def point():
        eq = Equilibrium(S, radius=0.02, jit=True)
        pole = [Pole((0.7, -0.065, 0.0), 0.05)]
        prev = eq.solve(np.zeros((n, 3)), 1.0, 0.0, g, ALONG_X, obstacles=pole)
        eq.solve(step, 1.0, 0.0, g, ALONG_X, obstacles=pole, guess=prev)

    def wrap():  # the planar wrap of test_wrap.py: a contact arc of ~half the nodes
        L, c, a = 0.25, 0.05, 0.02
        Sw = np.linspace(0.0, L, n)
        eq = Equilibrium(Sw, radius=a, jit=True)
        st = None
        for beta in np.linspace(2.0, 20.0, 10):  # the loading of bench_contact.py
            uw = np.zeros((n, 3))
            uw[:, 1] = 1.0 / (a + c) + beta * (0.1513 - Sw)
            st = eq.solve(uw, 1.0, 0.0, g, WRAP_BASE, (a + c, 0.0, 0.0),
                          [Pole((0.0, 0.0, 0.0), c)], guess=st)

    def corner():
        eq = Equilibrium(S, radius=0.02, jit=True)
        gy = (0.0, -1.0, 0.0)
        cn = [Corner((0.02, 0.6, 0.0))]
        prev = eq.solve(np.zeros((n, 3)), 1.0, 0.1, gy, UP, obstacles=cn)
        eq.solve(step, 1.001, 0.1, gy, UP, obstacles=cn, guess=prev)

    return {"point": point, "wrap": wrap, "corner": corner}


@needs_numba
@pytest.mark.parametrize("n", [41, 101])
@pytest.mark.parametrize("case", ["point", "wrap", "corner"])
def test_compiled_contact_tangent_matches_the_numpy_path(monkeypatch, case, n):
    calls = _solve_recording(monkeypatch, _cases(n)[case])
    kinds = {(ev.active.n_nodal > 0, len(ev.sliding) > 0) for _, _, ev, _ in calls}
    assert calls, "the case made no contact"
    for eq, p, ev, rhs in calls:
        assert eq.contact_kernel(1) is not None
        fast = CONTACT(eq, p, ev, *rhs)
        eq.jit = False
        try:
            ref = CONTACT(eq, p, ev, *rhs)
        finally:
            eq.jit = True
        # the step's size, in units where the stiffness is O(1) (a late Newton step's du
        # is a cancellation of contact-force responses of the size of dlambda)
        scale = max(float(np.abs(b).max(initial=0.0)) for b in ref)
        for a, b in zip(fast, ref, strict=True):
            assert np.abs(np.asarray(a) - np.asarray(b)).max(initial=0.0) <= PATHS(n) * scale
    if case == "wrap":  # nodal contacts, the recursion the kernel exists for
        assert any(nodal for nodal, _ in kinds)
    else:
        assert any(sliding for _, sliding in kinds)
