"""Exact oracles for the MPC's QP bounds, the actuator stage's outputs and the baselines' derived constants
(issue 16).

Each test names its oracle in its docstring. The oracles are written here from the documents, not from the
design's own output:

* **MPC constraints** (:mod:`ricsmc.laws.mpc` docstring, docs/baselines_model_based.md): every row of each
  design point's QP is one of the documented constraints (model equalities, u_min - u0 <= v_k <= u_max - u0,
  y_min + m - y0 - eps_k <= C xi_k <= y_max - m - y0 + eps_k, eps_k >= 0) with its bound computed here from
  the scenario's Table I limits (``profile.input_limits``), its angle limits (``profile.output_limits_deg``)
  and the configured ``output_margin_deg``, also as updated before each solve.
* **Actuator stage** (:mod:`ricsmc.actuator` docstring): every output u1, u2, u3 lies within the scenario's
  limits and equals the saturation of the command, for voltage and torque laws, in the stage itself, in the
  kernel entry the real-time loop calls and in a simulated open-loop run.
* **Derived constants** of ``pid``, ``fuzzy``, ``dob``, ``dob-smc``, ``lqg``, ``plq`` and ``mpc``: the formulas of
  their module docstrings and docs/baselines.md, docs/baselines_model_based.md evaluated here (pole-placement
  gains, the back-calculation time constant Tt = sqrt(Ti Td), the fuzzy law's linear equivalent, the switching
  gain and sliding band, the Bryson weights and X0, the Kalman gain from an independently integrated noise
  covariance, the MPC's terminal cost and target map from python-control).
"""

from __future__ import annotations

import dataclasses
import math

import control as ct
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from ricsmc.actuator import FB_SIDE, FB_U, ActuatorDesign, actuator_params, actuator_step
from ricsmc.laws import DesignModel, dob, dob_smc, fuzzy, lqg, mpc, pid, plq
from ricsmc.scenario import load_scenario
from ricsmc.sim.simulator import make_controller, simulate

TS = 1e-3
REL = 1e-12


def _design_model(sc) -> DesignModel:
    return DesignModel(sc.profile, sc.plant, sc.profile.nominal(sc.plant))


# --------------------------------------------------------------------------------------------------------------
# MPC: the QP's bounds are the configured limits and margins
# --------------------------------------------------------------------------------------------------------------
def _documented_constraints(pt, N, n, u_lim, y_lim_deg, margin_deg):
    """The documented inequality rows {(nonzeros of the row) -> (lower, upper)} of the QP at one design point.

    Variables (module docstring): xi_1..xi_N (n each), v_0..v_{N-1} (2 each), eps_1..eps_N (2 each).
    """
    ov, oe = N * n, N * n + 2 * N
    u0, y0, C = pt.model.u0, pt.model.y0, pt.model.C
    out = {}
    for k in range(N):
        for c in range(2):
            v = ov + 2 * k + c
            out[((v, 1.0),)] = (u_lim[c][0] - u0[c], u_lim[c][1] - u0[c])  # Table I, in deviations
            y_lo = math.radians(y_lim_deg[c][0]) + math.radians(margin_deg[c]) - y0[c]
            y_hi = math.radians(y_lim_deg[c][1]) - math.radians(margin_deg[c]) - y0[c]
            cx = tuple((k * n + j, float(C[c, j])) for j in range(n) if C[c, j] != 0.0)
            e = oe + 2 * k + c
            out[(*cx, (e, 1.0))] = (y_lo, math.inf)  # C xi_k + eps_k >= y_min + m - y0
            out[(*cx, (e, -1.0))] = (-math.inf, y_hi)  # C xi_k - eps_k <= y_max - m - y0
            out[((e, 1.0),)] = (0.0, math.inf)  # eps_k >= 0
    return out


def _rows(A):
    A = A.tocsr()
    return [tuple((int(j), float(v)) for j, v in sorted(zip(A.indices[A.indptr[r] : A.indptr[r + 1]],
                                                            A.data[A.indptr[r] : A.indptr[r + 1]], strict=True))
                  if v != 0.0) for r in range(A.shape[0])]  # fmt: skip


def _check_bounds(rows, lo, hi, want, N, n, model_rows):
    """Every documented constraint is a row with exactly its bounds; every other row is a model equality row."""
    seen = set()
    for r, key in enumerate(rows):
        if key in want:
            wl, wh = want[key]
            assert lo[r] == pytest.approx(wl, rel=REL, abs=1e-14) and hi[r] == pytest.approx(wh, rel=REL, abs=1e-14), (
                r, key, lo[r], hi[r], wl, wh)  # fmt: skip
            seen.add(key)
        else:  # the model rows: xi_{k+1} - Ad xi_k - Bd v_k = (rhs), equalities on xi and v only
            assert lo[r] == hi[r] and all(j < N * n + 2 * N for j, _ in key), (r, key)
            model_rows.append(r)
    assert seen == set(want)
    assert len(model_rows) == N * n


class _Spy:
    """The OSQP solver of a design point, recording the vectors of each ``update`` before passing them on."""

    def __init__(self, solver, seen):
        self._solver, self._seen = solver, seen

    def update(self, **kw):
        self._seen.update(kw)
        return self._solver.update(**kw)

    def __getattr__(self, name):
        return getattr(self._solver, name)


@pytest.mark.parametrize(("preset", "margin"), [("paper-sim", None), ("paper-sim", (3.5, 1.0)),
                                                 ("trms-paper-sim", (2.5, 7.0))])  # fmt: skip
def test_mpc_qp_bounds_are_the_configured_limits_and_margins(preset, margin):
    """Oracle: the QP of the mpc docstring written out here with the scenario's Table I input limits, its angle
    limits and output_margin_deg (the preset's and two asymmetric ones, so that a swapped axis or a margin on
    the wrong side shows): at every design point each documented constraint is a row of the QP with exactly
    its bounds (relative 1e-12), every other row is a model equality; the same holds for the bounds passed to
    OSQP by the solve's update, whose model rows carry -(Ad xi_hat + Ed d_hat) for the first step and -Ed d_hat
    for the others; the clip of the applied input v_0 is the same Table I box."""
    over = {} if margin is None else {"controllers": {"mpc": {"output_margin_deg": list(margin)}}}
    sc = load_scenario(preset, over)
    ctrl = make_controller(sc, "mpc")
    P, cfg = ctrl.design.params, ctrl.config
    if margin is not None:
        assert cfg.output_margin_deg == margin
    u_lim = sc.profile.input_limits(sc.plant)[:2]
    y_lim = sc.profile.output_limits_deg(sc.plant)
    n, N = P.n, cfg.horizon
    for j, pt in enumerate(P.points):
        want = _documented_constraints(pt, N, n, u_lim, y_lim, cfg.output_margin_deg)
        rows = _rows(pt.A_qp)
        model_rows: list[int] = []
        _check_bounds(rows, pt.l_qp, pt.u_qp, want, N, n, model_rows)
        np.testing.assert_allclose(pt.v_lo, [u_lim[c][0] - pt.model.u0[c] for c in range(2)], rtol=REL, atol=1e-15)
        np.testing.assert_allclose(pt.v_hi, [u_lim[c][1] - pt.model.u0[c] for c in range(2)], rtol=REL, atol=1e-15)
        # the bounds of a solve: capture the update, with an estimate off the trim and a disturbance estimate
        S = np.array(ctrl.design.state0, dtype=np.float64)
        S[mpc.XH + pt.model.index("psi")] = pt.model.x0[pt.model.index("psi")] - math.radians(3.0)
        S[mpc.XH + n : mpc.XH + n + 2] = (1e-3, -4e-4)
        seen: dict[str, np.ndarray] = {}
        solver = pt.solver
        pt.solver = _Spy(solver, seen)
        try:
            r = np.zeros((3, 3))
            r[0, 0], r[1, 0] = pt.model.y0
            mpc.solve_point(P, j, S, r)
        finally:
            pt.solver = solver
        model_rows2: list[int] = []
        _check_bounds(rows, seen["l"], seen["u"], want, N, n, model_rows2)
        xi0 = S[mpc.XH : mpc.XH + n] - pt.model.x0
        ed = pt.Ed @ S[mpc.XH + n : mpc.XH + n + 2]
        rhs = np.concatenate([-(pt.Ad @ xi0 + ed), np.tile(-ed, N - 1)])
        np.testing.assert_allclose(seen["l"][model_rows2], rhs, rtol=1e-12, atol=1e-16)


# --------------------------------------------------------------------------------------------------------------
# the actuator stage: every output within its limits
# --------------------------------------------------------------------------------------------------------------
def _commands(lims3, rng):
    """Commands below, at, inside and beyond each limit of the three inputs, plus random ones."""
    vals = []
    for lo, hi in lims3:
        span = max(hi - lo, 1.0)
        edges = [lo - span, lo - 1e-12, lo, 0.5 * (lo + hi), hi, hi + 1e-12, hi + span]
        vals.append([*edges, *rng.uniform(lo - span, hi + span, 5)])
    return [np.array(c) for c in zip(*vals, strict=True)]


@pytest.mark.parametrize("scenario", ["nominal", "trms-hover"])
@pytest.mark.parametrize("output", ["voltage", "torque"])
def test_every_actuator_output_lies_within_its_limits_u3_included(scenario, output):
    """Oracle: the actuator docstring's saturation to the input limits (Table I, ``profile.input_limits``), with
    limits moved off their defaults so that the stage cannot be using others: for voltage commands each output is
    min(max(cmd, lo), hi), u3 included (a real card receives exactly these values); for torque commands
    (rotor-curve inverse and two lead stages) u1 and u2 lie within their limits whatever the command, and u3 is
    the saturated command. The feedback reports the applied voltage and the side of the saturation. Checked
    on the stage itself and on the kernel entry the real-time loop calls (``actuate_py``)."""
    from ricsmc._jit import kernel_module

    plant = ({"u1_max": 0.55, "u2_min": -0.25, "u3_min": -0.7, "u3_max": -0.2} if scenario == "nominal"
             else {"u1_min": -2.0, "u2_max": 2.2})  # fmt: skip
    sc = load_scenario(scenario, {"plant": plant})
    nom = sc.profile.nominal(sc.plant)
    lims = sc.profile.input_limits(sc.plant)
    assert all(getattr(sc.plant, key) == v for key, v in plant.items())
    if not sc.profile.has_ballast:
        assert lims[2] == (0.0, 0.0)  # the TRMS has no third input: u3 is held at 0
    km = kernel_module(sc.profile.kernel_module, "ricsmc.laws.open_loop")
    ap = actuator_params(ActuatorDesign(output, (2, 2), (0.05, 0.1)), nom, sc.Ts)
    rng = np.random.default_rng(3)
    for step in (actuator_step, km.actuate_py):
        ast, fb = np.zeros((2, 2)), np.zeros((2, 3))
        for cmd in _commands(lims, rng):
            if output == "torque":
                cmd = cmd.copy()
                cmd[:2] *= 0.05  # N*m around the rotors' torque range
            u = np.full(3, np.nan)
            step(ap, ast, cmd, u, fb)
            for i, (lo, hi) in enumerate(lims):
                assert lo <= u[i] <= hi, (step, output, i, cmd, u)
            assert u[2] == min(max(cmd[2], lims[2][0]), lims[2][1])
            if output == "voltage":
                for i in range(2):
                    assert u[i] == min(max(cmd[i], lims[i][0]), lims[i][1])
                    assert fb[i, FB_SIDE] == (1.0 if cmd[i] > lims[i][1] else -1.0 if cmd[i] < lims[i][0] else 0.0)
            assert np.array_equal(fb[:, FB_U], u[:2])


def test_simulated_open_loop_applies_saturated_inputs_u3_included():
    """Oracle: invariant and the saturation rule. An open-loop schedule on the CE 150 commanding u1, u2 and the
    ballast input u3 beyond their limits on both sides (limits moved off the defaults): every logged applied input
    equals the command saturated to [lo, hi]."""
    plant = {"u1_max": 0.55, "u2_min": -0.25, "u3_min": -0.7, "u3_max": -0.2}
    table = {"times": [0.0, 0.1, 0.2, 0.3], "u1": [0.8, -0.2, 0.3, 0.6], "u2": [-0.5, 0.4, 0.1, -0.26],
             "u3": [0.5, -0.9, -0.4, -0.1]}  # fmt: skip
    sc = load_scenario("nominal", {"duration": 0.4, "plant": plant, "initial": {"trim": False},
                                   "ballast": {"initial": -0.5}, "openloop": table})  # fmt: skip
    res = simulate(sc, "open-loop")
    lims = sc.profile.input_limits(sc.plant)
    k = np.searchsorted(table["times"], res.t, side="right") - 1
    for i, name in enumerate(("u1", "u2", "u3")):
        cmd = np.asarray(table[name])[k]
        np.testing.assert_array_equal(res.u[:, i], np.clip(cmd, *lims[i]))
        assert (res.u[:, i] == lims[i][0]).any() and (res.u[:, i] == lims[i][1]).any()


# --------------------------------------------------------------------------------------------------------------
# derived constants of the baselines
# --------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("scenario", "over"), [
    ("nominal", {}),
    ("nominal", {"design_psi_deg": 20.0, "gravity": "reference", "tracking_time": [0.0, 1.7]}),
    ("trms-hover", {"anti_windup": False}),
])  # fmt: skip
def test_pid_gains_and_tracking_time_are_the_documented_formulas(scenario, over):
    """Oracle: docs/baselines.md, PID. Kd = a (2 zeta + r_i) w - b, Kp = a (1 + 2 zeta r_i) w^2 - k, Ki = a r_i w^3
    on the linearised axis (a, b, k); k less tau_g cos(psi_d + offset) with gravity = "measured"; the
    back-calculation time constant Tt = sqrt(Ti Td), Ti = Kp / Ki, Td = Kd / Kp, unless tracking_time is set,
    1/Tt = 0 without anti-windup; the reference feed-forward a q'' + b q'; all relative 1e-12. The axis at
    psi_d = 0 is the nominal model's: a = inertia, b = viscous coefficient (relative 1e-6, a linearisation)."""
    sc = load_scenario(scenario, {"controllers": {"pid": over}} if over else {})
    ctrl = make_controller(sc, "pid")
    cfg, P, info = ctrl.config, ctrl.design.params, ctrl.design.info
    nom = sc.profile.nominal(sc.plant)
    psi_d = math.radians(cfg.design_psi_deg)
    for i in range(2):
        body = info["body"][i]
        a, b, k = body["a"], body["b"], body["k"]
        if psi_d == 0.0:
            assert a == pytest.approx(nom.inertia[i], rel=1e-6) and b == pytest.approx(nom.viscous[i], rel=1e-6)
        if i == 0:  # the elevation's stiffness: gravity, less the compensation's own when measured
            k_lin = nom.tau_g * math.cos(psi_d + nom.gravity_offset)
            want_k = k_lin - (k_lin if cfg.gravity == "measured" else 0.0)
            assert k == pytest.approx(want_k, rel=1e-6, abs=1e-9 * nom.tau_g)
        w, z, ri = cfg.omega[i], cfg.zeta[i], cfg.integral_pole[i]
        kd = a * (2.0 * z + ri) * w - b
        kp = a * (1.0 + 2.0 * z * ri) * w**2 - k
        ki = a * ri * w**3
        assert P[i, pid.KP] == pytest.approx(kp, rel=REL)
        assert P[i, pid.KI] == pytest.approx(ki, rel=REL)
        assert P[i, pid.KD] == pytest.approx(kd, rel=REL)
        ti, td = kp / ki, kd / kp
        tt = cfg.tracking_time[i] if cfg.tracking_time[i] > 0.0 else math.sqrt(ti * td)
        assert P[i, pid.INV_TT] == (pytest.approx(1.0 / tt, rel=REL) if cfg.anti_windup else 0.0)
        assert info["gains"][i]["Tt"] == pytest.approx(tt, rel=REL)
        assert (P[i, pid.A_FF], P[i, pid.B_FF]) == (pytest.approx(a, rel=REL), pytest.approx(b, rel=REL))
        assert (P[i, pid.WF], P[i, pid.ZF]) == (cfg.velocity_cutoff[i], cfg.velocity_damping)


@pytest.mark.parametrize("scenario", ["nominal", "trms-hover"])
def test_fuzzy_linear_equivalent_and_tracking_time_are_the_documented_formulas(scenario):
    """Oracle: the fuzzy docstring and docs/baselines.md. Kp = U s0 / E, Kd = U s0 / E' with s0 = 3 L_1 = 1.5 (the
    slope of F at the origin, L_1 = 0.5 the first positive singleton), Tt = sqrt(Kd / Ki) of this linear
    equivalent, the scales 1/E, 1/E', U and Ki as configured, the rule table F_ij = L_sat(i+j) of the
    Macvicar-Whelan form, the reference feed-forward with the nominal inertia and viscous coefficient; relative
    1e-12."""
    sc = load_scenario(scenario)
    ctrl = make_controller(sc, "fuzzy")
    cfg, P, info = ctrl.config, ctrl.design.params, ctrl.design.info
    nom = sc.profile.nominal(sc.plant)
    singletons = (-1.0, -0.8, -0.5, 0.0, 0.5, 0.8, 1.0)
    s0 = 3.0 * 0.5
    table = np.array([[singletons[min(max(i + j, -3), 3) + 3] for j in range(-3, 4)] for i in range(-3, 4)])
    for i in range(2):
        E, dE, U, ki = cfg.e_scale[i], cfg.de_scale[i], cfg.u_scale[i], cfg.ki[i]
        kp_eq, kd_eq = U * s0 / E, U * s0 / dE
        tt = cfg.tracking_time[i] if cfg.tracking_time[i] > 0.0 else math.sqrt(kd_eq / ki)
        lin = info["linear_equivalent"][i]
        assert lin["Kp"] == pytest.approx(kp_eq, rel=REL) and lin["Kd"] == pytest.approx(kd_eq, rel=REL)
        assert lin["Tt"] == pytest.approx(tt, rel=REL)
        assert P[i, fuzzy.INV_TT] == pytest.approx(1.0 / tt, rel=REL)
        assert (P[i, fuzzy.INV_E], P[i, fuzzy.INV_DE], P[i, fuzzy.U], P[i, fuzzy.KI]) == pytest.approx(
            (1.0 / E, 1.0 / dE, U, ki), rel=REL)  # fmt: skip
        assert (P[i, fuzzy.A_FF], P[i, fuzzy.B_FF]) == pytest.approx((nom.inertia[i], nom.viscous[i]), rel=REL)
        np.testing.assert_array_equal(P[i, fuzzy.TAB : fuzzy.TAB + 49].reshape(7, 7), table)


@pytest.mark.parametrize("boundary", [None, (0.3, 0.0)])
def test_dob_smc_gains_and_sliding_band_are_the_documented_formulas(boundary):
    """Oracle: the dob-smc docstring. K = eta2 = a_n lambda2 with a_n the nominal inertia, Lambda, Phi and wq as
    configured; the sliding band of each axis is Phi, or 5 lambda2 Ts with sgn (Phi = 0) (``sliding_band``'s
    docstring); relative 1e-12."""
    over = {} if boundary is None else {"controllers": {"dob-smc": {"boundary_layer": list(boundary)}}}
    sc = load_scenario("nominal", over)
    ctrl = make_controller(sc, "dob-smc")
    cfg, P, info = ctrl.config, ctrl.design.params, ctrl.design.info
    nom = sc.profile.nominal(sc.plant)
    for i in range(2):
        a_n = nom.inertia[i]
        assert P[i, dob_smc.A_N] == a_n and P[i, dob_smc.ETA2] == pytest.approx(a_n * cfg.lambda2[i], rel=REL)
        assert (P[i, dob_smc.LAM], P[i, dob_smc.PHI_BL], P[i, dob_smc.WQ]) == (
            cfg.Lambda[i], cfg.boundary_layer[i], cfg.q_bandwidth[i])  # fmt: skip
        phi = cfg.boundary_layer[i]
        band = phi if phi > 0.0 else 5.0 * cfg.lambda2[i] * sc.Ts
        assert info["sigma_band"][i] == pytest.approx(band, rel=REL)
        assert info["K"][i] == pytest.approx(a_n * cfg.lambda2[i], rel=REL)


def test_dob_pd_gains_are_the_documented_formulas():
    """Oracle: the dob docstring, tau = a_n (q''_ref - 2 zeta w e' - w^2 e) + ...: the PD gains w^2 and 2 zeta w
    with a_n the nominal inertia, and the Q order as configured (relative 1e-12)."""
    sc = load_scenario("nominal")
    ctrl = make_controller(sc, "dob")
    cfg, P = ctrl.config, ctrl.design.params
    nom = sc.profile.nominal(sc.plant)
    for i in range(2):
        w, z = cfg.omega[i], cfg.zeta[i]
        assert P[i, dob.A_N] == nom.inertia[i]
        assert P[i, dob.KP] == pytest.approx(w * w, rel=REL) and P[i, dob.KD] == pytest.approx(2.0 * z * w, rel=REL)
        assert P[i, dob.NQ] == cfg.q_order[i]


def _bryson(pm, angle_max_deg, rate_max_deg):
    q = np.zeros(pm.n)
    for i, (ang, rate) in enumerate((("psi", "dpsi"), ("phi", "dphi"))):
        q[pm.names.index(ang)] = math.radians(angle_max_deg[i]) ** -2
        q[pm.names.index(rate)] = math.radians(rate_max_deg[i]) ** -2
    return np.diag(q)


@pytest.mark.parametrize(("preset", "input_noise"), [("paper-sim", None), ("paper-sim", (0.02, 0.01)),
                                                      ("trms-paper-sim", None)])  # fmt: skip
def test_lqg_kalman_gain_is_the_documented_noise_model(preset, input_noise):
    """Oracle: the lqg docstring's Kalman filter with its noise computed here. The estimator model [A E; 0 0]
    with white noise of intensity torque_noise^2 on the axes (through E), disturbance_drift^2 on d and
    input_noise^2 on the inputs (through B), integrated over one period, Qw = int_0^Ts e^(As) G W G' e^(A's) ds
    by adaptive quadrature (not Van Loan's exponential); the angle noise Rv = diag(measurement_noise_deg^2) in
    rad^2; python-control's dlqe gives the a-priori covariance P and the current-estimator gain is
    L = P C' (C P C' + Rv)^-1 (relative 1e-6), for the presets and with input noise. The anti-windup limits
    are Table I's."""
    over = {} if input_noise is None else {"controllers": {"lqg": {"input_noise": list(input_noise)}}}
    sc = load_scenario(preset, over)
    cfg = dataclasses.replace(make_controller(sc, "lqg").config, schedule_deg=(0.0,))
    model = _design_model(sc)
    (pt,) = lqg.points(cfg, model, TS)
    pm, n = pt.model, pt.model.n
    a_c = np.block([[pm.A, pm.E], [np.zeros((2, n + 2))]])
    g = np.zeros((n + 2, 6))
    g[:n, :2], g[n:, 2:4], g[:n, 4:] = pm.E, np.eye(2), pm.B
    w = np.diag(np.square([*cfg.torque_noise, *cfg.disturbance_drift, *cfg.input_noise]))
    gwg = g @ w @ g.T

    def integrand(s):
        e = scipy.linalg.expm(a_c * s)
        return e @ gwg @ e.T

    qw, _ = scipy.integrate.quad_vec(integrand, 0.0, TS, epsrel=1e-12, epsabs=0.0)
    qw = 0.5 * (qw + qw.T)
    rv = np.diag(np.radians(cfg.measurement_noise_deg) ** 2)
    ae = scipy.linalg.expm(a_c * TS)
    ce = np.hstack([pm.C, np.zeros((2, 2))])
    np.testing.assert_allclose(pt.Ae, ae, rtol=1e-9, atol=1e-12)
    _, p, _ = ct.dlqe(ae, np.eye(n + 2), ce, qw, rv)
    want = p @ ce.T @ np.linalg.inv(ce @ p @ ce.T + rv)
    np.testing.assert_allclose(pt.L, want, rtol=1e-6, atol=1e-9 * np.abs(want).max())
    misc = make_controller(sc, "lqg").design.params[-1]
    lims = sc.profile.input_limits(sc.plant)
    assert tuple(misc[lqg.M_UMIN : lqg.M_UMIN + 2]) == (lims[0][0], lims[1][0])
    assert tuple(misc[lqg.M_UMAX : lqg.M_UMAX + 2]) == (lims[0][1], lims[1][1])


@pytest.mark.parametrize("preset", ["paper-sim", "trms-paper-sim"])
def test_plq_weights_and_initial_covariance_are_the_documented_formulas(preset):
    """Oracle: the plq docstring written out here. Q: Bryson's 1/angle_max^2, 1/rate_max^2 on the plant's angles and
    rates, 1/integral_max^2 on the integrals, 0 on the motor, reaction and filter states; R = diag(1/input_max^2);
    X0 = sum over axes of v v' for an angle deviation angle_max (plant angle and its filter f1 together), a rate
    deviation rate_max (plant rate and f2 together) and an integral deviation integral_max, plus 1e-6 I; exact
    to rounding (relative 1e-12). The anti-windup limits are Table I's."""
    sc = load_scenario(preset)
    ctrl = make_controller(sc, "plq")
    cfg = ctrl.config
    pts = plq.points(cfg, _design_model(sc), sc.Ts)
    for pt in pts:
        pm, n = pt.model, pt.model.n
        na = n + 6
        q = np.zeros((na, na))
        q[:n, :n] = _bryson(pm, cfg.angle_max_deg, cfg.rate_max_deg)
        q[n + 4, n + 4], q[n + 5, n + 5] = (math.radians(v) ** -2 for v in cfg.integral_max_deg_s)
        np.testing.assert_allclose(pt.Q, q, rtol=REL, atol=0.0)
        np.testing.assert_allclose(pt.R, np.diag([v**-2 for v in cfg.input_max]), rtol=REL, atol=0.0)
        x0 = 1e-6 * np.eye(na)
        for i, (ang, rate) in enumerate((("psi", "dpsi"), ("phi", "dphi"))):
            # xi = (x, f1_psi, f1_phi, f2_psi, f2_phi, z_psi, z_phi)
            for cols, size in (((pm.names.index(ang), n + i), cfg.angle_max_deg[i]),
                               ((pm.names.index(rate), n + 2 + i), cfg.rate_max_deg[i]),
                               ((n + 4 + i,), cfg.integral_max_deg_s[i])):  # fmt: skip
                v = np.zeros(na)
                v[list(cols)] = math.radians(size)
                x0 += np.outer(v, v)
        np.testing.assert_allclose(pt.X0, x0, rtol=REL, atol=0.0)
    misc = ctrl.design.params[-1]
    lims = sc.profile.input_limits(sc.plant)
    assert tuple(misc[plq.M_UMIN : plq.M_UMIN + 2]) == (lims[0][0], lims[1][0])
    assert tuple(misc[plq.M_UMAX : plq.M_UMAX + 2]) == (lims[0][1], lims[1][1])


@pytest.mark.parametrize("preset", ["paper-sim", "trms-paper-sim"])
def test_mpc_weights_terminal_cost_and_target_are_the_documented_formulas(preset):
    """Oracle: the mpc docstring with python-control. At every design point: the model is the ZOH at T =
    period_multiple Ts (``control.c2d``); Q = Bryson's 1/angle_max^2, 1/rate_max^2 on the angles and rates (0 on
    the rest), R = diag(1/input_max^2); Pf and the LQR gain K at the rate 1/T are ``control.dlqr``'s cost-to-go
    and gain; the target map is the inverse of [Ad - I, Bd; C, 0]; the QP's cost is these blocks (N - 1 times
    Q, then Pf, N times R, rho2 on the slacks) divided by the largest state weight. Relative 1e-8 (Riccati)."""
    sc = load_scenario(preset)
    ctrl = make_controller(sc, "mpc")
    P, cfg = ctrl.design.params, ctrl.config
    h = cfg.period_multiple * sc.Ts
    N, n = cfg.horizon, P.n
    for pt in P.points:
        pm = pt.model
        sysd = ct.c2d(ct.ss(pm.A, np.hstack([pm.B, pm.E]), pm.C, np.zeros((2, 4))), h, method="zoh")
        np.testing.assert_allclose(pt.Ad, sysd.A, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(pt.Bd, sysd.B[:, :2], rtol=1e-9, atol=1e-12 * np.abs(sysd.B).max())
        np.testing.assert_allclose(pt.Ed, sysd.B[:, 2:], rtol=1e-9, atol=1e-12 * np.abs(sysd.B).max())
        q = _bryson(pm, cfg.angle_max_deg, cfg.rate_max_deg)
        r = np.diag([v**-2 for v in cfg.input_max])
        np.testing.assert_allclose(pt.Q, q, rtol=REL, atol=0.0)
        np.testing.assert_allclose(pt.R, r, rtol=REL, atol=0.0)
        k, x, _ = ct.dlqr(sysd.A, sysd.B[:, :2], q, r)
        np.testing.assert_allclose(pt.Pf, x, rtol=1e-8, atol=1e-10 * np.abs(x).max())
        np.testing.assert_allclose(pt.K, k, rtol=1e-8, atol=1e-10 * np.abs(k).max())
        m = np.block([[sysd.A - np.eye(n), sysd.B[:, :2]], [pm.C, np.zeros((2, 2))]])
        np.testing.assert_allclose(pt.target @ m, np.eye(n + 2), rtol=0.0, atol=1e-9)
        scale = float(np.max(np.diag(q)))
        blocks = [q] * (N - 1) + [x] + [r] * N + [cfg.slack_l2 * np.eye(2 * N)]
        want = np.triu(scipy.linalg.block_diag(*blocks)) / scale
        got = pt.P_qp.toarray()
        np.testing.assert_allclose(got, want, rtol=1e-8, atol=1e-10 * np.abs(want).max())
