"""Oracle tests of the literature baselines ``pid``, ``dob`` and ``fuzzy`` (docs/baselines.md).

Each test names its oracle in its docstring. Runs on the twin use the nominal plant (no uncertainty, no noise,
no wind) unless they say otherwise; law-level tests drive the compiled helpers of each law directly.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from ricsmc import ConfigError
from ricsmc.actuator import FB_TAU, FB_U
from ricsmc.analysis.loop import loop_analysis
from ricsmc.laws import dob, fuzzy, pid
from ricsmc.laws._baseline import closed_loop_poles
from ricsmc.laws._spec import D_DHAT, ND
from ricsmc.scenario import load_scenario
from ricsmc.sim.simulator import make_controller, simulate

BASELINES = ("pid", "dob", "fuzzy")
HOVER = {"ce150": "nominal", "trms-33-220": "trms-hover"}
NO_COULOMB = {"ce150": {"C_psi": 0.0, "C_phi": 0.0}, "trms-33-220": {"B2_psi": 0.0, "B2_phi": 0.0}}


# --------------------------------------------------------------------------------------------------
# hover with a constant disturbance: integral action removes the steady-state error
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("profile", sorted(HOVER))
@pytest.mark.parametrize("name", BASELINES)
def test_hover_at_zero_elevation_with_zero_steady_state_error(profile, name):
    """Oracle: the final value theorem. Each baseline has integral action (the PID's and the fuzzy law's integral,
    the DOB's 1 - Q(s) with a zero at s = 0), so a constant torque on both axes leaves no steady-state error.
    Nominal twin at rest at psi = 0, the integral not preloaded (the law finds the hover torque itself), exact
    encoder, torque steps of 10 % of the gravity torque at 2 s: over the last 5 s of 80 s the error is below
    0.5 % of its peak on each axis (the slowest designed pole, 0.2 rad/s, leaves e^-14 of it), while without the
    integral (PID with r_i = 1e-3) the elevation keeps more than 20 % of its peak. The theorem needs a linear
    loop: the Coulomb friction (an estimate) is set to 0; with it the integral still removes the error, but by
    slow stick-slip."""
    sc0 = load_scenario(HOVER[profile])
    tau = 0.1 * sc0.profile.nominal(sc0.plant).tau_g
    over = {
        "duration": 80.0, "plant": NO_COULOMB[profile], "initial": {"psi_deg": 0.0, "phi_deg": 0.0, "trim": True},
        "reference": {"psi": {"kind": "constant", "values_deg": [0.0]},
                      "phi": {"kind": "constant", "values_deg": [0.0]}},
        "torque_steps": {"times": [2.0], "psi": [tau], "phi": [-0.5 * tau]},
        "controllers": {name: {"preload_integrator": False}},
    }  # fmt: skip
    res = simulate(load_scenario(HOVER[profile], over), name)
    err = np.abs(res.error())
    peak, tail = err.max(axis=0), err[res.t >= 75.0].max(axis=0)
    assert res.status == "ok" and np.all(peak > 1e-3) and np.all(tail < 5e-3 * peak), (name, profile, peak, tail)
    if name == "pid":
        flat = {**over, "controllers": {name: {"preload_integrator": False, "integral_pole": [1e-3, 1e-3]}}}
        err0 = np.abs(simulate(load_scenario(HOVER[profile], flat), name).error())
        assert err0[res.t >= 75.0, 0].max() > 0.2 * err0[:, 0].max()


# --------------------------------------------------------------------------------------------------
# PID: the closed-loop poles on the linearised axis are the designed ones
# --------------------------------------------------------------------------------------------------
def _fast_ce150(gravity: str, design_deg: float) -> object:
    """CE 150 nominal with near-ideal motors (T = 1 ms), no lead, a fast derivative filter and no gyroscopic
    coupling: the loop left is the one the pole placement designs for, one per axis."""
    pid_cfg = {"gravity": gravity, "design_psi_deg": design_deg, "lead_stages": [0, 0],
               "velocity_cutoff": [800.0, 800.0], "omega": [2.0, 1.5], "zeta": [0.7, 1.2],
               "integral_pole": [0.5, 0.3]}  # fmt: skip
    plant = {"T1": 1e-3, "T2": 1e-3, "k_G": 0.0}  # k_G = 0: no gyroscopic coupling between the axes off psi = 0
    return load_scenario("nominal", {"plant": plant, "controllers": {"pid": pid_cfg}})


@pytest.mark.parametrize(("gravity", "design_deg"), [("reference", 20.0), ("measured", 0.0)])
def test_pid_closed_loop_poles_are_the_designed_ones(gravity, design_deg):
    """Oracle: the design's pole placement, checked on the twin's own linearisation. ``loop_analysis`` linearises
    the twin (plant kernel + compiled PID step + actuator stage) at psi = 20 deg; mapped to s = ln(z)/Ts, its
    closed-loop eigenvalues contain the configured (s^2 + 2 zeta w s + w^2)(s + r_i w) of both axes within
    1.5 % (what is left of the 1 ms motors and the 800 rad/s derivative filter: first order in 1/wf).
    Designed at 20 deg with gravity fed forward at the reference, the stiffness tau_g cos(psi) is in the model;
    designed at 0 deg with gravity compensated at the measured angle, the compensation removes it, so the
    poles hold at 20 deg as well."""
    sc = _fast_ce150(gravity, design_deg)
    la = loop_analysis(sc, "pid", math.radians(20.0))
    assert la.stable
    # the closed loop from the elevation's return ratio L = C (zI - A)^-1 B: 1 + L = 0 <=> eig(A - B C)
    L = la.loops[0]
    eig = np.linalg.eigvals(np.asarray(L.A) - np.asarray(L.B) @ np.asarray(L.C))
    assert np.abs(eig).max() == pytest.approx(la.closed_loop_radius, rel=1e-9)
    s = np.log(eig[np.abs(eig) > 1e-12].astype(complex)) / sc.Ts
    cfg = sc.controller_config("pid")
    for i in range(2):
        for p in closed_loop_poles(cfg.omega[i], cfg.zeta[i], cfg.integral_pole[i]):
            assert np.min(np.abs(s - p)) < 0.015 * abs(p), (i, p, s[np.argmin(np.abs(s - p))])


def test_pid_gains_place_the_poles_of_the_third_order_loop():
    """Oracle: the characteristic polynomial. a s^3 + (b + Kd) s^2 + (k + Kp) s + Ki has roots at the chosen
    poles, for a stable, an unstable (k < 0) and a damped axis."""
    for a, b, k in ((0.00437, 0.00184, 0.027), (0.00437, 0.00184, -0.027), (0.02, 0.1, 0.0)):
        poles = closed_loop_poles(2.5, 0.8, 0.4)
        kp, ki, kd = pid.pid_gains(a, b, k, poles)
        roots = np.roots([a, b + kd, k + kp, ki])
        assert np.allclose(np.sort_complex(roots), np.sort_complex(poles), rtol=1e-9, atol=1e-12)


# --------------------------------------------------------------------------------------------------
# feed-forward and anti-windup
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["pid", "fuzzy"])
def test_feedforward_torque_is_the_nominal_model(name):
    """Oracle: the nominal model evaluated by hand (NominalModel). On the reference with zero error and an empty
    integral, the elevation torque is a q''_ref + b q'_ref + tau_g sin(q_ref + offset) and the azimuth torque
    a q''_ref + b q'_ref + K u1 (the reaction filter at its steady state for the applied u1)."""
    sc = load_scenario("nominal", {"controllers": {name: {"preload_integrator": False}}})
    ctrl = make_controller(sc, name)
    nom = sc.profile.nominal(sc.plant)
    q, dq, ddq = 0.3, 0.2, -0.5
    state = ctrl.init()
    if name == "pid":
        a_b = [(b["a"], b["b"]) for b in ctrl.design.info["body"]]
    else:
        a_b = [(nom.inertia[i], nom.viscous[i]) for i in range(2)]
    y = np.array([0.0, q])
    r = np.array([[0.0, 0.0, ddq], [q, dq, ddq], [0.0, 0.0, 0.0]])
    # the azimuth's rate filter at its steady state on the ramp q + dq t: v_hat = dq, q - x1 = 2 zf dq / wf
    mod = pid if name == "pid" else fuzzy
    wf, zf = ctrl.design.params[1, mod.WF], ctrl.design.params[1, mod.ZF]
    state[1, mod.VF1], state[1, mod.VF2] = q - 2.0 * zf * dq / wf, dq
    fb = np.zeros((2, 3))
    fb[0, FB_U] = float(ctrl.design.state0[1, pid.FS + 2] if name == "pid" else ctrl.design.state0[1, fuzzy.FS + 2])
    cmd, _, _ = ctrl.step(state, 0.0, y, r, fb)
    want0 = a_b[0][0] * ddq + nom.gravity(0.0)
    want1 = a_b[1][0] * ddq + a_b[1][1] * dq + nom.reaction_K * fb[0, FB_U]
    assert cmd[0] == pytest.approx(want0, rel=1e-9, abs=1e-15)
    assert cmd[1] == pytest.approx(want1, rel=1e-9, abs=1e-15)


@pytest.mark.parametrize("name", ["pid", "fuzzy"])
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_back_calculation_settles_at_its_equilibrium_beyond_the_limit(name, side):
    """Oracle: the back-calculation equilibrium. Held against a saturated actuator with a constant error e, the
    integral integrates e + (tau - tau_lim)/(Ki Tt) and so settles where tau = tau_lim - Ki Tt e: the command
    rests a bounded distance beyond the limit instead of winding up (which it does without anti-windup)."""
    sc = load_scenario("nominal")
    ctrl = make_controller(sc, name)
    P, S = ctrl.design.params, ctrl.init()
    mod = pid if name == "pid" else fuzzy
    i = 1  # azimuth: no gravity term
    ki, inv_tt = P[i, mod.KI], P[i, mod.INV_TT]
    e = -side * 0.05  # an error that asks for a torque of sign `side`
    tau_lim = side * 0.004
    fb = np.zeros((2, 3))
    fb[i, FB_TAU] = tau_lim
    diag = np.zeros((2, ND))
    for _ in range(200_000):  # 200 s at 1 ms
        tau = mod.axis_torque(P, S, i, e, 0.0, 0.0, 0.0, fb, 0.0, diag)
    assert tau == pytest.approx(tau_lim - ki * e / inv_tt, rel=1e-6)
    S2 = ctrl.init()
    P2 = P.copy()
    P2[i, mod.INV_TT] = 0.0
    for _ in range(200_000):
        tau2 = mod.axis_torque(P2, S2, i, e, 0.0, 0.0, 0.0, fb, 0.0, diag)
    assert abs(tau2 - tau_lim) > 10 * abs(tau - tau_lim)


# --------------------------------------------------------------------------------------------------
# DOB: d_hat follows d through Q(s)
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("order", [2, 3])
def test_dob_estimate_is_the_disturbance_through_q(order):
    """Oracle: the closed form of Q's step response. On the exact nominal plant a_n q'' = tau + d (tau and d held
    over each period, integrated exactly), in closed loop with the DOB law (no model part), a step d0 at 0.5 s
    gives d_hat(t) = d0 (1 - e^{-wq t} sum_{j<n} (wq t)^j / j!) within 0.5 % of d0, for n = 2 and 3."""
    sc = load_scenario("nominal", {"controllers": {"dob": {"compensate_model": False, "q_order": [order, order],
                                                             "q_bandwidth": [8.0, 8.0]}}})  # fmt: skip
    ctrl = make_controller(sc, "dob")
    P, S = ctrl.design.params, ctrl.init()
    a_n, ts, wq = P[0, dob.A_N], sc.Ts, 8.0
    S[0, dob.XU] = 0.0  # start at rest, no torque
    q, v = S[0, dob.Q_PREV], 0.0
    d0, t0 = 0.01, 0.5
    n = int(3.0 / ts)
    dh, tt = np.empty(n), np.arange(n) * ts
    fb, diag = np.zeros((2, 3)), np.zeros((2, ND))
    for k in range(n):
        tau = dob.axis_torque(P, S, 0, q, 0.0, 0.0, 0.0, fb, 0.0, diag)
        dh[k] = diag[0, D_DHAT]
        d = d0 if tt[k] >= t0 else 0.0
        acc = (tau + d) / a_n
        q, v = q + v * ts + 0.5 * acc * ts * ts, v + acc * ts
        fb[0, FB_TAU] = tau
    # d_hat at t_k sees the disturbance applied up to t_k (the step enters with the period after t0)
    want = d0 * dob.q_step_response(np.maximum(tt - t0 - ts, 0.0), wq, order) * (tt > t0)
    assert np.max(np.abs(dh - want)) < 5e-3 * d0


def test_q_filter_realisation_has_the_binomial_transfer_function():
    """Oracle: the transfer function. The ZOH chain of ``q_filter`` is the exact discretisation of
    (wq/(s + wq))^n: its discrete poles are exp(-wq Ts) (n-fold) and its DC gain 1; C2, D2 give s^2 Q."""
    import control as ct

    for n in (2, 3):
        phi, gam, c2, d2 = dob.q_filter(5.0, n, 1e-3)
        assert np.allclose(np.linalg.eigvals(phi), math.exp(-5e-3), atol=1e-4)
        dc = np.linalg.solve(np.eye(n) - phi, gam)
        assert dc[0] == pytest.approx(1.0, rel=1e-12) and np.allclose(dc[1:], 0.0, atol=1e-12)
        s = ct.tf("s")
        want = ct.c2d(s**2 * (5.0 / (s + 5.0)) ** n, 1e-3, "zoh") if n == 3 else None
        if want is not None:  # s^2 Q strictly proper for n = 3: compare with the ZOH of the continuous one
            got = ct.ss(phi, gam[:, None], c2[None, :], [[d2]], 1e-3)
            w = np.array([0.5, 3.0, 20.0])
            assert np.allclose(got(np.exp(1j * w * 1e-3)).ravel(), want(np.exp(1j * w * 1e-3)).ravel(), rtol=1e-6)


# --------------------------------------------------------------------------------------------------
# fuzzy: the rule table in closed form
# --------------------------------------------------------------------------------------------------
def _sugeno(x: float, y: float) -> float:
    """A generic zero-order Sugeno engine: 7 triangular membership functions per input (shoulders outside), the
    documented rule base F_ij = L[sat(i + j)], product AND, weighted mean."""
    centres = np.linspace(-1.0, 1.0, 7)
    L = (-1.0, -0.8, -0.5, 0.0, 0.5, 0.8, 1.0)

    def mu(v: float) -> np.ndarray:
        v = min(max(v, -1.0), 1.0)
        return np.maximum(0.0, 1.0 - np.abs(v - centres) * 3.0)

    mx, my = mu(x), mu(y)
    num = den = 0.0
    for i, j in itertools.product(range(7), range(7)):
        w = mx[i] * my[j]
        num += w * L[min(max(i + j - 6, -3), 3) + 3]
        den += w
    return num / den


def _surface(P: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.array([fuzzy.surface(P, 0, float(a), float(b)) for a, b in zip(x.ravel(), y.ravel(), strict=True)])


def test_fuzzy_closed_form_equals_the_sugeno_inference():
    """Oracle: a second implementation. The compiled surface (bilinear interpolation of the 7 x 7 table) equals a
    plain product-inference, weighted-mean Sugeno engine of the documented rule base, at random points inside and
    beyond the input range."""
    ctrl = make_controller(load_scenario("nominal"), "fuzzy")
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-1.3, 1.3, 400), rng.uniform(-1.3, 1.3, 400)
    got = _surface(ctrl.design.params, x, y)
    want = np.array([_sugeno(a, b) for a, b in zip(x, y, strict=True)])
    assert np.allclose(got, want, rtol=0.0, atol=1e-13)


def test_fuzzy_surface_is_odd_and_monotone_with_the_designed_slope():
    """Oracle: the designed symmetry and order. F(-x, -y) = -F(x, y) on a grid (beyond the range too); F is
    non-decreasing along x and along y; F(0, 0) = 0, |F| <= 1; and the slope at the origin is s0 = 1.5, so the
    linear equivalent gains are Kp = U s0/E, Kd = U s0/E' as the design uses."""
    ctrl = make_controller(load_scenario("nominal"), "fuzzy")
    P = ctrl.design.params
    g = np.linspace(-1.2, 1.2, 97)
    X, Y = np.meshgrid(g, g, indexing="ij")
    F = _surface(P, X, Y).reshape(X.shape)
    Fm = _surface(P, -X, -Y).reshape(X.shape)
    assert np.allclose(F, -Fm, atol=1e-15)
    assert np.all(np.diff(F, axis=0) >= -1e-15) and np.all(np.diff(F, axis=1) >= -1e-15)
    assert fuzzy.surface(P, 0, 0.0, 0.0) == 0.0 and np.abs(F).max() <= 1.0
    h = 1e-6
    assert fuzzy.surface(P, 0, h, 0.0) / h == pytest.approx(fuzzy.S0, rel=1e-6)
    assert fuzzy.surface(P, 0, 0.0, h) / h == pytest.approx(fuzzy.S0, rel=1e-6)
    assert fuzzy.S0 == 1.5 and ctrl.design.info["linear_equivalent"][0]["Kp"] == pytest.approx(
        ctrl.config.u_scale[0] * 1.5 / ctrl.config.e_scale[0])  # fmt: skip


# --------------------------------------------------------------------------------------------------
# configuration errors name the field
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("name", "table", "match"),
    [
        ("pid", {"omega": [0.0, 2.0]}, r"controllers\.pid\.omega\[0\] must be in \[0\.01, 200\]"),
        ("pid", {"omega": [0.05, 2.0], "zeta": [0.1, 1.0]}, r"controllers\.pid\.omega\[0\] \(elevation\)"),
        ("pid", {"design_psi_deg": 60.0}, r"controllers\.pid\.design_psi_deg must be in \[-45, 45\] deg"),
        ("pid", {"gravity": "up"}, r"controllers\.pid\.gravity must be one of measured, reference, off"),
        ("pid", {"velocity_cutoff": [5000.0, 20.0]}, r"controllers\.pid\.velocity_cutoff\[0\] \(elevation\)"),
        (
            "dob",
            {"q_bandwidth": [800.0, 5.0]},
            r"controllers\.dob\.q_bandwidth\[0\] \(elevation\) must be <= 0\.5/Ts = 500",
        ),
        ("dob", {"q_order": [1, 2]}, r"controllers\.dob\.q_order\[0\] must be in \[2, 3\]"),
        ("fuzzy", {"e_scale": [0.0, 0.3]}, r"controllers\.fuzzy\.e_scale\[0\] must be in \[0\.0001, 10\] rad"),
        ("fuzzy", {"lead": 1}, r"unknown key 'lead' in controllers\.fuzzy"),
    ],
)
def test_bad_config_names_the_field(name, table, match):
    """Oracle: the error contract (ConfigError naming the field and its allowed range or cause)."""
    with pytest.raises(ConfigError, match=match):
        sc = load_scenario("nominal", {"controllers": {name: table}})
        make_controller(sc, name)


def test_design_elevation_outside_the_trimmable_range_names_the_field():
    """Oracle: the error contract. The TRMS nominal model can hold the pitch to about 60 deg; a design elevation
    where the linearisation has no trim names ``design_psi_deg`` and the cause."""
    sc = load_scenario("trms-hover", {"plant": {"u1_max": 0.5}, "controllers": {"pid": {"design_psi_deg": 59.9}}})
    with pytest.raises(ConfigError, match=r"controllers\.pid\.design_psi_deg = 59\.9 deg: the nominal twin"):
        make_controller(sc, "pid", np.zeros(3))
