"""Compiled frame kernel (numba): SI Eqs. 3-4 integrated segment by segment in one pass.

The same scheme as the numpy path of :class:`rod.FrameIntegrator`, fused: per segment the
Magnus twist (order 2: midpoint; order 4: cubic Lagrange values at the two Gauss points
and the commutator term), its exact SE(3) exponential, and the composition with the
frame of the previous node, ``T[j+1] = T[j] exp(xi_j)``. Sequential composition costs
``O(n)`` flops and no temporaries; round-off grows like ``n`` ulps (the numpy path's
Hillis-Steele scan grows like ``log2 n``), far below any discretisation error.

Importing this module imports numba (~0.2 s) and loads or compiles the kernels: do it
through :func:`rod._jit.kernels`, which decides whether a run is long enough to pay.
Compiled with ``cache=True`` (``fastmath=False``: results agree with the numpy path to
round-off): the machine code is kept in ``rod/__pycache__`` or, on a read-only install,
in numba's user-wide cache directory; where neither is writable the kernels compile in
memory at every start.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._lie import _SMALL_ANGLE

__all__ = ["shape_into", "shape_into_series", "shapes_into", "frenet_metrics_into",
           "compile_kernel", "CACHED"]


def compile_kernel(fn):
    """``(dispatcher, cached)``: ``fn`` compiled by numba (``fastmath=False``, so that
    results agree with numpy to round-off), cached on disk where numba finds a writable
    directory. (Also used by :mod:`coupling._fast_kernels`.)"""
    try:
        return njit(cache=True, fastmath=False, nogil=True, error_model="numpy")(fn), True
    except RuntimeError:  # "no locator available": neither __pycache__ nor a user cache
        return njit(cache=False, fastmath=False, nogil=True, error_model="numpy")(fn), False


_jit = compile_kernel


def _se3_from(a, b, c, t2, w0, w1, w2, v0, v1, v2):
    """The exponential of the twist ``(w, v)`` (``t2 = |w|^2``) from its coefficients
    ``a = sin t/t``, ``b = (1 - cos t)/t^2``, ``c = (t - sin t)/t^3``: the rotation's 9
    entries row by row, then the translation."""
    d = 1.0 - b * t2
    f = 1.0 - c * t2
    cwv = c * (w0 * v0 + w1 * v1 + w2 * v2)
    return (b * w0 * w0 + d, b * w0 * w1 - a * w2, b * w0 * w2 + a * w1,
            b * w1 * w0 + a * w2, b * w1 * w1 + d, b * w1 * w2 - a * w0,
            b * w2 * w0 - a * w1, b * w2 * w1 + a * w0, b * w2 * w2 + d,
            f * v0 + b * (w1 * v2 - w2 * v1) + cwv * w0,
            f * v1 + b * (w2 * v0 - w0 * v2) + cwv * w1,
            f * v2 + b * (w0 * v1 - w1 * v0) + cwv * w2)


_se3_from = njit(inline="always", fastmath=False, error_model="numpy")(_se3_from)


def _se3_exp(w0, w1, w2, v0, v1, v2):
    """Rotation ``E`` (row-major, 9 values) and translation ``p`` (3) of the SE(3)
    exponential of the twist ``(w, v)``: the formulas and small-angle series of
    :func:`rod.se3_exp`, ``E = (1 - b t^2) I + b w w^T + a [w]_x``,
    ``p = (1 - c t^2) v + b w x v + c (w . v) w``."""
    t2 = w0 * w0 + w1 * w1 + w2 * w2
    t = math.sqrt(t2)
    if t < _SMALL_ANGLE:
        s2 = t * t
        a = 1.0 - s2 / 6.0 + s2 * s2 / 120.0
        b = 0.5 - s2 / 24.0 + s2 * s2 / 720.0
        c = 1.0 / 6.0 - s2 / 120.0 + s2 * s2 / 5040.0
    else:
        st = math.sin(t)
        a = st / t
        b = (1.0 - math.cos(t)) / (t * t)
        c = (t - st) / (t * t * t)
    return _se3_from(a, b, c, t2, w0, w1, w2, v0, v1, v2)


_se3_exp = njit(inline="always", fastmath=False, error_model="numpy")(_se3_exp)


# t^2 below which the SE(3) coefficients come from their series (|t| < 0.5: the first
# omitted terms, t^16/17!, t^16/18!, t^16/19!, are below 1e-19 relative)
_SERIES_T2 = 0.25
_A = tuple((-1.0) ** k / math.factorial(2 * k + 1) for k in range(8))  # sin t / t
_B = tuple((-1.0) ** k / math.factorial(2 * k + 2) for k in range(8))  # (1 - cos t)/t^2
_C = tuple((-1.0) ** k / math.factorial(2 * k + 3) for k in range(8))  # (t - sin t)/t^3


def _se3_exp_series(w0, w1, w2, v0, v1, v2):
    """:func:`_se3_exp` with the coefficients ``a, b, c`` from their Taylor series in
    ``t^2`` below ``t^2 = 1/4`` (truncated where the next term is below 1e-19 relative:
    as accurate as the trigonometric forms, more so for ``c`` whose ``t - sin t``
    cancels, and several times cheaper; segment angles ``h |u|`` are small on any fine
    grid), the trigonometric forms above. Used by the compiled time loop
    (:mod:`coupling._fast_kernels`); the frame integrator keeps :func:`_se3_exp`, so
    that its results stay as they were bit for bit."""
    t2 = w0 * w0 + w1 * w1 + w2 * w2
    if t2 < _SERIES_T2:
        x = t2
        x2 = x * x
        x4 = x2 * x2
        a = ((_A[0] + _A[1] * x) + x2 * (_A[2] + _A[3] * x)
             + x4 * ((_A[4] + _A[5] * x) + x2 * (_A[6] + _A[7] * x)))
        b = ((_B[0] + _B[1] * x) + x2 * (_B[2] + _B[3] * x)
             + x4 * ((_B[4] + _B[5] * x) + x2 * (_B[6] + _B[7] * x)))
        c = ((_C[0] + _C[1] * x) + x2 * (_C[2] + _C[3] * x)
             + x4 * ((_C[4] + _C[5] * x) + x2 * (_C[6] + _C[7] * x)))
        return _se3_from(a, b, c, t2, w0, w1, w2, v0, v1, v2)
    return _se3_exp(w0, w1, w2, v0, v1, v2)  # (t >= 1/2: its trigonometric branch)


_se3_exp_series = njit(inline="always", fastmath=False, error_model="numpy")(_se3_exp_series)


def _shape(u, gamma, h, order, wts, first, R0, r0, s, r, R, series):
    """Fill ``s`` ``(n,)``, ``r`` ``(n, 3)``, ``R`` ``(n, 3, 3)`` for one rod.

    Parameters
    ----------
    u, gamma
        Curvature ``(n, 3)`` and stretch ``(n,)``, C-contiguous float64.
    h, order
        Grid spacing and Magnus order (2 or 4).
    wts, first
        Gauss-point stencils ``(n-1, 2, 4)`` and their first nodes ``(n-1,)`` (order 4;
        any arrays of those types for order 2), from
        :meth:`rod.FrameIntegrator._gauss_stencil`.
    R0, r0
        Base frame ``(3, 3)`` and position ``(3,)``.
    s, r, R
        Outputs: current arc length, positions and frames.
    series
        The exponential's coefficients by :func:`_se3_exp_series` (else :func:`_se3_exp`).
    """
    n = u.shape[0]
    # the frame of the current node is carried in registers, T[j+1] = T[j] exp(xi_j)
    x00, x01, x02 = R0[0, 0], R0[0, 1], R0[0, 2]
    x10, x11, x12 = R0[1, 0], R0[1, 1], R0[1, 2]
    x20, x21, x22 = R0[2, 0], R0[2, 1], R0[2, 2]
    y0, y1, y2 = r0[0], r0[1], r0[2]
    R[0, :, :] = R0
    r[0, :] = r0
    s[0] = 0.0
    q = np.empty((n, 4))  # nodal twist (gamma u, gamma): each node feeds four stencils
    for i in range(n):
        g = gamma[i]
        q[i, 0] = g * u[i, 0]
        q[i, 1] = g * u[i, 1]
        q[i, 2] = g * u[i, 2]
        q[i, 3] = g
    half = 0.5 * h
    # fourth-order Magnus term sqrt(3)/12 h^2 [X1, X2], as FrameIntegrator.twists
    cm = math.sqrt(3.0) / 12.0 * h * h
    acc = 0.0
    for j in range(n - 1):
        if order == 2:
            w0 = half * (q[j, 0] + q[j + 1, 0])
            w1 = half * (q[j, 1] + q[j + 1, 1])
            w2 = half * (q[j, 2] + q[j + 1, 2])
            v0 = 0.0
            v1 = 0.0
            v2 = half * (q[j, 3] + q[j + 1, 3])
        else:
            a0 = 0.0
            a1 = 0.0
            a2 = 0.0
            a3 = 0.0
            b0 = 0.0
            b1 = 0.0
            b2 = 0.0
            b3 = 0.0
            f0 = first[j]
            for k in range(4):
                i = f0 + k
                wa = wts[j, 0, k]
                wb = wts[j, 1, k]
                a0 += wa * q[i, 0]
                a1 += wa * q[i, 1]
                a2 += wa * q[i, 2]
                a3 += wa * q[i, 3]
                b0 += wb * q[i, 0]
                b1 += wb * q[i, 1]
                b2 += wb * q[i, 2]
                b3 += wb * q[i, 3]
            w0 = half * (a0 + b0) + cm * (a1 * b2 - a2 * b1)
            w1 = half * (a1 + b1) + cm * (a2 * b0 - a0 * b2)
            w2 = half * (a2 + b2) + cm * (a0 * b1 - a1 * b0)
            v0 = cm * (a1 * b3 - b1 * a3)
            v1 = -cm * (a0 * b3 - b0 * a3)
            v2 = half * (a3 + b3)
        if series:
            e00, e01, e02, e10, e11, e12, e20, e21, e22, p0, p1, p2 = _se3_exp_series(
                w0, w1, w2, v0, v1, v2)
        else:
            e00, e01, e02, e10, e11, e12, e20, e21, e22, p0, p1, p2 = _se3_exp(
                w0, w1, w2, v0, v1, v2)
        y0 += x00 * p0 + x01 * p1 + x02 * p2
        y1 += x10 * p0 + x11 * p1 + x12 * p2
        y2 += x20 * p0 + x21 * p1 + x22 * p2
        x00, x01, x02 = (x00 * e00 + x01 * e10 + x02 * e20, x00 * e01 + x01 * e11 + x02 * e21,
                         x00 * e02 + x01 * e12 + x02 * e22)
        x10, x11, x12 = (x10 * e00 + x11 * e10 + x12 * e20, x10 * e01 + x11 * e11 + x12 * e21,
                         x10 * e02 + x11 * e12 + x12 * e22)
        x20, x21, x22 = (x20 * e00 + x21 * e10 + x22 * e20, x20 * e01 + x21 * e11 + x22 * e21,
                         x20 * e02 + x21 * e12 + x22 * e22)
        R[j + 1, 0, 0], R[j + 1, 0, 1], R[j + 1, 0, 2] = x00, x01, x02
        R[j + 1, 1, 0], R[j + 1, 1, 1], R[j + 1, 1, 2] = x10, x11, x12
        R[j + 1, 2, 0], R[j + 1, 2, 1], R[j + 1, 2, 2] = x20, x21, x22
        r[j + 1, 0], r[j + 1, 1], r[j + 1, 2] = y0, y1, y2
        acc += half * (gamma[j] + gamma[j + 1])
        s[j + 1] = acc


_shape = njit(inline="always", fastmath=False, error_model="numpy")(_shape)


def shape_into(u, gamma, h, order, wts, first, R0, r0, s, r, R):
    """Fill ``s, r, R`` for one rod (:func:`_shape`, the exponential of
    :func:`rod.se3_exp`)."""
    _shape(u, gamma, h, order, wts, first, R0, r0, s, r, R, False)


shape_into, CACHED = _jit(shape_into)


def shape_into_series(u, gamma, h, order, wts, first, R0, r0, s, r, R):
    """:func:`shape_into` with the exponential's series (:func:`_se3_exp_series`): the
    same frames to round-off, cheaper; the compiled time loop's."""
    _shape(u, gamma, h, order, wts, first, R0, r0, s, r, R, True)


shape_into_series, _ = _jit(shape_into_series)


def shapes_into(u, gamma, h, order, wts, first, R0, r0, s, r, R):
    """:func:`shape_into` for a batch of rods on one grid: every array gains a leading
    axis ``B`` (``u`` ``(B, n, 3)``, ``gamma`` ``(B, n)``, ``R0`` ``(B, 3, 3)``, ``r0``
    ``(B, 3)``, ``s`` ``(B, n)``, ``r`` ``(B, n, 3)``, ``R`` ``(B, n, 3, 3)``)."""
    for b in range(u.shape[0]):
        shape_into(u[b], gamma[b], h, order, wts, first, R0[b], r0[b], s[b], r[b], R[b])


shapes_into, _ = _jit(shapes_into)


def frenet_metrics_into(S, u, gamma, R, ez, floor, kappa, tau, out):
    """:func:`rod.frenet` and :func:`rod.metrics` of one rod in one pass (SI Eqs. 6-7,
    Sec. 5): the same formulas in the same order of operations (the three-point
    differences of ``np.gradient(..., edge_order=2)``, the trapezoidal rule summed node
    by node as numpy reduces an outer axis), so results agree to round-off.

    Parameters
    ----------
    S, u, gamma
        Material grid ``(n,)``, curvature ``(n, 3)``, stretch ``(n,)``.
    R
        Frames ``(n, 3, 3)`` (the tangent ``d3 = R[:, :, 2]``).
    ez, floor
        Unit upward direction ``(3,)`` of the alignment; curvature below which the
        torsion is ``u3``.
    kappa, tau
        Outputs ``(n,)``: Frenet curvature and torsion.
    out
        Output ``(3,)``: alignment, curvature and torsion metrics (the length is
        ``s[-1]``).
    """
    n = S.shape[0]
    for j in range(n):
        kappa[j] = math.hypot(u[j, 0], u[j, 1])
    for j in range(n):
        if j == 0:
            a = S[1] - S[0]
            b = S[2] - S[1]
            c0 = -(2 * a + b) / (a * (a + b))
            c1 = (a + b) / (a * b)
            c2 = a / (b * (a + b))
            d0 = c0 * u[0, 0] + c1 * u[1, 0] - c2 * u[2, 0]
            d1 = c0 * u[0, 1] + c1 * u[1, 1] - c2 * u[2, 1]
        elif j == n - 1:
            a = S[n - 2] - S[n - 3]
            b = S[n - 1] - S[n - 2]
            c0 = b / (a * (a + b))
            c1 = (a + b) / (a * b)
            c2 = (2 * b + a) / (b * (a + b))
            d0 = c0 * u[n - 3, 0] - c1 * u[n - 2, 0] + c2 * u[n - 1, 0]
            d1 = c0 * u[n - 3, 1] - c1 * u[n - 2, 1] + c2 * u[n - 1, 1]
        else:
            a = S[j] - S[j - 1]
            b = S[j + 1] - S[j]
            c0 = -b / (a * (a + b))
            c1 = (b - a) / (a * b)
            c2 = a / (b * (a + b))
            d0 = c0 * u[j - 1, 0] + c1 * u[j, 0] + c2 * u[j + 1, 0]
            d1 = c0 * u[j - 1, 1] + c1 * u[j, 1] + c2 * u[j + 1, 1]
        d0 = d0 / gamma[j]
        d1 = d1 / gamma[j]
        k = kappa[j]
        twist = 0.0
        if k > floor:
            twist = (d1 * u[j, 0] - d0 * u[j, 1]) / (k * k)
        tau[j] = u[j, 2] + twist
    L = S[n - 1] - S[0]
    acc0 = 0.0
    acc1 = 0.0
    acc2 = 0.0
    prev0 = 0.0
    prev2 = 0.0
    for j in range(n):
        x = R[j, 0, 2] * ez[0] + R[j, 1, 2] * ez[1] + R[j, 2, 2] * ez[2]
        f0 = x * x
        f2 = tau[j] - u[j, 2]
        f2 = f2 * f2
        if j:
            d = S[j] - S[j - 1]
            acc0 += d * (f0 + prev0) / 2.0
            acc1 += d * (kappa[j] + kappa[j - 1]) / 2.0
            acc2 += d * (f2 + prev2) / 2.0
        prev0 = f0
        prev2 = f2
    out[0] = acc0 / L
    out[1] = acc1 / L
    out[2] = acc2 / L


frenet_metrics_into, _ = _jit(frenet_metrics_into)
