"""A backend defined outside the package: registered, named by a spec, run by the loop, the CLI and the watchdog.

The scratch backend is a first-order lag in memory: each write moves the angles a fraction ALPHA of the way to a
fixed target, whatever the inputs, so the angle of row m is known in closed form.

Oracles:
- closed form: the measured angles of log row m are TARGET + (Y0 - TARGET) (1 - ALPHA)^m (every read follows m
  writes, law periods and safe-ramp steps alike);
- the loop's stated contract (docs/realtime.md): one row per period (duration / Ts), then one per safe-ramp step
  (safe_ramp_s / Ts), rt_mode 0 then 2; the logged inputs are the ones the backend received, bit for bit; u1
  ramps linearly to 0, u2 and u3 are 0 at once; every run ends with backend.safe() then backend.close();
- the registry's own rule: the --backend error text lists every registered backend's syntax, the new one too;
- the watchdog's safe action is the plug-in's: a file its action class writes from the watchdog process on a trip.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

from ricsmc import ConfigError, load_scenario
from ricsmc.io.logs import read_log
from ricsmc.rt import SimClock, run_realtime
from ricsmc.rt.backends import (
    BaseBackend,
    backend_names,
    backend_syntaxes,
    open_spec,
    parse_spec,
    register_backend,
    unregister_backend,  # fmt: skip
)
from ricsmc.rt.watchdog import DONE, TRIP_NOW, TRIPPED, action_spec, start_watchdog

CTRL = "ric-ismc-retuned"
Y0 = np.array([-0.02, 0.01])  # rad, user frame: inside the CE 150's output range, away from its ends
TARGET = np.array([0.0, 0.0])

# the plug-in's safe action for the watchdog process: standard library only, loaded from its own file
SAFE_ACTION = """
import json, os, time

class TouchFile:
    def __init__(self, params):
        self.path = params["path"]

    def apply(self):
        with open(self.path, "a") as fh:
            fh.write(json.dumps({"t_ns": time.monotonic_ns(), "pid": os.getpid()}) + "\\n")

    def close(self):
        pass
"""


class LagPlant(BaseBackend):
    """Spec ``lag`` or ``lag:ALPHA``: angles y <- y + ALPHA (TARGET - y) at each write; records every call."""

    name = "lag"
    spec_syntax = "lag[:ALPHA]"
    made: list[LagPlant] = []
    action_file: Path | None = None

    def __init__(self, arg: str, cfg):
        try:
            self.alpha = float(arg) if arg else 0.01
        except ValueError:
            self.alpha = float("nan")
        if not 0.0 < self.alpha <= 1.0:
            raise ConfigError(f"--backend lag:ALPHA needs 0 < ALPHA <= 1, got lag:{arg}")
        self.y = Y0.copy()
        self.writes: list[np.ndarray] = []
        self.calls: list[str] = []
        LagPlant.made.append(self)

    def open(self, run, clock):
        self.calls.append("open")

    def read(self, k, y):
        y[:] = self.y

    def write(self, k, u):
        self.writes.append(u.copy())
        self.y += self.alpha * (TARGET - self.y)

    def safe(self):
        self.calls.append("safe")

    def close(self):
        self.calls.append("close")

    def watchdog_action(self):
        if self.action_file is None:
            return {}
        module = self.action_file.parent / "lag_safe.py"
        return action_spec(module, "TouchFile", path=str(self.action_file))

    def counters(self):
        return {"writes": len(self.writes)}

    def describe(self):
        return f"lag:{self.alpha:g}"


@pytest.fixture()
def lag():
    register_backend("lag", LagPlant)
    LagPlant.made.clear()
    LagPlant.action_file = None
    yield LagPlant
    unregister_backend("lag")


def _sc(duration=0.2, ramp=0.02, **over):
    return load_scenario("nominal", {"duration": duration, "seed": 3, "realtime": {"safe_ramp_s": ramp}, **over})


def _closed_form(rows: int, alpha: float) -> np.ndarray:
    m = np.arange(rows)[:, None]
    return TARGET + (Y0 - TARGET) * (1.0 - alpha) ** m


def test_a_registered_backend_runs_the_loop_and_logs_what_it_measured_and_received(lag, tmp_path):
    assert "lag" in backend_names() and parse_spec("lag:0.01") == ("lag", "0.01") and parse_spec("lag") == ("lag", "")
    res = run_realtime(_sc(), "lag:0.01", CTRL, out=tmp_path, clock=SimClock())
    (be,) = lag.made
    assert res.realtime["stop_kind"] == "completed" and res.realtime["backend"] == "lag:0.01"
    mode = res.timing["rt_mode"]
    assert mode.size == 200 + 20 and (mode[:200] == 0).all() and (mode[200:] == 2).all()
    assert np.allclose(res.y, _closed_form(220, 0.01), rtol=0.0, atol=1e-12)
    written = np.array(be.writes)
    assert written.shape == (220, 3) and np.array_equal(res.u, written)
    u1 = written[199, 0]
    assert u1 != 0.0 and np.allclose(written[200:, 0], u1 * (1.0 - np.arange(1, 21) / 20), rtol=0, atol=1e-15)
    assert (written[200:, 1:] == 0.0).all()
    assert be.calls == ["open", "safe", "close"]
    _cols, meta = read_log(res.path)  # the written log names the backend and carries its counters
    assert meta["realtime"]["backend"] == "lag:0.01" and meta["realtime"]["counters"] == {"writes": 220}


def test_a_fault_on_the_registered_backend_ends_with_its_safe_action(lag):
    """A law that raises at period 50: the ramp runs on the plug-in (20 steps), then safe() and close()."""
    from ricsmc.laws import get_law

    law, k = get_law("ric-ismc").step, [0]

    def step(P, S, t, y, r, fb, cmd, diag):
        law(P, S, t, y, r, fb, cmd, diag)
        if k[0] == 50:
            raise ZeroDivisionError("staged")
        k[0] += 1

    res = run_realtime(_sc(), "lag", CTRL, clock=SimClock(), step=step)
    (be,) = lag.made
    assert res.realtime["stop_kind"] == "controller" and len(be.writes) == 50 + 20
    assert be.calls == ["open", "safe", "close"] and np.array_equal(be.writes[-1], np.zeros(3))


def test_a_plant_that_does_not_apply_the_disturbances_logs_none(lag):
    """``applies_disturbances = False`` (the base's): the scenario's wind acts on no plant here, so a run with wind
    and one without log the same columns, torques included (a twin's torques would include the wind's)."""
    calm = run_realtime(_sc(), "lag", CTRL, clock=SimClock())
    windy = run_realtime(_sc(wind={"enabled": True}), "lag", CTRL, clock=SimClock())
    a, b = calm.columns(), windy.columns()
    assert (b["tau_ext_psi"] == 0.0).all() and (b["tau_ext_phi"] == 0.0).all()
    assert all(np.array_equal(a[c], b[c], equal_nan=True) for c in a if not c.startswith("rt_"))


def test_the_spec_error_lists_the_registered_backend(lag):
    assert backend_syntaxes()[-1] == "lag[:ALPHA]"
    with pytest.raises(ConfigError) as err:
        open_spec("tcp://x", _sc().realtime)
    assert str(err.value) == ("--backend must be one of twin, udp://HOST:PORT, mf624[:/dev/uioN], lag[:ALPHA]; "
                              "got 'tcp://x'")  # fmt: skip
    with pytest.raises(ConfigError, match=r"--backend lag:ALPHA needs 0 < ALPHA <= 1, got lag:2"):
        open_spec("lag:2", _sc().realtime)
    with pytest.raises(ValueError, match="registered already"):
        register_backend("lag", LagPlant)
    unregister_backend("lag")
    with pytest.raises(ConfigError, match=r"one of twin, udp://HOST:PORT, mf624\[:/dev/uioN\]; got 'lag'"):
        parse_spec("lag")


def test_the_cli_runs_the_registered_backend_on_the_wall_clock(lag, tmp_path):
    """``ricsmc rt --backend lag:0.01`` in this process (typer CliRunner): real time, the watchdog process, the log."""
    from typer.testing import CliRunner

    from ricsmc.cli import app

    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["rt", "nominal", "--backend", "lag:0.01", "--controller", CTRL, "--duration", "0.2",
                                 "--out", str(out), "--set", "realtime.safe_ramp_s=0.02"])  # fmt: skip
    assert r.exit_code == 0, r.output
    (be,) = lag.made
    assert "backend lag:0.01: " in r.output and be.calls == ["open", "safe", "close"]
    (log,) = out.glob("nominal__*.parquet")
    cols, meta = read_log(log)
    mode, tm = np.asarray(cols["rt_mode"]), meta["realtime"]["timing"]
    assert mode.size == 220 and (mode[200:] == 2).all() and meta["realtime"]["watchdog"]["running"]
    # a loaded machine may skip periods (overrun policy skip: logged, no read, no write)
    assert tm["law_periods"] + tm["skipped_periods"] == 200 and int((mode == 1).sum()) == tm["skipped_periods"]
    assert len(be.writes) == tm["law_periods"] + 20


def test_the_watchdog_applies_the_plugins_safe_action_from_its_own_process(lag, tmp_path):
    """The plug-in's action class is loaded from its file by the watchdog process and applied on a trip."""
    (tmp_path / "lag_safe.py").write_text(SAFE_ACTION)
    lag.action_file = tmp_path / "applied.jsonl"
    be = open_spec("lag", _sc().realtime)
    proc, hb = start_watchdog(be.watchdog_action(), 0.01, 2.0)
    try:
        assert not lag.action_file.exists()  # built at start, not applied
        hb.a[0] = TRIP_NOW  # the loop's own safe stop failed: the watchdog drives the outputs safe
        t_end = time.monotonic() + 5.0
        while hb.a[0] != TRIPPED and time.monotonic() < t_end:
            time.sleep(0.005)
        assert hb.a[0] == TRIPPED
    finally:
        hb.a[0] = DONE
        proc.wait(10)
        hb.close(unlink=True)
    lines = [json.loads(s) for s in lag.action_file.read_text().splitlines()]
    assert lines and all(d["pid"] == proc.pid for d in lines) and proc.returncode == 0
