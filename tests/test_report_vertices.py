"""The study report judged at the worst vertex of the uncertainty box as well as by the median over random draws
(issue 14, "Fair verdicts"). Oracles: hand computation on made-up ensembles whose worst vertices and medians are
known by construction, the vertex label from the documented bit rule (row v: + where bit j of v is set), and the
files of a small study read back with numpy."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from ricsmc.metrics import METRIC_KEYS
from ricsmc.report.claims import FAIR_COLUMNS, fair_rows, fair_summary, vertex_robust_rows
from ricsmc.report.inputs import Section
from ricsmc.report.verdicts import compare_worst
from ricsmc.scenario import load_scenario
from ricsmc.sim.ensemble import EnsembleResult

RIC, DOB = "ric-ismc-tuned", "dob-smc-tuned"
SECTION = Section(name="t", title="test", profile="ce150", configs={"tuned": (RIC, DOB)}, scenarios=("paper-sim",),
                  ensembles=("paper-sim",), sim="paper-sim")  # fmt: skip
PARAMS = ("a_psi", "T1")  # 2 parameters: 4 vertices, labels by the bit rule: row 0 "--", 1 "+-", 2 "-+", 3 "++"
LABELS = ("--", "+-", "-+", "++")
N_DRAWS = 8


def _ens(controller: str, values: dict[str, tuple[list[float], list[float]]], *, vertices: bool,
         status: list[str] | None = None) -> EnsembleResult:  # fmt: skip
    """A made-up ensemble on paper-sim: 4 vertex runs (design "vertices" over PARAMS, one noise seed) or N_DRAWS
    random draws. Every metric is 1.0 on both axes, ss_error 1e-3 rad (settled), stop_time 0, unless ``values``
    sets (psi, phi) per run."""
    n = len(LABELS) if vertices else N_DRAWS
    st = status or ["ok"] * n
    cols: dict[str, np.ndarray] = {
        "run": np.repeat(np.arange(n), 2), "seed": np.repeat(np.full(n, 8) if vertices else 100 + np.arange(n), 2),
        "axis": np.array(["psi", "phi"] * n, dtype=object), "status": np.repeat(np.array(st, dtype=object), 2),
        "message": np.array([""] * 2 * n, dtype=object),
    }  # fmt: skip
    defaults = {"ss_error": 1e-3, "stop_time": 0.0}
    for k in METRIC_KEYS:
        psi, phi = values.get(k, ([defaults.get(k, 1.0)] * n,) * 2)
        cols[k] = np.column_stack([psi, phi]).ravel().astype(np.float64)
    if vertices:
        for j, p in enumerate(PARAMS):
            cols[f"delta_{p}"] = np.repeat([0.3 if (v >> j) & 1 else -0.3 for v in range(n)], 2)
        cols["design_row"] = np.repeat(np.arange(n), 2)
    else:
        for p in PARAMS:
            cols[f"delta_{p}"] = np.zeros(2 * n)
    return EnsembleResult(load_scenario("paper-sim"), controller, cols, design="vertices" if vertices else "")


def _same(v: float, n: int) -> list[float]:
    return [v] * n


# per vertex (RIC, DOB): IAE psi worst 5.0 at -+ (RIC) vs 3.2 at +- (DOB); IAE phi 1.2 at ++ vs 2.5 at +-;
# in band psi 0.80 at +- vs 0.995 at -- (all equal: the lowest row); stop 0.5 s at +- (RIC) vs none
RIC_VX = {"iae": ([1.0, 2.0, 5.0, 1.5], [1.0, 1.0, 1.0, 1.2]), "sliding_fraction": ([0.99, 0.80, 0.99, 0.99],
          _same(0.99, 4)), "stop_time": ([0.0, 0.5, 0.0, 0.0], [0.0, 0.5, 0.0, 0.0])}  # fmt: skip
DOB_VX = {"iae": ([3.0, 3.2, 3.1, 2.9], [2.0, 2.5, 2.0, 2.0]), "sliding_fraction": (_same(0.995, 4), _same(0.99, 4))}
# over the draws the RIC-ISMC's IAE is 1.0 on both axes, the DOB-SMC's 2.0: the median favours the RIC-ISMC
RIC_DRAWS = {"iae": (_same(1.0, N_DRAWS), _same(1.0, N_DRAWS))}
DOB_DRAWS = {"iae": (_same(2.0, N_DRAWS), _same(2.0, N_DRAWS))}


def _fair(ric_vx=RIC_VX, dob_vx=DOB_VX, dob_status=None):  # noqa: ANN001, ANN202
    vertices = {("paper-sim", RIC): _ens(RIC, ric_vx, vertices=True),
                ("paper-sim", DOB): _ens(DOB, dob_vx, vertices=True, status=dob_status)}  # fmt: skip
    tables = {("paper-sim", RIC): _ens(RIC, RIC_DRAWS, vertices=False),
              ("paper-sim", DOB): _ens(DOB, DOB_DRAWS, vertices=False)}  # fmt: skip
    rows = fair_rows(vertices, tables, SECTION)
    return {(r["metric"], r["axis"]): r for r in rows}, rows, vertices


def test_compare_worst_takes_each_sides_worst_and_a_margin_on_the_baselines_worst() -> None:
    """Oracle: hand computation. Worst of [1, 3, 2] is 3 (row 1), of [2, 2.5] 2.5 (row 1); margin 5 % of 2.5 =
    0.125: 3 > 2.625, so B's worst is better ("no"), and swapped "yes". 2.6 vs 2.5 lies within the margin: tie.
    Where a higher value is better the worst is the smallest; NaN (no value) and inf (did not finish) are the
    worst of all, and two such worsts tie."""
    c = compare_worst([1.0, 3.0, 2.0], [2.0, 2.5])
    assert (c.worst_a, c.row_a, c.worst_b, c.row_b, c.margin, c.verdict) == (3.0, 1, 2.5, 1, pytest.approx(0.125), "no")
    assert compare_worst([2.0, 2.5], [1.0, 3.0, 2.0]).verdict == "yes"
    assert compare_worst([2.6], [2.5]).verdict == "tie"
    h = compare_worst([0.99, 0.80], [0.995, 0.99], lower_is_better=False)
    assert (h.worst_a, h.row_a, h.worst_b, h.row_b, h.verdict) == (0.80, 1, 0.99, 1, "no")
    assert compare_worst([1.0, math.nan], [9.0]).verdict == "no"
    assert compare_worst([1.0, math.inf], [math.nan]).verdict == "tie"
    assert compare_worst([0.0], [0.0]).verdict == "tie"  # no stop contact on either side
    assert compare_worst([0.0], [0.001]).verdict == "yes"  # any stop contact is worse than none


def test_the_worst_vertex_verdict_picks_the_smaller_worst_and_says_when_the_median_disagrees() -> None:
    """Oracle: the worst values and vertices above by construction. IAE psi: the median over the draws favours
    the RIC-ISMC (1.0 vs 2.0 on every draw), the worst vertex the DOB-SMC (5.0 at -+ vs 3.2 at +-): reported as
    the baseline being the more robust one, the median saying otherwise. IAE phi: both favour the RIC-ISMC."""
    by, rows, _ = _fair()
    assert [(r["metric"], r["axis"]) for r in rows] == [("sliding_fraction", "psi"), ("sliding_fraction", "phi"),
                                                        ("stop_time", "both")] + [
        (m, a) for m in ("hf_rms", "iae", "max_abs_error") for a in ("psi", "phi")]  # fmt: skip
    assert all(tuple(r) == FAIR_COLUMNS for r in rows)
    psi = by[("iae", "psi")]
    assert (psi["worst_ric"], psi["vertex_ric"], psi["worst_dob"], psi["vertex_dob"]) == (5.0, "-+", 3.2, "+-")
    assert psi["margin"] == pytest.approx(0.05 * 3.2)
    assert (psi["worst_verdict"], psi["median_verdict"], psi["agree"]) == ("no", "yes", "no")
    assert (psi["median_ric"], psi["median_dob"], psi["n_draws"], psi["n_vertices"]) == (1.0, 2.0, N_DRAWS, 4)
    assert f"the baseline {DOB} is the more robust one on IAE psi" in psi["sentence"]
    assert "at vertex +-" in psi["sentence"] and "at vertex -+" in psi["sentence"]
    assert "says otherwise: it favours the RIC-ISMC" in psi["sentence"]
    phi = by[("iae", "phi")]
    assert (phi["worst_ric"], phi["vertex_ric"], phi["worst_dob"], phi["vertex_dob"]) == (1.2, "++", 2.5, "+-")
    assert (phi["worst_verdict"], phi["median_verdict"], phi["agree"]) == ("yes", "yes", "yes")
    assert f"the RIC-ISMC {RIC} is the more robust one on IAE phi" in phi["sentence"] and "agrees" in phi["sentence"]
    band = by[("sliding_fraction", "psi")]  # higher is better: the worst is the smallest
    assert (band["worst_ric"], band["vertex_ric"], band["worst_dob"], band["vertex_dob"]) == (0.80, "+-", 0.995, "--")
    assert band["worst_verdict"] == "no" and band["better"] == "higher"
    stop = by[("stop_time", "both")]
    assert (stop["worst_ric"], stop["vertex_ric"], stop["worst_dob"], stop["worst_verdict"]) == (0.5, "+-", 0.0, "no")
    assert by[("hf_rms", "psi")]["worst_verdict"] == "tie"  # 1.0 everywhere on both sides
    summary = fair_summary(rows, RIC, DOB)
    assert summary[0] == f"The baseline {DOB} is the more robust one at the worst vertex on time in band psi, stop " \
        "contact and IAE psi."  # fmt: skip
    assert summary[1] == f"The RIC-ISMC {RIC} is the more robust one at the worst vertex on IAE phi."
    assert "another verdict than the worst vertex on" in summary[-1] and "IAE psi" in summary[-1]


def test_a_vertex_whose_run_did_not_finish_is_the_worst_of_all() -> None:
    """Oracle: the documented rule. The DOB-SMC diverging on vertex ++ makes its worst IAE infinite at ++, so the
    RIC-ISMC (5.0 at -+) is the more robust one there, whatever the DOB-SMC's partial metrics say."""
    by, _, _ = _fair(dob_status=["ok", "ok", "ok", "diverged"])
    psi = by[("iae", "psi")]
    assert (psi["worst_dob"], psi["vertex_dob"], psi["worst_verdict"]) == (math.inf, "++", "yes")
    assert "a run that did not finish at vertex ++" in psi["sentence"]
    band = by[("sliding_fraction", "psi")]
    assert (band["worst_dob"], band["vertex_dob"], band["worst_verdict"]) == (-math.inf, "++", "yes")


def test_the_absolute_claim_at_the_vertices_counts_tracking_vertices_and_names_the_worst() -> None:
    """Oracle: the RIC-ISMC touches a stop on vertex +- only (every segment settled elsewhere): it tracks on 3 of
    4 vertices, its worst vertex is +-, and the claim 'over the entire range' is no; the DOB-SMC tracks on all
    4 (worst: the lowest row, --)."""
    _, _, vertices = _fair()
    rows = vertex_robust_rows(vertices, SECTION)
    assert [r["axis"] for r in rows] == ["psi", "phi"]
    for r in rows:
        assert (r["key"], r["design"], r["n"], r["failed"]) == ("robust_vertices", "vertices", 4, 0)
        assert (r["n_track_ric"], r["n_track_dob"], r["median_ric"], r["median_dob"]) == (3, 4, 0.75, 1.0)
        assert (r["worst_vertex_ric"], r["worst_vertex_dob"], r["verdict"]) == ("+-", "--", "no")
        assert "worst vertex RIC-ISMC +-, DOB-SMC --" in r["window"]


# ------------------------------------------------------------------------------------------------ a small study
def _label(row: int, n: int) -> str:
    return "".join("+" if (row >> j) & 1 else "-" for j in range(n))


def test_a_study_runs_every_vertex_and_its_report_judges_the_worst_vertex(tmp_path, monkeypatch) -> None:
    """A study of one 3 s scenario (2 seeds) with vertices=True. Oracles: the plan lists one vertex ensemble per
    law of the pair; each table holds the 128 vertices at the scenario's seed; the worst vertex of IAE psi
    read back with numpy (its label by the bit rule) is the one the fair verdicts and the report name, and the
    verdict is the hand comparison with the 5 % margin; a resume reuses the vertex tables (the simulator raises);
    `ricsmc report` rebuilds fair_verdicts.csv and the vertex maps byte for byte without simulating."""
    from typer.testing import CliRunner

    from ricsmc.cli import app
    from ricsmc.report.build import load_vertex_ensemble
    from ricsmc.report.inputs import LogError
    from ricsmc.studies.paper import run_paper_study, run_study
    from test_report import SIM_TOML, _forbid_simulation

    path = tmp_path / "tsim.toml"
    path.write_text(SIM_TOML)
    sec = Section(name="t", title="test section", profile="ce150", configs={"tuned": (RIC, DOB)},
                  scenarios=(str(path),), ensembles=(str(path),), sim=str(path))  # fmt: skip
    kw = {"seeds": 2, "workers": 1, "sections": [sec], "map_quick": None, "loops": False, "vertices": True}
    study = tmp_path / "study"
    out = run_paper_study(study, **kw)
    plan = json.loads((study / "logs" / "study.json").read_text())
    assert [e["table"] for e in plan["ensembles"] if e["table"].startswith("vertices/")] == [
        f"vertices/tsim__{c}.parquet" for c in (RIC, DOB)
    ]
    worst = {}
    for c in (RIC, DOB):
        ens = EnsembleResult.read_parquet(study / "logs" / "vertices" / f"tsim__{c}.parquet")
        assert ens.design == "vertices" and ens.n_runs == 128 and set(ens.seeds.tolist()) == {ens.scenario.seed}
        assert sorted(ens.columns["design_row"][::2].tolist()) == list(range(128))
        iae = ens.column("iae", "psi")
        i = int(np.argmax(iae))
        worst[c] = (float(iae[i]), _label(int(ens.columns["design_row"][2 * i]), 7))
    with (study / "fair_verdicts.csv").open() as fh:
        fair = {(r["metric"], r["axis"]): r for r in csv.DictReader(fh)}
    assert len(fair) == 9
    row = fair[("iae", "psi")]
    assert (float(row["worst_ric"]), row["vertex_ric"]) == worst[RIC]
    assert (float(row["worst_dob"]), row["vertex_dob"]) == worst[DOB]
    (a, _), (b, _) = worst[RIC], worst[DOB]
    expected = "yes" if a < b - 0.05 * b else "no" if a > b + 0.05 * b else "tie"
    assert row["worst_verdict"] == expected

    html = (study / "report.html").read_text()
    box = html[html.index("<h3>Robustness over the uncertainty box</h3>") :]
    box = box[: box.index("<h3>", 10)] if "<h3>" in box[10:] else box
    assert f"<code>{worst[RIC][1]}</code>" in box and f"<code>{worst[DOB][1]}</code>" in box
    assert "Fair verdicts" in box and "<details><summary>" in box
    assert "more robust one" in box
    assert "At the vertices of the uncertainty box" in html
    assert [r["verdict"] for r in out.claims if r["key"] == "robust_vertices"] != []
    with pytest.raises(LogError, match="not a vertex ensemble"):
        load_vertex_ensemble(study / "logs" / "ensembles" / f"tsim__{RIC}.parquet", "tsim", RIC)

    rebuilt = tmp_path / "rebuilt"
    with monkeypatch.context() as m:
        _forbid_simulation(m)
        events: list[str] = []
        run_study(study, events.append, **kw)
        assert all(e.startswith("reused") for e in events), events
        assert sum(e.startswith("reused vertices") for e in events) == 2
        res = CliRunner().invoke(app, ["report", str(study), "--out", str(rebuilt)])
        assert res.exit_code == 0, res.output
    for name in ("fair_verdicts.csv", "claims.csv", f"vertices_tsim__{RIC}.csv", f"vertices_tsim__{DOB}.csv"):
        assert (rebuilt / name).read_bytes() == (study / name).read_bytes(), name


def test_the_default_plan_has_the_vertex_ensembles_and_a_boxless_scenario_is_refused(tmp_path) -> None:
    """Oracle: the documented plan: the default sections get one vertex ensemble per law of the tuned pair on
    each sim scenario (CE 150 and TRMS); a box-less sim scenario with vertices=True is refused before any run."""
    from ricsmc import ConfigError
    from ricsmc.studies.paper import _plan, _resolve, paper_sections

    resolved, scenarios = _resolve(paper_sections(), 1.0)
    plan = _plan(resolved, "t", (100,), 1.0, 10, None, False, scenarios)
    vx = [(e.scenario, e.controller) for e in plan.ensembles if e.table.startswith("vertices/")]
    assert vx == [("paper-sim", RIC), ("paper-sim", DOB), ("trms-paper-sim", RIC), ("trms-paper-sim", DOB)]
    flat = tmp_path / "flat.toml"
    flat.write_text('base = "nominal"\nname = "flat"\nduration = 1.0\n[uncertainty]\nlevel = 0.0\n')
    sec = Section(name="f", title="", profile="ce150", configs={"tuned": (RIC, DOB)}, scenarios=(str(flat),),
                  ensembles=(str(flat),), sim=str(flat))  # fmt: skip
    from ricsmc.studies.paper import run_study

    with pytest.raises(ConfigError, match="no uncertainty box"):
        run_study(tmp_path / "s", seeds=1, workers=1, sections=[sec], map_quick=None, loops=False, vertices=True)
    assert not (tmp_path / "s" / "logs" / "study.json").exists()


def test_the_summary_says_the_median_agrees_only_when_every_metric_agrees() -> None:
    """Oracle: the rule of ``fair_summary``'s docstring: the sentence "agrees ... on every metric" appears exactly
    when every row's median verdict agrees with its worst-vertex verdict, and not when one row's median is
    inconclusive (a mutant that negated the test survived the suite, issue 16)."""
    rows = [{"metric": "iae", "axis": a, "worst_verdict": "yes", "agree": "yes"} for a in ("psi", "phi")]
    agree = "The median over the random draws agrees with the worst vertex on every metric."
    assert fair_summary(rows, RIC, DOB)[-1] == agree
    rows[1]["agree"] = "inconclusive"
    assert agree not in fair_summary(rows, RIC, DOB)
