"""CE 150 dynamics: pure right-hand side ``rhs(t, x, u, p) -> xdot`` and the stop projection.

Angles inside the kernel follow model_facts §2: ``psi`` is measured from the downward vertical
(psi = pi/2 is horizontal). Users, references and logs use the Table I angle psi_table = psi - pi/2.

Equations (paper (39)-(49), read with S2):

    a_psi psi'' = tau1 + tau_cf - (C_psi sgn psi' + B_psi psi') - tau_g sin psi
                  - k_G phi' w1 cos psi + tau_ballast + tau_wind,psi
    a_phi phi'' = tau2 - (C_phi sgn phi' + B_phi phi') - tau_r - a_phi'(psi) psi' phi' + tau_wind,phi

The term ``- a_phi'(psi) psi' phi'`` is the rate of change of the azimuth inertia (d/dt(a_phi phi') =
torque); it is zero for the constant S1 inertia and is our addition to (44) for the paper's
a_phi = a_psi sin psi, without which angular momentum would not be conserved.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .params import KernelParams

__all__ = [
    "PSI", "DPSI", "PHI", "DPHI", "W1A", "W1", "W2A", "W2", "ZR", "XB", "NX",
    "STATE_NAMES", "rhs", "rhs_into", "apply_stops", "torques", "energy", "clip",
]  # fmt: skip

# state indices
PSI = 0  # elevation from the downward vertical [rad]
DPSI = 1  # elevation rate [rad/s]
PHI = 2  # azimuth [rad]
DPHI = 3  # azimuth rate [rad/s]
W1A = 4  # main motor, first lag stage [MU]
W1 = 5  # main propeller speed omega1 [MU] (static gain 1)
W2A = 6  # tail motor, first lag stage [MU]
W2 = 7  # tail propeller speed omega2 [MU]
ZR = 8  # reaction-torque filter state [MU]
XB = 9  # ballast position x_b [MU of stroke]
NX = 10
STATE_NAMES = ("psi", "dpsi", "phi", "dphi", "w1a", "w1", "w2a", "w2", "zr", "xb")


@njit(cache=True, inline="always")
def clip(v, lo, hi):
    """Saturate ``v`` to [lo, hi]."""
    return min(max(v, lo), hi)


@njit(cache=True, inline="always")
def torques(t, x, u, p: KernelParams, out):
    """Torques acting on the body [N*m], written into ``out``.

    out = (tau1, tau2, tau_r, tau_cf, tau_G, tau_ballast, tau_wind_psi, tau_wind_phi, a_phi, da_phi)
    """
    psi = x[PSI]  # rad, from vertical
    dphi = x[DPHI]  # rad/s
    w1 = x[W1]  # MU
    w2 = x[W2]  # MU
    u1 = clip(u[0], p.u1_min, p.u1_max)  # MU
    s, c = math.sin(psi), math.cos(psi)
    tau1 = p.a1 * w1 * abs(w1) + p.b1 * w1  # (48)
    tau2 = p.a2 * w2 * abs(w2) + p.b2 * w2  # (48), signed tail
    ratio = p.Tz / p.Tp
    tau_r = p.K * (ratio * u1 + (1.0 - ratio) * x[ZR])  # (49): K (Tz s+1)/(Tp s+1) u1
    if p.sin_inertia > 0.5:
        a_phi = p.a_psi * s  # (46)
        da_phi = p.a_psi * c
    else:
        a_phi = p.a_phi
        da_phi = 0.0
    if p.lagrangian_cf > 0.5:
        tau_cf = 0.5 * da_phi * dphi * dphi
    else:
        tau_cf = p.m_l * dphi * dphi * s * c  # (40)
    tau_G = p.k_G * dphi * w1 * c  # (43)
    tau_b = p.K_b * x[XB] * s  # ballast (EST model)
    tw_psi = 0.0
    tw_phi = 0.0
    if p.wind_on > 0.5 and t >= p.t_wind_on:
        v = p.v_amp * (p.share_hf * math.sin(p.w_hf * t) + (1.0 - p.share_hf) * math.sin(p.w_lf * t))
        drag = v * abs(v)
        tw_psi = p.c_w_psi * drag
        tw_phi = p.c_w_phi * drag
    out[0] = tau1
    out[1] = tau2
    out[2] = tau_r
    out[3] = tau_cf
    out[4] = tau_G
    out[5] = tau_b
    out[6] = tw_psi
    out[7] = tw_phi
    out[8] = a_phi
    out[9] = da_phi


@njit(cache=True, inline="always")
def rhs_into(t, x, u, p: KernelParams, out, tq):
    """State derivative of the CE 150 written into ``out`` (``tq`` is a 10-float work buffer)."""
    torques(t, x, u, p, tq)
    tau1, tau2, tau_r, tau_cf, tau_G, tau_b, tw_psi, tw_phi, a_phi, da_phi = (
        tq[0], tq[1], tq[2], tq[3], tq[4], tq[5], tq[6], tq[7], tq[8], tq[9],
    )  # fmt: skip
    psi = x[PSI]  # rad
    dpsi = x[DPSI]  # rad/s
    dphi = x[DPHI]  # rad/s
    u1 = clip(u[0], p.u1_min, p.u1_max)  # MU, Table I
    u2 = clip(u[1], p.u2_min, p.u2_max)  # MU
    u3 = clip(u[2], p.u3_min, p.u3_max)  # MU
    tau_f1 = p.C_psi * math.tanh(dpsi / p.v_coulomb) + p.B_psi * dpsi  # (41)
    tau_m = p.tau_g * math.sin(psi)  # (42)
    tau_f2 = p.C_phi * math.tanh(dphi / p.v_coulomb) + p.B_phi * dphi  # (45)
    out[PSI] = dpsi
    out[DPSI] = (tau1 + tau_cf - tau_f1 - tau_m - tau_G + tau_b + tw_psi) / p.a_psi  # (39)
    out[PHI] = dphi
    out[DPHI] = (tau2 - tau_f2 - tau_r - da_phi * dpsi * dphi + tw_phi) / a_phi  # (44)
    out[W1A] = (u1 - x[W1A]) / p.T1  # (47) as two cascaded first-order lags
    out[W1] = (x[W1A] - x[W1]) / p.T1
    out[W2A] = (u2 - x[W2A]) / p.T2
    out[W2] = (x[W2A] - x[W2]) / p.T2
    out[ZR] = (u1 - x[ZR]) / p.Tp  # (49) lag state
    out[XB] = (u3 - x[XB]) / p.T_b  # ballast servo


def rhs(t: float, x: np.ndarray, u: np.ndarray, p: KernelParams) -> np.ndarray:
    """Pure form ``rhs(t, x, u, p) -> xdot`` (allocates; for analysis and scipy)."""
    out = np.empty(NX)
    rhs_into(t, np.asarray(x, dtype=np.float64), np.asarray(u, dtype=np.float64), p, out, np.empty(10))
    return out


@njit(cache=True, inline="always")
def apply_stops(x, p: KernelParams):
    """Project the state onto the mechanical stops (a hard break after each integration substep).

    A body past a stop is put back on it and its velocity into the stop is reversed and scaled by the
    coefficient of restitution (0 = inelastic). Returns 1 if a stop was hit, else 0.
    """
    hit = 0
    e = p.restitution
    if x[PSI] < p.psi_lo:
        x[PSI] = p.psi_lo
        if x[DPSI] < 0.0:
            x[DPSI] = -e * x[DPSI]
        hit = 1
    elif x[PSI] > p.psi_hi:
        x[PSI] = p.psi_hi
        if x[DPSI] > 0.0:
            x[DPSI] = -e * x[DPSI]
        hit = 1
    if x[PHI] < p.phi_lo:
        x[PHI] = p.phi_lo
        if x[DPHI] < 0.0:
            x[DPHI] = -e * x[DPHI]
        hit = 1
    elif x[PHI] > p.phi_hi:
        x[PHI] = p.phi_hi
        if x[DPHI] > 0.0:
            x[DPHI] = -e * x[DPHI]
        hit = 1
    return hit


def energy(x: np.ndarray, p: KernelParams) -> np.ndarray:
    """Mechanical energy E = a_psi psi'^2/2 + a_phi(psi) phi'^2/2 - tau_g cos psi [J] (vectorised over rows)."""
    x = np.atleast_2d(x)
    psi, dpsi, dphi = x[:, PSI], x[:, DPSI], x[:, DPHI]
    a_phi = p.a_psi * np.sin(psi) if p.sin_inertia > 0.5 else np.full_like(psi, p.a_phi)
    return 0.5 * p.a_psi * dpsi**2 + 0.5 * a_phi * dphi**2 - p.tau_g * np.cos(psi)
