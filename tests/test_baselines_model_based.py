"""Tests of the model-based baselines ``lqg``, ``plq`` and ``mpc`` (ricsmc.laws.lqg, .plq, .mpc, ._linear).

Each test names its oracle in its docstring: closed forms (scalar Riccati equations, the separation principle,
the Kalman error recursion), a second implementation (finite differences of the twin's kernel, python-control's
ZOH discretisation, differences of the LQ cost), invariants (input limits, zero steady-state error) and
determinism.
"""

from __future__ import annotations

import dataclasses
import math

import control as ct
import numpy as np
import pytest

from ricsmc import ConfigError, load_scenario, simulate
from ricsmc.laws import DesignModel, get_law, lqg, mpc, plq
from ricsmc.laws._linear import plant_model, zoh
from ricsmc.laws._spec import ND
from ricsmc.plants import get_profile
from ricsmc.plants.ce150 import CE150Params
from ricsmc.plants.trms import TRMSParams
from ricsmc.sim.simulator import make_controller

TS = 1e-3


def _model(params: object, psi: float = 0.0) -> DesignModel:
    """The design model of a run started trimmed at rest at elevation ``psi`` [rad]."""
    prof = get_profile(params.profile)
    _, u0 = prof.trim(params, psi, 0.0, 0.0)
    return DesignModel(prof, params, prof.nominal(params), (psi, 0.0), (float(u0[0]), float(u0[1]), 0.0))


def _hungarian_close(got: np.ndarray, want: np.ndarray) -> float:
    """Largest distance when each wanted eigenvalue takes the nearest still unused computed one."""
    got = list(np.asarray(got, dtype=complex))
    worst = 0.0
    for w in sorted(np.asarray(want, dtype=complex), key=lambda z: -abs(z)):
        k = int(np.argmin([abs(g - w) for g in got]))
        worst = max(worst, abs(got.pop(k) - w))
    return worst


# --------------------------------------------------------------------------------------------------------------
# the design model
# --------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("params", "psi_deg", "dropped"), [(CE150Params(), 20.0, ("xb",)), (TRMSParams(), 10.0, ())])
def test_design_model_matches_finite_differences_of_the_kernel(params, psi_deg, dropped):
    """Oracle: second implementation. Central differences (h = 1e-6) of the profile's Python-level ``rhs`` at the
    profile's trim, written out here, match A, B, E of ``plant_model`` (which comes from ricsmc.linearize) on the
    states it keeps, to 1e-6 of the largest entry (Coulomb friction set to 0, as the design linearises); the
    states dropped are exactly the autonomous ones (the CE 150 ballast servo, driven by u3 only)."""
    prof = get_profile(params.profile)
    p0 = dataclasses.replace(params, **{f: 0.0 for f in prof.coulomb_fields})
    pm = plant_model(_model(params), math.radians(psi_deg), "x")
    assert tuple(n for n in prof.state_names if n not in pm.names) == dropped
    x0, u0 = prof.trim(p0, math.radians(psi_deg), 0.0, 0.0)
    rhs = __import__(prof.kernel_module, fromlist=["rhs"]).rhs
    kp = prof.pack(p0)
    keep = [prof.state_names.index(n) for n in pm.names]
    h = 1e-6

    def f(x: np.ndarray, u: np.ndarray, d: np.ndarray) -> np.ndarray:
        return rhs(0.0, x, u, kp, d)[keep]

    a = np.zeros((len(keep), len(keep)))
    b = np.zeros((len(keep), 2))
    e = np.zeros((len(keep), 2))
    for j, s in enumerate(keep):
        dx = np.zeros(prof.nx)
        dx[s] = h
        a[:, j] = (f(x0 + dx, u0, np.zeros(2)) - f(x0 - dx, u0, np.zeros(2))) / (2 * h)
    for j in range(2):
        du = np.zeros(3)
        du[j] = h
        b[:, j] = (f(x0, u0 + du, np.zeros(2)) - f(x0, u0 - du, np.zeros(2))) / (2 * h)
        dd = np.zeros(2)
        dd[j] = h
        e[:, j] = (f(x0, u0, dd) - f(x0, u0, -dd)) / (2 * h)
    scale = np.abs(pm.A).max()
    np.testing.assert_allclose(pm.A, a, rtol=0.0, atol=1e-6 * scale)
    np.testing.assert_allclose(pm.B, b, rtol=0.0, atol=1e-6 * scale)
    np.testing.assert_allclose(pm.E, e, rtol=0.0, atol=1e-6 * scale)
    np.testing.assert_allclose(pm.u0, u0[:2], rtol=1e-12)


def test_zoh_matches_python_control():
    """Oracle: second implementation. The exact ZOH of the design model at 50 ms equals control.c2d(..., 'zoh')."""
    pm = plant_model(_model(CE150Params()), math.radians(-30.0), "x")
    ad, bd = zoh(pm.A, pm.B, 0.05)
    ref = ct.c2d(ct.ss(pm.A, pm.B, pm.C, np.zeros((2, 2))), 0.05, method="zoh")
    np.testing.assert_allclose(ad, ref.A, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(bd, ref.B, rtol=1e-10, atol=1e-12)


# --------------------------------------------------------------------------------------------------------------
# closed forms of the Riccati solutions
# --------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("a", "b", "q", "r"), [(1.1, 0.5, 2.0, 3.0), (0.9, 2.0, 0.1, 1.0), (1.0, 1e-3, 1.0, 1e-6)])
def test_scalar_lqr_gain_is_the_closed_form(a, b, q, r):
    """Oracle: closed form. For x+ = a x + b u the DARE is b^2 X^2 + (r (1 - a^2) - q b^2) X - q r = 0; its positive
    root X and K = a b X / (r + b^2 X) are what lqr_gain returns (relative 1e-9), and |a - b K| < 1."""
    k, x = lqg.lqr_gain(np.array([[a]]), np.array([[b]]), np.array([[q]]), np.array([[r]]))
    c1 = r * (1 - a * a) - q * b * b
    x_ref = (-c1 + math.sqrt(c1 * c1 + 4 * b * b * q * r)) / (2 * b * b)
    assert x[0, 0] == pytest.approx(x_ref, rel=1e-9)
    assert k[0, 0] == pytest.approx(a * b * x_ref / (r + b * b * x_ref), rel=1e-9)
    assert abs(a - b * k[0, 0]) < 1.0


@pytest.mark.parametrize(("a", "c", "qw", "rv"), [(1.0, 1.0, 1e-4, 1e-2), (0.95, 2.0, 1.0, 0.5)])
def test_scalar_kalman_gain_is_the_closed_form(a, c, qw, rv):
    """Oracle: closed form (the dual of the LQR case). For x+ = a x + w, y = c x + v the a-priori covariance solves
    c^2 P^2 + (rv (1 - a^2) - qw c^2) P - qw rv = 0 and the current-estimator gain is L = P c / (c^2 P + rv)."""
    gain, p = lqg.kalman_gain(np.array([[a]]), np.array([[c]]), np.array([[qw]]), np.array([[rv]]))
    c1 = rv * (1 - a * a) - qw * c * c
    p_ref = (-c1 + math.sqrt(c1 * c1 + 4 * c * c * qw * rv)) / (2 * c * c)
    assert p[0, 0] == pytest.approx(p_ref, rel=1e-9)
    assert gain[0, 0] == pytest.approx(p_ref * c / (c * c * p_ref + rv), rel=1e-9)


# --------------------------------------------------------------------------------------------------------------
# LQG
# --------------------------------------------------------------------------------------------------------------
def _single_point(kind: str, params: object, psi_deg: float, **cfg: object) -> tuple[object, object, DesignModel]:
    law = get_law(kind)
    config = law.config(schedule_deg=(psi_deg,), **cfg)
    model = _model(params, math.radians(psi_deg))
    return law, config, model


def _linear_closed_loop(step, P, S0, pm, ad, bd, psi, with_u_prev):
    """Jacobian of one period of (plant xi+ = Ad xi + Bd (u - u0), y = y0 + C xi; the compiled law), state
    (xi, S[, u_prev]), reference held at the design point: central differences of an affine map (exact)."""
    n, ns = pm.n, S0.size
    nz = n + ns + (2 if with_u_prev else 0)
    r = np.zeros((3, 3))
    r[0, 0], r[1, 0] = psi, pm.y0[1]

    def period(z: np.ndarray) -> np.ndarray:
        xi, S = z[:n].copy(), z[n : n + ns].copy()
        fb = np.zeros((2, 3))
        fb[:, 2] = z[n + ns :] if with_u_prev else pm.u0
        cmd, diag = np.zeros(3), np.zeros((2, ND))
        step(P, S, 0.0, pm.y0 + pm.C @ xi, r, fb, cmd, diag)
        out = [ad @ xi + bd @ (cmd[:2] - pm.u0), S]
        if with_u_prev:
            out.append(cmd[:2])
        return np.concatenate(out)

    z0 = np.concatenate([np.zeros(n), S0, pm.u0 if with_u_prev else np.zeros(0)])
    jac = np.empty((nz, nz))
    for j in range(nz):
        dz = np.zeros(nz)
        dz[j] = 1e-4
        jac[:, j] = (period(z0 + dz) - period(z0 - dz)) / 2e-4
    return jac


@pytest.mark.parametrize("preset", ["paper-sim", "trms-paper-sim"])
def test_lqr_gain_is_python_controls_dlqr_with_the_documented_bryson_weights(preset):
    """Oracle: a second implementation with the weights written out from docs/baselines_model_based.md. For the
    shipped preset at its design elevation 0 deg, python-control's ZOH (``c2d``) and ``dlqr`` on the plant
    augmented with the error integrators, with Q = Ts diag(1/angle_max^2, 1/rate_max^2 on psi, dpsi, phi, dphi;
    0 on the motor and reaction states; 1/integral_max^2 on z) and R = Ts diag(1/input_max^2), give the
    preset's gain K (relative 1e-6). Catches a changed weight, a dropped Ts or a wrong state index."""
    sc = load_scenario(preset)
    cfg = dataclasses.replace(make_controller(sc, "lqg").config, schedule_deg=(0.0,))
    model = DesignModel(sc.profile, sc.plant, sc.profile.nominal(sc.plant))
    (pt,) = lqg.points(cfg, model, TS)
    pm, n = pt.model, pt.model.n
    sysd = ct.c2d(ct.ss(pm.A, pm.B, pm.C, np.zeros((2, 2))), TS, method="zoh")
    aa = np.block([[sysd.A, np.zeros((n, 2))], [TS * pm.C, np.eye(2)]])
    ba = np.vstack([sysd.B, np.zeros((2, 2))])
    q = np.zeros(n + 2)
    for name, v in zip(("psi", "phi"), cfg.angle_max_deg, strict=True):
        q[pm.names.index(name)] = math.radians(v) ** -2
    for name, v in zip(("dpsi", "dphi"), cfg.rate_max_deg, strict=True):
        q[pm.names.index(name)] = math.radians(v) ** -2
    q[n:] = [math.radians(v) ** -2 for v in cfg.integral_max_deg_s]
    r = np.array([v**-2 for v in cfg.input_max])
    k_ref, _, _ = ct.dlqr(aa, ba, TS * np.diag(q), TS * np.diag(r))
    np.testing.assert_allclose(pt.K, k_ref, rtol=1e-6, atol=1e-9 * np.abs(k_ref).max())


@pytest.mark.parametrize(("params", "psi_deg"), [(CE150Params(), 30.0), (TRMSParams(), 10.0)])
def test_lqg_closed_loop_has_the_separation_principle_eigenvalues(params, psi_deg):
    """Oracle: closed form (separation principle). The compiled LQG step closed around the design's own discrete
    model has the eigenvalues of the LQR loop, eig([Ad 0; Ts C I] - [Bd; 0] K), together with those of the Kalman
    error dynamics, eig(Ae - L Ce Ae), and two zeros (the previous input, kept in the loop's state for the
    prediction). Matched to 1e-5 (the motor's double poles are defective)."""
    law, cfg, model = _single_point("lqg", params, psi_deg)
    design = law.design(cfg, model, TS)
    (pt,) = lqg.points(cfg, model, TS)
    S0 = np.array(design.state0)
    jac = _linear_closed_loop(lqg.step, design.params, S0, pt.model, pt.Ad, pt.Bd, math.radians(psi_deg), True)
    _, _, aa, ba = lqg._augmented(pt.model, TS)
    want = np.concatenate([np.linalg.eigvals(aa - ba @ pt.K), np.linalg.eigvals(pt.Ae - pt.L @ pt.Ce @ pt.Ae),
                           np.zeros(2)])  # fmt: skip
    got = np.linalg.eigvals(jac)
    assert got.size == want.size
    assert _hungarian_close(got, want) < 1e-5
    assert np.abs(want).max() < 1.0  # both designs stable


def test_kalman_error_follows_its_closed_form_recursion():
    """Oracle: closed form. Fed by a plant that follows the estimator's own model (no noise) and the inputs it
    applied, the compiled step's estimation error obeys e(k) = (I - L Ce) Ae e(k-1) = (Ae - L Ce Ae) e(k-1) to
    1e-12, step after step (CE 150 at -20 deg, disturbance states included), and that matrix is stable."""
    law, cfg, model = _single_point("lqg", CE150Params(), -20.0)
    design = law.design(cfg, model, TS)
    (pt,) = lqg.points(cfg, model, TS)
    pm, n = pt.model, pt.model.n
    S = np.array(design.state0)
    x0e = np.concatenate([pm.x0, np.zeros(2)])
    true = x0e.copy()
    true[pm.index("psi")] += 0.02  # the plant starts off the estimate: an error to watch decay
    true[n] = 1e-3  # and a torque disturbance the estimate does not know yet
    err_map = pt.Ae - pt.L @ pt.Ce @ pt.Ae
    e = true - S[: n + 2]
    u_prev = pm.u0 + np.array([0.01, -0.005])
    r = np.zeros((3, 3))
    r[0, 0] = pm.y0[0]
    for _ in range(5):
        true = x0e + pt.Ae @ (true - x0e) + pt.Be @ (u_prev - pm.u0)
        fb = np.zeros((2, 3))
        fb[:, 2] = u_prev
        cmd, diag = np.zeros(3), np.zeros((2, ND))
        lqg.step(design.params, S, 0.0, pm.y0 + pm.C @ (true[:n] - pm.x0), r, fb, cmd, diag)
        e = err_map @ e
        np.testing.assert_allclose(true - S[: n + 2], e, rtol=0.0, atol=1e-12)
        u_prev = cmd[:2].copy()
    assert np.abs(np.linalg.eigvals(err_map)).max() < 1.0


@pytest.mark.parametrize("kind", ["lqg", "plq"])
def test_integral_frozen_only_while_the_input_saturates_in_its_direction(kind):
    """Oracle: the conditional-integration rule. With the integral contribution w1 preloaded to +1 MU the command
    u1 lies above u1_max; a negative elevation error (which moves w1 further up) leaves w1 unchanged, a positive
    one (which moves it down, out of saturation) integrates. Mirrored with w1 = -1 MU below u1_min. Unsaturated,
    the integral moves by -Ts Kz e whatever its direction."""
    law, cfg, model = _single_point(kind, CE150Params(), 0.0)
    design = law.design(cfg, model, TS)
    w = slice(-2, None) if kind == "lqg" else slice(plq.W, plq.W + 2)
    lo, hi = model.nominal.u_min[0], model.nominal.u_max[0]
    for w1, err, frozen in ((1.0, -1e-4, True), (1.0, 1e-4, False), (-1.0, 1e-4, True), (-1.0, -1e-4, False),
                            (0.0, 1e-4, False), (0.0, -1e-4, False)):  # fmt: skip
        S = np.array(design.state0)
        S[w.start] = w1
        fb = np.zeros((2, 3))
        fb[:, 2] = model.u0[:2]
        cmd, diag = np.zeros(3), np.zeros((2, ND))
        law.step(design.params, S, 0.0, np.array([err, 0.0]), np.zeros((3, 3)), fb, cmd, diag)
        assert (cmd[0] > hi) if w1 > 0 else (cmd[0] < lo) if w1 < 0 else (lo < cmd[0] < hi)
        if frozen:
            assert S[w.start] == w1
        else:
            assert (S[w.start] - w1) * err < 0.0  # dw = -Ts Kz e: against the error


@pytest.mark.parametrize("kind", ["lqg", "plq"])
def test_reference_rates_enter_through_the_rate_gains(kind):
    """Oracle: the control law's formula. At rest on the reference, a reference rate dq_ref on one axis changes the
    command by +K_rate dq_ref: LQG u = u0 - Kx (x_hat - xi_ref) with xi_ref holding dq_ref, so the change is the
    Kx column of that axis' rate state times dq_ref; PLQ u = u0 - F_p (y - q_ref, v_f - dq_ref), the F column of
    that axis' filtered rate."""
    law, cfg, model = _single_point(kind, CE150Params(), 10.0)
    design = law.design(cfg, model, TS)
    pts = (lqg if kind == "lqg" else plq).points(cfg, model, TS)
    fb = np.zeros((2, 3))
    fb[:, 2] = model.u0[:2]
    y = np.array(model.y0)
    for axis, rate in ((0, "dpsi"), (1, "dphi")):
        out = []
        for dq in (0.0, 0.1):
            S = np.array(design.state0)
            r = np.zeros((3, 3))
            r[0, 0], r[axis, 1] = model.y0[0], dq
            cmd, diag = np.zeros(3), np.zeros((2, ND))
            law.step(design.params, S, 0.0, y, r, fb, cmd, diag)
            out.append(cmd[:2].copy())
        col = pts[0].K[:, pts[0].model.index(rate)] if kind == "lqg" else pts[0].F[:, 2 + axis]
        np.testing.assert_allclose(out[1] - out[0], 0.1 * col, rtol=1e-9, atol=1e-12)


def _lerp_tables(tables, grid, s):
    j = int(np.searchsorted(grid, s) - 1)
    a = (s - grid[j]) / (grid[j + 1] - grid[j])
    return [(1 - a) * t[j] + a * t[j + 1] for t in tables]


def test_lqg_schedule_is_the_documented_formula_with_interpolated_tables():
    """Oracle: second implementation. Between two design elevations (reference at 13 deg, grid 0 / 20 deg) the
    compiled step gives the command of the module docstring evaluated in numpy with every table interpolated
    linearly first: prediction, correction, u = u0 - Kx (x_hat - x0 - xi_ref) + w, w update (1e-12). The
    conditional integration is off here (a saturated command would freeze w; its own test is above)."""
    cfg = lqg.LqgConfig(schedule_deg=(0.0, 20.0), anti_windup=False)
    model = _model(CE150Params(), math.radians(5.0))
    design = lqg.design(cfg, model, TS)
    grid, K, KZ, AE, BE, LK, X0, U0, Y0, CM, misc = design.params
    rng = np.random.default_rng(3)
    S = np.array(design.state0) + 1e-3 * rng.standard_normal(np.size(design.state0))
    y, fb = np.array([0.21, -0.05]), np.zeros((2, 3))
    fb[:, 2] = [0.5, 0.02]
    r = np.array([[math.radians(13.0), 0.05, 0.0], [-0.04, 0.02, 0.0], [0.0, 0.0, 0.0]])
    kx, kz, ae, be, lk, x0, u0, y0 = _lerp_tables((K, KZ, AE, BE, LK, X0, U0, Y0), grid, r[0, 0])
    n = x0.size
    x0e = np.concatenate([x0, np.zeros(2)])
    pred = ae @ (S[: n + 2] - x0e) + be @ (fb[:, 2] - u0)
    est = pred + lk @ (y - y0 - CM @ pred[:n])
    ref = np.zeros(n)
    pm = lqg.points(cfg, model, TS)[0].model
    ref[pm.index("psi")], ref[pm.index("phi")] = r[0, 0] - y0[0], r[1, 0] - y0[1]
    ref[pm.index("dpsi")], ref[pm.index("dphi")] = r[0, 1], r[1, 1]
    u = u0 - kx @ (est[:n] - ref) + S[n + 2 :]
    w = S[n + 2 :] - TS * kz @ (y - r[:2, 0])
    cmd, diag = np.zeros(3), np.zeros((2, ND))
    lqg.step(design.params, S, 0.0, y, r, fb, cmd, diag)
    np.testing.assert_allclose(cmd[:2], u, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(S[: n + 2], est + x0e, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(S[n + 2 :], w, rtol=0.0, atol=1e-15)
    assert not np.allclose(K[0], K[1], rtol=0.05)  # the two design points differ


def test_plq_schedule_is_the_documented_formula_with_interpolated_gain():
    """Oracle: second implementation. Between two design elevations (reference at 13 deg, grid 0 / 20 deg) the
    compiled step gives u = u0 - F_p (y - q_ref, v_f - dq_ref) + w with F and u0 interpolated linearly, v_f the
    filter output of this period (1e-12)."""
    cfg = plq.PlqConfig(schedule_deg=(0.0, 20.0))
    model = _model(CE150Params(), math.radians(5.0))
    design = plq.design(cfg, model, TS)
    grid, FG, U0, misc = design.params
    S = np.array(design.state0)
    S[plq.F2 : plq.F2 + 2] = [0.03, -0.02]
    y = np.array([0.21, -0.05])
    r = np.array([[math.radians(13.0), 0.05, 0.0], [-0.04, 0.02, 0.0], [0.0, 0.0, 0.0]])
    f, u0 = _lerp_tables((FG, U0), grid, r[0, 0])
    from ricsmc.synthesis.estimator import velocity_filter_update

    v = [velocity_filter_update(S[plq.F1 + i], S[plq.F2 + i], y[i], cfg.velocity_cutoff[i], cfg.velocity_damping,
                                TS)[1] for i in range(2)]  # fmt: skip
    o = np.array([y[0] - r[0, 0], y[1] - r[1, 0], v[0] - r[0, 1], v[1] - r[1, 1]])
    u = u0 - f[:, :4] @ o + S[plq.W : plq.W + 2]
    cmd, diag = np.zeros(3), np.zeros((2, ND))
    plq.step(design.params, S, 0.0, y, r, np.zeros((2, 3)), cmd, diag)
    np.testing.assert_allclose(cmd[:2], u, rtol=0.0, atol=1e-12)
    assert not np.allclose(FG[0], FG[1], rtol=0.05)


# --------------------------------------------------------------------------------------------------------------
# PLQ
# --------------------------------------------------------------------------------------------------------------
def test_plq_cost_gradient_matches_differences_and_vanishes_at_the_design():
    """Oracle: second implementation and the Levine-Athans condition. The analytic dJ/dF of output_lq_cost matches
    central differences of J (relative 1e-5) at a stabilising non-optimal gain, and at the designed gain the
    gradient is stationary: |dJ/dF . F| / J < 1e-6 and every entry of dJ/dF times the entry's scale is < 1e-5 J."""
    law, cfg, model = _single_point("plq", CE150Params(), 0.0)
    (pt,) = plq.points(cfg, model, TS)
    f_opt = pt.F
    f = 0.8 * f_opt
    j, g = plq.output_lq_cost(f, pt.A, pt.B, pt.Co, pt.Q, pt.R, pt.X0)
    num = np.zeros_like(f)
    for idx in np.ndindex(f.shape):
        h = 1e-6 * max(1.0, abs(f[idx]))
        fp, fm = f.copy(), f.copy()
        fp[idx] += h
        fm[idx] -= h
        num[idx] = (plq.output_lq_cost(fp, pt.A, pt.B, pt.Co, pt.Q, pt.R, pt.X0)[0]
                    - plq.output_lq_cost(fm, pt.A, pt.B, pt.Co, pt.Q, pt.R, pt.X0)[0]) / (2 * h)  # fmt: skip
    np.testing.assert_allclose(g, num, rtol=1e-5, atol=1e-5 * np.abs(num).max())
    j_opt, g_opt = plq.output_lq_cost(f_opt, pt.A, pt.B, pt.Co, pt.Q, pt.R, pt.X0)
    assert j_opt < j
    assert abs(np.sum(g_opt * f_opt)) / j_opt < 1e-6
    _, _, _, scale = plq._weights(cfg, pt.model)
    assert np.abs(g_opt * scale).max() < 1e-5 * j_opt


@pytest.mark.parametrize(("params", "psi_deg"), [(CE150Params(), 20.0), (TRMSParams(), -10.0)])
def test_plq_discrete_law_realises_the_continuous_design(params, psi_deg):
    """Oracle: the continuous design's closed loop. The compiled PLQ step (velocity filter, rectangle integral)
    closed around the exact ZOH of the plant at Ts = 1 ms has the poles of A - B F C_o of the continuous design:
    s = log(z) / Ts within 5 % (+ 1e-3 1/s) of them (the filter's semi-implicit Euler step costs ~ wf Ts = 3 %)."""
    law, cfg, model = _single_point("plq", params, psi_deg)
    design = law.design(cfg, model, TS)
    (pt,) = plq.points(cfg, model, TS)
    ad, bd = zoh(pt.model.A, pt.model.B, TS)
    S0 = np.array(design.state0)
    jac = _linear_closed_loop(plq.step, design.params, S0, pt.model, ad, bd, math.radians(psi_deg), False)
    s_got = np.log(np.linalg.eigvals(jac).astype(complex)) / TS
    s_want = np.linalg.eigvals(pt.A - pt.B @ pt.F @ pt.Co)
    got = list(s_got)
    for w in s_want:
        k = int(np.argmin([abs(g - w) for g in got]))
        assert abs(got.pop(k) - w) <= 0.05 * abs(w) + 1e-3, w
    assert s_want.real.max() < 0.0


# --------------------------------------------------------------------------------------------------------------
# MPC
# --------------------------------------------------------------------------------------------------------------
def _mpc_far_from_target(eps: float = 1e-9):
    """An MPC at psi = 0 whose estimate sits 25 deg below a reference, with a torque disturbance estimated."""
    law, cfg, model = _single_point("mpc", CE150Params(), 0.0, eps=eps, horizon=20)
    design = law.design(cfg, model, TS)
    P = design.params
    S = np.array(design.state0)
    pm = P.points[0].model
    S[mpc.XH + pm.index("psi")] -= math.radians(25.0)
    S[mpc.XH + pm.n] = 1.5e-3  # d_hat on the elevation [N*m]
    S[mpc.XH + pm.n + 1] = -5e-4
    r = np.zeros((3, 3))
    return P, S, r, pm, model


def test_mpc_prediction_is_the_linear_model():
    """Oracle: second implementation. The QP's predicted states are the trajectory of python-control's ZOH
    discretisation (at the MPC period) of the linearised twin driven by the QP's own inputs and the estimated
    disturbance: x_{k+1} = Ad x_k + Bd v_k + Ed d_hat, to 1e-6 of the largest state (OSQP at eps = 1e-9)."""
    P, S, r, pm, _ = _mpc_far_from_target()
    u, res = mpc.solve_point(P, 0, S, r)
    assert u is not None and res.info.status_val == 1
    n, N = P.n, P.cfg.horizon
    h = P.cfg.period_multiple * TS
    sysd = ct.c2d(ct.ss(pm.A, np.hstack([pm.B, pm.E]), pm.C, np.zeros((2, 4))), h, method="zoh")
    xs = res.x[: N * n].reshape(N, n)
    vs = res.x[N * n : N * n + 2 * N].reshape(N, 2)
    d = S[mpc.XH + n : mpc.XH + n + 2]
    x = S[mpc.XH : mpc.XH + n] - pm.x0
    pred = []
    for k in range(N):
        x = sysd.A @ x + sysd.B @ np.concatenate([vs[k], d])
        pred.append(x)
    pred = np.array(pred)
    np.testing.assert_allclose(xs, pred, rtol=0.0, atol=1e-6 * np.abs(pred).max())
    assert np.abs(pred[:, pm.index("psi")]).max() > math.radians(5.0)  # a real transient was predicted


def test_mpc_plan_respects_the_input_limits_where_the_lqr_would_not():
    """Oracle: invariant (hard constraints). 25 deg from the target the unconstrained MPC (its LQR gain at the MPC
    rate) would command u1 beyond Table I; the planned inputs of the whole horizon lie within [u_min, u_max]
    (to OSQP's tolerance, 1e-6), the first one exactly, and the limit is active."""
    P, S, r, pm, model = _mpc_far_from_target()
    pt = P.points[0]
    lo, hi = np.array(model.nominal.u_min[:2]), np.array(model.nominal.u_max[:2])
    xi0 = S[mpc.XH : mpc.XH + P.n] - pm.x0
    assert not np.all((lo <= pm.u0 - pt.K @ xi0) & (pm.u0 - pt.K @ xi0 <= hi))  # the LQR would saturate
    u, res = mpc.solve_point(P, 0, S, r)
    N = P.cfg.horizon
    plan = res.x[N * P.n : N * P.n + 2 * N].reshape(N, 2) + pm.u0
    assert np.all(plan >= lo - 1e-6) and np.all(plan <= hi + 1e-6)
    assert np.all(u >= lo) and np.all(u <= hi)
    assert np.isclose(plan[:, 0], hi[0], atol=1e-6).any() or np.isclose(plan[:, 0], lo[0], atol=1e-6).any()


@pytest.fixture(scope="module")
def mpc_steps():
    """12 s of paper-sim (worst-case plant, wind, quantisation; 30 deg / 90 deg steps at 5 s) with the MPC, every
    command recorded."""
    sc = load_scenario(
        "paper-sim", {"duration": 12.0, "reference": {"psi": {"max_rate_deg_s": 0.0}, "phi": {"max_rate_deg_s": 0.0}}}
    )  # unshaped
    ctrl = make_controller(sc, "mpc")
    seen: list[np.ndarray] = []

    def recording(P, S, t, y, r, fb, cmd, diag):
        mpc.step(P, S, t, y, r, fb, cmd, diag)
        seen.append(cmd[:2].copy())

    rec = dataclasses.replace(ctrl, law=dataclasses.replace(ctrl.law, step=recording))
    return sc, ctrl, simulate(sc, rec), np.array(seen)


def test_mpc_never_commands_outside_the_input_limits(mpc_steps):
    """Oracle: invariant. Every command the MPC step produced in closed loop (12 s of paper-sim, whose first steps
    drive u1 and u2 to their limits) lies within Table I's [u_min, u_max]; both reach a limit, and each input is
    held for period_multiple periods between solves."""
    sc, ctrl, _, cmds = mpc_steps
    nom = sc.profile.nominal(sc.plant)
    assert cmds.shape[0] == sc.n_periods
    assert np.all(cmds >= np.array(nom.u_min[:2])) and np.all(cmds <= np.array(nom.u_max[:2]))
    for i in range(2):
        assert np.isclose(cmds[:, i], nom.u_max[i]).any() or np.isclose(cmds[:, i], nom.u_min[i]).any()
    m = ctrl.config.period_multiple
    blocks = cmds[: (cmds.shape[0] // m) * m].reshape(-1, m, 2)
    assert np.all(blocks == blocks[:, :1, :])


def test_mpc_runs_are_deterministic(mpc_steps):
    """Oracle: determinism. The same scenario and seed, simulated again with the same (already used) controller and
    its shared OSQP solvers, gives bit-identical inputs: each solve depends only on the law state (warm start and
    rho reset kept there)."""
    sc, ctrl, first, _ = mpc_steps
    again = simulate(sc, ctrl)
    assert np.array_equal(first.u, again.u)
    assert len(np.unique(first.u[:, 0])) > 50


# --------------------------------------------------------------------------------------------------------------
# closed loop on the twin
# --------------------------------------------------------------------------------------------------------------
_HOVER = {
    "ce150": ("nominal", {"C_psi": 0.0, "C_phi": 0.0}, (2e-3, 1e-3)),
    "trms-33-220": ("trms-hover", {"profile": "trms-33-220", "B2_psi": 0.0, "B2_phi": 0.0}, (2e-2, 1e-2)),
}


@pytest.mark.parametrize("profile", sorted(_HOVER))
@pytest.mark.parametrize("kind", ["lqg", "plq", "mpc"])
def test_hover_with_zero_steady_state_error_against_a_torque_step(profile, kind):
    """Oracle: integral action (offset-free tracking). Hovering at psi = 0 on the nominal twin (Coulomb friction
    off: its stick-slip makes any integrating loop hunt), a constant torque step on both axes at t = 2 s (5 % of
    the gravity torque on the elevation) is rejected: over the last 3 s of 40 s the mean |e| is below 0.03 deg on
    both axes, although the step moved the angles by more than 1 deg."""
    name, plant, (d_psi, d_phi) = _HOVER[profile]
    zero = {"kind": "steps", "times": [0.0], "values_deg": [0.0]}
    sc = load_scenario(name, {"duration": 40.0, "plant": plant, "initial": {"psi_deg": 0.0, "phi_deg": 0.0},
                              "reference": {"psi": zero, "phi": zero},
                              "torque_steps": {"times": [2.0], "psi": [d_psi], "phi": [d_phi]}})  # fmt: skip
    res = simulate(sc, kind, log_every=10)
    err = np.degrees(np.abs(res.y - res.ref[:, :2, 0]))
    assert res.status == "ok"
    assert err.max(axis=0).min() > 1.0
    assert err[res.t >= 37.0].mean(axis=0).max() < 0.03


# --------------------------------------------------------------------------------------------------------------
# configuration errors
# --------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("over", "pattern"),
    [
        ({"lqg": {"schedule_deg": [0.0, -10.0]}}, r"controllers\.lqg\.schedule_deg must be strictly increasing"),
        ({"lqg": {"schedule_deg": [-40.0, 60.0]}},
         r"controllers\.lqg\.schedule_deg\[1\] = 60 deg: operating_point\.psi must be in \[-0\.785398, 0\.785398\]"),
        ({"plq": {"velocity_cutoff": [5000.0, 30.0]}}, r"controllers\.plq\.velocity_cutoff\[0\] \(elevation\) must be"),
        ({"mpc": {"period_multiple": 0}}, r"controllers\.mpc\.period_multiple must be in \[1, 1000\], got 0"),
        ({"mpc": {"horizon": 1}}, r"controllers\.mpc\.horizon must be in \[2, 400\], got 1"),
        ({"mpc": {"input_max": [0.0, 0.1]}}, r"controllers\.mpc\.input_max\[0\] must be in \[0\.0001, 100\]"),
        ({"lqg": {"gain": 1.0}}, r"unknown key 'gain' in controllers\.lqg; allowed keys: "),
    ],
)  # fmt: skip
def test_bad_configuration_names_the_field(over, pattern):
    """Oracle: the error contract (STYLE 8). A bad value is rejected with a ConfigError naming the dotted field and
    the allowed range, when the scenario loads or when the law is designed."""
    kind = next(iter(over))
    with pytest.raises(ConfigError, match=pattern):
        sc = load_scenario("nominal", {"controllers": over})
        make_controller(sc, kind)
