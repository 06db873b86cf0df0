"""The boundary-layer sizing rule (issue 14; docs/control_law.md): each test names its oracle."""

from __future__ import annotations

import math

import pytest

from ricsmc import load_scenario
from ricsmc._config import ConfigError
from ricsmc.analysis.sizing import boundary_layer_sizing, reference_extremes
from ricsmc.synthesis.design import boundary_layer_cover, lumped_uncertainty_bound


def test_lumped_bound_is_the_documented_sum():
    """Oracle: hand computation of D = d + level (B v + C + a acc + r)."""
    d = lumped_uncertainty_bound(inertia=0.004, viscous=0.008, coulomb=5e-4, level=0.3, rate_max=0.75,
                                 accel_max=0.43, disturbance_max=1e-3, reaction_max=9.7e-4)  # fmt: skip
    assert d == pytest.approx(1e-3 + 0.3 * (0.008 * 0.75 + 5e-4 + 0.004 * 0.43 + 9.7e-4), rel=1e-14)
    with pytest.raises(ValueError, match="rate_max must be >= 0"):
        lumped_uncertainty_bound(inertia=1, viscous=0, coulomb=0, level=0.3, rate_max=-1, accel_max=0)
    with pytest.raises(ValueError, match="k must be"):
        boundary_layer_cover(0.1, 0.1, 0.1, k=1.0)


def _sigma_run(a, eta1, eta2, phi, delta, t_end=20.0, dt=1e-4):
    """Explicit Euler of a sigma' = -(eta1 sigma + eta2 sat(sigma/Phi)) + Delta(t) from sigma(0) = Phi."""
    s, worst = phi, phi
    for k in range(int(t_end / dt)):
        sw = max(-1.0, min(1.0, s / phi))
        s += dt * (-(eta1 * s + eta2 * sw) + delta(k * dt)) / a
        worst = max(worst, abs(s))
    return worst


def test_the_rule_makes_the_layer_invariant_and_its_violation_leaves_it():
    """Oracle: the invariance argument. With eta2 + eta1 Phi >= D, |sigma| <= Phi holds under any disturbance
    |Delta| <= D (here a worst-case constant D, and a gust mixing 0.5 and 50 rad/s); with the cover 20 % short,
    the constant disturbance D drives sigma out of the layer."""
    a, phi, eta1 = 0.004, 0.5, 0.004 * 0.4
    D = 2.5e-3
    eta2 = D - eta1 * phi  # exactly at the rule
    assert boundary_layer_cover(eta1, eta2, phi) == pytest.approx(D)
    gust = lambda t: D * (0.5 * math.sin(0.5 * t) + 0.5 * math.sin(50 * t))  # noqa: E731
    assert _sigma_run(a, eta1, eta2, phi, lambda t: D) <= phi * (1 + 1e-9)
    assert _sigma_run(a, eta1, eta2, phi, gust) <= phi * (1 + 1e-9)
    short = 0.8 * D - eta1 * phi
    assert _sigma_run(a, eta1, short, phi, lambda t: D) > 1.05 * phi


def test_reference_extremes_match_the_prefilter_closed_form():
    """Oracle: closed form of a step A through w^3/(s+w)^3: peak rate 2 e^-2 w A (at t = 2/w), peak acceleration
    (2 - sqrt 2 - (2 - sqrt 2)^2/2) e^-(2 - sqrt 2) w^2 A; and with the shaper, the rate is R."""
    w, amp = 1.5, 40.0
    sc = load_scenario("nominal", {"duration": 30.0, "reference": {
        "psi": {"kind": "steps", "times": [0.0, 2.0], "values_deg": [0.0, amp], "smoothing": w, "max_rate_deg_s": 0.0},
        "phi": {"kind": "steps", "times": [0.0, 2.0], "values_deg": [0.0, 100.0], "smoothing": w,
                "max_rate_deg_s": 10.0}}})  # fmt: skip
    (rate, acc), (rate_f, _) = reference_extremes(sc)
    a = math.radians(amp)
    u = 2 - math.sqrt(2)
    assert rate == pytest.approx(2 * math.exp(-2) * w * a, rel=2e-3)
    assert acc == pytest.approx((u - u * u / 2) * math.exp(-u) * w * w * a, rel=2e-3)
    assert rate_f == pytest.approx(math.radians(10.0), rel=1e-4)  # a 10 s ramp: the prefilter reaches R


def test_sizing_refuses_a_law_without_a_ric_term():
    """Oracle: the rule's precondition; the error names the controller and the missing gain."""
    sc = load_scenario("paper-sim")
    with pytest.raises(ConfigError, match=r"controllers\.pid.*lambda1"):
        boundary_layer_sizing(sc, "pid")


@pytest.mark.parametrize("scenario", ["paper-sim", "nominal"])
def test_the_shipped_default_controller_satisfies_the_rule(scenario):
    """Oracle: the sizing rule (eta2 + eta1 Phi)/(1 - k) >= D on every axis of the shipped scenarios without a
    ballast move, with their default controller, at the shipped smoothing and on issue 14's setup (w = 1/1.5
    rad/s). (The ballast move of paper-ballast* is a deliberate 1.5 mN*m step the layer is not sized for:
    docs/control_law.md.)"""
    for over in ({}, {"reference": {"psi": {"smoothing": 1 / 1.5}, "phi": {"smoothing": 1 / 1.5}}}):
        sc = load_scenario(scenario, over)
        for ax in boundary_layer_sizing(sc):
            assert ax.holds, f"{scenario} {ax.axis}: cover {ax.cover:.5f} < D {ax.bound:.5f} N*m ({ax.parts})"
            assert ax.margin >= 1.0


def test_the_ballast_move_is_counted_in_the_bound():
    """Oracle: hand computation. On paper-ballast-robust the elevation bound includes K_b |target - initial|
    of the ballast move (and the default controller's layer does not cover it, as documented)."""
    sc = load_scenario("paper-ballast-robust")
    psi, _ = boundary_layer_sizing(sc)
    nom = sc.profile.nominal(sc.plant)
    move = abs(nom.ballast_gain * (sc.ballast.target - sc.ballast.initial))
    assert move > 1e-3
    assert psi.parts["disturbance"] == pytest.approx(sc.wind.c_psi * sc.wind.v_amp**2 + move, rel=1e-12)
    assert not psi.holds
