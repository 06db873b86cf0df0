"""Law ``dob``: PD control with a disturbance observer (DOB), no switching term (the paper's ref. [12]).

Per axis, on the nominal model a_n q'' = tau - tau_m + d (model_facts §4), with e = q - q_ref::

    d_hat = Q(s) [a_n s^2 q - tau_applied + tau_m],    Q(s) = (wq / (s + wq))^n,  n = 2 or 3
    tau   = a_n (q''_ref - 2 zeta w e' - w^2 e) + tau_m - d_hat

tau_m is the optional model part (``compensate_model``): the nominal gravity torque at the measured elevation
and the main rotor's reaction torque (49) on the azimuth (:mod:`ricsmc.laws._baseline`); without it
(the standard DOB of §4) d lumps gravity, friction, coupling and the model error. With d_hat = d the error
obeys e'' + 2 zeta w e' + w^2 e = 0: the configured poles. e' is the filtered derivative of the measured
angle (:mod:`ricsmc.synthesis.estimator`) minus the exact reference rate.

**The Q filter** is binomial of relative degree n >= 2, so that Q s^2 is proper and the DOB needs no
differentiation: both chains (on q and on u = tau_applied - tau_m) are the companion realisation of Q,
x' = A x + B u with x = (Q u, s Q u[, s^2 Q u]), discretised exactly for an input held over the period (ZOH;
the angle enters as the mean of its last two samples, exact for a linear ramp). Then s^2 Q q = C2 x_q + D2 q
(n = 2: C2 = (-wq^2, -2 wq), D2 = wq^2; n = 3: C2 = (0, 0, 1), D2 = 0) and Q u = x_u[0]. In the time domain a
step d0 of the disturbance gives d_hat(t) = d0 (1 - e^{-wq t} sum_{j<n} (wq t)^j / j!).

The observer's torque is the one the actuator stage applied in the last period at steady state
(``fb[i, FB_TAU]``), so saturation does not wind d_hat up. **Bumpless start**: both chains start at the steady
state of the applied trim inputs, so d_hat = tau_m - tau0 and tau = tau0.

The equivalent linear controller (tau_m = 0) is C(s) = a_n (w^2 + 2 zeta w s F(s) + s^2 Q) / (1 - Q): 1 - Q has a
zero at s = 0, so the DOB acts as integral action. Design of wq and the margins with the motor lag:
docs/baselines.md.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numba import njit

from .._config import ConfigError, param
from ..actuator import FB_TAU, ActuatorDesign
from ..synthesis.estimator import velocity_filter_update
from ._baseline import NF, NFS, ff_advance, ff_design, ff_gravity, ff_reaction
from ._common import AXES, check_velocity_filter
from ._spec import D_DHAT, D_RATE, D_SIGMA, D_TAU, Design, DesignModel, Law, Tunable

__all__ = ["DobConfig", "design", "step", "axis_torque", "q_filter", "q_step_response", "LAW"]

Pair = tuple[float, float]

# parameter columns (one row per axis)
(
    TS,  # s
    A_N,  # kg*m^2
    KP,  # w^2 [1/s^2]
    KD,  # 2 zeta w [1/s]
    WF,  # velocity filter natural frequency [rad/s]
    ZF,  # velocity filter damping
    NQ,  # order n of Q
    PHI,  # 7..15: ZOH transition of the Q chain (3 x 3, row major; n = 2 in the upper left)
) = range(8)
GAM = 16  # 16..18: ZOH input column
C2 = 19  # 19..21: s^2 Q u = C2 . x + D2 u
D2 = 22
G_ON = 23  # 1: model part tau_m on
FP = 24  # 24..36: model block (ricsmc.laws._baseline)
NP = FP + NF

# state columns
(
    VF1,  # velocity filter: filtered angle [rad]
    VF2,  # velocity filter: rate [rad/s]
    XQ,  # 2..4: Q chain on q
) = range(3)
XU = 5  # 5..7: Q chain on u = tau_applied - tau_m
Q_PREV = 8  # angle of the last period [rad]
TM_PREV = 9  # tau_m of the last period [N*m]
FS = 10  # 10..12: model block state
NS = FS + NFS


@dataclass(frozen=True)
class DobConfig:
    """PD + disturbance observer (``kind = "dob"``); pairs are (elevation, azimuth)."""

    kind: str = param("dob", doc="control law", choices=("dob",))
    omega: Pair = param((2.5, 2.0), "rad/s", 0.01, 200.0, "natural frequency w of the PD loop (nominal model)")
    zeta: Pair = param((1.0, 1.0), "", 0.05, 5.0, "damping of the PD loop")
    q_bandwidth: Pair = param((5.0, 5.0), "rad/s", 0.1, 1e3, "Q(s) = (wq/(s + wq))^n bandwidth wq")
    q_order: tuple[int, int] = param((2, 2), "", 2, 3, "order n of the binomial Q (relative degree >= 2)")
    compensate_model: bool = param(False, doc="nominal gravity (measured angle) and reaction torque in tau_m")
    velocity_cutoff: Pair = param((25.0, 25.0), "rad/s", 0.1, 1e4, "velocity filter natural frequency")
    velocity_damping: float = param(0.8, "", 0.1, 2.0, "velocity filter damping ratio")
    lead_stages: tuple[int, int] = param((2, 2), "", 0, 2, "inverse-motor lead stages of the actuator stage")
    lead_tc: Pair = param((0.05, 0.1), "s", 1e-3, 10.0, "fast pole T_c of each lead stage")
    preload_integrator: bool = param(True, doc="bumpless start: the DOB starts at the trim torque")


@functools.lru_cache(maxsize=64)
def q_filter(wq: float, n: int, ts: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """ZOH (Phi (n, n), Gamma (n,)) of the companion realisation of (wq/(s + wq))^n and (C2, D2) of s^2 Q."""
    if n == 2:
        a = np.array([[0.0, 1.0], [-wq * wq, -2.0 * wq]])
        b = np.array([0.0, wq * wq])
        c2, d2 = np.array([-wq * wq, -2.0 * wq]), wq * wq
    elif n == 3:
        a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-(wq**3), -3.0 * wq * wq, -3.0 * wq]])
        b = np.array([0.0, 0.0, wq**3])
        c2, d2 = np.array([0.0, 0.0, 1.0]), 0.0
    else:
        raise ValueError(f"Q order must be 2 or 3, got {n}")
    m = np.zeros((n + 1, n + 1))
    m[:n, :n], m[:n, n] = a * ts, b * ts
    e = scipy.linalg.expm(m)
    out = (e[:n, :n].copy(), e[:n, n].copy(), c2)
    for arr in out:
        arr.setflags(write=False)
    return out[0], out[1], out[2], float(d2)


def q_step_response(t: np.ndarray, wq: float, n: int) -> np.ndarray:
    """Unit step response of (wq/(s + wq))^n: 1 - e^{-wq t} sum_{j<n} (wq t)^j / j!."""
    x = wq * np.asarray(t, dtype=np.float64)
    return 1.0 - np.exp(-x) * sum(x**j / math.factorial(j) for j in range(n))


def design(cfg: DobConfig, model: DesignModel, ts: float, path: str = "controllers.dob") -> Design:
    """Parameters (2, NP) and state (2, NS) on the nominal model (module docstring)."""
    check_velocity_filter(path, cfg.velocity_cutoff, cfg.velocity_damping, ts)
    nom = model.nominal
    P = np.zeros((2, NP))
    S = np.zeros((2, NS))
    for i, ax in enumerate(AXES):
        wq, n = cfg.q_bandwidth[i], cfg.q_order[i]
        if wq * ts > 0.5:
            raise ConfigError(f"{path}.q_bandwidth[{i}] ({ax}) must be <= 0.5/Ts = {0.5 / ts:g} rad/s, got {wq:g}")
        phi, gam, c2, d2 = q_filter(wq, n, ts)
        p = P[i]
        p[TS], p[A_N] = ts, nom.inertia[i]
        p[KP], p[KD] = cfg.omega[i] ** 2, 2.0 * cfg.zeta[i] * cfg.omega[i]
        p[WF], p[ZF] = cfg.velocity_cutoff[i], cfg.velocity_damping
        p[NQ] = n
        for r in range(n):
            p[PHI + 3 * r : PHI + 3 * r + n] = phi[r]
        p[GAM : GAM + n], p[C2 : C2 + n], p[D2] = gam, c2, d2
        p[G_ON] = 1.0 if cfg.compensate_model else 0.0
    ff_design(P, S, FP, FS, model, ts, (cfg.compensate_model, cfg.compensate_model))
    tm0 = (nom.gravity(model.y0[0]) if cfg.compensate_model else 0.0,
           nom.reaction_K * S[1, FS + 2] if cfg.compensate_model else 0.0)  # fmt: skip
    for i in range(2):
        S[i, VF1] = S[i, XQ] = S[i, Q_PREV] = model.y0[i]  # the q chain at rest: Q q = q0
        S[i, TM_PREV] = tm0[i]
        if cfg.preload_integrator:  # the u chain at the steady state of the trim torque
            S[i, XU] = nom.prop(i, model.u0[i] * nom.motor_gain[i]) - tm0[i]
    info = {"Q": [f"({cfg.q_bandwidth[i]:g}/(s + {cfg.q_bandwidth[i]:g}))^{cfg.q_order[i]}" for i in range(2)],
            "Kp": (P[:, A_N] * P[:, KP]).tolist(), "Kd": (P[:, A_N] * P[:, KD]).tolist()}  # fmt: skip
    return Design(P, S, ActuatorDesign("torque", cfg.lead_stages, cfg.lead_tc), info)


@njit(inline="always")
def _chain(P, S, i, x0, u):
    """Advance the Q chain of axis ``i`` at state column ``x0`` by one period with input ``u`` held."""
    n = int(P[i, NQ])
    a0, a1, a2 = S[i, x0], S[i, x0 + 1], S[i, x0 + 2]
    for r in range(n):
        S[i, x0 + r] = P[i, PHI + 3 * r] * a0 + P[i, PHI + 3 * r + 1] * a1 + P[i, GAM + r] * u
        if n == 3:
            S[i, x0 + r] += P[i, PHI + 3 * r + 2] * a2


@njit(inline="always")
def axis_torque(P, S, i, y, q_ref, dq_ref, ddq_ref, fb, tau_m, diag):
    """Torque of axis ``i`` [N*m] with model torque ``tau_m``; updates ``S[i]`` (indexed in place)."""
    ts = P[i, TS]  # s
    a_n = P[i, A_N]  # kg*m^2
    S[i, VF1], S[i, VF2] = velocity_filter_update(S[i, VF1], S[i, VF2], y, P[i, WF], P[i, ZF], ts)
    # DOB chains over the last period: q (mean of its two samples) and u = tau_applied - tau_m (held)
    _chain(P, S, i, XQ, 0.5 * (S[i, Q_PREV] + y))
    _chain(P, S, i, XU, fb[i, FB_TAU] - S[i, TM_PREV])
    s2q = P[i, C2] * S[i, XQ] + P[i, C2 + 1] * S[i, XQ + 1] + P[i, C2 + 2] * S[i, XQ + 2] + P[i, D2] * y
    d_hat = a_n * s2q - S[i, XU]  # Q (a_n s^2 q - tau + tau_m)
    e = y - q_ref  # rad
    de = S[i, VF2] - dq_ref  # rad/s
    tau = a_n * (ddq_ref - P[i, KD] * de - P[i, KP] * e) + tau_m - d_hat
    S[i, Q_PREV] = y
    S[i, TM_PREV] = tau_m
    diag[i, D_SIGMA] = e
    diag[i, D_DHAT] = d_hat
    diag[i, D_TAU] = tau
    diag[i, D_RATE] = S[i, VF2]
    return tau


@njit
def step(P, S, t, y, r, fb, cmd, diag):
    """Step contract of :mod:`ricsmc.laws._spec`: torques of both axes into ``cmd``."""
    ff_advance(P, S, FP, FS, fb)
    tm0 = ff_gravity(P, FP, y[0])  # gravity at the measured elevation (0 when off)
    tm1 = ff_reaction(P, S, FP, FS, fb)
    cmd[0] = axis_torque(P, S, 0, y[0], r[0, 0], r[0, 1], r[0, 2], fb, tm0, diag)
    cmd[1] = axis_torque(P, S, 1, y[1], r[1, 0], r[1, 1], r[1, 2], fb, tm1, diag)


LAW = Law(
    kind="dob",
    summary="PD control with a disturbance observer and a binomial Q filter, no switching term (paper ref. [12])",
    config=DobConfig,
    design=design,
    step=step,
    compiled=True,
    module=__name__,
    reference="paper ref. [12]; model_facts §4; docs/baselines.md",
    tunable=(
        Tunable("omega", 0, 0.5, 8.0),
        Tunable("omega", 1, 0.5, 8.0),
        Tunable("zeta", 0, 0.5, 2.0),
        Tunable("zeta", 1, 0.5, 2.0),
        Tunable("q_bandwidth", 0, 1.0, 40.0),
        Tunable("q_bandwidth", 1, 1.0, 40.0),
        Tunable("velocity_cutoff", 0, 5.0, 100.0),
        Tunable("velocity_cutoff", 1, 5.0, 100.0),
        Tunable("lead_tc", 0, 0.02, 0.3),
        Tunable("lead_tc", 1, 0.02, 0.3),
    ),
)
