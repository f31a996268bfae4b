"""Compiled time loop of closed-form scenarios (numba): laws, frames and time scheme fused.

One call advances a batch of ``B`` unloaded rods (one material grid, one sequence of step
sizes) by many steps of Heun's scheme or forward Euler. Each stage evaluates, per node,
the closed-form laws of :mod:`coupling._laws` (SI Eqs. 33-34, 39, 43-44, 57-58; the
latency of :class:`~coupling.Latency`; autotropism ``- xi u``, SI Eq. 22; the frozen mask
of the pole-limited curvature, SI Sec. 8F; the tip growth law, SI Eq. 42) on the shape
given by the compiled frame kernel (:func:`rod._kernels.shape_into_series`, SI Eqs. 3-4,
Magnus order 4 or 2). The delay line of a light signal is the :class:`~coupling.DelayLine`
algorithm on preallocated arrays: the same pushes, compaction and interpolation (that of
``np.interp``), its query times read in order along the stem.

Everything is computed with the formulas and in the order of operations of the Python
loop (:class:`coupling.Simulation`, the reference): results agree with it to round-off
(``tests/test_fast.py``). Only :mod:`coupling._fast` imports this module, when a run is
long enough to pay for numba (see there).

Cache: compiled with ``cache=True``; numba keys a cached function on its own source file
only, so :data:`FRAMES_SOURCE` records a fingerprint of ``rod/_kernels.py`` (inlined
here) and a test fails when that file changes without this one (edit both: the edit here
invalidates the cache).

One module of ~730 lines: the stage, the step loop and the output loop share the slot
layout of their parameter arrays (the tables below) and are read side by side with the
Python loop they mirror.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rod._kernels import compile_kernel, frenet_metrics_into
from rod._kernels import shape_into_series as shape_into

__all__ = ["advance", "observe", "CACHED", "FRAMES_SOURCE"]

# sha256 of rod/_kernels.py, whose kernels are compiled into these (see the docstring)
FRAMES_SOURCE = "8980ecc49de0219aea3a9be575b176e773eae9524a04a405bd2c7fe85b56903a"

# law types (coupling._fast packs the laws in this order of codes)
GRAVITROPISM, PHOTOTROPISM, NUTATION, THIGMOTROPISM = 0, 1, 2, 3
# slots of a law's parameters, lpar[b, k, :]: common ones ...
C_, LAT, START, TOL, U_, Q_ = 0, 1, 2, 3, 4, 5
# ... gravitropism: unit gravity g (3), index of its history (latency) or -1
G0, G_HIST = 6, 9
# ... phototropism: light kind (0 point, 1 plane wave, 2 arc), point or unit direction
# (3), arc R, Y, omega, day-night flag, stem radius, index of its delay line
L_KIND, L_P0, L_R, L_Y, L_OMEGA, L_DAYNIGHT, L_RADIUS, L_DELAY = 6, 7, 10, 11, 12, 13, 14, 15
# ... nutation: source S_c, theta0, omega, alpha, omega_hat
N_SC, N_TH0, N_OM, N_AL, N_OMH = 6, 7, 8, 9, 10
# ... thigmotropism: omega, contact S_c, angle psi_c, decay beta
T_OM, T_SC, T_PSI, T_DECAY = 6, 7, 8, 9
N_LAW_SLOTS = 16
# slots of a rod's parameters, rpar[b, :]: base frame at t = 0 (row-major 9), base
# position (3), base rotation rate, growth rate, xi, khat (nan: none), the tip growth
# law's beta, delta_C, Q, U, A_star, the unit upward direction (3) of the metrics
R_BASE, R_POS, R_SPIN, R_GROW, R_XI, R_KHAT, R_TIP, R_UP = 0, 9, 12, 13, 14, 15, 16, 21
N_ROD_SLOTS = 24
# status of a rod after a call
OK, UHAT_NONFINITE, GAMMA_NONFINITE, GAMMA_ZERO, LIGHT_REACHED, ROOM = 0, 1, 2, 3, 4, 5
# ... the predicted state of Heun's scheme non-finite; an output frame non-finite (err[b, 1]
# the index of the quantity in FRAME_QUANTITIES) or not orthonormal (err[b, 1] the error)
PRED_UHAT_NONFINITE, PRED_GAMMA_NONFINITE, FRAME_NONFINITE, FRAME_ORTHO = 6, 7, 8, 9
# the order in which coupling.RunGuard.frame checks an output frame
FRAME_QUANTITIES = ("centreline r", "arc length s", "frames d1, d2, d3", "curvature u",
                    "intrinsic curvature uhat", "stretch gamma", "Frenet curvature kappa",
                    "Frenet torsion tau", "metric length", "metric alignment",
                    "metric curvature", "metric torsion")
# slots of a rod's guard record, guard[b, :] (coupling.RunGuard.step): the largest segment
# turn and step turn so far, and the first step where each exceeded max_turn: its start,
# its size and the turn (nan: not yet)
G_SEG, G_TURN, G_SPACE_T, G_SPACE_DT, G_SPACE_V, G_TIME_T, G_TIME_DT, G_TIME_V = range(8)
N_GUARD_SLOTS = 8


def _window_start(ts, n, t_now, horizon):
    """``max(searchsorted(ts[:n], t_now - horizon) - 1, 0)`` (DelayLine._window_start)."""
    x = t_now - horizon
    lo = 0
    hi = n
    while lo < hi:
        mid = (lo + hi) // 2
        if ts[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return max(lo - 1, 0)


_window_start, _ = compile_kernel(_window_start)

def _push(ts, vs, nc, horizon, t, val):
    """DelayLine.push into ``ts`` ``(cap,)``, ``vs`` ``(cap, W)``; ``nc`` holds the entry
    count and the line's capacity (the caller made room for a doubling)."""
    n = nc[0]
    if n == nc[1]:
        keep = _window_start(ts, n, t, horizon)
        if keep > n // 2:  # drop what no delay can reach any more, else grow
            for i in range(n - keep):
                ts[i] = ts[keep + i]
                for k in range(vs.shape[1]):
                    vs[i, k] = vs[keep + i, k]
            n -= keep
        else:
            nc[1] = 2 * nc[1]
    if n and t <= ts[n - 1]:
        n -= 1  # replaced (a re-evaluation at the same time)
    ts[n] = t
    for k in range(vs.shape[1]):
        vs[n, k] = val[k]
    nc[0] = n + 1


_push, _ = compile_kernel(_push)

def _interp_row(x, ts, vs, i0, m, t_now, v0, v1, j):
    """``np.interp`` of the two components at ``x`` on the knots ``ts[i0:i0+m]`` and
    ``t_now`` (values ``vs[i0:i0+m]`` and ``(v0, v1)``), with its rules at and beyond the
    ends; ``j`` a guess of the knot below ``x``. Returns the two values and the knot."""
    if m == 0 or x > t_now:
        return v0, v1, m
    if x < ts[i0]:
        return vs[i0, 0], vs[i0, 1], 0
    # the largest j with knot_j <= x, knot_m = t_now: on from the guess (the query
    # times grow along the stem), else by bisection
    if j < 0 or j > m or (ts[i0 + j] if j < m else t_now) > x:
        lo = 0
        hi = m
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if (ts[i0 + mid] if mid < m else t_now) <= x:
                lo = mid
            else:
                hi = mid - 1
        j = lo
    else:
        while j < m and (ts[i0 + j + 1] if j + 1 < m else t_now) <= x:
            j += 1
    if j == m:
        return v0, v1, j
    xj = ts[i0 + j]
    if xj == x:
        return vs[i0 + j, 0], vs[i0 + j, 1], j
    if j + 1 < m:
        xn, y0, y1 = ts[i0 + j + 1], vs[i0 + j + 1, 0], vs[i0 + j + 1, 1]
    else:
        xn, y0, y1 = t_now, v0, v1
    a0 = (y0 - vs[i0 + j, 0]) / (xn - xj) * (x - xj) + vs[i0 + j, 0]
    a1 = (y1 - vs[i0 + j, 1]) / (xn - xj) * (x - xj) + vs[i0 + j, 1]
    return a0, a1, j


_interp_row = njit(inline="always", fastmath=False, error_model="numpy")(_interp_row)

def _base_frame(rp, t, R0):
    """The base frame at ``t`` (SI Eqs. 53-55, as :meth:`coupling.Rod.base_frame`)."""
    for i in range(3):
        for k in range(3):
            R0[i, k] = rp[R_BASE + 3 * i + k]
    rate = rp[R_SPIN]
    if rate != 0.0 and t != 0.0:
        c = math.cos(2.0 * math.pi * rate * t)
        s = math.sin(2.0 * math.pi * rate * t)
        for i in range(3):
            d1 = R0[i, 0]
            d2 = R0[i, 1]
            R0[i, 0] = c * d1 + s * d2
            R0[i, 1] = -s * d1 + c * d2


_base_frame, _ = compile_kernel(_base_frame)

def _stage(t, uh, gm, accepted, left, shaped, ltype, lp, rp, tip, S, h, order, wts,
           first, s, r, R, du, dg, frozen, R0, r0, f, ph_t, ph_v, ph_nc, ph_h, gr_t, gr_v,
           gr_nc):
    """One evaluation of ``Simulation.rates`` for one rod: ``du`` ``(n, 3)`` (and ``dg``
    ``(n,)`` with the tip growth law) at time ``t`` of the state ``uh`` ``(n, 3)``, ``gm``
    ``(n,)``; ``s, r, R`` its shape (computed unless ``shaped``). Returns a status and,
    for a light reached, the distance."""
    n = S.shape[0]
    if not tip:
        g = 1.0 + rp[R_GROW] * t
        for j in range(n):
            gm[j] = g
    if not shaped:
        _base_frame(rp, t, R0)
        for i in range(3):
            r0[i] = rp[R_POS + i]
        shape_into(uh, gm, h, order, wts, first, R0, r0, s, r, R)
    for j in range(n):
        du[j, 0] = 0.0
        du[j, 1] = 0.0
        du[j, 2] = 0.0
    ell = s[n - 1]
    for k in range(ltype.shape[0]):
        p = lp[k]
        lat = p[LAT]
        lagged = lat > 0.0
        on = True
        if lagged:
            on = t > p[START] + p[TOL] if left else t >= p[START] - p[TOL]
        kind = ltype[k]
        if kind == GRAVITROPISM:
            for j in range(n):  # f = (g.d1, g.d2), SI Sec. 4B
                f[2 * j] = p[G0] * R[j, 0, 0] + p[G0 + 1] * R[j, 1, 0] + p[G0 + 2] * R[j, 2, 0]
                f[2 * j + 1] = (p[G0] * R[j, 0, 1] + p[G0 + 1] * R[j, 1, 1]
                                + p[G0 + 2] * R[j, 2, 1])
            if lagged:
                q = int(p[G_HIST])
                hts = gr_t[q]
                hvs = gr_v[q]
                nc = gr_nc[q]
                if accepted:
                    _push(hts, hvs, nc, 1.5 * lat, t, f)
                if not on:
                    continue
                # DelayLine.sample_at(t - latency, t, f)
                tq = t - lat
                m = nc[0]
                if m and hts[m - 1] >= t:
                    m -= 1
                if not (m == 0 or tq >= t):
                    if tq <= hts[0]:
                        for i in range(2 * n):
                            f[i] = hvs[0, i]
                    else:
                        lo = 0
                        hi = m
                        while lo < hi:  # searchsorted(side="right")
                            mid = (lo + hi) // 2
                            if hts[mid] <= tq:
                                lo = mid + 1
                            else:
                                hi = mid
                        i1 = lo
                        t1 = hts[i1] if i1 < m else t
                        w = (tq - hts[i1 - 1]) / (t1 - hts[i1 - 1])
                        for i in range(2 * n):
                            v1 = hvs[i1, i] if i1 < m else f[i]
                            f[i] = (1.0 - w) * hvs[i1 - 1, i] + w * v1
            C = p[C_]
            for j in range(n):
                du[j, 0] += C * f[2 * j + 1]
                du[j, 1] += -C * f[2 * j]
        elif kind == PHOTOTROPISM:
            U = p[U_]
            q = int(p[L_DELAY])
            hor = max(ph_h[q], 1.01 * ell / U + lat)
            ph_h[q] = hor
            # the light seen at the tip, sigma = I(t) (e.d1, e.d2) (SI Eq. 37)
            lk = int(p[L_KIND])
            if lk == 1:
                e0, e1, e2 = p[L_P0], p[L_P0 + 1], p[L_P0 + 2]
            else:
                if lk == 0:
                    px, py, pz = p[L_P0], p[L_P0 + 1], p[L_P0 + 2]
                else:
                    wt = p[L_OMEGA] * t
                    px, py, pz = p[L_R] * math.cos(wt), p[L_Y], p[L_R] * math.sin(wt)
                e0 = px - r[n - 1, 0]
                e1 = py - r[n - 1, 1]
                e2 = pz - r[n - 1, 2]
                dist = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
                if dist <= p[L_RADIUS]:
                    return LIGHT_REACHED, dist
                e0 = e0 / dist
                e1 = e1 / dist
                e2 = e2 / dist
            inten = 1.0
            if p[L_DAYNIGHT] != 0.0:
                inten = max(0.0, math.sin(p[L_OMEGA] * t))
            sg0 = inten * (e0 * R[n - 1, 0, 0] + e1 * R[n - 1, 1, 0] + e2 * R[n - 1, 2, 0])
            sg1 = inten * (e0 * R[n - 1, 0, 1] + e1 * R[n - 1, 1, 1] + e2 * R[n - 1, 2, 1])
            hts = ph_t[q]
            hvs = ph_v[q]
            nc = ph_nc[q]
            if accepted:
                f[0] = sg0
                f[1] = sg1
                _push(hts, hvs, nc, hor, t, f)
            if not on:
                continue
            # DelayLine.sample(t - latency - (l - s)/U, t, sigma): the window and t_now
            m = nc[0]
            if m and hts[m - 1] >= t:
                m -= 1
            i0 = _window_start(hts, nc[0], t, hor) if m else 0
            i0 = min(i0, m)
            C = p[C_]
            Q = p[Q_]
            jg = -1
            for j in range(n):
                dj = ell - s[j]
                a0, a1, jg = _interp_row((t - lat) - dj / U, hts, hvs, i0, m - i0, t,
                                         sg0, sg1, jg)
                amp = C * math.exp(-Q * dj / U)
                du[j, 0] += -amp * a1
                du[j, 1] += amp * a0
        else:
            # the current arc length of the material source point S_c (np.interp on S)
            Sc = p[N_SC] if kind == NUTATION else p[T_SC]
            if Sc <= S[0]:
                sc = s[0]
            elif Sc >= S[n - 1]:
                sc = s[n - 1]
            else:
                jj = min(int((Sc - S[0]) / h), n - 2)
                while jj > 0 and S[jj] > Sc:
                    jj -= 1
                while jj < n - 2 and S[jj + 1] <= Sc:
                    jj += 1
                if S[jj] == Sc:
                    sc = s[jj]
                else:
                    sc = (s[jj + 1] - s[jj]) / (S[jj + 1] - S[jj]) * (Sc - S[jj]) + s[jj]
            if not on:
                continue
            U = p[U_]
            Q = p[Q_]
            C = p[C_]
            if kind == NUTATION:
                for j in range(n):  # SI Eqs. 43-44
                    dj = abs(s[j] - sc)
                    tt = max((t - lat) - dj / U, 0.0)
                    th = p[N_TH0] + p[N_OM] * tt + p[N_AL] * math.sin(p[N_OMH] * tt)
                    amp = C * math.exp(-Q * dj / U)
                    du[j, 0] += amp * math.sin(th)
                    du[j, 1] += -amp * math.cos(th)
            else:
                touch = C * math.exp(-p[T_DECAY] * (t - lat))
                for j in range(n):  # SI Eqs. 57-58, 61
                    dj = abs(s[j] - sc)
                    ph = p[T_PSI] + p[T_OM] * dj / U
                    amp = touch * math.exp(-Q * dj / U)
                    du[j, 0] += -amp * math.sin(ph)
                    du[j, 1] += amp * math.cos(ph)
    xi = rp[R_XI]
    if xi != 0.0:  # SI Eq. 22, u = uhat without loads
        for j in range(n):
            du[j, 0] -= xi * uh[j, 0]
            du[j, 1] -= xi * uh[j, 1]
    if not math.isnan(rp[R_KHAT]):
        for j in range(n):
            if frozen[j]:
                du[j, 0] = 0.0
                du[j, 1] = 0.0
                du[j, 2] = 0.0
    if tip:  # SI Eq. 42 as printed
        beta, dC, Qg, Ug, Ast = (rp[R_TIP], rp[R_TIP + 1], rp[R_TIP + 2], rp[R_TIP + 3],
                                 rp[R_TIP + 4])
        for j in range(n):
            dg[j] = beta * (math.exp(-Qg * (ell - s[j]) / Ug) * (dC / Qg - 1.0) - Ast)
    return OK, 0.0


_stage, _ = compile_kernel(_stage)

def advance(n_steps, h, t_end, heun, tip, S, hS, order, wts, first, ltype, lpar, rpar,
            uhat, gamma, frozen, acc_s, acc_r, acc_R, valid, t_rod, done, status, err,
            ph_t, ph_v, ph_nc, ph_h, gr_t, gr_v, gr_nc, guard, max_turn):
    """Advance every rod of a batch by ``n_steps - done[b]`` steps of size ``h``, then
    set its time to ``t_end`` and compute the shape there (the next first stage's).

    Parameters
    ----------
    n_steps, h, t_end
        Steps of the stretch, their size, its end (the loop's snapped time).
    heun, tip
        Heun's scheme (else forward Euler); the tip growth law carries ``gamma``.
    S, hS, order, wts, first
        Material grid ``(n,)``, its spacing, the Magnus order and its stencils
        (:class:`rod.FrameIntegrator`).
    ltype, lpar
        Law codes ``(K,)`` and parameters ``(B, K, N_LAW_SLOTS)``.
    rpar
        Rod parameters ``(B, N_ROD_SLOTS)``.
    uhat, gamma, frozen
        State ``(B, n, 3)``, ``(B, n)`` and the frozen mask ``(B, n)``, updated.
    acc_s, acc_r, acc_R, valid
        Shape of each rod's accepted state ``(B, n)``, ``(B, n, 3)``, ``(B, n, 3, 3)``;
        ``valid[b]``: it is computed already.
    t_rod, done, status, err
        Per rod ``(B,)``: time, steps done in this stretch, status (``OK``, an error,
        or ``ROOM``: a delay line needs more room, call again after growing it) and the
        time (and value) of an error, ``err`` ``(B, 2)``.
    ph_t, ph_v, ph_nc, ph_h
        Light delay lines ``(B, Kp, cap)``, ``(B, Kp, cap, 2)``, counts and capacities
        ``(B, Kp, 2)``, horizons ``(B, Kp)``.
    gr_t, gr_v, gr_nc
        Histories of ``f`` of the gravitropism laws with a latency: ``(B, Kg, cap)``,
        ``(B, Kg, cap, 2 n)``, ``(B, Kg, 2)``.
    guard, max_turn
        Per rod ``(B, N_GUARD_SLOTS)``: what :class:`coupling.RunGuard` watches in each
        step (``G_*``), updated; the turn beyond which a step or segment is unresolved.
    """
    B = uhat.shape[0]
    n = S.shape[0]
    k1 = np.empty((n, 3))
    k2 = np.empty((n, 3))
    y1 = np.empty((n, 3))
    g1 = np.empty(n)
    dg1 = np.empty(n)
    dg2 = np.empty(n)
    gs = np.empty(n)
    s2 = np.empty(n)
    r2 = np.empty((n, 3))
    R2 = np.empty((n, 3, 3))
    R0 = np.empty((3, 3))
    r0 = np.empty(3)
    f = np.empty(max(2 * n, 2))
    for b in range(B):
        if status[b] != OK and status[b] != ROOM:
            continue
        status[b] = OK
        uh = uhat[b]
        gm = gamma[b] if tip else gs
        fz = frozen[b]
        rp = rpar[b]
        lp = lpar[b]
        t = t_rod[b]
        while done[b] < n_steps:
            # room for a doubling of every line that pushes this step
            full = False
            for q in range(ph_nc.shape[1]):
                if ph_nc[b, q, 0] == ph_nc[b, q, 1] and 2 * ph_nc[b, q, 1] > ph_t.shape[2]:
                    full = True
            for q in range(gr_nc.shape[1]):
                if gr_nc[b, q, 0] == gr_nc[b, q, 1] and 2 * gr_nc[b, q, 1] > gr_t.shape[2]:
                    full = True
            if full:
                status[b] = ROOM
                break
            st, val = _stage(t, uh, gm, True, False, valid[b], ltype, lp, rp, tip, S, hS,
                             order, wts, first, acc_s[b], acc_r[b], acc_R[b], k1, dg1, fz,
                             R0, r0, f, ph_t[b], ph_v[b], ph_nc[b], ph_h[b], gr_t[b],
                             gr_v[b], gr_nc[b])
            valid[b] = True
            if st != OK:
                status[b] = st
                err[b, 0] = t
                err[b, 1] = val
                break
            for j in range(n):  # forward Euler: Heun's predictor, or the new state
                y1[j, 0] = uh[j, 0] + h * k1[j, 0]
                y1[j, 1] = uh[j, 1] + h * k1[j, 1]
                y1[j, 2] = uh[j, 2] + h * k1[j, 2]
                if tip:
                    g1[j] = gm[j] + h * dg1[j]
            if heun:
                bad = OK  # RunGuard.state of the predicted state
                if not _all_finite(y1):
                    bad = PRED_UHAT_NONFINITE
                elif tip and not _all_finite(g1):
                    bad = PRED_GAMMA_NONFINITE
                if bad != OK:
                    status[b] = bad
                    err[b, 0] = t + h
                    break
                gy = g1 if tip else gs
                st, val = _stage(t + h, y1, gy, False, True, False, ltype,
                                 lp, rp, tip, S, hS, order, wts, first, s2, r2, R2, k2, dg2,
                                 fz, R0, r0, f, ph_t[b], ph_v[b], ph_nc[b], ph_h[b], gr_t[b],
                                 gr_v[b], gr_nc[b])
                if st != OK:
                    status[b] = st
                    err[b, 0] = t + h
                    err[b, 1] = val
                    break
                hh = 0.5 * h
                for j in range(n):
                    y1[j, 0] = uh[j, 0] + hh * (k1[j, 0] + k2[j, 0])
                    y1[j, 1] = uh[j, 1] + hh * (k1[j, 1] + k2[j, 1])
                    y1[j, 2] = uh[j, 2] + hh * (k1[j, 2] + k2[j, 2])
                    if tip:
                        g1[j] = gm[j] + hh * (dg1[j] + dg2[j])
            bad = OK  # RunGuard.state of the new state
            if not _all_finite(y1):
                bad = UHAT_NONFINITE
            elif tip and not _all_finite(g1):
                bad = GAMMA_NONFINITE
            if bad == OK and tip:
                for j in range(n):
                    if g1[j] <= 0.0:
                        bad = GAMMA_ZERO
                        break
            if bad != OK:
                status[b] = bad
                err[b, 0] = t + h
                break
            # RunGuard.step: the largest segment turn |u| gamma h and the step's turn
            # sum |d uhat| gamma h (trapezoid weights) at the step's start (u = uhat)
            g0 = 1.0 + rp[R_GROW] * t
            seg = 0.0
            turn = 0.0
            for j in range(n):
                gj = abs(gm[j]) if tip else abs(g0)
                a = math.sqrt(uh[j, 0] * uh[j, 0] + uh[j, 1] * uh[j, 1] + uh[j, 2] * uh[j, 2])
                seg = max(seg, a * gj)
                d0 = y1[j, 0] - uh[j, 0]
                d1 = y1[j, 1] - uh[j, 1]
                d2 = y1[j, 2] - uh[j, 2]
                w = 0.5 * hS if j == 0 or j == n - 1 else hS
                turn += w * gj * math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            seg *= hS
            gd = guard[b]
            if seg > max_turn and math.isnan(gd[G_SPACE_T]):
                gd[G_SPACE_T] = t
                gd[G_SPACE_DT] = h
                gd[G_SPACE_V] = seg
            if turn > max_turn and math.isnan(gd[G_TIME_T]):
                gd[G_TIME_T] = t
                gd[G_TIME_DT] = h
                gd[G_TIME_V] = turn
            gd[G_SEG] = max(gd[G_SEG], seg)
            gd[G_TURN] = max(gd[G_TURN], turn)
            for j in range(n):
                uh[j, 0] = y1[j, 0]
                uh[j, 1] = y1[j, 1]
                uh[j, 2] = y1[j, 2]
                if tip:
                    gm[j] = g1[j]
            t = t + h
            valid[b] = False
            done[b] += 1
            khat = rp[R_KHAT]
            if not math.isnan(khat):  # Simulation._project (SI Sec. 8F)
                for j in range(n):
                    k = math.hypot(uh[j, 0], uh[j, 1])
                    if k >= khat and not fz[j]:
                        x = khat / k - 1.0
                        uh[j, 0] += uh[j, 0] * x
                        uh[j, 1] += uh[j, 1] * x
                        fz[j] = True
        if status[b] != OK:
            t_rod[b] = t
            continue
        t_rod[b] = t_end
        if not tip:
            g = 1.0 + rp[R_GROW] * t_end
            for j in range(n):
                gm[j] = g
        _base_frame(rp, t_end, R0)
        for i in range(3):
            r0[i] = rp[R_POS + i]
        shape_into(uh, gm, hS, order, wts, first, R0, r0, acc_s[b], acc_r[b], acc_R[b])
        valid[b] = True


advance, CACHED = compile_kernel(advance)


def observe(S, rpar, uhat, gamma, tip, t, acc_R, floor, gam_out, kappa, tau, met):
    """The output quantities of every rod of a batch at time ``t`` from its accepted
    shape: the stretch ``gam_out`` ``(B, n)``, Frenet ``kappa, tau`` ``(B, n)`` and the
    SI Sec. 5 alignment, curvature and torsion ``met`` ``(B, 3)``
    (:func:`rod._kernels.frenet_metrics_into`)."""
    n = S.shape[0]
    ez = np.empty(3)
    for b in range(uhat.shape[0]):
        rp = rpar[b]
        if tip:
            for j in range(n):
                gam_out[b, j] = gamma[b, j]
        else:
            g = 1.0 + rp[R_GROW] * t
            for j in range(n):
                gam_out[b, j] = g
        for i in range(3):
            ez[i] = rp[R_UP + i]
        frenet_metrics_into(S, uhat[b], gam_out[b], acc_R[b], ez, floor, kappa[b], tau[b],
                            met[b])


observe, _ = compile_kernel(observe)


def _all_finite(a):
    for x in a.ravel():
        if not math.isfinite(x):
            return False
    return True


_all_finite = njit(inline="always", fastmath=False, error_model="numpy")(_all_finite)


def _frame_check(s, r, R, uh, g, kappa, tau, met, ortho_tol):
    """:meth:`coupling.RunGuard.frame` of one rod's output: ``-(k + 1)`` when quantity
    ``k`` of :data:`FRAME_QUANTITIES` (the first in that order) is not finite, the
    orthonormality error when it exceeds ``ortho_tol``, else ``0``."""
    if not _all_finite(r):
        return -1.0
    if not _all_finite(s):
        return -2.0
    if not _all_finite(R):
        return -3.0
    if not _all_finite(uh):  # u = uhat without loads
        return -4.0
    if not _all_finite(g):
        return -6.0
    if not _all_finite(kappa):
        return -7.0
    if not _all_finite(tau):
        return -8.0
    # (-9, the length s[-1], is never reached: s was checked whole at -2)
    for c in range(3):
        if not math.isfinite(met[c]):
            return -(10.0 + c)
    e = 0.0
    for j in range(R.shape[0]):
        for a in range(3):
            for c in range(3):
                x = R[j, 0, a] * R[j, 0, c] + R[j, 1, a] * R[j, 1, c] + R[j, 2, a] * R[j, 2, c]
                if a == c:
                    x -= 1.0
                e = max(e, abs(x))
    return e if e > ortho_tol else 0.0


_frame_check, _ = compile_kernel(_frame_check)


def advance_outputs(counts, sizes, ends, marks, q0, heun, tip, S, hS, order, wts, first,
                    ltype, lpar, rpar, uhat, gamma, frozen, acc_s, acc_r, acc_R, valid,
                    t_rod, done, status, err, ph_t, ph_v, ph_nc, ph_h, gr_t, gr_v, gr_nc,
                    guard, max_turn, ortho_tol, floor, gam_out, kappa, tau, met, n_out, o_s,
                    o_r, o_R, o_u, o_g, o_k, o_tau, o_met):
    """Run the stretches ``q0, q0 + 1, ...`` of a plan of the run (:func:`advance` for
    each), and after each stretch that ends on an output time record every rod's output
    quantities there: many output times in one call.

    Parameters
    ----------
    counts, sizes, ends, marks
        Per stretch ``(Q,)``: its steps, their size, its end, and the row of the outputs
        it ends on (``-1``: none). A stretch of no steps computes the shape of the state
        (the first output).
    q0
        The first stretch to run (``done`` holds the steps of it already taken).
    guard, max_turn
        As :func:`advance`.
    ortho_tol
        An output frame whose rotations are farther from orthonormal (``max |R^T R -
        I|``) stops its rod (``FRAME_ORTHO``), as one with a non-finite quantity
        (``FRAME_NONFINITE``): :meth:`coupling.RunGuard.frame`, before it is recorded.
    floor, gam_out, kappa, tau, met
        As :func:`observe`.
    n_out
        Per rod ``(B,)``: the output rows recorded so far (a failed rod stops there).
    o_s, o_r, o_R, o_u, o_g, o_k, o_tau, o_met
        Outputs ``(B, m, n)``, ``(B, m, n, 3)``, ``(B, m, n, 3, 3)``, ``(B, m, n, 3)``,
        ``(B, m, n)`` x 3 and ``(B, m, 3)``: arc length, centreline, frames, ``uhat``,
        ``gamma``, Frenet curvature and torsion, metrics.

    Returns
    -------
    int
        The stretch to resume from (``Q`` when the plan is done; less when a delay line
        needs room: grow it and call again from there).
    """
    B = uhat.shape[0]
    n = S.shape[0]
    for q in range(q0, counts.shape[0]):
        advance(counts[q], sizes[q], ends[q], heun, tip, S, hS, order, wts, first, ltype,
                lpar, rpar, uhat, gamma, frozen, acc_s, acc_r, acc_R, valid, t_rod, done,
                status, err, ph_t, ph_v, ph_nc, ph_h, gr_t, gr_v, gr_nc, guard, max_turn)
        for b in range(B):
            if status[b] == ROOM:
                return q
        for b in range(B):
            done[b] = 0
        i = marks[q]
        if i < 0:
            continue
        observe(S, rpar, uhat, gamma, tip, ends[q], acc_R, floor, gam_out, kappa, tau, met)
        for b in range(B):
            if status[b] != OK:
                continue
            bad = _frame_check(acc_s[b], acc_r[b], acc_R[b], uhat[b], gam_out[b], kappa[b],
                               tau[b], met[b], ortho_tol)
            if bad != 0.0:
                status[b] = FRAME_NONFINITE if bad < 0.0 else FRAME_ORTHO
                err[b, 0] = ends[q]
                err[b, 1] = -bad - 1.0 if bad < 0.0 else bad
                continue
            for j in range(n):
                o_s[b, i, j] = acc_s[b, j]
                o_g[b, i, j] = gam_out[b, j]
                o_k[b, i, j] = kappa[b, j]
                o_tau[b, i, j] = tau[b, j]
                for c in range(3):
                    o_r[b, i, j, c] = acc_r[b, j, c]
                    o_u[b, i, j, c] = uhat[b, j, c]
                    for e in range(3):
                        o_R[b, i, j, c, e] = acc_R[b, j, c, e]
            for c in range(3):
                o_met[b, i, c] = met[b, c]
            n_out[b] = i + 1
    return counts.shape[0]


advance_outputs, _ = compile_kernel(advance_outputs)
