"""The compiled path of the time loop agrees with the reference loop to round-off.

:mod:`coupling._fast_kernels` evaluates the same closed-form laws, frames (Magnus order
4 or 2) and time scheme as :class:`coupling.Simulation` with ``compiled=False``, in the
same order of operations except for the frames: the numpy path composes the segment
motions by a Hillis-Steele scan, the kernel one after the other (tests/test_kernels.py:
at most ``8 n eps`` relative per shape, ~1e-14 at n = 101). Each step feeds that shape
error into the rates, and the laws are Lipschitz in the shape with constants of order
``C`` (up to 50 here) times the step, so over the few hundred steps of these runs the
differences stay a few hundred times ``n eps``: measured <= 3e-14 on every preset.
``ROUND_OFF = 1e-10`` (relative to the size of each quantity) leaves four orders of
margin and is still six orders below the scheme's discretisation error (Heun, dt ~ 1e-2:
~1e-4), so any law or breakpoint handled differently fails it.
"""

import hashlib
from pathlib import Path

import numpy as np
import pytest

import tropism
from coupling import ResolutionWarning, Simulation, _fast
from rod import _jit

ROUND_OFF = 1e-10

needs_numba = pytest.mark.skipif(not _jit.available(),
                                 reason=f"compiled kernels unavailable: {_jit.reason}")


def _short(name, extra=None, end=0.4):
    """A preset cut to ``end`` (a few dozen steps), VTK off."""
    sc = tropism.load_scenario(name, {"time.end": end, "output.vtk": False, **(extra or {})})
    return sc


ELIGIBLE = [n for n in tropism.preset_names()
            if _fast.ineligible(Simulation(_short(n))) is None]

# the laws' options the presets leave out, on short runs
VARIANTS = {
    "tip-growth": ("fig5-Q1-C2.5", {"growth.model": "tip", "growth.beta": 1.0}, 0.4),
    "photo-latency": ("fig5-Q1-C2.5", {"stimulus.0.latency": 0.13}, 0.4),
    "grav-latency": ("fig4-s2-C1", {"stimulus.0.latency": 0.05}, 0.2),
    "nutation-latency": ("fig8a-nutation", {"stimulus.0.latency": 0.07}, 0.3),
    "touch-latency": ("fig9a-cucumber-touch", {"stimulus.1.latency": 0.3}, 2.0),
    "thigmo-freeze": ("fig8d-s7-thigmotropism", None, 3.0),  # nodes reach khat
    "euler": ("fig4-s3-C10", {"time.scheme": "euler"}, 0.2),
    "magnus-2": ("fig5-Q5-C2.5", {"rod.magnus_order": 2}, 0.4),
    "light-direction": ("fig5-Q1-C2.5", {"stimulus.0.light": {"direction": [1.0, 0.0, 0.3]}},
                        0.4),
    "autotropism-growth": ("fig6-s6-day-night-autotropism", {"growth.rate": 0.5}, 1.0),
    # delay lines longer than their first allocation (256 entries): grown mid-run
    "slow-signal": ("fig5-Q1-C2.5", {"stimulus.0.U": 0.02}, 8.0),
    "long-latency": ("fig4-s2-C1", {"stimulus.0.latency": 2.5}, 3.0),
}


def _assert_agree(ref, fast):
    assert np.array_equal(ref.t, fast.t)
    for name in ("r", "R", "uhat", "u", "gamma", "kappa"):
        a, b = getattr(ref, name), getattr(fast, name)
        scale = max(1.0, float(np.abs(a).max()))
        err = float(np.abs(a - b).max()) / scale
        assert err <= ROUND_OFF, f"{name}: {err:.3g}"
    for key in ("length", "alignment", "curvature"):
        a, b = ref.metrics[key], fast.metrics[key]
        assert np.abs(a - b).max() <= ROUND_OFF * max(1.0, float(np.abs(a).max())), key


def _both(sc):
    ref = Simulation(sc, compiled=False)
    fast = Simulation(sc, compiled=True)
    a = ref.run()
    b = fast.run()
    assert ref._fast is None and fast._fast is not None  # each took its path
    return a, b


@needs_numba
@pytest.mark.parametrize("name", ELIGIBLE)
def test_presets_agree(name):
    _assert_agree(*_both(_short(name)))


@needs_numba
@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_law_options_agree(variant):
    name, extra, end = VARIANTS[variant]
    sc = _short(name, extra, end)
    a, b = _both(sc)
    _assert_agree(a, b)
    if variant == "thigmo-freeze":
        k = np.hypot(b.uhat[-1, :, 0], b.uhat[-1, :, 1])
        assert np.isclose(k.max(), Simulation(sc).contact.khat, rtol=1e-12)


def test_eligible_presets_cover_every_law():
    types = {st.type for n in ELIGIBLE for st in _short(n).stimulus}
    assert types == {"gravitropism", "phototropism", "nutation", "thigmotropism"}


@pytest.mark.parametrize("name, why", [("fig7-G0.25-Cgrav1", "loads"),
                                       ("pole-dance", "loads")])
def test_ineligible_runs_take_the_reference(name, why):
    sim = Simulation(_short(name, end=0.02), compiled=True)
    assert why in _fast.ineligible(sim)
    assert not _fast.worth_compiling(sim, True)


def test_fem_is_ineligible():
    sc = _short("fig5-Q1-C2.5", {"transport.model": "fem", "transport.h": 0.01}, 0.02)
    assert "FEM" in _fast.ineligible(Simulation(sc))


@needs_numba
def test_observers_hear_every_step():
    """An observer with ``step`` is told of each step as in the reference loop; one with
    ``steps`` of the stretches, adding up to the same count."""

    class Each:
        def __init__(self):
            self.n = 0

        def step(self, sim):
            self.n += 1

    class Stretch(Each):
        def steps(self, sim, count):
            self.n += count

    sc = _short("fig5-Q1-C2.5", {"stimulus.0.latency": 0.13})
    ref, each, stretch = Each(), Each(), Stretch()
    a = Simulation(sc, compiled=False).run([ref])
    b = Simulation(sc, compiled=True).run([each])
    c = Simulation(sc, compiled=True).run([stretch])
    assert ref.n == each.n == stretch.n > 0
    _assert_agree(a, b)
    _assert_agree(a, c)


@needs_numba
def test_python_stepping_takes_the_state_back():
    """Stepping a compiled simulation by hand hands the state back to the Python loop."""
    sc = _short("fig5-Q1-C2.5", {"stimulus.0.latency": 0.05})
    ref = Simulation(sc, compiled=False)
    sim = Simulation(sc, compiled=True)
    sim._fast = _fast.FastStepper([sim])
    for s in (ref, sim):
        s.advance_to(0.1)
    assert sim._fast is not None
    for s in (ref, sim):
        s.step(0.02)
    assert sim._fast is None
    assert np.abs(ref.state["uhat"] - sim.state["uhat"]).max() <= ROUND_OFF


def test_short_runs_stay_on_the_reference_by_default():
    """The ski-rental rule: a run much cheaper than numba's start-up is not compiled."""
    sim = Simulation(_short("fig5-Q1-C2.5", end=0.02))
    assert _fast._estimate(sim) < _fast.STARTUP_WARM
    if not _fast.loaded():
        assert not _fast.worth_compiling(sim, None)


def test_frame_kernels_fingerprint():
    """numba's cache of the stage kernels does not see edits of the frame kernels they
    inline: ``FRAMES_SOURCE`` must be updated (which invalidates the cache) with them."""
    pytest.importorskip("numba")
    from coupling import _fast_kernels

    src = Path(_jit.__file__).with_name("_kernels.py").read_bytes()
    assert hashlib.sha256(src).hexdigest() == _fast_kernels.FRAMES_SOURCE


def _mixed():
    """Scenarios of three batchable structures (two of them repeated with other
    parameters), one with loads and one FEM-free nutation alone."""
    scs = [_short("fig5-Q1-C2.5", {"stimulus.0.C": c}) for c in (0.5, 1.5, 2.5)]
    scs += [_short("fig4-s2-C1", {"stimulus.0.C": c, "stimulus.0.latency": 0.05}, 0.2)
            for c in (1.0, 3.0)]
    scs += [_short("fig7-G0.25-Cgrav1", end=0.05), _short("fig8a-nutation", end=0.2)]
    scs.insert(2, _short("fig5-Q5-C0.5", {"growth.rate": 0.3}))
    scs += [_short("fig5-Q1-C2.5", {"stimulus.0.U": u}, 6.0) for u in (0.02, 0.03)]
    return scs


def test_simulate_many_equals_simulate(tmp_path):
    """One Result per scenario, in order, each equal to simulate()'s (the reference loop
    for the loaded one) to round-off; run folders written where asked."""
    scs = _mixed()
    outdirs = [tmp_path / f"p{i}" if i % 2 else None for i in range(len(scs))]
    many = tropism.simulate_many(scs, outdirs)
    assert len(many) == len(scs)
    for sc, res, out in zip(scs, many, outdirs, strict=True):
        assert res.scenario.name == sc.name
        _assert_agree(Simulation(sc, compiled=False).run(), res)
        if out is not None:
            tip = np.loadtxt(out / "tip.csv", delimiter=",", skiprows=1)
            assert np.allclose(tip[:, 1:4], res.r[:, -1], rtol=0, atol=1e-9)


@needs_numba
def test_a_batch_equals_its_rods_run_alone():
    """Batched rods take the same operations as alone: equal bit for bit."""
    scs = _mixed()
    batched = tropism.simulate_many(scs)
    alone = tropism.simulate_many(scs, batch=False)
    for a, b in zip(batched, alone, strict=True):
        assert np.array_equal(a.r, b.r) and np.array_equal(a.uhat, b.uhat)


@needs_numba
def test_simulate_many_keeps_going_past_a_failure():
    """A scenario whose stem reaches its light fails alone; ``errors="return"`` puts its
    error in its place, as the reference loop words it."""
    reach = {"stimulus.0.light": {"position": [0.15, 0.95, 0.0]}, "stimulus.0.C": 5.0}
    scs = [_short("fig5-Q1-C2.5", end=2.0), _short("fig5-Q1-C2.5", reach, 2.0)]
    with pytest.raises(tropism.SimulationError) as ref:
        Simulation(scs[1], compiled=False).run()
    ok, failed = tropism.simulate_many(scs, errors="return")
    assert isinstance(failed, tropism.SimulationError)
    assert str(failed) == str(ref.value)
    _assert_agree(Simulation(scs[0], compiled=False).run(), ok)
    with pytest.raises(tropism.SimulationError):
        tropism.simulate_many(scs)


@needs_numba
def test_resolution_warnings_as_the_reference_gives_them():
    """The run guard's warnings (a step or a segment turning more than MAX_TURN) are the
    reference's, word for word: the kernels watch the same turns in every step."""
    sc = _short("fig4-s4-C50", {"rod.nodes": 11, "time.dt": 0.05}, 1.0)
    got = []
    for compiled in (False, True):
        with pytest.warns(ResolutionWarning) as rec:
            res = Simulation(sc, compiled=compiled).run()
        got.append((res.warnings, [str(w.message) for w in rec]))
    assert got[0] == got[1]
    assert len(got[0][0]) == 2  # one per kind: the time step and the segments
    with pytest.warns(ResolutionWarning):
        many = tropism.simulate_many([sc, _short("fig4-s4-C50", {"rod.nodes": 11,
                                                                 "time.dt": 0.05,
                                                                 "stimulus.0.C": 40.0}, 1.0)])
    assert many[0].warnings == got[0][0]  # batched: each run its own guard


def test_strict_runs_take_the_reference():
    sim = Simulation(_short("fig5-Q1-C2.5", {"time.strict": True}))
    assert "strict" in _fast.ineligible(sim)


def test_no_jit_keeps_the_python_loop(tmp_path):
    """``TROPISM_NO_JIT=1``: compiled=True and simulate_many run the Python loop, with its
    results, and numba is never imported."""
    import os
    import subprocess
    import sys

    code = (
        "import sys, numpy as np, tropism\n"
        "from coupling import Simulation, _fast\n"
        "sc = tropism.load_scenario('fig5-Q1-C2.5', {'time.end': 0.2, 'output.vtk': False})\n"
        "s = Simulation(sc, compiled=True); r = s.run()\n"
        "a = Simulation(sc, compiled=False).run()\n"
        "m = tropism.simulate_many([sc, sc])\n"
        "assert s._fast is None and not _fast.loaded()\n"
        "assert all(np.array_equal(x.r, a.r) for x in (r, *m))\n"
        "assert 'numba' not in sys.modules\n"
    )
    env = {**os.environ, "TROPISM_NO_JIT": "1"}
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                       text=True, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
