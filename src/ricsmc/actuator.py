"""The actuator stage between a law and the plant: torque -> voltage, saturation, applied-value feedback.

Per axis, for a law whose output is a torque (``mode = TORQUE``):

1. inverse of the rotor curve tau = a w|w| + b w (48):  w = sgn(tau) (-b + sqrt(b^2 + 4 a |tau|)) / (2 a)
   (a one-directional main rotor maps tau < 0 linearly, w = tau / b, which the limit u >= 0 clips);
   the voltage is w / gain (the motor's static gain, 1 on the CE 150);
2. an optional inverse-motor lead ((T_m s + 1)/(T_c s + 1))^n, n in {0, 1, 2}, cancelling n of the motor's
   poles up to the fast pole 1/T_c; each stage is the exact ZOH discretisation of z' = (x - z)/T_c with
   output (T_m/T_c) x + (1 - T_m/T_c) z;
3. saturation to the input limits (Table I).

A law that commands voltages (``mode = VOLTAGE``: PID, LQG, MPC, open loop) skips 1 and 2. Either way the
stage reports back, for the next period, ``fb[i] = (side, tau_applied, u_applied)``: the saturated side
(-1, 0, +1), the torque the saturated static command delivers at steady state [N*m], and the voltage [MU].
The third input (the ballast servo) passes through its limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .plants._profile import NominalModel

__all__ = [
    "VOLTAGE", "TORQUE", "NA", "actuator_step", "inverse_propeller", "propeller", "actuator_params",
    "actuator_state", "ActuatorDesign", "FB_SIDE", "FB_TAU", "FB_U", "NFB",
]  # fmt: skip

VOLTAGE = 0.0
TORQUE = 1.0

# parameter columns, one row per axis
(
    MODE,  # VOLTAGE or TORQUE
    PA,  # rotor quadratic coefficient [N*m/MU^2]
    PB,  # rotor linear coefficient [N*m/MU]
    SIGNED,  # 1: signed rotor (tail), 0: one-directional (main)
    GAIN,  # motor static gain [rotor variable / MU]
    N_LEAD,  # inverse-motor lead stages (0, 1, 2)
    LEAD_G,  # T_m / T_c
    LEAD_A,  # 1 - exp(-Ts / T_c)
    U_MIN,  # MU
    U_MAX,  # MU
    NA,
) = range(11)
# row 2 holds the third input's limits in U_MIN, U_MAX

# feedback columns
(
    FB_SIDE,
    FB_TAU,
    FB_U,
    NFB,
) = range(4)


@njit(inline="always")
def propeller(w, a, b):
    """tau = a w|w| + b w [N*m]."""
    return a * w * abs(w) + b * w


@njit(inline="always")
def inverse_propeller(tau, a, b, signed):
    """Rotor variable that yields torque ``tau`` [N*m] on the static curve (48)."""
    if tau < 0.0 and signed < 0.5:
        return tau / b if b > 0.0 else 0.0
    mag = abs(tau)
    if a <= 0.0:
        w = mag / b
    else:
        w = (-b + math.sqrt(b * b + 4.0 * a * mag)) / (2.0 * a)
    return w if tau >= 0.0 else -w


@njit(inline="always")
def _lead_stage(x, z, g, alpha):
    y = g * x + (1.0 - g) * z
    z = z + alpha * (x - z)
    return y, z


@njit(inline="always")
def actuator_step(ap, ast, cmd, u, fb):
    """Map the law's command ``cmd`` (3,) to plant inputs ``u`` (3,); update lead states ``ast`` and ``fb``.

    Arrays are indexed in place (no row views: they cost reference counting in the hot loop).
    """
    for i in range(2):
        if ap[i, MODE] > 0.5:
            w_static = inverse_propeller(cmd[i], ap[i, PA], ap[i, PB], ap[i, SIGNED]) / ap[i, GAIN]
            w = w_static
            n = int(ap[i, N_LEAD])
            if n >= 1:
                w, ast[i, 0] = _lead_stage(w, ast[i, 0], ap[i, LEAD_G], ap[i, LEAD_A])
            if n >= 2:
                w, ast[i, 1] = _lead_stage(w, ast[i, 1], ap[i, LEAD_G], ap[i, LEAD_A])
        else:
            w_static = cmd[i]
            w = w_static
        lo, hi = ap[i, U_MIN], ap[i, U_MAX]
        v = min(max(w, lo), hi)
        u[i] = v
        fb[i, FB_SIDE] = 1.0 if w > hi else (-1.0 if w < lo else 0.0)
        w_ss = min(max(w_static, lo), hi)
        fb[i, FB_TAU] = propeller(w_ss * ap[i, GAIN], ap[i, PA], ap[i, PB])
        fb[i, FB_U] = v
    u[2] = min(max(cmd[2], ap[2, U_MIN]), ap[2, U_MAX])


@dataclass(frozen=True)
class ActuatorDesign:
    """What a law asks of the actuator stage: its output kind and the inverse-motor lead per axis."""

    output: str = "torque"  # "torque" | "voltage"
    lead_stages: tuple[int, int] = (0, 0)
    lead_tc: tuple[float, float] = (0.05, 0.05)  # s


def actuator_params(design: ActuatorDesign, model: NominalModel, ts: float) -> np.ndarray:
    """(3, NA) parameter rows of the stage for a law's :class:`ActuatorDesign` on the nominal ``model``."""
    ap = np.zeros((3, NA))
    for i in range(2):
        p = ap[i]
        p[MODE] = TORQUE if design.output == "torque" else VOLTAGE
        p[PA], p[PB] = model.prop_a[i], model.prop_b[i]
        p[SIGNED] = 1.0 if model.prop_signed[i] else 0.0
        p[GAIN] = model.motor_gain[i]
        p[N_LEAD] = design.lead_stages[i] if design.output == "torque" else 0
        tc = design.lead_tc[i]
        p[LEAD_G] = model.motor_T[i] / tc
        p[LEAD_A] = 1.0 - math.exp(-ts / tc)
        p[U_MIN], p[U_MAX] = model.u_min[i], model.u_max[i]
    ap[2, U_MIN], ap[2, U_MAX] = model.u_min[2], model.u_max[2]
    return ap


def actuator_state(ap: np.ndarray, model: NominalModel, u0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Initial lead states and feedback for the applied inputs ``u0`` (3,) at the start (bumpless)."""
    ast = np.zeros((2, 2))
    fb = np.zeros((2, NFB))
    for i in range(2):
        w0 = float(u0[i]) * model.motor_gain[i]
        if ap[i, MODE] > 0.5:
            ast[i, :] = float(u0[i])
        fb[i, FB_TAU] = model.prop(i, w0)
        fb[i, FB_U] = float(u0[i])
    return ast, fb
