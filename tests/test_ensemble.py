"""The ensemble runner ``simulate_many`` and ``ricsmc mc``.

Each test names its oracle in its docstring. Runs are short (0.05 to 6 s simulated) and few.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from ricsmc import ConfigError, EnsembleResult, simulate_many
from ricsmc._config import to_dict
from ricsmc.cli import app
from ricsmc.metrics import METRIC_KEYS
from ricsmc.plants.ce150 import WORST_CASE_SIGNS
from ricsmc.scenario import load_scenario
from ricsmc.sim.ensemble_result import column_units
from ricsmc.sim.result import read_result
from ricsmc.sim.simulator import simulate


def _same_table(a: EnsembleResult, b: EnsembleResult, skip: tuple[str, ...] = ("wall_time", "loop_time")) -> None:
    """Assert bit-identical columns (floats compared as bytes, so NaN and -0.0 count too)."""
    assert list(a.columns) == list(b.columns)
    for name, x in a.columns.items():
        if name in skip:
            continue
        y = b.columns[name]
        if x.dtype == object:
            assert list(x) == list(y), name
        else:
            assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), name


@pytest.fixture(scope="module")
def short_paper():
    """paper-sim over 6 s: random uncertainty, wind, quantised encoder, the first reference step at 5 s."""
    return load_scenario("paper-sim", {"duration": 6.0})


@pytest.fixture(scope="module")
def dask_client():
    distributed = pytest.importorskip("distributed")  # in the dev extra: a skip means a broken install
    cluster = distributed.LocalCluster(processes=True, n_workers=2, threads_per_worker=1, dashboard_address=":0",
                                       silence_logs=logging.ERROR)  # fmt: skip
    with cluster, distributed.Client(cluster) as client:
        yield client


def test_a_scheduler_address_runs_without_a_default_client(short_paper):
    """Oracle: second implementation (the in-process table) and the reported failure of issue 15. Given a
    scheduler *address*, simulate_many makes its own Client (not the default client); the results must arrive
    (distributed's as_completed once looked up a default client and raised "No clients found")."""
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=":0",
                                       silence_logs=logging.ERROR)  # fmt: skip
    with cluster:
        with pytest.raises(ValueError):
            distributed.default_client()  # no default client exists in this test
        res = simulate_many(short_paper, "pid", seeds=3, client=cluster.scheduler_address, chunk_size=1)
    seq = simulate_many(short_paper, "pid", seeds=3, workers=1)
    assert res.backend.startswith("dask")
    _same_table(seq, res)


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_a_cluster_of_separate_dask_processes_gives_the_local_table_bit_for_bit(short_paper, tmp_path):
    """Oracle: second implementation (the local pool's table) on the path a cluster user takes (issue 15): a
    scheduler and two workers started apart from the client, by ``dask scheduler`` and ``dask worker`` on
    loopback, and ``ricsmc mc --scheduler tcp://...`` against them, the same table bit for bit as
    ``--workers 2``."""
    import os
    import subprocess
    import sys
    import time
    from pathlib import Path

    pytest.importorskip("distributed")
    dask_cli = str(Path(sys.executable).parent / "dask")
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    procs = [subprocess.Popen([dask_cli, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)]  # fmt: skip
    try:
        time.sleep(2.0)
        procs.append(subprocess.Popen([dask_cli, "worker", addr, "--nworkers", "2", "--nthreads", "1",
                                       "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      env=env))  # fmt: skip
        import distributed

        with distributed.Client(addr, timeout=60) as c:
            c.wait_for_workers(2, timeout=120)
        args = ["mc", "nominal", "--runs", "4", "--set", "duration=2"]
        res_d = runner.invoke(app, [*args, "--scheduler", addr, "--out", str(tmp_path / "d")])
        assert res_d.exit_code == 0, res_d.output
        res_l = runner.invoke(app, [*args, "--workers", "2", "--out", str(tmp_path / "l")])
        assert res_l.exit_code == 0, res_l.output
    finally:
        for p in reversed(procs):
            p.terminate()
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                p.kill()
    d = EnsembleResult.read_parquet(tmp_path / "d" / "runs.parquet")
    loc = EnsembleResult.read_parquet(tmp_path / "l" / "runs.parquet")
    assert d.backend.startswith("dask") and not loc.backend.startswith("dask")
    _same_table(loc, d)


def _stiff_motor():
    """Open loop u1 = 0.5 from rest at Ts = 0.1 s, one RK4 step per period, nominal main motor lag
    T1 = 36 ms drawn within +-30 %: h / T1 in [2.14, 3.97] straddles RK4's real stability limit 2.785."""
    return load_scenario("nominal", {
        "controller": "open-loop", "initial": {"trim": False, "psi_deg": 0.0},
        "openloop": {"times": [0.0], "u1": [0.5], "u2": [0.0], "u3": [0.0]},
        "duration": 20.0, "Ts": 0.1, "substeps": 1, "plant": {"T1": 0.036},
        "uncertainty": {"mode": "random", "level": 0.3, "parameters": ["T1"]},
    })  # fmt: skip


def _rk4_gain(z: float) -> float:
    """|R(z)| of classical RK4 on y' = lambda y, z = h lambda."""
    return abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)


# ----------------------------------------------------------------------------------------- determinism
def test_table_is_bit_identical_in_process_on_two_workers_and_on_dask(short_paper, dask_client):
    """Oracle: determinism. The same seeds give the same table, bit for bit (all columns but the timings),
    run sequentially in this process, on 2 local processes in chunks of 2, and on a 2-worker Dask cluster in
    chunks of 1: a run depends on its seed only, never on where or next to what it ran."""
    seq = simulate_many(short_paper, "ric-ismc-retuned", seeds=5, workers=1)
    pool = simulate_many(short_paper, "ric-ismc-retuned", seeds=5, workers=2, chunk_size=2)
    dask = simulate_many(short_paper, "ric-ismc-retuned", seeds=5, client=dask_client, chunk_size=1)
    assert seq.backend == "in-process" and pool.backend == "processes (2)" and dask.backend.startswith("dask")
    _same_table(seq, pool)
    _same_table(seq, dask)
    assert seq.n_runs == 5 and seq.columns["run"].size == 10
    assert list(seq.columns["axis"][:4]) == ["psi", "phi", "psi", "phi"]
    # the draws differ between seeds (else the test would compare copies of one run)
    assert len(set(seq.column("delta_a_psi", "psi"))) == 5
    assert len(set(seq.column("iae", "psi"))) == 5


def test_a_row_equals_simulate_of_its_seed(short_paper):
    """Oracle: second implementation. Each row equals ``simulate(result.scenario, controller, seed)`` of the
    same seed at the full log rate (chunks of 1 s, every sample logged): same status, bit-identical
    metrics, the same drawn deltas. An int N means seeds scenario.seed + 0 .. N-1 (documented rule)."""
    ens = simulate_many(short_paper, "ric-ismc", seeds=3, workers=1)
    assert list(ens.seeds) == [short_paper.seed + i for i in range(3)]
    assert ens.scenario.uncertainty.mode == "random" and short_paper.uncertainty.mode == "worst"
    for i, seed in enumerate(ens.seeds):
        res = simulate(ens.scenario, "ric-ismc", seed=int(seed), raise_on_failure=False)
        assert res.t.size == short_paper.n_periods  # the reference really kept every sample
        assert ens.statuses[i] == res.status and res.status in ("ok", "degraded")
        for j, axis in enumerate(("psi", "phi")):
            row = 2 * i + j
            assert ens.columns["axis"][row] == axis == res.metrics[j]["axis"]
            got = np.array([ens.columns[k][row] for k in METRIC_KEYS])
            want = np.array([res.metrics[j][k] for k in METRIC_KEYS])
            assert got.tobytes() == want.tobytes(), axis
        for p in ens.params:
            assert ens.columns[f"delta_{p}"][2 * i] == res.delta[p]


def test_explicit_seeds_and_uncertainty_modes():
    """Oracle: the scenario's own perturbation rule. ``worst`` draws the profile's named worst case
    (sign * level) for every seed; ``none`` draws nothing (delta 0); ``scenario`` keeps the file's mode;
    explicit seeds are used as given, in order."""
    sc = load_scenario("nominal", {"duration": 0.05, "uncertainty": {"mode": "random", "level": 0.2}})
    worst = simulate_many(sc, seeds=[7, 2**40, 7], workers=1, uncertainty="worst")
    assert list(worst.seeds) == [7, 2**40, 7]
    for p in worst.params:
        assert np.all(worst.columns[f"delta_{p}"] == WORST_CASE_SIGNS.get(p, 1) * 0.2), p
    none = simulate_many(sc, seeds=2, workers=1, uncertainty="none")
    assert all(np.all(none.columns[f"delta_{p}"] == 0.0) for p in none.params)
    kept = simulate_many(sc, seeds=2, workers=1, uncertainty="scenario")
    assert kept.scenario.uncertainty == sc.uncertainty
    rnd = simulate_many(sc, seeds=2, workers=1)
    _same_table(kept, rnd)  # the file says random: the same draws as the default


# -------------------------------------------------------------------------------------------- failures
def test_diverging_draws_are_rows_and_counted():
    """Oracle: the stability region of RK4 (analytic). Draws with |R(-h/T1)| > 1.1 (the motor lag blows up)
    diverge, draws with h/T1 < 2.6 stay ok; each diverged run is a row with its status and the simulator's
    message, not an exception; failure_rate is the diverged fraction; percentiles use the ok runs only
    (numpy on the filtered column); 2 local processes give the same table."""
    sc = _stiff_motor()
    ens = simulate_many(sc, seeds=12, workers=1)
    z = sc.Ts / (0.036 * (1.0 + ens.column("delta_T1", "psi")))
    unstable = np.array([_rk4_gain(-v) > 1.1 for v in z])
    stable = z < 2.6
    assert unstable.any() and stable.any()  # the constructed scenario exercises both
    status = ens.statuses
    assert np.all(status[unstable] == "diverged") and np.all(status[stable] == "ok")
    diverged = status == "diverged"
    assert ens.failure_rate == pytest.approx(diverged.mean())
    fails = ens.failures()
    assert [f["seed"] for f in fails] == list(ens.seeds[diverged])
    assert all("stopped at t =" in f["message"] and "plant state" in f["message"] for f in fails)
    ok_iae = ens.column("iae", "psi")[status == "ok"]
    want = np.percentile(ok_iae, [5, 50, 95])
    assert list(ens.percentiles("iae", "psi").values()) == pytest.approx(list(want), rel=0, abs=0)
    assert ens.percentiles("iae", "psi", include_failed=True)[50.0] != ens.percentiles("iae", "psi")[50.0]
    _same_table(ens, simulate_many(sc, seeds=12, workers=2, chunk_size=5))


def test_a_worker_crash_is_a_row_naming_its_seed():
    """Oracle: fault injection plus the sequential table. A worker process that dies (os._exit 3, as a
    segfault would) when it starts seed 2, the first of its chunk (2, 3), makes exactly that run a ``crashed``
    row naming the seed and the exit code, with NaN metrics and its drawn deltas; every other run, including
    seed 3 of the same chunk and the chunk in flight on the other worker, equals the sequential run."""
    from _ensemble_faults import CRASH_EXIT_CODE, crash_on_seed

    sc = load_scenario("nominal", {"duration": 0.2, "uncertainty": {"mode": "random"}})
    seq = simulate_many(sc, seeds=6, workers=1)
    hit = simulate_many(sc, seeds=6, workers=2, chunk_size=2, worker_init=functools.partial(crash_on_seed, 2))
    bad = hit.seeds == 2
    assert list(hit.statuses[~bad]) == ["ok"] * 5 and list(hit.statuses[bad]) == ["crashed"]
    (fail,) = hit.failures()
    assert fail["seed"] == 2 and "seed 2" in fail["message"] and f"exit code {CRASH_EXIT_CODE}" in fail["message"]
    rows = np.repeat(~bad, 2)
    for name, col in hit.columns.items():
        if name in ("wall_time", "loop_time", "status", "message"):
            continue
        if name.startswith("delta_") or name in ("run", "seed", "axis", "log"):
            assert list(col) == list(seq.columns[name]), name  # the crashed row keeps its draw
        else:
            assert col[rows].tobytes() == seq.columns[name][rows].tobytes(), name
            assert np.all(np.isnan(col[~rows])), name
    assert hit.failure_rate == pytest.approx(1 / 6)


def test_a_dask_worker_crash_is_reported_with_the_seeds_of_its_chunk():
    """Oracle: fault injection plus the sequential table. On Dask (a fresh 2-worker cluster that gives up on
    a task at its first worker death) the chunk whose worker died becomes ``crashed`` rows for each of its
    seeds, naming them; the other chunk equals the sequential run."""
    import dask
    import distributed

    from _ensemble_faults import crash_on_seed

    sc = load_scenario("nominal", {"duration": 0.2, "uncertainty": {"mode": "random"}})
    seq = simulate_many(sc, seeds=4, workers=1)
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        cluster = distributed.LocalCluster(processes=True, n_workers=2, threads_per_worker=1,
                                           dashboard_address=":0", silence_logs=logging.CRITICAL)  # fmt: skip
        with cluster, distributed.Client(cluster) as client:
            hit = simulate_many(sc, seeds=4, client=client, chunk_size=2,
                                worker_init=functools.partial(crash_on_seed, 2))  # fmt: skip
    assert list(hit.statuses) == ["ok", "ok", "crashed", "crashed"]
    assert all("seeds 2, 3" in f["message"] for f in hit.failures())
    rows = slice(0, 4)
    for k in METRIC_KEYS:
        assert hit.columns[k][rows].tobytes() == seq.columns[k][rows].tobytes(), k
        assert np.all(np.isnan(hit.columns[k][4:])), k


# ---------------------------------------------------------------------------------------------- output
def test_parquet_round_trip(tmp_path, short_paper):
    """Oracle: round trip. ``read_parquet(to_parquet(r))`` gives the same columns bit for bit (wall_time
    too), the same resolved scenario and controller; the metadata holds the controller's resolved config
    and a unit for every column."""
    ens = simulate_many(dataclasses.replace(short_paper, duration=0.3), "dob-smc", seeds=3, workers=1)
    path = ens.to_parquet(tmp_path / "sub" / "runs.parquet")
    back = EnsembleResult.read_parquet(path)
    _same_table(ens, back, skip=())
    assert back.scenario == ens.scenario and back.controller == "dob-smc"
    assert back.wall_time == ens.wall_time and back.backend == ens.backend
    meta = ens.metadata()
    assert meta["controller_config"] == to_dict(ens.scenario.controller_config("dob-smc"))
    assert list(meta["units"]) == list(ens.columns) == list(column_units(ens.params))
    assert all(meta["units"][k] for k in METRIC_KEYS)
    import pyarrow.parquet as pq

    assert pq.read_table(path).num_rows == 6


def test_kept_logs_hold_the_same_metrics(tmp_path):
    """Oracle: the log's own full-rate metrics. With a log directory each run writes its Parquet log at the
    scenario's log rate (every sample) and the metrics stored in the log equal the run's table rows."""
    sc = load_scenario("nominal", {"duration": 0.2, "uncertainty": {"mode": "random"}})
    ens = simulate_many(sc, seeds=2, workers=1, log_dir=tmp_path)
    for i in range(2):
        res = read_result(ens.columns["log"][2 * i])
        assert res.seed == ens.seeds[i] and res.t.size == sc.n_periods
        for j in range(2):
            assert [res.metrics[j][k] for k in METRIC_KEYS] == pytest.approx(
                [ens.columns[k][2 * i + j] for k in METRIC_KEYS], rel=0, abs=0, nan_ok=True)  # fmt: skip


def test_progress_is_called_after_each_chunk():
    """Oracle: the documented callback contract: (runs done, total) after each chunk, ending at total."""
    sc = load_scenario("nominal", {"duration": 0.05})
    calls: list[tuple[int, int]] = []
    simulate_many(sc, seeds=5, workers=1, chunk_size=2, progress=lambda d, t: calls.append((d, t)))
    assert calls == [(2, 5), (4, 5), (5, 5)]


# -------------------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"seeds": 0}, r"seeds \(the number of runs\) must be >= 1, got 0"),
        ({"seeds": []}, "seeds must not be an empty sequence"),
        ({"seeds": [1, -2]}, r"seeds must be integers in \[0, 2\*\*63 - 1\], got -2"),
        ({"seeds": 2.5}, "seeds must be a number of runs >= 1 or a sequence of seeds, got 2.5"),
        ({"seeds": True}, "seeds must be a number of runs"),
        ({"seeds": 2, "workers": 0}, r"workers must be an integer in \[1, 1024\], got 0"),
        ({"seeds": 2, "chunk_size": -1}, r"chunk_size must be an integer in \[1, 1000000\], got -1"),
        ({"seeds": 2, "uncertainty": "worse"}, "uncertainty must be one of random, worst, none, scenario"),
        ({"seeds": 2, "controller": "nope"}, "unknown controller 'nope'; available: ric-ismc"),
        ({"seeds": 2, "keep_logs": True}, "keep_logs=True needs log_dir"),
        ({"seeds": 2, "client": object()}, "client must be a dask.distributed.Client or a scheduler address"),
        ({"seeds": 2, "client": "tcp://127.0.0.1:1", "workers": 2}, "workers and client are exclusive"),
    ],
)
def test_bad_arguments_name_the_argument(kwargs, match):
    """Oracle: the error contract: ConfigError naming the argument and the allowed range or choices."""
    sc = load_scenario("nominal", {"duration": 0.05})
    with pytest.raises(ConfigError, match=match):
        simulate_many(sc, **kwargs)


def test_bad_percentile_arguments():
    """Oracle: the error contract of ``percentiles``."""
    ens = simulate_many(load_scenario("nominal", {"duration": 0.05}), seeds=1, workers=1)
    with pytest.raises(ConfigError, match="metric must be one of iae, ise"):
        ens.percentiles("IAE", "psi")
    with pytest.raises(ConfigError, match="axis must be psi or phi, got 'theta'"):
        ens.percentiles("iae", "theta")
    with pytest.raises(ConfigError, match=r"q must be percentiles in \[0, 100\], got \[50, 101\]"):
        ens.percentiles("iae", "psi", q=(50, 101))
    assert math.isnan(ens.percentiles("overshoot", "psi")[50.0])  # no steps: NaN for every run


# ------------------------------------------------------------------------------------------------- CLI
runner = CliRunner()


def test_cli_mc_prints_percentiles_and_writes_the_table(tmp_path):
    """Oracle: the CLI contract: exit 0, the p5/p50/p95 table and the failure rate printed, runs.parquet
    in --out equal to the library's table for the same arguments."""
    args = ["mc", "nominal", "--runs", "3", "--workers", "1", "--set", "duration=0.2", "--out", str(tmp_path)]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert "psi p50" in res.output and "IAE [deg·s]" in res.output and "failure rate 0.00 %" in res.output
    got = EnsembleResult.read_parquet(tmp_path / "runs.parquet")
    want = simulate_many(load_scenario("nominal", {"duration": 0.2}), seeds=3, workers=1)
    _same_table(got, want)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--runs", "0"], r"--runs must be an integer in [1, 10000000], got 0"),
        (["--runs", "many"], r"--runs must be an integer in [1, 10000000], got 'many'"),
        (["--workers", "0"], r"--workers must be an integer in [1, 1024], got 0"),
        (["--uncertainty", "worse"], "--uncertainty must be one of random, worst, none, scenario, got 'worse'"),
        (["--scheduler", "localhost"], "--scheduler must be an address like tcp://HOST:PORT, got 'localhost'"),
        (["--scheduler", "tcp://h:1", "--workers", "2"], "--workers and --scheduler are exclusive"),
        (["--controller", "nope"], "unknown controller 'nope'; available:"),
        (["--set", "duration=-1"], "duration must be"),
    ],
)
def test_cli_mc_bad_input_exits_2_with_one_line(tmp_path, args, match):
    """Oracle: the CLI error contract: exit code 2, one line naming the option and its allowed range, and
    nothing written."""
    res = runner.invoke(app, ["mc", "nominal", "--out", str(tmp_path), *args])
    assert res.exit_code == 2, res.output
    assert res.output.strip().count("\n") == 0, res.output
    assert match in res.output
    assert not list(tmp_path.iterdir())
