"""Run status: ok, degraded (with reasons), diverged (naming the quantity), interrupted.

Oracles: the measured finding of docs/retuning.md (the paper-literal law (50) limit-cycles between the stops on
the twin; the retuned law tracks), the documented [status] thresholds (ricsmc.status), and the failure
contract of the compiled loop (a controller state beyond 1e9 or non-finite stops the run, naming it).
"""

from __future__ import annotations

import textwrap

import numpy as np
import pytest
from typer.testing import CliRunner

from ricsmc import SimulationError, load_scenario, simulate
from ricsmc.cli import app
from ricsmc.io.logs import read_log, write_log
from ricsmc.metrics import compute_metrics
from ricsmc.sim.simulator import execute, prepare


@pytest.fixture(scope="module")
def paper_sim():
    sc = load_scenario("paper-sim")
    return sc, {c: simulate(sc, c, log_every=50) for c in ("ric-ismc", "ric-ismc-tuned")}


def test_paper_literal_run_is_degraded_and_says_it_limit_cycles(paper_sim, tmp_path):
    """Measured finding: on paper-sim (180 s, worst case, gusts) law (50) spends ~43 % of the run on the stops,
    u2 saturated ~96 %, steady-state errors ~30 deg: degraded, the first reason naming the limit cycle; the
    status and reasons reach the log metadata and the metrics rows."""
    sc, runs = paper_sim
    r = runs["ric-ismc"]
    assert r.status == "degraded"
    assert r.status_reasons[0].startswith("limit cycle: psi and phi do not settle")
    text = " | ".join(r.status_reasons)
    assert "mechanical stop contact" in text and "status.max_stop_fraction" in text
    assert "phi: input u2 at a limit" in text and "status.max_sat_fraction" in text
    assert "psi: does not settle" in text and "status.max_ss_error_deg" in text
    assert r.message.startswith("degraded: limit cycle")
    assert {row["status"] for row in compute_metrics(r)} == {"degraded"}
    _, meta = read_log(write_log(r, tmp_path / "r.parquet"))
    assert meta["status"] == "degraded" and meta["status_reasons"] == r.status_reasons
    assert {m["status"] for m in meta["metrics"]} == {"degraded"}


def test_the_default_is_the_vertex_tuned_law_and_its_run_is_ok(paper_sim):
    """The shipped scenarios default to ric-ismc-tuned (issue 14), which passes every documented threshold on
    paper-sim."""
    sc, runs = paper_sim
    assert sc.controller == "ric-ismc-tuned"
    for name in ("nominal", "paper-ballast"):
        assert load_scenario(name).controller == "ric-ismc-tuned"
    r = runs["ric-ismc-tuned"]
    assert r.status == "ok" and r.status_reasons == [] and r.message == ""


def test_thresholds_are_configuration(paper_sim):
    """Raising every threshold to its maximum leaves nothing to report: the verdict is the table's."""
    sc, runs = paper_sim
    loose = load_scenario("paper-sim", {"status": {"max_stop_fraction": 1.0, "max_sat_fraction": 1.0,
                                                   "max_ss_error_deg": 360.0, "max_law_state": 1e9}})  # fmt: skip
    from ricsmc.status import reasons

    assert reasons(runs["ric-ismc"], loose.status, runs["ric-ismc"].law_state) == []
    strict = load_scenario("paper-sim", {"status": {"max_ss_error_deg": 0.0}})
    why = reasons(runs["ric-ismc-tuned"], strict.status)
    assert any("psi: does not settle" in w for w in why)


def test_cli_prints_degraded_with_reasons(tmp_path):
    res = CliRunner().invoke(app, ["run", "nominal", "-c", "ric-ismc", "--set", "duration=3", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert "status degraded" in res.output and "phi: input u2 at a limit" in res.output


def test_open_loop_schedules_are_not_judged_on_tracking():
    """An open-loop schedule from rest falls onto the stop; that is the experiment, not a degraded loop."""
    sc = load_scenario("nominal", {"controller": "open-loop", "duration": 2.0, "initial": {"trim": False},
                                   "openloop": {"u1": [0.0], "u2": [0.0], "u3": [0.0]}})  # fmt: skip
    r = simulate(sc)
    assert r.stops.any() and r.status == "ok"


def test_interrupted_run_keeps_its_rows_and_status():
    """A KeyboardInterrupt between chunks (what Ctrl-C raises) ends the run 'interrupted' with the rows done."""
    run = prepare(load_scenario("nominal", {"duration": 5.0}))

    def stop(done: int, total: int) -> None:
        raise KeyboardInterrupt

    r = execute(run, chunk_periods=1000, on_chunk=stop)
    assert r.status == "interrupted" and r.t.size == 1000
    assert r.status_reasons == [r.message] and "interrupted by the user at t = 1.0000 s" in r.message


_GROWING_LAW = textwrap.dedent('''
    """Test law: a state that grows geometrically (or turns NaN) while commanding the trim voltages."""
    from dataclasses import dataclass

    import numpy as np
    from numba import njit

    from ricsmc._config import param
    from ricsmc.actuator import ActuatorDesign
    from ricsmc.laws._spec import Design, Law


    @dataclass(frozen=True)
    class GrowConfig:
        kind: str = param("grow", doc="law", choices=("grow",))
        rate: float = param(2.0, "", 0.0, 10.0, "state growth per period")
        nan_at: int = param(-1, "", -1, 10**9, "period at which the state becomes NaN (-1 never)")


    def design(cfg, model, ts, path="controllers.grow"):
        P = np.array([cfg.rate, float(cfg.nan_at), model.u0[0], model.u0[1]])
        return Design(P, np.ones((2, 2)), ActuatorDesign("voltage"))


    @njit
    def step(P, S, t, y, r, fb, cmd, diag):
        S[1, 1] = S[1, 1] * P[0]
        S[0, 0] += 1.0
        if P[1] >= 0.0 and S[0, 0] > P[1]:
            S[0, 1] = np.nan
        cmd[0] = P[2]
        cmd[1] = P[3]
        for i in range(2):
            for c in range(4):
                diag[i, c] = np.nan


    LAW = Law(kind="grow", summary="test law", config=GrowConfig, design=design, step=step, compiled=True,
              module=__name__)
''')


@pytest.fixture
def growing_law(tmp_path, monkeypatch):
    from ricsmc import laws

    (tmp_path / "ricsmc_test_growing_law.py").write_text(_GROWING_LAW)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(laws._MODULES, "grow", "ricsmc_test_growing_law")
    yield
    laws._CACHE.pop("grow", None)


@pytest.mark.parametrize(("cfg", "match", "period"), [
    ({"rate": 2.0}, r"controller state beyond 1e9: controller state S\[1, 1\] = 1\.07374e\+09", 29),
    ({"rate": 1.0, "nan_at": 100}, r"non-finite controller state: controller state S\[0, 1\] = nan", 99),
])  # fmt: skip
def test_controller_state_blow_up_is_diverged_naming_the_state(growing_law, cfg, match, period):
    """Oracle: closed form. S[1, 1] = 2^(k+1) after period k first exceeds 1e9 at k = 29 (2^30 = 1.07e9); the NaN
    appears at the period where the counter S[0, 0] = k + 2 exceeds nan_at. The compiled loop checks the state
    every period and stops there, naming the state, its index and value."""
    sc = load_scenario("nominal", {"duration": 1.0, "controller": "g", "controllers": {"g": {"kind": "grow", **cfg}}})
    with pytest.raises(SimulationError, match=match) as info:
        simulate(sc)
    r = info.value.result
    assert r.status == "diverged" and r.status_reasons == [r.message]
    assert f"stopped at t = {period * sc.Ts:.4f} s" in r.message
    assert r.t.size == period + 1  # the periods before, and the state kept at the failure
    assert np.all(np.isfinite(r.u[:-1]))
