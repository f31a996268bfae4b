"""The compiled frame kernel and the batched integrator agree with the numpy reference.

Both paths compute the same scheme (SI Eqs. 3-4, Magnus order 2 or 4, exact SE(3)
exponentials) and differ only in the order of the floating-point operations: the numpy
path composes the segment motions by a Hillis-Steele scan, the kernel one after the
other. Each composition rounds every entry of the frame and position with a relative
error of a few ulps; added along ``n - 1`` compositions the error is at most linear in
``n`` (in practice a random walk: measured <= 3.5 sqrt(n) ulps over 560 random rods,
n = 4..1001, |u| up to 100). Hence the named tolerance ``PATHS = 8 n eps``, relative to
the size of the positions, far below any discretisation error.
"""

import os
import subprocess
import sys

import numpy as np
import pytest

from rod import FrameIntegrator, RodShapes, _jit, rotation_about
from rod._frames import warm

EPS = np.finfo(float).eps


def PATHS(n):  # noqa: N802 - a named tolerance
    return 8 * n * EPS


needs_numba = pytest.mark.skipif(not _jit.available(),
                                 reason=f"compiled kernel unavailable: {_jit.reason}")


def _random_rod(rng, n, scale):
    u = scale * rng.normal(size=(n, 3))
    gamma = 0.5 + rng.random(n)
    R0 = rotation_about(rng.normal(size=3), rng.uniform(0, np.pi))
    r0 = rng.normal(size=3)
    return u, gamma, R0, r0


def _assert_same(a, b, n):
    size = max(1.0, float(np.abs(b.r).max()))
    assert np.abs(a.r - b.r).max() <= PATHS(n) * size
    assert np.abs(a.R - b.R).max() <= PATHS(n)
    # s is the same running sum on both paths
    assert np.abs(a.s - b.s).max() <= PATHS(n) * max(1.0, float(b.s[-1]))


@needs_numba
@pytest.mark.parametrize("order", [2, 4])
@pytest.mark.parametrize("n", [4, 5, 7, 16, 101, 1001])
def test_compiled_kernel_matches_the_numpy_path(rng, order, n):
    fi = FrameIntegrator(np.linspace(0.0, 1.3, n), order, jit=True)
    for scale in (1e-6, 1.0, 30.0):  # small angles take the series branch
        u, gamma, R0, r0 = _random_rod(rng, n, scale)
        _assert_same(fi(u, gamma, R0, r0), fi.reference(u, gamma, R0, r0), n)


@needs_numba
def test_compiled_kernel_accepts_what_the_numpy_path_accepts(rng):
    """Scalar gamma, default base, non-contiguous and integer inputs are converted."""
    n = 21
    fi = FrameIntegrator(np.linspace(0.0, 1.0, n), jit=True)
    u = np.asfortranarray(rng.normal(size=(n, 3)))
    _assert_same(fi(u, 1.2), fi.reference(u, 1.2), n)
    ui = np.ones((n, 3), dtype=int)
    _assert_same(fi(ui), fi.reference(ui), n)
    with pytest.raises(ValueError, match="u must broadcast"):
        fi(np.zeros((n + 1, 3)))


@pytest.mark.parametrize("jit", [False, pytest.param(True, marks=needs_numba)])
@pytest.mark.parametrize("order", [2, 4])
def test_batch_equals_one_rod_at_a_time(rng, jit, order):
    n, B = 33, 5
    fi = FrameIntegrator(np.linspace(0.0, 1.0, n), order, jit=jit)
    rods = [_random_rod(rng, n, 5.0) for _ in range(B)]
    u, gamma, R0, r0 = (np.array([rod[i] for rod in rods]) for i in range(4))
    many = fi.many(u, gamma, R0, r0)
    assert isinstance(many, RodShapes) and len(many) == B
    assert many.r.shape == (B, n, 3) and many.R.shape == (B, n, 3, 3)
    for b in range(B):
        _assert_same(many[b], fi.reference(u[b], gamma[b], R0[b], r0[b]), n)
    assert np.array_equal(many.tip, many.r[:, -1])
    # shared stretch and base broadcast over the batch
    shared = fi.many(u, gamma[0], R0[0], r0[0])
    _assert_same(shared[B - 1], fi.reference(u[B - 1], gamma[0], R0[0], r0[0]), n)


def test_numpy_batch_is_the_single_rod_path_bit_for_bit(rng):
    """The batched numpy path does the same operations as the single-rod one."""
    n, B = 40, 4
    fi = FrameIntegrator(np.linspace(0.0, 1.0, n), jit=False)
    u = rng.normal(size=(B, n, 3))
    gamma = 1.0 + rng.random((B, n))
    many = fi.many(u, gamma)
    for b in range(B):
        one = fi.reference(u[b], gamma[b])
        assert np.array_equal(many[b].r, one.r) and np.array_equal(many[b].R, one.R)


def test_auto_integrator_switches_after_the_threshold(monkeypatch):
    """``jit=None`` stays on numpy for THRESHOLD node-calls, then compiles (if it can)."""
    n = 11
    monkeypatch.setattr(_jit, "THRESHOLD", 3 * n)
    fi = FrameIntegrator(np.linspace(0.0, 1.0, n))
    u = np.zeros((n, 3))
    for _ in range(3):
        fi(u)
        assert fi._switch.module is None
    fi(u)
    assert (fi._switch.module is not False) == _jit.available()


def test_module_switch_forces_the_numpy_path(monkeypatch, rng):
    n = 16
    fi = FrameIntegrator(np.linspace(0.0, 1.0, n), jit=True)
    monkeypatch.setattr(_jit, "ENABLED", False)
    assert fi._kernel() is None
    u = rng.normal(size=(n, 3))
    shape = fi(u)
    ref = fi.reference(u)
    assert np.array_equal(shape.r, ref.r) and np.array_equal(shape.R, ref.R)


_PROBE = (
    "import sys\n"
    "{pre}\n"
    "import numpy as np\n"
    "from rod import FrameIntegrator, _jit\n"
    "fi = FrameIntegrator(np.linspace(0, 1, 9), jit=True)\n"
    "fi(np.ones((9, 3)))\n"
    "print(_jit.ENABLED, fi._kernel() is not None, sys.modules.get('numba') is not None)\n"
)


def _probe(pre: str = "", **env) -> list[str]:
    out = subprocess.run([sys.executable, "-c", _PROBE.format(pre=pre)], check=True,
                         capture_output=True, text=True, env={**os.environ, **env})
    return out.stdout.split()


def test_environment_variable_disables_the_kernel_and_numba():
    assert _probe(TROPISM_NO_JIT="1") == ["False", "False", "False"]


def test_missing_numba_falls_back_to_numpy():
    assert _probe("sys.modules['numba'] = None", TROPISM_NO_JIT="") == ["True", "False",
                                                                        "False"]


def test_importing_rod_does_not_import_numba():
    """Short runs must not pay for numba: only a compiled call imports it."""
    code = "import sys, rod; print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True)
    assert out.stdout.split() == ["False"]


@needs_numba
def test_without_a_cache_the_auto_integrator_waits_longer(monkeypatch):
    """Where numba cannot cache (every process compiles) the switch comes later."""
    import types

    real = _jit.kernels()
    monkeypatch.setitem(_jit._loaded, "_kernels", types.SimpleNamespace(
        CACHED=False, shape_into=real.shape_into, shapes_into=real.shapes_into))
    n = 11
    monkeypatch.setattr(_jit, "THRESHOLD", 2 * n)
    monkeypatch.setattr(_jit, "THRESHOLD_UNCACHED", 5 * n)
    fi = FrameIntegrator(np.linspace(0.0, 1.0, n))
    u = np.zeros((n, 3))
    for _ in range(5):
        fi(u)
        assert fi._switch.module is None
    fi(u)
    assert fi._switch.module is not None


def test_warm_reports_the_cache():
    info = warm()
    assert info["available"] == _jit.available()
    if info["cached"]:
        assert os.path.isdir(info["cache_dir"])


def test_an_integrator_pickles_after_it_switched(rng):
    """Sweeps ship integrators between processes: the kernel is looked up again."""
    import pickle

    n = 12
    fi = FrameIntegrator(np.linspace(0.0, 1.0, n), jit=True)
    u = rng.normal(size=(n, 3))
    before = fi(u)
    again = pickle.loads(pickle.dumps(fi))
    _assert_same(again(u), before, n)
