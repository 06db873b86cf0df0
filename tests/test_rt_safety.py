"""The safety envelope of the real-time loop (ricsmc.rt.safety), against closed forms.

Oracles: the envelope's definitions in its docstring and in ``[realtime.envelope]``: the angle band
[end + margin, end - margin] of each axis, armed once the axis is inside it; the rate as the difference over
w = round(rate_window_s / Ts) periods divided by w Ts; the input bound as the smaller of the configured one and
the profile's limit; the ramp u1 (1 - i/steps).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ricsmc.rt.safety import Envelope, ramp_value
from ricsmc.scenario import load_scenario


def _env(**env):
    sc = load_scenario("nominal", {"Ts": 0.002, "realtime": {"envelope": env}})
    return Envelope(sc.realtime.envelope, sc), sc


def test_angle_band_is_the_output_range_less_the_margin_and_arms_inside() -> None:
    e, sc = _env(stop_margin_deg=[2.0, 5.0], max_rate_deg_s=[1e5, 1e5])
    (plo, phi), (alo, ahi) = sc.profile.output_limits_deg(sc.plant)
    lo, hi = math.radians(plo + 2.0), math.radians(phi - 2.0)
    mid_phi = math.radians(0.5 * (alo + ahi))
    assert e.check_y(np.array([lo - 1e-3, mid_phi])) == ""  # outside but not armed yet: a rig on its stop
    assert e.check_y(np.array([lo, mid_phi])) == ""  # the band's end is inside
    msg = e.check_y(np.array([lo - 1e-3, mid_phi]))
    assert msg.startswith("measured psi = ") and "outside the envelope" in msg
    e2, _ = _env(stop_margin_deg=[2.0, 5.0], max_rate_deg_s=[1e5, 1e5])
    assert e2.check_y(np.array([hi, mid_phi])) == "" and "outside" in e2.check_y(np.array([hi + 1e-3, mid_phi]))
    e3, _ = _env(stop_margin_deg=[2.0, 5.0], max_rate_deg_s=[1e5, 1e5])
    mid_psi = 0.5 * (lo + hi)
    assert e3.check_y(np.array([mid_psi, math.radians(ahi - 5.0)])) == ""
    assert "measured phi" in e3.check_y(np.array([mid_psi, math.radians(ahi - 5.0) + 1e-3]))


@pytest.mark.parametrize("window", [0.002, 0.01, 0.023])
@pytest.mark.parametrize(("start", "sign"), [(0.0, 1.0), (0.3, -1.0)])
def test_rate_is_the_difference_over_the_window(window: float, start: float, sign: float) -> None:
    ts = 0.002
    w = max(1, round(window / ts))
    limit = 100.0  # deg/s
    e, _ = _env(rate_window_s=window, max_rate_deg_s=[limit, 1e5], stop_margin_deg=[0.0, 0.0])
    assert e.w == w and e.dt == w * ts
    rate = sign * math.radians(0.99 * limit)  # a ramp just below the bound passes for ever

    def q(k: int) -> float:
        return start + rate * k * ts

    for k in range(5 * w):
        assert e.check_y(np.array([q(k), 0.0])) == "", k
    k = 5 * w  # one sample jumps: the difference over the window exceeds the bound by the jump alone
    jump = sign * math.radians(0.02 * limit) * w * ts
    msg = e.check_y(np.array([q(k) + jump, 0.0]))
    expected = (q(k) + jump - q(k - w)) / (w * ts)
    assert msg == (f"measured dpsi/dt = {math.degrees(expected):.1f} deg/s beyond {limit:.1f} deg/s "
                   "(realtime.envelope.max_rate_deg_s)")  # fmt: skip


def test_input_bound_is_the_smaller_of_the_configured_one_and_the_profile_limit() -> None:
    e, sc = _env(max_command_mu=[0.5, 10.0, 10.0])
    limits = [max(abs(lo), abs(hi)) for lo, hi in sc.profile.input_limits(sc.plant)]
    assert list(e.u_max) == [min(0.5, limits[0]), limits[1], limits[2]]
    assert e.check_u(np.array([0.5, limits[1], -limits[2]])) == ""
    assert e.check_u(np.array([0.5000001, 0.0, 0.0])).startswith("input u1 = 0.5 beyond 0.5")
    assert e.check_u(np.array([0.0, np.nan, 0.0])).startswith("input u2 = nan")
    off = Envelope(dataclasses.replace(sc.realtime.envelope, enabled=False), sc)
    assert off.check_u(np.array([9.0, 9.0, 9.0])) == "" and off.check_y(np.array([9.0, 9.0])) == ""


def test_ramp_is_linear_from_the_last_command_to_zero() -> None:
    assert [ramp_value(0.8, i, 4) for i in range(1, 6)] == [0.8 * 0.75, 0.8 * 0.5, 0.8 * 0.25, 0.0, 0.0]
    assert ramp_value(0.8, 1, 0) == 0.0
