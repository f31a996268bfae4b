"""``tropism fit`` in FEM mode: the auxin diffusivity ``transport.D`` of a tiny FEM
scenario (11 nodes, a coarse section mesh, 10 steps) recovered from its tip angle."""

from __future__ import annotations

import tropism

from .synthetic_fit import angle_data, shoot, write_csv, write_fit

# Recovery within this many standard errors (Gaussian estimator: misses with 0.3%).
N_SE = 3.0


def test_fit_the_diffusivity_in_fem_mode(tmp_path, rng):
    """D = 0.1 (diffusion length sqrt(D/Q) a third of the radius: the bending falls to
    ~65% of the closed form's) comes back within 3 SE from 11 tip angles (noise 0.3
    deg), fitted on a log scale; the fitted scenario is in FEM mode."""
    table = shoot(**{"rod.nodes": 11, "time.dt": 0.2, "time.output_every": 0.2,
                     "time.end": 2.0, "transport.model": "fem", "transport.h": 0.004,
                     "transport.D": 0.02})
    t, y = angle_data(rng, table, {"transport.D": 0.1}, 0.3)
    write_csv(tmp_path / "data.csv", {"t": t, "value": y})
    fit_file = write_fit(tmp_path, table, [{"key": "transport.D", "bounds": [1e-3, 1.0],
                                            "log": True}],
                         options={"profile": False, "band": False})
    fr = tropism.fit(fit_file)
    pe = fr.stats.params["transport.D"]
    assert fr.stats.converged and pe.identifiable
    assert abs(pe.value - 0.1) < N_SE * pe.stderr, (pe.value, pe.stderr)
    assert fr.scenario.transport.model == "fem" and fr.scenario.transport.D == pe.value
