"""Law ``ric-ismc``: RIC-based integral sliding mode control (paper Section II; CE 150 form (50)).

Per axis, with e = q - q_ref and the estimated rate de = v_hat - dq_ref::

    sigma     = de + 2 Lambda e + Lambda^2 int e                     (5), corrected
    tau_eq    = a_n (ddq_ref - 2 Lambda de - Lambda^2 e)             (9)
    tau_dhat  = -eta1 / (1 - k) * sigma                              (30)  RIC term, K(s) = eta1 s
    tau_v     = -eta2 / (1 - k) * sgn(sigma)  [or sat(sigma/Phi)]    (31)
    tau       = tau_eq + tau_dhat + tau_v                            (12)

With eta1 = a_n lambda1, eta2 = a_n lambda2 and k = 0 this is (50). The torque goes through the actuator
stage (:mod:`ricsmc.actuator`); its saturation feedback freezes the integral (conditional integration).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .._config import param
from ..actuator import FB_SIDE, ActuatorDesign
from ..synthesis.estimator import velocity_filter_update
from ..synthesis.surface import sliding_variable, switching
from ._common import check_velocity_filter, preload_sigma, sliding_band
from ._spec import D_DHAT, D_RATE, D_SIGMA, D_TAU, Design, DesignModel, Law, Tunable

__all__ = ["RicIsmcConfig", "design", "step", "axis_torque", "LAW"]

Pair = tuple[float, float]

# parameter columns (one row per axis)
(
    TS,  # sample time [s]
    A_N,  # nominal inertia a_n [kg*m^2]
    LAM,  # surface gain Lambda [1/s]
    ETA1,  # RIC gain eta1 = a_n lambda1 [N*m*s/rad]
    ETA2,  # switching gain eta2 = a_n lambda2 [N*m]
    KK,  # k of (27), in [0, 1)
    PHI_BL,  # boundary layer width of sat(sigma/Phi) [rad/s]; 0 = sgn
    WF,  # velocity filter natural frequency [rad/s]
    ZF,  # velocity filter damping [-]
    AW,  # 1: conditional-integration anti-windup
    NP,
) = range(11)

# state columns
(
    VF1,  # velocity filter: filtered angle [rad]
    VF2,  # velocity filter: estimated rate [rad/s]
    IE,  # integral of the tracking error [rad*s]
    NS,
) = range(4)


@dataclass(frozen=True)
class RicIsmcConfig:
    """RIC-based I-SMC (TOML ``[controllers.NAME]`` with ``kind = "ric-ismc"``); pairs are (elevation, azimuth)."""

    kind: str = param("ric-ismc", doc="control law", choices=("ric-ismc",))
    Lambda: Pair = param((3.5, 5.5), "1/s", 0.01, 100.0, "surface gain Lambda (paper: diag(3.5, 5.5))")
    lambda1: Pair = param((0.4, 0.7), "1/s", 0.0, 100.0, "RIC gain, eta1 = a_n lambda1 (paper: 0.4, 0.7)")
    lambda2: Pair = param((4.0, 4.0), "rad/s^2", 0.0, 100.0, "switching gain, eta2 = a_n lambda2 (paper: 4, 4)")
    k: float = param(0.0, "", 0.0, 0.99, "k of (27); gains are divided by (1 - k)")
    boundary_layer: Pair = param((0.0, 0.0), "rad/s", 0.0, 100.0, "Phi of sat(sigma/Phi); 0 = sgn (paper)")
    anti_windup: bool = param(False, doc="conditional integration while saturated")
    velocity_cutoff: Pair = param((40.0, 40.0), "rad/s", 0.1, 1e4, "velocity filter natural frequency")
    velocity_damping: float = param(0.8, "", 0.1, 2.0, "velocity filter damping ratio")
    lead_stages: tuple[int, int] = param((0, 0), "", 0, 2, "inverse-motor lead stages (0 = static map only)")
    lead_tc: Pair = param((0.05, 0.05), "s", 1e-3, 10.0, "fast pole T_c of each lead stage")
    preload_integrator: bool = param(True, doc="bumpless start: preload the integral with the trim torque")


def design(cfg: RicIsmcConfig, model: DesignModel, ts: float, path: str = "controllers.ric-ismc") -> Design:
    """Parameters (2, NP) and state (2, NS) on the nominal model; a_n = nominal inertia of each axis."""
    check_velocity_filter(path, cfg.velocity_cutoff, cfg.velocity_damping, ts)
    nom = model.nominal
    P = np.zeros((2, NP))
    S = np.zeros((2, NS))
    for i in range(2):
        a_n = nom.inertia[i]
        p = P[i]
        p[TS], p[A_N], p[LAM] = ts, a_n, cfg.Lambda[i]
        p[ETA1] = a_n * cfg.lambda1[i]  # eta1 = a_n lambda1 (above (50))
        p[ETA2] = a_n * cfg.lambda2[i]  # eta2 = a_n lambda2
        p[KK], p[PHI_BL] = cfg.k, cfg.boundary_layer[i]
        p[WF], p[ZF] = cfg.velocity_cutoff[i], cfg.velocity_damping
        p[AW] = 1.0 if cfg.anti_windup else 0.0
        S[i, VF1] = model.y0[i]
        if cfg.preload_integrator and p[ETA1] > 0.0:
            # at e = de = 0, sigma = Lambda^2 int(e) must solve eta1 sigma + eta2 sw(sigma) = -tau0 (1 - k)
            tau0 = nom.prop(i, model.u0[i] * nom.motor_gain[i])
            S[i, IE] = preload_sigma(-tau0 * (1.0 - p[KK]), p[ETA1], p[ETA2], p[PHI_BL]) / p[LAM] ** 2
    act = ActuatorDesign("torque", cfg.lead_stages, cfg.lead_tc)
    info = {"eta1": P[:, ETA1].tolist(), "eta2": P[:, ETA2].tolist(), "sigma_band": sliding_band(cfg, ts)}
    return Design(P, S, act, info)


@njit(inline="always")
def axis_torque(P, S, i, y, q_ref, dq_ref, ddq_ref, fb, diag):
    """Torque of axis ``i`` [N*m]; updates its velocity filter and integral in ``S[i]``.

    Arrays are indexed in place (row views would cost reference counting every period).
    """
    ts = P[i, TS]  # s
    a_n = P[i, A_N]  # kg*m^2
    lam = P[i, LAM]  # 1/s
    k = P[i, KK]
    S[i, VF1], S[i, VF2] = velocity_filter_update(S[i, VF1], S[i, VF2], y, P[i, WF], P[i, ZF], ts)
    e = y - q_ref  # (3), rad
    de = S[i, VF2] - dq_ref  # rad/s
    sigma = sliding_variable(e, de, S[i, IE], lam)  # (5)
    tau_eq = a_n * (ddq_ref - 2.0 * lam * de - lam * lam * e)  # (9)
    tau_dhat = -P[i, ETA1] / (1.0 - k) * sigma  # (30)
    tau_v = -P[i, ETA2] / (1.0 - k) * switching(sigma, P[i, PHI_BL])  # (31)
    tau = tau_eq + tau_dhat + tau_v  # (12), (50)
    # integral of e (forward Euler); conditional integration when the actuator is saturated and the
    # error would drive it further into saturation (int e enters tau with a negative sign)
    side = fb[i, FB_SIDE]
    frozen = P[i, AW] > 0.5 and ((side > 0.5 and e < 0.0) or (side < -0.5 and e > 0.0))
    if not frozen:
        S[i, IE] += ts * e
    diag[i, D_SIGMA] = sigma
    diag[i, D_DHAT] = tau_dhat
    diag[i, D_TAU] = tau
    diag[i, D_RATE] = S[i, VF2]
    return tau


@njit
def step(P, S, t, y, r, fb, cmd, diag):
    """Step contract of :mod:`ricsmc.laws._spec`: torques of both axes into ``cmd``."""
    for i in range(2):
        cmd[i] = axis_torque(P, S, i, y[i], r[i, 0], r[i, 1], r[i, 2], fb, diag)


LAW = Law(
    kind="ric-ismc",
    summary="RIC-based integral sliding mode control, law (50) (Salihbegovic et al.)",
    config=RicIsmcConfig,
    design=design,
    step=step,
    compiled=True,
    module=__name__,
    reference="paper Section II, (5)-(38), (50)",
    tunable=(
        Tunable("Lambda", 0, 0.5, 8.0),
        Tunable("Lambda", 1, 0.5, 8.0),
        Tunable("lambda1", 0, 0.05, 5.0),
        Tunable("lambda1", 1, 0.05, 5.0),
        Tunable("lambda2", 0, 0.05, 3.0),
        Tunable("lambda2", 1, 0.05, 3.0),
        Tunable("boundary_layer", 0, 0.05, 2.0),
        Tunable("boundary_layer", 1, 0.05, 2.0),
        Tunable("velocity_cutoff", 0, 5.0, 100.0),
        Tunable("velocity_cutoff", 1, 5.0, 100.0),
        Tunable("lead_tc", 0, 0.02, 0.3),
        Tunable("lead_tc", 1, 0.02, 0.3),
    ),
)
