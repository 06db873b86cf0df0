"""Independent oracles for the control laws, the velocity filter and the anti-windup (docs/testing.md).

Each test names its oracle in its docstring. The laws run on the generic single-DOF plant of the paper,
a_n q'' = tau + d (d an input disturbance), integrated exactly over each period with tau and d held (ZOH),
with an ideal sensor; the expectations come from transfer functions and closed forms derived here.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from scipy import signal

from ricsmc.actuator import FB_SIDE, FB_TAU, ActuatorDesign, actuator_params, actuator_state, actuator_step
from ricsmc.laws import dob_smc, ric_ismc
from ricsmc.laws._spec import D_DHAT, D_SIGMA, ND
from ricsmc.plants.ce150 import CE150Params, nominal
from ricsmc.synthesis.estimator import velocity_filter_update

A_N = CE150Params().a_psi  # kg*m^2, the S1 elevation inertia as the generic nominal inertia
Ref = Callable[[float], tuple[float, float, float]]


def _zero_ref(t: float) -> tuple[float, float, float]:
    return 0.0, 0.0, 0.0


def _cosine_ref(amp: float, w: float) -> Ref:
    """q_ref = amp (1 - cos w t): starts at rest (q_ref = dq_ref = 0 at t = 0), smooth, ddq_ref(0) != 0."""

    def ref(t: float) -> tuple[float, float, float]:
        return amp * (1.0 - math.cos(w * t)), amp * w * math.sin(w * t), amp * w * w * math.cos(w * t)

    return ref


def _ric_params(ts, lam, lambda1, lambda2, k=0.0, wf=2000.0, zf=0.8, phi_bl=0.0, aw=False):
    p = np.zeros(ric_ismc.NP)
    p[ric_ismc.TS], p[ric_ismc.A_N], p[ric_ismc.LAM] = ts, A_N, lam
    p[ric_ismc.ETA1], p[ric_ismc.ETA2] = A_N * lambda1, A_N * lambda2  # eta = a_n lambda (above (50))
    p[ric_ismc.KK], p[ric_ismc.PHI_BL] = k, phi_bl
    p[ric_ismc.WF], p[ric_ismc.ZF] = wf, zf
    p[ric_ismc.AW] = 1.0 if aw else 0.0
    return p


def _loop(law, p, s, ts, t_end, ref: Ref = _zero_ref, d: Callable[[float], float] = lambda t: 0.0, q0=0.0):
    """Run ``law.axis_torque`` on a_n q'' = tau + d from (q0, 0); fb carries the applied torque (ideal actuator).

    Returns t, e, sigma, d_hat diag (each (n,)) and the per-period torques.
    """
    n = int(round(t_end / ts))
    t = np.arange(n) * ts
    e, sig, dh, tau_log = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    diag = np.zeros(ND)
    fb = np.zeros(3)
    q, v = q0, 0.0
    for k in range(n):
        qr, dqr, ddqr = ref(t[k])
        tau = law.axis_torque(p[None], s[None], 0, q, qr, dqr, ddqr, fb[None], diag[None])  # axis 0 of 1
        e[k], sig[k], dh[k], tau_log[k] = q - qr, diag[D_SIGMA], diag[D_DHAT], tau
        acc = (tau + d(t[k])) / A_N
        q += v * ts + 0.5 * acc * ts * ts
        v += acc * ts
        fb[FB_TAU] = tau  # never saturated: the applied torque is the command
    return t, e, sig, dh, tau_log


def _ric_state(q0=0.0):
    s = np.zeros(ric_ismc.NS)
    s[ric_ismc.VF1] = q0
    return s


# --------------------------------------------------------------------------------------------------
# RIC-ISMC: perfect model -> e = 0 (the I-SMC's sigma = 0 from t = 0)
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("lambda2", [0.0, 4.0], ids=["linear", "sgn"])
def test_perfect_model_tracks_exactly_in_the_continuous_limit(lambda2):
    """Oracle: the I-SMC's defining property. With the true plant equal to the nominal a_n q'' = tau (no
    disturbance, no noise, ideal actuator) and e(0) = de(0) = int e(0) = 0, the feed-forward a_n q_ref''
    of (9) makes sigma' = -lambda1 sigma - lambda2 sgn(sigma) (22)-(24) with sigma(0) = 0, so sigma = 0 and
    e = 0 for all t in continuous time. The digital law leaves a residual from the held torque (ZOH) and
    the velocity filter's lag, both first order in Ts and 1/wf: halving Ts and doubling wf (wf Ts fixed)
    halves max|e| and max|sigma| (fitted order 1 +- 0.15 over three levels), and at Ts = 0.125 ms,
    wf = 4000 rad/s, max|e| is below 0.1 % of the reference swing 2 A. Without the feed-forward the linear
    case (lambda2 = 0) errs by ~A w^2 / Lambda^2, ~10 % of the swing; with sgn the switching term alone
    would also hide a missing feed-forward (eta2 > a_n max|q_ref''|: robustness, as designed)."""
    amp, w = 0.3, 2.0
    levels = ((5e-4, 1000.0), (2.5e-4, 2000.0), (1.25e-4, 4000.0))
    e_max, s_max = [], []
    for ts, wf in levels:
        p = _ric_params(ts, 3.5, 0.4, lambda2, wf=wf)
        _, e, sig, _, _ = _loop(ric_ismc, p, _ric_state(), ts, 3.0, _cosine_ref(amp, w))
        e_max.append(np.abs(e).max())
        s_max.append(np.abs(sig).max())
    log_ts = np.log([ts for ts, _ in levels])
    assert np.polyfit(log_ts, np.log(e_max), 1)[0] == pytest.approx(1.0, abs=0.15)
    assert np.polyfit(log_ts, np.log(s_max), 1)[0] == pytest.approx(1.0, abs=0.15)
    assert e_max[-1] < 1e-3 * (2.0 * amp)


def test_feed_forward_is_a_n_ddq_ref():
    """Oracle: (9) at a single step. At e = de = int e = 0 (sigma = 0, so the RIC and switching terms vanish)
    the torque is the feed-forward a_n q_ref'' alone, for any q_ref''."""
    p = _ric_params(1e-3, 3.5, 0.4, 4.0)
    for ddq in (-3.0, 0.5, 7.0):
        s = _ric_state(0.2)
        diag = np.zeros(ND)
        tau = ric_ismc.axis_torque(p[None], s[None], 0, 0.2, 0.2, 0.0, ddq, np.zeros((1, 3)), diag[None])
        assert diag[D_SIGMA] == 0.0
        assert tau == pytest.approx(A_N * ddq, rel=1e-15)


# --------------------------------------------------------------------------------------------------
# RIC-ISMC with k != 0: gains divided by (1 - k)
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("k", [0.5, 0.75])
def test_closed_loop_poles_with_k_are_those_of_lambda1_over_1_minus_k(k):
    """Oracle: closed form. With lambda2 = 0, (30) gives tau = tau_eq - eta1/(1-k) sigma, eta1 = a_n lambda1;
    on a_n q'' = tau + d (q_ref = 0): a_n s^2 E = -a_n (2 Lambda s + Lambda^2) E - a_n l (s + 2 Lambda +
    Lambda^2/s) E + D with l = lambda1/(1-k), i.e. (s^3 + (2 Lambda + l) s^2 + (Lambda^2 + 2 Lambda l) s
    + l Lambda^2) E = (s/a_n) D: poles (s + Lambda)^2 (s + lambda1/(1-k)). A 5 mN*m step at t = 0.2 s
    (Ts = 0.1 ms, velocity filter at 2000 rad/s): the error matches scipy's step response of
    s / (a_n (s + Lambda)^2 (s + lambda1/(1-k))) to 2 % of its peak."""
    lam, l1, d0, t_d, ts = 3.5, 2.0, 5e-3, 0.2, 1e-4
    p = _ric_params(ts, lam, l1, 0.0, k=k)
    t, e, _, _, _ = _loop(ric_ismc, p, _ric_state(), ts, 3.0, d=lambda t: d0 if t >= t_d else 0.0)
    l_eff = l1 / (1.0 - k)
    sys = signal.lti([1.0 / A_N, 0.0], np.poly([-lam, -lam, -l_eff]))
    k0 = int(round(t_d / ts))
    _, y = signal.step(sys, T=t[k0:] - t_d)
    e_ref = d0 * y
    peak = np.abs(e_ref).max()
    assert peak > 0.01
    assert np.all(e[:k0] == 0.0)
    np.testing.assert_allclose(e[k0:], e_ref, atol=0.02 * peak)


@pytest.mark.parametrize("k", [0.0, 0.5])
def test_switching_slope_is_lambda2_over_1_minus_k(k):
    """Oracle: (31) with lambda1 = 0 on the perfect nominal plant: sigma' = -lambda2/(1-k) sgn(sigma) (24),
    so from sigma0 = 2 Lambda e0 (de0 = int e0 = 0) sigma falls linearly, sigma(t) = sigma0 - lambda2 t/(1-k),
    until it reaches 0 at t_r = (1-k) sigma0 / lambda2. Checked over the first 80 % of t_r to 1 % of sigma0
    (Ts = 0.1 ms, velocity filter at 5000 rad/s), and |sigma| stays within the chattering band after t_r."""
    lam, l2, e0, ts = 3.5, 4.0, 0.1, 1e-4
    p = _ric_params(ts, lam, 0.0, l2, k=k, wf=5000.0)
    sigma0 = 2.0 * lam * e0
    t_r = (1.0 - k) * sigma0 / l2
    t, _, sig, _, _ = _loop(ric_ismc, p, _ric_state(e0), ts, 1.5 * t_r, q0=e0)
    assert sig[0] == pytest.approx(sigma0, rel=1e-12)
    sel = t <= 0.8 * t_r
    np.testing.assert_allclose(sig[sel], sigma0 - l2 * t[sel] / (1.0 - k), atol=0.01 * sigma0)
    after = t >= t_r + 20 * ts
    assert np.abs(sig[after]).max() < 5.0 * l2 * ts / (1.0 - k)


# --------------------------------------------------------------------------------------------------
# DOB-SMC: d_hat = Q(s) d, Q = wq^2/(s + wq)^2
# --------------------------------------------------------------------------------------------------
def _dob_params(ts, lam, wq, wf=2000.0, zf=0.8, lambda2=0.0):
    p = np.zeros(dob_smc.NP)
    p[dob_smc.TS], p[dob_smc.A_N], p[dob_smc.LAM] = ts, A_N, lam
    p[dob_smc.ETA2] = A_N * lambda2
    p[dob_smc.WF], p[dob_smc.ZF], p[dob_smc.WQ] = wf, zf, wq
    return p


def _dob_run(d, t_end, wq=10.0, ts=1e-4):
    p = _dob_params(ts, 3.5, wq)
    s = np.zeros(dob_smc.NS)
    # a moving reference keeps q' and q'' (hence every DOB filter state) large during the run
    t, _, _, dh, _ = _loop(dob_smc, p, s, ts, t_end, _cosine_ref(0.3, 2.0), d=d)
    return t, -dh  # diag logs -d_hat (the compensation); the estimate of d is d_hat


def test_dob_estimate_follows_q_filter_step_response():
    """Oracle: closed form. On a_n q'' = tau + d, a_n s^2 q - tau = d whatever the controller does, so the DOB
    d_hat = Q(s)[a_n s^2 q - tau] is Q(s) d with Q = wq^2/(s + wq)^2. A step d0 at t0 gives
    d_hat = d0 (1 - e^(-wq (t-t0)) (1 + wq (t-t0))). wq = 10 rad/s, Ts = 0.1 ms, reference
    0.3 (1 - cos 2t) (so the filter states are far from zero); match to 2 % of d0."""
    d0, t0, wq = 5e-3, 0.2, 10.0
    t, d_hat = _dob_run(lambda t: d0 if t >= t0 else 0.0, 1.2, wq)
    x = np.clip(wq * (t - t0), 0.0, None)
    expect = np.where(t >= t0, d0 * (1.0 - np.exp(-x) * (1.0 + x)), 0.0)
    np.testing.assert_allclose(d_hat, expect, atol=0.02 * d0)
    assert d_hat[-1] == pytest.approx(d0, rel=0.02)


def test_dob_estimate_of_a_sine_has_the_gain_and_phase_of_q():
    """Oracle: frequency response of Q(jw) = wq^2/(jw + wq)^2: |Q| = wq^2/(w^2 + wq^2), arg Q = -2 atan(w/wq).
    d = d0 sin(w t) at w = wq (|Q| = 1/2, arg Q = -90 deg); after the transient (t > 1.5 s, e^(-15) (1 + 15)
    < 1e-5), d_hat = d0 |Q| sin(w t + arg Q) to 2 % of d0."""
    d0, wq = 5e-3, 10.0
    w = wq
    t, d_hat = _dob_run(lambda t: d0 * math.sin(w * t), 2.2, wq)
    gain = wq**2 / (w**2 + wq**2)
    phase = -2.0 * math.atan(w / wq)
    sel = t > 1.5
    np.testing.assert_allclose(d_hat[sel], d0 * gain * np.sin(w * t[sel] + phase), atol=0.02 * d0)


# --------------------------------------------------------------------------------------------------
# velocity filter: the semi-implicit Euler recurrence
# --------------------------------------------------------------------------------------------------
def _discrete_filter_response(w, wf, zf, ts):
    """H(e^{jwTs}) of x2+ = x2 + Ts (wf^2 (y - x1) - 2 zf wf x2), x1+ = x1 + Ts x2+, output x2+.

    z-transform with a = wf Ts: X1 = Ts z X2/(z - 1) and (z - 1 + 2 zf a) X2 = Ts wf^2 z Y - a^2 z X2/(z - 1),
    so H(z) = (a^2/Ts) z (z - 1) / (z^2 - (2 - 2 zf a - a^2) z + (1 - 2 zf a)).
    """
    a = wf * ts
    z = np.exp(1j * w * ts)
    return (a * a / ts) * z * (z - 1.0) / (z * z - (2.0 - 2.0 * zf * a - a * a) * z + (1.0 - 2.0 * zf * a))


def _settle_steps(wf, zf, ts):
    """Steps for 30 time constants of the slowest pole of the continuous filter (zf wf, or the slow real pole)."""
    rate = zf * wf if zf <= 1.0 else wf * (zf - math.sqrt(zf * zf - 1.0))
    return int(30.0 / (rate * ts))


def _measured_response(w, wf, zf, ts, n_settle, n_fit):
    """Complex gain of the filter at w from its steady-state response to cos(w k Ts) (least squares)."""
    x1 = x2 = 0.0
    out = np.empty(n_fit)
    for k in range(n_settle + n_fit):
        x1, x2 = velocity_filter_update(x1, x2, math.cos(w * k * ts), wf, zf, ts)
        if k >= n_settle:
            out[k - n_settle] = x2
    kk = np.arange(n_settle, n_settle + n_fit) * ts
    basis = np.column_stack([np.cos(w * kk), -np.sin(w * kk)])
    re, im = np.linalg.lstsq(basis, out, rcond=None)[0]
    return re + 1j * im


@pytest.mark.parametrize("zf", [0.4, 0.8, 1.2])
def test_velocity_filter_matches_its_discrete_transfer_function(zf):
    """Oracle: analytic discrete transfer function of the semi-implicit Euler recurrence (derived in
    ``_discrete_filter_response``; it depends on the damping zf through 2 zf a). The filter driven by
    cos(w k Ts) settles (|poles| ~ e^(-zf wf Ts) per step) to Re(H e^{jwkTs}); the fitted complex gain
    matches H to 1e-6 relative at w from 0.1 wf to 2 wf (wf = 40 rad/s, Ts = 1 ms, the law's default)."""
    wf, ts = 40.0, 1e-3
    n_settle = _settle_steps(wf, zf, ts)
    for w in (4.0, 20.0, 40.0, 80.0):
        period = 2.0 * math.pi / (w * ts)
        got = _measured_response(w, wf, zf, ts, n_settle, int(round(4 * period)))
        expect = _discrete_filter_response(w, wf, zf, ts)
        assert abs(got - expect) <= 1e-6 * abs(expect), (w, got, expect)


def test_velocity_filter_tends_to_its_continuous_transfer_function():
    """Oracle: the continuous limit. As Ts -> 0 the discrete H(e^{jwTs}) tends to
    wf^2 jw / ((jw)^2 + 2 zf wf jw + wf^2) (ricsmc.synthesis.estimator), first order in Ts: the error halves with
    Ts. Checked on the measured response of the recurrence at w = wf, where the damping sets the peak."""
    wf, zf, w = 40.0, 0.8, 40.0
    cont = wf**2 * 1j * w / ((1j * w) ** 2 + 2.0 * zf * wf * 1j * w + wf**2)
    errs = []
    for ts in (2e-3, 1e-3, 5e-4):
        n_settle = _settle_steps(wf, zf, ts)
        got = _measured_response(w, wf, zf, ts, n_settle, int(round(4 * 2.0 * math.pi / (w * ts))))
        errs.append(abs(got - cont) / abs(cont))
    assert errs[-1] < 0.05
    assert errs[0] / errs[1] == pytest.approx(2.0, rel=0.1)
    assert errs[1] / errs[2] == pytest.approx(2.0, rel=0.1)
    assert abs(cont) == pytest.approx(w / (2.0 * zf), rel=1e-12)  # |H(j wf)| = wf / (2 zf): set by the damping


# --------------------------------------------------------------------------------------------------
# anti-windup: conditional integration
# --------------------------------------------------------------------------------------------------
def _saturating_feedback(tau_cmd: float) -> np.ndarray:
    """fb of the nominal CE 150 main-motor stage (Ts = 1 ms) after a torque command ``tau_cmd``."""
    model = nominal(CE150Params())
    ap = actuator_params(ActuatorDesign("torque"), model, 1e-3)
    ast, fb = actuator_state(ap, model, np.zeros(3))
    actuator_step(ap, ast, np.array([tau_cmd, 0.0, 0.0]), np.zeros(3), fb)
    return fb[0].copy()


def _one_step(aw: bool, fb: np.ndarray, e: float, ie0: float = 0.01, ts: float = 1e-3):
    """(int e after one step, d tau / d int e) of the law at error e (q_ref = 0, y = e, de = 0)."""
    p = _ric_params(ts, 2.5, 0.4, 0.2, phi_bl=0.4, wf=25.0, aw=aw)

    def torque(ie):
        s = _ric_state(e)
        s[ric_ismc.IE] = ie
        tau = ric_ismc.axis_torque(p[None], s[None], 0, e, 0.0, 0.0, 0.0, fb[None], np.zeros((1, ND)))
        return tau, s[ric_ismc.IE]

    tau0, ie1 = torque(ie0)
    tau1, _ = torque(ie0 + 1e-6)
    return ie1, (tau1 - tau0) / 1e-6


@pytest.mark.parametrize("cmd", [1.0, -1.0], ids=["saturated-high", "saturated-low"])
@pytest.mark.parametrize("e", [0.05, -0.05])
def test_integrator_frozen_only_while_saturated_on_the_side_the_error_pushes(cmd, e):
    """Oracle: the rule of conditional integration. The actuator stage is driven into saturation by a
    torque far outside Table I (u1 in [0, 0.6]) and reports its side. Integrating e over Ts moves the
    torque by (d tau / d int e) Ts e (the sign of d tau / d int e measured on the law itself: -eta1
    Lambda^2/(1-k) < 0); when that pushes further into the saturated side, anti-windup freezes int e
    exactly; otherwise (or with anti-windup off) int e grows by Ts e (forward Euler)."""
    ts, ie0 = 1e-3, 0.01
    fb = _saturating_feedback(cmd)
    side = fb[FB_SIDE]
    assert side == math.copysign(1.0, cmd)  # the stage does saturate on the commanded side
    ie_on, slope = _one_step(True, fb, e, ie0, ts)
    ie_off, _ = _one_step(False, fb, e, ie0, ts)
    assert slope < 0.0
    pushes_into_saturation = math.copysign(1.0, slope * e) == side
    assert ie_off == pytest.approx(ie0 + ts * e, rel=1e-15)
    if pushes_into_saturation:
        assert ie_on == ie0
    else:
        assert ie_on == pytest.approx(ie0 + ts * e, rel=1e-15)


def test_integrator_runs_when_not_saturated():
    """Oracle: conditional integration is conditional: inside the limits (side 0) int e grows by Ts e with
    anti-windup on, for either sign of e."""
    fb = _saturating_feedback(CE150Params().tau1(0.3))
    assert fb[FB_SIDE] == 0.0
    for e in (0.05, -0.05):
        ie, _ = _one_step(True, fb, e)
        assert ie == pytest.approx(0.01 + 1e-3 * e, rel=1e-15)
