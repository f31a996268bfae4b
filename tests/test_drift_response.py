"""DriftResponse: drift moments and fields for many directions f, against direct solves."""

import numpy as np
import pytest

from tissue import DriftOperator, DriftParams, DriftResponse, TissueError, disk, ellipse

ROUND_OFF = 1e-12


def random_directions(rng, m):
    """m directions uniform in the unit disk, (m, 2)."""
    r = np.sqrt(rng.uniform(0, 1, m))
    t = rng.uniform(0, 2 * np.pi, m)
    return np.stack([r * np.cos(t), r * np.sin(t)], axis=1)


def direct(section, params, F):
    op = DriftOperator(section, params)
    A = np.array([op.field(f) for f in F])
    return A, A @ np.stack([section.w0, section.w1, section.w2]).T


@pytest.fixture(scope="module")
def ellipse_case():
    s = ellipse(1.0, 0.6, 0.08, ring=0.4)
    p = DriftParams(k=1.0, Q=1.0, r0=0.4, C_in=1.0, C_out=0.5, D=0.1)
    return s, p, DriftResponse(s, p)  # 13 x 16: 193 directions


def test_weights_are_an_interpolation(ellipse_case):
    """At the solved directions the weights are the unit vectors; everywhere they add to 1,
    so M0 = (C_in - C_out)/Q for every f, to round-off."""
    s, p, R = ellipse_case
    W = R.weights(R.directions)
    assert np.abs(W - np.eye(R.K)).max() < ROUND_OFF
    F = random_directions(np.random.default_rng(1), 50)
    assert np.abs(R.weights(F).sum(axis=1) - 1).max() < ROUND_OFF
    assert np.abs(p.Q * R.moments(F)[:, 0] - (p.C_in - p.C_out)).max() < 1e-10
    assert R.weights(F).shape == (50, R.K) and R.moments(F).shape == (50, 3)
    assert R.field(F[:3]).shape == (3, s.n_dofs)
    assert R.solves == R.K  # no symmetry used on an ellipse


def test_moments_interpolate_smoothly_in_f(ellipse_case, rng):
    """Polar Chebyshev x Fourier, 13 x 16 (193 directions), k a/D = 10: the first moments on
    random directions agree with direct solves to 1e-5 of their scale (measured 1e-6; the
    response is analytic in f and the error falls spectrally with n_rho, n_theta)."""
    s, p, R = ellipse_case
    F = random_directions(rng, 25)
    A, M = direct(s, p, F)
    Mi = R.moments(F)
    assert np.abs(Mi - M)[:, 1:].max() < 1e-5 * np.abs(M[:, 1:]).max()
    err_field = np.abs(R.field(F) - A).max() / np.abs(A).max()
    assert err_field < 2e-2  # fields are harder than moments (measured 6e-3)


def test_more_directions_reduce_the_moment_error(rng):
    """Spectral convergence in f: doubling the grid cuts the moment error by > 10."""
    s = ellipse(1.0, 0.6, 0.1, ring=0.4)
    p = DriftParams(k=1.0, Q=1.0, r0=0.4, C_in=1.0, C_out=0.5, D=0.05)
    F = random_directions(rng, 20)
    _, M = direct(s, p, F)
    e = [np.abs(DriftResponse(s, p, n_rho=n, n_theta=m).moments(F) - M)[:, 1:].max()
         for n, m in ((5, 8), (9, 16))]
    assert e[1] < e[0] / 10, e


def test_disk_response_is_the_rotated_radial_response(rng):
    """On a layered disk only the radial directions are solved; the others are those
    solutions rotated. Moments are then rotated exactly (to round-off), and agree with
    direct solves on this (not rotation-invariant) mesh to its discretisation error:
    measured 1e-4 of the scale, tolerance 5e-4."""
    s = disk(1.0, 0.08, ring=0.7)
    p = DriftParams(k=1.0, Q=1.0, r0=0.7, C_in=1.0, C_out=0.5, D=0.1)
    R = DriftResponse(s, p, n_rho=9)
    assert R.rotate and R.solves == 9
    F = random_directions(rng, 20)
    M = R.moments(F)
    c, sn = np.cos(0.9), np.sin(0.9)
    Fr = F @ np.array([[c, sn], [-sn, c]])  # rotated by +0.9
    Mr = R.moments(Fr)
    assert np.abs(Mr[:, 1] - (c * M[:, 1] - sn * M[:, 2])).max() < 1e-10
    assert np.abs(Mr[:, 2] - (sn * M[:, 1] + c * M[:, 2])).max() < 1e-10
    _, Md = direct(s, p, F)
    assert np.abs(M - Md)[:, 1:].max() < 5e-4 * np.abs(Md[:, 1:]).max()


def test_D0_response(rng):
    """D = 0 (extrapolated in D, see tissue._drift): the response is still smooth in f;
    moments within 1e-3 of direct solves with 13 x 16 directions (measured 1e-4)."""
    s = ellipse(1.0, 0.7, 0.1, ring=0.5, wall_layer=0.1 / 80)
    p = DriftParams(k=1.0, Q=1.0, r0=0.5, C_in=1.0, C_out=0.5, D=0.0)
    R = DriftResponse(s, p)
    F = random_directions(rng, 12)
    _, M = direct(s, p, F)
    assert np.abs(R.moments(F) - M)[:, 1:].max() < 1e-3 * np.abs(M[:, 1:]).max()


@pytest.mark.parametrize("f", [[[1.0, 0.1]], [[np.nan, 0.0]], [[1.0, 0.0, 0.0]]])
def test_bad_directions(ellipse_case, f):
    with pytest.raises(TissueError) as err:
        ellipse_case[2].moments(f)
    assert err.value.key == "f"


def test_bad_grid():
    s = disk(1.0, 0.2)
    p = DriftParams(k=1.0, Q=1.0, r0=0.5, C_in=1.0, C_out=0.5)
    for kw, key in (({"n_rho": 1}, "n_rho"), ({"n_theta": 7}, "n_theta")):
        with pytest.raises(TissueError) as err:
            DriftResponse(s, p, **kw)
        assert err.value.key == key
    with pytest.raises(TissueError):
        DriftResponse(ellipse(1.0, 0.5, 0.2), DriftParams(1.0, 1.0, 0.3, 1.0, 0.5), rotate=True)
