"""Torque-to-voltage map: inverse propeller curve, optional inverse-motor lead, Table I saturation.

1. Inverse of tau = a w|w| + b w (48):  w = sgn(tau) (-b + sqrt(b^2 + 4 a |tau|)) / (2 a)
   (one-directional main rotor: tau < 0 maps linearly to w = tau / b, which the limit u >= 0 clips).
2. Optional lead ((T_m s + 1)/(T_c s + 1))^n, n in {0, 1, 2}, cancelling n of the motor's poles
   1/(T_m s + 1)^2 (47) up to the fast pole 1/T_c. Each stage is the exact ZOH discretisation of
   z' = (x - z)/T_c with output (T_m/T_c) x + (1 - T_m/T_c) z.
3. Saturation to [u_min, u_max] (Table I).
"""

from __future__ import annotations

import math

from numba import njit

from ._layout import LD1, LD2, N_LEAD, PA, PB, SAT, SIGNED, T_C, T_M, TAU_APPLIED, TS, U_MAX, U_MIN

__all__ = ["inverse_propeller", "propeller", "torque_to_voltage"]


@njit(cache=True, inline="always")
def propeller(w, a, b):
    """tau = a w|w| + b w [N*m]."""
    return a * w * abs(w) + b * w


@njit(cache=True, inline="always")
def inverse_propeller(tau, a, b, signed):
    """Speed [MU] that yields torque ``tau`` [N*m] on the static curve (48)."""
    if tau < 0.0 and signed < 0.5:
        return tau / b if b > 0.0 else 0.0
    mag = abs(tau)
    if a <= 0.0:
        w = mag / b
    else:
        w = (-b + math.sqrt(b * b + 4.0 * a * mag)) / (2.0 * a)
    return w if tau >= 0.0 else -w


@njit(cache=True, inline="always")
def _lead_stage(x, z, tm, tc, ts):
    y = (tm / tc) * x + (1.0 - tm / tc) * z
    z = z + (1.0 - math.exp(-ts / tc)) * (x - z)
    return y, z


@njit(cache=True, inline="always")
def torque_to_voltage(tau, p, s):
    """Voltage command [MU] for torque ``tau`` on one axis; updates lead and saturation state in ``s``."""
    w_static = inverse_propeller(tau, p[PA], p[PB], p[SIGNED])
    w = w_static
    n = int(p[N_LEAD])
    if n >= 1:
        w, s[LD1] = _lead_stage(w, s[LD1], p[T_M], p[T_C], p[TS])
    if n >= 2:
        w, s[LD2] = _lead_stage(w, s[LD2], p[T_M], p[T_C], p[TS])
    u = min(max(w, p[U_MIN]), p[U_MAX])
    s[SAT] = 1.0 if w > p[U_MAX] else (-1.0 if w < p[U_MIN] else 0.0)
    # torque that the saturated static command delivers (used by the DOB and for logging)
    w_ss = min(max(w_static, p[U_MIN]), p[U_MAX])
    s[TAU_APPLIED] = propeller(w_ss, p[PA], p[PB])
    return u
