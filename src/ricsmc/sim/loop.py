"""The numba closed loop: ZOH controller at Ts, RK4 plant with substeps, a hard break at every Ts."""

from __future__ import annotations

import math

from numba import njit

from ..plant.ce150 import DPHI, DPSI, NX, PHI, PSI, W1, W2, apply_stops, torques
from .rk4 import rk4_step

__all__ = ["closed_loop", "OK", "NONFINITE", "DIVERGED", "HALF_PI", "MAX_RATE", "MAX_MOTOR"]

OK = 0
NONFINITE = 1
DIVERGED = 2
HALF_PI = math.pi / 2.0
MAX_RATE = 200.0  # rad/s: body rates beyond this mean the integration has diverged
MAX_MOTOR = 1e3  # MU: motor speeds beyond this mean the integration has diverged


# Not cached: numba cannot pickle the dispatcher-typed argument (step) into its cache index.
@njit
def closed_loop(step, x, kp, cp, cs, R, noise, ts, n_sub, res, X, Y, U, D, TQ, STOP):
    """Run len(R) control periods from state ``x`` (modified in place).

    Per period k at t = k Ts: measure y (Table I angles, noise, quantisation to ``res`` if res > 0),
    call ``step(cp, cs, t, y, R[k], u, diag)``, log, then integrate the plant over Ts with u held.
    Returns (periods completed, status) with status OK, NONFINITE or DIVERGED.
    """
    n = R.shape[0]
    u = U[0].copy()
    y = Y[0].copy()
    diag = D[0].copy()
    k1 = x.copy()
    k2 = x.copy()
    k3 = x.copy()
    k4 = x.copy()
    xt = x.copy()
    work = TQ[0].copy()
    h = ts / n_sub
    for k in range(n):
        t = k * ts
        y[0] = x[PSI] - HALF_PI + noise[k, 0]
        y[1] = x[PHI] + noise[k, 1]
        if res > 0.0:
            y[0] = math.floor(y[0] / res + 0.5) * res
            y[1] = math.floor(y[1] / res + 0.5) * res
        step(cp, cs, t, y, R[k], u, diag)
        for i in range(NX):
            X[k, i] = x[i]
        Y[k, 0] = y[0]
        Y[k, 1] = y[1]
        for i in range(3):
            U[k, i] = u[i]
        for i in range(D.shape[1]):
            for j in range(D.shape[2]):
                D[k, i, j] = diag[i, j]
        torques(t, x, u, kp, work)
        for i in range(TQ.shape[1]):
            TQ[k, i] = work[i]
        hit = 0
        for j in range(n_sub):
            rk4_step(t + j * h, x, u, kp, h, k1, k2, k3, k4, xt, work)
            hit |= apply_stops(x, kp)
        STOP[k] = hit
        for i in range(NX):
            if not math.isfinite(x[i]):
                return k + 1, NONFINITE
        if abs(x[DPSI]) > MAX_RATE or abs(x[DPHI]) > MAX_RATE or abs(x[W1]) > MAX_MOTOR or abs(x[W2]) > MAX_MOTOR:
            return k + 1, DIVERGED
        if not (math.isfinite(u[0]) and math.isfinite(u[1])):
            return k + 1, NONFINITE
    return n, OK
