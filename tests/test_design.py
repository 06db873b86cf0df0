"""Tests of ricsmc.synthesis.design (paper Section II design relations).

Each test names its oracle in its docstring.
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from scipy import signal

from ricsmc.synthesis.design import (
    closed_loop_polynomial,
    disturbance_to_error_tf,
    gains_from_paper,
    invariant_set_radius,
    loop_margins,
    lyapunov_gain_bounds,
    nominal_plant,
    q_filter,
    reaching_time_bound,
    reference_to_nominal_output_tf,
    ric_compensator,
)

A_N = 0.00437  # a_ψ of model_facts.md §3
OMEGAS = np.array([0.01, 0.3, 1.0, 7.0, 40.0, 500.0])


def _num_den(sys: ct.TransferFunction) -> tuple[np.ndarray, np.ndarray]:
    num = np.trim_zeros(np.atleast_1d(np.asarray(sys.num[0][0], dtype=float)), "f")
    den = np.trim_zeros(np.atleast_1d(np.asarray(sys.den[0][0], dtype=float)), "f")
    return num / den[0], den / den[0]


def _freq(sys: ct.TransferFunction, w: np.ndarray) -> np.ndarray:
    num, den = _num_den(sys)
    return np.polyval(num, 1j * w) / np.polyval(den, 1j * w)


# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("lam", [0.5, 8.0, 120.0])
def test_q_filter_equals_first_order_lowpass(lam: float) -> None:
    """Oracle: paper eq. (19), Q = λ/(s+λ), for P_n = 1/(a_n s²), K = a_n λ s in (18).

    Compared coefficient-wise and by frequency response at several ω.
    """
    Q = q_filter(nominal_plant(A_N), ric_compensator(A_N, lam))
    num, den = _num_den(Q)
    np.testing.assert_allclose(num, [lam], rtol=1e-10)
    np.testing.assert_allclose(den, [1.0, lam], rtol=1e-10)
    np.testing.assert_allclose(_freq(Q, OMEGAS), lam / (1j * OMEGAS + lam), rtol=1e-10)


def test_nominal_plant_and_compensator_frequency_response() -> None:
    """Oracle: the defining formulas P_n(jω) = 1/(a_n (jω)²), K(jω) = a_n λ jω (text above (19))."""
    lam = 3.0
    jw = 1j * OMEGAS
    np.testing.assert_allclose(_freq(nominal_plant(A_N), OMEGAS), 1.0 / (A_N * jw**2), rtol=1e-12)
    np.testing.assert_allclose(_freq(ric_compensator(A_N, lam), OMEGAS), A_N * lam * jw, rtol=1e-12)


@pytest.mark.parametrize(("Lam", "l1"), [(1.0, 1.0), (3.0, 5.0), (12.0, 0.7)])
def test_closed_loop_polynomial_matches_np_poly(Lam: float, l1: float) -> None:
    """Oracle: np.poly of the roots [−Λ, −Λ, −λ1], i.e. (s+Λ)²(s+λ1) (model_facts §4)."""
    np.testing.assert_allclose(closed_loop_polynomial(Lam, l1), np.poly([-Lam, -Lam, -l1]), rtol=1e-12)


def test_disturbance_tf_poles_and_zero() -> None:
    """Oracle: the roots of closed_loop_polynomial, {−Λ, −Λ, −λ1}, and a single zero at s = 0.

    Also checks 1/(E/D) denominators: den(E/D) = a_n (s+Λ)²(s+λ1).
    """
    Lam, l1 = 3.0, 5.0
    G = disturbance_to_error_tf(A_N, Lam, l1)
    poles = np.sort(np.real_if_close(ct.poles(G), tol=1e6).real)
    np.testing.assert_allclose(poles, [-l1, -Lam, -Lam], rtol=1e-5)
    np.testing.assert_allclose(np.asarray(ct.zeros(G)), [0.0], atol=1e-12)
    den = np.asarray(G.den[0][0], dtype=float)
    np.testing.assert_allclose(den, A_N * np.poly([-Lam, -Lam, -l1]), rtol=1e-12)


def test_disturbance_tf_dc_gain_zero() -> None:
    """Oracle: integral action in σ — E/D has a zero at s = 0, so its DC gain is exactly 0."""
    G = disturbance_to_error_tf(A_N, 3.0, 5.0)
    assert abs(ct.dcgain(G)) < 1e-15


def test_disturbance_tf_step_response_matches_scipy_lsim() -> None:
    """Oracle: scipy.signal.lsim of −s/(a_n (s+Λ)²(s+λ1)) built independently from np.poly (a second
    implementation), and a step-disturbance error that returns to 0 (integral action)."""
    Lam, l1 = 3.0, 5.0
    t = np.linspace(0.0, 8.0, 1601)
    d = np.full_like(t, 0.01)  # 0.01 N·m step disturbance
    _, y_ct = ct.forced_response(disturbance_to_error_tf(A_N, Lam, l1), T=t, U=d)
    ref = signal.lti([-1.0, 0.0], A_N * np.poly([-Lam, -Lam, -l1]))
    _, y_sp, _ = signal.lsim(ref, U=d, T=t)
    np.testing.assert_allclose(y_ct, y_sp, atol=1e-9 * np.max(np.abs(y_sp)) + 1e-12)
    assert np.max(np.abs(y_sp)) > 1e-4  # the disturbance does act ...
    assert abs(y_sp[-1]) < 1e-3 * np.max(np.abs(y_sp))  # ... and is rejected


def test_reference_to_nominal_output_equals_fig1_loop() -> None:
    """Oracle: Fig. 1 loop C P_n/(1 + C P_n) with C = a_n(2Λs + Λ²), P_n = 1/(a_n s²) (eq. (11)
    without the stray s, model_facts §4), compared by frequency response."""
    Lam = 4.0
    s = ct.tf("s")
    loop = ct.feedback(A_N * (2 * Lam * s + Lam**2) * nominal_plant(A_N), 1)
    got = reference_to_nominal_output_tf(Lam)
    np.testing.assert_allclose(_freq(got, OMEGAS), ct.frequency_response(loop, OMEGAS).complex.ravel())
    assert ct.dcgain(got) == pytest.approx(1.0)


# --------------------------------------------------------------------------------------------------
def test_lyapunov_gain_bounds_formula() -> None:
    """Oracle: eq. (36), η1 = (ρ − p0)/(θ|σ|), η2 = p0; η1 clipped at 0 when ρ ≤ p0."""
    eta1, eta2 = lyapunov_gain_bounds(rho=0.02, p0=0.005, sigma=-0.3, theta=0.5)
    assert eta1 == pytest.approx((0.02 - 0.005) / (0.5 * 0.3))
    assert eta2 == pytest.approx(0.005)
    assert lyapunov_gain_bounds(rho=0.001, p0=0.005, sigma=1.0, theta=0.5) == (0.0, 0.005)


def test_invariant_radius_formula_and_inverse_scaling() -> None:
    """Oracle: eq. (37), r = (ρ − p0)/(η1 θ); r·η1 is constant (r shrinks as 1/η1); 0 when ρ ≤ p0."""
    rho, p0, theta = 0.02, 0.005, 0.4
    eta1s = np.array([0.01, 0.1, 1.0, 10.0])
    r = np.array([invariant_set_radius(rho, p0, e, theta) for e in eta1s])
    np.testing.assert_allclose(r, (rho - p0) / (eta1s * theta), rtol=1e-14)
    np.testing.assert_allclose(r * eta1s, r[0] * eta1s[0], rtol=1e-14)
    assert invariant_set_radius(0.001, 0.005, 1.0, theta) == 0.0


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"theta": 1.5}, r"theta must be in \(0, 1\), got 1\.5"),
        ({"theta": 0.0}, r"theta must be in \(0, 1\)"),
        ({"rho": -1.0}, r"rho must be >= 0"),
        ({"p0": -0.1}, r"p0 must be >= 0"),
        ({"sigma": 0.0}, r"sigma must be finite and nonzero"),
    ],
)
def test_lyapunov_gain_bounds_validation(kwargs: dict[str, float], pattern: str) -> None:
    """Oracle: the admissible ranges stated below (36): θ ∈ (0, 1), ρ ≥ 0, p0 ≥ 0, σ ≠ 0."""
    args = {"rho": 0.02, "p0": 0.005, "sigma": 0.1, "theta": 0.5} | kwargs
    with pytest.raises(ValueError, match=pattern):
        lyapunov_gain_bounds(**args)


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"eta1": 0.0}, r"eta1 must be > 0"),
        ({"theta": 1.0}, r"theta must be in \(0, 1\)"),
        ({"rho": -0.5}, r"rho must be >= 0"),
        ({"p0": float("nan")}, r"p0 must be >= 0"),
    ],
)
def test_invariant_radius_validation(kwargs: dict[str, float], pattern: str) -> None:
    """Oracle: the ranges of (37): η1 > 0, θ ∈ (0, 1), ρ ≥ 0, p0 ≥ 0."""
    args = {"rho": 0.02, "p0": 0.005, "eta1": 1.0, "theta": 0.5} | kwargs
    with pytest.raises(ValueError, match=pattern):
        invariant_set_radius(**args)


def test_reaching_time_bound_formula() -> None:
    """Oracle: from (38), d|σ|/dt ≤ −(η2 − ρ)/a_n, so t_r ≤ a_n|σ0|/(η2 − ρ)."""
    assert reaching_time_bound(-0.5, 0.03, 0.01, A_N) == pytest.approx(A_N * 0.5 / 0.02)
    assert reaching_time_bound(0.0, 0.03, 0.01, A_N) == 0.0
    assert reaching_time_bound(0.5, 0.03, 0.01, A_N, k=0.3) == pytest.approx(A_N * 0.5 / 0.02)


def test_reaching_time_bound_simulated_sliding() -> None:
    """Oracle: explicit Euler integration of a_n σ̇ = −η2 sgn σ + p with the worst-case |p| = ρ
    (p pushing away from 0) reaches σ = 0 no later than the bound."""
    a_n, eta2, rho, s0 = A_N, 0.03, 0.01, 0.4
    dt, s, t = 1e-4, s0, 0.0
    while s > 0.0:
        s += dt * (-eta2 + rho) / a_n
        t += dt
    assert t <= reaching_time_bound(s0, eta2, rho, a_n) + dt


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        ((0.1, 0.01, 0.01, A_N), r"eta2 must be > rho"),
        ((0.1, 0.005, 0.01, A_N), r"eta2 must be > rho"),
        ((0.1, 0.03, 0.01, A_N, 1.0), r"k must be in \[0, 1\)"),
        ((0.1, 0.03, 0.01, -1.0), r"a_n must be > 0"),
    ],
)
def test_reaching_time_bound_validation(args: tuple[float, ...], pattern: str) -> None:
    """Oracle: the ideal-sliding condition η2 > ρ of (38), k ∈ [0, 1) of (27), a_n > 0."""
    with pytest.raises(ValueError, match=pattern):
        reaching_time_bound(*args)


def test_gains_from_paper() -> None:
    """Oracle: substitution above (50), η1 = a_n λ1, η2 = a_n λ2, scaled by 1/(1−k) in (30), (31)."""
    assert gains_from_paper(A_N, 5.0, 2.0) == pytest.approx((A_N * 5.0, A_N * 2.0))
    assert gains_from_paper(A_N, 5.0, 2.0, k=0.5) == pytest.approx((2 * A_N * 5.0, 2 * A_N * 2.0))
    with pytest.raises(ValueError, match=r"k must be in \[0, 1\), got 1\.0"):
        gains_from_paper(A_N, 5.0, 2.0, k=1.0)


# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("Lam", "l1"), [(3.0, 5.0), (6.0, 2.0)])
def test_loop_margins_ideal_loop_poles(Lam: float, l1: float) -> None:
    """Oracle: with B = 0, grav = 0, no filter and no motor lag, feedback(L, 1) has the poles of
    (s+Λ)²(s+λ1), so the max real pole is −min(Λ, λ1) (closed_loop_polynomial)."""
    out = loop_margins(A_N, 0.0, 0.0, 0.0, Lam, l1)
    assert out["max_real_closed_loop_pole"] == pytest.approx(-min(Lam, l1), rel=1e-4)
    assert out["phase_margin_deg"] > 0.0


def test_loop_margins_near_ideal_loop() -> None:
    """Oracle: as above, with huge wf and tiny T_motor the slow poles approach those of
    (s+Λ)²(s+λ1) (regular perturbation); the crossover matches the ideal loop's."""
    Lam, l1 = 3.0, 5.0
    ideal = loop_margins(A_N, 0.0, 0.0, 0.0, Lam, l1)
    near = loop_margins(A_N, 0.0, 0.0, 1e-6, Lam, l1, wf=1e5, zf=0.7)
    assert near["max_real_closed_loop_pole"] == pytest.approx(-min(Lam, l1), rel=2e-3)
    assert near["crossover_rad_s"] == pytest.approx(ideal["crossover_rad_s"], rel=1e-3)
    assert near["phase_margin_deg"] == pytest.approx(ideal["phase_margin_deg"], abs=0.1)


def test_loop_margins_destabilising_gravity() -> None:
    """Oracle: a root-locus argument — the CE 150 motor lag T1 = 0.3 s with a strongly negative
    stiffness (ψ above the horizontal) must be less stable than the same loop with zero stiffness."""
    kw = {"a": A_N, "B": 0.00184, "T_motor": 0.3, "Lambda": 1.0, "lambda1": 1.0, "wf": 50.0, "zf": 0.7}
    level = loop_margins(grav_stiffness=0.0, **kw)
    above = loop_margins(grav_stiffness=-0.0383 * np.sin(np.deg2rad(30.0)), **kw)
    assert above["max_real_closed_loop_pole"] > level["max_real_closed_loop_pole"]
