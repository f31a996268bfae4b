"""Poles are solid in the time loop: the stem stays outside them, the first contact is
located in time, and the stem below it holds its shape and length (SI Secs. 8F-8G)."""

import numpy as np
import pytest

from coupling import ONSET_TOL, Simulation
from rod import Pole, clearance
from tropism import load_scenario, simulate

# A converged contact leaves no node deeper than the equilibrium's gap tolerance (1e-9)
# inside a pole; 2x that for the round-off of the output frames.
PENETRATION = 2e-9


def _axis_distance(res, i: int, ob=None) -> np.ndarray:
    """Distance of each node of output ``i`` from the axis of ``ob`` (default: the run's
    first obstacle)."""
    ob = res.scenario.obstacle[0] if ob is None else ob
    p, a = np.asarray(ob.point), np.asarray(ob.axis) / np.linalg.norm(ob.axis)
    v = res.r[i] - p
    v -= np.outer(v @ a, a)
    return np.linalg.norm(v, axis=1)


@pytest.fixture(scope="module")
def dance():
    return simulate(load_scenario("pole-dance", {"time.end": 3.4}))


def _resting_clearance(res):
    """Where the pole exerts no force after the first contact: the clearance of the
    stem's point closest to the axis (its Hermite interpolant) over (a + c), per output.
    (Where it presses, the contact set says the stem is on the pole.)"""
    sc = res.scenario
    ob = sc.obstacle[0]
    pole = Pole(point=tuple(ob.point), radius=ob.radius, axis=tuple(ob.axis))
    log = res.equilibrium
    late = np.flatnonzero(res.t > res.events[0]["t"] + 1e-9)
    count = np.array([log["contact_count"][np.argmin(np.abs(log["t"] - res.t[i]))]
                      for i in late])
    return np.array([pole.proximity(res.shape(i), res.gamma[i], sc.rod.radius).gap
                     for i in late[count == 0]]) / (ob.radius + sc.rod.radius)


def test_the_pole_dance_stays_outside_and_on_the_pole(dance):
    """Before: the centreline came within 0.060 of the axis with a + c = 0.075. Now it
    keeps a + c at every output time, and once it touches it stays on the pole: pressing
    on it, or resting on it without force within ONSET_TOL (a + c). (At 101 nodes it
    presses throughout; validation/mechanics.py finds the lift-off at 161.)"""
    ob = dance.scenario.obstacle[0]
    reach = ob.radius + dance.scenario.rod.radius
    closest = np.array([_axis_distance(dance, i).min() for i in range(len(dance.t))])
    assert closest.min() > reach - PENETRATION
    assert _resting_clearance(dance).max(initial=0.0) <= ONSET_TOL


@pytest.mark.xfail(strict=True, reason="a finding (validation/README.md): at 161 nodes the "
                   "segment holding S_c lifts the touch point off by 5.8e-4 (a + c), O(h^2)")
def test_the_pole_dance_at_161_nodes_stays_on_the_pole():
    """The known lift-off: with no force from the pole (t = 2.92 to 3.86) the evolving
    nodes of the Magnus stencil of the segment holding S_c turn it off the pole. Strict:
    a change that removes it makes this test fail, to be turned into a plain test."""
    res = simulate(load_scenario("pole-dance", {"time.end": 3.9, "rod.nodes": 161}))
    assert _resting_clearance(res).max(initial=0.0) <= ONSET_TOL


# Order of the lift-off at rest in the node spacing: second order (the Magnus step of the
# segment holding S_c), less 0.2 for a fit through two resolutions.
LIFT_ORDER = 1.8


def test_the_lift_off_at_rest_is_second_order_in_the_node_spacing():
    """The finding above is a discretisation error: where the stem rests on the pole
    without force, its lift-off falls as h^2 (measured 5.8e-4 (a + c) at 161 nodes,
    1.4e-4 at 321: order 2.02; 4.0e-5 at 481, validation/mechanics.py). At 101, 241 and
    401 nodes the same stencil presses the touch point in instead and the stem never
    rests, so the two resolutions here are ones that rest."""
    lifts = []
    for n in (161, 321):
        res = simulate(load_scenario("pole-dance", {"time.end": 3.9, "rod.nodes": n}))
        lifts.append(_resting_clearance(res).max(initial=0.0))
    assert min(lifts) > 0  # both rest: there is a lift-off to fit
    order = np.log(lifts[0] / lifts[1]) / np.log(320 / 160)
    assert order >= LIFT_ORDER


def test_contact_onset_is_located_in_time(dance):
    """The onset is where the clearance of the stem (its shape ignoring the pole: with no
    weight u = uhat) crosses zero, to ONSET_TOL (a + c), wherever that falls in the step
    grid; the located time then converges with the time step at second order (Heun).
    (The SI reports t = 3, S_c = 0.8 for the contact from which it placed this pole; with
    the pole there, the nutating stem first touches it earlier, at t = 2.909, S = 0.87.)"""
    e = dance.events[0]
    assert 2.9 < e["t"] < 2.92 and abs(e["S"] - 0.87) < 0.01
    times = []
    for dt in (0.01, 0.005, 0.0025):
        sc = load_scenario("pole-dance", {"time.end": 2.95, "time.dt": dt})
        sim = Simulation(sc)
        sim.run()
        times.append(sim.events[0]["t"])
    d1, d2 = times[0] - times[1], times[1] - times[2]
    assert abs(d2) < abs(d1) / 2.5  # order ~2: the difference shrinks ~4x per halving
    # rerun the last to the located time and read the clearance of the free shape there
    again = Simulation(sc)
    again.advance_to(times[-1])
    uhat, gamma = again.curvature_and_stretch(again.t, again.state)
    mech = again.mechanics
    free = mech.frames(uhat, gamma, base_R=mech.base_frame(again.t), base_r=mech.base_r)
    poles = [mech.obstacles[i] for i in mech.poles]
    reach = sc.obstacle[0].radius + sc.rod.radius
    assert abs(clearance(free, poles, gamma, sc.rod.radius)) < ONSET_TOL * reach


def test_below_the_contact_the_stem_holds_its_shape_and_length(dance):
    """SI Sec. 8G evolves only S > S_c after contact: below it uhat and gamma stay as
    they were at the contact (exactly), above it the stem keeps growing."""
    t_c, S_c = dance.events[0]["t"], dance.events[0]["S"]
    below = dance.S < S_c
    k0 = int(np.searchsorted(dance.t, t_c))  # first output after the contact
    assert np.array_equal(dance.gamma[k0:, below], np.broadcast_to(dance.gamma[k0, below],
                                                                   dance.gamma[k0:, below].shape))
    assert np.array_equal(dance.uhat[-1, below], dance.uhat[k0, below])
    above = ~below
    assert (dance.gamma[-1, above] > dance.gamma[k0, above] + 0.1 * (dance.t[-1] - t_c)).all()


def test_mechanics_csv_reports_the_contact_set(tmp_path):
    simulate(load_scenario("pole-dance", {"time.end": 3.0}), tmp_path)
    import csv

    rows = list(csv.DictReader(open(tmp_path / "mechanics.csv")))
    last = rows[-1]
    assert int(last["contact_count"]) >= 1
    assert float(last["contact_S_min"]) <= float(last["contact_S_max"])
    assert float(last["contact_total"]) >= 0.0


@pytest.mark.parametrize("name, free", [("fig8d-pole", "fig8d-s7-thigmotropism"),
                                        ("fig8e-pole", "fig8e-s8-thigmotropism"),
                                        ("fig8f-pole", "fig8f-s9-thigmotropism")])
def test_a_solid_pole_on_the_frozen_helix_axis_holds_it_without_changing_it(name, free):
    """Fig. 8D-F with the pole solid, on the axis of the frozen helix (SI Sec. 8F,
    wrap = "freeze"): the frozen helix lies on the pole's surface, so the stem touches it
    with gaps and forces near zero (the degenerate contact on which the active set did not
    settle at t ~ 1.45 before). To t = 2, past the first freezes: the pole-free run
    dips into the pole by its discretisation error (~1e-6 here), the run with the pole
    keeps every node outside (PENETRATION) with at least one contact, and the two shapes
    differ by no more than that dip turned into a rotation over one element, dip/h, times
    the stem's length L: a contact that lifts one node by the dip bends the stem there by
    at most dip/h and carries the rest along (measured ~0.55 of the bound)."""
    res = simulate(load_scenario(name, {"time.end": 2.0}))
    ref = simulate(load_scenario(free, {"time.end": 2.0}))
    pole = res.scenario.obstacle[0]
    reach = pole.radius + res.scenario.rod.radius
    closest = min(_axis_distance(res, i).min() for i in range(len(res.t)))
    dip = reach - min(_axis_distance(ref, i, pole).min() for i in range(len(ref.t)))
    assert closest > reach - PENETRATION
    assert dip > 100 * PENETRATION  # the pole has something to hold: the test can fail
    assert res.equilibrium["contact_count"].max() >= 1
    h = res.S[1] - res.S[0]
    assert np.abs(res.r - ref.r).max() < dip / h * res.scenario.rod.length


@pytest.mark.slow
def test_the_wound_pole_dance_runs_past_the_pulling_end_node():
    """With wrap = "contact" the stem wound on the pole past t = 4.8 presses on it with
    its growing intrinsic curvature (twice the pole's by t = 5.7, forces ~250). At t = 5.96
    one change of the active set at a time alternated between holding a node that pulls
    (1.02 % of the largest force) and releasing it to have it penetrate again; the
    anti-cycling rule (rod._active_set._unseen: another change, the pulling node's touch
    as a sliding contact) and the return to the last converged iterate when Newton fails
    get past it. To t = 5.98 (it fails at ~6.0, see README): no node inside the pole,
    always in contact, the winding past pi."""
    res = simulate(load_scenario("pole-dance", {"time.end": 5.98}))
    reach = res.scenario.obstacle[0].radius + res.scenario.rod.radius
    closest = min(_axis_distance(res, i).min() for i in range(len(res.t)))
    assert closest > reach - PENETRATION
    log = res.equilibrium
    assert (log["contact_count"][log["t"] > res.events[0]["t"] + 1e-9] > 0).all()
    assert log["winding"][-1] > np.pi


def test_a_path_through_a_pole_is_a_passage_and_sliding_round_it_is_not():
    """Pole.passage: the straight path of a point between two shapes crosses the pole
    (through its axis, off centre, a thin pole, a finite pole's side); sliding round it
    at contact by less than 90 degrees, passing beyond a finite pole's end, or staying
    put is not a passage. Exact geometry, so the depths are exact to round-off."""
    c, a = 0.05, 0.02
    pole = Pole(point=(0.0, 0.0, 0.0), radius=c)
    reach = c + a
    for offset in (0.0, 0.03, 0.06):  # straight across, at this distance from the axis
        hit = pole.passage(np.array([[-1.0, offset, 0.3]]), np.array([[1.0, offset, 0.3]]), a)
        assert hit is not None and abs(hit[1] - (reach - offset)) < 1e-12
    assert pole.passage(np.array([[-1.0, 0.08, 0.0]]), np.array([[1.0, 0.08, 0.0]]), a) \
        is None  # (outside the reach)
    thin = Pole(radius=1e-6)
    assert thin.passage(np.array([[-0.1, 0.0, 0.0]]), np.array([[0.1, 0.0, 0.0]]), 0.0)
    for turn in (np.pi / 6, np.pi / 2.2):  # at contact, round the pole by 30 and 82 deg
        p0 = reach * np.array([[1.0, 0.0, 0.0]])
        p1 = reach * np.array([[np.cos(turn), np.sin(turn), 0.0]])
        assert pole.passage(p0, p1, a) is None
    assert pole.passage(p0, p0, a) is None  # (a point that did not move)
    finite = Pole(point=(0.0, 0.0, 0.0), radius=c, length=1.0)
    for z, hit in ((0.5, True), (1.0 + reach * 0.9, True), (1.0 + reach * 1.1, False),
                   (-reach * 1.1, False)):
        got = finite.passage(np.array([[-1.0, 0.0, z]]), np.array([[1.0, 0.0, z]]), a)
        assert (got is not None) == hit, z
    # several points: the one deepest in is named
    r0 = np.array([[-1.0, 0.06, 0.0], [-1.0, 0.01, 0.0], [-1.0, 0.5, 0.0]])
    assert pole.passage(r0, r0 + [2.0, 0.0, 0.0], a)[0] == 1


def _light_past_a_pole(dt: float, **changes):
    """Fig. 5's stem (along y, bending towards a lamp at (1, 1)) with a pole just beside
    its tip, in the way of the bend."""
    return load_scenario("fig5-Q1-C2.5", {
        "time.end": 1.2, "time.output_every": 0.3, "time.dt": dt, "obstacle": [
            {"type": "pole", "point": [0.1, 0.995, 0.0], "radius": 0.05,
             "axis": [0.0, 0.0, 1.0]}], **changes})


def test_a_step_that_would_carry_the_stem_through_a_pole_stops_the_run(tmp_path):
    """A step of 0.3 carried the tip 0.19 across a pole of radius 0.05 (reach 0.07): the
    equilibrium beyond it touched nothing, and the run ended with exit 0 and the stem on
    the other side. Now it stops naming the obstacle and the time, with the output
    times before it kept; at dt = 0.01 the stem meets the pole and stays outside it."""
    from coupling import SimulationError

    with pytest.raises(SimulationError) as info:
        simulate(_light_past_a_pole(0.3), tmp_path / "coarse")
    msg = str(info.value)
    assert "passed through obstacle.0" in msg and "t = 0.3" in msg and "time.dt" in msg
    res = simulate(_light_past_a_pole(0.01))
    ob = res.scenario.obstacle[0]
    reach = ob.radius + res.scenario.rod.radius
    closest = min(_axis_distance(res, i).min() for i in range(len(res.t)))
    assert closest > reach - PENETRATION
    assert res.equilibrium["contact_count"].max() > 0  # (it did touch)


def test_a_thin_pole_between_two_nodes_paths_is_seen():
    """A pole thinner than the node spacing can pass between the paths of two nodes: the
    check follows points between them too, no farther apart than the pole's reach."""
    from coupling import SimulationError

    sc = _light_past_a_pole(0.01, **{"rod.nodes": 11, "obstacle.0.radius": 0.004,
                                     "obstacle.0.point": [0.5, 0.45, 0.0]})
    mech = Simulation(sc).mechanics
    S = mech.S
    r0 = np.column_stack([np.zeros_like(S), S, np.zeros_like(S)])  # along y, at x = 0
    r1 = r0 + [1.0, 0.0, 0.0]  # moved broadside to x = 1, across the pole at S = 0.45
    with pytest.raises(SimulationError, match=r"obstacle\.0 .* S = 0\.4[0-9]* moved 1,"):
        mech._check_passage(0.5, r0, r1)
    mech._check_passage(0.5, r0, r0 + [0.0, 0.0, 1.0])  # (lifted along the axis: no)


def test_a_stem_growing_end_on_into_a_pole_stops_naming_it():
    """A vertical stem growing straight into a horizontal bar overhead meets it end-on:
    its tangent along the contact normal. The point-contact test divided 0 by 0 and the
    run stopped on numpy's "invalid value encountered in divide", blaming a value too
    large; now the equilibrium says what happened, as it does for the canopy's face."""
    from coupling import SimulationError
    from rod import ContactError

    bar = Pole(point=(0.0, 0.0, 1.5), radius=0.05, axis=(1.0, 0.0, 0.0))
    with pytest.raises(ContactError, match="end-on"):
        bar.excess_curvature(np.array([0.0, 0.0, 1.43]), np.array([0.0, 0.0, 1.0]),
                             np.zeros(3), 0.02)
    sc = load_scenario({"name": "bar-overhead", "time": {"end": 1.0, "dt": 0.01},
                        "growth": {"rate": 1.0},
                        "stimulus": [{"type": "gravitropism", "C": 0.0}],
                        "obstacle": [{"type": "pole", "point": [0.0, 0.0, 1.5],
                                      "radius": 0.05, "axis": [1.0, 0.0, 0.0]}]})
    with pytest.raises(SimulationError, match=r"t = 0\.4[0-9]*: .*end-on") as info:
        simulate(sc)
    assert "Newton iterations" not in str(info.value)  # (none were taken: no residual)


def test_a_snap_past_a_pole_stops_at_the_same_time_whatever_the_step():
    """The tip pressed on a pole near it slides round it as the stem bends to the light,
    until (t ~ 0.44) the solve leaves the equilibrium held on the pole for the free one
    beyond it: not a step too long (a smaller dt stops at the same time), so the message
    names both causes."""
    from coupling import SimulationError

    stops = []
    for dt in (0.02, 0.005):
        sc = _light_past_a_pole(dt, **{"time.end": 0.5, "obstacle.0.point": [0.2, 0.95, 0.0]})
        with pytest.raises(SimulationError, match="snap past the pole") as info:
            simulate(sc)
        stops.append(float(info.value.args[0].split("to t = ")[1].split(":")[0]))
    assert abs(stops[0] - stops[1]) < 0.03  # (the fold's time, not the step's)
