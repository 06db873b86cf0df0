"""Kernel template: the compiled closed loop and the plant-stepping pieces, one copy per (profile, law).

:mod:`ricsmc._jit` writes a copy of this file with the ``bindings`` block replaced (absolute imports of the
plant profile's kernels and the law's step, ``CACHE = True``) and imports it; as it stands here it binds the
default profile (:mod:`ricsmc.plants.default_kernels`) and ``ric-ismc`` without caching, and is importable for
tests and reading.

One period k (t = k Ts), the same in :func:`run_chunk` (compiled law) and in the Python loop of
:mod:`ricsmc.sim.simulator` (built from :func:`sense_py` and :func:`actuate_advance_py`)::

    y    = quantise(measure(x) + noise_k)                  sensor
    cmd  = (0, 0, u3_k); law_step(P, S, t, y, r_k, fb, cmd, diag)
    check cmd and S finite (and |S| below MAX_LAW_STATE)
    u    = actuator_step(cmd)                              torque -> voltage, saturation, feedback fb
    log x, y, u, diag at the row of period k (every ``every``-th period); fold the period into the metrics
    x    = n_sub RK4 steps of h = Ts / n_sub with u held, stops projected after each; external torques
           from the stage table DT
    check x finite and within the profile's bounds
"""

import math

import numpy as np
from numba import njit

from ricsmc.actuator import actuator_step
from ricsmc.blocks.metrics_kernel import metrics_stop, metrics_update
from ricsmc.blocks.prefilter import prefilter_recurrence

# isort: off
# <bindings>
from ricsmc.plants.default_kernels import apply_stops as plant_stops
from ricsmc.plants.default_kernels import measure as plant_measure
from ricsmc.plants.default_kernels import rhs_into as plant_rhs
from ricsmc.laws.ric_ismc import step as law_step

CACHE = False
# </bindings>
# isort: on

# status codes written to info[0]; info = (code, period k, index, value)
(
    OK,
    NONFINITE_STATE,
    DIVERGED_STATE,
    NONFINITE_CMD,
    NONFINITE_LAW,
    DIVERGED_LAW,
) = range(6)
MAX_LAW_STATE = 1e9  # |law state| beyond this is a blow-up in any of the laws' units
ORDER = 4  # declared convergence order of the integrator (verified by tests/test_integrator.py)


@njit(inline="always")
def rk4_step(t, x, u, p, dt, i0, h, k1, k2, k3, k4, xt):
    """x <- x + h/6 (k1 + 2 k2 + 2 k3 + k4), u held (ZOH); ``dt[i0 + (0, 1, 2)]`` torques at t, t + h/2, t + h."""
    n = x.shape[0]
    plant_rhs(t, x, u, p, dt[i0], k1)
    for i in range(n):
        xt[i] = x[i] + 0.5 * h * k1[i]
    plant_rhs(t + 0.5 * h, xt, u, p, dt[i0 + 1], k2)
    for i in range(n):
        xt[i] = x[i] + 0.5 * h * k2[i]
    plant_rhs(t + 0.5 * h, xt, u, p, dt[i0 + 1], k3)
    for i in range(n):
        xt[i] = x[i] + h * k3[i]
    plant_rhs(t + h, xt, u, p, dt[i0 + 2], k4)
    for i in range(n):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(inline="always")
def sense(x, noise, res, y):
    """Encoder reading: true angles plus noise, quantised to ``res`` [rad] when res > 0."""
    plant_measure(x, y)
    y[0] += noise[0]
    y[1] += noise[1]
    if res > 0.0:
        y[0] = math.floor(y[0] / res + 0.5) * res
        y[1] = math.floor(y[1] / res + 0.5) * res


@njit(inline="always")
def advance(x, u, p, dt, i0, t, ts, n_sub, work):
    """Integrate the plant over one period with ``u`` held; stage torques from rows ``dt[i0:]`` (see
    :meth:`ricsmc.disturbances.Disturbances.stage_table`). Returns 1 on stop contact."""
    h = ts / n_sub
    hit = 0
    for j in range(n_sub):
        rk4_step(t + j * h, x, u, p, dt, i0 + 3 * j, h, work[0], work[1], work[2], work[3], work[4])
        hit |= plant_stops(x, p)
    return hit


@njit(inline="always")
def check_state(x, xmax, k, info):
    """OK, or NONFINITE_STATE / DIVERGED_STATE with the index and value in ``info``."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            info[0], info[1], info[2], info[3] = NONFINITE_STATE, k, i, x[i]
            return NONFINITE_STATE
        if abs(x[i]) > xmax[i]:
            info[0], info[1], info[2], info[3] = DIVERGED_STATE, k, i, x[i]
            return DIVERGED_STATE
    return OK


@njit(inline="always")
def check_law(cmd, S, k, info):
    """OK, or NONFINITE_CMD / NONFINITE_LAW / DIVERGED_LAW with the index and value in ``info``."""
    for i in range(3):
        if not math.isfinite(cmd[i]):
            info[0], info[1], info[2], info[3] = NONFINITE_CMD, k, i, cmd[i]
            return NONFINITE_CMD
    flat = S.reshape(-1)
    for i in range(flat.size):
        v = flat[i]
        if not math.isfinite(v):
            info[0], info[1], info[2], info[3] = NONFINITE_LAW, k, i, v
            return NONFINITE_LAW
        if abs(v) > MAX_LAW_STATE:
            info[0], info[1], info[2], info[3] = DIVERGED_LAW, k, i, v
            return DIVERGED_LAW
    return OK


@njit(cache=CACHE)
def run_chunk(k0, m, ts, n_sub, x, kp, xmax, P, S, ap, ast, fb, R, DT, NOISE, res, every,
              LX, LY, LU, LD, LSTOP, M, info):  # fmt: skip
    """Run periods k0 .. k0+m-1 in place (x, S, ast, fb, M); log every ``every``-th period from row 0.

    R (m, 3, 3) references, DT (3 m n_sub, 2) stage torques, NOISE (m, 2) angle noise [rad], M the metrics
    accumulators (:mod:`ricsmc.blocks.metrics_kernel`). Returns the number of periods completed; ``info[0]``
    holds the status (OK when all m ran).
    """
    nx = x.shape[0]
    y = np.zeros(2)
    q = np.zeros(2)
    cmd = np.zeros(3)
    u = np.zeros(3)
    diag = np.zeros((LD.shape[1], LD.shape[2]))
    work = np.zeros((5, nx))
    info[0] = OK
    for j in range(m):
        k = k0 + j
        t = k * ts
        sense(x, NOISE[j], res, y)
        cmd[0] = 0.0
        cmd[1] = 0.0
        cmd[2] = R[j, 2, 0]
        law_step(P, S, t, y, R[j], fb, cmd, diag)
        if check_law(cmd, S, k, info) != OK:
            return j
        actuator_step(ap, ast, cmd, u, fb)
        row = j // every
        if j % every == 0:
            for i in range(nx):
                LX[row, i] = x[i]
            LY[row, 0] = y[0]
            LY[row, 1] = y[1]
            for i in range(3):
                LU[row, i] = u[i]
            for a in range(diag.shape[0]):
                for c in range(diag.shape[1]):
                    LD[row, a, c] = diag[a, c]
            LSTOP[row] = 0
        plant_measure(x, q)
        metrics_update(M, k, t, q, R[j], u, diag)
        hit = advance(x, u, kp, DT, 3 * n_sub * j, t, ts, n_sub, work)
        LSTOP[row] |= hit
        metrics_stop(M, k, hit)
        if check_state(x, xmax, k, info) != OK:
            return j + 1
    return m


@njit(cache=CACHE)
def rhs_py(t, x, u, kp, dtq, out):
    """The bound plant's right-hand side for Python callers (``ricsmc.linearize``): out <- dx/dt."""
    plant_rhs(t, x, u, kp, dtq, out)


@njit(cache=CACHE)
def sense_py(x, noise, res, y):
    """:func:`sense` for Python callers (Python laws, the real-time twin)."""
    sense(x, noise, res, y)


@njit(cache=CACHE)
def actuate_advance_py(x, kp, xmax, ap, ast, cmd, u, fb, dt, t, ts, n_sub, k, info):
    """Check the law's output, actuate and integrate one period; returns stop contact (0/1) or -1 on failure."""
    if check_law(cmd, np.zeros(1), k, info) != OK:
        return -1
    actuator_step(ap, ast, cmd, u, fb)
    work = np.zeros((5, x.shape[0]))
    hit = advance(x, u, kp, dt, 0, t, ts, n_sub, work)
    if check_state(x, xmax, k, info) != OK:
        return -1
    return hit


@njit(cache=CACHE)
def metrics_py(M, k, t, x, R, u, diag, hit):
    """Fold one period into the metrics (Python loops); ``x`` is the state at the start of the period."""
    q = np.zeros(2)
    plant_measure(x, q)
    metrics_update(M, k, t, q, R, u, diag)
    metrics_stop(M, k, hit)


@njit(cache=CACHE)
def check_law_py(cmd, S, k, info):
    """:func:`check_law` for Python callers."""
    return check_law(cmd, S, k, info)


@njit(cache=CACHE)
def actuate_py(ap, ast, cmd, u, fb):
    """:func:`ricsmc.actuator.actuator_step` for Python callers."""
    actuator_step(ap, ast, cmd, u, fb)


@njit(cache=CACHE)
def advance_py(x, u, kp, xmax, dt, t, ts, n_sub, k, info):
    """Integrate one period with ``u`` held (the real-time twin); stop contact (0/1) or -1 on failure."""
    work = np.zeros((5, x.shape[0]))
    hit = advance(x, u, kp, dt, 0, t, ts, n_sub, work)
    if check_state(x, xmax, k, info) != OK:
        return -1
    return hit


@njit(cache=CACHE)
def openloop_outputs(x0, U, kp, xmax, h, n_sub, Y):
    """Output-error simulation of logged inputs (:mod:`ricsmc.ident`), without a SimResult.

    Row k: ``Y[k] <- measure(x_k)`` (true user-frame angles, no sensor model), then x_{k+1} from ``n_sub`` RK4
    steps of h / n_sub with ``U[k]`` (3,) held (the kernel clips it to the input limits), stops projected after
    each step, no external torque. Returns the rows done: ``U.shape[0]``, or k + 1 when x_{k+1} is non-finite or
    beyond ``xmax`` (the rows after it are NaN).
    """
    x = x0.copy()
    work = np.zeros((5, x.shape[0]))
    dt = np.zeros((3 * n_sub, 2))
    info = np.zeros(4)
    n = U.shape[0]
    for k in range(n):
        plant_measure(x, Y[k])
        advance(x, U[k], kp, dt, 0, k * h, h, n_sub, work)
        if check_state(x, xmax, k, info) != OK:
            for j in range(k + 1, n):
                Y[j, 0] = np.nan
                Y[j, 1] = np.nan
            return k + 1
    return n


@njit(cache=CACHE)
def prefilter_run(ad, bd, x, r, out):
    """Reference prefilter recurrence over a chunk (:func:`ricsmc.blocks.prefilter.prefilter_recurrence`)."""
    prefilter_recurrence(ad, bd, x, r, out)


@njit(cache=CACHE)
def wind_stage_table(k0, m, ts, n_sub, wp, out):
    """Add the gust torques of :class:`ricsmc.disturbances.WindParams` at the RK4 stage times into ``out``.

    ``wp`` = (v_amp, w_hf, w_lf, share_hf, c_psi, c_phi, t_on); the same expressions and times as
    ``WindParams.torque`` on ``Disturbances.stage_table``'s grid, compiled (numpy's sines cost ~250 ns a period).
    """
    v_amp, w_hf, w_lf, share_hf, c_psi, c_phi, t_on = wp
    h = ts / n_sub
    row = 0
    for j in range(m):
        t = (k0 + j) * ts
        for i in range(n_sub):
            tj = t + i * h
            for st in range(3):
                ti = tj if st == 0 else (tj + 0.5 * h if st == 1 else tj + h)
                if ti >= t_on:
                    v = v_amp * (share_hf * math.sin(w_hf * ti) + (1.0 - share_hf) * math.sin(w_lf * ti))
                    drag = v * abs(v)
                    out[row, 0] += c_psi * drag
                    out[row, 1] += c_phi * drag
                row += 1


@njit(cache=CACHE)
def law_step_py(P, S, t, y, r, fb, cmd, diag):
    """The bound law's step, compiled in this module (for replay of compiled laws from Python)."""
    law_step(P, S, t, y, r, fb, cmd, diag)


@njit(cache=CACHE)
def metrics_y_py(M, k, t, q, R, u, diag, hit):
    """Fold one period into the metrics from measured angles ``q`` (2,) (a rig, whose state is not known)."""
    metrics_update(M, k, t, q, R, u, diag)
    metrics_stop(M, k, hit)


@njit(cache=CACHE)
def rt_log_py(row, x, y, u, diag, r, LX, LY, LU, LD, LR):
    """Copy one period into row ``row`` of the real-time loop's log ring (one call instead of five)."""
    for i in range(x.shape[0]):
        LX[row, i] = x[i]
    LY[row, 0] = y[0]
    LY[row, 1] = y[1]
    for i in range(3):
        LU[row, i] = u[i]
        for c in range(3):
            LR[row, i, c] = r[i, c]
    for a in range(diag.shape[0]):
        for c in range(diag.shape[1]):
            LD[row, a, c] = diag[a, c]
