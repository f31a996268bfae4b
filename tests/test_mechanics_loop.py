"""Self-weight and contact inside the time loop (SI Secs. 6, 8D, 8G)."""


import numpy as np
import pytest

from coupling import ScenarioError
from rod import Pole, proximity
from tropism import load_run, load_scenario, simulate
from tropism.analytical import fitted_order

# The equilibrium solver converges to |F| <= 1e-10 max|m| (rod/_equilibrium.py); a
# residual above this bound at any accepted step would be a silent failure.
RESIDUAL_BOUND = 1e-9


@pytest.fixture(scope="module")
def heavy():
    return simulate(load_scenario("fig7-G2.5-Cgrav1", {"time.end": 3.0}))


def test_residual_bound_at_every_step(heavy):
    eq = heavy.equilibrium
    assert eq is not None and eq["t"].size > 100  # one entry per accepted step
    assert np.all(eq["residual"] < RESIDUAL_BOUND)
    assert eq["iterations"].max() <= 4  # warm starts


def test_self_weight_makes_the_stem_sag(heavy):
    light = simulate(load_scenario("fig7-G2.5-Cgrav1", {"time.end": 3.0,
                                                         "mechanics.self_weight": 0.0}))
    assert light.equilibrium is None
    assert heavy.tip[-1, 1] < light.tip[-1, 1] - 0.1
    assert np.abs(heavy.u - heavy.uhat).max() > 0.1  # u != uhat under load


def test_small_weight_cantilever_in_the_loop():
    """A horizontal straight stem, no stimulus: Euler-Bernoulli tip deflection G/8 at
    t = 0 (relative error O(G^2): 1.6e-5 at G = 1e-2, tolerance 1e-4)."""
    G = 1e-2
    sc = load_scenario({"time": {"end": 0.01, "dt": 0.01},
                        "rod": {"base": {"d3": [1.0, 0, 0], "d1": [0, 1.0, 0]}},
                        "mechanics": {"gravity": [0, -1.0, 0], "self_weight": G}})
    res = simulate(sc)
    assert abs(-res.tip[0, 1] / (G / 8) - 1) < 1e-4


def test_canopy_contact_is_compressive_and_on_the_corner():
    res = simulate(load_scenario("fig7de-canopy-escape", {"time.end": 5.0}))
    eq = res.equilibrium
    on = np.isfinite(eq["contact_S"])
    assert on.sum() > 10, "the stem never met the corner"
    assert np.all(eq["contact_force"][on] >= 0)  # never adhesive
    # in contact at the end (t = 5): the centreline passes through the corner at S_c;
    # linear interpolation between nodes (h = 0.01, curvature ~1) errs by ~h^2 k/8
    assert eq["t"][-1] == res.t[-1] and on[-1]
    S_c = eq["contact_S"][-1]
    r = np.array([np.interp(S_c, res.S, res.r[-1][:, k]) for k in range(3)])
    assert np.linalg.norm(r[:2] - [1.0, 1.2]) < 1e-4


def test_pole_dance_contact_event():
    """Nutation until the first pole contact (detected, SI Sec. 8G), then thigmotropism
    about it; before it the stem kept clear of the pole, after it the stem below S_c
    holds its curvature."""
    res = simulate(load_scenario("pole-dance", {"time.end": 3.5}))
    assert len(res.events) == 1
    ev = res.events[0]
    assert 2.0 < ev["t"] < 3.5
    sc = res.scenario
    ob = sc.obstacle[0]
    pole = Pole(point=tuple(ob.point), radius=ob.radius)
    before = res.t < ev["t"] - 1e-9
    gaps = [proximity(res.shape(i), [pole], res.gamma[i], radius=sc.rod.radius)[0].gap
            for i in np.nonzero(before)[0]]
    assert min(gaps) > 0
    after = np.nonzero(res.t > ev["t"] + 1e-9)[0]
    below = res.S < ev["S"]
    assert np.abs(res.uhat[after[-1]][below] - res.uhat[after[0]][below]).max() < 1e-12
    above = ~below
    assert np.abs(res.uhat[after[-1]][above] - res.uhat[after[0]][above]).max() > 0.1


def test_contact_events_need_a_pole():
    with pytest.raises(ScenarioError, match=r"stimulus\.0\.until: a contact event needs a pole"):
        load_scenario({"time": {"end": 1.0}, "stimulus": [
            {"type": "nutation", "C": 1.0, "U": 1.0, "until": "contact"}]})
    with pytest.raises(ScenarioError, match=r"mechanics\.poisson"):
        load_scenario({"time": {"end": 1.0}, "mechanics": {"poisson": 0.7}})


# A converged contact leaves no node deeper than the equilibrium's gap tolerance (1e-9)
# inside an obstacle; 2x that for the output frames' round-off.
PENETRATION = 2e-9


def test_the_canopy_block_is_solid_and_the_stem_slides_round_its_edge():
    """A light straight above the canopy drives the stem against the underside of the
    block: it slides along the face to the edge (contact on the face, then the edge; no
    node ever inside the block) and round it, leaning on the edge with a compressive force
    while the contact point moves down the stem, to t = 10, the tip above the block.

    (Until the contact tangent took every contact row's kinematics from the base,
    d82c6d5, Newton lost this branch at t = 4.6 and the run stopped on a jump of the
    equilibrium, which this test then expected as a snap past the edge. With the exact
    rows the branch continues: the edge force stays >= 0.39, S_c decreases from 0.93 to
    0.46 and no output moves by more than 0.031 after the edge. Whether it is the stable
    branch is not checked here.)"""
    from rod import Corner

    ov = {"stimulus.0.light.position": [2.0, 4.0, 0.0]}
    sc = load_scenario("fig7de-canopy-escape", ov)
    res = simulate(sc)
    block = Corner(point=tuple(sc.obstacle[0].point), faces=True)
    assert min(block.node_gaps(r).min() for r in res.r) > -PENETRATION
    log = res.equilibrium
    on = log["t"] > 2.0
    assert (log["contact_count"][on] > 0).all() and (log["contact_force"][on] > 0).all()
    S_c = log["contact_S"][log["t"] > 3.0]  # past the edge: the contact moves down the stem
    assert (np.diff(S_c) <= 0).all() and S_c[-1] < S_c[0] - 0.3
    # quasi-static: between outputs (0.1 apart) the stem moves by < 5 % of its length
    # after the slide along the face (measured 3.1 %; a snap would move it by ~25 %+)
    late = res.t[1:] > 2.5
    assert np.abs(np.diff(res.r, axis=0)).max(axis=(1, 2))[late].max() < 0.05 * sc.rod.length
    assert res.r[-1, -1, 1] > sc.obstacle[0].point[1]  # the tip above the block's face


def test_heun_order_with_self_weight():
    """Heun stays second order with the equilibrium solved at every stage."""
    name, ov = "fig7-G2.5-Cgrav1", {"time.end": 1.0, "rod.nodes": 41, "time.output_every": 1.0}
    ref = simulate(load_scenario(name, {**ov, "time.dt": 0.025 / 64})).tip[-1]
    dts = [0.025, 0.0125, 0.00625]
    errs = [np.linalg.norm(simulate(load_scenario(name, {**ov, "time.dt": dt})).tip[-1] - ref)
            for dt in dts]
    assert abs(fitted_order(dts, errs) - 2) < 0.2


# equilibrium.csv prints 12 significant digits (RunWriter, f"{v:.12g}"): a value read back
# is within half a unit of the 12th digit of the one in memory, 5e-12 relative
CSV_RTOL = 5e-12


@pytest.fixture(scope="module")
def dance(tmp_path_factory):
    """A pole dance past its first contact (t ~ 2.91), with self-weight, into a folder."""
    out = tmp_path_factory.mktemp("dance")
    res = simulate(load_scenario("pole-dance", {"time.end": 3.1,
                                                "mechanics.self_weight": 0.01}), out)
    return out, res


def test_mechanics_outputs(dance):
    """mechanics.csv has a row per output time (as tip.csv); equilibrium.csv is the
    equilibrium log, a row per accepted step and one at the end (the steps are half the
    output interval here, so about twice the rows); events.json holds the contact."""
    out, res = dance
    header = ("t,residual,iterations,contact_S,contact_force,contact_count,"
              "contact_S_min,contact_S_max,contact_total,winding")
    per_output = (out / "mechanics.csv").read_text().splitlines()
    log = (out / "equilibrium.csv").read_text().splitlines()
    tip = (out / "tip.csv").read_text().splitlines()
    assert per_output[0] == header and log[0] == header
    assert len(per_output) == len(tip)
    assert [float(r.split(",")[0]) for r in per_output[1:]] == \
        [float(r.split(",")[0]) for r in tip[1:]]
    assert len(log) - 1 == res.equilibrium["t"].size
    assert len(log) > 1.9 * len(tip)
    import json

    ev = json.loads((out / "events.json").read_text())
    assert ev and ev[0]["type"] == "contact"


def test_load_run_gives_the_events_and_equilibrium_of_the_run(dance):
    """A run folder read back holds the run's contact events (exactly: JSON keeps every
    digit) and its equilibrium log, every column, to the CSV's 12 digits."""
    out, res = dance
    back = load_run(out)
    assert res.events and res.events[0]["type"] == "contact"
    assert back.events == res.events
    assert back.equilibrium is not None
    assert list(back.equilibrium) == list(res.equilibrium)
    for k, v in res.equilibrium.items():
        w = back.equilibrium[k]
        assert w.shape == v.shape, k
        assert np.allclose(w, v, rtol=CSV_RTOL, atol=0.0, equal_nan=True), k
    assert np.isnan(res.equilibrium["contact_S"]).any()  # before the contact: none
    assert (res.equilibrium["contact_count"] > 0).any()


def test_a_run_without_loads_loads_without_equilibrium_or_events(tmp_path):
    res = simulate(load_scenario("fig5-Q1-C2.5", {"time.end": 0.2, "rod.nodes": 21}), tmp_path)
    assert not (tmp_path / "mechanics.csv").exists()
    assert not (tmp_path / "equilibrium.csv").exists()
    assert not (tmp_path / "events.json").exists()
    back = load_run(tmp_path)
    assert res.equilibrium is None and back.equilibrium is None
    assert res.events == back.events == []


def test_a_jump_between_equilibria_stops_the_run():
    """A warm start far from the solution (here: the previous state replaced by the rod
    bent the other way) makes the solve land far away: refused, not passed silently."""
    from coupling import Simulation, SimulationError

    sim = Simulation(load_scenario("fig7-G0.25-Cgrav1", {"time.end": 0.1}))
    uhat, gamma = sim.curvature_and_stretch(0.0, sim.state)
    sim.mechanics.configuration(0.0, uhat, gamma)
    far = uhat.copy()
    far[:, 1] = 4.0  # a curl: the equilibrium of this uhat is nowhere near the straight rod
    with pytest.raises(SimulationError, match="jumped"):
        sim.mechanics.configuration(0.0, far, gamma)
