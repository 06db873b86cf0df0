"""The real-time loop on the twin backend with a simulated clock.

Oracles: cross-implementation (the loop reproduces ``simulate()`` bit for bit: the same compiled pieces in
the same order on the same inputs), staged faults whose outcome is known (a slow period on the simulated
clock, a law that raises or returns NaN, an envelope set below the trim input, a backend whose safe path
fails) and the stated outputs of the safe stop (a linear ramp of u1 to 0, everything else 0 at once).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ricsmc import ConfigError, load_scenario, simulate
from ricsmc.io.logs import read_log, read_result
from ricsmc.rt import SimClock, run_realtime
from ricsmc.rt.backends import BackendError, BaseBackend, open_spec
from ricsmc.rt.backends.twin import TwinBackend

CTRL = "ric-ismc-retuned"


def _sc(**over):
    base = {"duration": 0.5, "seed": 3, "sensor": {"noise_std_deg": 0.05, "quantize": True},
            "wind": {"enabled": True}, "realtime": {"safe_ramp_s": 0.0}}  # fmt: skip
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(base.get(k), dict):
            base[k] = {**base[k], **v}
        else:
            base[k] = v
    return load_scenario("nominal", base)


def test_twin_on_a_simulated_clock_reproduces_simulate_bit_for_bit(tmp_path):
    sc = _sc()
    ref = simulate(sc, CTRL)
    res = run_realtime(sc, "twin", CTRL, out=tmp_path, clock=SimClock())
    a, b = ref.columns(), res.columns()
    assert res.realtime["stop_kind"] == "completed" and res.t.size == ref.t.size == 500
    for name, col in a.items():
        assert np.array_equal(col, b[name], equal_nan=True), name
    for r1, r2 in zip(ref.metrics, res.metrics, strict=True):
        for key, v in r1.items():
            assert v == r2[key] or (isinstance(v, float) and math.isnan(v) and math.isnan(r2[key])), key
    # the written log is the simulator's format plus the timing columns; read_result rebuilds the result
    cols, meta = read_log(res.path)
    assert set(a) < set(cols) and {"rt_wake_ns", "rt_compute_ns", "rt_io_ns", "rt_overrun", "rt_mode"} <= set(cols)
    again = read_result(res.path)
    assert np.array_equal(again.u, ref.u) and meta["realtime"]["timing"]["overruns"] == 0


def _slow_at(periods, cost_ts, clock, ts):
    """A Python step: the compiled law, but the periods in ``periods`` take ``cost_ts`` sample times."""
    from ricsmc.laws import get_law

    law = get_law("ric-ismc").step
    k = [0]

    def step(P, S, t, y, r, fb, cmd, diag):
        law(P, S, t, y, r, fb, cmd, diag)
        if k[0] in periods:
            clock.advance(cost_ts * ts * 1e9)
        k[0] += 1

    return step


@pytest.mark.parametrize("policy", ["skip", "late", "stop"])
def test_overrun_policies(policy):
    sc = _sc(duration=0.1, realtime={"overrun": policy, "max_overruns": 3})
    clock = SimClock()
    slow = {10} if policy != "stop" else set(range(10, 100))
    res = run_realtime(sc, "twin", CTRL, clock=clock, step=_slow_at(slow, 2.5, clock, sc.Ts))
    tm, info = res.realtime["timing"], res.realtime
    mode = res.timing["rt_mode"]
    if policy == "skip":  # period 10 ends 2.5 Ts late: 11 and 12 are skipped, 13 starts on its deadline
        assert tm["overruns"] == 1 and tm["skipped_periods"] == 2
        assert list(np.flatnonzero(mode == 1)) == [11, 12] and info["stop_kind"] == "completed"
        assert res.timing["rt_wake_ns"][13] == 0.0
    elif policy == "late":  # no period skipped: 11 runs at once, 1.5 Ts late, and the schedule shifts
        assert tm["overruns"] == 1 and tm["skipped_periods"] == 0 and tm["law_periods"] == 100
        assert info["stop_kind"] == "completed" and res.timing["rt_wake_ns"][12] == 0.0
    else:  # every period from 10 on overruns: the third in a row stops the run
        assert info["stop_kind"] == "overrun" and tm["overruns"] == 3 and tm["law_periods"] == 13
        assert "3 consecutive overruns" in info["stop_reason"] and res.status == "diverged"


def _raising(at, what):
    from ricsmc.laws import get_law

    law = get_law("ric-ismc").step
    k = [0]

    def step(P, S, t, y, r, fb, cmd, diag):
        law(P, S, t, y, r, fb, cmd, diag)
        if k[0] == at:
            if what == "raise":
                raise ZeroDivisionError("staged")
            cmd[1] = math.nan
        k[0] += 1

    return step


@pytest.mark.parametrize(
    ("what", "kind", "text"),
    [
        ("raise", "controller", "controller raised ZeroDivisionError"),
        ("nan", "nonfinite", "controller output cmd[1] = nan"),
    ],
)
def test_law_fault_gives_a_safe_stop_and_a_log_with_the_reason(tmp_path, what, kind, text):
    sc = _sc(duration=0.2, realtime={"safe_ramp_s": 0.02})
    be = TwinBackend()
    res = run_realtime(sc, be, CTRL, out=tmp_path, clock=SimClock(), step=_raising(50, what))
    assert res.realtime["stop_kind"] == kind and text in res.realtime["stop_reason"] and "t = 0.0500 s" in \
        res.realtime["stop_reason"]  # fmt: skip
    _cols, meta = read_log(res.path)
    assert meta["status"] == "diverged" and text in meta["message"] and meta["realtime"]["stop_kind"] == kind
    assert np.array_equal(be.u, np.zeros(3))  # the twin's inputs: 0 V
    mode = res.timing["rt_mode"]
    assert (mode[:50] == 0).all() and (mode[50:] == 2).all() and mode.size == 50 + 20


def test_safe_stop_ramps_the_main_rotor_and_cuts_the_rest():
    sc = _sc(duration=0.1, realtime={"safe_ramp_s": 0.05})
    res = run_realtime(sc, "twin", CTRL, clock=SimClock())
    ramp = res.u[res.timing["rt_mode"] == 2]
    u1_last = res.u[99, 0]
    assert ramp.shape == (50, 3)
    assert np.allclose(ramp[:, 0], u1_last * (1.0 - np.arange(1, 51) / 50), rtol=0, atol=1e-15)
    assert (ramp[:, 1:] == 0.0).all() and ramp[-1, 0] == 0.0


def test_envelope_on_the_command_stops_before_the_output_is_written():
    sc = _sc(realtime={"envelope": {"max_command_mu": [0.3, 1.0, 1.0]}})  # the trim u1 is about 0.56 MU
    writes = []

    class Recording(TwinBackend):
        def write(self, k, u):
            writes.append(u.copy())
            super().write(k, u)

    res = run_realtime(sc, Recording(), CTRL, clock=SimClock())
    assert res.realtime["stop_kind"] == "envelope" and "input u1 = 0.5" in res.realtime["stop_reason"]
    assert "realtime.envelope.max_command_mu" in res.realtime["stop_reason"]
    assert not any(w[0] > 0.3 for w in writes)


class _Failing(BaseBackend):
    """A backend whose write fails at period 5 and whose safe() fails; close() still zeroes the outputs."""

    name = "failing"

    def __init__(self):
        self.outputs = np.full(3, 9.0)

    def read(self, k, y):
        y[:] = 0.0

    def write(self, k, u):
        if k >= 5:
            raise BackendError("staged write failure")
        self.outputs[:] = u

    def safe(self):
        raise RuntimeError("staged safe failure")

    def close(self):
        self.outputs[:] = 0.0


def test_outputs_end_at_0v_when_the_safe_stop_itself_fails():
    be = _Failing()
    res = run_realtime(_sc(realtime={"safe_ramp_s": 0.01}), be, CTRL, clock=SimClock())
    assert res.realtime["stop_kind"] == "backend" and "staged write failure" in res.realtime["stop_reason"]
    assert np.array_equal(be.outputs, np.zeros(3))
    assert any("backend.safe() failed (RuntimeError: staged safe failure)" in n for n in res.realtime["notes"])


@pytest.mark.parametrize(("spec", "text"), [
    ("tcp://x", "--backend must be one of twin, udp://HOST:PORT, mf624[:/dev/uioN]"),
    ("twin:3", "--backend twin takes no argument"),
    ("udp://127.0.0.1", "needs a host and a port in 1..65535"),
    ("udp://192.0.2.7:9000", "not a loopback address"),
])  # fmt: skip
def test_backend_spec_errors_name_the_option(spec, text):
    with pytest.raises(ConfigError, match=text.replace("[", r"\[").replace("]", r"\]").replace(".", r"\.")):
        open_spec(spec, _sc().realtime)


@pytest.mark.parametrize(("over", "text"), [
    ({"overrun": "sometimes"}, "realtime.overrun must be one of skip, late, stop"),
    ({"watchdog_periods": 0.5}, r"realtime.watchdog_periods must be 0 \(use watchdog_ms\) or in \[1, 1000\]"),
    ({"watchdog_ms": 0.5}, r"realtime.watchdog_ms must be in \[1, 10000\] ms"),
    ({"flush_s": 1.0, "buffer_s": 1.5}, r"realtime.buffer_s must be at least 2 \* flush_s"),
    ({"mf624": {"dac_channels": [0, 0, 1]}}, "realtime.mf624.dac_channels must name distinct channels"),
    ({"mf624": {"angle_sign": [1.0, 0.0]}}, r"realtime.mf624.angle_sign\[1\] must be \+1 or -1"),
])  # fmt: skip
def test_realtime_config_errors_name_the_field(over, text):
    with pytest.raises(ConfigError, match=text):
        load_scenario("nominal", {"realtime": over})


def test_the_watchdog_limit_is_the_backends_unless_periods_are_given():
    """Oracle: the documented rule (docs/realtime.md): no period completed for one sample time plus the
    backend's allowance: realtime.watchdog_ms for the twin and UDP backends (a desktop's or a VM's default,
    200 ms), the rig's strict realtime.mf624.watchdog_ms (5 ms) for the MF624; realtime.watchdog_periods > 0
    overrides both with that many sample times."""
    from ricsmc.rt.backends.mf624 import Mf624Backend

    cfg = _sc().realtime
    for ts in (1e-3, 0.02):
        limit, key = TwinBackend("", cfg).watchdog_limit(cfg, ts)
        assert math.isclose(limit, ts + 0.2) and key == "Ts + realtime.watchdog_ms = 200"
        limit, key = Mf624Backend("", cfg).watchdog_limit(cfg, ts)
        assert math.isclose(limit, ts + 0.005) and key == "Ts + realtime.mf624.watchdog_ms = 5"
    strict = load_scenario("nominal", {"realtime": {"watchdog_periods": 3}}).realtime
    for be in (TwinBackend("", strict), Mf624Backend("", strict)):
        limit, key = be.watchdog_limit(strict, 2e-3)
        assert math.isclose(limit, 6e-3) and key == "realtime.watchdog_periods = 3"


def test_the_safe_stop_ramp_writes_at_once_so_the_watchdog_never_sees_a_gap():
    """The first ramp write follows the last law write by at most one period (the loop's deadline already
    passed when the stop was seen): a full extra period would leave the 2-period watchdog a gap of about two
    periods after a signal and trip it (observed: `ricsmc rt ... ` stopped by SIGINT ended as 'watchdog')."""
    sc = _sc(duration=0.2, realtime={"safe_ramp_s": 0.02})
    clock = SimClock()
    times: list[int] = []

    class Timed(TwinBackend):
        def write(self, k, u):
            times.append(clock.now())
            super().write(k, u)

    res = run_realtime(sc, Timed(), CTRL, clock=clock, step=_raising(50, "raise"))
    assert res.realtime["stop_kind"] == "controller"
    gaps = np.diff(times)
    ts_ns = round(sc.Ts * 1e9)
    assert len(times) == 50 + 20 and gaps.max() <= ts_ns, gaps.max()


def test_replay_goes_past_skipped_periods(tmp_path):
    """Oracle: second implementation (the replay re-runs the law on the logged measurements). A real-time log with
    skipped periods (overrun policy skip: rows without measurements, u held) replays bit for bit over every row,
    not only up to the first skipped one."""
    from ricsmc.replay import replay_measurements

    sc = _sc(duration=0.1, realtime={"overrun": "skip"})
    clock = SimClock()
    res = run_realtime(sc, "twin", CTRL, out=tmp_path, clock=clock, step=_slow_at({10, 40}, 2.5, clock, sc.Ts))
    cols, _ = read_log(res.path)
    skipped = np.flatnonzero(np.asarray(cols["rt_mode"]) == 1)
    assert list(skipped) == [11, 12, 43, 44] and not np.isfinite(np.asarray(cols["psi_meas"])[skipped]).any()
    rep = replay_measurements(res.path)
    assert rep.ok, rep.differences
    assert rep.rows == 100 and not any("not replayed" in n for n in rep.notes), rep.notes


def test_a_simulated_clock_waits_for_the_writer_and_logs_every_row():
    """Oracle: the row count (duration / Ts) and a uniform time column. On a simulated clock nothing paces the
    loop, so it outruns the writer thread; with a log ring of 0.01 s (10 rows) it must wait for the writer instead
    of dropping rows (what a wall-clock loop does, and counts)."""
    sc = _sc(duration=1.0, realtime={"buffer_s": 0.01, "flush_s": 0.005})
    res = run_realtime(sc, "twin", CTRL, clock=SimClock())
    assert res.realtime["log_rows_dropped"] == 0
    assert res.t.size == 1000 and np.allclose(np.diff(res.t), sc.Ts, rtol=0, atol=1e-12)
