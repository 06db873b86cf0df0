"""DOB-based sliding mode control: the paper's baseline (ref. [13]; standard form of model_facts §4).

Per axis, nominal model a_n q'' = tau + d. With G(s) = wq^2/(s + wq)^2 (relative degree 2):

    d_hat = Q(s)[a_n s^2 q - tau],  Q = G, realised without differentiation as
            a_n (wq^2 (q - G q) - 2 wq s G q) - G tau
    s_    = de + Lambda e
    tau   = a_n (ddq_ref - Lambda de) - K sat(s_/Phi) - d_hat,  K = eta2 = a_n lambda2

Filters are integrated by semi-implicit Euler at Ts. The DOB is fed the torque the last saturated
command delivers at steady state, so that saturation does not wind it up.
"""

from __future__ import annotations

from numba import njit

from ._layout import (
    A_N,
    D_DHAT,
    D_SIGMA,
    D_TAU,
    ETA2,
    F1,
    F2,
    G1,
    G2,
    LAM,
    PHI_BL,
    TAU_APPLIED,
    TS,
    VF1,
    VF2,
    WF,
    WQ,
    ZF,
)  # fmt: skip
from .actuator import torque_to_voltage
from .estimator import velocity_filter_update
from .surface import switching

__all__ = ["step", "axis_torque"]


@njit(cache=True, inline="always")
def axis_torque(p, s, y, q_ref, dq_ref, ddq_ref, diag):
    """Torque of one axis [N*m]; updates the velocity filter and the DOB filters in ``s``."""
    ts = p[TS]  # s
    a_n = p[A_N]  # kg*m^2
    lam = p[LAM]  # 1/s
    wq = p[WQ]  # rad/s
    s[VF1], s[VF2] = velocity_filter_update(s[VF1], s[VF2], y, p[WF], p[ZF], ts)
    # DOB filters: G q and G tau_applied, states (G x, s G x)
    s[F2] += ts * (wq * wq * (y - s[F1]) - 2.0 * wq * s[F2])
    s[F1] += ts * s[F2]
    s[G2] += ts * (wq * wq * (s[TAU_APPLIED] - s[G1]) - 2.0 * wq * s[G2])
    s[G1] += ts * s[G2]
    d_hat = a_n * (wq * wq * (y - s[F1]) - 2.0 * wq * s[F2]) - s[G1]  # Q(a_n s^2 q - tau)
    e = y - q_ref
    de = s[VF2] - dq_ref
    s_ = de + lam * e
    tau = a_n * (ddq_ref - lam * de) - p[ETA2] * switching(s_, p[PHI_BL]) - d_hat
    diag[D_SIGMA] = s_
    diag[D_DHAT] = -d_hat  # logged as the compensation estimating the paper's tau_dis (2)
    diag[D_TAU] = tau
    return tau


@njit(cache=True)
def step(cp, cs, t, y, r, u, diag):
    """Controller step contract; see :func:`ricsmc.control.ric_ismc.step`."""
    for i in range(2):
        tau = axis_torque(cp[i], cs[i], y[i], r[i, 0], r[i, 1], r[i, 2], diag[i])
        u[i] = torque_to_voltage(tau, cp[i], cs[i])
    u[2] = r[2, 0]
