"""The report phase rebuilds a study's outputs from its logs alone (``ricsmc report``)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from markupsafe import escape
from typer.testing import CliRunner

from ricsmc.cli import app

runner = CliRunner()

# main motor lag T1 = 3 ms under one RK4 step of 10 ms: |R(h lambda)| = |R(-3.3)| > 1, so every run diverges
# (ric-ismc at t = 0.46 s, dob-smc at 0.12 s); duration 50 s x duration_scale 0.02 = 1 s simulated
STIFF_TOML = """
base = "nominal"
name = "stiff"
duration = 50.0
Ts = 0.01
substeps = 1
[plant]
T1 = 0.003
"""
SIM_TOML = """
base = "nominal"
name = "tsim"
duration = 3.0
[uncertainty]
mode = "worst"
level = 0.3
[reference.psi]
kind = "steps"
times = [0.0, 1.0]
values_deg = [0.0, 10.0]
smoothing = 2.0
[reference.phi]
kind = "steps"
times = [0.0, 1.0]
values_deg = [0.0, 20.0]
smoothing = 2.0
"""
# the ballast test shortened: move at 2 s of 4 s, one step at 0.5 s
BAL_TOML = """
base = "paper-ballast-robust"
name = "tbal"
duration = 4.0
[ballast]
move_time = 2.0
[reference.psi]
kind = "steps"
times = [0.0, 0.5]
values_deg = [0.0, 10.0]
smoothing = 2.0
[reference.phi]
kind = "steps"
times = [0.0, 0.5]
values_deg = [0.0, 20.0]
smoothing = 2.0
"""
PAIR = ("ric-ismc-tuned", "dob-smc-tuned")


def _section(tmp_path: Path, stiff: bool = True):
    from ricsmc.report.inputs import Section

    paths = {}
    stiff_short = STIFF_TOML.replace("duration = 50.0", "duration = 11.0")  # diverges at the 10 s step
    for name, text in (("tsim", SIM_TOML), ("tbal", BAL_TOML), ("stiff", stiff_short)):
        paths[name] = tmp_path / f"{name}.toml"
        paths[name].write_text(text)
    scen = (str(paths["tsim"]), str(paths["tbal"])) + ((str(paths["stiff"]),) if stiff else ())
    return Section(name="t", title="test section", profile="ce150", configs={"tuned": PAIR}, scenarios=scen,
                   ensembles=scen, sim=scen[0], ballast=scen[1], loop_psi_deg=(0.0,))  # fmt: skip


def _forbid_simulation(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make every entry point into the simulator, the ensembles, the loop analysis and the map raise."""
    import importlib

    import ricsmc
    import ricsmc.sim.ensemble
    import ricsmc.sim.simulator as simulator
    import ricsmc.studies.paper

    loop = importlib.import_module("ricsmc.analysis.loop")  # the package re-exports functions of these names
    paper_map = importlib.import_module("ricsmc.analysis.paper_map")

    def boom(*_args: object, **_kw: object) -> None:
        raise AssertionError("the report phase must not simulate")

    # the package's lazy names first: patched after the simulator, they would record (and restore) ``boom``
    for mod, name in ((ricsmc, "simulate"), (ricsmc, "simulate_many")):
        monkeypatch.setattr(mod, name, boom)
    for name in ("execute", "simulate", "prepare"):
        monkeypatch.setattr(simulator, name, boom)
    for mod, name in ((ricsmc.studies.paper, "simulate"),
                      (ricsmc.studies.paper, "simulate_many"), (ricsmc.sim.ensemble, "simulate_many"),
                      (loop, "loop_analysis"), (paper_map, "paper_map"), (paper_map, "run_point")):  # fmt: skip
        monkeypatch.setattr(mod, name, boom)


CSVS = ("metrics.csv", "claims.csv", "steps.csv", "ensembles.csv", "loops.csv")


def test_report_from_the_files_of_a_study_matches_the_study_and_does_not_simulate(tmp_path, monkeypatch) -> None:
    """Oracles: (1) the study's own CSVs, byte for byte, and its figure plan; (2) the metrics of the results as
    simulated in memory (compiled accumulator, before the log round trip); (3) numpy medians of the ensemble
    tables for the claims' medians; (4) the diverging scenario (an RK4 step beyond its stability limit) gives
    runs that do not finish and an absolute claim of 0 %; (5) the zoom log's documented window and full rate.
    The simulator, the ensembles, the loop analysis and the map raise during the report phase."""
    from ricsmc.metrics import compute_metrics
    from ricsmc.report.build import write_metrics_csv
    from ricsmc.report.claims import CLAIM_COLUMNS
    from ricsmc.sim.ensemble import EnsembleResult
    from ricsmc.studies.paper import SEED_BASE, run_paper_study

    study, rebuilt = tmp_path / "study", tmp_path / "rebuilt"
    out = run_paper_study(study, seeds=3, workers=1, sections=[_section(tmp_path)], map_quick=True)
    plan = json.loads((study / "logs" / "study.json").read_text())
    assert plan["format"] == "ricsmc.study/2" and plan["seeds"] == [SEED_BASE, SEED_BASE + 1, SEED_BASE + 2]
    assert [e["table"] for e in plan["ensembles"]][:2] == [f"ensembles/tsim__{c}.parquet" for c in PAIR]

    _forbid_simulation(monkeypatch)
    res = runner.invoke(app, ["report", str(study), "--out", str(rebuilt)])
    assert res.exit_code == 0, res.output
    for name in CSVS:
        assert (rebuilt / name).read_bytes() == (study / name).read_bytes(), name
    for f in out.figures:
        assert (rebuilt / f["file"]).stat().st_size > 1000, f["file"]
    html = (rebuilt / "report.html").read_text()
    for f in out.figures:
        assert f"<h4>{f['title']}</h4>" in html
    assert "<details><summary>Raw configuration" in html and (rebuilt / "map_paper_map.png").is_file()

    in_memory = [row for r in out.results.values() for row in compute_metrics(r)]
    expected = write_metrics_csv(tmp_path / "in_memory.csv", in_memory)
    assert (rebuilt / "metrics.csv").read_bytes() == expected.read_bytes()

    with (rebuilt / "claims.csv").open() as fh:
        reader = csv.DictReader(fh)
        assert tuple(reader.fieldnames or ()) == CLAIM_COLUMNS
        claims = list(reader)
    ens = EnsembleResult.read_parquet(study / "logs" / "ensembles" / "tsim__ric-ismc-tuned.parquet")
    iae = next(c for c in claims if c["scenario"] == "tsim" and c["metric"] == "iae" and c["axis"] == "phi")
    assert float(iae["median_ric"]) == pytest.approx(float(np.median(ens.column("iae", "phi"))))
    assert int(iae["n"]) == 3 and iae["window"] == "whole [0, 3] s"
    window = [c for c in claims if c["metric"] == "after_ballast.iae"]
    assert len(window) == 2 and {c["window"] for c in window} == {"after_ballast [2, 4] s"}
    stiff = [c for c in claims if c["scenario"] == "stiff"]
    assert stiff and all(c["verdict"] == "no" and c["failed"] == "3" for c in stiff)  # absolute rows only
    assert {float(c["median_ric" if "RIC-ISMC" in c["claim"] else "median_dob"]) for c in stiff} == {0.0}
    assert {r.status for (s, _), r in out.results.items() if s == "stiff"} == {"diverged"}

    # the first screen leads with the result per configuration (claims.csv's own counts), the method after it
    head = html.index("<h2 id='headline'>")
    headline = html[head : html.index("How to read this report")]
    for cfg in {c["configuration"] for c in claims}:
        comp = [c for c in claims if c["configuration"] == cfg and not c["claim"].startswith("excellent tracking")]
        counts = ", ".join(f"{v} {k}" for v in ("yes", "no", "tie", "inconclusive")
                           if (k := sum(c["verdict"] == v for c in comp)))  # fmt: skip
        assert f", {cfg}</b>" in headline and f"; {counts})" in headline, (cfg, counts, headline)

    zoom = out.results  # detailed runs; the zoom logs are read back by the report
    from ricsmc.report.inputs import load_log

    z = load_log(study / "logs" / "zoom" / "tbal__ric-ismc-tuned__zoom.parquet")
    assert z.t[0] == pytest.approx(0.0) and z.t[-1] == pytest.approx(4.0 - 0.001) and z.log_every == 1
    assert np.allclose(np.diff(z.t), 0.001) and ("tbal", "ric-ismc-tuned") in zoom


def test_the_headline_is_in_the_first_viewport_of_a_1280x800_browser(tmp_path) -> None:
    """Oracle: the page as headless Chromium lays it out (tests/_browser.py), not the HTML text: at a window of
    1280 x 800 the headline's heading and its first configuration lie wholly inside the first viewport, above
    the method ("How to read this report"). Skipped where no browser is installed (CI installs Debian's)."""
    from _browser import browser, geometry, screenshot

    if browser() is None:
        pytest.skip("no chromium on this machine (.ci/run installs Debian's chromium package)")
    from ricsmc.studies.paper import run_paper_study

    study = tmp_path / "study"
    run_paper_study(study, seeds=2, workers=1, sections=[_section(tmp_path, stiff=False)], map_quick=True)
    g = geometry(study / "report.html", ["headline"])
    assert g is not None and g["viewport"]["width"] == 1280
    h = g["headline"]
    assert 0 <= h["top"] < h["bottom"] <= h["first_item_bottom"] <= g["viewport"]["height"], g
    png = screenshot(study / "report.html", tmp_path / "first_screen.png")
    assert png is not None and png.stat().st_size > 10_000


def test_a_study_folder_is_resumed_with_the_same_plan_and_refused_with_another(tmp_path, monkeypatch) -> None:
    """Oracle: the documented resume rule. The same plan reuses every file (the simulator raises the second
    time); another seed count is refused naming the field; force replaces the study."""
    from ricsmc import ConfigError
    from ricsmc.studies.paper import run_study

    sec = _section(tmp_path, stiff=False)
    kw = {"seeds": 2, "workers": 1, "sections": [sec], "map_quick": None, "loops": False, "duration_scale": 0.5}
    run_study(tmp_path / "s", **kw)
    with monkeypatch.context() as m:
        _forbid_simulation(m)
        events: list[str] = []
        again = run_study(tmp_path / "s", events.append, **kw)
        assert not again.runs and all(e.startswith("reused") for e in events) and len(events) == 10
        with pytest.raises(ConfigError, match=r"different study \(seeds"):
            run_study(tmp_path / "s", **{**kw, "seeds": 3})
    done = run_study(tmp_path / "s", **{**kw, "seeds": 3}, force=True)
    assert len(done.plan.seeds) == 3 and len(done.runs) == 6
    assert "configuration error" in (tmp_path / "s" / "run.log").read_text()


def test_report_of_a_plain_folder_groups_by_scenario_and_marks_a_diverged_run(tmp_path) -> None:
    """Oracle: the logs written (their statuses and messages) and the documented generic layout: five
    figures per scenario, metrics rows grouped by scenario, no claims, the diverged run marked."""
    from ricsmc import load_scenario, simulate
    from ricsmc.io.logs import write_log

    stiff = tmp_path / "stiff.toml"
    stiff.write_text(STIFF_TOML.replace("duration = 50.0", "duration = 1.0"))
    logs = tmp_path / "logs"
    bad = simulate(load_scenario(stiff), "dob-smc", raise_on_failure=False, log_every=10)
    assert bad.status == "diverged"
    write_log(bad, logs / "stiff__dob-smc.parquet")
    nominal = load_scenario("nominal", {"duration": 0.5})
    written = {}
    for c in ("ric-ismc", "dob-smc"):
        r = simulate(nominal, c, log_every=10)
        written[c] = r.status
        write_log(r, logs / f"nominal__{c}.parquet")

    res = runner.invoke(app, ["report", str(logs), "--out", str(tmp_path / "rep")])
    assert res.exit_code == 0, res.output
    assert "did not finish: stiff / dob-smc" in res.output
    rep = tmp_path / "rep"
    for stem in ("nominal", "stiff"):
        for what in ("elevation", "azimuth", "elevation_error", "azimuth_error", "inputs"):
            assert (rep / f"{stem}_{what}.png").stat().st_size > 1000, (stem, what)
    with (rep / "metrics.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["scenario"], r["controller"], r["status"]) for r in rows[::2]] == [
        ("nominal", "dob-smc", written["dob-smc"]),
        ("nominal", "ric-ismc", written["ric-ismc"]),
        ("stiff", "dob-smc", "diverged"),
    ]
    html = (rep / "report.html").read_text()
    assert '<td class="text no">diverged</td>' in html
    assert str(escape(bad.message)) in html  # escaped as the templates escape (markupsafe)
    assert "No claims evaluated." in html and "claims reproduce" not in html
    assert not (rep / "claims.csv").exists()


def test_a_scenario_name_with_markup_comes_out_escaped(tmp_path) -> None:
    """Oracle: HTML escaping (the page's templates autoescape every value). A scenario named
    ``<script>alert('x')</script>`` is text wherever the report names it (runs, metrics, figure headings, raw
    configuration): the page holds no ``<script`` tag at all, and its text, unescaped, gives the name back."""
    import html as stdlib_html

    from ricsmc import load_scenario, simulate
    from ricsmc.io.logs import write_log
    from ricsmc.report.build import build_report

    name = "<script>alert('x')</script>"
    r = simulate(load_scenario("nominal", {"duration": 0.2, "name": name}), "ric-ismc", log_every=10)
    write_log(r, tmp_path / "logs" / "evil.parquet")
    page = build_report(tmp_path / "logs", tmp_path / "rep").report.read_text(encoding="utf-8")
    assert "<script" not in page.lower()
    assert page.count("&lt;script&gt;alert(") >= 4  # runs, metrics, five figure headings, raw configuration
    assert stdlib_html.unescape(page).count(name) == page.count("&lt;script&gt;alert(")


@pytest.fixture(scope="module")
def good_log(tmp_path_factory) -> Path:
    """A genuine short log (nominal, ric-ismc, every 10th period)."""
    from ricsmc import load_scenario, simulate
    from ricsmc.io.logs import write_log

    r = simulate(load_scenario("nominal", {"duration": 0.2}), "ric-ismc", log_every=10)
    return write_log(r, tmp_path_factory.mktemp("good") / "nominal__ric-ismc.parquet")


def _empty(d: Path, good: Path) -> str:
    return "no ricsmc logs (*.parquet) found in"


def _not_parquet(d: Path, good: Path) -> str:
    (d / "junk.parquet").write_text("t,psi\n0,0\n")
    return "junk.parquet: not a ricsmc log (not a readable Parquet file"


def _foreign_parquet(d: Path, good: Path) -> str:
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.table({"t": [0.0, 0.1]}), d / "other.parquet")
    return "other.parquet: not a ricsmc log (metadata key 'ricsmc.scenario' missing)"


def _missing_columns(d: Path, good: Path) -> str:
    import pyarrow.parquet as pq

    table = pq.read_table(good)
    pq.write_table(table.drop_columns(["u1", "x_dpsi"]), d / "cut.parquet")  # metadata kept
    return "cut.parquet: log is missing columns: u1, x_dpsi"


def _plan(d: Path, good: Path, **changes: object) -> None:
    from ricsmc.report.inputs import RunEntry, Section, StudyPlan

    sec = Section(name="s", title="", profile="ce150", configs={"c": ("ric-ismc", "dob-smc")}, scenarios=("nominal",),
                  ensembles=(), sim="nominal")  # fmt: skip
    runs = tuple(RunEntry("nominal", c, f"nominal__{c}.parquet") for c in ("ric-ismc", "dob-smc"))
    (d / "logs").mkdir()
    doc = {**StudyPlan("t", (sec,), runs).as_dict(), **changes}
    (d / "logs" / "study.json").write_text(json.dumps(doc))
    (d / "logs" / good.name).write_bytes(good.read_bytes())


def _plan_lists_missing_log(d: Path, good: Path) -> str:
    _plan(d, good)
    return "nominal__dob-smc.parquet: log of run nominal / dob-smc listed in"


def _plan_of_the_first_format(d: Path, good: Path) -> str:
    _plan(d, good, format="ricsmc.study/1")
    return "study plan format must be 'ricsmc.study/2', got 'ricsmc.study/1' (written before the seeded study"


def _plan_with_a_bad_field(d: Path, good: Path) -> str:
    _plan(d, good, seeds=[1, "x"])
    return "study.json: study plan field 'seeds' must be a list of integers"


BAD_FOLDERS = [
    _empty,
    _not_parquet,
    _foreign_parquet,
    _missing_columns,
    _plan_lists_missing_log,
    _plan_of_the_first_format,
    _plan_with_a_bad_field,
]


@pytest.mark.parametrize("make", BAD_FOLDERS, ids=lambda f: f.__name__)
def test_report_of_a_bad_folder_exits_2_with_one_line_naming_the_problem(tmp_path, good_log, make) -> None:
    """Oracle: the documented error contract (exit 2, one line naming the file and the problem), no output."""
    d = tmp_path / "in"
    d.mkdir()
    expected = make(d, good_log)
    res = runner.invoke(app, ["report", str(d), "--out", str(tmp_path / "out")])
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    assert expected in lines[0]
    assert not (tmp_path / "out").exists()


def test_report_of_a_missing_folder_exits_2(tmp_path) -> None:
    """Oracle: the error contract for a LOGDIR that does not exist."""
    res = runner.invoke(app, ["report", str(tmp_path / "nope")])
    assert res.exit_code == 2
    assert f"{tmp_path / 'nope'}: no such folder" in res.output


def test_the_trms_section_uses_a_tuned_trms_pair_only_when_the_trms_scenarios_define_one(monkeypatch) -> None:
    """Oracle: the documented choice. trms-hover.toml defines the TRMS tuned pair: the section compares it. A
    TRMS scenario whose tuned presets are the inherited CE 150 ones gets the retuned TRMS presets, said so in the
    notes."""
    import dataclasses

    import ricsmc.studies.paper as study
    from ricsmc.scenario import load_scenario

    sec = study.section_of("trms-33-220")
    assert sec.configs == {"tuned": ("ric-ismc-tuned", "dob-smc-tuned")} and sec.title == "TRMS 33-220 twin"
    assert any("TRMS 33-220 twin tuned pair" in n for n in sec.notes)
    ce = load_scenario("paper-sim")

    def inherited(name, overrides=None):
        sc = load_scenario(name, overrides)
        if name != "trms-paper-sim":
            return sc
        ctrls = tuple((n, ce.controller_config(n) if n.endswith("-tuned") else c) for n, c in sc.controllers)
        return dataclasses.replace(sc, controllers=ctrls)

    monkeypatch.setattr(study, "load_scenario", inherited)
    sec = study.section_of("trms-33-220")
    assert sec.configs == {"retuned": ("ric-ismc-retuned", "dob-smc-retuned")}
    assert any("no tuned pair is defined for it" in n for n in sec.notes)
    from ricsmc import ConfigError, plants

    bare = dataclasses.replace(plants.get_profile("trms-33-220"), name="bare", paper_study=None)  # no section
    monkeypatch.setitem(plants._CACHE, "bare", bare)
    monkeypatch.setitem(plants._MODULES, "bare", "ricsmc.plants.trms")
    with pytest.raises(ConfigError, match="'bare' has no section in the paper study; sections: ce150, trms-33-220"):
        study.section_of("bare")
