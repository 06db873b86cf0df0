"""Command line (typer CliRunner) and the paper study on short runs."""

from __future__ import annotations

import csv

import pytest
from typer.testing import CliRunner

from ricsmc.cli import app, parse_overrides
from ricsmc.io.logs import read_log
from ricsmc.metrics import METRIC_COLUMNS

runner = CliRunner()


def test_help_everywhere() -> None:
    for args in ([], ["run"], ["scenarios"], ["paper"], ["report"], ["version"]):
        res = runner.invoke(app, [*args, "--help"])
        assert res.exit_code == 0, res.output
        assert "Usage" in res.output


def test_scenarios_lists_nominal() -> None:
    res = runner.invoke(app, ["scenarios"])
    assert res.exit_code == 0, res.output
    assert "nominal" in res.output


def test_version() -> None:
    import ricsmc

    res = runner.invoke(app, ["version"])
    assert res.exit_code == 0 and ricsmc.__version__ in res.output


def test_run_writes_a_readable_log(tmp_path) -> None:
    res = runner.invoke(app, ["run", "nominal", "--set", "duration=0.3", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    files = list(tmp_path.glob("*.parquet"))
    assert len(files) == 1
    cols, meta = read_log(files[0])
    assert cols["t"].size == 300
    assert meta["scenario"]["duration"] == pytest.approx(0.3)


def test_bad_override_exits_2_naming_the_field(tmp_path) -> None:
    res = runner.invoke(app, ["run", "nominal", "--set", "Ts=-1", "--out", str(tmp_path)])
    assert res.exit_code == 2
    assert "Ts" in res.output
    assert not list(tmp_path.iterdir())


def test_unknown_scenario_exits_2() -> None:
    res = runner.invoke(app, ["run", "no-such-scenario"])
    assert res.exit_code == 2
    assert "no-such-scenario" in res.output


def test_parse_overrides_nested_and_typed() -> None:
    got = parse_overrides(["duration=5", "plant.T1=0.25", "sensor.quantize=true", "name=abc", "x.y.z=[1, 2]"])
    assert got == {
        "duration": 5,
        "plant": {"T1": 0.25},
        "sensor": {"quantize": True},
        "name": "abc",
        "x": {"y": {"z": [1, 2]}},
    }


def _tiny_section(configs: dict[str, tuple[str, str]] | None = None):
    """The TRMS hover scenario with its retuned presets: a study small enough for a unit test (no map: the map
    is of the CE 150)."""
    from ricsmc.report.inputs import Section

    return Section(name="trms", title="TRMS", profile="trms-33-220",
                   configs=configs or {"retuned": ("ric-ismc-retuned", "dob-smc-retuned")}, scenarios=("trms-hover",),
                   ensembles=("trms-hover",), sim="trms-hover", loop_psi_deg=(0.0,))  # fmt: skip


def test_paper_command_writes_the_study_and_shows_units_and_intervals(tmp_path, monkeypatch) -> None:
    """Oracle: the documented study layout (docs/logs.md) and the terminal tables: unit headers in brackets are
    printed (not swallowed as rich markup), the claims table shows intervals and verdicts; a second call with
    another seed count is refused (exit 2) naming the field and --force."""
    import ricsmc.studies.paper as study
    from ricsmc.cli._common import console

    monkeypatch.setattr(study, "paper_sections", lambda trms=True: (_tiny_section(),))
    monkeypatch.setattr(console, "width", 200)  # CliRunner's 80 columns would wrap the headers
    out = tmp_path / "p"
    args = ["paper", "--out", str(out), "--seeds", "2", "--workers", "1", "--duration-scale", "0.05"]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    for f in (
        "metrics.csv",
        "claims.csv",
        "steps.csv",
        "ensembles.csv",
        "loops.csv",
        "report.html",
        "run.log",
        "fig08_elevation_retuned.png",
        "bands_trms-hover_retuned.png",
        "bode_retuned.png",
        "logs/study.json",
        "logs/loops.json",
        "logs/trms-hover__ric-ismc-retuned.parquet",
        "logs/ensembles/trms-hover__dob-smc-retuned.parquet",
        "logs/ensembles/trms-hover__dob-smc-retuned/trms-hover__dob-smc-retuned__seed101.parquet",
    ):
        assert (out / f).is_file(), f
    with (out / "metrics.csv").open() as fh:
        assert next(csv.reader(fh))[: len(METRIC_COLUMNS)] == list(METRIC_COLUMNS)
    assert "max|e| [deg]" in res.output and "IAE [deg·s]" in res.output
    assert "claims over seeds" in res.output and "Wilson" in res.output and "wall time: run phase" in res.output
    log = (out / "run.log").read_text()
    assert "start trms-hover / dob-smc-retuned" in log and "study finished" in log
    again = runner.invoke(app, [*args[:4], "3", *args[5:]])
    assert again.exit_code == 2
    assert "different study (seeds" in again.output and "--force" in again.output


def test_paper_study_unknown_controller_fails_before_running(tmp_path) -> None:
    from ricsmc import ConfigError
    from ricsmc.studies.paper import run_paper_study

    with pytest.raises(ConfigError, match="nope"):
        run_paper_study(tmp_path, sections=[_tiny_section({"x": ("nope", "dob-smc-retuned")})])
    assert "configuration error" in (tmp_path / "run.log").read_text()
    assert not (tmp_path / "logs").exists()


def test_figures_stop_a_diverged_run_at_its_last_finite_sample(tmp_path) -> None:
    import dataclasses

    import numpy as np

    from ricsmc import load_scenario, simulate
    from ricsmc.report import figures

    ok = simulate(load_scenario("nominal", {"duration": 0.3}), controller="ric-ismc")
    x = ok.x.copy()
    x[200:] = np.nan
    bad = dataclasses.replace(ok, x=x, status="diverged", message="test")
    n = figures._valid(ok.t, np.degrees(bad.psi))
    assert n == 200
    assert figures._label("bad", bad, n) == f"bad (diverged at t={ok.t[199]:.2f} s)"
    runs = {"ok": ok, "bad": bad}
    for path in (
        figures.fig_angles(runs, "psi", tmp_path / "a.png", "t"),
        figures.fig_errors(runs, "azimuth", tmp_path / "e.png"),
        figures.fig_inputs(runs, tmp_path / "u.png"),
        figures.fig_sigma(runs, tmp_path / "s.png"),
    ):
        assert path.stat().st_size > 1000
    with pytest.raises(ValueError, match="axis"):
        figures.fig_angles(runs, "yaw", tmp_path / "x.png")


def test_decimation_keeps_the_envelope_of_a_chattering_signal() -> None:
    import numpy as np

    from ricsmc.report.figures import MAX_POINTS, decimate

    n = 240_001
    y = np.where(np.arange(n) % 7 == 0, 1.0, -1.0)  # a plain stride of 12 or 14 would alias this
    idx = decimate(n, y)
    assert idx.size <= MAX_POINTS
    assert np.all(np.diff(idx) > 0) and idx[-1] == n - 1
    assert y[idx].min() == -1.0 and y[idx].max() == 1.0
    assert np.mean(y[idx] == 1.0) > 0.4
    np.testing.assert_array_equal(decimate(100, y), np.arange(100))
