"""Metrics against closed forms (oracle: analytic integrals and the second-order step response)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ricsmc.metrics import METRIC_COLUMNS, axis_metrics, compute_metrics

TS = 1e-4


def _exp_case(a: float = 1.5, T: float = 4.0) -> tuple[np.ndarray, np.ndarray, float, float]:
    t = np.arange(int(round(T / TS))) * TS
    return t, np.exp(-a * t), a, T


def test_integrals_of_exponential_error_match_closed_forms() -> None:
    t, e, a, T = _exp_case()
    m = axis_metrics(t, e, np.zeros_like(t), -1.0, 1.0)
    tol = 2 * a * TS  # rectangle rule: relative error ~ a Ts / 2
    assert m["iae"] == pytest.approx((1 - math.exp(-a * T)) / a, rel=tol)
    assert m["ise"] == pytest.approx((1 - math.exp(-2 * a * T)) / (2 * a), rel=2 * tol)
    assert m["itae"] == pytest.approx((1 - math.exp(-a * T) * (1 + a * T)) / a**2, rel=tol)
    assert m["max_abs_error"] == pytest.approx(1.0)
    assert m["rms_error"] == pytest.approx(math.sqrt((1 - math.exp(-2 * a * T)) / (2 * a) / T), rel=2 * tol)


def test_sign_of_error_does_not_matter() -> None:
    t, e, _, _ = _exp_case()
    m1 = axis_metrics(t, e, np.zeros_like(t), -1.0, 1.0)
    m2 = axis_metrics(t, -e, np.zeros_like(t), -1.0, 1.0)
    for k in ("iae", "ise", "itae", "rms_error", "max_abs_error", "ss_error"):
        assert m1[k] == pytest.approx(m2[k])


def test_total_variation_of_a_sinusoid() -> None:
    A, f, T = 0.2, 3.0, 2.0  # integer number of periods
    t = np.arange(int(round(T / TS)) + 1) * TS
    u = A * np.sin(2 * math.pi * f * t)
    m = axis_metrics(t, np.zeros_like(t), u, -1.0, 1.0)
    assert m["control_tv"] * T == pytest.approx(4 * A * f * T, rel=1e-4)
    assert m["control_energy"] == pytest.approx(A**2 * T / 2, rel=1e-3)
    assert m["sat_fraction"] == 0.0


def test_saturation_fraction_counts_samples_at_the_limits() -> None:
    t = np.arange(10) * 0.1
    u = np.array([0.6, 0.6 - 1e-12, 0.3, 0.0, 0.1, 0.2, -0.1, 0.5, 0.59, 0.7])
    m = axis_metrics(t, np.zeros(10), u, 0.0, 0.6)
    assert m["sat_fraction"] == pytest.approx(0.5)  # 0.6, 0.6-1e-12, 0.0, -0.1, 0.7


@pytest.mark.parametrize("zeta", [0.2, 0.45, 0.7])
def test_overshoot_of_a_second_order_step(zeta: float) -> None:
    wn, T, size = 4.0, 12.0, 0.5
    t = np.arange(int(round(T / TS))) * TS
    wd = wn * math.sqrt(1 - zeta**2)
    y = size * (1 - np.exp(-zeta * wn * t) / math.sqrt(1 - zeta**2) * np.sin(wd * t + math.acos(zeta)))
    ref = np.full_like(t, size)
    m = axis_metrics(t, y - ref, np.zeros_like(t), -1, 1, ref=ref, step_times=[0.0], step_levels=[size])
    expected = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)) * 100
    assert m["overshoot"] == pytest.approx(expected, rel=1e-3)
    # settling within the 2 % band: envelope bound 4 / (zeta wn) is an upper bound
    assert 0 < m["settling_time"] <= -math.log(0.02 * math.sqrt(1 - zeta**2)) / (zeta * wn) + TS
    assert m["ss_error"] < 0.02 * size


def test_overshoot_of_a_downward_step_and_unsettled_step() -> None:
    t = np.arange(2000) * 1e-3
    ref = np.where(t >= 1.0, -1.0, 0.0)
    q = np.where(t >= 1.0, -1.2, 0.0)  # overshoots by 20 % and never comes back
    m = axis_metrics(t, q - ref, np.zeros_like(t), -1, 1, ref=ref, step_times=[1.0], step_levels=[-1.0])
    assert m["overshoot"] == pytest.approx(20.0)
    assert m["settling_time"] == math.inf
    assert m["ss_error"] == pytest.approx(0.2)


def test_no_steps_gives_nan_step_metrics() -> None:
    t = np.arange(100) * 0.01
    m = axis_metrics(t, np.full(100, 0.1), np.zeros(100), -1, 1)
    assert math.isnan(m["overshoot"]) and math.isnan(m["settling_time"])
    assert m["ss_error"] == pytest.approx(0.1)


def test_non_finite_tail_is_ignored() -> None:
    t = np.arange(10) * 0.1
    e = np.ones(10)
    e[7:] = np.nan
    m = axis_metrics(t, e, np.zeros(10), -1, 1)
    assert m["iae"] == pytest.approx(0.7)
    assert math.isfinite(m["rms_error"])


def test_compute_metrics_rows_of_a_simulation() -> None:
    from ricsmc import load_scenario, simulate

    r = simulate(load_scenario("nominal", {"duration": 0.3}), controller="ric-ismc")
    rows = compute_metrics(r)
    assert [row["axis"] for row in rows] == ["psi", "phi"]
    for row in rows:
        assert list(row)[: len(METRIC_COLUMNS)] == list(METRIC_COLUMNS)
        assert row["scenario"] == "nominal" and row["controller"] == r.controller
        assert {"settling_time", "control_energy"} <= set(row)
    e = r.error()
    assert rows[0]["max_abs_error"] == pytest.approx(np.abs(e[:, 0]).max())
    assert rows[1]["iae"] == pytest.approx(np.abs(e[:, 1]).sum() * r.Ts)
