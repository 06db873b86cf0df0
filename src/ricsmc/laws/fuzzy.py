"""Law ``fuzzy``: fuzzy PD + I per axis (zero-order Takagi-Sugeno), with the PID's model feed-forward.

Per axis, with e = q - q_ref and e' = v_hat - q'_ref (filtered derivative, :mod:`ricsmc.synthesis.estimator`)::

    x = e / E,  y = e' / E'                            normalised inputs, clipped to [-1, 1]
    tau = tau_ff - U F(x, y) - Ki int e                fuzzy PD plus a linear integral

**Rule base** (docs/baselines.md has it as a table). Each input has seven triangular membership functions
NB, NM, NS, ZE, PS, PM, PB centred at -1, -2/3, ..., 1 (a partition of unity; beyond +-1 the outer ones
hold); rule (i, j), i, j in -3..3, reads "IF x is A_i AND y is B_j THEN F = L_{sat(i + j)}" with the output
singletons L_{-3..3} = (-1, -0.8, -0.5, 0, 0.5, 0.8, 1) and sat clipping to -3..3 (a Macvicar-Whelan
table: the action grows with the error and its rate). Product AND and the weighted mean of the singletons
(zero-order Sugeno) make F, inside each cell of the grid, the bilinear interpolation of the rule table at
its four corners, since only two membership functions per input are non-zero there, with weights (1 - f)
and f, and the weights sum to one. That closed form is what the step evaluates: a 7 x 7 table lookup and
three multiplications per axis, no inference engine in the loop.

Properties by construction: F is odd, F(-x, -y) = -F(x, y) (L odd, grid symmetric), and non-decreasing in x
and in y (L non-decreasing, so is the table along rows and columns, and so is a bilinear interpolation of
it). Near the origin F = s0 (x + y) + O(x y) with s0 = 3 L_1 = 1.5: the fuzzy PD acts like a linear PD of
gains Kp = U s0 / E, Kd = U s0 / E' for small errors, with the gain falling to 3 (L_3 - L_2) / s0 = 0.4 of that
for large ones (where the actuator saturates anyway).

**Scaling gains** E, E', U and Ki are the configuration. Their design (docs/baselines.md): the linear
equivalent at the origin is made the PID's pole-placement gains (Kp, Kd, Ki), with E the error at which the
proportional action saturates; then U = Kp E / s0 and E' = Kp E / Kd.

Feed-forward, anti-windup (back-calculation from ``fb[i, FB_TAU]``, Tt = sqrt(Kd/Ki) of the linear
equivalent unless configured) and the bumpless start are those of :mod:`ricsmc.laws.pid`; the feed-forward's
inertia and damping come from the nominal model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .._config import param
from ..actuator import FB_TAU, ActuatorDesign
from ..synthesis.estimator import velocity_filter_update
from ._baseline import NF, NFS, ff_advance, ff_design, ff_gravity, ff_reaction
from ._common import check_velocity_filter
from ._spec import D_DHAT, D_RATE, D_SIGMA, D_TAU, Design, DesignModel, Law, Tunable

__all__ = ["FuzzyConfig", "design", "step", "surface", "rule_table", "LABELS", "SINGLETONS", "S0", "LAW"]

Pair = tuple[float, float]

LABELS = ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")
SINGLETONS = (-1.0, -0.8, -0.5, 0.0, 0.5, 0.8, 1.0)  # L_{-3..3}
N_MF = 7
S0 = 3.0 * SINGLETONS[4]  # slope of F along x (and y) at the origin

# parameter columns (one row per axis)
(
    TS,  # s
    INV_E,  # 1/E [1/rad]
    INV_DE,  # 1/E' [s/rad]
    U,  # output scale [N*m]
    KI,  # N*m/(rad*s)
    WF,  # velocity filter [rad/s]
    ZF,
    INV_TT,  # back-calculation 1/Tt [1/s]; 0 = off
    A_FF,  # kg*m^2
    B_FF,  # N*m*s/rad
    G_MEAS,  # 1: gravity at the measured elevation
    TAB,  # 11..59: rule table F_ij, row major (i: x label, j: y label)
) = range(12)
FP = TAB + N_MF * N_MF  # model feed-forward block
NP = FP + NF

# state columns
(
    VF1,
    VF2,
    IE,  # integral of e [rad*s]
    TAU_PREV,  # N*m
    FS,
) = range(5)
NS = FS + NFS


@dataclass(frozen=True)
class FuzzyConfig:
    """Fuzzy PD + I (``kind = "fuzzy"``); pairs are (elevation, azimuth)."""

    kind: str = param("fuzzy", doc="control law", choices=("fuzzy",))
    e_scale: Pair = param((0.17, 0.35), "rad", 1e-4, 10.0, "E: error at which the fuzzy input saturates")
    de_scale: Pair = param((0.3, 0.6), "rad/s", 1e-4, 100.0, "E': error rate at which the fuzzy input saturates")
    u_scale: Pair = param((0.003, 0.005), "N*m", 0.0, 10.0, "U: torque of the fuzzy part at F = 1")
    ki: Pair = param((0.004, 0.004), "N*m/(rad*s)", 0.0, 100.0, "integral gain Ki")
    velocity_cutoff: Pair = param((25.0, 25.0), "rad/s", 0.1, 1e4, "derivative filter natural frequency")
    velocity_damping: float = param(0.8, "", 0.1, 2.0, "derivative filter damping ratio")
    feedforward_reference: bool = param(True, doc="a_n q''_ref + B q'_ref of the nominal model in the torque")
    gravity: str = param("measured", doc="nominal gravity torque at the measured or the reference elevation, or off",
                         choices=("measured", "reference", "off"))  # fmt: skip
    feedforward_reaction: bool = param(True, doc="nominal main-rotor reaction torque (49) on the azimuth")
    anti_windup: bool = param(True, doc="back-calculation from the actuator's applied torque")
    tracking_time: Pair = param((0.0, 0.0), "s", 0.0, 100.0, "back-calculation Tt; 0 = sqrt(Kd/Ki), linear equivalent")
    lead_stages: tuple[int, int] = param((2, 2), "", 0, 2, "inverse-motor lead stages of the actuator stage")
    lead_tc: Pair = param((0.05, 0.1), "s", 1e-3, 10.0, "fast pole T_c of each lead stage")
    preload_integrator: bool = param(True, doc="bumpless start: preload the integral with the trim torque")


def rule_table() -> np.ndarray:
    """(7, 7) consequents F_ij = L_{sat(i + j)}, i (error) and j (error rate) from NB to PB."""
    idx = np.arange(N_MF) - 3
    k = np.clip(idx[:, None] + idx[None, :], -3, 3) + 3
    return np.asarray(SINGLETONS)[k]


def design(cfg: FuzzyConfig, model: DesignModel, ts: float, path: str = "controllers.fuzzy") -> Design:
    """Parameters (2, NP) and state (2, NS); the rule table is copied into each axis' row."""
    check_velocity_filter(path, cfg.velocity_cutoff, cfg.velocity_damping, ts)
    nom = model.nominal
    P = np.zeros((2, NP))
    S = np.zeros((2, NS))
    table = rule_table().ravel()
    info: dict[str, list] = {"linear_equivalent": []}
    for i in range(2):
        p = P[i]
        kp_eq = cfg.u_scale[i] * S0 / cfg.e_scale[i]
        kd_eq = cfg.u_scale[i] * S0 / cfg.de_scale[i]
        ki = cfg.ki[i]
        tt = cfg.tracking_time[i] if cfg.tracking_time[i] > 0.0 else (math.sqrt(kd_eq / ki) if ki > 0.0 else 0.0)
        p[TS], p[INV_E], p[INV_DE], p[U], p[KI] = ts, 1.0 / cfg.e_scale[i], 1.0 / cfg.de_scale[i], cfg.u_scale[i], ki
        p[WF], p[ZF] = cfg.velocity_cutoff[i], cfg.velocity_damping
        p[INV_TT] = 1.0 / tt if (cfg.anti_windup and tt > 0.0 and ki > 0.0) else 0.0
        if cfg.feedforward_reference:
            p[A_FF], p[B_FF] = nom.inertia[i], nom.viscous[i]
        p[TAB : TAB + N_MF * N_MF] = table
        S[i, VF1] = model.y0[i]
        info["linear_equivalent"].append({"Kp": kp_eq, "Kd": kd_eq, "Ki": ki, "Tt": tt})
    P[0, G_MEAS] = 1.0 if cfg.gravity == "measured" else 0.0
    ff_design(P, S, FP, FS, model, ts, (cfg.gravity != "off", cfg.feedforward_reaction))
    for i in range(2):
        tau0 = nom.prop(i, model.u0[i] * nom.motor_gain[i])
        ff0 = nom.gravity(model.y0[0]) if (i == 0 and cfg.gravity != "off") else 0.0
        if i == 1 and cfg.feedforward_reaction:
            ff0 = nom.reaction_K * S[1, FS + 2]
        S[i, TAU_PREV] = tau0
        if cfg.preload_integrator and P[i, KI] > 0.0:
            S[i, IE] = -(tau0 - ff0) / P[i, KI]
    return Design(P, S, ActuatorDesign("torque", cfg.lead_stages, cfg.lead_tc), info)


@njit(inline="always")
def surface(P, i, x, y):
    """F(x, y) of the rule base of axis ``i``: bilinear interpolation of its 7 x 7 table (module docstring)."""
    if math.isnan(x) or math.isnan(y):
        return x + y
    gx = (min(max(x, -1.0), 1.0) + 1.0) * 3.0  # grid coordinate in [0, 6]
    gy = (min(max(y, -1.0), 1.0) + 1.0) * 3.0
    ix = min(int(gx), N_MF - 2)  # cell (ix, iy), fractions fx, fy = the upper membership degrees
    iy = min(int(gy), N_MF - 2)
    fx = gx - ix
    fy = gy - iy
    c = TAB + N_MF * ix + iy
    f00 = P[i, c]
    f01 = P[i, c + 1]
    f10 = P[i, c + N_MF]
    f11 = P[i, c + N_MF + 1]
    return (1.0 - fx) * ((1.0 - fy) * f00 + fy * f01) + fx * ((1.0 - fy) * f10 + fy * f11)


@njit(inline="always")
def axis_torque(P, S, i, y, q_ref, dq_ref, ddq_ref, fb, ff, diag):
    """Torque of axis ``i`` [N*m]; updates ``S[i]`` (indexed in place)."""
    ts = P[i, TS]  # s
    ki = P[i, KI]  # N*m/(rad*s)
    S[i, VF1], S[i, VF2] = velocity_filter_update(S[i, VF1], S[i, VF2], y, P[i, WF], P[i, ZF], ts)
    e = y - q_ref  # rad
    de = S[i, VF2] - dq_ref  # rad/s
    f = surface(P, i, e * P[i, INV_E], de * P[i, INV_DE])  # fuzzy PD, in [-1, 1]
    tau_ff = P[i, A_FF] * ddq_ref + P[i, B_FF] * dq_ref + ff
    tau = tau_ff - P[i, U] * f - ki * S[i, IE]
    excess = S[i, TAU_PREV] - fb[i, FB_TAU]  # N*m, saturation excess of the last period
    if ki > 0.0:
        S[i, IE] += ts * (e + P[i, INV_TT] * excess / ki)
    S[i, TAU_PREV] = tau
    diag[i, D_SIGMA] = f
    diag[i, D_DHAT] = ff
    diag[i, D_TAU] = tau
    diag[i, D_RATE] = S[i, VF2]
    return tau


@njit
def step(P, S, t, y, r, fb, cmd, diag):
    """Step contract of :mod:`ricsmc.laws._spec`: torques of both axes into ``cmd``."""
    ff_advance(P, S, FP, FS, fb)
    q_g = y[0] if P[0, G_MEAS] > 0.5 else r[0, 0]
    ff0 = ff_gravity(P, FP, q_g)
    ff1 = ff_reaction(P, S, FP, FS, fb)
    cmd[0] = axis_torque(P, S, 0, y[0], r[0, 0], r[0, 1], r[0, 2], fb, ff0, diag)
    cmd[1] = axis_torque(P, S, 1, y[1], r[1, 0], r[1, 1], r[1, 2], fb, ff1, diag)


LAW = Law(
    kind="fuzzy",
    summary="fuzzy PD + I per axis (zero-order Takagi-Sugeno, 7 x 7 rule table in closed form), model feed-forward",
    config=FuzzyConfig,
    design=design,
    step=step,
    compiled=True,
    module=__name__,
    reference="paper refs. [9]-[11] (fuzzy control of the CE 150); docs/baselines.md",
    tunable=(
        Tunable("e_scale", 0, 0.02, 1.0),
        Tunable("e_scale", 1, 0.02, 1.0),
        Tunable("de_scale", 0, 0.02, 5.0),
        Tunable("de_scale", 1, 0.02, 5.0),
        Tunable("u_scale", 0, 5e-4, 0.05),
        Tunable("u_scale", 1, 5e-4, 0.05),
        Tunable("ki", 0, 1e-4, 0.1),
        Tunable("ki", 1, 1e-4, 0.1),
    ),
)
