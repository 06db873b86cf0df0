"""Law ``ric-ismc-aware``: the RIC-based I-SMC of (50), extended for the actuator and the known model.

The structure of the paper is kept: per axis the integral sliding variable, the equivalent control, the RIC
term and the switching term, with the gains eta1 = a_n lambda1, eta2 = a_n lambda2 and k of (27)::

    sigma   = de + 2 Lambda e + Lambda^2 int e                                   (5), corrected
    tau_eq  = a_n (ddq_ref - 2 Lambda de - Lambda^2 e)                           (9)
    tau_m   = nominal gravity + friction + coupling torques, compensated         (extension 1)
    tau     = tau_eq + tau_m - eta1/(1-k) sigma - eta2/(1-k) sat(sigma/Phi)      (12), (30), (31)

Extensions (each can be switched off; all off, the law is ``ric-ismc`` to the last bit):

1. **Model compensation.** The nominal gravity tau_g sin(psi), viscous and smoothed Coulomb friction, the
   gyroscopic and centrifugal torques on the elevation and the main rotor's reaction torque (49) on the
   azimuth enter the equivalent control, so that the RIC and switching terms carry only the uncertainty
   (model error, wind, ballast) and sigma can stay near zero: an I-SMC slides from sigma(0) = 0.
2. **A model-based observer instead of a differentiating filter.** The CE 150 measures neither rates nor
   rotor speeds. The rotor speeds are predicted by the nominal motor model (47) driven by the voltages the
   actuator stage applied (exact ZOH discretisation), and per axis a Luenberger observer with states
   (q, q', d) -- angle, rate and a constant-in-the-mean torque disturbance -- is driven by the resulting
   model torque (the rotor torque at the model's mean speed over the period, exact ZOH average, plus the other
   modelled torques at the period's start) and corrected by the encoder angle::

       x-(k) = Ad x(k-1) + Bd tau_known(k-1),   x(k) = x-(k) + L (y(k) - x-_q(k))

   with Ad, Bd the ZOH discretisation of q'' = (tau + d)/a_n, d' = 0 (tau: every modelled torque, the
   viscous friction included, evaluated at the estimates of the period's start), and L placing the three
   eigenvalues of (I - L C) Ad at exp(-omega_o Ts) (Ackermann). The rate estimate is thus a model
   prediction corrected at the observer bandwidth omega_o, not a derivative of the quantised angle: its noise
   is far lower at the same bandwidth, so the inverse-motor lead of the actuator stage no longer turns
   encoder noise into a dense band of voltage. d is used only to keep the rate estimate unbiased; the
   disturbance is compensated by the RIC term, as in the paper.
3. **The actuator**: the inverse propeller map and the optional inverse-motor lead of the actuator stage
   (``lead_stages``), and conditional-integration anti-windup from its saturation feedback.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from .._config import ConfigError, param
from ..actuator import FB_SIDE, FB_U, ActuatorDesign, inverse_propeller
from ..synthesis.estimator import velocity_filter_update
from ..synthesis.observer import motor_zoh, observer_gain, observer_model
from ..synthesis.surface import sliding_variable, switching
from ._common import check_velocity_filter, preload_sigma, sliding_band
from ._spec import D_DHAT, D_RATE, D_SIGMA, D_TAU, Design, DesignModel, Law, Tunable

__all__ = ["RicIsmcAwareConfig", "design", "step", "LAW", "observer_gain", "motor_zoh"]

Pair = tuple[float, float]

# parameter columns (one row per axis; cross-axis model terms sit in the row of the axis they act on)
(
    TS,  # s
    A_N,  # kg*m^2
    LAM,  # 1/s
    ETA1,  # N*m*s/rad
    ETA2,  # N*m
    KK,  # k of (27)
    PHI_BL,  # rad/s
    WF,  # velocity filter [rad/s] (estimator = "filter")
    ZF,
    AW,  # 1: conditional integration
    OBS,  # 1: observer, 0: velocity filter
    AD,  # 11..19: observer Ad (3 x 3, row major)
) = range(12)
BD = 20  # 20..22: observer Bd (3,)
LG = 23  # 23..25: observer gain L (3,)
MPHI = 26  # 26..29: motor ZOH transition (2 x 2)
MGAM = 30  # 30..31: motor ZOH input column (2,)
MAVG = 32  # 32..34: mean rotor variable over a period = MAVG . (first stage, speed, u)
PA = 35  # rotor curve a [N*m/MU^2]
PB = 36  # rotor curve b [N*m/MU]
TAU_G = 37  # gravity amplitude (elevation row) [N*m]
G_OFF = 38  # rad: kernel angle = user angle + offset
VISC = 39  # N*m*s/rad
COUL = 40  # N*m
INV_VC = 41  # 1/v_coulomb [s/rad]
GYRO = 42  # gyroscopic coefficient (elevation row)
GYRO_TQ = 43  # 1: gyroscopic torque on the rotor torque (TRMS), 0: on the rotor speed (CE 150)
CENTRI = 44  # centrifugal coefficient (elevation row) [kg*m]
REAC_K = 45  # reaction gain (azimuth row)
REAC_R = 46  # Tz/Tp
REAC_E = 47  # exp(-Ts/Tp)
REAC_ROT = 48  # 1: reaction driven by the rotor variable w1 (TRMS), 0: by u1 (CE 150)
C_GRAV = 49  # 1: compensate gravity
C_FRIC = 50  # 1: compensate viscous and Coulomb friction
C_COUP = 51  # 1: compensate gyroscopic, centrifugal and reaction torques
MINV = 52  # 1: the law inverts the motor through its model and outputs voltages (motor_inversion = "model")
MT_G = 53  # T_m / T_c of the model inversion
MGAIN = 54  # motor static gain [rotor variable / MU]
MSIGN = 55  # 1: signed rotor
MORD = 56  # motor order (0, 1, 2)
CINT = 57  # 1: conditional integrator (frozen while |sigma| > Phi as well)
FREF = 58  # 1: friction compensated at the reference rate
C_DIST = 59  # share g_d of the observer's disturbance estimate d fed forward (0 = off)
REAC_F = 60  # exp(-Ts/T_f): first-order low-pass of u1 before the reaction model (azimuth row; 0 = none)
CMD_F = 61  # exp(-Ts/T_cmd): first-order low-pass of the torque demand (0 = none)
AX4 = 62  # 62..64: observer Ad[0..2, 3], the disturbance rate's column (observer_order = 4; else 0)
LG4 = 65  # observer gain of the disturbance rate (observer_order = 4; else 0)
INV_VS = 66  # 1/v_s [s/rad]: Coulomb smoothing of the friction compensation at the reference rate
FFB = 67  # k_f [1/s]: friction compensated at the demanded rate r' - k_f (q_hat - r)
NP = 68

# state columns
(
    VF1,  # velocity filter: filtered angle [rad]
    VF2,  # velocity filter: rate [rad/s]
    IE,  # integral of e [rad*s]
    QH,  # observer: angle [rad]
    VH,  # observer: rate [rad/s]
    DH,  # observer: disturbance torque [N*m]
    WA,  # motor model, first lag stage [rotor variable]
    WM,  # motor model, rotor variable (speed)
    ZR,  # reaction-torque filter state (azimuth row)
    TK,  # modelled torques but the rotor's and the disturbance d, at the last estimates [N*m]
    KG,  # its gravity part
    KF,  # its friction part
    KC,  # its coupling part
    RU,  # low-passed u1 driving the reaction model (azimuth row)
    TF,  # low-passed torque demand [N*m]
    D1H,  # observer: disturbance rate [N*m/s] (observer_order = 4)
    NS,
) = range(17)


@dataclass(frozen=True)
class RicIsmcAwareConfig:
    """Actuator-aware RIC-based I-SMC (``kind = "ric-ismc-aware"``); pairs are (elevation, azimuth)."""

    kind: str = param("ric-ismc-aware", doc="control law", choices=("ric-ismc-aware",))
    Lambda: Pair = param((2.5, 2.0), "1/s", 0.01, 100.0, "surface gain Lambda")
    lambda1: Pair = param((0.4, 0.7), "1/s", 0.0, 100.0, "RIC gain, eta1 = a_n lambda1")
    lambda2: Pair = param((0.2, 0.5), "rad/s^2", 0.0, 100.0, "switching gain, eta2 = a_n lambda2")
    k: float = param(0.0, "", 0.0, 0.99, "k of (27); gains are divided by (1 - k)")
    boundary_layer: Pair = param((0.4, 0.2), "rad/s", 0.0, 100.0, "Phi of sat(sigma/Phi); 0 = sgn")
    anti_windup: bool = param(True, doc="conditional integration while saturated")
    estimator: str = param("observer", doc="rate estimate: model-based observer, or the filtered derivative",
                           choices=("observer", "filter"))  # fmt: skip
    observer_order: tuple[int, int] = param((3, 3), "", 3, 4, "observer states per axis: 3 = (q, q', d) with a "
                                "constant-in-the-mean d; "
                                "4 = (q, q', d, d') with a ramp model of d (its lag to a slowly varying torque is "
                                "then of second order in omega/omega_o)")  # fmt: skip
    observer_bandwidth: Pair = param((15.0, 10.0), "rad/s", 0.1, 500.0, "triple observer pole omega_o")
    velocity_cutoff: Pair = param((40.0, 40.0), "rad/s", 0.1, 1e4, "velocity filter natural frequency (filter)")
    velocity_damping: float = param(0.8, "", 0.1, 2.0, "velocity filter damping ratio (filter)")
    compensate_gravity: bool = param(True, doc="nominal gravity torque in the equivalent control")
    compensate_friction: bool = param(True, doc="nominal viscous and Coulomb friction in the equivalent control")
    compensate_coupling: bool = param(True, doc="nominal gyroscopic, centrifugal and reaction torques")
    lead_stages: tuple[int, int] = param((2, 1), "", 0, 2, "inverse-motor lead stages of the actuator stage")
    lead_tc: Pair = param((0.05, 0.1), "s", 1e-3, 10.0, "fast pole T_c of each lead stage")
    preload_integrator: bool = param(True, doc="bumpless start: preload the integral with the residual trim torque")
    motor_inversion: str = param("lead", doc="lead: the actuator stage's inverse-motor lead on the nominal T; "
                                 "model: the law inverts the motor through its model run on the applied voltage "
                                 "and outputs voltages", choices=("lead", "model"))  # fmt: skip
    motor_tc: Pair = param((0.1, 0.1), "s", 1e-3, 10.0, "closed-loop time constant T_c of the model inversion "
                           "(motor_inversion = model)")  # fmt: skip
    integrator: str = param("saturation", doc="saturation: frozen while the input saturates in the direction e "
                            "pushes; conditional: also frozen while |sigma| > Phi (reaching phase)",
                            choices=("saturation", "conditional"))  # fmt: skip
    disturbance_gain: Pair = param((0.0, 0.0), "", 0.0, 1.0, "share g_d of the observer's lumped disturbance "
                                   "estimate d fed forward, tau += -g_d d (estimator = observer); 0 = off")  # fmt: skip
    reaction_filter_tc: float = param(0.0, "s", 0.0, 10.0, "time constant of the low-pass on u1 before the "
                                      "reaction-torque model; 0 = u1 as applied")  # fmt: skip
    command_filter_tc: Pair = param((0.0, 0.0), "s", 0.0, 1.0, "time constant of a first-order low-pass "
                                    "on the torque demand (noise out of the voltages); 0 = none")  # fmt: skip
    friction_rate: str = param("estimate", doc="rate the friction compensation is evaluated at: the observer's "
                               "estimate or the reference rate", choices=("estimate", "reference"))  # fmt: skip
    friction_smoothing: Pair = param((0.0, 0.0), "rad/s", 0.0, 10.0, "friction_rate = reference: the Coulomb "
                                     "term compensated as C tanh(r'/v_s); a v_s wider than the model's v_coulomb "
                                     "spreads the torque step at each reversal of the reference over a longer "
                                     "time (less voltage above 5 Hz); 0 = the model's v_coulomb")  # fmt: skip
    friction_feedback: Pair = param((0.0, 0.0), "1/s", 0.0, 100.0, "friction_rate = reference: the friction "
                                    "compensation is evaluated at the demanded rate r' - k_f (q_hat - r) instead of "
                                    "r', so that near standstill it pushes the axis towards the reference instead "
                                    "of leaving the Coulomb friction to the slow integral; 0 = r'")  # fmt: skip


@njit(inline="always")
def _prop(a, b, w):
    return a * w * abs(w) + b * w


@njit(inline="always")
def _known_torques(P, S, r_in):
    """Modelled torques at the current estimates into S: gravity (KG), friction (KF), coupling (KC), and their sum
    TK (every modelled torque but the rotor's own).

    Elevation (row 0) and azimuth (row 1), nominal model of :class:`ricsmc.plants.NominalModel` [N*m]."""
    v0, v1 = S[0, VH], S[1, VH]
    w0 = S[0, WM]
    ang = S[0, QH] + P[0, G_OFF]  # kernel angle (CE 150: from the vertical)
    sa, ca = math.sin(ang), math.cos(ang)
    prop0 = _prop(P[0, PA], P[0, PB], w0)  # (48)
    S[0, KG] = -P[0, TAU_G] * sa  # (42)
    S[0, KF] = -(P[0, COUL] * math.tanh(v0 * P[0, INV_VC]) + P[0, VISC] * v0)  # (41)
    g_in = prop0 if P[0, GYRO_TQ] > 0.5 else w0
    S[0, KC] = -P[0, GYRO] * g_in * v1 * ca + P[0, CENTRI] * v1 * v1 * sa * ca  # (43), (40)
    S[1, KG] = 0.0
    S[1, KF] = -(P[1, COUL] * math.tanh(v1 * P[1, INV_VC]) + P[1, VISC] * v1)  # (45)
    ratio = P[1, REAC_R]
    S[1, KC] = -P[1, REAC_K] * (ratio * r_in + (1.0 - ratio) * S[1, ZR])  # (49)
    S[0, TK] = S[0, KG] + S[0, KF] + S[0, KC]
    S[1, TK] = S[1, KF] + S[1, KC]


@njit(inline="always")
def _observe(P, S, i, y, tau_prev):
    """Predict with the last period's known torque, correct with the angle ``y``."""
    q, v, d, d1 = S[i, QH], S[i, VH], S[i, DH], S[i, D1H]
    qp = P[i, AD + 0] * q + P[i, AD + 1] * v + P[i, AD + 2] * d + P[i, BD + 0] * tau_prev + P[i, AX4 + 0] * d1
    vp = P[i, AD + 3] * q + P[i, AD + 4] * v + P[i, AD + 5] * d + P[i, BD + 1] * tau_prev + P[i, AX4 + 1] * d1
    dp = P[i, AD + 6] * q + P[i, AD + 7] * v + P[i, AD + 8] * d + P[i, BD + 2] * tau_prev + P[i, AX4 + 2] * d1
    innov = y - qp
    S[i, QH] = qp + P[i, LG + 0] * innov
    S[i, VH] = vp + P[i, LG + 1] * innov
    S[i, DH] = dp + P[i, LG + 2] * innov
    S[i, D1H] = d1 + P[i, LG4] * innov


@njit(inline="always")
def _invert_motor(P, S, i, tau):
    """Voltage that drives the motor model from its present state towards the rotor variable of ``tau``.

    w_d = inverse rotor curve of tau; with g = T_m/T_c, order 2:  wa_d = wm + g (w_d - wm),
    u = (wa + g (wa_d - wa)) / gain  (each lag stage closed at 1/T_c on the model's states); order 1:
    u = (wm + g (w_d - wm)) / gain; order 0: u = w_d / gain. The model runs on the applied (saturated)
    voltage, so the inversion never winds up.
    """
    w_d = inverse_propeller(tau, P[i, PA], P[i, PB], P[i, MSIGN])
    g = P[i, MT_G]
    order = P[i, MORD]
    wa, wm = S[i, WA], S[i, WM]
    if order > 1.5:
        wa_d = wm + g * (w_d - wm)
        w = wa + g * (wa_d - wa)
    elif order > 0.5:
        w = wm + g * (w_d - wm)
    else:
        w = w_d
    return w / P[i, MGAIN]


@njit
def step(P, S, t, y, r, fb, cmd, diag):
    """Step contract of :mod:`ricsmc.laws._spec`: torques of both axes into ``cmd``."""
    obs = P[0, OBS] > 0.5
    if obs:
        # rotor models advanced over the last period with the voltages the actuator applied
        u_prev0 = fb[0, FB_U]
        S[1, RU] = P[1, REAC_F] * S[1, RU] + (1.0 - P[1, REAC_F]) * u_prev0
        r_in = S[0, WM] if P[1, REAC_ROT] > 0.5 else S[1, RU]
        S[1, ZR] = P[1, REAC_E] * S[1, ZR] + (1.0 - P[1, REAC_E]) * r_in
        for i in range(2):
            u_prev = fb[i, FB_U]
            wa, wm = S[i, WA], S[i, WM]
            w_mean = P[i, MAVG + 0] * wa + P[i, MAVG + 1] * wm + P[i, MAVG + 2] * u_prev
            S[i, WA] = P[i, MPHI + 0] * wa + P[i, MPHI + 1] * wm + P[i, MGAM + 0] * u_prev
            S[i, WM] = P[i, MPHI + 2] * wa + P[i, MPHI + 3] * wm + P[i, MGAM + 1] * u_prev
            # torque over the last period: the rotor's at its mean speed plus the rest at the period's start
            tau_prev = S[i, TK] + _prop(P[i, PA], P[i, PB], w_mean)
            _observe(P, S, i, y[i], tau_prev)
        r_in = S[0, WM] if P[1, REAC_ROT] > 0.5 else S[1, RU]
        _known_torques(P, S, r_in)
    for i in range(2):
        ts, a_n, lam, k = P[i, TS], P[i, A_N], P[i, LAM], P[i, KK]
        if obs:
            q = S[i, QH]
            rate = S[i, VH]
            fric = S[i, KF]
            if P[i, FREF] > 0.5:  # friction (41), (45) at the demanded rate: smooth, low-noise
                vr = r[i, 1] - P[i, FFB] * (q - r[i, 0])
                fric = -(P[i, COUL] * math.tanh(vr * P[i, INV_VS]) + P[i, VISC] * vr)
            comp = -(P[i, C_GRAV] * S[i, KG] + P[i, C_FRIC] * fric + P[i, C_COUP] * S[i, KC])
            comp -= P[i, C_DIST] * S[i, DH]
        else:
            S[i, VF1], S[i, VF2] = velocity_filter_update(S[i, VF1], S[i, VF2], y[i], P[i, WF], P[i, ZF], ts)
            q = y[i]
            rate = S[i, VF2]
            comp = 0.0
        e = q - r[i, 0]  # (3)
        de = rate - r[i, 1]
        sigma = sliding_variable(e, de, S[i, IE], lam)  # (5)
        tau_eq = a_n * (r[i, 2] - 2.0 * lam * de - lam * lam * e)  # (9)
        tau_dhat = -P[i, ETA1] / (1.0 - k) * sigma  # (30)
        tau_v = -P[i, ETA2] / (1.0 - k) * switching(sigma, P[i, PHI_BL])  # (31)
        tau = tau_eq + comp + tau_dhat + tau_v  # (12)
        side = fb[i, FB_SIDE]
        frozen = P[i, AW] > 0.5 and ((side > 0.5 and e < 0.0) or (side < -0.5 and e > 0.0))
        if P[i, CINT] > 0.5 and abs(sigma) > P[i, PHI_BL]:
            frozen = True
        if not frozen:
            S[i, IE] += ts * e
        if P[i, CMD_F] > 0.0:
            S[i, TF] = P[i, CMD_F] * S[i, TF] + (1.0 - P[i, CMD_F]) * tau
            tau = S[i, TF]
        cmd[i] = _invert_motor(P, S, i, tau) if P[i, MINV] > 0.5 else tau
        diag[i, D_SIGMA] = sigma
        diag[i, D_DHAT] = tau_dhat
        diag[i, D_TAU] = tau
        diag[i, D_RATE] = rate


def _axis_params(p: np.ndarray, i: int, cfg: RicIsmcAwareConfig, nom: Any, ts: float, obs: bool) -> None:
    """Row ``i`` of P: gains, estimator, motor model and compensation switches of one axis."""
    a_n = nom.inertia[i]
    p[TS], p[A_N], p[LAM] = ts, a_n, cfg.Lambda[i]
    p[ETA1], p[ETA2] = a_n * cfg.lambda1[i], a_n * cfg.lambda2[i]
    p[KK], p[PHI_BL] = cfg.k, cfg.boundary_layer[i]
    p[WF], p[ZF] = cfg.velocity_cutoff[i], cfg.velocity_damping
    p[AW] = 1.0 if cfg.anti_windup else 0.0
    p[OBS] = 1.0 if obs else 0.0
    ad, bd = observer_model(a_n, ts)
    p[AD : AD + 9], p[BD : BD + 3] = ad.ravel(), bd
    if obs and cfg.observer_order[i] == 4:
        ad4, _ = observer_model(a_n, ts, 4)
        p[AD : AD + 9] = ad4[:3, :3].ravel()
        p[AX4 : AX4 + 3] = ad4[:3, 3]
        gain = observer_gain(ad4, cfg.observer_bandwidth[i], ts)
        p[LG : LG + 3], p[LG4] = gain[:3], gain[3]
    elif obs:
        p[LG : LG + 3] = observer_gain(ad, cfg.observer_bandwidth[i], ts)
    phi, gam, avg = motor_zoh(nom.motor_order[i], nom.motor_T[i], nom.motor_gain[i], ts)
    p[MPHI : MPHI + 4], p[MGAM : MGAM + 2], p[MAVG : MAVG + 3] = phi.ravel(), gam, avg
    p[PA], p[PB] = nom.prop_a[i], nom.prop_b[i]
    p[VISC], p[COUL], p[INV_VC] = nom.viscous[i], nom.coulomb[i], 1.0 / nom.v_coulomb
    p[C_GRAV] = 1.0 if cfg.compensate_gravity else 0.0
    p[C_FRIC] = 1.0 if cfg.compensate_friction else 0.0
    p[C_COUP] = 1.0 if cfg.compensate_coupling else 0.0
    p[MINV] = 1.0 if cfg.motor_inversion == "model" else 0.0
    p[MT_G] = nom.motor_T[i] / cfg.motor_tc[i]
    p[MGAIN], p[MSIGN], p[MORD] = nom.motor_gain[i], 1.0 if nom.prop_signed[i] else 0.0, nom.motor_order[i]
    p[CINT] = 1.0 if cfg.integrator == "conditional" else 0.0
    p[FREF] = 1.0 if cfg.friction_rate == "reference" else 0.0
    vs = cfg.friction_smoothing[i]
    p[INV_VS] = 1.0 / vs if vs > 0.0 else 1.0 / nom.v_coulomb
    p[FFB] = cfg.friction_feedback[i]
    p[C_DIST] = cfg.disturbance_gain[i]
    tcf = cfg.command_filter_tc[i]
    p[CMD_F] = math.exp(-ts / tcf) if tcf > 0.0 else 0.0


def _coupling_params(P: np.ndarray, cfg: RicIsmcAwareConfig, nom: Any, ts: float) -> None:
    """The known-torque model: gravity on the elevation row, gyroscopic, centrifugal and reaction terms."""
    P[0, TAU_G], P[0, G_OFF] = nom.tau_g, nom.gravity_offset
    P[1, G_OFF] = nom.gravity_offset
    P[0, GYRO], P[0, GYRO_TQ], P[0, CENTRI] = nom.gyro, 1.0 if nom.gyro_from_torque else 0.0, nom.centrifugal
    P[1, REAC_K] = nom.reaction_K
    P[1, REAC_R] = nom.reaction_Tz / nom.reaction_Tp
    P[1, REAC_E] = math.exp(-ts / nom.reaction_Tp)
    P[1, REAC_ROT] = 1.0 if nom.reaction_from_rotor else 0.0
    P[1, REAC_F] = math.exp(-ts / cfg.reaction_filter_tc) if cfg.reaction_filter_tc > 0.0 else 0.0


def _start_state(P: np.ndarray, cfg: RicIsmcAwareConfig, model: DesignModel, obs: bool) -> np.ndarray:
    """S at the start: observer at the measured angles and at rest, rotor models at the applied inputs' steady
    state, the modelled torques at rest, and (``preload_integrator``) the integral that delivers the trim."""
    nom = model.nominal
    S = np.zeros((2, NS))
    w0 = [model.u0[i] * nom.motor_gain[i] for i in range(2)]
    for i in range(2):
        S[i, VF1] = S[i, QH] = model.y0[i]
        S[i, WA] = S[i, WM] = w0[i]
    r_in = w0[0] if nom.reaction_from_rotor else model.u0[0]
    S[1, ZR] = r_in
    S[1, RU] = model.u0[0]
    for i in range(2):
        S[i, TF] = nom.prop(i, w0[i])  # the torque applied at the start
    # the modelled torques at rest: gravity on the elevation, the steady reaction torque on the azimuth
    S[0, KG] = -nom.gravity(model.y0[0])
    S[1, KC] = -nom.reaction_K * r_in
    S[0, TK] = S[0, KG]
    S[1, TK] = S[1, KC]
    if cfg.preload_integrator:
        for i in range(2):
            # at e = de = 0: comp + (-eta1 sigma - eta2 sw(sigma))/(1-k) must deliver the applied trim torque
            comp = 0.0
            if obs:
                comp = -(P[i, C_GRAV] * S[i, KG] + P[i, C_FRIC] * S[i, KF] + P[i, C_COUP] * S[i, KC])
            tau0 = nom.prop(i, w0[i])
            if P[i, ETA1] > 0.0:
                target = (tau0 - comp) * (1.0 - cfg.k)
                S[i, IE] = preload_sigma(-target, P[i, ETA1], P[i, ETA2], P[i, PHI_BL]) / P[i, LAM] ** 2
    return S


def design(cfg: RicIsmcAwareConfig, model: DesignModel, ts: float,
           path: str = "controllers.ric-ismc-aware") -> Design:  # fmt: skip
    """Parameters (2, NP) and state (2, NS) on the nominal model (see the module docstring)."""
    obs = cfg.estimator == "observer"
    if not obs:
        check_velocity_filter(path, cfg.velocity_cutoff, cfg.velocity_damping, ts)
    for i, ax in enumerate(("elevation", "azimuth")):
        if obs and cfg.observer_bandwidth[i] * ts >= 1.0:
            raise ConfigError(f"{path}.observer_bandwidth[{i}] ({ax}) must be < 1/Ts = {1 / ts:g} rad/s, got "
                              f"{cfg.observer_bandwidth[i]:g}")  # fmt: skip
    if cfg.motor_inversion == "model" and not obs:
        raise ConfigError(f"{path}.motor_inversion = 'model' needs estimator = 'observer' (the motor model is "
                          f"the observer's)")  # fmt: skip
    P = np.zeros((2, NP))
    for i in range(2):
        _axis_params(P[i], i, cfg, model.nominal, ts, obs)
    _coupling_params(P, cfg, model.nominal, ts)
    S = _start_state(P, cfg, model, obs)
    if cfg.motor_inversion == "model":
        act = ActuatorDesign("voltage")
    else:
        act = ActuatorDesign("torque", cfg.lead_stages, cfg.lead_tc)
    info = {"eta1": P[:, ETA1].tolist(), "eta2": P[:, ETA2].tolist(), "sigma_band": sliding_band(cfg, ts),
            "observer_gain": P[:, LG : LG + 3].tolist() if obs else None}  # fmt: skip
    return Design(P, S, act, info)


LAW = Law(
    kind="ric-ismc-aware",
    summary="actuator-aware RIC-based I-SMC: law (50) with model compensation, a model-based observer and the "
    "actuator stage",
    config=RicIsmcAwareConfig,
    design=design,
    step=step,
    compiled=True,
    module=__name__,
    reference="paper (50) extended; docs/control_law.md",
    tunable=(
        Tunable("Lambda", 0, 0.5, 6.0),
        Tunable("Lambda", 1, 0.5, 6.0),
        Tunable("lambda1", 0, 0.05, 5.0),
        Tunable("lambda1", 1, 0.05, 5.0),
        Tunable("lambda2", 0, 0.05, 3.0),
        Tunable("lambda2", 1, 0.05, 3.0),
        Tunable("boundary_layer", 0, 0.05, 2.0),
        Tunable("boundary_layer", 1, 0.05, 2.0),
        Tunable("observer_bandwidth", 0, 2.0, 40.0),
        Tunable("observer_bandwidth", 1, 2.0, 40.0),
        Tunable("lead_tc", 0, 0.02, 0.3),
        Tunable("lead_tc", 1, 0.02, 0.3),
    ),
)
