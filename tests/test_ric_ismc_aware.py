"""Tests of the actuator-aware RIC-ISMC (ricsmc.laws.ric_ismc_aware). Each test names its oracle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ricsmc import load_scenario, simulate
from ricsmc.actuator import ActuatorDesign, actuator_params, actuator_state, actuator_step
from ricsmc.laws import DesignModel, get_law
from ricsmc.laws import ric_ismc_aware as aw
from ricsmc.plants import NominalModel, get_profile
from ricsmc.plants.ce150 import DPHI, DPSI, CE150Params

A_N = 0.004  # kg*m^2


def _paper_keys(preset: dict) -> dict:
    """The ric-ismc keys of a preset as ric-ismc-aware keys with every extension off."""
    keys = ("Lambda", "lambda1", "lambda2", "k", "boundary_layer", "anti_windup", "velocity_cutoff",
            "velocity_damping", "lead_stages", "lead_tc", "preload_integrator")  # fmt: skip
    cfg = {k: preset[k] for k in keys}
    cfg.update(kind="ric-ismc-aware", estimator="filter", compensate_gravity=False, compensate_friction=False,
               compensate_coupling=False)  # fmt: skip
    return cfg


@pytest.mark.parametrize("name", ["ric-ismc", "ric-ismc-retuned"])
def test_extensions_off_reduce_to_law_50(name):
    """Oracle: second implementation. With the observer replaced by the velocity filter and no model
    compensation, ric-ismc-aware is law (50) as ric-ismc implements it: the same u and sigma, bit for bit, on
    20 s of paper-sim (uncertainty, wind, quantisation)."""
    from dataclasses import asdict

    sc = load_scenario("paper-sim", {"duration": 20.0})
    preset = asdict(sc.controller_config(name))
    sc2 = load_scenario("paper-sim", {"duration": 20.0, "controllers": {"x": _paper_keys(preset)}})
    a, b = simulate(sc, name), simulate(sc2, "x")
    assert np.array_equal(a.u, b.u)
    assert np.array_equal(a.sigma, b.sigma)
    assert len(np.unique(a.u[:, 0])) > 100  # a non-trivial run


def _double_integrator() -> DesignModel:
    """Nominal model a_n q'' = tau on both axes: ideal actuator (tau = w = u), no gravity, friction, coupling."""
    nom = NominalModel(
        profile="ce150", inertia=(A_N, A_N), prop_a=(0.0, 0.0), prop_b=(1.0, 1.0), prop_signed=(True, True),
        motor_order=(0, 0), motor_T=(1.0, 1.0), motor_gain=(1.0, 1.0), u_min=(-1.0, -1.0, -1.0),
        u_max=(1.0, 1.0, 1.0), y_min=(-3.0, -3.0), y_max=(3.0, 3.0), tau_g=0.0, gravity_offset=0.0,
        viscous=(0.0, 0.0), coulomb=(0.0, 0.0), reaction_K=0.0, reaction_Tz=1.0, reaction_Tp=1.0,
        reaction_from_rotor=False, gyro=0.0,
    )  # fmt: skip
    return DesignModel(get_profile("ce150"), CE150Params(), nom, (0.0, 0.0), (0.0, 0.0, 0.0))


def _perfect_run(boundary_layer: float, lambda2: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The law on its own nominal model a_n q'' = tau (ideal actuator, ZOH), no noise, no disturbance, from rest
    at the reference, with a reference consistent with the ZOH (q''_ref held over each period, q_ref its exact
    double integral); returns sigma (n, 2), e (n, 2) and the reference angles."""
    ts, n = 1e-3, 4000
    model = _double_integrator()
    cfg = aw.RicIsmcAwareConfig(lambda2=(lambda2, lambda2), boundary_layer=(boundary_layer, boundary_layer),
                                lead_stages=(0, 0), observer_bandwidth=(20.0, 20.0))  # fmt: skip
    d = aw.design(cfg, model, ts)
    ap = actuator_params(ActuatorDesign("torque"), model.nominal, ts)
    ast, fb = actuator_state(ap, model.nominal, np.zeros(3))
    P, S = d.params, d.state0.copy()
    k = np.arange(n)
    acc = np.where((k // 500) % 2 == 0, 1.0, -1.0) * np.array([[0.7], [-0.4]])  # rad/s^2, held per period
    q = np.zeros((2, n + 1))
    v = np.zeros((2, n + 1))
    for j in range(n):  # exact double integration of the held acceleration
        v[:, j + 1] = v[:, j] + acc[:, j] * ts
        q[:, j + 1] = q[:, j] + v[:, j] * ts + 0.5 * acc[:, j] * ts * ts
    x = np.zeros((2, 2))  # plant (q, v) per axis
    sig, err = np.zeros((n, 2)), np.zeros((n, 2))
    cmd, u, diag = np.zeros(3), np.zeros(3), np.zeros((2, 4))
    for j in range(n):
        r = np.zeros((3, 3))
        r[:2, 0], r[:2, 1], r[:2, 2] = q[:, j], v[:, j], acc[:, j]
        aw.step(P, S, j * ts, x[:, 0].copy(), r, fb, cmd, diag)
        actuator_step(ap, ast, cmd, u, fb)
        sig[j], err[j] = diag[:, 0], x[:, 0] - q[:, j]
        a = u[:2] / A_N
        x[:, 0] += x[:, 1] * ts + 0.5 * a * ts * ts
        x[:, 1] += a * ts
    return sig, err, q


def test_perfect_model_slides_from_t0_with_zero_error():
    """Oracle: the I-SMC's defining property. On its own nominal model with a ZOH-consistent smooth reference
    the model-based observer is exact, so there is no reaching phase: with a boundary layer sigma = 0 and
    e = 0 from t = 0 to rounding (< 1e-12); with sgn, rounding-level sigma is switched at full gain, so sigma
    stays within one switching step of the surface from t = 0 (|sigma| <= 2 lambda2 Ts, inside the issue's
    band 5 lambda2 Ts), and e = s/(s + Lambda)^2 sigma within the L1 bound 2/(e Lambda) max|sigma|."""
    sig, err, q = _perfect_run(0.5, 5.0)
    assert np.abs(sig).max() < 1e-12
    assert np.abs(err).max() < 1e-12
    assert np.abs(q).max() > 0.5  # the reference moved
    sig, err, _ = _perfect_run(0.0, 5.0)
    step = 5.0 * 1e-3  # lambda2 Ts
    assert np.abs(sig).max() <= 2.0 * step
    lam = aw.RicIsmcAwareConfig().Lambda
    for i in range(2):
        assert np.abs(err[:, i]).max() <= 2.0 / (math.e * lam[i]) * np.abs(sig[:, i]).max()


@pytest.mark.parametrize(("omega", "ts", "a_n"), [(5.0, 1e-3, 0.00437), (15.0, 1e-3, 0.00414), (40.0, 2e-3, 0.068)])
def test_observer_error_dynamics_have_the_designed_poles(omega, ts, a_n):
    """Oracle: closed form. The error of the current estimator evolves as (I - L C) Ad; its characteristic
    polynomial equals (z - exp(-omega Ts))^3 (coefficients to 1e-12)."""
    ad, _ = aw.observer_model(a_n, ts)
    L = aw.observer_gain(ad, omega, ts)
    m = (np.eye(3) - np.outer(L, [1.0, 0.0, 0.0])) @ ad
    p = math.exp(-omega * ts)
    np.testing.assert_allclose(np.poly(m), [1.0, -3 * p, 3 * p * p, -(p**3)], atol=1e-12)


@pytest.mark.parametrize("order", [1, 2])
def test_motor_model_mean_speed_matches_the_integral(order):
    """Oracle: closed form of the ZOH solution of gain/(T s + 1)^order: the period's mean speed row agrees with a
    fine numerical integral of the exact trajectory, and Phi, Gamma reproduce it at the period's end."""
    t_m, g, ts = 0.3, 1.3, 0.01
    phi, gam, avg = aw.motor_zoh(order, t_m, g, ts)
    wa0, w0, u = 0.2, -0.1, 0.5
    if order == 1:
        wa0 = 0.0
    tt = np.linspace(0.0, ts, 20001)
    e = np.exp(-tt / t_m)
    if order == 1:
        w = g * u + (w0 - g * u) * e
        end = (0.0, w[-1])
    else:
        wa = g * u + (wa0 - g * u) * e
        w = g * u + (w0 - g * u) * e + (wa0 - g * u) * (tt / t_m) * e
        end = (wa[-1], w[-1])
    mean = np.trapezoid(w, tt) / ts
    assert avg @ [wa0, w0, u] == pytest.approx(mean, rel=1e-9)
    np.testing.assert_allclose(phi @ [wa0, w0] + gam * u, end, rtol=1e-12, atol=1e-15)


def test_observer_rate_converges_on_the_twin_with_the_true_model():
    """Oracle: invariant (an observer of the true model tracks the true state). Nominal plant = true plant, no
    noise or wind, the nominal scenario's steps: after the first 2 s the estimated rates stay within 3 % of the
    largest true rate of each axis (the residual is the ZOH approximation of the torques between samples)."""
    r = simulate(load_scenario("nominal", {"duration": 40.0}), "ric-ismc-aware")
    late = r.t >= 2.0
    for i, col in enumerate((DPSI, DPHI)):
        true = r.x[late, col]
        err = np.abs(r.rate_hat[late, i] - true)
        assert np.abs(true).max() > 0.05
        assert err.max() < 0.03 * np.abs(true).max(), (i, err.max(), np.abs(true).max())


def test_trimmed_start_is_bumpless_and_slides_from_zero():
    """Oracle: closed form of the start. Trimmed at the reference with the nominal model, the model terms carry
    the trim torque: sigma(0) = 0 and the first command is the trim voltage (to 1e-9)."""
    sc = load_scenario("nominal", {"duration": 0.01})
    r = simulate(sc, "ric-ismc-aware")
    from ricsmc.sim.simulator import prepare

    run = prepare(sc, "ric-ismc-aware")
    assert abs(r.sigma[0, 0]) < 1e-12 and abs(r.sigma[0, 1]) < 1e-12
    np.testing.assert_allclose(r.u[0, :2], run.u0[:2], rtol=1e-9)


def test_bad_observer_bandwidth_names_the_field():
    """Oracle: the error contract (the discrete observer needs omega_o Ts < 1)."""
    from ricsmc import ConfigError

    sc = load_scenario("nominal", {"Ts": 0.01, "controllers": {"ric-ismc-aware": {"observer_bandwidth": [150, 5]}}})
    with pytest.raises(ConfigError, match=r"controllers\.ric-ismc-aware\.observer_bandwidth\[0\] \(elevation\)"):
        simulate(sc, "ric-ismc-aware")
    assert get_law("ric-ismc-aware").compiled
