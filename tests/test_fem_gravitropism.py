"""FEM mode for gravitropism: the drift problem on the section drives the rod (issue 3)."""


import numpy as np
import pytest

from coupling import Simulation
from tropism import load_scenario, simulate
from tropism._vtk import read_pvd
from tropism.analytical.laws import sine_law_steady_angle

FEM = {"transport.model": "fem"}


def test_fem_reproduces_the_closed_form_in_its_regime():
    """Default tissue parameters (k/Q = a/40, D = 0): the wall term is ~exp(-20), so
    M2 = k f2 (C_in - C_out)/Q^2 holds to ~1e-9 and, with beta derived from C, the two
    modes agree to that level along the whole rotating-base run (tolerance 1e-7 L)."""
    ov = {"time.end": 1.0}
    a = simulate(load_scenario("fig4-s3-C10", ov))
    b = simulate(load_scenario("fig4-s3-C10", {**ov, **FEM}))
    assert np.abs(a.tip - b.tip).max() < 1e-7
    assert np.abs(a.uhat - b.uhat).max() < 1e-6


def _initial_rate(overrides):
    sc = load_scenario({"time": {"end": 1.0}, "rod": {"nodes": 11, "base": {
        "d3": [1.0, 0, 0], "d1": [0, 0.6, 0.8]}}, "mechanics": {"gravity": [0, 0, -1.0]},
        "stimulus": [{"type": "gravitropism", "C": 2.0}]}, overrides)
    sim = Simulation(sc)
    d = sim.rates(0.0, sim.state, accepted=True)
    f = np.array([sc.mechanics.g @ [0, 0.6, 0.8], sc.mechanics.g @ [0, -0.8, 0.6]])
    uh, _ = sim.growth_field.curvature(d["B"]) if "B" in d else (d["uhat"], None)
    return uh[0, :2], 2.0 * np.array([f[1], -f[0]]), sim


def test_wall_reached_the_closed_form_overstates():
    """k/Q = a/2 (transport length reaching the wall from r0 = a/2): auxin piles up on the
    wall and the response is weaker than the closed form C (f2, -f1) (validation/section.py
    regime map). The ratio equals M2_fem / M2_closed of the drift solution itself."""
    fem, closed, sim = _initial_rate({**FEM, "stimulus.0.Q": 2.0 / 0.02})
    ratio = np.linalg.norm(fem) / np.linalg.norm(closed)
    assert 0.2 < ratio < 0.9
    src = sim.sources[0]
    m = src.response.moments(np.array([[0.0, 1.0]]))[0]
    p = src.params
    assert abs(ratio - m[2] / (p.k * (p.C_in - p.C_out) / p.Q**2)) < 1e-3


def test_in_regime_initial_rate_is_the_closed_form():
    fem, closed, _ = _initial_rate(FEM)
    assert np.abs(fem - closed).max() < 1e-8 * np.abs(closed).max()


def test_ellipse_bends_by_its_own_second_moments():
    """SI Eqs. 16, 19 on an ellipse: d uhat1/dt = beta M2 / I1 = C f2 and
    d uhat2/dt = -beta M1 / I2 = -C f1 I1/I2 (Eq. 34's constant carries I2, not I1)."""
    a, b = 0.03, 0.015
    fem, closed, sim = _initial_rate({**FEM, "rod.section.shape": "ellipse",
                                      "rod.section.a": a, "rod.section.b": b,
                                      "rod.radius": 0.03, "stimulus.0.r0": 0.0075})
    I1, I2 = sim.growth_field.section.I1, sim.growth_field.section.I2
    assert abs(I1 / I2 - (b / a) ** 2) < 0.01 * (b / a) ** 2  # polygonal section, O(h^2)
    assert abs(fem[0] / closed[0] - 1) < 1e-3
    assert abs(fem[1] / closed[1] - I1 / I2) < 1e-3


def test_fem_autotropism_reaches_the_gudermannian():
    """SI Eq. 21 on the growth field: -xi (g - gbar) relaxes the curvature, and the sine
    law with autotropism reaches theta = arcsin(tanh(CS/xi)) in fem mode too (same bound
    as the closed-form test, plus the drift moments' 1e-9)."""
    C, xi = 1.0, 1.0
    sc = load_scenario({"time": {"end": 40.0, "dt": 0.05},
                        "rod": {"nodes": 101, "base": {"d3": [1.0, 0, 0], "d1": [0, 1.0, 0]}},
                        "growth": {"autotropism": xi}, "mechanics": {"gravity": [0, -1.0, 0]},
                        "transport": {"model": "fem"},
                        "stimulus": [{"type": "gravitropism", "C": C}]})
    res = simulate(sc)
    d3 = res.R[-1][:, :, 2]
    theta = np.arctan2(d3[:, 1], d3[:, 0])
    assert np.abs(theta - sine_law_steady_angle(res.S, C, xi)).max() < 1e-6
    assert np.abs(res.gamma[-1] - 1).max() < 1e-9  # A* = mean auxin: no axial growth


def test_diffusion_changes_the_response():
    """Diffusion length sqrt(D/Q) reaching from the ring to the wall (D = 0.1, Q = 2000:
    0.007 vs a - r0 = 0.01): auxin spreads to the wall and the response drops (~0.59 of
    the closed form), a finding the closed form cannot show; sqrt(D/Q) = 7e-4 (D = 1e-3)
    leaves it within 1e-4. Monotone in D."""
    fem0, closed, _ = _initial_rate(FEM)
    ratios = [np.linalg.norm(_initial_rate({**FEM, "transport.D": D})[0])
              / np.linalg.norm(closed) for D in (1e-3, 0.1, 0.5)]
    assert abs(ratios[0] - 1) < 1e-4
    assert 0.4 < ratios[1] < 0.8
    assert ratios[2] < ratios[1]


def test_tissue_output_and_g_moments(tmp_path):
    """tissue.pvd: the 3D stem with g and auxin_gravitropism; the moments of the written g
    on a section are that node's uhat (SI Eq. 16)."""
    pv = pytest.importorskip("pyvista")
    res = simulate(load_scenario("fig4-s2-C1", {**FEM, "time.end": 0.2,
                                                "output.tissue_stations": 3}), tmp_path)
    entries = read_pvd(tmp_path / "tissue.pvd")
    assert len(entries) >= 2
    grid = pv.read(tmp_path / entries[-1][1])
    assert {"g", "auxin_gravitropism"} <= set(grid.point_data.keys())
    sim = Simulation(res.scenario)
    sec = sim.growth_field.section
    n_sec = sec.w0.size
    g_mid = np.asarray(grid["g"]).reshape(3, n_sec)[1]  # station 1 = the middle node
    j = (res.S.size - 1) // 2
    scale = np.abs(res.uhat[-1]).max()
    # float32 in the file: relative 1e-6 of the largest |g| on the section
    tol = 1e-6 * np.abs(g_mid).max() * np.abs(sec.w2).sum() / sec.I1 + 1e-12
    assert abs(g_mid @ sec.w2 / sec.I1 - res.uhat[-1][j, 0]) < max(tol, 1e-6 * scale)


def test_fem_bad_input():
    from coupling import ScenarioError

    with pytest.raises(ScenarioError, match=r"stimulus\.0\.r0"):
        load_scenario("fig4-s2-C1", {**FEM, "stimulus.0.r0": 0.05})
    with pytest.raises(ScenarioError, match=r"stimulus\.0\.C_in"):
        load_scenario("fig4-s2-C1", {**FEM, "stimulus.0.C_out": 2.0})
    with pytest.raises(ScenarioError, match=r"rod\.section\.a"):
        load_scenario("fig4-s2-C1", {**FEM, "rod.section.shape": "ellipse"})
