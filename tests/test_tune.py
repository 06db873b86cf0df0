"""Tests of the gain search (ricsmc.tune). Each test names its oracle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ricsmc import ConfigError
from ricsmc.laws import get_law
from ricsmc.tune import TuneSettings, candidate_config, decode, encode, tune


def test_unit_cube_map_is_a_bijection_onto_the_declared_bounds():
    """Oracle: inverse functions. decode(encode(v)) = v inside the bounds; the cube's corners map to the bounds
    (geometrically on a log scale); values outside the bounds are clipped."""
    tun = get_law("ric-ismc-aware").tunable
    lo = np.array([t.lo for t in tun])
    hi = np.array([t.hi for t in tun])
    np.testing.assert_allclose(decode(np.zeros(len(tun)), tun), lo, rtol=1e-12)
    np.testing.assert_allclose(decode(np.ones(len(tun)), tun), hi, rtol=1e-12)
    np.testing.assert_allclose(decode(np.full(len(tun), 0.5), tun), np.sqrt(lo * hi), rtol=1e-12)
    v = np.sqrt(lo * hi) * 1.1
    np.testing.assert_allclose(decode(encode(v, tun), tun), v, rtol=1e-12)
    np.testing.assert_allclose(decode(encode(hi * 10, tun), tun), hi, rtol=1e-12)


def test_candidate_config_sets_only_the_tunable_elements():
    """Oracle: the documented rounding to 4 significant digits, elementwise on the pairs; other keys kept."""
    base = {
        "kind": "dob-smc",
        "Lambda": [1.0, 2.0],
        "lambda2": [0.1, 0.2],
        "boundary_layer": [0.3, 0.4],
        "q_bandwidth": [5.0, 5.0],
        "velocity_cutoff": [40.0, 40.0],
        "lead_tc": [0.05, 0.1],
        "lead_stages": [2, 1],
    }
    tun = get_law("dob-smc").tunable
    cfg = candidate_config(base, tun, [1.234567] * len(tun))
    assert cfg["Lambda"] == [1.235, 1.235] and cfg["lead_stages"] == [2, 1] and base["Lambda"] == [1.0, 2.0]


SMALL = TuneSettings(scenarios=("nominal",), seeds=(0,), budget=4, popsize=2, seed=5, reference=None)


@pytest.fixture(scope="module")
def small_runs():
    over = {"duration": 6.0, "reference": {"psi": {"times": [0.0, 1.0, 30.0]}, "phi": {"times": [0.0, 1.0, 30.0]}}}
    return tune("ric-ismc-aware", SMALL, scenario_overrides=over, workers=1), tune(
        "ric-ismc-aware", SMALL, scenario_overrides=over, workers=1
    )


def test_tuning_is_deterministic_and_never_worse_than_the_start(small_runs):
    """Oracles: determinism (the same settings give the same history) and the documented guarantee (the best of
    all evaluations, the start included); the budget is respected; normalised by itself (reference None) the
    start's cost is 2 axes x (1 + w_hf) plus its non-negative penalties."""
    a, b = small_runs
    assert [h["cost"] for h in a.history] == [h["cost"] for h in b.history]
    assert a.best == b.best
    assert a.cost_best <= a.cost_start
    assert a.cost_start >= 2 * (1 + SMALL.w_hf) - 1e-12
    assert len(a.history) - 1 == SMALL.budget
    assert a.cost_best == min(h["cost"] for h in a.history)
    assert "ric-ismc-aware-tuned" in a.preset_toml("ric-ismc-aware-tuned")


def test_bad_settings_name_the_field():
    with pytest.raises(ConfigError, match=r"tune: budget must be in \[1, 100000\]"):
        tune("ric-ismc-aware", TuneSettings(budget=0))
    with pytest.raises(ConfigError, match="declares no tunable gains"):
        tune("open-loop", TuneSettings(scenarios=("nominal",), seeds=(0,), budget=1))


def test_scenarios_of_two_plant_profiles_are_refused():
    """Oracle: one gain set has one plant's units (MU on the CE 150, V on the TRMS): mixing profiles is a
    ConfigError naming both, before any evaluation."""
    with pytest.raises(ConfigError, match=r"plant profiles ce150, trms-33-220"):
        tune("ric-ismc-tuned", TuneSettings(scenarios=("paper-sim", "trms-paper-sim"), seeds=(0,), budget=2))


def test_cli_seed_ranges_are_bounded():
    """Oracle: the documented range of --seeds (1..100000 seeds): a huge range is one line, exit 2 (it used to
    build the whole range in memory first)."""
    from typer.testing import CliRunner

    from ricsmc.cli import app

    res = CliRunner().invoke(app, ["tune", "ric-ismc-tuned", "--seeds", "0..100000000000"])
    assert res.exit_code == 2 and "allowed 1..100000" in res.output


# ------------------------------------------------------------------------------------------ worst-case tuning
def test_robust_aggregators_match_a_direct_numpy_computation():
    """Oracles, on a hand-made cost vector: max = np.max; the empirical q-quantile = the order statistic
    sort(c)[ceil(q n) - 1] (and numpy's inverted-CDF quantile); CVaR_alpha = the mean of the worst alpha n
    costs when alpha n is whole, and in general the Rockafellar-Uryasev minimum min_t t + mean((c - t)+) / alpha
    (attained at a sample point, so the minimum over the samples is exact)."""
    from ricsmc.tune import aggregate

    c = np.array([3.0, 0.5, 7.25, 2.0, 9.5, 1.0, 4.0, 6.0, 0.25, 5.5])
    n = len(c)
    assert aggregate(c, "max") == np.max(c)
    assert aggregate(c, "median") == np.median(c)
    for q in (0.05, 0.1, 0.5, 0.85, 0.9, 0.95, 1.0):
        expect = np.sort(c)[math.ceil(q * n - 1e-12) - 1]
        assert aggregate(c, "quantile", quantile=q) == expect == np.quantile(c, q, method="inverted_cdf")
    for k in (1, 2, 3, 5, 10):
        assert aggregate(c, "cvar", cvar_alpha=k / n) == pytest.approx(np.mean(np.sort(c)[-k:]), rel=1e-14)
    for alpha in (0.05, 0.15, 0.25, 0.33, 0.5, 0.77, 1.0):
        ru = min(t + np.mean(np.maximum(c - t, 0.0)) / alpha for t in c)
        assert aggregate(c, "cvar", cvar_alpha=alpha) == pytest.approx(ru, rel=1e-12)
    assert aggregate(c, "cvar", cvar_alpha=1.0) == pytest.approx(np.mean(c), rel=1e-14)
    assert aggregate(np.append(c, np.inf), "max") == np.inf
    with pytest.raises(ConfigError, match=r"quantile must be in \(0, 1\]"):
        aggregate(c, "quantile", quantile=0.0)


def _metric_rows(**cols):
    """(n, 2, K) metrics, NaN but for the given keys (each an (n, 2) array)."""
    from ricsmc.metrics import METRIC_KEYS

    n = len(next(iter(cols.values())))
    m = np.full((n, 2, len(METRIC_KEYS)), np.nan)
    for key, v in cols.items():
        m[:, :, METRIC_KEYS.index(key)] = v
    return m


def test_per_row_cost_is_the_documented_formula_by_hand():
    """Oracle: the module docstring's c_r evaluated by hand on two rows: a finished one (IAE and hf ratios to
    the same row's reference, the hf-cap hinge, the sliding shortfall against 0.98, one unsettled axis) and
    one that did not finish (w_fail on top of the larger of its own terms, its stop contact and two unsettled
    axes, and the finished row's cost); then the issue-14 target hinges; no finished row: inf."""
    from ricsmc.tune import ISSUE14_TARGETS, row_costs

    m = _metric_rows(iae=[[2.0, 3.0], [np.nan, np.nan]], hf_rms=[[0.2, 0.1], [np.nan, np.nan]],
                     stop_time=[[0.0, 0.0], [0.5, 0.5]], sliding_fraction=[[0.97, 0.99], [np.nan, np.nan]],
                     ss_error=[[0.001, 0.1], [np.nan, np.nan]])  # fmt: skip
    ok = np.array([1.0, 0.0])
    iae0 = np.array([[1.0, 1.0], [1.0, 1.0]])
    hf0 = np.array([[0.1, 0.1], [0.1, 0.1]])
    st = TuneSettings(objective="max")
    row0 = (2 + 1 * 2 + 5 * (2 - 1 / 3)) + (3 + 1 * 1 + 5 * (1 - 1 / 3)) + 10 * (0.98 - 0.97) + 2 * 1
    own1 = 10 * 1 + 2 * 2  # stop contact, two unsettled axes; its NaN ratios count 0
    assert own1 < row0
    np.testing.assert_allclose(row_costs(m, ok, iae0, hf0, st), [row0, 10 + row0], rtol=1e-12)
    assert list(row_costs(m, np.zeros(2), iae0, hf0, st)) == [np.inf, np.inf]
    st_t = TuneSettings(objective="max", targets=ISSUE14_TARGETS, w_target=3.0)
    hinge0 = (0.2 / 0.0023 - 1) + (0.1 / 0.0004 - 1) + (1 - 0.97 / 0.98)  # IAE 2, 3 within 3.0, 3.6
    row0_t = row0 + 3 * hinge0
    np.testing.assert_allclose(row_costs(m, ok, iae0, hf0, st_t), [row0_t, 10 + row0_t], rtol=1e-12)
    cheap = _metric_rows(iae=[[0.1, 0.1], [np.nan, np.nan]], hf_rms=[[0.01, 0.01], [np.nan, np.nan]],
                         stop_time=[[0.0, 0.0], [0.5, 0.5]], sliding_fraction=[[0.99, 0.99], [np.nan, np.nan]],
                         ss_error=[[0.001, 0.001], [np.nan, np.nan]])  # fmt: skip
    row0_c = 0.1 + 0.1 + 1 * (0.1 + 0.1)  # ratios only: hf below the cap, in band, settled
    assert own1 > row0_c  # here the failed row's own terms decide
    np.testing.assert_allclose(row_costs(cheap, ok, iae0, hf0, st), [row0_c, 10 + own1], rtol=1e-12)
    assert list(ISSUE14_TARGETS.met(m, ok)) == [False, False]


def test_tuning_and_held_out_sets_are_disjoint_and_cover_every_vertex():
    """Oracles: set algebra on the 2^7 vertices of the CE 150's box: tuning and held-out vertices are disjoint
    and their union is every vertex (64 + 64 at tune_fraction 0.5); no (plant, noise seed) pair is in both the
    tuning rows and the held-out rows; the held-out draws are other plants than the tuning draws; the seeds
    must be disjoint (a ConfigError naming both)."""
    from ricsmc.scenario import load_scenario
    from ricsmc.tune import case_sets

    sc = load_scenario("paper-sim")
    st = TuneSettings(design="vertices+random", tune_draws=5, holdout_draws=7, seeds=(0, 1), holdout_seeds=(1000, 1001))
    cs = case_sets(st, sc)
    assert cs.params == ("a_psi", "B_psi", "a_phi", "B_phi", "T1", "T2", "K")
    assert len(cs.tune_vertices) == len(cs.held_vertices) == 64
    assert set(cs.tune_vertices).isdisjoint(cs.held_vertices)
    assert set(cs.tune_vertices) | set(cs.held_vertices) == set(range(128))
    tune_deltas, tune_labels = cs.tuning_plants()
    check_deltas, check_labels, held = cs.check_plants()
    assert len(tune_deltas) == 64 + 5 and len(check_deltas) == 128 + 7 and held.sum() == 64 + 7
    assert np.all(np.abs(np.abs(cs.vertices) - 0.3) < 1e-12)
    tune_pairs = {(tuple(np.round(d, 12)), s) for d in tune_deltas for s in st.seeds}
    held_pairs = {(tuple(np.round(d, 12)), s) for d in check_deltas[held] for s in st.holdout_seeds}
    assert len(tune_pairs) == 69 * 2 and len(held_pairs) == 71 * 2 and tune_pairs.isdisjoint(held_pairs)
    tune_plants = {p for p, _ in tune_pairs}
    assert tune_plants.isdisjoint({p for p, _ in held_pairs})  # not even with other seeds
    assert all(lab.split()[0] == f"v{v}" for lab, v in zip(tune_labels, cs.tune_vertices, strict=False))
    with pytest.raises(ConfigError, match="holdout_seeds must be disjoint from the tuning seeds; both hold 1"):
        TuneSettings(design="vertices+random", seeds=(0, 1), holdout_seeds=(1, 2)).check()


def test_vertex_split_and_draws_are_deterministic_per_seed():
    """Oracle: determinism: the same split seed gives the same split and draws; another seed another split
    (of 128 vertices) and other draws; tune_fraction rounds to the nearest count; with no design every vertex
    is held out (the tuner saw random draws only)."""
    from ricsmc.scenario import load_scenario
    from ricsmc.tune import case_sets, split_vertices

    assert split_vertices(128, 0.5, 3) == split_vertices(128, 0.5, 3)
    assert split_vertices(128, 0.5, 3) != split_vertices(128, 0.5, 4)
    assert [len(split_vertices(8, f, 0)[0]) for f in (0.0, 0.1, 0.25, 0.5, 0.8, 1.0)] == [0, 1, 2, 4, 6, 8]
    sc = load_scenario("paper-sim")
    a = case_sets(TuneSettings(design="vertices+random", holdout_draws=3, split_seed=2), sc)
    b = case_sets(TuneSettings(design="vertices+random", holdout_draws=3, split_seed=2), sc)
    c = case_sets(TuneSettings(design="vertices+random", holdout_draws=3, split_seed=5), sc)
    assert a.tune_vertices == b.tune_vertices and np.array_equal(a.tune_draws, b.tune_draws)
    assert np.array_equal(a.holdout_draws, b.holdout_draws) and not np.array_equal(a.tune_draws[:3], a.holdout_draws)
    assert a.tune_vertices != c.tune_vertices and not np.array_equal(a.tune_draws, c.tune_draws)
    none = case_sets(TuneSettings(holdout_draws=2), sc)
    assert none.tune_vertices == () and none.held_vertices == tuple(range(128)) and len(none.tune_draws) == 0


SHORT = {"duration": 4.0, "reference": {"psi": {"times": [0.0, 0.5, 30.0]}, "phi": {"times": [0.0, 0.5, 30.0]}}}


def _run_metrics(cfg, seeds, draws=None, params=None):
    """(n, 2, K) metrics and finished flags of ``cfg`` on the nominal scenario of SHORT, run by run_chunk."""
    from ricsmc.scenario import load_scenario, scenario_from_dict
    from ricsmc.sim._ensemble_workers import Spec, run_chunk

    data = load_scenario("nominal", SHORT).to_dict()
    data["controllers"] = {**data["controllers"], "c": cfg}
    data["uncertainty"] = {**data["uncertainty"], "mode": "random"}
    sc = scenario_from_dict(data)
    spec = Spec(sc, "c", sc.n_periods, params or tuple(sc.uncertainty.parameters), None, None, draws)
    recs = run_chunk(spec, tuple(enumerate(seeds)))
    return np.stack([r.metrics for r in recs]), np.array([r.status in ("ok", "degraded") for r in recs])


def test_median_objective_reproduces_the_documented_cost():
    """Oracle: the module docstring's median cost computed here with numpy from runs of run_chunk (the start
    normalised by itself, reference None, three seeds), for the start and every candidate; "median" is the
    default and its sliding target 0.9. (Bit-identity with the committed tuner was checked on its history.)"""
    from ricsmc.metrics import METRIC_KEYS

    st = TuneSettings(scenarios=("nominal",), seeds=(0, 1, 2), budget=2, popsize=2, seed=3, reference=None)
    assert TuneSettings().objective == "median" and TuneSettings().design is None
    assert st.slide_target_value == 0.9 and not st.evaluates_holdout
    res = tune("ric-ismc-aware", st, scenario_overrides=SHORT, workers=1)
    col = METRIC_KEYS.index
    m0, _ = _run_metrics(res.start, st.seeds)
    iae0, hf0 = np.median(m0[:, :, col("iae")], axis=0), np.median(m0[:, :, col("hf_rms")], axis=0)

    def documented(m, ok):
        iae, hf = np.median(m[:, :, col("iae")], axis=0), np.median(m[:, :, col("hf_rms")], axis=0)
        slide = np.median(m[:, :, col("sliding_fraction")], axis=0)
        return (np.sum(iae / iae0) + st.w_hf * np.sum(hf / hf0) + st.w_hf_cap * np.sum(np.maximum(0, hf / hf0 - 1 / 3))
                + st.w_fail * np.sum(~ok) + st.w_stop * np.mean(m[:, 0, col("stop_time")] > 0)
                + st.w_slide * np.sum(np.maximum(0, 0.9 - slide))
                + st.w_settle * np.sum(np.mean(m[:, :, col("ss_error")] > math.radians(1), axis=0)))  # fmt: skip

    assert len(res.history) == 3 and res.holdout is None
    for h in res.history:
        m, ok = _run_metrics(h["config"], st.seeds)
        assert h["cost"] == pytest.approx(documented(m, ok), rel=1e-12, abs=1e-12)


def test_worst_case_tune_runs_end_to_end_and_writes_the_holdout_table(tmp_path):
    """Oracles: the robust objective's definition (the start's cost is the max over the tuning rows, vertices
    and draws x seeds, of row_costs normalised by the reference on the same rows, recomputed here from
    run_chunk), the documented guarantee cost_best <= cost_start, and the row counts of the held-out
    evaluation (held-out vertices + held-out draws, and every vertex, x the held-out seeds)."""
    import json

    from ricsmc._config import to_dict
    from ricsmc.scenario import load_scenario
    from ricsmc.sim.designs import design_uncertainties
    from ricsmc.tune import ISSUE14_TARGETS, aggregate, case_sets, row_costs, write_outputs

    st = TuneSettings(scenarios=("nominal",), seeds=(0,), budget=2, popsize=2, seed=5, objective="max",
                      design="vertices+random", design_parameters=("a_psi", "T1"), tune_draws=1, holdout_draws=1,
                      holdout_seeds=(7, 8), targets=ISSUE14_TARGETS)  # fmt: skip
    res = tune("ric-ismc-aware", st, scenario_overrides=SHORT, workers=1)
    assert res.cost_best <= res.cost_start and len(res.history) == 3
    sc = load_scenario("nominal", SHORT)
    cs = case_sets(st, sc)
    deltas, _ = cs.tuning_plants()
    draws = design_uncertainties(sc, deltas, cs.params)
    m, ok = _run_metrics(res.start, (0,) * len(draws), draws, cs.params)
    mr, _ = _run_metrics(to_dict(sc.controller_config("ric-ismc-retuned")), (0,) * len(draws), draws, cs.params)
    from ricsmc.metrics import METRIC_KEYS

    c = row_costs(m, ok, mr[:, :, METRIC_KEYS.index("iae")], mr[:, :, METRIC_KEYS.index("hf_rms")], st)
    assert len(c) == 2 + 1 and res.cost_start == aggregate(c, "max") == np.max(c)
    h = res.holdout
    assert h is not None and h["tuning"]["vertices"] == list(cs.tune_vertices)
    by = {(r["set"], r["config"]): r for r in h["results"]}
    assert by[("held-out", "start")]["rows"] == (2 + 1) * 2 and by[("all vertices", "start")]["rows"] == 4 * 2
    assert 0 <= by[("all vertices", "start")]["meet_targets"] <= 8
    paths = write_outputs(res, tmp_path)
    table = paths["holdout"].read_text()
    assert "| nominal | held-out | start | 6 |" in table and "| nominal | all vertices | start | 8 |" in table
    assert json.loads(paths["json"].read_text())["holdout"]["held_out"]["seeds"] == [7, 8]
    preset = paths["preset"].read_text()
    assert "# objective: max over the rows" in preset and "# held out: 2 vertices + 1 random draw" in preset


def test_cli_worst_case_options_and_their_errors(tmp_path):
    """Oracles: the documented option syntax (a tiny worst-case tune through the CLI writes holdout.md) and the
    documented ranges: each bad value is one line naming the option and its range, exit 2, before any run."""
    from typer.testing import CliRunner

    from ricsmc.cli import app

    base = ["tune", "ric-ismc-aware", "nominal", "-w", "1"]
    for args, msg in ((["--objective", "quantile:1.5"], "--objective quantile:X needs X in (0, 1]"),
                      (["--objective", "worst"], "--objective must be median, max, quantile:Q or cvar:A"),
                      (["--tune-fraction", "2"], "--tune-fraction must be in [0, 1], got 2.0"),
                      (["--design", "lhs"], "--design must be none or vertices+random"),
                      (["--design", "vertices+random", "--holdout-seeds", "0..3"],
                       "--holdout-seeds must be disjoint from the tuning seeds; both hold 0, 1, 2, 3"),
                      (["--targets", "iae=3"], "--targets iae= needs two limits A/B")):  # fmt: skip
        r = CliRunner().invoke(app, base + args)
        assert r.exit_code == 2 and msg in r.output, (args, r.output)
        assert len(r.output.strip().splitlines()) == 1
    over = ["--set", "duration=4", "--set", "reference.psi.times=[0.0,0.5,30.0]",
            "--set", "reference.phi.times=[0.0,0.5,30.0]"]  # fmt: skip
    args = ["--seeds", "0", "--budget", "2", "--popsize", "2", "--reference", "start", "--objective", "cvar:0.5",
            "--design", "vertices+random", "--design-parameters", "a_psi,T1", "--tune-draws", "1",
            "--holdout-draws", "1", "--holdout-seeds", "7", "--targets", "issue14", "-o", str(tmp_path)]  # fmt: skip
    r = CliRunner().invoke(app, base + over + args)
    assert r.exit_code == 0, r.output
    assert (tmp_path / "holdout.md").is_file() and "| nominal | held-out | start | 3 |" in r.output
