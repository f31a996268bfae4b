"""Hostile input, one case per class the fuzzing pass found: each is refused with one
line naming the key (or the file), or runs to finite outputs, or stops with one line
naming the time, the quantity and the likely cause. (The generated cases are in
tests/test_fuzz.py.)"""

import os
import re

import numpy as np
import pytest

from coupling import ScenarioError
from tropism import load_scenario, scenario_to_toml
from tropism._scenario_io import apply_overrides, tomllib


def base_table():
    return {
        "name": "t",
        "rod": {"nodes": 11},
        "time": {"end": 0.1, "dt": 0.01},
        "stimulus": [{"type": "phototropism", "C": 1.0, "U": 1.0,
                      "light": {"position": [1.0, 1.0, 0.0]}}],
    }


def refused(source, overrides=None) -> ScenarioError:
    """The refusal of a scenario, checked to be one line naming a non-empty key."""
    with pytest.raises(ScenarioError) as info:
        load_scenario(source, overrides)
    err = info.value
    msg = str(err)
    assert err.key and msg.startswith(err.key), msg
    assert "\n" not in msg and "\r" not in msg and msg.isprintable(), msg
    return err


# -- the file itself ---------------------------------------------------------------------

def test_a_file_that_is_not_utf8_is_named(tmp_path):
    f = tmp_path / "latin1.toml"
    f.write_bytes('name = "tige\xe9"\n'.encode("latin-1"))
    err = refused(f)
    assert err.key == str(f) and "not UTF-8" in err.detail and "0xe9" in err.detail


def test_random_bytes_and_a_binary_file(tmp_path, rng):
    f = tmp_path / "noise.toml"
    f.write_bytes(bytes(rng.integers(128, 256, 200, dtype=int).tolist()))
    assert "not UTF-8" in refused(f).detail
    g = tmp_path / "nul.toml"
    g.write_bytes(b'name = "a\x00b"\n')  # UTF-8, but a NUL is not TOML
    assert "not valid TOML" in refused(g).detail


def test_deep_nesting_in_a_file_and_in_a_table(tmp_path):
    f = tmp_path / "deep.toml"
    f.write_text("name = " + "[" * 5000 + "]" * 5000 + "\n")
    assert "nested too deeply" in refused(f).detail
    deep = 1.0
    for _ in range(2000):
        deep = [deep]
    t = base_table()
    t["rod"]["length"] = deep
    assert "nested deeper" in refused(t).detail


def test_a_byte_order_mark_is_read_past_and_a_device_is_named(tmp_path):
    """A UTF-8 file saved with a BOM (some editors do) was 'not valid TOML (at line 1,
    column 1)'; /dev/null was 'no scenario file at this path'."""
    from tropism._scenario_io import preset_text

    f = tmp_path / "bom.toml"
    f.write_bytes(b"\xef\xbb\xbf" + preset_text("fig4-s1-C0.1").encode())
    assert load_scenario(str(f)).name == "fig4-s1-C0.1"
    if os.path.exists("/dev/null"):
        err = refused("/dev/null")
        assert err.key == "/dev/null" and "not a regular file" in err.detail


def test_a_directory_is_not_a_scenario(tmp_path):
    d = tmp_path / "folder.toml"
    d.mkdir()
    assert "is a folder" in refused(d).detail
    assert "is a folder" in refused(tmp_path).detail


def test_missing_file_and_preset_are_named(tmp_path):
    assert refused(tmp_path / "none.toml").key == str(tmp_path / "none.toml")
    err = refused("fig5-Q1-C25")
    assert err.key == "fig5-Q1-C25" and "did you mean 'fig5-Q1-C2.5'" in err.detail


# -- keys and text -----------------------------------------------------------------------

@pytest.mark.parametrize("key,shown", [
    ("", '""'),
    ("a\nb", '"a\\nb"'),
    ("tab\there", '"tab\\there"'),
    ("\x1b[31mred", '"\\u001b[31mred"'),
    ("a.b", '"a.b"'),
    ("🌱", '"🌱"'),
])
def test_unknown_keys_are_shown_as_toml_writes_them(key, shown):
    """An unknown key is named as a TOML key: quoted and escaped when not bare, so that
    the empty key names something and a newline cannot split the message."""
    t = base_table()
    t["rod"][key] = 1
    err = refused(t)
    assert err.key == f"rod.{shown}", err.key
    assert "unknown key" in err.detail


def test_control_characters_in_messages_are_escaped():
    t = base_table()
    t["time"]["scheme"] = "heun\nrk4\x07"
    err = refused(t)
    assert err.key == "time.scheme" and "\\n" in err.detail


def test_unicode_names_round_trip():
    from tropism import scenario_to_toml

    for name in ("stem 🌱", "tab\tand\nnewline", "nul\x00", "\u2028sep", "é" * 300):
        sc = load_scenario(base_table(), {"name": name})
        again = load_scenario(tomllib.loads(scenario_to_toml(sc)))
        assert again == sc and again.name == name


def test_a_lone_surrogate_is_refused():
    err = refused(base_table(), {"name": "a\ud800b"})
    assert err.key == "name" and "Unicode" in err.detail


def test_long_values_are_shortened_in_messages():
    err = refused(base_table(), {"time.scheme": "x" * 10_000})
    assert len(str(err)) < 200


# -- overrides of the wrong shape --------------------------------------------------------

@pytest.mark.parametrize("overrides,key", [
    (["stimulus=3"], "stimulus"),
    (["rod=[1]"], "rod"),
    (["stimulus=3", "stimulus.0.C=1"], "stimulus"),
    (["stimulus.0.C.y=1"], "stimulus.0.C"),
    (["stimulus.0.light.position.x=1"], "stimulus.0.light.position.x"),
    (["stimulus.0.light.position.7=1"], "stimulus.0.light.position.7"),
    (["name.x=1"], "name"),
    (["stimulus.0=1"], "stimulus.0"),
    (["stimulus.\u00b2.C=1"], 'stimulus."\u00b2"'),
    (["stimulus.-1.C=1"], "stimulus.-1"),
    (["stimulus.0.type=[1]"], "stimulus.0.type"),
    (["stimulus.0.type={a=1}"], "stimulus.0.type"),
    (["time.scheme=[1]"], "time.scheme"),
    (["transport.fem=[[1]]"], "transport.fem[0]"),
    (["rod..x=1"], 'rod.""'),
    (["=1"], '""'),
    (["rod.nodes"], "rod.nodes"),
])
def test_overrides_of_the_wrong_shape_are_refused(overrides, key):
    err = refused(base_table(), overrides)
    assert err.key == key, str(err)


def test_a_swapped_stimulus_type_names_the_stray_key():
    """``stimulus.0.type=nutation`` on a phototropism keeps its light: refused."""
    err = refused(base_table(), ["stimulus.0.type=nutation"])
    assert err.key == "stimulus.0.light" and "unknown key" in err.detail


def test_an_entry_of_a_vector_can_be_set():
    sc = load_scenario("fig5-Q1-C2.5", ["rod.base.position.2=0.5"])
    assert sc.rod.base.position == (0.0, 0.0, 0.5)


def test_override_values_are_copied():
    value = [1.0, 2.0, 3.0]
    t = apply_overrides(base_table(), {"rod.base.position": value})
    t["rod"]["base"]["position"].append(4.0)
    assert value == [1.0, 2.0, 3.0]


def test_overrides_must_be_key_value_strings():
    assert refused(base_table(), [3]).key == "3"
    assert refused(base_table(), "time.end=1").key == "overrides"


# -- numbers -----------------------------------------------------------------------------

@pytest.mark.parametrize("value", [10**400, -(10**400)])
def test_an_integer_beyond_the_float_range(value):
    err = refused(base_table(), {"rod.length": value})
    assert err.key == "rod.length" and "finite" in err.detail


def test_numpy_numbers_and_arrays_are_overrides_like_python_ones():
    """A parameter loop's np.int64, np.float64 and arrays are taken as the numbers and
    lists they hold (they were refused as 'must be an integer, got np.int64(21)')."""
    sc = load_scenario("fig5-Q1-C2.5", {"rod.nodes": np.int64(21), "time.end": np.float64(0.5),
                                        "stimulus.0.light.position": np.array([2.0, 1, 0])})
    assert sc.rod.nodes == 21 and sc.time.end == 0.5
    assert tuple(sc.stimulus[0].light.position) == (2.0, 1.0, 0.0)
    err = refused("fig5-Q1-C2.5", {"rod.nodes": np.bool_(True)})  # a bool stays refused
    assert err.key == "rod.nodes"


def test_an_integer_beyond_pythons_digit_limit(tmp_path):
    """Over 4300 digits Python's int()/str() raise ValueError (its own limit): in the
    Python API, in --set and in a file, each is refused naming the key or the file."""
    err = refused(base_table(), {"time.end": 10**5000})
    assert err.key == "time.end" and "digits" in err.detail
    digits = "9" * 5000
    err = refused("fig5-Q1-C2.5", [f"time.end={digits}"])  # (--set passes KEY=VALUE)
    assert err.key == "time.end" and "4300 digits" in err.detail
    f = tmp_path / "big.toml"
    f.write_text(f"[time]\nend = {digits}\n")
    err = refused(str(f))
    assert err.key == str(f) and "4300 digits" in err.detail


@pytest.mark.parametrize("value", [float("nan"), float("inf"), 1e300 * 1e10])
def test_a_non_finite_integer_field(value):
    err = refused(base_table(), {"rod.nodes": value})
    assert err.key == "rod.nodes" and "integer" in err.detail


# -- sizes -------------------------------------------------------------------------------

def test_nodes_beyond_the_magnitude_bound():
    err = refused(base_table(), {"rod.nodes": 99999999999999999999999999999101})
    assert err.key == "rod.nodes" and "digits" in err.detail


def test_nodes_beyond_memory_name_the_estimate():
    """1e11 nodes: ~ 2e14 B for the frames alone, more than any machine this runs on."""
    err = refused(base_table(), {"rod.nodes": 10**11})
    assert err.key == "rod.nodes" and "GB of memory" in err.detail


def test_memory_estimate_against_a_given_memory():
    from coupling._limits import check_run_size, memory_estimate

    # 1001 nodes, 11 output times: 1001 (11 x 176 + 2048) B; loaded adds 88 n^2 B
    assert memory_estimate(1001, 11, False) == 1001 * (11 * 176 + 2048)
    assert memory_estimate(1001, 11, True) == 1001 * (11 * 176 + 2048) + 88 * 1001**2
    assert check_run_size(1.0, 0.01, 0.1, 1001, False, memory=10**8) is None
    key, why = check_run_size(1.0, 0.01, 0.1, 1001, True, memory=10**7)
    assert key == "rod.nodes" and "equilibrium" in why


def test_a_pole_counts_as_a_load_in_the_memory_estimate(monkeypatch):
    """A pole-only run solves the equilibrium (rod.Equilibrium, the dense n^2 fallback)
    like a heavy or a canopy one; the memory check used to count only self-weight and
    corners."""
    import coupling._resolve as resolve
    from coupling._limits import check_run_size

    assert load_scenario("pole-dance").loaded and not load_scenario("fig5-Q1-C2.5").loaded
    seen = []

    def spy(end, dt, every, nodes, loaded, memory=None):
        seen.append(loaded)
        return check_run_size(end, dt, every, nodes, loaded, memory)

    monkeypatch.setattr(resolve, "check_run_size", spy)
    load_scenario("pole-dance")
    assert seen and all(seen)


@pytest.mark.parametrize("overrides,key,words", [
    ({"time.end": 1e12, "time.output_every": 1e-12, "time.dt": 1.0}, "time.output_every",
     "output intervals"),
    ({"time.end": 1e300, "time.output_every": 1e-300}, "time.end", "at most"),
    ({"time.end": 1.0, "time.dt": 1e-9}, "time.dt", "time steps"),
    ({"time.dt": 1e-300}, "time.dt", ">= 1e-12"),
    ({"rod.radius": 1e-300}, "rod.radius", ">= 1e-12"),
    ({"stimulus.0.C": 1e300}, "stimulus.0.C", "at most 1e+12"),
    ({"rod.base.position": [0.0, 0.0, -1e13]}, "rod.base.position[2]", "at most"),
    ({"transport.n_rho": 10**6}, "transport.n_rho", "<= 200"),
    ({"transport.axial_refine": 10**6}, "transport.axial_refine", "<= 64"),
])
def test_counts_and_magnitudes_beyond_range(overrides, key, words):
    err = refused(base_table(), overrides)
    assert err.key == key and words in err.detail, str(err)


def test_a_derived_default_beyond_range_is_named():
    """Q = 40 k / a = 2e15 with k = 1e12: the resolved file could not be loaded again."""
    t = base_table()
    t["stimulus"] = [{"type": "gravitropism", "C": 1.0, "k": 1e12}]
    err = refused(t)
    assert err.key == "stimulus.0.Q" and "derived" in err.detail


# -- directions of any magnitude ---------------------------------------------------------

def _run(overrides):
    from tropism import simulate

    return simulate(load_scenario("fig4-s2-C1", {"time.end": 0.2, "rod.nodes": 21,
                                                 "time.dt": 0.02, **overrides}))


@pytest.mark.parametrize("overrides", [
    {"mechanics.gravity": [0.0, 0.0, -1e300]},
    {"mechanics.gravity": [0.0, 0.0, -5e-324]},
    {"rod.base.d1": [-5e299, 0.0, 0.0], "rod.base.d3": [0.0, 0.0, 1e-300]},
    {"rod.base.d3": [0.0, 0.0, 1e300], "rod.base.d1": [1e-300, 0.0, 0.0]},
])
def test_directions_are_normalised_whatever_their_norm(overrides):
    """A direction is its unit vector: the run is that of the unit vectors (to
    round-off: the scaled normalisation is exact up to an ulp per entry)."""
    unit = {k: [float(x != 0) * (1 if x > 0 else -1) for x in v] for k, v in overrides.items()}
    a, b = _run(overrides), _run(unit)
    assert np.isfinite(a.r).all() and np.isfinite(a.R).all()
    assert np.allclose(a.r, b.r, rtol=0, atol=1e-14) and np.allclose(a.R, b.R, rtol=0,
                                                                        atol=1e-14)


@pytest.mark.parametrize("axis", [[0.0, 0.0, 1e-300], [0.0, 0.0, 1e300]])
def test_a_pole_axis_is_a_direction_whatever_its_norm(axis):
    """A pole's axis is normalised like every direction (found by fuzzing: 1e-300 was an
    internal error): the run is that of the unit axis, to an ulp per entry."""
    from tropism import simulate

    def run(ax):
        return simulate(load_scenario("pole-dance", {"time.end": 0.1, "rod.nodes": 21,
                                                     "obstacle.0.axis": ax}), progress=False)

    a, b = run(axis), run([0.0, 0.0, 1.0])
    assert np.allclose(a.r, b.r, rtol=0, atol=1e-14)


def test_a_zero_pole_axis_is_refused_naming_it():
    assert refused("pole-dance", {"obstacle.0.axis": [0.0, 0.0, 0.0]}).key == "obstacle.0.axis"


def test_a_far_light_runs_to_finite_outputs():
    from tropism import simulate

    res = simulate(load_scenario(base_table(), {"stimulus.0.light.position": [1e12, 0, 0]}))
    assert all(np.isfinite(v).all() for v in (res.r, res.R, res.u, res.kappa, res.tau))


# -- stability of autotropism ------------------------------------------------------------

def test_autotropism_beyond_the_stability_limit_is_refused():
    err = refused(base_table(), {"growth.autotropism": 1e3, "time.dt": 0.5, "time.end": 9.0})
    assert err.key == "time.dt" and "growth.autotropism" in err.detail
    assert "xi dt < 2" in err.detail and "time.dt < 0.002" in err.detail
    refused(base_table(), {"growth.autotropism": 200.0})  # xi dt = 2 exactly: no decay


@pytest.mark.filterwarnings("ignore::coupling.ResolutionWarning")  # euler at z = 1.9
@pytest.mark.parametrize("scheme,factor", [
    ("euler", lambda z: 1 - z),
    ("heun", lambda z: 1 - z + z * z / 2),
])
@pytest.mark.parametrize("z", [0.5, 1.9])
def test_autotropism_per_step_factor_is_the_scheme_s(scheme, factor, z):
    """Autotropism alone, d u/dt = -xi u: every step multiplies u by the scheme's factor
    R(z), z = xi dt; |R| < 1 on 0 < z < 2 (the limit the check enforces). Exact up to
    round-off (1e-12 over 10 steps)."""
    from tropism import simulate

    xi, dt = z / 0.01, 0.01
    t = {"time": {"end": 0.1, "dt": dt, "output_every": 0.1, "scheme": scheme},
         "rod": {"nodes": 5, "initial_curvature": [0.3, -0.2]},
         "growth": {"autotropism": xi}}
    res = simulate(load_scenario(t))
    ratio = res.uhat[-1, :, :2] / np.array([0.3, -0.2])
    assert abs(factor(z)) < 1
    assert np.allclose(ratio, factor(z) ** 10, rtol=1e-12, atol=0)


# -- the run-time guard ------------------------------------------------------------------

def _grav(**ov):
    return load_scenario("fig4-s2-C1", {"time.end": 0.2, "time.dt": 0.01, "rod.nodes": 21,
                                        "time.output_every": 0.02, **ov})


def _poison(monkeypatch, after: float, value):
    """Make the gravitropic law return ``value`` from time ``after`` on."""
    from coupling import _laws

    rate = _laws.GravitropismLaw.rate

    def poisoned(self, ctx):
        out = rate(self, ctx)
        if ctx.t > after:
            out[3, 0] = value(out[3, 0])
        return out

    monkeypatch.setattr(_laws.GravitropismLaw, "rate", poisoned)


def test_a_state_turning_non_finite_stops_before_it_is_written(monkeypatch, tmp_path):
    """A NaN rate at t > 0.1: the run stops naming the time and the quantity; every
    output time written before stays readable and finite."""
    from coupling import SimulationError
    from tropism import load_run, simulate

    _poison(monkeypatch, 0.1, lambda v: np.nan)
    with pytest.raises(SimulationError) as info:
        simulate(_grav(), tmp_path / "run")
    msg = str(info.value)
    assert "intrinsic curvature uhat" in msg and "non-finite at t = 0.1" in msg
    assert "likely cause" in msg
    res = load_run(tmp_path / "run")
    assert res.t[-1] == pytest.approx(0.1) and np.isfinite(res.r).all()
    rows = (tmp_path / "run" / "tip.csv").read_text().splitlines()[1:]
    assert len(rows) == len(res.t)
    assert np.isfinite(np.array([r.split(",") for r in rows], float)).all()


def test_an_overflow_in_a_law_is_the_guard_s_message(monkeypatch):
    """numpy's overflow raises inside the loop (no RuntimeWarning printed) and stops the
    run with the time, as under the tests' np.seterr(all='raise')."""
    from coupling import SimulationError
    from tropism import simulate

    _poison(monkeypatch, 0.05, lambda v: np.float64(1e308) * 10.0)
    with np.errstate(all="warn"):  # what a user's session has
        with pytest.raises(SimulationError, match=r"floating-point overflow .* t = 0\.05"):
            simulate(_grav())


def test_frames_orthonormal_to_the_named_tolerance():
    """|R^T R - I| <= ORTHO_TOL = 1e-9 passes (a run's frames are at ~1e-15); a rotation
    perturbed by 1e-8 stops the run."""
    import dataclasses

    from coupling import ORTHO_TOL, RunGuard, Simulation, SimulationError
    from rod import RodShape

    sim = Simulation(_grav())
    frame = sim.observe()
    guard = RunGuard(sim.S)
    guard.frame(frame)
    R = frame.shape.R
    assert np.abs(np.einsum("nki,nkj->nij", R, R) - np.eye(3)).max() < 1e-3 * ORTHO_TOL
    for eps, stops in ((1e-11, False), (1e-8, True)):
        bad = R.copy()
        bad[5, 0, 0] += eps
        sh = RodShape(S=frame.shape.S, s=frame.shape.s, r=frame.shape.r, R=bad)
        f = dataclasses.replace(frame, shape=sh)
        if stops:
            with pytest.raises(SimulationError, match="orthonormality"):
                guard.frame(f)
        else:
            guard.frame(f)


# -- resolution --------------------------------------------------------------------------

def test_under_resolved_in_time_and_space_warns_with_the_fix():
    """Gravitropism with C = 1e6: the first step turns the stem by ~C dt L |f| (> 0.5
    rad): reduce time.dt; the curvature it builds turns segments by more than 0.5 rad:
    increase rod.nodes."""
    from coupling import ResolutionWarning
    from tropism import simulate

    with pytest.warns(ResolutionWarning) as rec:
        res = simulate(_grav(**{"stimulus.0.C": 1e6}))
    msgs = [str(w.message) for w in rec]
    assert any("reduce time.dt" in m for m in msgs)
    assert any("increase rod.nodes (to >= " in m for m in msgs)
    assert res.warnings == msgs and len(msgs) == 2  # once per kind


def test_under_resolved_in_space_only_names_only_the_nodes():
    """A stem coiled by its initial curvature (u h = 0.6 rad per segment), nothing
    changing: the nodes are the cause, not the step."""
    from coupling import ResolutionWarning
    from tropism import simulate

    t = {"time": {"end": 0.1, "dt": 0.05}, "rod": {"nodes": 11, "initial_curvature": [6, 0]}}
    with pytest.warns(ResolutionWarning) as rec:
        simulate(load_scenario(t))
    (msg,) = [str(w.message) for w in rec]
    assert "increase rod.nodes (to >= 13)" in msg and "time.dt" not in msg


def test_the_presets_resolution_is_left_alone():
    """A preset at its own nodes and dt warns of nothing (fig4-s4-C50 turns the stem by
    0.16 rad in its largest step)."""
    import warnings

    from coupling import ResolutionWarning
    from tropism import simulate

    with warnings.catch_warnings():
        warnings.simplefilter("error", ResolutionWarning)
        simulate(load_scenario("fig4-s4-C50", {"time.end": 0.2}))


def test_a_signal_faster_than_the_steps_warns_with_the_fix():
    """An oscillator at omega = 1e4 turns 200 rad in a step of 0.02: fem mode carried the
    sampled source along the stem and ended with the tip 0.40 off the resolved run,
    without a word (the closed form 0.005 off). Both modes now warn at t = 0, naming the
    stimulus and the dt that resolves it; the SI's oscillators (omega dt <= 0.17) and a
    day-night light do not warn."""
    import warnings

    from coupling import ResolutionWarning, SimulationError
    from tropism import simulate

    for model in ("closed-form", "fem"):
        sc = load_scenario("fig8a-nutation", {"time.end": 0.04, "stimulus.0.omega": 1e4,
                                              "transport.model": model})
        with pytest.warns(ResolutionWarning) as rec:
            res = simulate(sc)
        (msg,) = [str(w.message) for w in rec]
        assert msg.startswith("at t = 0, the oscillator of stimulus.0") and \
            "turns by 200 rad a step" in msg and "reduce time.dt (to <= 5e-05)" in msg
        assert res.warnings == [msg]
    light = {"stimulus.0.light.omega": 40.0, "time.end": 0.1}  # 1.6 rad a step of 0.04
    with pytest.warns(ResolutionWarning, match=r"the light of stimulus\.0 .* 1\.6 rad"):
        simulate(load_scenario("fig6-s5-day-night", light))
    with warnings.catch_warnings():
        warnings.simplefilter("error", ResolutionWarning)
        for name in ("fig8c-nutation-alpha1.5", "fig6-s5-day-night"):
            simulate(load_scenario(name, {"time.end": 0.1}))
    with pytest.raises(SimulationError, match=r"oscillator .* \(time\.strict = true\)"):
        simulate(load_scenario("fig8a-nutation", {"stimulus.0.omega": 1e4,
                                                  "time.strict": True}))


def test_strict_stops_at_the_first_resolution_problem():
    from coupling import SimulationError
    from tropism import simulate

    with pytest.raises(SimulationError, match=r"at t = 0, one step turns .* reduce time\.dt "
                                              r".*\(time\.strict = true\)"):
        simulate(_grav(**{"stimulus.0.C": 1e6, "time.strict": True}))


# -- the run folder ----------------------------------------------------------------------

def _dead_pid() -> int:
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                       capture_output=True, text=True, check=True)
    return int(p.stdout)


def test_rerun_into_a_run_folder_needs_overwrite(tmp_path):
    """A second run into the same folder is refused naming it; with overwrite the
    previous run's frames, plots, default exports and temporary files of killed runs are
    cleared."""
    from tropism import load_run, simulate
    from tropism._scenario_io import plain_name

    out = tmp_path / "run"
    simulate(_grav(**{"time.end": 0.1}), out)
    err = pytest.raises(ScenarioError, simulate, _grav(), out).value
    assert err.key == str(out) and "--overwrite" in err.detail
    pid = _dead_pid()
    stale = [out / "rod" / "rod_00099.vtp", out / "plots" / "shape.png",
             out / f".rod.pvd.tmp{pid}", out / "rod" / f".rod_00003.vtp.tmp{pid}",
             out / "mechanics.csv"]
    (out / "plots").mkdir()
    for f in stale:
        f.write_text("stale")
    live = out / f".rod.pvd.tmp{__import__('os').getppid()}"  # a live process's: kept
    live.write_text("in use")
    keep = out / "notes.txt"  # not a run's output
    keep.write_text("mine")
    # tropism export's default files (RUN/NAME.nc|.csv|.parquet) were left beside the new
    # run, with the old run's times; another scenario's name is not this run's export
    name = plain_name(_grav().name)
    exports = [out / f"{name}{suffix}" for suffix in (".nc", ".csv", ".parquet")]
    other = out / "another-scenario.nc"
    for f in [*exports, other]:
        f.write_text("stale export")
    res = simulate(_grav(**{"time.end": 0.04}), out, overwrite=True)
    assert not any(f.exists() for f in stale + exports)
    assert live.exists() and keep.exists() and other.exists()
    assert len(list((out / "rod").glob("*.vtp"))) == len(res.t) == 3
    assert len(load_run(out).t) == 3


@pytest.mark.parametrize("many", [False, True])
def test_a_scenario_refused_at_set_up_leaves_the_previous_run_whole(tmp_path, many):
    """``run --overwrite`` with a section mesh that does not read cleared the previous
    run (its csv files and frames) before the set-up refused the mesh, exit 2: bad input
    had a side effect. The set-up now comes first; the previous run loads as it was."""
    from tropism import load_run, simulate, simulate_many

    out = tmp_path / "run"
    first = simulate(_grav(**{"time.end": 0.1}), out)
    before = {f.relative_to(out): f.read_bytes() for f in out.rglob("*") if f.is_file()}
    bad = tmp_path / "bad.vtu"
    bad.write_text("<VTKFile> truncated")
    sc = _grav(**{"transport.model": "fem", "rod.section.shape": "mesh",
                  "rod.section.mesh": str(bad)})
    with pytest.raises(ScenarioError) as info:
        simulate_many([sc], [out], overwrite=True) if many else \
            simulate(sc, out, overwrite=True)
    assert info.value.key == "rod.section.mesh"
    after = {f.relative_to(out): f.read_bytes() for f in out.rglob("*") if f.is_file()}
    assert after == before
    assert np.array_equal(load_run(out).tip, first.tip)


def test_stale_temporaries_are_removed_from_a_fresh_folder(tmp_path):
    from tropism import simulate

    out = tmp_path / "run"
    (out / "tissue").mkdir(parents=True)
    pid = _dead_pid()
    stale = [out / f".tip.csv.tmp{pid}", out / "tissue" / f".tissue_00000.tmp{pid}.vtu"]
    for f in stale:
        f.write_text("x")
    simulate(_grav(**{"time.end": 0.02}), out)
    assert not any(f.exists() for f in stale)


def test_a_file_as_the_run_folder_is_refused(tmp_path):
    from tropism import simulate

    f = tmp_path / "file"
    f.write_text("x")
    err = pytest.raises(ScenarioError, simulate, _grav(), f).value
    assert err.key == str(f) and "not a folder" in err.detail


# -- the command line --------------------------------------------------------------------

def _main(capsys, *argv):
    from tropism.cli import main

    code = main(list(argv))
    cap = capsys.readouterr()
    return code, cap.err.splitlines()


def test_cli_rerun_refused_then_overwritten(tmp_path, capsys):
    out = str(tmp_path / "run")
    args = ["run", "fig4-s2-C1", "-q", "-o", out, "--set", "time.end=0.05"]
    assert _main(capsys, *args) == (0, [])
    code, err = _main(capsys, *args)
    assert code == 2 and len(err) == 1 and out in err[0] and "--overwrite" in err[0]
    assert _main(capsys, *args, "--overwrite") == (0, [])


def test_cli_resolution_warnings_are_one_line_each(tmp_path, capsys):
    code, err = _main(capsys, "run", "fig4-s2-C1", "-q", "-o", str(tmp_path / "r"),
                      "--set", "stimulus.0.C=1e6", "--set", "time.end=0.05")
    assert code == 0 and len(err) == 2, err
    assert all(line.startswith("tropism: warning: at t = ") for line in err)


def test_cli_strict_stops_with_status_1(tmp_path, capsys):
    code, err = _main(capsys, "run", "fig4-s2-C1", "-q", "-o", str(tmp_path / "r"),
                      "--set", "stimulus.0.C=1e6", "--set", "time.strict=true")
    assert code == 1 and len(err) == 1 and err[0].startswith("tropism: run stopped: at t = 0")
    assert "reduce time.dt" in err[0]


def test_cli_an_internal_error_is_one_line_and_status_3(monkeypatch, tmp_path, capsys):
    import tropism._api

    def broken(*args, **kwargs):
        return {}["no such key"]

    monkeypatch.setattr(tropism._api, "simulate", broken)
    code, err = _main(capsys, "run", "fig4-s2-C1", "-o", str(tmp_path / "r"))
    assert code == 3 and err == ["tropism: internal error: KeyError: 'no such key' (rerun "
                                 "with --debug for the traceback)"]
    code, err = _main(capsys, "--debug", "run", "fig4-s2-C1", "-o", str(tmp_path / "r"))
    assert code == 3 and err[0] == "Traceback (most recent call last):"
    assert err[-1].startswith("tropism: internal error: KeyError")


def test_cli_debug_shows_the_traceback_of_a_user_error(capsys):
    code, err = _main(capsys, "--debug", "run", "fig4-s2-C1", "--set", "time.dt=-1")
    assert code == 2 and err[0] == "Traceback (most recent call last):"
    assert err[-1] == "tropism: error: time.dt: must be > 0, got -1.0"


def test_cli_subprocess_refusals_are_one_line(tmp_path):
    """Through a real process (the interpreter's own warnings included): one stderr line,
    exit 2, no traceback, for a file that is not text and for a deep nesting."""
    import subprocess
    import sys

    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"\xff\xfe\x00garbage")
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 3000 + "]" * 3000)
    for f in (bad, deep):
        p = subprocess.run([sys.executable, "-m", "tropism.cli", "run", str(f)],
                           capture_output=True, text=True, cwd=tmp_path)
        assert p.returncode == 2 and len(p.stderr.splitlines()) == 1, p.stderr
        assert str(f) in p.stderr and "Traceback" not in p.stderr


@pytest.mark.parametrize("damage", ["pvd", "vtp", "empty", "metrics"])
def test_a_damaged_run_folder_is_named(tmp_path, damage):
    from tropism import load_run, simulate

    out = tmp_path / "run"
    simulate(_grav(**{"time.end": 0.04}), out)
    if damage == "pvd":
        (out / "rod.pvd").write_text("<VTKFile")
    elif damage == "vtp":
        (out / "rod" / "rod_00001.vtp").write_bytes(b"\x00garbage")
    elif damage == "empty":
        (out / "rod.pvd").write_text('<?xml version="1.0"?><VTKFile><Collection/></VTKFile>')
    else:
        (out / "metrics.csv").unlink()
    err = pytest.raises(ScenarioError, load_run, out).value
    named = {"pvd": out / "rod.pvd", "vtp": out / "rod" / "rod_00001.vtp",
             "empty": out / "rod.pvd", "metrics": out}[damage]  # (the file, where known)
    assert err.key == str(named) and "cannot be read" in err.detail


def test_a_pole_through_the_stem_is_refused():
    """Poles are solid: a pole whose axis passes closer than its radius plus the stem's
    to the initial stem is refused; one just outside is accepted."""
    t = base_table()
    t["obstacle"] = [{"type": "pole", "point": [0.05, 0.0, 0.0], "radius": 0.05}]
    err = refused(t)
    assert err.key == "obstacle.0.point" and "overlaps the stem" in err.detail
    t["obstacle"][0]["point"] = [0.0701, 0.0, 0.0]  # 0.05 + 0.02 = 0.07
    load_scenario(t)


# The start-up overlap checks see the stem's initial shape (curved by
# rod.initial_curvature) and each obstacle's real geometry (a finite pole, the corner's
# block): the audit's reproducers, each refused at load with exit status 2 naming the key
# (they passed, then failed or jumped in the run) or run (they were refused).
OVERLAPS = [
    # (preset, overrides, key named, words)
    ("fig5-Q1-C2.5", ['obstacle=[{type="corner", point=[1,-1,0]}]'], "obstacle.0.point",
     "the clamped base is 1 inside"),
    ("fig7de-canopy-escape", ["obstacle.0.point=[1,-1,0]"], "obstacle.0.point",
     "the clamped base is 1 inside"),
    ("fig7de-canopy-escape", ["obstacle.0.point=[0.5,0.5,0]"], "obstacle.0.point",
     "the centreline at S = 1 is 0.5 inside"),
    ("pole-dance", ["rod.initial_curvature=[0,-3]", "obstacle.0.point=[-0.25,0,0]"],
     "obstacle.0.point", "the pole overlaps the stem"),
    ("fig5-Q1-C2.5", ["rod.initial_curvature=[0,3]",
                      "stimulus.0.light.position=[-0.30975,0.3325,0]"],
     "stimulus.0.light", "inside the stem"),
]


@pytest.mark.parametrize("preset,overrides,key,words", OVERLAPS)
def test_cli_an_obstacle_or_light_in_the_initial_stem_is_status_2(tmp_path, capsys, preset,
                                                                    overrides, key, words):
    sets = [a for ov in ["time.end=0.1", *overrides] for a in ("--set", ov)]
    for cmd in (["validate", preset], ["run", preset, "-q", "-o", str(tmp_path / "r")]):
        code, err = _main(capsys, *cmd, *sets)
        assert code == 2 and len(err) == 1, (code, err)
        assert err[0].startswith(f"tropism: error: {key}: ") and words in err[0], err
    assert not (tmp_path / "r").exists()  # refused before the run folder is made


@pytest.mark.parametrize("preset,overrides", [
    # the curved stem is nowhere near the light (the straight one passes through it)
    ("fig5-Q1-C2.5", ["rod.initial_curvature=[0,3]", "stimulus.0.light.position=[0,1,0]"]),
    # a finite pole ending 0.2 below the base, and a horizontal one 4.5 beside the stem
    # (their infinite axes cross the stem)
    ("pole-dance", ["obstacle.0.point=[0,0,-0.5]", "obstacle.0.length=0.3"]),
    ("pole-dance", ["obstacle.0.point=[5,0,0.5]", "obstacle.0.axis=[1,0,0]",
                    "obstacle.0.length=1"]),
])
def test_cli_an_obstacle_or_light_clear_of_the_initial_stem_runs(tmp_path, capsys, preset,
                                                                 overrides):
    sets = [a for ov in ["time.end=0.1", *overrides] for a in ("--set", ov)]
    assert _main(capsys, "run", preset, "-q", "-o", str(tmp_path / "r"), *sets) == (0, [])


def _curved(**ov):
    """A stem curved into an arc of radius 1/3 in its d1-d3 plane (the default base:
    vertical, d1 = e_x), ``(table, mid node, outward unit normal there)``."""
    from coupling._resolve import initial_shape

    t = base_table()
    t["rod"] = {"nodes": 41, "initial_curvature": [0.0, 3.0]}
    t.update(ov)
    r = initial_shape(load_scenario(t)).r
    m = r.shape[0] // 2
    out = r[m] - 0.5 * (r[m - 1] + r[m + 1])  # away from the centre of the arc
    return t, r[m], out / np.linalg.norm(out)


@pytest.mark.parametrize("eps,refused_", [(-1e-4, True), (1e-4, False)])
def test_a_pole_against_the_curved_stem_is_measured_on_its_shape(eps, refused_):
    """A pole across the arc's plane, its axis ``a + c + eps`` from the arc's convex side
    (the check on a straight stem saw its axis 0.3 from the centreline)."""
    t, rm, n = _curved()
    c, a = 0.05, 0.02
    t["obstacle"] = [{"type": "pole", "point": (rm + (a + c + eps) * n).tolist(),
                      "radius": c, "axis": [0.0, 1.0, 0.0]}]
    if refused_:
        err = refused(t)
        assert err.key == "obstacle.0.point" and "the pole overlaps the stem" in err.detail
        assert f"axis {a + c + eps:.3g} from the centreline" in err.detail, err.detail
    else:
        load_scenario(t)


@pytest.mark.parametrize("eps,refused_", [(-1e-4, True), (1e-4, False)])
def test_a_light_by_the_curved_stem_is_measured_on_its_shape(eps, refused_):
    t, rm, n = _curved()
    t["stimulus"][0]["light"]["position"] = (rm + (0.02 + eps) * n).tolist()
    if refused_:
        err = refused(t)
        assert err.key == "stimulus.0.light" and "inside the stem" in err.detail
    else:
        load_scenario(t)


def test_a_finite_pole_is_measured_with_its_end_cap():
    """A pole along the stem's axis, below the base: its cap's distance decides (the
    infinite axis runs through the stem)."""
    t = base_table()
    for gap, ok in [(0.001, True), (-0.001, False)]:
        # the cap's top (point + length + radius) at -(a + gap) below the base
        t["obstacle"] = [{"type": "pole", "point": [0.0, 0.0, -1.0], "radius": 0.05,
                          "length": 1.0 - 0.05 - 0.02 - gap}]
        if ok:
            load_scenario(t)
        else:
            assert refused(t).key == "obstacle.0.point"


def test_a_stem_on_the_block_s_face_is_not_an_overlap():
    """The block sees the centreline (as the equilibrium does): a straight stem lying on
    its face x = px is accepted, one 1e-6 inside it refused, naming where."""
    t = base_table()
    t["obstacle"] = [{"type": "corner", "point": [0.0, 0.5, 0.0]}]
    t["rod"]["base"] = {"d3": [0.0, 1.0, 0.0], "d1": [-1.0, 0.0, 0.0]}
    load_scenario(t)
    t["obstacle"][0]["point"] = [1e-6, 0.5, 0.0]
    err = refused(t)
    assert err.key == "obstacle.0.point", err
    assert "x <= 1e-06, y >= 0.5 overlaps the stem at t = 0" in err.detail, err.detail
    assert "1e-06 inside it" in err.detail, err.detail


def test_the_checked_initial_shape_is_the_loop_s():
    """The overlap checks measure the shape the time loop starts from (a tilted, curved
    base)."""
    from coupling import Simulation
    from coupling._resolve import initial_shape

    t = base_table()
    t["rod"] = {"nodes": 31, "initial_curvature": [1.5, -2.0]}
    t["rod"]["base_rotation"] = {"tilt": 0.7}
    sc = load_scenario(t)
    sim = Simulation(sc)
    _, shape = sim.mechanics.configuration(0.0, sim.uhat, sim.gamma)
    np.testing.assert_allclose(initial_shape(sc).r, shape.r, rtol=0, atol=1e-12)
    np.testing.assert_allclose(initial_shape(sc).R, shape.R, rtol=0, atol=1e-12)


def test_a_stretch_beyond_the_axial_transport_s_range_stops_the_run_naming_it(tmp_path):
    """fem mode, growth.rate at its bound: the stretch leaves the range the axial
    transport solves within the first steps; the run stops with the time and the
    quantity (found by the long edge profile: it escaped as a TissueError)."""
    from coupling import SimulationError
    from tropism import simulate

    sc = load_scenario("fig5-Q1-C2.5", {"transport.model": "fem", "transport.n_rho": 3,
                                        "rod.nodes": 11, "time.end": 0.05,
                                        "growth.rate": 1e12})
    with pytest.raises(SimulationError, match=r"t = [0-9.e-]+: gamma the growth stretch"):
        simulate(sc, tmp_path / "run", progress=False)
    assert (tmp_path / "run" / "tip.csv").read_text().count("\n") >= 2  # t = 0 kept


def test_simulate_takes_a_scenario_and_says_how_to_load_one():
    """``simulate("fig5-Q1-C2.5")`` failed deep inside with an AttributeError."""
    import tropism

    for bad in ("fig5-Q1-C2.5", {"rod": {}}, None):
        with pytest.raises(TypeError, match="takes a Scenario"):
            tropism.simulate(bad)


def test_simulate_many_refuses_two_scenarios_in_one_folder(tmp_path):
    """Both ran and the folder silently held the second's run."""
    import tropism

    sc = tropism.load_scenario("fig8a-nutation", {"time.end": 0.1})
    with pytest.raises(ScenarioError, match="same run folder"):
        tropism.simulate_many([sc, sc], [tmp_path / "m", tmp_path / "m"])
    assert not (tmp_path / "m").exists()


def test_simulate_many_refuses_a_single_path_and_an_uncallable_on_done(tmp_path):
    """``simulate_many([sc], "/tmp/x")`` said "12 outdirs for 1 scenarios" (the string's
    characters); ``on_done=5`` ran the whole batch and wrote its folders, then raised
    "'int' object is not callable"."""
    import tropism

    sc = tropism.load_scenario("fig8a-nutation", {"time.end": 0.1})
    with pytest.raises(TypeError, match="the single path"):
        tropism.simulate_many([sc], str(tmp_path / "x"))
    with pytest.raises(TypeError, match="on_done must be callable"):
        tropism.simulate_many([sc], [tmp_path / "x"], on_done=5)
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("end,every,n", [(10.0, 1e10, 2), (0.2, 1e12, 2), (1.0, 1.0, 2),
                                         (1.0, 0.1, 11), (1.0, 0.3, 5), (1.0, 1 + 1e-10, 2),
                                         (1.0, 1 - 1e-10, 2), (3.0, 1.0 + 1e-12, 4)])
def test_output_times_run_from_zero_to_the_end(end, every, n):
    """0, every, 2 every, ... and ``end`` itself, ``n`` in all; an ``output_every`` beyond
    ``time.end`` gave the single time ``[end]``: the run wrote t = 0 and ran nothing."""
    from coupling._result import output_times

    t = output_times(end, every)
    assert t[0] == 0.0 and t[-1] == end and np.all(np.diff(t) > 0) and t.size == n


def test_an_output_interval_beyond_the_end_still_runs_to_the_end(tmp_path):
    from tropism import simulate

    sc = load_scenario("fig5-Q1-C2.5", {"rod.nodes": 21, "time.end": 0.2,
                                        "time.output_every": 1e12, "output.vtk": False})
    res = simulate(sc, tmp_path / "run")
    assert list(res.t) == [0.0, 0.2] and not np.allclose(res.tip[0], res.tip[-1])


def test_a_table_override_sets_its_keys_and_leaves_the_rest():
    """``{"time": {"end": 1}}`` (and ``rod.nodes = 21`` unquoted in a sweep's ``[set]``,
    which TOML reads as a table) replaced the whole table: time.dt fell from the preset's
    0.02 to the default 1e-3, the base direction to the default, silently. A table value
    now sets only the keys it holds, as the dotted keys do."""
    as_table = load_scenario("fig5-Q1-C2.5", {"time": {"end": 1}, "rod": {"nodes": 21}})
    dotted = load_scenario("fig5-Q1-C2.5", {"time.end": 1, "rod.nodes": 21})
    assert as_table == dotted and as_table.time.dt == 0.02
    assert as_table.rod.base.d3 == load_scenario("fig5-Q1-C2.5").rod.base.d3
    nested = tomllib.loads('[set]\nrod.nodes = 21\nstimulus.0.C = 1.5\n')["set"]
    assert load_scenario("fig5-Q1-C2.5", nested) == load_scenario(
        "fig5-Q1-C2.5", {"rod.nodes": 21, "stimulus.0.C": 1.5})
    assert load_scenario("fig5-Q1-C2.5", ["rod={nodes=21}"]) == load_scenario(
        "fig5-Q1-C2.5", ["rod.nodes=21"])
    # a light's table is a choice of kinds: replaced whole (a point light made a plane wave)
    wave = load_scenario("fig5-Q1-C2.5", {"stimulus.0.light": {"direction": [1.0, 0, 0]}})
    assert wave.stimulus[0].light.position is None
    assert wave.stimulus[0].light.direction == (1.0, 0.0, 0.0)


@pytest.mark.parametrize("overrides,key,words", [
    ({"stimulus.00.C": 1.0}, "stimulus.00", "write the index 00 as 0"),
    ({"rod.base.d3.01": 1.0}, "rod.base.d3.01", "as 1"),
    ({"rod": {}}, "rod", "empty table"),
])
def test_an_index_with_leading_zeros_or_an_empty_table_is_refused(overrides, key, words):
    """``stimulus.00.C`` named stimulus.0.C a second time and passed the fit's and the
    sweep's duplicate checks (the last one won, the table showed the first)."""
    with pytest.raises(ScenarioError) as info:
        load_scenario("fig5-Q1-C2.5", overrides)
    assert info.value.key == key and words in info.value.detail


@pytest.mark.parametrize("kw,error,words", [
    (dict(outdir=""), ScenarioError, "outdir: is empty"),
    (dict(progress="yes"), TypeError, "progress must be True or False or None"),
    (dict(observers=5), TypeError, "observers must be a list"),
    (dict(observers=[5]), TypeError, "has none of the methods"),
])
def test_simulate_refuses_arguments_it_would_misread(kw, error, words, tmp_path,
                                                     monkeypatch):
    """``simulate(sc, "")`` wrote the run folder into the current folder, ``progress=
    "yes"`` and ``observers=[5]`` were taken silently, ``observers=5`` was a bare
    TypeError from deep inside the loop."""
    from tropism import simulate

    monkeypatch.chdir(tmp_path)
    sc = _grav(**{"time.end": 0.02})
    with pytest.raises(error, match=words):
        simulate(sc, **kw)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("overrides,refused", [
    ({"time.end": 1.0, "time.output_every": 1e-5}, None),  # exactly 100,000 intervals
    # and with the ratio's rounding above (0.1 / 1e-6 = 100000.00000000001)
    ({"time.end": 0.1, "time.output_every": 1e-6}, None),
    ({"time.end": 0.2, "time.output_every": 2e-6}, None),
    ({"time.end": 1.0, "time.output_every": 0.99999e-5}, "time.output_every"),
    ({"time.end": 1.0, "time.dt": 1e-7, "time.output_every": 0.5}, None),  # 1e7 steps
    ({"time.end": 1.0, "time.dt": 0.99e-7, "time.output_every": 0.5}, "time.dt"),
])
def test_the_output_and_step_limits_are_the_ratios_the_docs_state(overrides, refused):
    """``time.end / output_every`` up to 100,000 and ``time.end / dt`` up to 1e7 are
    allowed, as documented; the checks counted two more output times (and the steps
    the outputs' too), refusing exactly the documented limit with a message giving the
    limit itself as the count ("gives 1e+05 output times, more than 100,000")."""
    sc = dict(overrides, **{"output.vtk": False})
    if refused is None:
        load_scenario("fig5-Q1-C2.5", sc)
        return
    with pytest.raises(ScenarioError) as info:
        load_scenario("fig5-Q1-C2.5", sc)
    assert info.value.key == refused
    shown, limit = (float(x.replace(",", "")) for x in
                    re.findall(r"= ([\d.e+]+) .* than ([\d,]+)", info.value.detail)[0])
    assert shown > limit


def test_a_loaded_run_keeps_its_resolution_warnings(tmp_path):
    """``load_run(...).warnings`` was always empty: the run folder did not keep them. An
    under-resolved run (few nodes for its curvature) now lists them in warnings.json,
    and the loaded result has the run's own."""
    import warnings

    from coupling import ResolutionWarning
    from tropism import load_run, simulate

    sc = load_scenario("fig4-s4-C50", {"rod.nodes": 5, "time.end": 0.5, "output.vtk": True})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ResolutionWarning)
        res = simulate(sc, tmp_path / "run")
    assert res.warnings and load_run(tmp_path / "run").warnings == res.warnings


def test_a_section_table_override_replaces_the_section_whole(tmp_path):
    """A section is a choice of kinds (disk, ellipse with a and b, mesh with its file):
    merging {shape = "ellipse", a, b} into a meshed section kept its mesh and refused it;
    merging {shape = "disk"} into an ellipse kept a and b."""
    ell = load_scenario("fig5-Q1-C2.5", ['rod.section={shape="ellipse",a=0.02,b=0.01}'])
    disk = load_scenario("fig5-Q1-C2.5", {"rod.section.shape": "ellipse",
                                          "rod.section.a": 0.02, "rod.section.b": 0.01})
    assert ell == disk
    back = apply_overrides(tomllib.loads(scenario_to_toml(ell)),
                           {"rod.section": {"shape": "disk"}})
    assert back["rod"]["section"] == {"shape": "disk"}


def test_public_functions_refuse_arguments_of_the_wrong_kind_naming_them(tmp_path):
    """A table, None or a number where a Scenario, a Result, a section or a path goes was
    an AttributeError deep inside (scenario_to_toml({}), fig_shapes(None),
    solve_drift(None, ...)) or pathlib's "expected str, bytes or os.PathLike"."""
    import tissue
    import tropism
    from tropism.plot import fig_shapes, fig_tip, plot_run
    from tropism.render import render_run, render_still

    for call, args, words in (
            (tropism.scenario_to_toml, ({},), "a Scenario is needed"),
            (tropism.scenario_table, (5,), "a Scenario is needed"),
            (fig_shapes, (None,), "fig_shapes takes a Result"),
            (fig_tip, ("runs/x",), "fig_tip takes a Result"),
            (plot_run, (None, tmp_path / "p"), "plot_run takes a Result"),
            (render_still, (None, tmp_path / "s.png"), "render_still takes a Result"),
            (render_run, ({}, tmp_path / "r"), "render_run takes a Result"),
            (tropism.export_result, (None, "csv"), "export_result takes a Result"),
            (tropism.load_run, (None,), "load_run takes a run folder's path"),
            (tropism.simulate, (_grav(), 5), "outdir must be a run folder's path")):
        with pytest.raises(TypeError, match=words):
            call(*args)
    assert list(tmp_path.iterdir()) == []
    p = tissue.DriftParams(k=1.0, Q=1.0, r0=0.5, C_in=1.0, C_out=0.5, D=0.1)
    for args, key in (((None, p, (0.0, 1.0)), "section"),
                      ((tissue.disk(1.0, 0.3, ring=0.5), {}, (0.0, 1.0)), "params")):
        with pytest.raises(tissue.TissueError) as info:
            tissue.solve_drift(*args)
        assert info.value.key == key
    # strings and bools where numbers go: float("1") and float(True) took them, where
    # DriftParams and a scenario refuse them
    sec = tissue.disk(1.0, 0.3, ring=0.5)
    for call, key in ((lambda: tissue.disk("1", 0.1), "radius"),
                      (lambda: tissue.disk(True, 0.1), "radius"),
                      (lambda: tissue.solve_drift(sec, p, ("0", "1")), "f"),
                      (lambda: tissue.solve_drift(sec, p, (0.0, 1.0), order=True), "order"),
                      (lambda: tissue.DriftOperator(sec, p).field((0.0, 1.0), D="0.1"), "D")):
        with pytest.raises(tissue.TissueError) as info:
            call()
        assert info.value.key == key


def test_too_few_nodes_for_the_equilibrium_are_bad_input():
    """rod.nodes = 3 is a valid rod, but the equilibrium (self-weight, obstacles) needs 4:
    validate said ok and the run was an internal error (ValueError, exit 3)."""
    for preset in ("fig7-G0.25-Cgrav1", "pole-dance"):
        err = pytest.raises(ScenarioError, load_scenario, preset, {"rod.nodes": 3}).value
        assert err.key == "rod.nodes" and ">= 4" in err.detail
        load_scenario(preset, {"rod.nodes": 4})
    load_scenario("fig4-s2-C1", {"rod.nodes": 3})  # (no loads: 3 nodes run)
