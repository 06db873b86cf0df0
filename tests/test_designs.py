"""Designs over the uncertainty box (ricsmc.sim.designs), the vertex map (ricsmc.report.vertices) and
``ricsmc mc --design`` (issue 14). Each test names its oracle in its docstring."""

from __future__ import annotations

import csv
import io
import itertools
import math
import shlex

import numpy as np
import pytest
from typer.testing import CliRunner

from ricsmc import ConfigError, load_scenario, simulate, simulate_many
from ricsmc.cli import app, parse_overrides
from ricsmc.report import vertices as V
from ricsmc.sim.designs import design_deltas, design_parameters, vertex_label, vertex_signs
from ricsmc.sim.ensemble import EnsembleResult

runner = CliRunner()
CE150_VERTEX = ("a_psi", "B_psi", "a_phi", "B_phi", "T1", "T2", "K")
TINY = ("a_psi", "T1")


# ------------------------------------------------------------------------------------------ the designs
@pytest.mark.parametrize("n", range(1, 8))
def test_vertex_signs_are_every_sign_pattern_once(n):
    """Oracle: itertools.product((-1, +1), repeat=n), the 2^n corners of [-1, 1]^n, and the documented bit rule
    (row v has + in column j iff bit j of v is set)."""
    s = vertex_signs(n)
    assert s.shape == (2**n, n)
    assert {tuple(r) for r in s} == set(itertools.product((-1.0, 1.0), repeat=n))  # distinct, all covered
    assert np.all(np.count_nonzero(s > 0, axis=0) == 2 ** (n - 1))  # each sign of each parameter half the time
    for v in range(2**n):
        assert [s[v, j] > 0 for j in range(n)] == [bool(v >> j & 1) for j in range(n)]
    assert np.array_equal(design_deltas("vertices", CE150_VERTEX[:n], 0.3), 0.3 * s)


def test_vertex_signs_refuse_an_empty_or_huge_set():
    """Oracle: the documented range 1..MAX_VERTEX_PARAMETERS (16), both ends included."""
    for n in (0, 17):
        with pytest.raises(ConfigError, match=r"1\.\.16 parameters"):
            vertex_signs(n)
    assert vertex_signs(16).shape == (2**16, 16)  # the upper end is allowed (a mutation survivor, issue 16)


def test_vertex_label_is_one_signed_name_per_parameter():
    """Oracle: the docstring's form, ``name+`` for a positive sign and ``name-`` for a negative one, in the
    order of the parameters; signs and names of different lengths are an error, not a silently shorter label."""
    assert vertex_label((1.0, -1.0, 0.3), ("a_psi", "B_psi", "T1")) == "a_psi+ B_psi- T1+"
    assert vertex_label((-0.3,), ("K",)) == "K-"
    with pytest.raises(ValueError):
        vertex_label((1.0, -1.0), ("a_psi", "B_psi", "T1"))


@pytest.mark.parametrize("n", [1, 7, 64])
def test_lhs_hits_each_stratum_once_per_parameter(n):
    """Oracle: the Latin-hypercube property: on each axis, the N equal strata of [-level, level] each hold
    exactly one of the N draws."""
    level = 0.3
    d = design_deltas("lhs", ("a", "b", "c"), level, n, seed=5)
    assert d.shape == (n, 3) and np.all(np.abs(d) <= level)
    strata = np.floor((d / level + 1.0) / 2.0 * n).astype(int)
    for j in range(3):
        assert sorted(strata[:, j]) == list(range(n))
    assert np.array_equal(d, design_deltas("lhs", ("a", "b", "c"), level, n, seed=5))  # deterministic per seed


def test_random_draws_lie_in_the_box_and_repeat_per_seed():
    """Oracle: the box |delta| <= level; the same seed gives the same draws, another seed other draws."""
    d = design_deltas("random", TINY, 0.2, 500, seed=3)
    assert d.shape == (500, 2) and np.all(np.abs(d) <= 0.2)
    assert d.min() < -0.19 and d.max() > 0.19  # spread over the box, not a corner
    assert np.array_equal(d, design_deltas("random", TINY, 0.2, 500, seed=3))
    assert not np.array_equal(d, design_deltas("random", TINY, 0.2, 500, seed=4))
    assert not np.array_equal(design_deltas("lhs", TINY, 0.2, 8, seed=3), design_deltas("lhs", TINY, 0.2, 8, seed=4))
    # random is not a Latin hypercube: 40 independent uniform draws hit each of 40 strata exactly once on both
    # axes with probability (40!/40^40)^2 < 1e-30 (a mutant that sent "random" to the LHS branch survived)
    r = design_deltas("random", TINY, 0.2, 40, seed=3)
    strata = np.floor((r / 0.2 + 1.0) / 2.0 * 40).astype(int)
    assert any(sorted(strata[:, j]) != list(range(40)) for j in range(2))


def test_design_parameters_defaults_and_errors():
    """Oracle: the profile's declared vertex parameters (issue 14: the seven of CE 150), the scenario's list for
    lhs / random, and one-line errors for unknown or repeated names."""
    sc = load_scenario("paper-sim")
    assert design_parameters(sc, "vertices") == CE150_VERTEX
    assert design_parameters(sc, "lhs") == tuple(sc.uncertainty.parameters)
    with pytest.raises(ConfigError, match="unknown parameter 'nope' for profile ce150"):
        design_parameters(sc, "vertices", ["a_psi", "nope"])
    with pytest.raises(ConfigError, match="each parameter once"):
        design_parameters(sc, "vertices", ["T1", "T1"])


# ------------------------------------------------------------------------------------------ a hand-built map
PASS = {"sliding_fraction": (0.99, 0.99), "stop_time": (0.0, 0.0), "hf_rms": (0.001, 0.0002), "iae": (1.0, 1.0),
        "max_abs_error": (0.1, 0.1)}  # fmt: skip
OTHER = ("ise", "itae", "rms_error", "overshoot", "settling_time", "ss_error", "control_tv", "control_energy",
         "sat_fraction")  # fmt: skip


def _ensemble(runs, params=TINY, design="vertices", scenario="paper-sim", deltas=None):
    """An EnsembleResult built by hand: ``runs`` is a list of (design row, status, {metric: (psi, phi)}), each
    metric missing from the dict taken from PASS; the noise seeds are 100, 101, ... within each row."""
    sc = load_scenario(scenario)
    n = len(runs)
    cols: dict[str, np.ndarray] = {
        "run": np.repeat(np.arange(n), 2),
        "seed": np.repeat([100 + sum(1 for r in runs[:i] if r[0] == runs[i][0]) for i in range(n)], 2),
        "axis": np.array(["psi", "phi"] * n, dtype=object),
        "status": np.repeat(np.array([r[1] for r in runs], dtype=object), 2),
        "message": np.repeat(np.array([f"run {i}" for i in range(n)], dtype=object), 2),
    }
    for m in OTHER:
        cols[m] = np.zeros(2 * n)
    for m in PASS:
        cols[m] = np.array([v for r in runs for v in {**PASS, **r[2]}[m]], dtype=np.float64)
    for j, p in enumerate(params):
        if deltas is None:  # a vertex: sign of bit j of the row times the level
            d = [sc.uncertainty.level * (1 if r[0] >> j & 1 else -1) for r in runs]
        else:
            d = [deltas[r[0]][j] for r in runs]
        cols[f"delta_{p}"] = np.repeat(np.array(d, dtype=np.float64), 2)
    cols["design_row"] = np.repeat(np.array([r[0] for r in runs]), 2)
    return EnsembleResult(sc, "ric-ismc-tuned", cols, design=design)


#: four vertices over (a_psi, T1), two noise seeds each; see the test below for what each row violates
MAP_RUNS = [
    (0, "ok", {"sliding_fraction": (0.98, 0.99), "hf_rms": (0.001, 0.0004)}),  # at the limits: passes
    (0, "ok", {"max_abs_error": (0.4, 0.1)}),
    (1, "ok", {"hf_rms": (0.001, 0.0003)}),
    (1, "ok", {"hf_rms": (0.0030, 0.0002)}),  # hf u1 > 0.0023
    (2, "degraded", {"sliding_fraction": (0.985, 0.95), "stop_time": (0.5, 0.5)}),  # phi out of band, a stop
    (2, "ok", {"sliding_fraction": (math.nan, 0.99), "iae": (1.0, 3.7)}),  # IAE phi > 3.6; NaN left out
    (3, "ok", {"hf_rms": (0.0050, 0.0002), "iae": (3.2, 1.0)}),  # hf u1, IAE psi > 3.0
    (3, "ok", {}),
]


def test_vertex_map_flags_exactly_the_violating_rows_and_names_the_worst():
    """Oracle: hand computation on MAP_RUNS against issue 14's CE 150 targets, each value the worst over the
    two noise seeds: failing rows per target, the worst row (ties: lowest row), pass per row, the labels."""
    vmap = V.vertex_map(_ensemble(MAP_RUNS))
    want = {  # key: (failing rows, worst row, worst value)
        "not_finished": ((), 0, 0.0),
        "sliding_fraction_psi": ((), 0, 0.98),
        "sliding_fraction_phi": ((2,), 2, 0.95),
        "stop_time": ((2,), 2, 0.5),
        "hf_rms_psi": ((1, 3), 3, 0.0050),
        "hf_rms_phi": ((), 0, 0.0004),
        "iae_psi": ((3,), 3, 3.2),
        "iae_phi": ((2,), 2, 3.7),
        "max_abs_error_psi": ((), 0, 0.4),  # not judged: shown with its worst row
        "max_abs_error_phi": ((), 0, 0.1),
    }
    got = {tr.target.key: (tr.failing, tr.worst_row, tr.worst_value()) for tr in vmap.results}
    assert got == want
    assert [tr.target.key for tr in vmap.results if not tr.target.judged] == ["max_abs_error_psi", "max_abs_error_phi"]
    assert vmap.passed == (True, False, False, False) and vmap.n_failing == 3
    assert [r["label"] for r in vmap.rows] == ["--", "+-", "-+", "++"]  # signs of a_psi, T1 (row v: bit j)
    assert vmap.label_head == "signs of a_psi T1"
    assert [r["status"] for r in vmap.rows] == ["ok", "ok", "degraded", "ok"]
    rows = list(csv.DictReader(io.StringIO(V.csv_text(V.map_rows(vmap)))))
    assert [r["failed"] for r in rows] == ["", "hf_rms_psi", "sliding_fraction_phi stop_time iae_phi",
                                           "hf_rms_psi iae_psi"]  # fmt: skip
    assert [r["pass"] for r in rows] == ["true", "false", "false", "false"]
    assert [(r["sign_a_psi"], r["sign_T1"]) for r in rows] == [("-1", "-1"), ("1", "-1"), ("-1", "1"), ("1", "1")]


def test_worst_over_noise_seeds_reduction():
    """Oracle: the documented rule, by hand: of a row's runs only the finished ones give values, NaN left out;
    the worst is the largest (smallest in-band fraction); the status is the worst (ok < degraded < not
    finished, the first such run) with its message; a metric with no value left is NaN."""
    runs = [
        (0, "ok", {"iae": (1.0, 0.5), "sliding_fraction": (0.99, 0.97), "stop_time": (0.0, 0.0)}),
        (0, "degraded", {"iae": (2.0, 0.4), "sliding_fraction": (math.nan, 0.995), "stop_time": (0.2, 0.2)}),
        (0, "diverged", {"iae": (9.0, 9.0), "sliding_fraction": (0.1, 0.1), "stop_time": (5.0, 5.0)}),
        (1, "error", {m: (math.nan, math.nan) for m in PASS}),
        (1, "diverged", {m: (math.nan, math.nan) for m in PASS}),
    ]
    r0, r1 = V.vertex_table(_ensemble(runs, params=("a_psi",)))
    assert (r0["iae_psi"], r0["iae_phi"]) == (2.0, 0.5)
    assert (r0["sliding_fraction_psi"], r0["sliding_fraction_phi"]) == (0.99, 0.97)
    assert r0["stop_time"] == 0.2
    assert (r0["status"], r0["message"], r0["n_seeds"], r0["not_finished"]) == ("diverged", "run 2", 3, 1)
    assert (r1["status"], r1["message"], r1["not_finished"]) == ("error", "run 3", 2)
    assert all(math.isnan(r1[k]) for k in ("iae_psi", "hf_rms_phi", "stop_time", "sliding_fraction_psi"))


def test_a_row_with_an_unfinished_run_fails_every_judged_target_and_is_the_worst():
    """Oracle: the documented rule: a row whose runs did not all finish fails every judged target even where its
    finished runs meet the limit, and ranks worst of all rows for every target."""
    runs = [(0, "ok", {"iae": (2.9, 1.0)}), (1, "ok", {"iae": (0.1, 1.0)}), (1, "crashed", {})]
    vmap = V.vertex_map(_ensemble(runs, params=("a_psi",)))
    assert vmap.passed == (True, False)
    for tr in vmap.judged:
        assert tr.failing == (1,) and tr.worst_row == 1, tr.target.key
    iae = next(tr for tr in vmap.results if tr.target.key == "iae_psi")
    assert iae.values == (2.9, 0.1)  # the value is still the finished run's


def test_nan_fails_a_judged_target():
    """Oracle: the documented rule "NaN fails": a law without a sliding band (NaN in-band fraction) fails it."""
    runs = [(0, "ok", {"sliding_fraction": (math.nan, math.nan)}), (1, "ok", {})]
    vmap = V.vertex_map(_ensemble(runs, params=("T1",)))
    band = [tr for tr in vmap.results if tr.target.metric == "sliding_fraction"]
    assert [tr.failing for tr in band] == [(0,), (0,)] and vmap.passed == (False, True)


def test_draw_rows_are_labelled_by_their_deltas():
    """Oracle: the table's delta columns, in % with a sign, in parameter order."""
    deltas = [(-0.123, 0.25), (0.031, -0.3)]
    vmap = V.vertex_map(_ensemble([(0, "ok", {}), (1, "ok", {})], design="lhs", deltas=deltas))
    assert [r["label"] for r in vmap.rows] == ["-12 +25", "+3 -30"]
    assert vmap.rows[0]["delta_a_psi"] == -0.123 and vmap.label_head == "deltas [%] of a_psi T1"


def test_targets_for_the_profiles():
    """Oracle: issue 14's CE 150 targets (in band >= 0.98, stop_time == 0, hf u1 <= 0.0023 and u2 <= 0.0004 MU,
    IAE 3.0 / 3.6 rad s); on the TRMS only "every run finished" and "no stop contact" are judged (documented)."""
    ce = {t.key: (t.op, t.limit) for t in V.targets_for("ce150").targets() if t.judged}
    assert ce == {"not_finished": ("<=", 0), "sliding_fraction_psi": (">=", 0.98),
                  "sliding_fraction_phi": (">=", 0.98), "stop_time": ("<=", 0.0), "hf_rms_psi": ("<=", 0.0023),
                  "hf_rms_phi": ("<=", 0.0004), "iae_psi": ("<=", 3.0), "iae_phi": ("<=", 3.6)}  # fmt: skip
    trms = [t.key for t in V.targets_for("trms-33-220").targets("V") if t.judged]
    assert trms == ["not_finished", "stop_time"]
    assert [t.unit for t in V.targets_for("trms-33-220").targets("V") if t.metric == "hf_rms"] == ["V", "V"]
    vmap = V.vertex_map(_ensemble([(0, "ok", {"iae": (50.0, 50.0)}), (1, "degraded", {})], params=("I1",),
                                  scenario="trms-paper-sim"))  # fmt: skip
    assert vmap.passed == (True, True)  # IAE not judged on the TRMS
    with pytest.raises(ConfigError, match="profile must be one of"):
        V.targets_for("nope")
    with pytest.raises(ConfigError, match=r"sliding_min must be in \[0, 1\]"):
        V.RobustTargets(sliding_min=1.5)


def test_renderers_are_well_formed_and_reproduce_the_worst_row():
    """Oracle: Markdown tables keep one cell per header (pipes in titles escaped); the HTML has one red cell
    per failing (row, target); the printed rerun command parses back (shlex, --set) into the row's plant."""
    vmap = V.vertex_map(_ensemble(MAP_RUNS))
    md = V.render_markdown(vmap)
    for block in md.split("\n\n"):
        lines = [x for x in block.splitlines() if x.startswith("|")]
        widths = {len(x.replace("\\|", "").split("|")) for x in lines}
        assert len(widths) <= 1, block
    assert "| 3 | `++` |" in md
    page = V.render_html(vmap)
    assert page.count('class="no"') == sum(len(tr.failing) for tr in vmap.results)
    cmd = next(x for x in md.splitlines() if x.startswith("- row 2 "))
    argv = shlex.split(cmd.split(": `", 1)[1].rstrip("`"))
    assert argv[:5] == ["ricsmc", "run", "paper-sim", "-c", "ric-ismc-tuned"]
    sets = [argv[i + 1] for i, a in enumerate(argv) if a == "--set"]
    unc = load_scenario("paper-sim", parse_overrides(sets)).uncertainty
    assert (unc.mode, unc.parameters, unc.deltas) == ("given", TINY, (-0.3, 0.3))  # row 2: a_psi -, T1 +


# ------------------------------------------------------------------------------------------ real runs
@pytest.fixture(scope="module")
def tiny_sweep():
    """The vertices of (a_psi, T1), 2 noise seeds, 1 s of paper-sim: run twice."""
    sc = load_scenario("paper-sim", {"duration": 1.0})
    return [simulate_many(sc, "ric-ismc-tuned", seeds=2, workers=1, design="vertices", design_parameters=TINY)
            for _ in range(2)]  # fmt: skip


def test_a_vertex_run_is_deterministic_per_seed(tiny_sweep):
    """Oracle: determinism: two simulate_many runs of the same design give identical columns (all but the wall
    times); rows outer, noise seeds inner; the delta columns are the design's signs times the level."""
    a, b = tiny_sweep
    assert set(a.columns) == set(b.columns)
    for k, col in a.columns.items():
        if k not in ("wall_time", "loop_time"):
            assert np.array_equal(col, b.columns[k], equal_nan=col.dtype.kind == "f"), k
    assert list(a.columns["design_row"][::2]) == [0, 0, 1, 1, 2, 2, 3, 3]
    assert list(a.seeds) == [8, 9] * 4  # paper-sim's seed is 8
    got = np.stack([a.column(f"delta_{p}", "psi")[::2] for p in TINY], axis=1)
    assert np.array_equal(got, 0.3 * vertex_signs(2))
    assert len(set(a.column("iae", "psi")[::2])) == 4  # the four plants differ


def test_the_rerun_command_reproduces_a_row(tiny_sweep):
    """Oracle: simulate() of the scenario with the map's --set arguments (plus the sweep's duration) and the noise
    seed gives the metrics of that row's run, bit for bit."""
    ens = tiny_sweep[0]
    vmap = V.vertex_map(ens)
    args = V.reproduce_args(vmap, 2)
    sets = [args[i + 1] for i in range(0, len(args), 2)] + ["duration=1.0"]
    res = simulate(load_scenario("paper-sim", parse_overrides(sets)), "ric-ismc-tuned", seed=9)
    run = 2 * 2 + 1  # row 2, second noise seed (9)
    for m in ("iae", "hf_rms", "max_abs_error"):
        assert res.metrics[0][m] == ens.column(m, "psi")[run], m


# ------------------------------------------------------------------------------------------ the CLI
def test_cli_vertex_design_writes_the_map(tmp_path):
    """Oracle: the CLI contract: exit 0 although rows fail (1 s: no period outside the 2 s after the step, so the
    in-band fraction is NaN, which fails); runs.parquet and vertices.csv / .md / .html written, the CSV being
    vertex_map of the table read back; --check turns the failing rows into exit 1."""
    base = ["mc", "paper-sim", "--design", "vertices", "--params", "a_psi,T1", "-c", "ric-ismc-tuned", "--set",
            "duration=1", "--workers", "1"]  # fmt: skip
    res = runner.invoke(app, [*base, "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert "label = signs of a_psi T1" in res.output and "0 of 4 rows meet every judged target" in res.output
    ens = EnsembleResult.read_parquet(tmp_path / "runs.parquet")
    assert ens.design == "vertices" and ens.n_runs == 4
    assert (tmp_path / "vertices.csv").read_text() == V.csv_text(V.map_rows(V.vertex_map(ens)))
    assert "Vertex map: paper-sim / ric-ismc-tuned" in (tmp_path / "vertices.html").read_text()
    assert "signs of a_psi T1" in (tmp_path / "vertices.md").read_text()
    chk = runner.invoke(app, [*base, "--out", str(tmp_path / "c"), "--check"])
    assert chk.exit_code == 1 and "check: 4 of 4 rows fail a judged target" in chk.output


def test_cli_lhs_design_with_noise_seeds(tmp_path):
    """Oracle: --runs N draws x --noise-seeds K seeds = N K runs, N rows in the map, K seeds per row."""
    res = runner.invoke(app, ["mc", "paper-sim", "--design", "lhs", "--runs", "3", "--noise-seeds", "2", "--params",
                              "a_psi,T1", "-c", "ric-ismc-tuned", "--set", "duration=1", "--workers", "1", "--out",
                              str(tmp_path)])  # fmt: skip
    assert res.exit_code == 0, res.output
    rows = list(csv.DictReader(io.StringIO((tmp_path / "vertices.csv").read_text())))
    assert len(rows) == 3 and {r["n_seeds"] for r in rows} == {"2"}
    assert EnsembleResult.read_parquet(tmp_path / "runs.parquet").n_runs == 6


def test_cli_vertex_design_on_the_trms(tmp_path):
    """Oracle: the same feature on the TRMS profile; its judged targets are "every run finished" and "no stop
    contact" (the other columns not judged)."""
    res = runner.invoke(app, ["mc", "trms-paper-sim", "--design", "vertices", "--params", "I1", "--set",
                              "duration=0.5", "--workers", "1", "--out", str(tmp_path)])  # fmt: skip
    assert res.exit_code == 0, res.output
    md = (tmp_path / "vertices.md").read_text()
    assert "| runs not finished <= 0 |" in md and "| stop <= 0 s |" in md and "| IAE psi | not judged |" in md


def test_cli_default_draws_match_the_library():
    """Oracle: ricsmc.sim.ensemble.DEFAULT_DRAWS (the CLI keeps a copy to start fast)."""
    from ricsmc.cli import mc
    from ricsmc.sim import ensemble

    assert mc.DEFAULT_DRAWS == ensemble.DEFAULT_DRAWS


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--design", "grid"], "--design must be one of vertices, lhs, random, got 'grid'"),
        (["--design", "vertices", "--runs", "5"], "--runs is the number of draws of --design lhs or random"),
        (["--design", "vertices", "-u", "worst"], "--uncertainty and --design are exclusive"),
        (["--params", "a_psi"], "--params needs --design (vertices, lhs, random)"),
        (["--noise-seeds", "2"], "--noise-seeds needs --design (vertices, lhs, random)"),
        (["--check"], "--check needs --design (vertices, lhs, random)"),
        (["--design", "vertices", "--params", "a_psi,nope"], "--params: unknown parameter 'nope' for profile ce150"),
        (["--design", "vertices", "--params", "a_psi,,T1"], "--params must be parameter names separated by commas"),
        (["--design", "lhs", "--params", "T1,T1"], "--params: each parameter once, got T1, T1"),
        (["--design", "vertices", "--noise-seeds", "0"], "--noise-seeds must be an integer in [1, 10000000], got 0"),
        (["--design", "lhs", "--runs", "0"], "--runs must be an integer in [1, 10000000], got 0"),
        (["--design", "lhs", "--runs", "100000", "--noise-seeds", "1000"],
         "--noise-seeds must be in [1, 100] with --runs 100000 (at most 10000000 runs), got 1000"),
        (["--design", "vertices", "--params", "a_psi,B_psi,C_psi,tau_g,m_l,k_G,a_phi,B_phi,C_phi,T1,a1,b1,T2,a2,b2,K,"
          "Tz"], "--params: a vertex design spans 1..16 parameters, got 17"),
        (["--design", "vertices", "--set", "uncertainty.level=0"], "--design needs a box: uncertainty.level must be"),
    ],
)  # fmt: skip
def test_cli_design_bad_input_exits_2_with_one_line(tmp_path, args, match):
    """Oracle: the CLI error contract: exit 2, one line naming the option and its allowed range, nothing run or
    written."""
    res = runner.invoke(app, ["mc", "paper-sim", "--out", str(tmp_path), *args])
    assert res.exit_code == 2, res.output
    assert res.output.strip().count("\n") == 0, res.output
    assert match in res.output
    assert not list(tmp_path.iterdir())
