"""Law ``pid``: PID per axis with a filtered derivative, back-calculation anti-windup and model feed-forward.

Per axis, with e = q - q_ref and the shaft torque as output (the actuator stage inverts the rotor curve and,
optionally, part of the motor lag)::

    tau_fb = -(Kp e + Ki int e + Kd (v_hat - q'_ref)),   v_hat = wf^2 s/(s^2 + 2 zf wf s + wf^2) q
    tau_ff = a q''_ref + b q'_ref + tau_g sin(q_g + offset)  |  + K (Tz s + 1)/(Tp s + 1) r      (model)
    tau    = tau_ff + tau_fb

q_g is the reference elevation (``gravity = "reference"``, a feed-forward) or the measured one
(``"measured"``, a compensation that removes the gravity stiffness from the loop); r is the reaction input
(:mod:`ricsmc.laws._baseline`). The derivative is the project's filtered derivative
(:mod:`ricsmc.synthesis.estimator`) of the measured angle; the reference rate is exact.

**Gains by pole placement** on the axis linearised at rest at the design elevation psi_d
(:func:`ricsmc.laws._baseline.axis_bodies`: a q'' + b q' + k q = tau from :func:`ricsmc.linearize.linearize`;
with ``gravity = "measured"`` the compensation's own stiffness tau_g cos(psi_d + offset) is taken off k).
The error loop a s^3 + (b + Kd) s^2 + (k + Kp) s + Ki = 0 gets the configured poles
(s^2 + 2 zeta w s + w^2)(s + r_i w) exactly by matching coefficients::

    Kd = a (2 zeta + r_i) w - b,   Kp = a (1 + 2 zeta r_i) w^2 - k,   Ki = a r_i w^3

The derivative filter (wf) and the motor lag are not in this model: the actuator stage's inverse-motor lead
``lead_stages`` cancels the lag up to its fast pole 1/T_c; the margins with both are those of
:func:`ricsmc.analysis.loop.loop_analysis` (docs/baselines.md). The poles (s + Lambda)^2 (s + lambda1) of
the linear part of the paper's law (50) are one choice: zeta = 1, w = Lambda, r_i = lambda1 / Lambda.

**Anti-windup** by back-calculation: int e integrates, besides e, the saturation excess of the last period
(tau_cmd - tau_applied)/(Ki Tt), tau_applied = the actuator feedback ``fb[i, FB_TAU]``; Tt = sqrt(Ti Td)
(Ti = Kp/Ki, Td = Kd/Kp; Astrom & Hagglund) unless configured. **Bumpless start**: the integral is preloaded
so that tau equals the trim torque of the applied inputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .._config import ConfigError, param
from ..actuator import FB_TAU, ActuatorDesign
from ..synthesis.estimator import velocity_filter_update
from ._baseline import NF, NFS, axis_bodies, closed_loop_poles, ff_advance, ff_design, ff_gravity, ff_reaction
from ._common import AXES, check_velocity_filter
from ._spec import D_DHAT, D_RATE, D_SIGMA, D_TAU, Design, DesignModel, Law, Tunable

__all__ = ["PidConfig", "design", "step", "axis_torque", "pid_gains", "LAW"]

Pair = tuple[float, float]

# parameter columns (one row per axis)
(
    TS,  # s
    KP,  # N*m/rad
    KI,  # N*m/(rad*s)
    KD,  # N*m*s/rad
    WF,  # derivative (velocity) filter natural frequency [rad/s]
    ZF,  # its damping [-]
    INV_TT,  # 1/Tt of the back-calculation [1/s]; 0 = no anti-windup
    A_FF,  # inertia of the reference feed-forward [kg*m^2] (0 = off)
    B_FF,  # viscous coefficient of the reference feed-forward [N*m*s/rad]
    G_MEAS,  # 1: gravity at the measured elevation, 0: at the reference
    FP,  # 10..22: model feed-forward block (ricsmc.laws._baseline)
) = range(11)
NP = FP + NF

# state columns
(
    VF1,  # velocity filter: filtered angle [rad]
    VF2,  # velocity filter: rate estimate [rad/s]
    IE,  # integral of e [rad*s]
    TAU_PREV,  # torque commanded last period [N*m]
    FS,  # 4..6: model feed-forward state block
) = range(5)
NS = FS + NFS


@dataclass(frozen=True)
class PidConfig:
    """PID per axis (``kind = "pid"``); pairs are (elevation, azimuth)."""

    kind: str = param("pid", doc="control law", choices=("pid",))
    omega: Pair = param((2.5, 2.0), "rad/s", 0.01, 200.0, "natural frequency w of the dominant closed-loop pair")
    zeta: Pair = param((1.0, 1.0), "", 0.05, 5.0, "damping of the dominant pair (>= 1: two real poles)")
    integral_pole: Pair = param((0.3, 0.3), "", 0.001, 100.0, "third closed-loop pole at -r_i w (ratio r_i)")
    design_psi_deg: float = param(0.0, "deg", -180.0, 180.0, "elevation of the linearisation (user frame)")
    velocity_cutoff: Pair = param((25.0, 12.0), "rad/s", 0.1, 1e4, "derivative filter natural frequency wf")
    velocity_damping: float = param(0.8, "", 0.1, 2.0, "derivative filter damping ratio")
    feedforward_reference: bool = param(True, doc="a q''_ref + b q'_ref of the linearised axis in the torque")
    gravity: str = param("measured", doc="nominal gravity torque at the measured or the reference elevation, or off",
                         choices=("measured", "reference", "off"))  # fmt: skip
    feedforward_reaction: bool = param(True, doc="nominal main-rotor reaction torque (49) on the azimuth")
    anti_windup: bool = param(True, doc="back-calculation from the actuator's applied torque")
    tracking_time: Pair = param((0.0, 0.0), "s", 0.0, 100.0, "back-calculation Tt; 0 = sqrt(Ti Td)")
    lead_stages: tuple[int, int] = param((2, 2), "", 0, 2, "inverse-motor lead stages of the actuator stage")
    lead_tc: Pair = param((0.05, 0.1), "s", 1e-3, 10.0, "fast pole T_c of each lead stage")
    preload_integrator: bool = param(True, doc="bumpless start: preload the integral with the trim torque")


def pid_gains(a: float, b: float, k: float, poles: np.ndarray) -> tuple[float, float, float]:
    """(Kp, Ki, Kd) giving a s^3 + (b + Kd) s^2 + (k + Kp) s + Ki the three ``poles`` (module docstring)."""
    c = np.real(np.poly(poles))  # s^3 + c2 s^2 + c1 s + c0
    c2, c1, c0 = (float(v) for v in c[1:])
    return a * c1 - k, a * c0, a * c2 - b


def design(cfg: PidConfig, model: DesignModel, ts: float, path: str = "controllers.pid") -> Design:
    """Gains by pole placement on the axes linearised at ``design_psi_deg`` (module docstring)."""
    check_velocity_filter(path, cfg.velocity_cutoff, cfg.velocity_damping, ts)
    psi_d = math.radians(cfg.design_psi_deg)
    bodies = axis_bodies(model, psi_d, f"{path}.design_psi_deg")
    nom = model.nominal
    P = np.zeros((2, NP))
    S = np.zeros((2, NS))
    info: dict[str, list] = {"poles": [], "gains": [], "body": []}
    for i, ax in enumerate(AXES):
        a, b, k = bodies[i]
        if i == 0 and cfg.gravity == "measured":
            k -= nom.tau_g * math.cos(psi_d + nom.gravity_offset)  # the compensation's stiffness
        poles = closed_loop_poles(cfg.omega[i], cfg.zeta[i], cfg.integral_pole[i])
        kp, ki, kd = pid_gains(a, b, k, poles)
        if kp <= 0.0 or kd <= 0.0:
            raise ConfigError(
                f"{path}.omega[{i}] ({ax}) = {cfg.omega[i]:g} rad/s gives Kp = {kp:.3g}, Kd = {kd:.3g}: the poles "
                f"must be faster than the axis' own (stiffness k = {k:.3g} N*m/rad, damping b = {b:.3g} N*m*s/rad)"
            )
        tt = cfg.tracking_time[i] if cfg.tracking_time[i] > 0.0 else math.sqrt(kd / ki)
        p = P[i]
        p[TS], p[KP], p[KI], p[KD] = ts, kp, ki, kd
        p[WF], p[ZF] = cfg.velocity_cutoff[i], cfg.velocity_damping
        p[INV_TT] = 1.0 / tt if cfg.anti_windup else 0.0
        if cfg.feedforward_reference:
            p[A_FF], p[B_FF] = a, b
        S[i, VF1] = model.y0[i]
        info["body"].append({"a": a, "b": b, "k": k})
        info["poles"].append([[z.real, z.imag] for z in poles])
        info["gains"].append({"Kp": kp, "Ki": ki, "Kd": kd, "Tt": tt})
    P[0, G_MEAS] = 1.0 if cfg.gravity == "measured" else 0.0
    ff_design(P, S, FP, FS, model, ts, (cfg.gravity != "off", cfg.feedforward_reaction))
    for i in range(2):
        tau0 = nom.prop(i, model.u0[i] * nom.motor_gain[i])  # torque of the applied inputs
        ff0 = nom.gravity(model.y0[0]) if (i == 0 and cfg.gravity != "off") else 0.0
        if i == 1 and cfg.feedforward_reaction:
            ff0 = nom.reaction_K * S[1, FS + 2]  # the reaction filter at its steady state
        S[i, TAU_PREV] = tau0
        if cfg.preload_integrator:
            S[i, IE] = -(tau0 - ff0) / P[i, KI]  # tau = ff0 - Ki int e = tau0 at e = 0
    return Design(P, S, ActuatorDesign("torque", cfg.lead_stages, cfg.lead_tc), info)


@njit(inline="always")
def axis_torque(P, S, i, y, q_ref, dq_ref, ddq_ref, fb, ff, diag):
    """Torque of axis ``i`` [N*m] given its model feed-forward ``ff``; updates ``S[i]`` (indexed in place)."""
    ts = P[i, TS]  # s
    kp = P[i, KP]  # N*m/rad
    ki = P[i, KI]  # N*m/(rad*s)
    kd = P[i, KD]  # N*m*s/rad
    S[i, VF1], S[i, VF2] = velocity_filter_update(S[i, VF1], S[i, VF2], y, P[i, WF], P[i, ZF], ts)
    e = y - q_ref  # rad
    de = S[i, VF2] - dq_ref  # rad/s
    tau_ff = P[i, A_FF] * ddq_ref + P[i, B_FF] * dq_ref + ff  # reference and model feed-forward
    tau = tau_ff - (kp * e + ki * S[i, IE] + kd * de)  # PID
    # back-calculation: the last period's excess over the applied torque unwinds the integral
    excess = S[i, TAU_PREV] - fb[i, FB_TAU]  # N*m
    S[i, IE] += ts * (e + P[i, INV_TT] * excess / ki)
    S[i, TAU_PREV] = tau
    diag[i, D_SIGMA] = e
    diag[i, D_DHAT] = ff
    diag[i, D_TAU] = tau
    diag[i, D_RATE] = S[i, VF2]
    return tau


@njit
def step(P, S, t, y, r, fb, cmd, diag):
    """Step contract of :mod:`ricsmc.laws._spec`: torques of both axes into ``cmd``."""
    ff_advance(P, S, FP, FS, fb)
    q_g = y[0] if P[0, G_MEAS] > 0.5 else r[0, 0]  # elevation of the gravity term
    ff0 = ff_gravity(P, FP, q_g)
    ff1 = ff_reaction(P, S, FP, FS, fb)
    cmd[0] = axis_torque(P, S, 0, y[0], r[0, 0], r[0, 1], r[0, 2], fb, ff0, diag)
    cmd[1] = axis_torque(P, S, 1, y[1], r[1, 0], r[1, 1], r[1, 2], fb, ff1, diag)


LAW = Law(
    kind="pid",
    summary="PID per axis, gains by pole placement on the linearised axis, filtered derivative, back-calculation "
    "anti-windup, gravity and reaction feed-forward",
    config=PidConfig,
    design=design,
    step=step,
    compiled=True,
    module=__name__,
    reference="paper refs. [9]-[11] (PID on the CE 150); Humusoft CE 150 manual, PID design; docs/baselines.md",
    tunable=(
        Tunable("omega", 0, 0.5, 8.0),
        Tunable("omega", 1, 0.5, 8.0),
        Tunable("zeta", 0, 0.5, 2.0),
        Tunable("zeta", 1, 0.5, 2.0),
        Tunable("integral_pole", 0, 0.05, 2.0),
        Tunable("integral_pole", 1, 0.05, 2.0),
        Tunable("velocity_cutoff", 0, 5.0, 100.0),
        Tunable("velocity_cutoff", 1, 5.0, 100.0),
        Tunable("lead_tc", 0, 0.02, 0.3),
        Tunable("lead_tc", 1, 0.02, 0.3),
    ),
)
