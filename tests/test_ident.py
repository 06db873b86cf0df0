"""Parameter identification (ricsmc.ident): recovery, held-out prediction, determinism, bounds, bad logs.

Oracles: the twin's own parameters (logs are simulated with a known, perturbed set), the scale invariance of
angle-only data, the steady-state equation, the simulator's integration of the same inputs, and determinism.
CI keeps it small: a reduced experiment and parameter set, small populations; the full run is the benchmark.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from ricsmc.cli import app
from ricsmc.ident import GAConfig, LogDataError, get_plan, identify, load_experiment, run_experiments, write_params
from ricsmc.ident._confidence import confidence
from ricsmc.ident._evaluate import Evaluator
from ricsmc.ident._objective import Objective, Term, prepare_block, residuals, simulate_block, torque_scale
from ricsmc.ident._optimizers import jacobian, run_ga
from ricsmc.ident._output import read_plant_file
from ricsmc.ident._space import build_space, declared_bounds
from ricsmc.plants import get_profile
from ricsmc.plants.ce150 import CE150Params
from ricsmc.plants.trms import TRMSParams
from ricsmc.scenario import list_scenarios, load_scenario

SENSOR = {"quantize": True, "noise_std_deg": 0.02}
CE_DELTA = {"a1": 0.3, "b1": -0.3, "T1": 0.3, "a_psi": -0.25, "B_psi": 0.3, "B_phi": 0.3, "a2": 0.3, "b2": -0.3,
            "T2": -0.3}  # fmt: skip
CE_FREE = ("a1", "b1", "T1", "a2", "b2", "T2", "a_psi", "B_psi", "B_phi", "K_b", "T_b")
CE_EXPS = ["ident-ce150-static", "ident-ce150-azimuth", "ident-ce150-elevation", "ident-ce150-validate"]
TR_DELTA = {"a1": 0.3, "b1": 0.3, "T11": 0.3, "I1": -0.3, "B1_psi": 0.3, "B1_phi": 0.3, "a2": 0.3, "b2": -0.3,
            "T21": -0.3}  # fmt: skip
TR_FREE = ("a1", "b1", "T11", "a2", "b2", "T21", "I1", "B1_psi", "B1_phi")
TR_EXPS = ["ident-trms-static", "ident-trms-yaw", "ident-trms-pitch", "ident-trms-validate"]
SMALL_GA = GAConfig(population=12, generations=4, seed=3)
CE_DURATION = 26.0  # s of the trajectory experiments in CI (the static one keeps its dwells: it costs no simulation)
TR_DURATION = 20.0
#: stated recovery tolerance of a parameter the report calls determined (noise 0.02 deg + 4096-count encoder)
TOL = 0.03


def _truth(params_type: type, delta: dict[str, float]) -> dict[str, float]:
    d = params_type()
    return {k: getattr(d, k) * (1.0 + v) for k, v in delta.items()}


@pytest.fixture(scope="module")
def ce_logs(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """CE 150 experiment logs of a twin with known +-30 % parameters, quantised and noisy encoder."""
    out = tmp_path_factory.mktemp("ce_logs")
    over = {"plant": _truth(CE150Params, CE_DELTA), "sensor": SENSOR}
    logs = run_experiments("ce150", out, CE_EXPS[:1], over)
    logs += run_experiments("ce150", out, CE_EXPS[1:], {**over, "duration": CE_DURATION})
    return logs


@pytest.fixture(scope="module")
def ce_result(ce_logs: list[Path]):  # type: ignore[no-untyped-def]
    return identify(
        ce_logs, stages=("motors", "body", "joint"), free=CE_FREE, ga=SMALL_GA, use_polish=False, polish_nfev=60
    )


@pytest.fixture(scope="module")
def trms_logs(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    out = tmp_path_factory.mktemp("trms_logs")
    over = {"plant": _truth(TRMSParams, TR_DELTA), "sensor": SENSOR}
    logs = run_experiments("trms-33-220", out, TR_EXPS[:1], over)
    logs += run_experiments("trms-33-220", out, TR_EXPS[1:], {**over, "duration": TR_DURATION})
    return logs


def _check_recovery(res, truth: dict[str, float], unexcited: tuple[str, ...] = ()) -> None:  # type: ignore[no-untyped-def]
    for name, true in truth.items():
        row = res.row(name)
        assert row["status"] == "determined", (name, row)
        err = abs(row["value"] / true - 1.0)
        assert err <= TOL, f"{name}: identified {row['value']:.6g}, true {true:.6g} ({100 * err:.2f} %)"
    for name in unexcited:
        row = res.row(name)
        assert row["status"].startswith("not excited"), (name, row)
        assert row["value"] == row["prior"], f"{name} was invented: {row['value']} (prior {row['prior']})"


def test_recovery_ce150_within_tolerance_and_unexcited_flagged(ce_result) -> None:  # type: ignore[no-untyped-def]
    """Oracle: the twin's perturbed parameters. Every excited parameter is 'determined' and within 3 %; the
    ballast K_b, T_b (the ballast never moves in these experiments) are flagged 'not excited' and keep their prior
    values instead of an invented estimate."""
    _check_recovery(ce_result, _truth(CE150Params, CE_DELTA), ("K_b", "T_b"))
    assert ce_result.true_plant is not None  # the logs carry the simulated plant; the report shows it


def test_recovery_trms_within_tolerance(trms_logs: list[Path]) -> None:
    """Oracle: the TRMS twin's perturbed parameters (profile trms-33-220), recovered within 3 %."""
    res = identify(
        trms_logs, stages=("motors", "body", "joint"), free=TR_FREE, ga=SMALL_GA, use_polish=False, polish_nfev=60
    )
    _check_recovery(res, _truth(TRMSParams, TR_DELTA))


def test_held_out_experiment_is_predicted(ce_result) -> None:  # type: ignore[no-untyped-def]
    """Oracle: a log never fitted (ident-ce150-validate: both axes stepping, a ballast move). The identified model
    predicts both channels with fit >= 90 %, and better than the prior model does."""
    rows = {(f["channel"], f["model"]): f for f in ce_result.fits if f["experiment"] == "ident-ce150-validate"}
    assert "ident-ce150-validate" in ce_result.holdout
    for ch in ("psi", "phi"):
        assert rows[(ch, "identified")]["role"] == "held out"
        assert rows[(ch, "identified")]["fit"] >= 90.0, rows[(ch, "identified")]
        assert rows[(ch, "identified")]["nrmse"] < rows[(ch, "prior")]["nrmse"]
    assert all("ident-ce150-validate" not in s.experiments for s in ce_result.stages)


def test_params_file_is_accepted_by_the_twin_and_the_nominal_model(ce_result, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """Oracle: round trip. The written [plant] table loads into any CE 150 scenario; the twin and the controllers'
    nominal model then carry the identified values bit for bit; unexcited parameters are marked as such."""
    path = write_params(ce_result, tmp_path / "params.toml")
    table = read_plant_file(path)
    sc = load_scenario("paper-sim", {"plant": table})
    for name in ce_result.free:
        assert getattr(sc.plant, name) == getattr(ce_result.params, name)
    nom = sc.profile.nominal(sc.plant)
    assert nom.prop_a == (ce_result.params.a1, ce_result.params.a2)
    assert nom.inertia[0] == ce_result.params.a_psi
    text = path.read_text()
    assert "K_b = 0.003  # estimated: not excited" in text
    from ricsmc.studies.paper import _resolve, section_of

    _, resolved = _resolve([section_of("ce150")], 0.01, table)
    assert all(s.plant.a1 == ce_result.params.a1 for s in resolved.values())
    with pytest.raises(Exception, match="profile 'trms-33-220'"):
        _resolve([section_of("ce150")], 0.01, {"profile": "trms-33-220"})


def test_report_written(ce_result, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """Oracle: the report's content contract: every free parameter, the held-out experiment, figures."""
    from ricsmc.ident._report import write_report

    md, page = write_report(ce_result, tmp_path / "rep")
    text = md.read_text()
    for name in CE_FREE:
        assert f"`{name}`" in text
    assert "held out" in text and "not excited" in text
    assert (tmp_path / "rep" / "fit_ident-ce150-validate.png").is_file()
    assert page.read_text().startswith("<!doctype html>")


def test_scale_of_an_axis_is_invisible_and_flagged(ce_logs: list[Path]) -> None:
    """Oracle: angle-only data cannot see the torque scale of an axis. Multiplying a_psi, B_psi, C_psi, tau_g,
    m_l, k_G, a1, b1, K_b by c leaves the elevation trajectory unchanged (checked on the simulator); freeing
    tau_g with the others therefore leaves them not determined, and fixing tau_g (the anchor) narrows their
    half-widths by more than 100 times."""
    exp = load_experiment(next(p for p in ce_logs if "elevation" in p.name))
    blk = prepare_block(exp)
    rec = dataclasses.replace(CE150Params(), **_truth(CE150Params, CE_DELTA))
    scale = ("a_psi", "B_psi", "C_psi", "tau_g", "m_l", "k_G", "a1", "b1", "K_b")
    scaled = dataclasses.replace(rec, **{n: getattr(rec, n) * 1.7 for n in scale})
    assert np.max(np.abs(simulate_block(blk, rec)[:, 0] - simulate_block(blk, scaled)[:, 0])) < 1e-9
    blocks = {blk.name: blk}

    def conf(names: tuple[str, ...]):  # type: ignore[no-untyped-def]
        obj = Objective("ce150", rec, build_space(CE150Params, names, rec), (Term(blk.name, (1.0, 0.2)),), 1,
                        torque_scale("ce150", rec))  # fmt: skip
        with Evaluator(blocks) as ev:
            z = obj.space.to_z(obj.space.prior)
            r, G = jacobian(ev, obj, z, central=True)
        return confidence(obj.space, z, r, G)

    free = conf(scale[:-1])  # every elevation torque but K_b, idle here (the ballast never moves)
    assert all(s != "determined" for s in free.status), dict(zip(free.names, free.status, strict=True))
    anchored = conf(tuple(n for n in scale[:-1] if n != "tau_g"))
    for name in ("a_psi", "a1", "b1", "B_psi"):
        i, j = free.names.index(name), anchored.names.index(name)
        assert anchored.half95[j] * 100 < free.half95[i], name


def test_ga_is_deterministic_for_a_seed_on_every_backend(ce_logs: list[Path]) -> None:
    """Oracle: determinism. The same seed gives the same run in-process, on 2 worker processes and on a Dask
    cluster (bit for bit); another seed gives another run."""
    blk = prepare_block(load_experiment(next(p for p in ce_logs if "azimuth" in p.name)))
    rec = CE150Params()
    obj = Objective("ce150", rec, build_space(CE150Params, ("a2", "b2", "T2", "B_phi"), rec),
                    (Term(blk.name, (0.1, 1.0)),), 1, torque_scale("ce150", rec))  # fmt: skip
    z0 = obj.space.to_z(obj.space.prior)
    cfg = GAConfig(population=8, generations=3, seed=11)
    with Evaluator({blk.name: blk}) as ev:
        a = run_ga(ev, obj, z0, cfg)
        b = run_ga(ev, obj, z0, cfg)
        c = run_ga(ev, obj, z0, dataclasses.replace(cfg, seed=12))
    with Evaluator({blk.name: blk}, workers=2) as ev:
        d = run_ga(ev, obj, z0, cfg)
    distributed = pytest.importorskip("distributed")  # in the dev extra: a skip means a broken install
    with (
        distributed.LocalCluster(
            processes=False, n_workers=2, threads_per_worker=1, dashboard_address=":0", silence_logs=logging.ERROR
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        with Evaluator({blk.name: blk}, client=client) as ev:
            e = run_ga(ev, obj, z0, cfg)
            assert ev.backend.startswith("dask")
    assert a.history == b.history == d.history == e.history
    assert np.array_equal(a.z, b.z) and np.array_equal(a.z, d.z) and np.array_equal(a.z, e.z)
    assert c.history != a.history


def test_bounds_are_never_violated(ce_logs: list[Path]) -> None:
    """Oracle: invariant. Every candidate the GA, DE and the polish evaluate lies in the unit cube, hence (by the
    map) in the search box and the declared bounds; the priors sit at a declared bound to make the box one-sided."""
    exp = load_experiment(next(p for p in ce_logs if "azimuth" in p.name))
    seen: list[np.ndarray] = []
    prior = dataclasses.replace(CE150Params(), C_phi=0.01, B_phi=1.0)  # at their declared upper bounds
    identify([exp], stages=("body", "joint"), free=("B_phi", "C_phi", "a2"), prior=prior,
             ga=GAConfig(population=6, generations=3), polish_nfev=5, on_batch=seen.append)  # fmt: skip
    identify([exp], stages=("body",), free=("B_phi", "C_phi"), optimizer="de", prior=prior, polish_nfev=5,
             on_batch=seen.append)  # fmt: skip
    assert sum(len(z) for z in seen) > 20
    assert min(float(z.min()) for z in seen) >= 0.0 and max(float(z.max()) for z in seen) <= 1.0
    sp = build_space(CE150Params, ("B_phi", "C_phi"), prior)
    for i, name in enumerate(sp.names):
        lo, hi, _ = declared_bounds(CE150Params, name)
        assert lo <= sp.box_lo[i] < sp.box_hi[i] <= hi
    edges = sp.box_lo * (sp.box_hi / sp.box_lo) ** np.array([[0.0], [1.0]])  # the map at z = 0 and z = 1
    assert np.allclose(edges, [sp.box_lo, sp.box_hi]) and np.allclose(sp.box_hi, [1.0, 0.01])


def _rewrite(src: Path, dst: Path, fn) -> Path:  # type: ignore[no-untyped-def]
    table = pq.read_table(src)
    meta = table.schema.metadata
    table = fn(table)
    pq.write_table(table.replace_schema_metadata(meta), dst)
    return dst


def test_log_with_extra_timing_columns_is_read_unchanged(ce_logs: list[Path], tmp_path: Path) -> None:
    """Oracle: the real-time loop's log is the simulator's plus timing columns; extra columns are ignored, so the
    experiment and its cost are identical to those of the plain simulator log."""
    src = next(p for p in ce_logs if "azimuth" in p.name)
    n = pq.read_metadata(src).num_rows

    def add(t: pa.Table) -> pa.Table:
        rng = np.random.default_rng(0)
        for name, v in (("t_wall", np.arange(n) * 0.01 + 1e9), ("jitter_us", rng.normal(0, 30, n)),
                        ("deadline_miss", np.zeros(n, dtype=np.int8))):  # fmt: skip
            t = t.append_column(name, pa.array(v))
        return t

    rt = _rewrite(src, tmp_path / "rt.parquet", add)
    a, b = load_experiment(src), load_experiment(rt)
    for f in ("t", "u", "y", "ref", "x0"):
        assert np.array_equal(getattr(a, f), getattr(b, f))
    rec = CE150Params()
    obj = Objective("ce150", rec, build_space(CE150Params, ("a2", "T2"), rec), (Term(a.name, (0.1, 1.0)),), 1,
                    torque_scale("ce150", rec))  # fmt: skip
    z = obj.space.to_z(obj.space.prior)
    ra = residuals({a.name: prepare_block(a)}, obj, z)
    rb = residuals({b.name: prepare_block(b)}, obj, z)
    assert np.array_equal(ra, rb)


@pytest.mark.parametrize(
    "damage, message",
    [
        (lambda t: t.drop_columns(["psi_meas", "u2"]), r"missing column\(s\) u2, psi_meas"),
        (lambda t: t.slice(0, 5), r"too short: 5 rows"),
        (
            lambda t: t.set_column(
                t.column_names.index("u1"),
                "u1",
                pa.array(np.where(np.arange(t.num_rows) == 7, np.nan, t.column("u1").to_numpy())),
            ),
            r"column u1 has 1 non-finite value\(s\) \(NaN or inf\), the first at row 7",
        ),
    ],  # fmt: skip
    ids=["missing", "short", "nan"],
)
def test_bad_logs_fail_naming_file_and_problem(ce_logs: list[Path], tmp_path: Path, damage, message) -> None:  # type: ignore[no-untyped-def]
    """Oracle: the error contract: LogDataError naming the file and the problem."""
    bad = _rewrite(ce_logs[1], tmp_path / "bad.parquet", damage)
    with pytest.raises(LogDataError, match=rf"'{bad}': {message}"):
        load_experiment(bad)
    with pytest.raises(LogDataError, match="does not exist"):
        load_experiment(tmp_path / "nope.parquet")


def test_replay_kernel_reproduces_the_simulator(tmp_path: Path) -> None:
    """Oracle: cross-implementation. With the fit step equal to the scenario's Ts and as many RK4 substeps, the
    output-error kernel integrates the logged inputs exactly as the simulator did: the logged true angles agree to
    1e-9 rad (CE 150 and TRMS)."""
    from ricsmc.io.logs import write_log
    from ricsmc.sim.simulator import simulate

    for name in ("ident-ce150-reaction", "ident-trms-yaw"):
        sc = load_scenario(name, {"duration": 12.0})
        r = simulate(sc)
        exp = load_experiment(write_log(r, tmp_path / f"{name}.parquet"))
        blk = prepare_block(exp, fit_dt=sc.Ts)
        Y = simulate_block(blk, sc.plant, sc.substeps)
        assert np.max(np.abs(Y - r.angles[: len(Y)])) < 1e-9


def test_static_windows_satisfy_the_steady_state_equation(ce_logs: list[Path]) -> None:
    """Oracle: at a settled window tau1(u1) + K_b u3 cos(psi) = tau_g cos(psi) and tau2(u2) = K u1: with the true
    plant the static residuals (net torque / rotor torque at the limit) are below 2 % (windows settle to 0.3 deg/s,
    not exactly), and at least five of the
    eight held elevations settle."""
    exp = load_experiment(next(p for p in ce_logs if "static" in p.name))
    blk = prepare_block(exp)
    assert blk.windows.shape[0] >= 5
    rec = dataclasses.replace(CE150Params(), **_truth(CE150Params, CE_DELTA))
    obj = Objective("ce150", rec, build_space(CE150Params, ("a1",), rec), (Term(blk.name, (1.0, 1.0), True),), 1,
                    torque_scale("ce150", rec))  # fmt: skip
    r = residuals({blk.name: blk}, obj, obj.space.to_z(obj.space.prior))
    assert np.max(np.abs(r)) * math.sqrt(2.0 * blk.windows.shape[0]) < 0.02


def test_standard_experiments_avoid_the_stops_and_match_the_plans() -> None:
    """Oracle: invariant of the design. Every shipped ident-* scenario is in its profile's plan and vice versa; on
    the nominal twin the azimuth stays 20 deg inside its stops and, once lifted, the elevation never touches one."""
    from ricsmc.sim.simulator import simulate

    shipped = {n for n in list_scenarios() if n.startswith("ident-")}
    planned = {e.name for p in ("ce150", "trms-33-220") for e in get_plan(p).experiments}
    assert shipped == planned
    for name in sorted(shipped):
        sc = load_scenario(name)
        r = simulate(sc)
        (plo, phi_), (alo, ahi) = sc.profile.output_limits_deg(sc.plant)
        a = np.degrees(r.angles)
        assert alo + 20 < a[:, 1].min() and a[:, 1].max() < ahi - 20, name
        lifted = np.flatnonzero(a[:, 0] > plo + 0.5)
        if lifted.size:
            assert not r.stops[lifted[0] :].any(), f"{name} touches a stop after lift-off"


def test_cli_ident_writes_params_and_report_and_run_accepts_them(ce_logs: list[Path], tmp_path: Path) -> None:
    """Oracle: the CLI contract: exit 0, the parameter file and the report written; `ricsmc run --plant` simulates
    with the file's values; a missing log is exit 2 naming it."""
    runner = CliRunner()
    out = tmp_path / "p.toml"
    azi = [str(p) for p in ce_logs if "azimuth" in p.name]
    res = runner.invoke(app, ["ident", *azi, "--out", str(out), "--stage", "body", "--free", "B_phi,C_phi",
                              "--generations", "2", "--population", "6", "--workers", "1"])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert out.is_file() and (tmp_path / "p_report" / "report.html").is_file()
    table = read_plant_file(out)
    res = runner.invoke(app, ["run", "nominal", "--plant", str(out), "--set", "duration=0.1", "--out",
                              str(tmp_path / "runs")])  # fmt: skip
    assert res.exit_code == 0, res.output
    log = load_experiment(next((tmp_path / "runs").glob("*.parquet")))
    assert log.plant["B_phi"] == table["B_phi"]
    res = runner.invoke(app, ["ident", str(tmp_path / "missing.parquet"), "--out", str(out)])
    assert res.exit_code == 2 and "does not exist" in res.output
    res = runner.invoke(app, ["run", "nominal", "--plant", str(tmp_path / "missing.toml"), "--out", str(tmp_path)])
    assert res.exit_code == 2 and "--plant: plant file" in " ".join(res.output.split())


def test_search_space_maps_into_declared_bounds() -> None:
    """Oracle: the documented map. Log scale for positive priors (z = 1/2 is the geometric centre, the prior), a
    signed parameter linear around its prior, the declared range never left; to_z inverts to_theta."""
    rec = CE150Params()
    sp = build_space(CE150Params, ("a_psi", "K_b", "B_psi"), rec, span=3.0)
    assert np.allclose(sp.to_theta(np.full(3, 0.5))[[0, 2]], [rec.a_psi, rec.B_psi])
    assert sp.log.tolist() == [True, False, True]  # K_b is signed (declared lo -0.1): linear, p0 +- 2 |p0|
    assert np.allclose([sp.box_lo[1], sp.box_hi[1]], [rec.K_b - 2 * rec.K_b, rec.K_b + 2 * rec.K_b])
    z = np.array([0.0, 0.3, 1.0])
    assert np.allclose(sp.to_z(sp.to_theta(z)), z)
    prof = get_profile("ce150")
    assert prof.params_type is CE150Params


def test_identification_from_realtime_logs(trms_logs: list[Path], tmp_path: Path) -> None:
    """Oracle: a second path to the same data, then the twin's known parameters. The same TRMS experiments run
    through the real-time loop (``run_realtime``, twin backend, simulated clock) give logs whose inputs,
    measurements and initial state equal the simulator's bit for bit over the run (the real-time log goes on with
    the safe stop's ramp, rows the identification also fits); identification on the real-time logs then recovers
    the perturbed parameters within the stated tolerance."""
    from ricsmc.rt import SimClock, run_realtime

    over = {"plant": _truth(TRMSParams, TR_DELTA), "sensor": SENSOR}
    rt_logs = []
    for i, name in enumerate(TR_EXPS):
        sc = load_scenario(name, over if i == 0 else {**over, "duration": TR_DURATION})
        res = run_realtime(sc, "twin", out=tmp_path, clock=SimClock())
        assert res.status in ("ok", "degraded"), (name, res.status)
        rt_logs.append(tmp_path / f"{sc.name}__{res.controller}.parquet")
    by_name = {load_experiment(p).name: load_experiment(p) for p in trms_logs}
    for p in rt_logs:
        e = load_experiment(p)
        s = by_name[e.name]
        n = s.t.size
        assert e.t.size >= n
        np.testing.assert_array_equal(e.u[:n], s.u)
        np.testing.assert_array_equal(e.y[:n], s.y)
        np.testing.assert_array_equal(e.x0, s.x0)
        assert e.dt == s.dt and e.profile == s.profile == "trms-33-220"
    res = identify(
        rt_logs, stages=("motors", "body", "joint"), free=TR_FREE, ga=SMALL_GA, use_polish=False, polish_nfev=60
    )
    _check_recovery(res, _truth(TRMSParams, TR_DELTA))
