"""Tests of the CE 150 plant kernel (ricsmc.plant): equilibria, invariants, stops and saturation.

Each test names its oracle in its docstring. Angles: the kernel state uses psi from the downward vertical,
results and scenarios the Table I angle psi_table = psi - 90 deg (model_facts.md §2).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ricsmc.plants.ce150 import (
    DPHI,
    DPSI,
    NX,
    PHI,
    PSI,
    W1,
    W1A,
    W2,
    W2A,
    ZR,
    CE150Params,
    apply_stops,
    energy,
    kernel_params,
    rhs,
)  # fmt: skip
from ricsmc.sim.simulator import simulate, trim

# A conservative plant: no damping, no Coulomb friction, no coupling through the motors.
LOSSLESS = dict(B_psi=0.0, C_psi=0.0, B_phi=0.0, C_phi=0.0)


@pytest.mark.parametrize("u1", [0.42, 0.5, 0.55])
def test_static_elevation_matches_equilibrium_of_39(open_loop, u1):
    """Oracle: equilibrium of (39) at rest, tau1(u1) = tau_g sin(psi): psi = asin(tau1/tau_g) from the vertical.

    C_psi = 0 (no stiction band), K = 0 (no reaction torque, so the azimuth stays at rest and the
    gyroscopic and centrifugal terms vanish), stops widened to +-90 deg and never reached: the run starts
    trimmed at -45 deg and u1 steps to the value under test.
    The elevation is a damped pendulum (zeta ~ 0.1, decay time ~ 5 s); 80 s settle it to < 1e-7 rad.
    """
    plant = {"C_psi": 0.0, "K": 0.0, "psi_min_deg": -90.0, "psi_max_deg": 90.0}
    initial = {"trim": True, "psi_deg": -45.0}  # motors start at the -45 deg hover speed (no free fall)
    res = simulate(open_loop(u1, 0.0, duration=80.0, plant=plant, initial=initial))
    p = CE150Params()
    psi_eq = math.asin(p.tau1(u1) / p.tau_g)  # from the vertical
    assert res.stops.sum() == 0
    assert res.x[-1, PSI] == pytest.approx(psi_eq, abs=1e-7)
    assert res.psi[-1] == pytest.approx(psi_eq - math.pi / 2, abs=1e-7)
    assert abs(res.x[-1, DPSI]) < 1e-7


def test_steady_azimuth_rate_matches_44(open_loop):
    """Oracle: steady state of (44) with C_phi = 0: phi' = (tau2(u2) - K u1) / B_phi.

    The main motor holds u1 = 0.3 (the body rests on the lower stop, tau1 < tau_g sin 45 deg), the tail u2 =
    0.05 MU; the slowest transient is the reaction-torque pole Tp = 0.75 s, so after 12 s it is < 1e-6.
    """
    u1, u2 = 0.3, 0.05
    res = simulate(open_loop(u1, u2, psi_deg=-45.0, duration=12.0, plant={"C_phi": 0.0}))
    p = CE150Params()
    rate = (p.tau2(u2) - p.K * u1) / p.B_phi
    assert res.x[-1, DPHI] == pytest.approx(rate, rel=1e-5)
    assert abs(res.phi).max() < math.radians(130.0)  # never on an azimuth stop


def test_rhs_is_stationary_at_the_44_steady_state():
    """Oracle: closed-form steady state of (44), (47), (49): every derivative but phi' vanishes exactly."""
    p = CE150Params(C_phi=0.0)
    kp = kernel_params(p)
    u1, u2 = 0.3, -0.12
    rate = (p.tau2(u2) - p.K * u1) / p.B_phi
    x = np.zeros(NX)
    x[PSI] = math.pi / 2 - 0.3
    x[DPHI] = rate
    x[W1A] = x[W1] = x[ZR] = u1
    x[W2A] = x[W2] = u2
    xdot = rhs(0.0, x, np.array([u1, u2, 0.0]), kp)
    assert xdot[PHI] == rate
    others = np.delete(xdot, [PHI, DPSI])
    np.testing.assert_allclose(others, 0.0, atol=1e-15)


def test_hover_inputs_match_published_numbers():
    """Oracle: published numbers, model_facts.md §3: hover u1 ~ 0.561 MU at psi_table = 0, ~0.465 at +-45 deg,
    tail u2 ~ 0.025-0.030 MU; ``simulator.trim`` returns the same u1 (closed form of (48))."""
    p = CE150Params()
    assert p.hover_u1() == pytest.approx(0.561, abs=1e-3)
    assert p.hover_u1(math.radians(45.0)) == pytest.approx(0.465, abs=1e-3)
    assert p.hover_u1(math.radians(-45.0)) == pytest.approx(0.465, abs=1e-3)
    for deg in (-45.0, 0.0, 30.0):
        u1, u2 = trim(p, math.radians(deg), 0.0)
        assert u1 == pytest.approx(p.hover_u1(math.radians(deg)), rel=1e-12)
        assert p.tau2(u2) == pytest.approx(p.K * u1, rel=1e-12)  # tail balances the reaction torque
    assert 0.025 <= trim(p, 0.0, 0.0)[1] <= 0.030


def _swing(rk4, p: CE150Params, psi_table_deg: float, dphi0: float, t_end: float = 4.0, h: float = 5e-4):
    kp = kernel_params(p)
    x0 = np.zeros(NX)
    x0[PSI] = math.radians(psi_table_deg) + math.pi / 2
    x0[DPHI] = dphi0
    traj = rk4(x0, np.zeros(3), kp, h, int(round(t_end / h)))
    e = energy(traj, kp)
    return traj, np.max(np.abs(e - e[0])) / kp.tau_g  # drift relative to the gravity energy scale


def test_energy_conserved_pure_elevation_swing(rk4):
    """Oracle: physical invariant. No input, no damping: E = a_psi psi'^2/2 - tau_g cos psi is conserved.

    Paper model (constant a_phi, centrifugal (40)); the azimuth stays at rest so (40) is inactive.
    RK4 at h = 0.5 ms keeps the relative drift below 1e-8 over four swings.
    """
    traj, drift = _swing(rk4, CE150Params(**LOSSLESS), 35.0, 0.0)
    assert np.ptp(traj[:, PSI]) > math.radians(60.0)  # it really swings, +-55 deg about the bottom
    assert np.all(traj[:, DPHI] == 0.0)
    assert drift < 1e-8


def test_energy_conserved_lagrangian_spinning_azimuth(rk4):
    """Oracle: physical invariant. With a_phi = a_psi sin(psi) (46), the Lagrangian centrifugal term
    0.5 a_phi'(psi) phi'^2 and the inertia-rate term in (44), the energy
    E = a_psi psi'^2/2 + a_phi phi'^2/2 - tau_g cos psi is conserved while the azimuth spins and exchanges
    energy with the elevation."""
    p = CE150Params(**LOSSLESS, centrifugal="lagrangian", inertia_model="sin")
    traj, drift = _swing(rk4, p, 20.0, 2.0)
    assert np.ptp(traj[:, DPHI]) > 0.05  # the azimuth rate really varies (energy is exchanged)
    assert drift < 1e-8


def test_paper_centrifugal_term_does_not_conserve_energy(rk4):
    """Oracle: documented finding about (40). The paper's tau_cf = m l phi'^2 sin cos, m l = tau_g/g, is not
    the derivative of the kinetic energy a_psi sin(psi) phi'^2/2, so with a spinning azimuth the same
    lossless run drifts by far more than the integrator error (> 1e-6, versus < 1e-8 for the Lagrangian
    form): a fact of (40), not of the integrator."""
    p = CE150Params(**LOSSLESS, centrifugal="paper", inertia_model="sin")
    _, drift = _swing(rk4, p, 20.0, 2.0)
    assert drift > 1e-6


def test_elevation_stops_hold(open_loop):
    """Oracle: invariant, Table I output range. Full main motor for 10 s drives the body onto the upper stop
    and never past it; with u1 = 0 it falls and rests on the lower stop (inelastic, restitution 0)."""
    up = simulate(open_loop(0.6, 0.0, psi_deg=-45.0, duration=10.0))
    assert up.psi.max() <= math.radians(45.0) + 1e-12
    assert up.psi[-1] == pytest.approx(math.radians(45.0), abs=1e-12)
    assert up.stops.any()
    down = simulate(open_loop(0.0, 0.0, psi_deg=0.0, duration=10.0))
    assert down.psi.min() >= math.radians(-45.0) - 1e-12
    assert down.psi[-1] == pytest.approx(math.radians(-45.0), abs=1e-12)
    assert down.x[-1, DPSI] == 0.0


def test_azimuth_stop_holds(open_loop):
    """Oracle: invariant, Table I azimuth range +-130 deg (S3): full tail input reaches the stop, stays on it."""
    res = simulate(open_loop(0.0, 0.3, psi_deg=-45.0, duration=10.0))
    assert res.phi.max() <= math.radians(130.0) + 1e-12
    assert res.phi[-1] == pytest.approx(math.radians(130.0), abs=1e-12)
    assert res.phi.min() >= 0.0


def test_apply_stops_projects_and_reports(nominal_kp):
    """Oracle: closed form of the stop: the state is put on the stop, the velocity into it reversed x e."""
    x = np.zeros(NX)
    x[PSI], x[DPSI] = nominal_kp.psi_hi + 0.1, 2.0
    x[PHI], x[DPHI] = nominal_kp.phi_lo - 0.1, -1.0
    assert apply_stops(x, nominal_kp) == 1
    assert (x[PSI], x[DPSI], x[PHI], x[DPHI]) == (nominal_kp.psi_hi, 0.0, nominal_kp.phi_lo, 0.0)
    # moving away from a stop is kept; inside the range nothing changes
    x[PSI], x[DPSI] = nominal_kp.psi_lo - 1e-3, 0.5
    x[PHI], x[DPHI] = 0.0, 0.7
    assert apply_stops(x, nominal_kp) == 1
    assert (x[PSI], x[DPSI]) == (nominal_kp.psi_lo, 0.5)
    y = x.copy()
    y[PSI] = math.pi / 2
    assert apply_stops(y, nominal_kp) == 0
    kp_e = kernel_params(dataclasses.replace(CE150Params(), restitution=0.5))
    z = np.zeros(NX)
    z[PSI], z[DPSI] = kp_e.psi_hi + 0.01, 2.0
    apply_stops(z, kp_e)
    assert z[DPSI] == -1.0


def test_input_saturation_in_rhs(nominal_kp):
    """Oracle: Table I input limits. rhs with u beyond the limits equals rhs with u at the limits."""
    x = np.array([1.7, 0.3, 0.2, -0.4, 0.5, 0.45, 0.1, 0.05, 0.4, -0.2])
    np.testing.assert_array_equal(rhs(0.0, x, [5.0, 2.0, -3.0], nominal_kp), rhs(0.0, x, [0.6, 0.3, -1.0], nominal_kp))
    np.testing.assert_array_equal(rhs(0.0, x, [-5.0, -2.0, 3.0], nominal_kp), rhs(0.0, x, [0.0, -0.3, 0.0], nominal_kp))
    assert not np.array_equal(rhs(0.0, x, [0.5, 0.0, 0.0], nominal_kp), rhs(0.0, x, [0.6, 0.0, 0.0], nominal_kp))


@pytest.mark.parametrize("profile", ["ce150", "trms-33-220"])
def test_stops_reverse_the_velocity_into_them_by_the_restitution(profile: str) -> None:
    """Oracle: Newton's restitution law at a stop, v+ = -e v- for the velocity into it, the angle put back on it;
    a velocity away from the stop is kept. Both rigs share the kernel (ricsmc.plants._stops)."""
    import dataclasses

    from ricsmc.plants import get_profile

    prof = get_profile(profile)
    kp = prof.pack(dataclasses.replace(prof.params_type(), restitution=0.5))
    mod = __import__(prof.kernel_module, fromlist=["apply_stops"])
    cases = [  # (angle index, past which end, velocity before, velocity after)
        (0, kp.psi_lo - 0.01, -2.0, 1.0), (0, kp.psi_hi + 0.01, 2.0, -1.0), (0, kp.psi_lo - 0.01, 3.0, 3.0),
        (2, kp.phi_lo - 0.01, -4.0, 2.0), (2, kp.phi_hi + 0.01, 4.0, -2.0), (2, kp.phi_hi + 0.01, -1.0, -1.0),
    ]  # fmt: skip
    for i, angle, v_in, v_out in cases:
        x = np.zeros(prof.nx)
        x[0], x[2] = 0.5 * (kp.psi_lo + kp.psi_hi), 0.5 * (kp.phi_lo + kp.phi_hi)
        x[i], x[i + 1] = angle, v_in
        assert mod.apply_stops(x, kp) == 1
        end = (kp.psi_lo, kp.psi_hi) if i == 0 else (kp.phi_lo, kp.phi_hi)
        assert x[i] == min(max(angle, end[0]), end[1]) and x[i + 1] == v_out, (i, angle, v_in)
