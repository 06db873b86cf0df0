"""Law ``dob-smc``: DOB-based sliding mode control, the paper's baseline (ref. [13]; model_facts §4).

Per axis, nominal model a_n q'' = tau + d. With G(s) = wq^2/(s + wq)^2 (relative degree 2)::

    d_hat = Q(s)[a_n s^2 q - tau],  Q = G, realised without differentiation as
            a_n (wq^2 (q - G q) - 2 wq s G q) - G tau
    s_    = de + Lambda e
    tau   = a_n (ddq_ref - Lambda de) - K sat(s_/Phi) - d_hat,  K = eta2 = a_n lambda2

Filters are integrated by semi-implicit Euler at Ts. The DOB is fed the torque the last saturated command
delivers at steady state (actuator feedback), so that saturation does not wind it up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .._config import param
from ..actuator import FB_TAU, ActuatorDesign
from ..synthesis.estimator import velocity_filter_update
from ..synthesis.surface import switching
from ._common import check_velocity_filter, sliding_band
from ._spec import D_DHAT, D_RATE, D_SIGMA, D_TAU, Design, DesignModel, Law, Tunable

__all__ = ["DobSmcConfig", "design", "step", "axis_torque", "LAW"]

Pair = tuple[float, float]

# parameter columns
(
    TS,  # s
    A_N,  # kg*m^2
    LAM,  # 1/s
    ETA2,  # switching gain K = a_n lambda2 [N*m]
    PHI_BL,  # rad/s
    WF,  # rad/s
    ZF,  # -
    WQ,  # Q-filter bandwidth [rad/s]
    NP,
) = range(9)

# state columns
(
    VF1,  # velocity filter: filtered angle [rad]
    VF2,  # velocity filter: estimated rate [rad/s]
    F1,  # G(s) q [rad]
    F2,  # s G(s) q [rad/s]
    G1,  # G(s) tau [N*m]
    G2,  # s G(s) tau [N*m/s]
    NS,
) = range(7)


@dataclass(frozen=True)
class DobSmcConfig:
    """DOB-based SMC (``kind = "dob-smc"``); pairs are (elevation, azimuth)."""

    kind: str = param("dob-smc", doc="control law", choices=("dob-smc",))
    Lambda: Pair = param((3.5, 5.5), "1/s", 0.01, 100.0, "surface gain Lambda of s = de + Lambda e")
    lambda2: Pair = param((4.0, 4.0), "rad/s^2", 0.0, 100.0, "switching gain, K = a_n lambda2")
    boundary_layer: Pair = param((0.0, 0.0), "rad/s", 0.0, 100.0, "Phi of sat(s/Phi); 0 = sgn")
    velocity_cutoff: Pair = param((40.0, 40.0), "rad/s", 0.1, 1e4, "velocity filter natural frequency")
    velocity_damping: float = param(0.8, "", 0.1, 2.0, "velocity filter damping ratio")
    q_bandwidth: Pair = param((10.0, 10.0), "rad/s", 0.1, 1e3, "DOB Q(s) = wq^2/(s+wq)^2 bandwidth")
    lead_stages: tuple[int, int] = param((0, 0), "", 0, 2, "inverse-motor lead stages (0 = static map only)")
    lead_tc: Pair = param((0.05, 0.05), "s", 1e-3, 10.0, "fast pole T_c of each lead stage")
    preload_integrator: bool = param(True, doc="bumpless start: preload the DOB with the trim torque")


def design(cfg: DobSmcConfig, model: DesignModel, ts: float, path: str = "controllers.dob-smc") -> Design:
    """Parameters (2, NP) and state (2, NS) on the nominal model."""
    check_velocity_filter(path, cfg.velocity_cutoff, cfg.velocity_damping, ts)
    nom = model.nominal
    P = np.zeros((2, NP))
    S = np.zeros((2, NS))
    for i in range(2):
        a_n = nom.inertia[i]
        p = P[i]
        p[TS], p[A_N], p[LAM] = ts, a_n, cfg.Lambda[i]
        p[ETA2] = a_n * cfg.lambda2[i]
        p[PHI_BL] = cfg.boundary_layer[i]
        p[WF], p[ZF] = cfg.velocity_cutoff[i], cfg.velocity_damping
        p[WQ] = cfg.q_bandwidth[i]
        S[i, VF1] = model.y0[i]
        S[i, F1] = model.y0[i]
        if cfg.preload_integrator:  # start with d_hat = -tau0 (G tau = tau0, G q = q0)
            S[i, G1] = nom.prop(i, model.u0[i] * nom.motor_gain[i])
    info = {"K": P[:, ETA2].tolist(), "sigma_band": sliding_band(cfg, ts)}
    return Design(P, S, ActuatorDesign("torque", cfg.lead_stages, cfg.lead_tc), info)


@njit(inline="always")
def axis_torque(P, S, i, y, q_ref, dq_ref, ddq_ref, fb, diag):
    """Torque of axis ``i`` [N*m]; updates its velocity filter and DOB filters in ``S[i]`` (indexed in place)."""
    ts = P[i, TS]  # s
    a_n = P[i, A_N]  # kg*m^2
    lam = P[i, LAM]  # 1/s
    wq = P[i, WQ]  # rad/s
    S[i, VF1], S[i, VF2] = velocity_filter_update(S[i, VF1], S[i, VF2], y, P[i, WF], P[i, ZF], ts)
    # DOB filters: G q and G tau_applied, states (G x, s G x)
    S[i, F2] += ts * (wq * wq * (y - S[i, F1]) - 2.0 * wq * S[i, F2])
    S[i, F1] += ts * S[i, F2]
    S[i, G2] += ts * (wq * wq * (fb[i, FB_TAU] - S[i, G1]) - 2.0 * wq * S[i, G2])
    S[i, G1] += ts * S[i, G2]
    d_hat = a_n * (wq * wq * (y - S[i, F1]) - 2.0 * wq * S[i, F2]) - S[i, G1]  # Q(a_n s^2 q - tau)
    e = y - q_ref
    de = S[i, VF2] - dq_ref
    s_ = de + lam * e
    tau = a_n * (ddq_ref - lam * de) - P[i, ETA2] * switching(s_, P[i, PHI_BL]) - d_hat
    diag[i, D_SIGMA] = s_
    diag[i, D_DHAT] = -d_hat  # logged as the compensation estimating the paper's tau_dis (2)
    diag[i, D_TAU] = tau
    diag[i, D_RATE] = S[i, VF2]
    return tau


@njit
def step(P, S, t, y, r, fb, cmd, diag):
    """Step contract of :mod:`ricsmc.laws._spec`."""
    for i in range(2):
        cmd[i] = axis_torque(P, S, i, y[i], r[i, 0], r[i, 1], r[i, 2], fb, diag)


LAW = Law(
    kind="dob-smc",
    summary="DOB-based sliding mode control, the paper's baseline (its ref. [13], standard form)",
    config=DobSmcConfig,
    design=design,
    step=step,
    compiled=True,
    module=__name__,
    reference="paper ref. [13]; model_facts §4",
    tunable=(
        Tunable("Lambda", 0, 0.5, 8.0),
        Tunable("Lambda", 1, 0.5, 8.0),
        Tunable("lambda2", 0, 0.05, 3.0),
        Tunable("lambda2", 1, 0.05, 3.0),
        Tunable("boundary_layer", 0, 0.05, 2.0),
        Tunable("boundary_layer", 1, 0.05, 2.0),
        Tunable("q_bandwidth", 0, 1.0, 40.0),
        Tunable("q_bandwidth", 1, 1.0, 40.0),
        Tunable("velocity_cutoff", 0, 5.0, 100.0),
        Tunable("velocity_cutoff", 1, 5.0, 100.0),
        Tunable("lead_tc", 0, 0.02, 0.3),
        Tunable("lead_tc", 1, 0.02, 0.3),
    ),
)
