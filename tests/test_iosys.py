"""The twin as a python-control ``NonlinearIOSystem`` (``ricsmc.nlsys``).

Oracles (second implementations of the same model):
* the simulator: an open-loop run of the twin (RK4 over the compiled kernel, inputs held) and python-control's
  ``input_output_response`` of the system (scipy's adaptive RK45) give the same states and angles to the
  solvers' tolerance, on the CE 150 and on the TRMS;
* ``ricsmc.linearize`` (Richardson-extrapolated central differences of the kernel): python-control's own
  ``linearize`` of the system at the same trim gives the same A and B;
* the profile's trim: it is an equilibrium of the system (dx/dt = 0 there).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

ct = pytest.importorskip("control")

import ricsmc  # noqa: E402
from ricsmc.scenario import load_scenario  # noqa: E402
from ricsmc.sim.simulator import simulate  # noqa: E402


@pytest.mark.parametrize(("scenario", "du"), [("nominal", (0.02, 0.05, 0.0)), ("trms-hover", (0.05, 0.1, 0.0))])
def test_input_output_response_equals_an_open_loop_run_of_the_twin(scenario: str, du: tuple) -> None:
    base = load_scenario(scenario, {"duration": 1.5})
    trim = simulate(base).u[0]  # the applied inputs at the start: the trim of the run's start (no uncertainty)
    u = [float(trim[i] + du[i]) for i in range(3)]
    sc = load_scenario(scenario, {"duration": 1.5, "log_every": 10, "controllers": {"hold": {
        "kind": "open-loop", "times": [0.0], "u1": [u[0]], "u2": [u[1]], "u3": [u[2]]}}})  # fmt: skip
    r = simulate(sc, "hold")
    assert r.status == "ok" and int(r.stops.sum()) == 0  # away from the stops, where the ODE is the twin
    prof = sc.profile
    assert np.ptp(prof.user_angles(r.x)[:, 0]) > 1e-3  # the run moves: the comparison is not of two rests
    sys = ricsmc.nlsys(sc)
    nu = len(sys.input_labels)
    U = np.tile(np.asarray(r.u[0, :nu])[:, None], (1, r.t.size))
    resp = ct.input_output_response(sys, r.t, U, r.x[0], solve_ivp_method="RK45",
                                    solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-12})  # fmt: skip
    assert np.abs(resp.states.T - r.x).max() < 1e-6
    assert np.abs(resp.outputs.T - prof.user_angles(r.x)).max() < 1e-6


@pytest.mark.parametrize(("scenario", "point"), [("nominal", (0.3, 0.0, 0.0)), ("trms-hover", (0.1, 0.0))])
def test_python_control_linearize_of_the_system_equals_ricsmc_linearize(scenario: str, point: tuple) -> None:
    sc = load_scenario(scenario)
    lin, info = ricsmc.linearize(sc, point, coulomb=True, return_info=True)
    sys = ricsmc.nlsys(sc)
    nu = len(sys.input_labels)
    u0 = np.asarray(info.u0[:nu])
    assert np.abs(sys.dynamics(0.0, info.x0, u0)).max() < 1e-9  # the trim is an equilibrium of the system
    ours = ct.linearize(sys, info.x0, u0, eps=1e-7)
    A, B = np.asarray(lin.A), np.asarray(lin.B)
    scale_a, scale_b = np.abs(A).max(), np.abs(B).max()
    assert np.abs(np.asarray(ours.A) - A).max() < 1e-5 * scale_a
    assert np.abs(np.asarray(ours.B)[:, :2] - B).max() < 1e-5 * scale_b
    assert np.abs(np.asarray(ours.C) - np.asarray(lin.C)).max() < 1e-9  # an affine map: differences exact


def test_disturbance_inputs_enter_as_torques_and_bad_plants_are_refused() -> None:
    sc = load_scenario("nominal")
    sys = ricsmc.nlsys(sc, disturbance_inputs=True, name="twin")
    assert sys.name == "twin" and sys.input_labels == ["u1", "u2", "u3", "d_psi", "d_phi"]
    _, info = ricsmc.linearize(sc, (0.3, 0.0, 0.0), coulomb=True, return_info=True)
    u = np.concatenate([info.u0, [0.01, 0.0]])
    dx = sys.dynamics(0.0, info.x0, u)
    p = dataclasses.replace(sc.plant)
    # a torque d on the elevation alone accelerates it by d / a_psi (the elevation's inertia, model_facts (39))
    assert dx[1] == pytest.approx(0.01 / p.a_psi, rel=1e-12) and np.abs(np.delete(dx, 1)).max() < 1e-12
    with pytest.raises(ricsmc.ConfigError, match="plant must be a profile parameter record or a Scenario"):
        ricsmc.nlsys("ce150")
