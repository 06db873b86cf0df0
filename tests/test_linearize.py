"""Tests of ``ricsmc.linearize``: finite-difference Jacobians of the twin's kernels against hand derivations.

Each test names its oracle in its docstring: the analytic Jacobian of the CE 150's (39)-(49) written out here
entry by entry, transfer functions of the TRMS derived by hand from its equations (docs/trms.md), and the
error contract.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from ricsmc import ConfigError, linearize
from ricsmc.plants import ce150, trms
from ricsmc.plants.ce150 import CE150Params
from ricsmc.plants.trms import TRMSParams
from ricsmc.scenario import load_scenario

FREQS = (0.05, 0.3, 1.0, 2.17, 5.0, 30.0)  # rad/s, around the TRMS pitch resonance at sqrt(Mg / I1)


def _ce150_jacobian(p: CE150Params, psi_table: float, u3: float, coulomb: bool) -> tuple[np.ndarray, np.ndarray]:
    """A, B of (39)-(49) at the rest trim, by hand (constant a_phi, paper centrifugal term: zero at phi' = 0)."""
    c = ce150
    psi = psi_table + math.pi / 2  # from the vertical
    _, u0 = c.trim(p, psi_table, 0.0, u3)
    w1, w2 = u0[0], u0[1]  # motors at their static gain 1
    s, co = math.sin(psi), math.cos(psi)
    r = p.Tz / p.Tp
    A = np.zeros((c.NX, c.NX))
    B = np.zeros((c.NX, 2))
    A[c.PSI, c.DPSI] = 1.0
    A[c.DPSI, c.PSI] = (-p.tau_g * co + p.K_b * u3 * co) / p.a_psi  # gravity (42) and ballast
    A[c.DPSI, c.DPSI] = -(p.B_psi + (p.C_psi / p.v_coulomb if coulomb else 0.0)) / p.a_psi  # (41)
    A[c.DPSI, c.DPHI] = -p.k_G * w1 * co / p.a_psi  # gyroscopic (43)
    A[c.DPSI, c.W1] = (2.0 * p.a1 * w1 + p.b1) / p.a_psi  # (48)
    A[c.DPSI, c.XB] = p.K_b * s / p.a_psi
    A[c.PHI, c.DPHI] = 1.0
    A[c.DPHI, c.DPHI] = -(p.B_phi + (p.C_phi / p.v_coulomb if coulomb else 0.0)) / p.a_phi  # (45)
    A[c.DPHI, c.W2] = (2.0 * p.a2 * abs(w2) + p.b2) / p.a_phi
    A[c.DPHI, c.ZR] = -p.K * (1.0 - r) / p.a_phi  # (49), lag part
    B[c.DPHI, 0] = -p.K * r / p.a_phi  # (49), the zero's feed-through Tz/Tp
    for a, b, T, k in ((c.W1A, c.W1, p.T1, 0), (c.W2A, c.W2, p.T2, 1)):  # (47), two lags
        A[a, a], A[b, a], A[b, b] = -1.0 / T, 1.0 / T, -1.0 / T
        B[a, k] = 1.0 / T
    A[c.ZR, c.ZR], B[c.ZR, 0] = -1.0 / p.Tp, 1.0 / p.Tp
    A[c.XB, c.XB] = -1.0 / p.T_b
    return A, B


@pytest.mark.parametrize(("psi_deg", "u3", "coulomb"), [(0.0, 0.0, False), (20.0, -0.5, False), (-30.0, 0.0, True)])
def test_ce150_jacobian_matches_the_analytic_one(psi_deg, u3, coulomb):
    """Oracle: the analytic Jacobian of (39)-(49) at the rest trim, by hand (``_ce150_jacobian``): e.g.
    d psi''/d psi = -tau_g cos psi / a_psi, motor rows -1/T1, d psi''/d w1 = (2 a1 w1 + b1)/a_psi, the reaction
    rows K Tz/Tp and K (1 - Tz/Tp), the gyroscopic d psi''/d phi' = -k_G w1 cos psi / a_psi (zero at the
    horizontal, so also off it). C picks the Table I angles. Agreement to 1e-8 relative to the largest entry."""
    p = CE150Params()
    sys = linearize(p, (math.radians(psi_deg), 0.0, u3), coulomb=coulomb)
    A, B = _ce150_jacobian(p, math.radians(psi_deg), u3, coulomb)
    scale = np.abs(A).max()
    np.testing.assert_allclose(sys.A, A, rtol=0.0, atol=1e-8 * scale)
    np.testing.assert_allclose(sys.B, B, rtol=0.0, atol=1e-8 * scale)
    C = np.zeros((2, ce150.NX))
    C[0, ce150.PSI] = C[1, ce150.PHI] = 1.0
    np.testing.assert_array_equal(sys.C, C)
    np.testing.assert_array_equal(sys.D, np.zeros((2, 2)))
    assert sys.linearization.y0[0] == pytest.approx(math.radians(psi_deg), abs=1e-15)


def test_error_estimate_is_small_and_bounds_the_actual_error():
    """Oracle: the analytic Jacobian again. The Richardson estimate |D_h - D_{h/2}| is below 1e-6 (absolute, the
    entries reach 40 1/s^2) and, entry by entry, bounds the actual error of the returned Jacobian (within a
    rounding allowance of 1e-10 x the largest entry)."""
    p = CE150Params()
    sys = linearize(p, (math.radians(20.0), 0.0, -0.5), coulomb=True)
    A, B = _ce150_jacobian(p, math.radians(20.0), -0.5, True)
    info = sys.linearization
    assert info.max_error < 1e-6
    slack = 1e-10 * np.abs(A).max()
    assert np.all(np.abs(sys.A - A) <= info.error_A + slack)
    assert np.all(np.abs(sys.B - B) <= info.error_B + slack)
    assert "Richardson" in info.method and info.coulomb


def _trms_hand_tfs(p: TRMSParams) -> dict[tuple[int, int], ct.TransferFunction]:
    """psi/u1, phi/u2, phi/u1 at psi = 0 derived from the equations (Coulomb terms dropped; tau1 = 0 there so
    dM1/dtau1 = b1 and the gyroscopic term vanishes): (output, input) -> G(s)."""
    s = ct.tf("s")
    motor1 = p.k1 / (p.T11 * s + p.T10)
    motor2 = p.k2 / (p.T21 * s + p.T20)
    pitch = 1 / (p.I1 * s**2 + p.B1_psi * s + p.Mg)
    yaw = 1 / (p.I2 * s**2 + p.B1_phi * s)
    reaction = p.kc * (p.T0 * s + 1) / (p.Tp * s + 1)
    return {(0, 0): p.b1 * motor1 * pitch, (1, 1): p.b2 * motor2 * yaw, (1, 0): -reaction * motor1 * yaw}


def test_trms_transfer_functions_at_the_hanging_position():
    """Oracle: transfer functions derived by hand at psi = 0: psi/u1 = b1 k1 / ((T11 s + T10)(I1 s^2 + B1_psi s
    + Mg)), phi/u2 = b2 k2 / ((T21 s + T20)(I2 s^2 + B1_phi s)), phi/u1 = -kc (T0 s + 1) k1 / ((Tp s + 1)
    (T11 s + T10)(I2 s^2 + B1_phi s)) (the main rotor's reaction), psi/u2 = 0. Compared with control.ss2tf of
    the linearisation at six frequencies, relative 1e-7: the rotor curves a w|w| + b w have a kink in their
    second derivative at w = 0, where the differences converge at first order (error a h / 3 ~ 5e-8 b)."""
    p = TRMSParams()
    sys = linearize(p, (0.0, 0.0))
    for (i, j), G in _trms_hand_tfs(p).items():
        lin = ct.ss2tf(sys[i, j])
        for w in FREQS:
            assert complex(lin(1j * w)) == pytest.approx(complex(G(1j * w)), rel=1e-7), (i, j, w)
    for w in FREQS:  # the tail does not move the pitch (at rest the gyroscopic term has no linear part)
        assert abs(complex(ct.ss2tf(sys[0, 1])(1j * w))) < 1e-12 * abs(complex(ct.ss2tf(sys[0, 0])(1j * w)))
    assert sys.linearization.max_error < 1e-6


def test_trms_jacobian_entries_off_the_hanging_position():
    """Oracle: partial derivatives by hand at psi = 0.2 rad, where M1 = Mg sin psi: d psi''/d psi = -Mg cos psi
    / I1, d psi''/d phi' = -Kgy M1 cos psi / I1 (gyroscopic, on the rotor moment), d psi''/d tau1 = (2 a1 |tau1|
    + b1) / I1, d phi''/d tau1 = -kc (T0/Tp) / I2 and d phi''/d z = -kc (1 - T0/Tp) / I2 (the reaction's zero and
    pole), the motor rows -T10/T11 and k1/T11."""
    p = TRMSParams()
    psi = 0.2
    sys = linearize(p, (psi, 0.1))
    tau1 = sys.linearization.x0[trms.TAU1]
    m1 = p.Mg * math.sin(psi)
    assert p.M1(tau1) == pytest.approx(m1, rel=1e-12)
    A, B = sys.A, sys.B
    t = trms
    assert A[t.DPSI, t.PSI] == pytest.approx(-p.Mg * math.cos(psi) / p.I1, rel=1e-8)
    assert A[t.DPSI, t.DPHI] == pytest.approx(-p.Kgy * m1 * math.cos(psi) / p.I1, rel=1e-8)
    assert A[t.DPSI, t.TAU1] == pytest.approx((2 * p.a1 * abs(tau1) + p.b1) / p.I1, rel=1e-8)
    assert A[t.DPHI, t.TAU1] == pytest.approx(-p.kc * p.T0 / p.Tp / p.I2, rel=1e-8)
    assert A[t.DPHI, t.ZR] == pytest.approx(-p.kc * (1 - p.T0 / p.Tp) / p.I2, rel=1e-8)
    assert A[t.TAU1, t.TAU1] == pytest.approx(-p.T10 / p.T11, rel=1e-8)
    assert B[t.TAU1, 0] == pytest.approx(p.k1 / p.T11, rel=1e-8)


def test_named_signals_disturbance_inputs_and_scenario_plant():
    """Oracle: the documented interface. States carry the profile's state names, inputs u1, u2 (plus d_psi,
    d_phi: columns e_dpsi / a_psi and e_dphi / a_phi, closed form of (39), (44)), outputs psi, phi; a Scenario
    linearises its nominal plant (the same matrices as the record itself)."""
    sys = linearize(CE150Params(), {"psi": 0.1, "phi": 0.0}, disturbance_inputs=True)
    assert sys.state_labels == list(ce150.STATE_NAMES)
    assert sys.input_labels == ["u1", "u2", "d_psi", "d_phi"] and sys.output_labels == ["psi", "phi"]
    d = np.zeros((ce150.NX, 2))
    d[ce150.DPSI, 0], d[ce150.DPHI, 1] = 1 / CE150Params().a_psi, 1 / CE150Params().a_phi
    np.testing.assert_allclose(sys.B[:, 2:], d, rtol=1e-9, atol=1e-12)
    sc = load_scenario("trms-hover")
    np.testing.assert_array_equal(linearize(sc, (0.1, 0.0)).A, linearize(TRMSParams(), (0.1, 0.0)).A)
    assert linearize(sc, (0.0, 0.0)).state_labels == list(trms.STATE_NAMES)


@pytest.mark.parametrize(
    ("plant", "op", "match"),
    [
        (CE150Params(), (math.radians(50.0), 0.0), r"operating_point\.psi must be in \[-0\.785398, 0\.785398\] rad "
                                                   r"\(\[-45, 45\] deg, the output range of profile ce150\), got"),
        (TRMSParams(), (0.0, 3.0), r"operating_point\.phi must be in \[-2\.61799, 2\.61799\] rad \(\[-150, 150\] deg"),
        (TRMSParams(), (math.radians(40.0), 0.0), r"operating_point\.psi = 40 deg cannot be trimmed: needs u2 = "
                                                  r"-?\d\.\d+ V, outside \[-2\.5, 2\.5\]"),
        (CE150Params(tau_g=0.06), (0.0, 0.0), r"operating_point\.psi = 0 deg cannot be trimmed: needs u1 = "
                                              r"\d\.\d+ MU, outside \[0, 0\.6\]"),
        (CE150Params(u1_max=CE150Params().hover_u1()), (0.0, 0.0),
         r"puts u1 = [\d.]+ at or beyond its limits \[0, 0\.56"),
        (TRMSParams(), (0.0, 0.0, -0.5), r"operating_point\.u3 must be 0 for profile trms-33-220"),
        (CE150Params(), (0.0, 0.0, 0.5), r"operating_point\.u3 must be in \[-1, 0\]"),
        (CE150Params(), "horizontal", r"operating_point must be \(psi, phi\[, u3\]\)"),
        (CE150Params(), {"psi": 0.0, "theta": 1.0}, r"unknown key 'theta' in operating_point"),
        (CE150Params(), (float("nan"), 0.0), r"operating_point\.psi must be a finite number"),
        ("ce150", (0.0, 0.0), r"plant must be a profile parameter record or a Scenario"),
    ],
)  # fmt: skip
def test_bad_input_names_the_field_and_range(plant, op, match):
    """Oracle: the error contract (STYLE.md "Errors are API"): ConfigError naming the field and its range."""
    with pytest.raises(ConfigError, match=match):
        linearize(plant, op)


def test_a_trim_that_is_no_equilibrium_is_refused(monkeypatch):
    """Oracle: the documented contract f(x0, u0) = 0: a profile whose trim disagrees with its kernel (here the
    TRMS trim shifted by 0.01 rad of pitch, which gravity then accelerates) raises instead of linearising
    about a point that is not an equilibrium."""
    import dataclasses
    import importlib

    from ricsmc.plants import get_profile

    lin = importlib.import_module("ricsmc.linearize")  # the module (the package attribute is the function)

    prof = get_profile("trms-33-220")

    def shifted(p, psi, phi=0.0, u3=0.0, path="initial.psi_deg"):
        x0, u0 = trms.trim(p, psi, phi, u3, path)
        x0[trms.PSI] += 0.01
        return x0, u0

    monkeypatch.setattr(lin, "get_profile", lambda name: dataclasses.replace(prof, trim=shifted))
    with pytest.raises(RuntimeError, match=r"profile trms-33-220: its trim at psi = 0\.1 rad is not an equilibrium"):
        lin.linearize(TRMSParams(), (0.1, 0.0))


def test_a_trim_whose_tail_input_lies_beyond_its_limit_is_refused_naming_it():
    """Oracle: Table I's u2 range [-0.3, 0.3] MU. With the reaction gain K = 0.05 N*m/MU the tail must give
    K u1 at the horizontal, which needs u2 = 0.58 MU: beyond the limit, where the kernel's clipping has no
    derivative. The CE 150 trim checks only u1, so this guard is what refuses it (a mutant that refused only
    u2 exactly on the limit survived the suite, issue 16)."""
    with pytest.raises(ConfigError, match=r"puts u2 = 0\.57\d+ at or beyond its limits \[-0\.3, 0\.3\]"):
        linearize(CE150Params(K=0.05), (0.0, 0.0))
