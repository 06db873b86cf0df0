"""The robust extensions of ``ric-ismc-aware`` (issue 14) and the command shaper, one oracle per test.

Unit tests call the compiled step directly on a hand-set state, so each extension is checked against its
defining formula: the model-based motor inversion, the conditional integrator, friction at the reference rate,
the disturbance feed-forward, the low-passed reaction input, and the slew-rate shaper of the reference.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ricsmc import load_scenario
from ricsmc._config import ConfigError
from ricsmc.actuator import FB_SIDE, FB_U, inverse_propeller
from ricsmc.laws import DesignModel
from ricsmc.laws import ric_ismc_aware as aw
from ricsmc.laws._spec import D_SIGMA, D_TAU
from ricsmc.plants import get_profile
from ricsmc.plants.ce150 import CE150Params, nominal
from ricsmc.synthesis.reference import AxisReference, ReferenceStream, prefilter, raw_signal, slew_limit

TS = 1e-3
NOM = nominal(CE150Params())
U0 = (0.56, 0.02, 0.0)


def _design(**kw):
    cfg = aw.RicIsmcAwareConfig(**kw)
    model = DesignModel(get_profile("ce150"), CE150Params(), NOM, (0.0, 0.0), U0)
    d = aw.design(cfg, model, TS)
    return np.array(d.params, dtype=float), np.array(d.state0, dtype=float)


def _step(P, S, y, r, u_applied=U0, side=(0.0, 0.0)):
    fb = np.zeros((2, 3))
    fb[0, FB_U], fb[1, FB_U] = u_applied[0], u_applied[1]
    fb[0, FB_SIDE], fb[1, FB_SIDE] = side
    cmd, diag = np.zeros(3), np.zeros((2, 4))
    aw.step(P, S, 0.0, np.asarray(y, float), np.asarray(r, float), fb, cmd, diag)
    return cmd, diag


def _ref(q=(0.0, 0.0), dq=(0.0, 0.0)):
    r = np.zeros((3, 3))
    r[0, 0], r[1, 0] = q
    r[0, 1], r[1, 1] = dq
    return r


# ------------------------------------------------------------------------------------------------ integrator
@pytest.mark.parametrize("err", [0.3, -0.3, 1e-3])
def test_conditional_integrator_is_frozen_exactly_while_sigma_is_outside_the_layer(err):
    """Oracle: the definition. integrator = conditional: int e advances by Ts e only while |sigma| <= Phi (and
    the input is not saturated against e); integrator = saturation advances it whatever sigma is."""
    phi = 0.2
    for mode in ("conditional", "saturation"):
        P, S = _design(integrator=mode, boundary_layer=(phi, phi), preload_integrator=False)
        S[:, aw.QH] = err  # observer at the measured angle: e = err on both axes
        ie0 = S[:, aw.IE].copy()
        _, diag = _step(P, S, (err, err), _ref())
        for i in range(2):
            e = S[i, aw.QH]
            outside = abs(diag[i, D_SIGMA]) > phi
            if mode == "conditional" and outside:
                assert S[i, aw.IE] == ie0[i]
            else:
                assert S[i, aw.IE] == pytest.approx(ie0[i] + TS * e, rel=0, abs=1e-15)
    assert abs(err) < 0.01 or outside  # the large errors do test the frozen branch


# ---------------------------------------------------------------------------------------- model compensation
def test_friction_at_the_reference_rate_is_the_nominal_friction_law_of_the_reference():
    """Oracle: (41), (45). With friction_rate = reference the compensation is C tanh(v_r/v_c) + B v_r at the
    reference rate v_r, not at the estimate: the torque difference of the two designs on the same state is
    f(v_r) - f(v_hat), f(v) = C tanh(v/v_c) + B v, per axis."""
    vr, vhat = (0.4, -0.7), (0.1, 0.2)
    taus = {}
    for mode in ("estimate", "reference"):
        P, S = _design(friction_rate=mode)
        S[:, aw.VH] = vhat
        _, diag = _step(P, S, (0.0, 0.0), _ref(dq=vr))
        taus[mode] = diag[:, D_TAU].copy()
        vh = S[:, aw.VH].copy()  # the estimate after the observer's update (the same in both designs)

    def f(i, v):
        return NOM.coulomb[i] * math.tanh(v / NOM.v_coulomb) + NOM.viscous[i] * v

    for i in range(2):
        assert taus["reference"][i] - taus["estimate"][i] == pytest.approx(f(i, vr[i]) - f(i, vh[i]), rel=1e-9)


def test_friction_smoothing_spreads_the_coulomb_term_of_the_reference_compensation():
    """Oracle: the definition. With friction_smoothing = v_s the compensation at the reference rate is
    C tanh(v_r/v_s) + B v_r: against the default (v_s = v_coulomb) the torque differs by
    C (tanh(v_r/v_s) - tanh(v_r/v_c)) per axis; v_s = 0 is the default to the last bit. The rates are small
    (0.01, -0.02 rad/s) so that the two tanh differ by far more than the tolerance."""
    vr, vs = (0.01, -0.02), (0.2, 0.05)
    taus = {}
    for smoothing in ((0.0, 0.0), vs):
        P, S = _design(friction_rate="reference", friction_smoothing=smoothing)
        _, diag = _step(P, S, (0.0, 0.0), _ref(dq=vr))
        taus[smoothing] = diag[:, D_TAU].copy()
    P0, S0 = _design(friction_rate="reference")
    _, diag0 = _step(P0, S0, (0.0, 0.0), _ref(dq=vr))
    assert np.array_equal(diag0[:, D_TAU], taus[(0.0, 0.0)])
    for i in range(2):
        want = NOM.coulomb[i] * (math.tanh(vr[i] / vs[i]) - math.tanh(vr[i] / NOM.v_coulomb))
        assert taus[vs][i] - taus[(0.0, 0.0)][i] == pytest.approx(want, rel=1e-9)
        assert abs(want) > 1e-3 * NOM.coulomb[i]


def test_friction_feedback_evaluates_the_compensation_at_the_demanded_rate():
    """Oracle: the definition. With friction_feedback = k_f the friction compensation is f(v_d), f(v) =
    C tanh(v/v_s) + B v, at the demanded rate v_d = v_r - k_f (q_hat - r) instead of v_r: against k_f = 0 the
    torque differs by f(v_d) - f(v_r) per axis, q_hat the observer's angle after its update. The errors are
    chosen of opposite signs so that a sign flip of k_f or of the error would change the torque's sign."""
    vr, err, kf, vs = (0.01, -0.02), (0.02, -0.03), (1.3, 0.6), (0.05, 0.04)
    taus, qh = {}, {}
    for k in ((0.0, 0.0), kf):
        P, S = _design(friction_rate="reference", friction_smoothing=vs, friction_feedback=k)
        S[:, aw.QH] = err
        _, diag = _step(P, S, err, _ref(dq=vr))
        taus[k], qh[k] = diag[:, D_TAU].copy(), S[:, aw.QH].copy()
    assert np.array_equal(qh[kf], qh[(0.0, 0.0)])

    def f(i, v):
        return NOM.coulomb[i] * math.tanh(v / vs[i]) + NOM.viscous[i] * v

    for i in range(2):
        vd = vr[i] - kf[i] * qh[kf][i]
        want = f(i, vd) - f(i, vr[i])
        # the compensation enters the torque with the sign that opposes the modelled friction: tau += f
        assert taus[kf][i] - taus[(0.0, 0.0)][i] == pytest.approx(want, rel=1e-9)
        assert abs(want) > 0.1 * NOM.coulomb[i]


def test_disturbance_feed_forward_subtracts_the_observers_estimate():
    """Oracle: the definition. disturbance_gain g_d adds -g_d d_hat to the torque demand of each axis (a flipped
    sign or a dropped term changes the difference)."""
    taus = {}
    for on in (False, True):
        P, S = _design(disturbance_gain=(0.7, 0.4) if on else (0.0, 0.0))
        S[:, aw.DH] = (2e-3, -1e-3)
        _, diag = _step(P, S, (0.01, -0.02), _ref())
        taus[on] = diag[:, D_TAU].copy()
        dh = S[:, aw.DH].copy()
    assert np.allclose(taus[True] - taus[False], -np.array([0.7, 0.4]) * dh, rtol=1e-12, atol=0)
    assert np.all(np.abs(dh) > 5e-4)


def test_reaction_input_is_low_passed_by_a_first_order_lag():
    """Oracle: closed form of the discrete first-order lag x_n = e x_{n-1} + (1 - e) u, e = exp(-Ts/T_f): from
    x_0 under a constant u1, x_n = u1 + (x_0 - u1) e^n. reaction_filter_tc = 0 passes u1 as applied."""
    tf, u1, n = 0.4, 0.45, 300
    P, S = _design(reaction_filter_tc=tf)
    x0 = S[1, aw.RU]
    assert x0 == U0[0]
    for _ in range(n):
        _step(P, S, (0.0, 0.0), _ref(), u_applied=(u1, 0.0))
    e = math.exp(-TS / tf)
    assert S[1, aw.RU] == pytest.approx(u1 + (x0 - u1) * e**n, rel=1e-12)
    P, S = _design(reaction_filter_tc=0.0)
    _step(P, S, (0.0, 0.0), _ref(), u_applied=(u1, 0.0))
    assert S[1, aw.RU] == u1


def test_model_inversion_drives_the_motor_model_to_the_rotor_speed_of_the_demand():
    """Oracle: the motor model's steady state (speed = gain u) and the inverse rotor curve (48). With
    motor_inversion = model the law outputs voltages; fed back as the applied voltages under a constant demand,
    the model's rotor speed converges to w_d = prop^-1(tau) and the voltage to w_d / gain; the first voltage
    is the documented two-stage formula u = (wa + g (wm + g (w_d - wm) - wa)) / gain, g = T_m / T_c."""
    P, S = _design(motor_inversion="model", motor_tc=(0.1, 0.12))
    S[:, aw.WA] = (0.5, 0.01)
    S[:, aw.WM] = (0.52, 0.0)
    tau = np.array([0.041, 0.004])
    u = np.array(U0[:2])
    for k in range(4000):
        cmd = np.zeros(3)
        wa, wm = S[:, aw.WA].copy(), S[:, aw.WM].copy()
        # advance the model as the step does (one period of the applied u), then invert
        for i in range(2):
            c = aw.motor_zoh(NOM.motor_order[i], NOM.motor_T[i], NOM.motor_gain[i], TS)
            phi, gam = c[0], c[1]
            w2 = phi @ np.array([wa[i], wm[i]]) + gam * u[i]
            S[i, aw.WA], S[i, aw.WM] = w2
            cmd[i] = aw._invert_motor.py_func(P, S, i, tau[i])
            if k == 0:
                g = NOM.motor_T[i] / (0.1, 0.12)[i]
                w_d = inverse_propeller(tau[i], NOM.prop_a[i], NOM.prop_b[i], 1.0 if NOM.prop_signed[i] else 0.0)
                expect = (w2[0] + g * (w2[1] + g * (w_d - w2[1]) - w2[0])) / NOM.motor_gain[i]
                assert cmd[i] == pytest.approx(expect, rel=1e-12)
        u = cmd[:2]
    for i in range(2):
        w_d = inverse_propeller(tau[i], NOM.prop_a[i], NOM.prop_b[i], 1.0 if NOM.prop_signed[i] else 0.0)
        assert S[i, aw.WM] == pytest.approx(w_d, rel=1e-6)
        assert u[i] == pytest.approx(w_d / NOM.motor_gain[i], rel=1e-6)


def test_model_inversion_needs_the_observer():
    """Oracle: the documented constraint (the motor model is the observer's); the error names the field."""
    with pytest.raises(ConfigError, match="motor_inversion"):
        _design(motor_inversion="model", estimator="filter")


# ------------------------------------------------------------------------------------------- command shaper
def test_slew_limit_is_a_ramp_of_slope_r_to_each_level():
    """Oracle: closed form. A step of height A from x0 under |dx/dt| <= R is the ramp x0 + R t up to t = A/R,
    then the level; the returned state is the last sample."""
    r = np.full(2000, 0.5)
    out = np.empty_like(r)
    step = 0.6 * TS  # R = 0.6 rad/s
    last = slew_limit(r, 0.0, step, out)
    k = np.arange(1, r.size + 1)
    assert np.allclose(out, np.minimum(k * step, 0.5), rtol=0, atol=1e-13)
    assert last == out[-1] == 0.5


@pytest.mark.parametrize("w", [0.6667, 1.5, 4.0])
def test_shaped_reference_respects_its_rate_and_acceleration_bounds(w):
    """Oracle: the bounds of the module docstring: |dq_ref| <= R and |ddq_ref| <= 2 e^-2 w R, since the
    prefilter's impulse response is positive with peak 2 e^-2 w... at t = 2/w (and the shaped signal moves by
    at most R Ts per period)."""
    rate = 40.0
    ax = AxisReference(kind="steps", times=(0.0, 5.0, 35.0), values_deg=(0.0, 120.0, -120.0), smoothing=w,
                       max_rate_deg_s=rate)  # fmt: skip
    t = np.arange(0, 100.0, TS)
    out = ReferenceStream(ax, TS, 0.0, -130.0, 130.0, "reference.phi").chunk(t)
    R = math.radians(rate)
    assert np.max(np.abs(out[:, 1])) <= R * (1 + 1e-9)
    if w >= 1.5:  # the limit is reached (240 deg at 40 deg/s take 6 s, long against the prefilter's 3/w)
        assert np.max(np.abs(out[:, 1])) > 0.9 * R
    assert np.max(np.abs(out[:, 2])) <= 2 * math.exp(-2) * w * R * (1 + 1e-3)
    assert out[-1, 0] == pytest.approx(math.radians(-120.0), abs=1e-6)  # reaches the level, no overshoot
    assert np.min(out[:, 0]) >= math.radians(-120.0) - 1e-9


def test_shaper_off_is_the_plain_prefilter_to_the_last_bit():
    """Oracle: second implementation. max_rate_deg_s = 0 gives the prefilter of the raw signal, bit for bit,
    also when produced in chunks."""
    ax = AxisReference(kind="steps", times=(0.0, 1.0, 3.0), values_deg=(0.0, 30.0, -40.0), smoothing=1.5)
    t = np.arange(0, 6.0, TS)
    whole = prefilter(raw_signal(ax, t, -45, 45, "r"), 1.5, TS, 0.0)
    st = ReferenceStream(ax, TS, 0.0, -45.0, 45.0, "r")
    parts = np.vstack([st.chunk(t[:2500]), st.chunk(t[2500:])])
    assert np.array_equal(whole, parts)


def test_shaper_in_the_scenario_shapes_the_logged_reference():
    """Oracle: the rate bound, on the logged reference of a run (the shaped reference is what the result and
    the log carry). Rate field bad input names the field and its range."""
    from ricsmc import simulate

    sc = load_scenario("paper-sim", {"duration": 12.0, "reference": {"phi": {"max_rate_deg_s": 20.0}}})
    res = simulate(sc, "pid")
    rate = np.diff(res.phi_ref) / np.diff(res.t)
    assert np.max(np.abs(rate)) <= math.radians(20.0) * (1 + 1e-6)
    with pytest.raises(ConfigError, match=r"reference\.phi\.max_rate_deg_s"):
        load_scenario("paper-sim", {"reference": {"phi": {"max_rate_deg_s": -1.0}}})


def test_scenario_shaper_is_the_same_for_every_controller():
    """Oracle: invariance. The shaped reference does not depend on the controller (it is part of the scenario)."""
    from ricsmc import simulate

    sc = load_scenario("paper-sim", {"duration": 8.0, "reference": {"psi": {"max_rate_deg_s": 15.0}}})
    a, b = simulate(sc, "pid"), simulate(sc, "dob-smc-tuned")
    assert np.array_equal(a.psi_ref, b.psi_ref) and np.array_equal(a.phi_ref, b.phi_ref)
    assert dataclasses.is_dataclass(sc.reference.psi)


@pytest.mark.parametrize("order", [3, 4])
def test_observer_error_dynamics_have_the_designed_poles_of_each_order(order):
    """Oracle: pole placement. The characteristic polynomial of (I - L C) Ad equals (z - exp(-omega_o Ts))^n,
    n = 3 (q, q', d) or 4 (q, q', d, d'); compared by coefficients (a repeated root is ill-conditioned)."""
    w = 6.0
    P, _ = _design(observer_order=(order, order), observer_bandwidth=(w, w))
    for i in range(2):
        ad, _ = aw.observer_model(NOM.inertia[i], TS, order)
        gain = np.r_[P[i, aw.LG : aw.LG + 3], P[i, aw.LG4]][:order]
        c = np.zeros(order)
        c[0] = 1.0
        m = (np.eye(order) - np.outer(gain, c)) @ ad
        assert np.allclose(np.poly(m), np.poly([math.exp(-w * TS)] * order), rtol=0, atol=1e-10)
        if order == 3:
            assert P[i, aw.LG4] == 0.0 and np.all(P[i, aw.AX4 : aw.AX4 + 3] == 0.0)
