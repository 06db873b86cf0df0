"""RIC-based integral sliding mode control (paper Section II; CE 150 form (50)).

Per axis, with e = q - q_ref and the estimated rate de = v_hat - dq_ref:

    sigma     = de + 2 Lambda e + Lambda^2 int e                     (5), corrected
    tau_eq    = a_n (ddq_ref - 2 Lambda de - Lambda^2 e)             (9)
    tau_dhat  = -eta1 / (1 - k) * sigma                              (30)  RIC term, K(s) = eta1 s
    tau_v     = -eta2 / (1 - k) * sgn(sigma)  [or sat(sigma/Phi)]    (31)
    tau       = tau_eq + tau_dhat + tau_v                            (12)

With eta1 = a_n lambda1, eta2 = a_n lambda2 and k = 0 this is (50). The torque goes through the
torque-to-voltage map of :mod:`ricsmc.control.actuator`.
"""

from __future__ import annotations

from numba import njit

from ._layout import (
    A_N,
    AW,
    D_DHAT,
    D_SIGMA,
    D_TAU,
    ETA1,
    ETA2,
    IE,
    KK,
    LAM,
    PHI_BL,
    SAT,
    TS,
    VF1,
    VF2,
    WF,
    ZF,
)  # fmt: skip
from .actuator import torque_to_voltage
from .estimator import velocity_filter_update
from .surface import sliding_variable, switching

__all__ = ["step", "axis_torque"]


@njit(cache=True, inline="always")
def axis_torque(p, s, y, q_ref, dq_ref, ddq_ref, diag):
    """Torque of one axis [N*m]; updates the velocity filter and the integral in ``s``."""
    ts = p[TS]  # s
    a_n = p[A_N]  # kg*m^2
    lam = p[LAM]  # 1/s
    k = p[KK]
    s[VF1], s[VF2] = velocity_filter_update(s[VF1], s[VF2], y, p[WF], p[ZF], ts)
    e = y - q_ref  # (3), rad
    de = s[VF2] - dq_ref  # rad/s
    sigma = sliding_variable(e, de, s[IE], lam)  # (5)
    tau_eq = a_n * (ddq_ref - 2.0 * lam * de - lam * lam * e)  # (9)
    tau_dhat = -p[ETA1] / (1.0 - k) * sigma  # (30)
    tau_v = -p[ETA2] / (1.0 - k) * switching(sigma, p[PHI_BL])  # (31)
    tau = tau_eq + tau_dhat + tau_v  # (12), (50)
    # integral of e (forward Euler); conditional integration when the actuator is saturated and the
    # error would drive it further into saturation (int e enters tau with a negative sign)
    frozen = p[AW] > 0.5 and ((s[SAT] > 0.5 and e < 0.0) or (s[SAT] < -0.5 and e > 0.0))
    if not frozen:
        s[IE] += ts * e
    diag[D_SIGMA] = sigma
    diag[D_DHAT] = tau_dhat
    diag[D_TAU] = tau
    return tau


@njit(cache=True)
def step(cp, cs, t, y, r, u, diag):
    """Controller step contract (shared by the simulator and the real-time loop).

    cp (2, NP) parameters, cs (2, NS) state (updated in place), t [s], y (2,) measured Table I angles
    [rad], r (3, 3) reference, u (3,) output voltages [MU], diag (2, ND) diagnostics.
    """
    for i in range(2):
        tau = axis_torque(cp[i], cs[i], y[i], r[i, 0], r[i, 1], r[i, 2], diag[i])
        u[i] = torque_to_voltage(tau, cp[i], cs[i])
    u[2] = r[2, 0]
