"""Tests of ``simulate``: failure reporting, recorded shapes, references, and the paper-literal controller's
measured behaviour on the nominal scenario.

Each test names its oracle in its docstring.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ricsmc import SimulationError
from ricsmc.laws import ND
from ricsmc.plants.ce150 import NX
from ricsmc.scenario import load_scenario
from ricsmc.sim.result import TORQUE_NAMES
from ricsmc.sim.simulator import simulate
from ricsmc.synthesis.reference import axis_reference

ARRAYS = ("t", "ref", "y", "x", "u", "diag", "torques", "stops")


def _stiff(open_loop):
    # main motor lag T1 = 30 ms integrated by one RK4 step of 0.1 s: |R(h lambda)| = |R(-3.3)| > 1
    return open_loop(0.5, 0.1, duration=5.0, Ts=0.1, substeps=1, plant={"T1": 0.03})


def test_divergence_stops_with_a_message_not_nan(open_loop):
    """Oracle: invariant of the failure contract. An unstable integration (RK4 outside its stability region)
    raises SimulationError naming the stop time, the state and its value; the partial result is consistent:
    every row but the last is finite, and the last holds the state that tripped the check."""
    with pytest.raises(SimulationError, match=r"stopped at t = \d+\.\d+ s: .*plant state (\w+) = ") as info:
        simulate(_stiff(open_loop))
    res = info.value.result
    assert res.status == "diverged"
    assert "stopped at t =" in res.message and res.events[-1][1] == res.message
    n = res.t.size
    assert 2 <= n < 50
    for name in ARRAYS:
        arr = getattr(res, name)
        assert arr.shape[0] == n, name
    for name in ("t", "ref", "y", "x", "u", "stops"):
        assert np.all(np.isfinite(getattr(res, name)[:-1])), name
    import re

    from ricsmc.plants.ce150 import STATE_NAMES

    state, value = re.findall(r"plant state (\w+) = (\S+)", res.message)[-1]
    i = STATE_NAMES.index(state)
    value = float(value)
    assert res.x[-1, i] == pytest.approx(value, rel=1e-5) or not np.isfinite(res.x[-1, i])
    assert res.t[-1] == pytest.approx(res.t[-2] + res.Ts)


def test_divergence_can_return_instead_of_raise(open_loop):
    """Oracle: documented API (``raise_on_failure=False``): the same run returns the partial result."""
    res = simulate(_stiff(open_loop), raise_on_failure=False)
    assert res.status == "diverged" and "stopped at t =" in res.message
    # enough substeps bring h lambda back into the stability region
    sc = open_loop(0.5, 0.1, duration=5.0, Ts=0.1, substeps=100, plant={"T1": 0.03})
    assert simulate(sc).status == "ok"


def test_recorded_lengths_and_shapes():
    """Oracle: the SimResult contract: N = duration / Ts samples at t = k Ts for every recorded signal."""
    sc = load_scenario("nominal", {"duration": 0.25})
    res = simulate(sc, "dob-smc")
    n = 250
    assert res.t.shape == (n,) and np.allclose(np.diff(res.t), sc.Ts)
    assert res.ref.shape == (n, 3, 3) and res.y.shape == (n, 2) and res.x.shape == (n, NX)
    assert res.u.shape == (n, 3) and res.diag.shape == (n, 2, ND)
    assert res.torques.shape == (n, len(TORQUE_NAMES)) and res.stops.shape == (n,)
    assert all(c.shape == (n,) for c in res.columns().values())
    assert res.status in ("ok", "degraded") and res.seed == sc.seed and res.scenario == sc


def test_references_stay_within_table_i():
    """Oracle: positivity of the impulse response of w^3/(s+w)^3: the smoothed reference is a weighted
    average of the raw levels, so it stays within them and within Table I (psi +-45, phi +-130 deg)."""
    sc = load_scenario("nominal")
    t = np.arange(int(round(sc.duration / sc.Ts))) * sc.Ts
    psi = np.degrees(axis_reference(sc.reference.psi, t, sc.Ts, 0.0, -45.0, 45.0, "reference.psi")[:, 0])
    phi = np.degrees(axis_reference(sc.reference.phi, t, sc.Ts, 0.0, -130.0, 130.0, "reference.phi")[:, 0])
    assert psi.min() >= -20.0 - 1e-9 and psi.max() <= 20.0 + 1e-9
    assert phi.min() >= -60.0 - 1e-9 and phi.max() <= 60.0 + 1e-9
    assert np.abs(psi).max() <= 45.0 and np.abs(phi).max() <= 130.0
    assert psi.max() > 19.9 and phi.min() < -59.9  # the levels are reached


@pytest.fixture(scope="module")
def paper_literal():
    """The paper-literal RIC-ISMC (law (50), sgn, k = 0, gains of the paper) on the nominal scenario, 20 s."""
    return simulate(load_scenario("nominal", {"duration": 20.0}), "ric-ismc")


def _on_elevation_stop(res) -> np.ndarray:
    return np.abs(np.abs(res.psi) - math.radians(45.0)) < 1e-9


def test_paper_literal_ric_ismc_elevation_touches_a_stop_after_the_first_step(paper_literal):
    """Oracle: measured finding (the issue): the paper-literal law (50) does not track the first step
    (0 -> 20 deg at t = 10 s) on the S1 plant: the elevation ends up on a mechanical stop within 10 s of it.
    The run itself stays finite and inside Table I (the stops hold); its status says so (ricsmc.status)."""
    res = paper_literal
    assert res.status == "degraded"
    after = res.t >= 10.0
    assert _on_elevation_stop(res)[after].any()
    assert np.abs(res.psi).max() <= math.radians(45.0) + 1e-12
    assert np.abs(res.phi).max() <= math.radians(130.0) + 1e-12


def test_paper_literal_ric_ismc_azimuth_limit_cycle(paper_literal):
    """Oracle: measured finding. The azimuth trim torque K u1 (~1 mN*m) is below the switching gain
    eta2 = a_n lambda2 (~17 mN*m), so sgn(sigma) cannot settle; through the 0.25 s tail-motor lag the azimuth
    oscillates by tens of degrees while its reference is still constant (t < 10 s)."""
    res = paper_literal
    before = res.t < 10.0
    assert np.all(res.phi_ref[before] == 0.0)
    assert np.ptp(res.phi[before]) > math.radians(20.0)


def test_paper_literal_ric_ismc_holds_trim_before_the_first_step(paper_literal):
    """Oracle: equilibrium. Started trimmed at the reference (e = de = 0, consistently preloaded integrator),
    the elevation holds psi = 0 until the reference first moves at t = 10 s. Regression: an integrator-only
    preload saturated the first command and put the elevation on a stop at t ~ 6.2 s."""
    res = paper_literal
    before = res.t < 10.0
    assert not _on_elevation_stop(res)[before].any()
    assert np.abs(res.psi[before]).max() < math.radians(0.1)
