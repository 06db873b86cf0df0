"""``ricsmc rt``, ``replay`` and ``validate`` as a user runs them.

Oracles: the stated exit codes and messages on SIGINT (130) and SIGTERM (143); the emulated card's latched
outputs after the process ended (0 V, DACEN clear), also after ``kill -9`` (the watchdog process sees its
loop gone); the stream file a killed run leaves behind (readable); replay determinism (the logged
measurements through the same law give the logged u bit for bit); the twin validated against a log of the
same twin without noise or uncertainty fits exactly.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from _emulated_card import start_card, stop_card
from ricsmc import load_scenario
from ricsmc.cli import app
from ricsmc.io.logs import read_log
from ricsmc.rt import SimClock, run_realtime
from ricsmc.rt import mf624_map as R

runner = CliRunner()


def _rt(args, **kw):
    return subprocess.Popen([sys.executable, "-m", "ricsmc", "rt", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)  # fmt: skip


def _wait_for(path: Path, proc, timeout=120.0):
    """Until the run's stream holds rows (the loop is running)."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if path.exists() and path.stat().st_size > 20_000:
            return
        if proc.poll() is not None:
            raise AssertionError(f"ricsmc rt exited early: {proc.communicate()}")
        time.sleep(0.05)
    raise AssertionError("the run did not start")


def test_sigint_stops_safely_with_exit_130(tmp_path):
    # a watchdog timeout of 200 ms: this VM's host can stall the vCPU for tens of ms (docs/realtime.md), which a
    # 2-period watchdog would rightly stop on; the signal path is under test here, not the watchdog's timeout
    args = ["nominal", "--backend", "twin", "--duration", "60", "--out", str(tmp_path), "--set", "Ts=0.005",
            "--set", "realtime.safe_ramp_s=0.1", "--set", "realtime.watchdog_periods=40"]  # fmt: skip
    proc = _rt(args)
    _wait_for(tmp_path / "nominal__ric-ismc-tuned.partial.arrows", proc)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, (out, err)
    assert "safe stop: SIGINT received; inputs at their safe value 0 MU; log written to" in " ".join(err.split())
    cols, meta = read_log(tmp_path / "nominal__ric-ismc-tuned.parquet")
    assert meta["status"] == "interrupted" and meta["realtime"]["stop_kind"] == "signal"
    mode = cols["rt_mode"]
    assert (mode[-20:] == 2).all() and cols["u1"][-1] == 0.0 and cols["u2"][-1] == 0.0
    assert not (tmp_path / "nominal__ric-ismc-tuned.partial.arrows").exists()


@pytest.mark.parametrize("how", ["SIGTERM", "kill -9"])
def test_the_card_ends_at_0v_on_sigterm_and_on_kill(tmp_path, how):
    over = {"Ts": 0.005, "initial": {"trim": False, "psi_deg": -45.0}}
    emu, d, dev, sysfs = start_card(tmp_path, over)
    args = ["nominal", "--backend", f"mf624:{dev}", "--duration", "60", "--out", str(tmp_path), "--set", "Ts=0.005",
            "--set", "initial.trim=false", "--set", "initial.psi_deg=-45", "--set", "realtime.safe_ramp_s=0.1",
            "--set", "realtime.watchdog_periods=40",  # 200 ms: host stalls of this VM are not under test here
            "--set", f"realtime.mf624.sysfs_root='{sysfs}'"]  # fmt: skip
    proc = _rt(args)
    partial = tmp_path / "nominal__ric-ismc-tuned.partial.arrows"
    try:
        _wait_for(partial, proc)
        time.sleep(0.3)
        proc.send_signal(signal.SIGTERM if how == "SIGTERM" else signal.SIGKILL)
        out, err = proc.communicate(timeout=60)
        time.sleep(0.2)  # the watchdog's look after its loop died
    finally:
        h = stop_card(emu, d)
    assert h["outputs"] == [R.DAC_ZERO] * 8 and not h["gpioc"] & R.DACEN
    assert any(code != R.DAC_ZERO for _t, _ch, code in h["history"])  # the outputs were driven before
    if how == "SIGTERM":
        assert proc.returncode == 143 and "safe stop: SIGTERM received" in " ".join(err.split())
        _cols, meta = read_log(tmp_path / "nominal__ric-ismc-tuned.parquet")
        assert meta["realtime"]["stop_kind"] == "signal"
    else:  # the stream survives: readable, marked incomplete, at most about a flush interval short
        assert proc.returncode == -signal.SIGKILL
        cols, meta = read_log(partial)
        law_rows = cols["rt_mode"] == 0  # a skipped period (overrun policy skip, a loaded machine) logs NaN angles
        assert meta["incomplete"] and cols["t"].size > 50 and np.isfinite(cols["psi_meas"][law_rows]).all()
        assert not list(Path("/dev/shm").glob(f"ricsmc-wd-{proc.pid}-*"))  # the orphaned watchdog cleaned up


@pytest.fixture(scope="module")
def rt_log(tmp_path_factory):
    d = tmp_path_factory.mktemp("rtlog")
    sc = load_scenario("nominal", {"duration": 1.0, "seed": 2, "sensor": {"noise_std_deg": 0.05, "quantize": True},
                                   "realtime": {"safe_ramp_s": 0.05}})  # fmt: skip
    return run_realtime(sc, "twin", "ric-ismc-retuned", out=d, clock=SimClock()).path


def test_replay_of_a_realtime_log_is_bit_identical(rt_log):
    res = runner.invoke(app, ["replay", str(rt_log)])
    assert res.exit_code == 0, res.output
    assert "reproduces bit for bit: 1000 rows x 3 columns" in res.output
    assert "50 last row(s) not replayed" in res.output


def test_replay_with_another_law_reports_the_difference(rt_log):
    res = runner.invoke(app, ["replay", str(rt_log), "--controller", "dob-smc-retuned"])
    assert res.exit_code == 0, res.output
    text = " ".join(res.output.split())
    assert "dob-smc-retuned against the logged ric-ismc-retuned on the logged measurements: u1: max |d|" in text
    assert "does not reproduce" not in text  # another law is a comparison, not a failed replay


def test_validate_fits_the_same_twin_exactly_and_a_perturbed_one_not(tmp_path):
    sc = load_scenario("nominal", {"duration": 1.0, "realtime": {"safe_ramp_s": 0.0}})
    log = run_realtime(sc, "twin", "ric-ismc-retuned", out=tmp_path / "a", clock=SimClock()).path
    res = runner.invoke(app, ["validate", str(log), "--out", str(tmp_path / "v")])
    assert res.exit_code == 0, res.output
    rep = json.loads((tmp_path / "v" / "nominal__ric-ismc-retuned__validate.json").read_text())
    assert rep["channels"]["psi"]["max_error_deg"] == 0.0 and rep["channels"]["phi"]["max_error_deg"] == 0.0
    assert (tmp_path / "v" / "nominal__ric-ismc-retuned__validate.png").stat().st_size > 10_000
    step = {"kind": "steps", "times": [0.0, 0.1], "values_deg": [0.0, 10.0], "smoothing": 0.2}
    worse = load_scenario("nominal", {"duration": 1.0, "uncertainty": {"mode": "worst", "level": 0.3},
                                      "reference": {"psi": step}, "realtime": {"safe_ramp_s": 0.0}})  # fmt: skip
    log2 = run_realtime(worse, "twin", "ric-ismc-retuned", out=tmp_path / "b", clock=SimClock()).path
    from ricsmc.rt.validate import validate_log

    rep2 = validate_log(log2)
    assert rep2.channels["psi"]["max_error_deg"] > 1e-4 and rep2.channels["psi"]["nrmse"] > 0.0  # not exact any more


def test_rt_reports_bad_input_naming_the_option(tmp_path):
    res = runner.invoke(app, ["rt", "nominal", "--backend", "serial", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "--backend must be one of twin, udp://HOST:PORT, mf624[:/dev/uioN]" in res.output
    res = runner.invoke(app, ["rt", "nominal", "--backend", "mf624", "--set",
                              f"realtime.mf624.sysfs_root='{tmp_path}'", "--out", str(tmp_path)])  # fmt: skip
    assert res.exit_code == 2 and "no UIO device named mf624" in res.output


def test_the_backend_help_lists_the_registered_backends():
    """Oracle: the registry (each backend module's ``spec_syntax`` and name). The help of ``ricsmc rt`` keeps its
    own text so that the command line does not import every backend at start (``ricsmc --version`` cold start);
    this holds it to the registry's."""
    from ricsmc.rt.backends import backend_names, backend_syntaxes

    r = runner.invoke(app, ["rt", "--help"], env={"COLUMNS": "200"}, terminal_width=200)
    assert r.exit_code == 0, r.output
    assert " | ".join(backend_syntaxes()) in r.output
    assert f"KIND the backend's: {', '.join(backend_names())}]" in r.output
