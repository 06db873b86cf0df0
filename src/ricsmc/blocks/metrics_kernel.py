"""Run metrics accumulated inside the compiled loop, so that no full trajectory is needed for them.

The definitions are those of :mod:`ricsmc.metrics` (which also computes them from a full-rate result with
numpy: a second implementation the tests compare against). ``M`` is the tuple built by
:func:`ricsmc.metrics.MetricPlan.arrays`::

    M = (acc (2, NACC), steps (2, S, 4), stepacc (2, S, 5), ssw (2, W, 2), ssacc (2, W), excl (2, E, 2),
         band (2,), ulim (2, 2), sos (2, 6), hf_on (1,), win (K, 2), wacc (K, 2, NWACC))

steps rows: [a, b, new level, previous level (NaN: the reference just before a, or the angle at a = 0)];
stepacc rows: [size, band, max excursion beyond the new level, last index outside the band (relative to a,
-1 none), started]; ssw rows: steady-state windows [a, b); excl rows: merged windows [a, b) excluded from
the sliding fraction (2 s after each reference step); win rows: evaluation windows [a, b) (e.g. after the
ballast move), whose sums ``wacc`` holds per axis.
"""

import math

from numba import njit

# accumulator columns
(
    SUM_AE,
    SUM_E2,
    SUM_TAE,
    MAX_AE,
    N,
    TV,
    ENERGY,
    NSAT,
    U_PREV,
    HF_SS,
    HF_Z,  # 10..13: two DF2T biquad sections x 2 states
) = range(11)
REF_PREV = 14
STEP_CUR = 15
SS_CUR = 16
SIG_IN = 17
SIG_N = 18
STOP_N = 19
EXCL_CUR = 20
U0 = 21
NACC = 22

# window accumulator columns
(
    W_SUM_AE,
    W_SUM_E2,
    W_MAX_AE,
    W_N,
    W_TV,
    W_ENERGY,
    W_NSAT,
    W_HF_SS,
    W_STOP_N,
    W_SIG_IN,
    W_SIG_N,
    NWACC,
) = range(12)

SAT_TOL = 1e-9  # MU
SETTLE_REL = 0.02
SETTLE_MIN = math.radians(0.5)


@njit(inline="always")
def _hf(acc, i, sos, x):
    """Two second-order sections (scipy's DF2T) on x for axis i; returns the output."""
    y = x
    for s in range(2):
        z = HF_Z + 2 * s
        out = sos[s, 0] * y + acc[i, z]
        acc[i, z] = sos[s, 1] * y - sos[s, 4] * out + acc[i, z + 1]
        acc[i, z + 1] = sos[s, 2] * y - sos[s, 5] * out
        y = out
    return y


@njit(inline="always")
def metrics_update(M, k, t, q, R, u, diag):
    """Fold period k (true angles q (2,), reference rows R (3, 3), inputs u (3,), diag (2, ND)) into M.

    Arrays are indexed in place (no row views): views cost reference-count updates in the hot loop.
    """
    acc, steps, stepacc, ssw, ssacc, excl, band, ulim, sos, hf_on, win, wacc = M
    ns = steps.shape[1]
    nw = ssw.shape[1]
    ne = excl.shape[1]
    nwin = win.shape[0]
    for i in range(2):
        r = R[i, 0]
        qi = q[i]
        e = qi - r
        ae = abs(e)
        e2 = e * e
        acc[i, SUM_AE] += ae
        acc[i, SUM_E2] += e2
        acc[i, SUM_TAE] += t * ae
        if ae > acc[i, MAX_AE]:
            acc[i, MAX_AE] = ae
        ui = u[i]
        dtv = 0.0
        if acc[i, N] == 0.0:
            acc[i, U0] = ui
        else:
            dtv = abs(ui - acc[i, U_PREV])
            acc[i, TV] += dtv
        acc[i, U_PREV] = ui
        u2 = ui * ui
        acc[i, ENERGY] += u2
        sat = 1.0 if (ui <= ulim[i, 0] + SAT_TOL or ui >= ulim[i, 1] - SAT_TOL) else 0.0
        acc[i, NSAT] += sat
        h2 = 0.0
        if hf_on[0] > 0.5:
            h = _hf(acc, i, sos, ui - acc[i, U0])
            h2 = h * h
            acc[i, HF_SS] += h2
        # step responses: overshoot and settling
        cur = int(acc[i, STEP_CUR])
        while cur < ns and steps[i, cur, 1] >= 0.0 and k >= steps[i, cur, 1]:
            cur += 1
        acc[i, STEP_CUR] = cur
        if cur < ns and steps[i, cur, 1] >= 0.0 and k >= steps[i, cur, 0]:
            a = steps[i, cur, 0]
            new = steps[i, cur, 2]
            if stepacc[i, cur, 4] == 0.0:
                prev = steps[i, cur, 3]
                if prev != prev:  # NaN: the reference just before the step, or the angle at k = 0
                    prev = acc[i, REF_PREV] if a > 0.0 else qi
                size = new - prev
                stepacc[i, cur, 0] = size
                stepacc[i, cur, 1] = max(SETTLE_REL * abs(size), SETTLE_MIN)
                stepacc[i, cur, 2] = -math.inf
                stepacc[i, cur, 3] = -1.0
                stepacc[i, cur, 4] = 1.0
            size = stepacc[i, cur, 0]
            if abs(size) >= 1e-9:
                beyond = (qi - new) if size >= 0.0 else (new - qi)
                if beyond > stepacc[i, cur, 2]:
                    stepacc[i, cur, 2] = beyond
                if abs(qi - new) > stepacc[i, cur, 1]:
                    stepacc[i, cur, 3] = k - a
        # steady-state windows
        w = int(acc[i, SS_CUR])
        while w < nw and ssw[i, w, 1] >= 0.0 and k >= ssw[i, w, 1]:
            w += 1
        acc[i, SS_CUR] = w
        if w < nw and ssw[i, w, 1] >= 0.0 and k >= ssw[i, w, 0]:
            ssacc[i, w] += ae
        # sliding fraction outside the excluded windows
        b = band[i]
        sig_n = 0.0
        sig_in = 0.0
        if b == b:
            c = int(acc[i, EXCL_CUR])
            while c < ne and excl[i, c, 1] >= 0.0 and k >= excl[i, c, 1]:
                c += 1
            acc[i, EXCL_CUR] = c
            if not (c < ne and excl[i, c, 1] >= 0.0 and k >= excl[i, c, 0]):
                sig_n = 1.0
                if abs(diag[i, 0]) <= b:
                    sig_in = 1.0
            acc[i, SIG_N] += sig_n
            acc[i, SIG_IN] += sig_in
        # evaluation windows
        for j in range(nwin):
            if win[j, 0] <= k < win[j, 1]:
                wacc[j, i, W_SUM_AE] += ae
                wacc[j, i, W_SUM_E2] += e2
                if ae > wacc[j, i, W_MAX_AE]:
                    wacc[j, i, W_MAX_AE] = ae
                if wacc[j, i, W_N] > 0.0:
                    wacc[j, i, W_TV] += dtv
                wacc[j, i, W_N] += 1.0
                wacc[j, i, W_ENERGY] += u2
                wacc[j, i, W_NSAT] += sat
                wacc[j, i, W_HF_SS] += h2
                wacc[j, i, W_SIG_IN] += sig_in
                wacc[j, i, W_SIG_N] += sig_n
        acc[i, REF_PREV] = r
        acc[i, N] += 1.0


@njit(inline="always")
def metrics_stop(M, k, hit):
    """Count period k when it had stop contact."""
    if hit:
        M[0][0, STOP_N] += 1.0
        win, wacc = M[10], M[11]
        for j in range(win.shape[0]):
            if win[j, 0] <= k < win[j, 1]:
                wacc[j, 0, W_STOP_N] += 1.0
