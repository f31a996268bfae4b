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

from numba import njit

from ._lie import _SMALL_ANGLE

__all__ = ["shape_into", "shapes_into", "CACHED"]


def _jit(fn):
    """``(dispatcher, cached)``: cached on disk where numba finds a writable directory."""
    try:
        return njit(cache=True, fastmath=False, nogil=True)(fn), True
    except RuntimeError:  # "no locator available": neither __pycache__ nor a user cache
        return njit(cache=False, fastmath=False, nogil=True)(fn), False


def _se3_step(w0, w1, w2, v0, v1, v2, R, r, j):
    """``(R[j+1], r[j+1]) = (R[j], r[j]) exp((w, v))``: the SE(3) exponential (as
    :func:`rod.se3_exp`, with the same small-angle series) composed on the right of the
    frame of node ``j``. Indices, not row views: a view costs a reference count."""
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
    d = 1.0 - b * t2
    # E = d I + b w w^T + a [w]_x
    e00 = b * w0 * w0 + d
    e11 = b * w1 * w1 + d
    e22 = b * w2 * w2 + d
    e01 = b * w0 * w1 - a * w2
    e10 = b * w1 * w0 + a * w2
    e02 = b * w0 * w2 + a * w1
    e20 = b * w2 * w0 - a * w1
    e12 = b * w1 * w2 - a * w0
    e21 = b * w2 * w1 + a * w0
    # p = (1 - c t^2) v + b w x v + c (w . v) w
    f = 1.0 - c * t2
    cwv = c * (w0 * v0 + w1 * v1 + w2 * v2)
    p0 = f * v0 + b * (w1 * v2 - w2 * v1) + cwv * w0
    p1 = f * v1 + b * (w2 * v0 - w0 * v2) + cwv * w1
    p2 = f * v2 + b * (w0 * v1 - w1 * v0) + cwv * w2
    for i in range(3):
        x0 = R[j, i, 0]
        x1 = R[j, i, 1]
        x2 = R[j, i, 2]
        R[j + 1, i, 0] = x0 * e00 + x1 * e10 + x2 * e20
        R[j + 1, i, 1] = x0 * e01 + x1 * e11 + x2 * e21
        R[j + 1, i, 2] = x0 * e02 + x1 * e12 + x2 * e22
        r[j + 1, i] = r[j, i] + (x0 * p0 + x1 * p1 + x2 * p2)


_se3_step = njit(inline="always", fastmath=False)(_se3_step)


def shape_into(u, gamma, h, order, wts, first, R0, r0, s, r, R):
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
    """
    n = u.shape[0]
    R[0, :, :] = R0
    r[0, :] = r0
    s[0] = 0.0
    half = 0.5 * h
    # fourth-order Magnus term sqrt(3)/12 h^2 [X1, X2], as FrameIntegrator.twists
    cm = math.sqrt(3.0) / 12.0 * h * h
    acc = 0.0
    for j in range(n - 1):
        if order == 2:
            g0 = gamma[j]
            g1 = gamma[j + 1]
            w0 = half * (g0 * u[j, 0] + g1 * u[j + 1, 0])
            w1 = half * (g0 * u[j, 1] + g1 * u[j + 1, 1])
            w2 = half * (g0 * u[j, 2] + g1 * u[j + 1, 2])
            v0 = 0.0
            v1 = 0.0
            v2 = half * (g0 + g1)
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
                g = gamma[i]
                q0 = g * u[i, 0]
                q1 = g * u[i, 1]
                q2 = g * u[i, 2]
                wa = wts[j, 0, k]
                wb = wts[j, 1, k]
                a0 += wa * q0
                a1 += wa * q1
                a2 += wa * q2
                a3 += wa * g
                b0 += wb * q0
                b1 += wb * q1
                b2 += wb * q2
                b3 += wb * g
            w0 = half * (a0 + b0) + cm * (a1 * b2 - a2 * b1)
            w1 = half * (a1 + b1) + cm * (a2 * b0 - a0 * b2)
            w2 = half * (a2 + b2) + cm * (a0 * b1 - a1 * b0)
            v0 = cm * (a1 * b3 - b1 * a3)
            v1 = -cm * (a0 * b3 - b0 * a3)
            v2 = half * (a3 + b3)
        _se3_step(w0, w1, w2, v0, v1, v2, R, r, j)
        acc += half * (gamma[j] + gamma[j + 1])
        s[j + 1] = acc


shape_into, CACHED = _jit(shape_into)


def shapes_into(u, gamma, h, order, wts, first, R0, r0, s, r, R):
    """:func:`shape_into` for a batch of rods on one grid: every array gains a leading
    axis ``B`` (``u`` ``(B, n, 3)``, ``gamma`` ``(B, n)``, ``R0`` ``(B, 3, 3)``, ``r0``
    ``(B, 3)``, ``s`` ``(B, n)``, ``r`` ``(B, n, 3)``, ``R`` ``(B, n, 3, 3)``)."""
    for b in range(u.shape[0]):
        shape_into(u[b], gamma[b], h, order, wts, first, R0[b], r0[b], s[b], r[b], R[b])


shapes_into, _ = _jit(shapes_into)
