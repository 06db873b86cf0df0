"""Tests of the controllers (ricsmc.synthesis): closed-loop linear response, reaching, actuator map, surface,
reference prefilter and the one-step contract.

Each test names its oracle in its docstring.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from ricsmc.actuator import (
    FB_SIDE,
    ActuatorDesign,
    actuator_params,
    actuator_state,
    actuator_step,
    inverse_propeller,
    propeller,
)  # fmt: skip
from ricsmc.laws import ric_ismc
from ricsmc.laws._spec import D_SIGMA, ND
from ricsmc.laws.ric_ismc import A_N, ETA1, ETA2, LAM, NP, NS, TS, VF1, WF, ZF
from ricsmc.plants.ce150 import CE150Params, nominal
from ricsmc.scenario import load_scenario
from ricsmc.sim.simulator import make_controller, simulate, trim
from ricsmc.synthesis.design import disturbance_to_error_tf, reaching_time_bound
from ricsmc.synthesis.reference import prefilter
from ricsmc.synthesis.surface import sliding_variable, switching

A_PSI = CE150Params().a_psi


def _generic_loop(a_n, lam, lambda1, lambda2, ts, wf, zf, t_end, d_of_t, q0=0.0):
    """The generic controller (50) on the generic single-DOF plant a_n q'' = tau - d, q_ref = 0, ideal sensor.

    The plant is integrated exactly over each period with tau and d held (ZOH). Returns t, e, sigma.
    """
    p = np.zeros(NP)
    p[TS], p[A_N], p[LAM] = ts, a_n, lam
    p[ETA1], p[ETA2] = a_n * lambda1, a_n * lambda2  # eta = a_n lambda (above (50))
    p[WF], p[ZF] = wf, zf
    s = np.zeros((1, NS))
    s[0, VF1] = q0
    diag = np.zeros((1, ND))
    fb = np.zeros((1, 3))  # ideal actuator: never saturated
    n = int(round(t_end / ts))
    e, sig = np.empty(n), np.empty(n)
    q, v = q0, 0.0
    for k in range(n):
        t = k * ts
        tau = ric_ismc.axis_torque(p[None, :], s, 0, q, 0.0, 0.0, 0.0, fb, diag)
        e[k], sig[k] = q, diag[0, D_SIGMA]
        acc = (tau - d_of_t(t)) / a_n
        q += v * ts + 0.5 * acc * ts * ts
        v += acc * ts
    return np.arange(n) * ts, e, sig


def test_disturbance_step_response_matches_closed_loop_transfer_function():
    """Oracle: closed form. With lambda2 = 0 the loop is linear with E/D = -s / (a_n (s+Lambda)^2 (s+lambda1))
    (``design.disturbance_to_error_tf``; characteristic polynomial (s+Lambda)^2 (s+lambda1)). A 5 mN*m step at
    t = 0.5 s, Ts = 1e-4 s, velocity filter at 2000 rad/s: the error matches to < 2 % of its peak, and the
    integral action rejects the step (e -> 0)."""
    a_n, lam, l1, d0, t_d = A_PSI, 3.5, 2.0, 5e-3, 0.5
    ts = 1e-4
    t, e, _ = _generic_loop(a_n, lam, l1, 0.0, ts, 2000.0, 0.8, 4.0, lambda t: d0 if t >= t_d else 0.0)
    k0 = int(round(t_d / ts))
    _, y = ct.step_response(disturbance_to_error_tf(a_n, lam, l1), T=t[k0:] - t_d)
    e_ref = d0 * np.asarray(y).ravel()
    peak = np.abs(e_ref).max()
    assert np.all(e[:k0] == 0.0)
    assert peak > 0.02  # rad: a visible response
    assert np.abs(e[k0:] - e_ref).max() < 0.02 * peak
    assert abs(e[-1]) < 0.05 * peak


def test_decay_rate_is_the_slowest_closed_loop_pole():
    """Oracle: closed-loop poles of (s+Lambda)^2 (s+lambda1). With lambda1 << Lambda the error tail after a
    disturbance step decays as exp(-lambda1 t): the fitted log-slope over 3..6 s equals -lambda1 to 2 %."""
    a_n, lam, l1 = A_PSI, 6.0, 0.8
    t, e, _ = _generic_loop(a_n, lam, l1, 0.0, 1e-4, 2000.0, 0.8, 6.0, lambda t: 5e-3)
    sel = t >= 3.0
    slope = np.polyfit(t[sel], np.log(np.abs(e[sel])), 1)[0]
    assert slope == pytest.approx(-l1, rel=0.02)


def test_sigma_reaches_band_within_reaching_time_bound_and_stays():
    """Oracle: Lyapunov reaching condition (38). With eta2 = a_n lambda2 > rho >= |d| (a bounded sinusoid),
    sigma reaches a band of order lambda2 Ts within t_r <= a_n |sigma0| / (eta2 - rho) (plus a few Ts) and
    stays there: |sigma| <= 5 lambda2 Ts afterwards (sgn switching at Ts = 1e-4 s, velocity filter at
    5000 rad/s)."""
    a_n, lam, l1, l2, ts = A_PSI, 3.5, 0.1, 4.0, 1e-4
    rho = 0.008  # N*m, < eta2 = 0.0175
    d = lambda t: 0.006 * math.sin(3.0 * t + 0.3)  # noqa: E731  |d| < rho
    t, _, sig = _generic_loop(a_n, lam, l1, l2, ts, 5000.0, 0.8, 2.0, d, q0=0.1)
    band = 5.0 * l2 * ts
    t_r = reaching_time_bound(sig[0], a_n * l2, rho, a_n)
    assert sig[0] == pytest.approx(2 * lam * 0.1)  # sigma0 = 2 Lambda e0
    k_r = int(np.argmax(np.abs(sig) <= band))
    assert t[k_r] <= t_r + 5 * ts
    assert np.abs(sig[k_r:]).max() <= band


# --- actuator -----------------------------------------------------------------------------------
def test_inverse_propeller_inverts_48():
    """Oracle: closed form of (48): w = sgn(tau) (-b + sqrt(b^2 + 4 a |tau|)) / (2a) inverts a w|w| + b w,
    for the one-directional main rotor (w >= 0) and the signed tail (w in [-1, 1])."""
    p = CE150Params()
    w_main = np.linspace(0.0, 1.0, 101)
    w_tail = np.linspace(-1.0, 1.0, 201)
    back_main = [inverse_propeller(propeller(w, p.a1, p.b1), p.a1, p.b1, 0.0) for w in w_main]
    back_tail = [inverse_propeller(propeller(w, p.a2, p.b2), p.a2, p.b2, 1.0) for w in w_tail]
    np.testing.assert_allclose(back_main, w_main, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(back_tail, w_tail, rtol=1e-12, atol=1e-15)
    assert inverse_propeller(-1e-3, p.a1, p.b1, 0.0) == pytest.approx(-1e-3 / p.b1)  # documented linear branch


def _stage(n_lead: int = 0, output: str = "torque"):
    """The actuator stage of the nominal CE 150 at Ts = 1 ms (T_c = 0.05 s on both axes)."""
    model = nominal(CE150Params())
    ap = actuator_params(ActuatorDesign(output, (n_lead, n_lead), (0.05, 0.05)), model, 1e-3)
    ast, fb = actuator_state(ap, model, np.zeros(3))
    return ap, ast, fb


def _volts(stage, tau1: float, tau2: float = 0.0) -> np.ndarray:
    ap, ast, fb = stage
    u = np.zeros(3)
    actuator_step(ap, ast, np.array([tau1, tau2, 0.0]), u, fb)
    return u


def test_actuator_saturates_to_table_i_and_reports_the_side():
    """Oracle: Table I input ranges u1 in [0, 0.6], u2 in [-0.3, 0.3] MU; inside, the static map is (48)^-1;
    the feedback names the saturated side and the torque the saturated command delivers."""
    st = _stage()
    assert list(_volts(st, 1.0, 1.0)[:2]) == [0.6, 0.3]
    assert st[2][0, FB_SIDE] == 1.0 and st[2][1, FB_SIDE] == 1.0
    assert st[2][0, 1] == pytest.approx(CE150Params().tau1(0.6), rel=1e-15)
    assert list(_volts(st, -1.0, -1.0)[:2]) == [0.0, -0.3]
    assert st[2][0, FB_SIDE] == -1.0 and st[2][1, FB_SIDE] == -1.0
    p = CE150Params()
    u = _volts(st, p.tau1(0.5), p.tau2(-0.2))
    assert u[0] == pytest.approx(0.5, rel=1e-12) and u[1] == pytest.approx(-0.2, rel=1e-12)
    assert st[2][0, FB_SIDE] == 0.0
    vst = _stage(output="voltage")  # voltage laws skip the map: only the limits
    assert list(_volts(vst, 0.45, -0.7)[:2]) == [0.45, -0.3]


@pytest.mark.parametrize("n_lead", [1, 2])
def test_lead_stage_has_unit_dc_gain_and_exact_zoh_response(n_lead):
    """Oracle: closed form of the lead ((T_m s + 1)/(T_c s + 1))^n: DC gain 1 (a constant torque converges to
    its static voltage) and, for one stage from rest, y_k = w + (T_m/T_c - 1) w exp(-k Ts / T_c)."""
    st = _stage(n_lead)
    w = 0.3
    tau = CE150Params().tau1(w)
    u = np.array([_volts(st, tau)[0] for _ in range(2000)])  # 2 s = 40 T_c
    assert u[-1] == pytest.approx(w, rel=1e-12)
    if n_lead == 1:
        k = np.arange(u.size)
        raw = w + (0.3 / 0.05 - 1.0) * w * np.exp(-k * 1e-3 / 0.05)
        np.testing.assert_allclose(u, np.clip(raw, 0.0, 0.6), rtol=1e-12, atol=1e-15)


# --- surface ------------------------------------------------------------------------------------
def test_sliding_variable_and_switching():
    """Oracle: closed forms. sigma = de + 2 Lambda e + Lambda^2 int(e) (erratum of (5)); switching is sgn for
    Phi = 0 (with sgn(0) = 0) and sat(sigma/Phi) for Phi > 0: linear inside the layer, +-1 outside."""
    for e, de, ie, lam in [(0.1, -0.2, 0.03, 3.5), (-1.0, 2.0, -0.5, 5.5), (0.0, 0.0, 0.0, 1.0)]:
        assert sliding_variable(e, de, ie, lam) == pytest.approx(de + 2 * lam * e + lam**2 * ie, rel=1e-15)
    for sig in (-3.0, -1e-12, 0.0, 1e-12, 2.0):
        assert switching(sig, 0.0) == np.sign(sig)
    for sig in np.linspace(-0.5, 0.5, 11):
        assert switching(sig, 0.5) == pytest.approx(sig / 0.5, rel=1e-15)
    assert switching(0.7, 0.5) == 1.0
    assert switching(-7.0, 0.5) == -1.0


# --- reference ----------------------------------------------------------------------------------
def test_prefilter_step_matches_analytic_response():
    """Oracle: closed form. A unit step through w^3/(s+w)^3 gives q = 1 - exp(-wt)(1 + wt + (wt)^2/2),
    dq = w exp(-wt) (wt)^2/2, ddq = w^2 exp(-wt) (wt - (wt)^2/2); the ZOH-exact discretisation matches at
    the samples."""
    w, ts = 2.0, 1e-3
    t = np.arange(8000) * ts
    out = prefilter(np.ones_like(t), w, ts, 0.0)
    x = w * t
    ex = np.exp(-x)
    np.testing.assert_allclose(out[:, 0], 1.0 - ex * (1.0 + x + x**2 / 2), atol=1e-12)
    np.testing.assert_allclose(out[:, 1], w * ex * x**2 / 2, atol=1e-11)
    np.testing.assert_allclose(out[:, 2], w**2 * ex * (x - x**2 / 2), atol=1e-10)
    # starting at q0 with r = q0 it stays at rest
    np.testing.assert_allclose(prefilter(np.full(100, 0.3), w, ts, 0.3), [[0.3, 0.0, 0.0]] * 100, atol=1e-14)


# --- the one-step contract ----------------------------------------------------------------------
def _closed_step(sc, ctrl):
    """Law step followed by the actuator stage, as the simulator composes them, from the run's start."""
    from ricsmc.sim.simulator import prepare

    run = prepare(sc, ctrl)
    ast, fb = run.ast0.copy(), run.fb0.copy()

    def step(state, t, y, r):
        cmd, new, _ = ctrl.step(state, t, y, r, fb)
        u = np.zeros(3)
        actuator_step(run.ap, ast, cmd, u, fb)
        return u, new

    return step, run


@pytest.mark.parametrize("name", ["ric-ismc", "dob-smc"])
def test_replaying_a_log_through_step_reproduces_u(name):
    """Oracle: determinism of the one step contract. Replaying the measured y and the reference of a simulated
    run through ``Controller.step`` and the actuator stage from the design's state reproduces the logged u bit
    for bit; ``step`` never modifies the state it is given."""
    sc = load_scenario("nominal", {"duration": 0.5, "sensor": {"noise_std_deg": 0.02, "quantize": True},
                                   "reference": {"psi": {"times": [0.0, 0.1, 30.0]}}})  # fmt: skip
    res = simulate(sc, name)
    ctrl = make_controller(sc, name)
    step, _ = _closed_step(sc, ctrl)
    state = ctrl.init()
    for k in range(res.t.size):
        before = state.copy()
        u, new = step(state, res.t[k], res.y[k], res.ref[k])
        assert np.array_equal(state, before)
        assert np.array_equal(u, res.u[k]), k
        state = new
    assert len(np.unique(res.u[:, :2], axis=0)) > 10  # a non-trivial command sequence was replayed


def test_dob_smc_trimmed_start_is_bumpless():
    """Oracle: closed form of the preload. At e = de = 0 with the DOB preloaded to d_hat = -tau0 the first
    command is the trim voltage."""
    sc = load_scenario("nominal", {"duration": 0.1})
    ctrl = make_controller(sc, "dob-smc")
    step, run = _closed_step(sc, ctrl)
    u, _ = step(ctrl.init(), 0.0, np.zeros(2), np.zeros((3, 3)))
    np.testing.assert_allclose(u[:2], run.u0[:2], rtol=1e-12)


@pytest.mark.parametrize("name", ["ric-ismc", "ric-ismc-retuned"])
def test_ric_ismc_trimmed_start_is_bumpless(name):
    """Oracle: closed form of the preload: at e = de = 0 the total torque (12) tau_eq + tau_dhat + tau_v
    equals tau0 wherever eta1 sigma + eta2 sw(sigma) = -tau0 has a solution: always with a boundary layer
    (retuned), and with sgn when |tau0| > eta2 (the paper-literal elevation: tau0 = 0.0383 > a_n*4).
    With sgn and |tau0| <= eta2 (paper-literal azimuth) there is none: the chattering average carries it."""
    sc = load_scenario("nominal", {"duration": 0.1})
    ctrl = make_controller(sc, name)
    step, run = _closed_step(sc, ctrl)
    u1, u2 = trim(sc.plant, 0.0, sc.ballast.initial)
    assert run.u0[0] == u1 and run.u0[1] == u2
    u, _ = step(ctrl.init(), 0.0, np.zeros(2), np.zeros((3, 3)))
    if name == "ric-ismc":
        np.testing.assert_allclose(u[0], u1, rtol=1e-9)
    else:
        np.testing.assert_allclose(u[:2], [u1, u2], rtol=1e-9)
