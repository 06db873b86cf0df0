"""Design-time and compiled pieces shared by the literature baselines (``pid``, ``dob``, ``fuzzy``).

**Linearised axis.** :func:`axis_bodies` reads, from :func:`ricsmc.linearize.linearize` of the nominal twin at
rest at (psi_d, 0) with the external torques as inputs, the rigid-body model of each axis seen from a torque
at its shaft::

    a_i q_i'' + b_i q_i' + k_i q_i = tau_i,   a_i = 1 / B[r, d_i],  b_i = -a_i A[r, r],  k_i = -a_i A[r, j]

(r the rate row driven by the torque d_i, j the angle state of output i). k_0 is the gravity stiffness at
psi_d (CE 150: tau_g cos(psi_d + pi/2), negative above the horizontal; TRMS: Mg cos psi_d), k_1 = 0.

**Model feed-forward** (a parameter block of ``NF`` columns and a state block of ``NFS`` columns inside a
law's own rows, at offsets the law chooses)::

    tau_ff,0 = tau_g sin(q_ref,0 + offset)                                    gravity at the reference
    tau_ff,1 = K [(Tz/Tp) r + (1 - Tz/Tp) z],   z' = (r - z) / Tp             reaction torque (49)

with r the reaction input of the nominal model: u1 (CE 150) or the main rotor variable w1 (TRMS), the latter
predicted by the nominal motor model driven by the voltage the actuator applied (exact ZOH,
:func:`ricsmc.synthesis.observer.motor_zoh`). The filter and the motor model advance once per period with
the previous period's applied u1 (``fb[0, FB_U]``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._config import ConfigError
from ..actuator import FB_U
from ..synthesis.observer import motor_zoh
from ._spec import DesignModel

__all__ = ["axis_bodies", "ff_design", "ff_advance", "ff_gravity", "ff_reaction", "closed_loop_poles", "NF", "NFS"]

# feed-forward parameter block (columns from an offset; row 0 elevation, row 1 azimuth)
(
    F_TAU_G,  # gravity amplitude (row 0) [N*m]
    F_G_OFF,  # rad: gravity angle = user angle + offset
    F_REAC_K,  # reaction gain K (row 1) [N*m per unit of r]
    F_REAC_R,  # Tz / Tp
    F_REAC_E,  # exp(-Ts / Tp)
    F_REAC_ROT,  # 1: r = w1 (TRMS), 0: r = u1 (CE 150)
    F_MPHI,  # 6..9: main motor ZOH transition (2 x 2), row 1
) = range(7)
F_MGAM = 10  # 10..11: main motor ZOH input column (2,), row 1
F_ON = 12  # 1: this axis' model feed-forward is on
NF = 13
# feed-forward state block
(
    FS_WA,  # main motor model, first lag stage (row 1)
    FS_WM,  # main motor model, rotor variable w1 (row 1)
    FS_Z,  # reaction filter state z (row 1) [unit of r]
    NFS,
) = range(4)


def axis_bodies(model: DesignModel, psi: float, path: str) -> tuple[tuple[float, float, float], ...]:
    """(a, b, k) per axis of a q'' + b q' + k q = tau, linearised at rest at user-frame (psi, 0) [rad].

    ``path`` names the field holding psi in errors (``<path>`` must be within the output range and trimmable).
    """
    from ..linearize import linearize

    prof = model.profile
    (lo, hi), _ = prof.output_limits_deg(model.params)
    deg = math.degrees(psi)
    if not lo <= deg <= hi:
        raise ConfigError(f"{path} must be in [{lo:g}, {hi:g}] deg (the elevation range), got {deg:g}")
    op = (psi, 0.0, model.u0[2]) if prof.has_ballast else (psi, 0.0)
    try:
        sys = linearize(model.params, op, disturbance_inputs=True)
    except ConfigError as exc:
        raise ConfigError(f"{path} = {deg:g} deg: the nominal twin cannot be linearised there: {exc}") from None
    A, B, C = np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C)
    out = []
    for i in range(2):
        r = int(np.argmax(np.abs(B[:, 2 + i])))  # the rate row the shaft torque d_i drives
        j = int(np.argmax(np.abs(C[i])))  # the angle state of output i
        a = 1.0 / B[r, 2 + i]
        out.append((float(a), float(-a * A[r, r]), float(-a * A[r, j])))
    return tuple(out)


def closed_loop_poles(omega: float, zeta: float, *ratios: float) -> np.ndarray:
    """The pair omega (-zeta +- j sqrt(1 - zeta^2)) (two real poles for zeta >= 1) and -r omega per ratio."""
    if zeta < 1.0:
        wd = omega * math.sqrt(1.0 - zeta * zeta)
        pair = [complex(-zeta * omega, wd), complex(-zeta * omega, -wd)]
    else:
        s = math.sqrt(zeta * zeta - 1.0)
        pair = [complex(-omega * (zeta - s)), complex(-omega * (zeta + s))]
    return np.array(pair + [complex(-r * omega) for r in ratios])


def ff_design(P: np.ndarray, S: np.ndarray, po: int, so: int, model: DesignModel, ts: float,
              on: tuple[bool, bool]) -> None:  # fmt: skip
    """Fill the feed-forward block of ``P`` (columns po..po+NF) and its start in ``S`` (so..so+NFS)."""
    nom = model.nominal
    P[0, po + F_TAU_G], P[0, po + F_G_OFF] = nom.tau_g, nom.gravity_offset
    P[1, po + F_REAC_K] = nom.reaction_K
    P[1, po + F_REAC_R] = nom.reaction_Tz / nom.reaction_Tp
    P[1, po + F_REAC_E] = math.exp(-ts / nom.reaction_Tp)
    P[1, po + F_REAC_ROT] = 1.0 if nom.reaction_from_rotor else 0.0
    phi, gam, _ = motor_zoh(nom.motor_order[0], nom.motor_T[0], nom.motor_gain[0], ts)
    P[1, po + F_MPHI : po + F_MPHI + 4], P[1, po + F_MGAM : po + F_MGAM + 2] = phi.ravel(), gam
    for i in range(2):
        P[i, po + F_ON] = 1.0 if on[i] else 0.0
    w0 = model.u0[0] * nom.motor_gain[0]  # the main rotor at the steady state of the applied u1
    S[1, so + FS_WA] = S[1, so + FS_WM] = w0
    S[1, so + FS_Z] = w0 if nom.reaction_from_rotor else model.u0[0]


@njit(inline="always")
def ff_advance(P, S, po, so, fb):
    """Advance the main motor model and the reaction filter over the last period (applied u1 held)."""
    u1 = fb[0, FB_U]  # MU | V
    wa = S[1, so + FS_WA]
    wm = S[1, so + FS_WM]
    r_in = wm if P[1, po + F_REAC_ROT] > 0.5 else u1  # reaction input over the last period
    S[1, so + FS_Z] = P[1, po + F_REAC_E] * S[1, so + FS_Z] + (1.0 - P[1, po + F_REAC_E]) * r_in  # z' = (r - z)/Tp
    S[1, so + FS_WA] = P[1, po + F_MPHI + 0] * wa + P[1, po + F_MPHI + 1] * wm + P[1, po + F_MGAM + 0] * u1
    S[1, so + FS_WM] = P[1, po + F_MPHI + 2] * wa + P[1, po + F_MPHI + 3] * wm + P[1, po + F_MGAM + 1] * u1


@njit(inline="always")
def ff_gravity(P, po, q):
    """Nominal gravity torque on the elevation at user angle q: tau_g sin(q + offset) [N*m] (0 when off)."""
    return P[0, po + F_ON] * P[0, po + F_TAU_G] * math.sin(q + P[0, po + F_G_OFF])


@njit(inline="always")
def ff_reaction(P, S, po, so, fb):
    """Nominal reaction torque on the azimuth, (49): K [(Tz/Tp) r + (1 - Tz/Tp) z] [N*m] (0 when off)."""
    r_in = S[1, so + FS_WM] if P[1, po + F_REAC_ROT] > 0.5 else fb[0, FB_U]
    ratio = P[1, po + F_REAC_R]
    return P[1, po + F_ON] * P[1, po + F_REAC_K] * (ratio * r_in + (1.0 - ratio) * S[1, so + FS_Z])
