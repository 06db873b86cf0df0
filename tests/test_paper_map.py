"""Tests of the paper-gains map (``ricsmc.analysis``): describing functions, small-signal maps, classification.

Each test names its oracle in its docstring. Runs are short (16 s simulated, about 0.2 s each).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from ricsmc.analysis.harmonic import balance_ratio, twin_cycles
from ricsmc.analysis.paper_map import (
    TRACK_DEG,
    axis_loop,
    classify,
    lag_phase_deg,
    map_scenario,
    map_section,
    margins,
    measure_oscillation,
    phase_budget,
    relay_prediction,
    small_signal_map,
    threshold_T,
)
from ricsmc.analysis.relay import law50_relay_loop, relay_cycles, sigma_to_error
from ricsmc.cli import app
from ricsmc.sim.simulator import simulate
from ricsmc.synthesis.design import loop_margins

# ------------------------------------------------------------------------------------------------
# describing function against closed forms
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("k", "T", "h"), [(2.0, 0.2, 1.0), (0.5, 0.05, 3.0)])
def test_ideal_relay_around_integrator_and_double_lag(k: float, T: float, h: float) -> None:
    """Oracle: analytic. For G = k/(s(Ts+1)²), ∠G = −90° − 2 atan(ωT) = −180° gives ω0 = 1/T; there
    |G| = k/(ω0 (1 + ω0²T²)) = kT/2, so A = 4h|G|/π = 2hkT/π. The cycle is stable (Loeb)."""
    den = np.polymul([1.0, 0.0], np.polymul([T, 1.0], [T, 1.0]))
    (c,) = relay_cycles([k], den, h)
    assert c.omega == pytest.approx(1.0 / T, rel=1e-9)
    assert c.amplitude == pytest.approx(2.0 * h * k * T / math.pi, rel=1e-9)
    assert c.stable and c.duty == pytest.approx(0.5)
    # third harmonic of sigma: |G(3jω0)|/(3|G(jω0)|) = (2/(3·3·10)) = 1/45 (filtering hypothesis holds)
    assert c.harmonic_ratio == pytest.approx(2.0 / (9.0 * 10.0), rel=1e-9)


def test_ideal_relay_around_integrator_with_delay() -> None:
    """Oracle: analytic. For G = k e^{−sτ}/s, ∠G = −90° − ωτ = −180° (mod 360°) gives ωn = (4n + 1)π/(2τ)
    and A = 4h|G(jωn)|/π = 4hk/(π ωn); the first, ω0 = π/(2τ), has A = 8hkτ/π²."""
    k, tau, h = 3.0, 0.05, 0.5
    cycles = relay_cycles([k], [1.0, 0.0], h, delay=tau)
    assert [c.omega for c in cycles[:2]] == pytest.approx([math.pi / (2 * tau), 5 * math.pi / (2 * tau)], rel=1e-9)
    assert cycles[0].amplitude == pytest.approx(8.0 * h * k * tau / math.pi**2, rel=1e-9)


def test_biased_relay_duty_and_amplitude() -> None:
    """Oracle: analytic. With an integrator in G the DC balance is h̄ = τ0, i.e. h(2d − 1) = τ0, so
    d = (1 + τ0/h)/2; the fundamental shrinks to A0 sin(πd) and the bias is σ̄ = A cos(πd)."""
    k, T, h, tau0 = 2.0, 0.2, 1.0, 0.3
    den = np.polymul([1.0, 0.0], np.polymul([T, 1.0], [T, 1.0]))
    (c,) = relay_cycles([k], den, h, tau0=tau0)
    d = (1.0 + tau0 / h) / 2.0
    a0 = 2.0 * h * k * T / math.pi
    assert c.duty == pytest.approx(d, abs=1e-9)
    assert c.amplitude == pytest.approx(a0 * math.sin(math.pi * d), rel=1e-9)
    assert c.bias == pytest.approx(c.amplitude * math.cos(math.pi * d), rel=1e-9)


def test_law50_relay_loop_dc_gain_and_characteristic_polynomial() -> None:
    """Oracle: analytic and cross-implementation. G = σ/τ_v of (50) has G(0) = 1/η1 = 1/(a λ1) (a constant
    switching torque is balanced by −η1 σ); its denominator is the linear closed loop's characteristic
    polynomial, whose largest real root is loop_margins' max_real_closed_loop_pole."""
    lp = axis_loop("azimuth", T_motor=0.25)
    num, den = law50_relay_loop(lp.a, lp.B, lp.grav_stiffness, lp.T_motor, lp.Lambda, lp.lambda1, lp.wf, lp.zf)
    assert num[-1] / den[-1] == pytest.approx(1.0 / (lp.a * lp.lambda1), rel=1e-12)
    ref = margins(lp)["max_real_closed_loop_pole"]
    assert float(np.max(np.roots(den).real)) == pytest.approx(ref, rel=1e-6)


# ------------------------------------------------------------------------------------------------
# small-signal map
# ------------------------------------------------------------------------------------------------


def test_map_phase_margin_is_loop_margins_and_the_lag_phase() -> None:
    """Oracle: cross-implementation and analytic. The map's PM at a grid point equals loop_margins called
    directly; and PM = 180° + ∠(C F P)(jωc) − 2 atan(ωc T), with ∠(C F P) evaluated by numpy on the lag-free
    loop and |C F P(jωc)| / (1 + ωc²T²) = 1 at the map's crossover."""
    base = axis_loop("elevation")
    m = small_signal_map(base, "Lambda", [0.05, 0.3], [2.0, 3.5])
    lp = base.with_(T_motor=0.3, Lambda=3.5)
    direct = loop_margins(lp.a, lp.B, lp.grav_stiffness, 0.3, 3.5, lp.lambda1, wf=lp.wf, zf=lp.zf)
    assert m.pm[1, 1] == pytest.approx(direct["phase_margin_deg"], abs=1e-9)
    wc = m.wc[1, 1]
    s = 1j * wc
    F = lp.wf**2 / (s * s + 2 * lp.zf * lp.wf * s + lp.wf**2)
    kd, kp, ki = 2 * 3.5 + lp.lambda1, 3.5**2 + 2 * 3.5 * lp.lambda1, lp.lambda1 * 3.5**2
    cfp = lp.a * (kd * s * F + kp + ki / s) / (lp.a * s * s + lp.B * s + lp.grav_stiffness)
    assert abs(cfp) / (1.0 + (wc * 0.3) ** 2) == pytest.approx(1.0, rel=1e-6)
    pm = 180.0 + math.degrees(np.angle(cfp)) + lag_phase_deg(0.3, wc)
    assert m.pm[1, 1] == pytest.approx(pm, abs=1e-4)


def test_phase_budget_at_the_horizontal_s1() -> None:
    """Oracle: analytic phase of 1/(0.3 jω + 1)² at the computed crossover, and the numbers docs/retuning.md
    quotes (PM −37° at 3.77 rad/s, where the lag costs 97°; the lag-free loop crosses at 8.0 rad/s, where
    the lag would cost 135°)."""
    b = phase_budget(axis_loop("elevation", psi_deg=0.0))
    assert b["lag_phase"] == pytest.approx(-2.0 * math.degrees(math.atan(0.3 * b["crossover"])), abs=1e-12)
    assert b["crossover"] == pytest.approx(3.77, abs=0.01)
    assert b["lag_phase"] == pytest.approx(-97.0, abs=0.5)
    assert b["phase_margin"] == pytest.approx(-36.9, abs=0.1)
    assert b["crossover_no_lag"] == pytest.approx(8.03, abs=0.01)
    assert b["lag_phase_at_no_lag_crossover"] == pytest.approx(-134.9, abs=0.1)


def test_elevation_relay_cannot_switch_below_the_trim_torque() -> None:
    """Oracle: analytic. On the elevation the trim τ0 = τ_g cos ψ (0.036 N·m at 20°) exceeds the paper's
    η2 = a_n λ2 (0.0175 N·m): no switching cycle exists and σ sits at σ̄ = (η2 − τ0)/η1; measured on the
    fast-motor run, mean σ after the transient within 2 % of it. Above λ2 = τ0/a_n a cycle exists."""
    lp = axis_loop("elevation", T_motor=0.03)
    r = relay_prediction(lp)
    assert r.stuck and math.isnan(r.omega)
    assert relay_prediction(lp.with_(lambda2=1.2 * lp.tau0 / lp.a)).omega > 0.0
    res = simulate(map_scenario("elevation", 0.03), "ric-ismc")
    k = res.t >= 8.0
    assert float(np.mean(res.sigma[k, 0])) == pytest.approx((lp.eta2 - lp.tau0) / lp.eta1, rel=0.02)


# ------------------------------------------------------------------------------------------------
# harmonic balance of the twin
# ------------------------------------------------------------------------------------------------


def test_harmonic_balance_reduces_to_the_ideal_relay() -> None:
    """Oracle: cross-implementation. With unit linear rotor curve, wide input limits, no friction and no load,
    the twin's harmonic balance is the ideal relay's: the same ω0 and σ amplitude (within the θ-grid error)."""
    lp = axis_loop("azimuth", T_motor=0.05).with_(
        prop_a=0.0, prop_b=1.0, u_min=-1e3, u_max=1e3, coulomb=0.0, tau0=0.0, lambda2=2.0
    )
    num, den = law50_relay_loop(lp.a, lp.B, lp.grav_stiffness, lp.T_motor, lp.Lambda, lp.lambda1, lp.wf, lp.zf)
    (ideal,) = relay_cycles(num, den, lp.eta2)
    (twin,) = twin_cycles(lp)
    assert twin.stable
    assert twin.omega == pytest.approx(ideal.omega, rel=5e-3)
    assert twin.sigma_amplitude == pytest.approx(ideal.amplitude, rel=1e-2)


def test_harmonic_balance_small_amplitude_is_the_linear_loop() -> None:
    """Oracle: cross-implementation with loop_margins. With the relay unable to switch (elevation, paper's
    gains) and no friction, R(ω, E → 0) = −L(jω): at the crossover |R| = 1 and arg R = PM."""
    lp = axis_loop("elevation", T_motor=0.2).with_(coulomb=0.0)
    m = margins(lp)
    r, _ = balance_ratio(lp, m["crossover_rad_s"], 1e-6)
    assert abs(r) == pytest.approx(1.0, rel=1e-4)
    assert math.degrees(np.angle(r)) == pytest.approx(m["phase_margin_deg"], abs=0.05)


def _az_run(T2: float, lambda2: float, **plant: float):
    return simulate(map_scenario("azimuth", T2, lambda2=lambda2, plant=plant), "ric-ismc")


def test_ideal_relay_frequency_matches_the_twin_where_its_hypotheses_hold() -> None:
    """Oracle: describing function vs simulation where the filtering hypothesis holds (third harmonic of σ
    < 1 %) and nothing else is nonlinear: azimuth, T2 = 0.025 s, λ2 = 2, a linear tail rotor, input limits out
    of reach, no friction, no coupling. Tolerance: 1 % on ω, 5 % on the σ amplitude."""
    plant = {"a2": 0.0, "b2": 0.04, "u2_min": -1.0, "u2_max": 1.0, "C_phi": 0.0, "K": 0.0, "k_G": 0.0, "m_l": 0.0}
    res = _az_run(0.025, 2.0, **plant)
    k = res.t >= 8.0
    w, _, fund = measure_oscillation(res.t[k], res.sigma[k, 1])
    lp = axis_loop("azimuth", res.scenario.plant, res.scenario.controller_config("ric-ismc"))
    num, den = law50_relay_loop(lp.a, lp.B, 0.0, lp.T_motor, lp.Lambda, lp.lambda1, lp.wf, lp.zf)
    (c,) = relay_cycles(num, den, lp.eta2)
    assert c.harmonic_ratio < 0.01
    assert w == pytest.approx(c.omega, rel=0.01)
    assert fund == pytest.approx(c.amplitude, rel=0.05)


def test_twin_harmonic_balance_matches_the_twin_the_ideal_relay_does_not() -> None:
    """Oracle: describing function vs simulation on the S1 twin (azimuth, T2 = 0.025 s, paper's λ2 = 4):
    the total command saturates the tail, so the ideal relay over-predicts ω by > 10 % and the angle amplitude
    by > 50 % (measured disagreement); the twin's harmonic balance (saturation, rotor curve, friction) is
    within 10 % on ω and 25 % on the angle fundamental."""
    res = _az_run(0.025, 4.0)
    k = res.t >= 8.0
    w, _, fund = measure_oscillation(res.t[k], res.error()[k, 1])
    lp = axis_loop("azimuth", res.scenario.plant, res.scenario.controller_config("ric-ismc"))
    ideal = relay_prediction(lp)
    assert ideal.omega > 1.10 * w and ideal.error_amplitude > 1.5 * fund
    (twin,) = [c for c in twin_cycles(lp) if c.stable]
    assert twin.omega == pytest.approx(w, rel=0.10)
    assert twin.error_amplitude == pytest.approx(fund, rel=0.25)
    assert sigma_to_error(lp.Lambda, lp.wf, lp.zf, twin.omega) * twin.sigma_amplitude == pytest.approx(
        twin.error_amplitude, rel=1e-12
    )


# ------------------------------------------------------------------------------------------------
# measurement and classification
# ------------------------------------------------------------------------------------------------


def test_measure_oscillation_on_a_known_signal() -> None:
    """Oracle: analytic. x = 0.3 + 2 sin(5t) + chatter of ±0.05 at 500 Hz: ω = 5 rad/s, fundamental 2, half
    peak-to-peak 2.05; a third harmonic 0.5 sin(15t) leaves ω and the fundamental unchanged (whole periods);
    a constant gives no frequency."""
    t = np.arange(0.0, 10.0, 1e-3)
    chatter = 0.05 * np.sign(np.sin(2 * np.pi * 500 * t + 0.1))
    w, half, fund = measure_oscillation(t, 0.3 + 2.0 * np.sin(5.0 * t) + chatter)
    assert w == pytest.approx(5.0, rel=2e-3)
    assert fund == pytest.approx(2.0, rel=5e-3)
    assert half == pytest.approx(2.05, abs=2e-3)
    w3, _, fund3 = measure_oscillation(t, 0.3 + 2.0 * np.sin(5.0 * t) + 0.5 * np.sin(15.0 * t) + chatter)
    assert w3 == pytest.approx(5.0, rel=2e-3) and fund3 == pytest.approx(2.0, rel=5e-3)
    assert math.isnan(measure_oscillation(t, np.full_like(t, 1.0))[0])


def test_s1_point_stops_and_cycles() -> None:
    """Oracle: measured facts with their thresholds. S1 main motor (T1 = 0.3 s, tail at 0.025 s): the
    elevation touches a stop (class "stops"). S1 tail motor (T2 = 0.25 s, main at 0.03 s): the azimuth stays off
    its stops and limit-cycles with a residual above 10° at about 2 rad/s (well outside the 1° band)."""
    el = classify(simulate(map_scenario("elevation", 0.3), "ric-ismc"), "elevation")
    assert el["class"] == "stops"
    az = classify(simulate(map_scenario("azimuth", 0.25), "ric-ismc"), "azimuth")
    assert az["class"] == "limit cycle"
    assert az["amplitude_deg"] > 10.0 and 1.0 < az["omega"] < 4.0


def test_fast_motor_points_track() -> None:
    """Oracle: measured facts with their thresholds. Main motor ten times faster than S1 (T1 = 0.03 s): the
    elevation tracks (every segment's ss_error and the residual within TRACK_DEG = 1°, no stop). Tail motor
    T2 = 0.02 s (12.5× faster): the azimuth's relay cycle is inside the 1° band, so it tracks too."""
    el = classify(simulate(map_scenario("elevation", 0.03), "ric-ismc"), "elevation")
    assert el["class"] == "tracks" and el["ss_error_deg"] <= TRACK_DEG and el["stop_time"] == 0.0
    az = classify(simulate(map_scenario("azimuth", 0.02), "ric-ismc"), "azimuth")
    assert az["class"] == "tracks" and az["amplitude_deg"] <= TRACK_DEG


def test_ten_times_faster_tail_is_inside_the_mean_but_not_the_band() -> None:
    """Oracle: measured fact with both thresholds. T2 = 0.025 s (S1/10): every segment's ss_error (a mean of
    |e|) is below 1°, but the relay cycle's residual (half peak-to-peak of e) is above 1°, so the band
    criterion classifies a limit cycle, at 10-15 rad/s."""
    az = classify(simulate(map_scenario("azimuth", 0.025), "ric-ismc"), "azimuth")
    assert az["ss_error_deg"] <= TRACK_DEG < az["amplitude_deg"]
    assert az["class"] == "limit cycle" and 10.0 < az["omega"] < 15.0


# ------------------------------------------------------------------------------------------------
# command line and report hook
# ------------------------------------------------------------------------------------------------


def test_map_command_quick_and_report_hook(tmp_path) -> None:
    """Oracle: documented contract. ``ricsmc map --quick`` writes the figures, CSVs, summary and JSON; the
    paragraph names the answer; map_section reads them back (no re-run: the JSON is not rewritten)."""
    res = CliRunner().invoke(app, ["map", "--quick", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    for name in ("paper_map.png", "paper_map_cycles.png", "paper_map_grid.csv", "paper_map_runs.csv",
                 "paper_map_diagonal.csv", "paper_map.md", "paper_map.json"):  # fmt: skip
        assert (tmp_path / name).stat().st_size > 0, name
    stamp = (tmp_path / "paper_map.json").stat().st_mtime_ns
    sec = map_section(tmp_path)
    assert (tmp_path / "paper_map.json").stat().st_mtime_ns == stamp
    assert sec["figures"] == ["paper_map.png", "paper_map_cycles.png"]
    assert "PM ≥ 30° needs T1 ≤" in sec["paragraph"] and "T2 ≤" in sec["paragraph"]
    data = json.loads((tmp_path / "paper_map.json").read_text(encoding="utf-8"))
    assert data["answer"]["elevation"]["T_pm30_min"] == pytest.approx(0.0347, abs=5e-4)


def test_elevation_tracks_past_pm_zero_only_through_the_estimated_friction() -> None:
    """Oracle: measured facts with the linear boundary. At T1 = 0.12 s the elevation's PM at 20° is negative
    (threshold_T: PM = 0 at 0.110 s), yet the run tracks: the smoothed Coulomb friction (C_ψ = 1e-3 N·m, an
    estimate) acts as a damping C_ψ/v_c = 0.2 N·m·s/rad at small rates. Without it the same run limit-cycles."""
    lp = axis_loop("elevation")
    t0 = threshold_T(lp, 0.0)
    assert margins(lp.with_(T_motor=t0))["phase_margin_deg"] == pytest.approx(0.0, abs=1e-3)
    assert 0.10 < t0 < 0.12
    with_c = classify(simulate(map_scenario("elevation", 0.12), "ric-ismc"), "elevation")
    without = classify(simulate(map_scenario("elevation", 0.12, plant={"C_psi": 0.0}), "ric-ismc"), "elevation")
    assert with_c["class"] == "tracks"
    assert without["class"] == "limit cycle" and without["amplitude_deg"] > 2.0
