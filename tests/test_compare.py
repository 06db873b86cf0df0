"""Tests of ``ricsmc compare`` (ricsmc.studies.compare and its command). Each test names its oracle."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from typer.testing import CliRunner

from ricsmc import ConfigError
from ricsmc.cli import app
from ricsmc.metrics import METRIC_COLUMNS
from ricsmc.report.verdicts import median_interval
from ricsmc.scenario import load_scenario
from ricsmc.studies.compare import CSV_FILE, HTML_FILE, TIME_COLUMN, compare, default_controllers

SHORT = {"duration": 1.5}  # paper-sim's first reference step is at 5 s: 1.5 s of hover with wind and noise


def _table(path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _untimed(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    return [{k: v for k, v in r.items() if not k.startswith(TIME_COLUMN)} for r in rows]


def test_comparison_is_deterministic_for_the_same_seeds(tmp_path):
    """Oracle: determinism. Two comparisons with the same seeds write the same compare.csv, bit for bit, but for
    the measured loop time; the rows are ranked, carry the metrics.csv columns in order, and each median is
    the median of the ensemble's own column."""
    sc = load_scenario("paper-sim", SHORT)
    a = compare(sc, ["pid", "dob"], seeds=3, out_dir=tmp_path / "a", workers=1, figures=False)
    b = compare(sc, ["pid", "dob"], seeds=3, out_dir=tmp_path / "b", workers=1, figures=False)
    ta, tb = _table(a.csv), _table(b.csv)
    assert _untimed(ta) == _untimed(tb) and len(ta) == 4
    assert list(ta[0])[: 1 + len(METRIC_COLUMNS) + 1] == ["rank", *METRIC_COLUMNS, TIME_COLUMN]
    assert [r["rank"] for r in ta] == ["1", "1", "2", "2"] and ta[0]["controller"] == a.controllers[0]
    first = a.ensembles[a.controllers[0]]
    assert float(ta[0]["iae"]) == median_interval(first.column("iae", "psi"))[0]
    assert np.array_equal(a.seeds, [8, 9, 10]) and a.scenario.uncertainty.mode == "random"
    scores = [item["score"] for item in a.ranking]
    assert scores == sorted(scores)
    assert float(ta[0][TIME_COLUMN]) > 0.0


def test_compare_html_escapes_a_scenario_name_with_markup(tmp_path):
    """Oracle: HTML escaping (the template autoescapes every value). A scenario named
    ``<script>alert('x')</script>`` is text in compare.html (title, heading): no ``<script`` tag on the page,
    and its text, unescaped, holds the name."""
    import html

    name = "<script>alert('x')</script>"
    sc = load_scenario("paper-sim", {**SHORT, "name": name})
    compare(sc, ["pid"], seeds=1, out_dir=tmp_path, workers=1, figures=False)
    page = (tmp_path / HTML_FILE).read_text()
    assert "<script" not in page.lower() and "&lt;script&gt;" in page
    assert f"<h1>Controller comparison on {name}</h1>" in html.unescape(page)


def test_overlays_and_html_name_every_controller(tmp_path):
    """Oracle: the output contract. With figures, five overlay PNGs are written and compare.html shows each of
    them and a ranking line for every controller."""
    sc = load_scenario("paper-sim", SHORT)
    res = compare(sc, ["fuzzy", "pid"], seeds=2, out_dir=tmp_path, workers=1)
    assert len(res.figures) == 5 and all((tmp_path / f["file"]).stat().st_size > 0 for f in res.figures)
    text = (tmp_path / HTML_FILE).read_text()
    for f in res.figures:
        assert f'src="{f["file"]}"' in text
    for name in ("fuzzy", "pid"):
        assert f"{name}: median total IAE" in text


def test_default_controllers_are_those_made_for_the_profile():
    """Oracle: the documented rule. On the CE 150 (the presets' profile) every feedback preset runs; on the TRMS
    only the controllers the scenario defines itself (trms-hover's TRMS presets), never the input schedule. Both
    defaults hold all eight kinds of the issue (pid, dob, fuzzy, lqg, plq, mpc, dob-smc, ric-ismc[-aware]), so
    one default comparison ranks them all in one table."""
    eight = {"pid", "dob", "fuzzy", "lqg", "plq", "mpc", "dob-smc", "ric-ismc"}
    sc = load_scenario("paper-sim")
    ce = default_controllers(sc)
    assert set(ce) == {"ric-ismc", "ric-ismc-retuned", "ric-ismc-aware", "ric-ismc-tuned", "ric-ismc-tuned-median",
                       "dob-smc", "dob-smc-retuned", "dob-smc-tuned", "dob-smc-tuned-median", "pid", "dob", "fuzzy",
                       "lqg", "plq", "mpc"}  # fmt: skip
    assert "open-loop" not in ce
    assert {sc.controller_config(n).kind.removesuffix("-aware") for n in ce} == eight
    tsc = load_scenario("trms-paper-sim")
    trms = default_controllers(tsc)
    assert set(trms) == {"pid", "dob", "fuzzy", "lqg", "plq", "mpc", "ric-ismc-retuned", "ric-ismc-aware",
                         "ric-ismc-tuned", "dob-smc-retuned", "dob-smc-tuned"}  # fmt: skip
    assert {tsc.controller_config(n).kind.removesuffix("-aware") for n in trms} == eight


@pytest.mark.parametrize(
    ("names", "match"),
    [(["pid", "nope"], r"unknown controller 'nope'"), (["pid", "pid"], r"controllers must not repeat a name"),
     (["open-loop"], r"controllers: 'open-loop' is an input schedule")],
)  # fmt: skip
def test_bad_controller_lists_name_the_field(tmp_path, names, match):
    """Oracle: the error contract (ConfigError naming the controller and why)."""
    with pytest.raises(ConfigError, match=match):
        compare(load_scenario("nominal", SHORT), names, seeds=1, out_dir=tmp_path, workers=1, figures=False)


def test_a_ce150_preset_is_refused_on_a_trms_scenario(tmp_path):
    """Oracle: the profile rule of the default list, applied to named controllers: the CE 150 paper gains (MU,
    CE 150 inertias) on the TRMS are refused, naming the controllers made for it."""
    with pytest.raises(ConfigError, match=r"'ric-ismc' is a ce150 preset .* made for it: .*ric-ismc-tuned"):
        compare(load_scenario("trms-paper-sim"), ["pid", "ric-ismc"], seeds=1, out_dir=tmp_path, workers=1,
                figures=False)  # fmt: skip


def test_cli_compare_writes_the_table_and_rejects_bad_options(tmp_path):
    """Oracle: the command's contract. ``ricsmc compare`` exits 0 and writes compare.csv and compare.html; a bad
    --seeds exits 2 naming the option and its range."""
    runner = CliRunner()
    out = tmp_path / "cmp"
    r = runner.invoke(app, ["compare", "nominal", "--set", "duration=0.5", "--controllers", "pid,dob", "--seeds",
                            "2", "--workers", "1", "--no-figures", "--out", str(out)])  # fmt: skip
    assert r.exit_code == 0, r.output
    assert (out / CSV_FILE).is_file() and (out / HTML_FILE).is_file()
    bad = runner.invoke(app, ["compare", "nominal", "--seeds", "0"])
    assert bad.exit_code == 2 and "--seeds must be an integer in [1, 100000]" in bad.output


@pytest.mark.parametrize("kind", ["file", "under a file", "unwritable"])
def test_a_bad_out_folder_is_one_line_exit_2_before_any_run(tmp_path, kind):
    """Oracle: the CLI's output contract (docs/robustness.md): --out that is a file, lies under a file or cannot be
    created fails with one line naming --out and exit 2, before any simulation (no traceback)."""
    f = tmp_path / "afile"
    f.write_text("x")
    out = {"file": f, "under a file": f / "sub", "unwritable": "/proc/ricsmc-compare-out"}[kind]
    res = CliRunner().invoke(app, ["compare", "nominal", "--controllers", "pid", "--seeds", "1", "--workers", "1",
                                   "--no-figures", "--out", str(out)])  # fmt: skip
    assert res.exit_code == 2, res.output
    assert "--out" in res.output and "Traceback" not in res.output and not (tmp_path / "afile" / "sub").exists()
