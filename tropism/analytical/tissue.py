"""Exact answers for the cross-section (``tissue``) tests, each derived in its docstring."""

from __future__ import annotations

import math

import numpy as np


def disk_geometry(a: float) -> dict:
    """Disk of radius ``a``: ``area = pi a^2``, ``I1 = int x2^2 = pi a^4/4 = I2``.

    ``int x2^2 = int_0^a int_0^{2 pi} r^2 sin^2(t) r dt dr = pi a^4/4``.
    """
    return {"area": math.pi * a**2, "I1": math.pi * a**4 / 4, "I2": math.pi * a**4 / 4}


def ellipse_geometry(a: float, b: float) -> dict:
    """Ellipse with semi-axes ``a`` (along x1) and ``b`` (along x2).

    With ``x1 = a r cos t``, ``x2 = b r sin t`` (Jacobian ``a b r``): ``area = pi a b``,
    ``I1 = int x2^2 = a b^3 pi/4``, ``I2 = int x1^2 = a^3 b pi/4``.
    """
    return {"area": math.pi * a * b, "I1": math.pi * a * b**3 / 4,
            "I2": math.pi * a**3 * b / 4}


def inscribed_polygon_area(a: float, n: int) -> float:
    """Area of the regular ``n``-gon inscribed in the circle of radius ``a``:
    ``n`` triangles of area ``a^2 sin(2 pi/n)/2``."""
    return 0.5 * n * a**2 * math.sin(2 * math.pi / n)


def drift_disk_f0(r, a: float, r0: float, D: float, Q: float, C_in: float, C_out: float):
    """Steady auxin on the disk ``r < a`` without drift (``f = 0``), ``D > 0``.

    ``-D Lap A + Q A = C_in delta(r - r0)/(2 pi r0) - C_out delta(x)``, ``A'(a) = 0``.

    Radial solutions of ``A'' + A'/r - lam^2 A = 0``, ``lam = sqrt(Q/D)``, are ``I0(lam r)``
    (regular at 0) and ``K0(lam r)``; ``F(z) = K0(z) + c I0(z)`` with ``c = K1(lam a)/I1(lam a)``
    has ``F'(lam a) = -K1 + c I1 = 0`` (no flux at the wall). Sink: ``-D Lap(K0(lam r)/(2 pi D))
    = delta`` near 0 (``K0 ~ -log r``), so ``A_sink = -C_out F(lam r)/(2 pi D)``. Ring: ``alpha
    I0(lam r)`` inside, ``beta F(lam r)`` outside, continuous at ``r0`` and with the flux jump
    ``-D [A'] = C_in/(2 pi r0)``; with the Wronskian ``I0 K1 + I1 K0 = 1/z`` this gives
    ``alpha = C_in F(lam r0)/(2 pi D)``, ``beta = C_in I0(lam r0)/(2 pi D)``. Written with the
    exponentially scaled Bessel functions so that large ``lam a`` does not overflow.
    """
    from scipy.special import i0e, i1e, k0e, k1e

    r = np.asarray(r, dtype=float)
    lam = math.sqrt(Q / D)
    z, z0, za = lam * r, lam * r0, lam * a
    ck = k1e(za) / i1e(za)  # c = ck exp(-2 za)
    zs = np.maximum(z, 1e-300)
    F = k0e(zs) * np.exp(-zs) + ck * i0e(z) * np.exp(z - 2 * za)
    inner = i0e(z) * (k0e(z0) * np.exp(z - z0) + ck * i0e(z0) * np.exp(z0 + z - 2 * za))
    outer = i0e(z0) * (k0e(zs) * np.exp(z0 - zs) + ck * i0e(z) * np.exp(z0 + z - 2 * za))
    ring = np.where(r < r0, inner, outer)
    return (C_in * ring - C_out * F) / (2 * math.pi * D)


def drift_disk_limit_D0(a: float, r0: float, k: float, rho: float, Q: float, C_in: float,
                        C_out: float) -> tuple[float, float]:
    """Moments ``(M0, M_par)`` of the ``D -> 0+`` limit on the disk, by characteristics.

    ``M_par`` is the first moment along ``f``: ``(M1, M2) = M_par f/|f|``. Take ``f = rho e2``
    and drift speed ``V = k rho``, ``lam = Q/V``. With ``D = 0`` auxin moves up the vertical
    lines ``x1 = xi`` and decays at rate ``Q``; the no-flux limit adds a wall layer of zero
    width on the upper wall. Pieces, all from 1D integrals:

    - bulk: entering from the lower wall with ``A = 0``, a line crossing the ring at
      ``x2 = -eta, +eta`` (``eta = sqrt(r0^2 - xi^2)``) jumps there by ``C_in/(2 pi V eta)``
      (line density ``C_in/(2 pi r0)`` over the normal drift ``V eta/r0``) and decays as
      ``exp(-lam (x2 - x2_cross))``; it delivers the flux ``V A(T)`` to the wall at
      ``T = sqrt(a^2 - xi^2)``. With ``xi = r0 sin t`` the ``1/eta`` cancels the Jacobian.
    - sink: a negative line mass ``-(C_out/V) exp(-lam x2)`` on ``x1 = 0, x2 > 0``, delivering
      ``-C_out exp(-lam a)`` to the top point, where the wall drift vanishes.
    - wall: a parcel arriving at angle ``phi`` from the centre slides with the tangential drift,
      ``d psi/dt = -(V/a) sin psi`` for ``psi = pi/2 - phi``, so ``tan(psi/2) =
      tan(psi_0/2) exp(-V t/a)``, towards the top; it holds ``exp(-Q t)`` of its mass and sits
      at ``x2 = a cos psi``. Its steady contribution per unit arriving flux is
      ``int_0^inf exp(-Q t) a cos psi(t) dt`` to ``M_par`` and ``1/Q`` to ``M0``.

    ``M0 = (C_in - C_out)/Q`` comes out of the pieces (a check on them).
    """
    from scipy.integrate import quad

    V = k * rho
    lam = Q / V

    def E(p, q, s):  # int_p^q exp(-lam (x - s)) dx
        return (np.exp(-lam * (p - s)) - np.exp(-lam * (q - s))) / lam

    def X(p, q, s):  # int_p^q x exp(-lam (x - s)) dx
        def F(x):
            return -np.exp(-lam * (x - s)) * (x / lam + 1 / lam**2)
        return F(q) - F(p)

    def wall_x2(xi):
        tau0 = math.tan(0.5 * (math.pi / 2 - math.acos(max(-1.0, min(1.0, xi / a)))))

        def g(t):
            tau = tau0 * math.exp(-V * t / a)
            return math.exp(-Q * t) * a * (1 - tau**2) / (1 + tau**2)
        return quad(g, 0, np.inf, limit=200)[0]

    def line(t):
        xi, eta = r0 * math.sin(t), r0 * math.cos(t)
        T = math.sqrt(a**2 - xi**2)
        j = C_in / (2 * math.pi * V)  # jump times eta
        m0 = j * (E(-eta, T, -eta) + E(eta, T, eta))
        m2 = j * (X(-eta, T, -eta) + X(eta, T, eta))
        flux = V * j * (math.exp(-lam * (T + eta)) + math.exp(-lam * (T - eta)))
        return m0, m2, flux, xi

    def part(i):
        return quad(lambda t: line(t)[i], -math.pi / 2, math.pi / 2, limit=200)[0]

    bulk0, bulk2 = part(0), part(1)
    wall0 = part(2) / Q
    wall2 = quad(lambda t: line(t)[2] * wall_x2(line(t)[3]), -math.pi / 2, math.pi / 2,
                 limit=200)[0]
    sink0 = -C_out / V * E(0.0, a, 0.0) - C_out * math.exp(-lam * a) / Q
    sink2 = -C_out / V * X(0.0, a, 0.0) - C_out * math.exp(-lam * a) * a / Q
    return bulk0 + wall0 + sink0, bulk2 + wall2 + sink2


def manufactured_drift(a: float, k: float, f, D: float, Q: float):
    """A manufactured solution of the drift problem on the disk ``r < a`` with no-flux wall.

    ``A = exp(p . x) B(r)``, ``p = k f/D``, ``B = 2 + cos(pi r^2/a^2)``. The flux is
    ``J = -D grad A + k f A = -D exp(p.x) grad B`` (the exponential is the equilibrium
    ``J = 0``), and ``B'(a) = -2 pi sin(pi)/a = 0``, so ``J.n = 0`` on ``r = a``; ``J`` is
    radial and ``O(a - r)`` near the wall, so the polygonal wall sees a flux ``O(h^2)``.
    The body source is ``S = div J + Q A = exp(p.x) (Q B - k f . grad B - D Lap B)`` with
    ``grad B = B'(r) x/r``, ``B' = -(2 pi r/a^2) sin(pi r^2/a^2)`` and
    ``Lap B = B'' + B'/r = -(2 pi r/a^2)^2 cos(pi r^2/a^2) - (4 pi/a^2) sin(pi r^2/a^2)``.

    Returns ``(A, grad A, S)`` as functions of ``x`` ``(2, ...)``.
    """
    f = np.asarray(f, dtype=float)
    p = k * f / D
    c = math.pi / a**2

    def parts(x):
        r2 = x[0] ** 2 + x[1] ** 2
        E = np.exp(p[0] * x[0] + p[1] * x[1])
        B = 2 + np.cos(c * r2)
        Bp_over_r = -2 * c * np.sin(c * r2)  # B'(r)/r
        lapB = -(2 * c) ** 2 * r2 * np.cos(c * r2) - 4 * c * np.sin(c * r2)
        return E, B, Bp_over_r, lapB

    def A(x):
        E, B, _, _ = parts(x)
        return E * B

    def gradA(x):
        E, B, bp, _ = parts(x)
        return np.stack([E * (p[0] * B + bp * x[0]), E * (p[1] * B + bp * x[1])])

    def S(x):
        E, B, bp, lapB = parts(x)
        fgradB = bp * (f[0] * x[0] + f[1] * x[1])
        return E * (Q * B - k * fgradB - D * lapB)

    return A, gradA, S
