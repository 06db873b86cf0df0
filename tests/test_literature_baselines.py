"""The paper study's "literature baselines" section (ricsmc.report.literature): run phase writes, report reads."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from ricsmc.cli import app
from test_report import SIM_TOML, _forbid_simulation

runner = CliRunner()
TIMING = "loop_us_per_period"
KINDS = ("pid", "dob", "fuzzy", "lqg", "plq", "mpc", "dob-smc", "ric-ismc")


def _read_csv(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def _without_timing(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    return [{k: v for k, v in r.items() if not k.startswith(TIMING)} for r in rows]


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A one-section study (the 3 s tsim scenario of test_report) with the literature baselines over 2 seeds."""
    from ricsmc.report.inputs import Section
    from ricsmc.studies.paper import run_paper_study

    tmp = tmp_path_factory.mktemp("lit")
    sim = tmp / "tsim.toml"
    sim.write_text(SIM_TOML)
    sec = Section(name="t", title="test section", profile="ce150", configs={"retuned": ("ric-ismc-retuned",
                  "dob-smc-retuned")}, scenarios=(str(sim),), ensembles=(str(sim),), sim=str(sim))  # fmt: skip
    run_paper_study(tmp / "study", seeds=2, workers=1, sections=[sec], map_quick=None, loops=False, baseline_seeds=2)
    return tmp / "study"


def test_the_section_table_is_the_compare_table_of_the_same_ensembles(study: Path) -> None:
    """Oracles: (1) ricsmc.studies.compare.rank_ensembles on the ensemble files read back directly
    (EnsembleResult.read_parquet), row for row, timing included; (2) the documented ranking rule evaluated with
    numpy on those files (fewest unfinished runs, then the lowest median total IAE); (3) ricsmc compare run anew
    in memory on the same scenario and seeds (cross-implementation: simulate_many -> rank, no files), every
    column but the wall-time ones; (4) all eight kinds of controller are ranked in the one table."""
    from ricsmc.sim.ensemble import EnsembleResult
    from ricsmc.studies.compare import compare, rank_ensembles, write_csv

    doc = json.loads((study / "logs" / "baselines" / "baselines.json").read_text())
    assert doc["format"] == "ricsmc.baselines/1" and doc["seeds"] == [100, 101]
    (entry,) = doc["sections"]
    names = entry["controllers"]
    ens = {n: EnsembleResult.read_parquet(study / "logs" / t) for n, t in zip(names, entry["tables"], strict=True)}
    ranked, rows, _ = rank_ensembles(ens)
    expected = write_csv(study / "expected.csv", rows)
    got = study / "baselines_t.csv"
    assert got.read_bytes() == expected.read_bytes()

    table = _read_csv(got)
    assert [r["controller"] for r in table[::2]] == ranked
    # the documented rule, by numpy: unfinished runs first, then the median over seeds of iae_psi + iae_phi
    total = {n: (e.column("iae", "psi") + e.column("iae", "phi"))[e.finished] for n, e in ens.items()}
    key = {n: (int((~e.finished).sum()), float(np.median(total[n]))) for n, e in ens.items()}
    assert ranked == sorted(names, key=lambda n: key[n])
    assert float(table[0]["iae"]) + float(table[1]["iae"]) <= float(table[-2]["iae"]) + float(table[-1]["iae"])
    for kind in KINDS:
        assert any(c == kind or c.startswith(f"{kind}-") for c in ranked), kind

    fresh = compare(study.parent / "tsim.toml", names, seeds=[100, 101], workers=1, out_dir=study.parent / "fresh",
                    figures=False)  # fmt: skip
    assert fresh.controllers == ranked
    assert _without_timing(_read_csv(fresh.csv)) == _without_timing(table)


def test_a_rebuilt_report_holds_the_section_without_simulating(study: Path, tmp_path: Path, monkeypatch) -> None:
    """Oracle: the study's own baselines CSV, byte for byte, from `ricsmc report` with the simulator, the
    ensembles, the loop analysis and the map raising; the section names every ranked controller."""
    _forbid_simulation(monkeypatch)
    res = runner.invoke(app, ["report", str(study), "--out", str(tmp_path / "rebuilt")])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "rebuilt" / "baselines_t.csv").read_bytes() == (study / "baselines_t.csv").read_bytes()
    html = (tmp_path / "rebuilt" / "report.html").read_text()
    assert "<h2 id='literature-baselines'>Literature baselines</h2>" in html
    for row in _read_csv(study / "baselines_t.csv"):
        assert f'<td class="text">{row["controller"]}</td>' in html


def test_a_missing_baseline_table_fails_the_report_naming_the_file(study: Path, tmp_path: Path) -> None:
    """Errors are API: the report names the missing table and exits 2."""
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(study / "logs", copy / "logs")
    doc = json.loads((copy / "logs" / "baselines" / "baselines.json").read_text())
    victim = doc["sections"][0]["tables"][3]
    (copy / "logs" / victim).unlink()
    res = runner.invoke(app, ["report", str(copy), "--out", str(tmp_path / "out")])
    assert res.exit_code == 2
    assert Path(victim).name in res.output and "is missing" in res.output


def test_baseline_seeds_must_be_a_count(tmp_path: Path) -> None:
    from ricsmc._config import ConfigError
    from ricsmc.studies.paper import run_study

    with pytest.raises(ConfigError, match=r"baseline_seeds must be an integer >= 0 .* got -1"):
        run_study(tmp_path, seeds=1, sections=[], baseline_seeds=-1)
