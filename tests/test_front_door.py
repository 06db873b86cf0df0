"""What a person reads at the front door: tables that fit 80 columns, bracketed text kept, progress lines
without a terminal, distinct default outputs of the README's real-time lines.

Oracles: the data put into a table (every name and number must appear whole in the 80-column form), the
literal help text of the shipped tables, the count of runs a command was asked for, and the folder rule of
``ricsmc rt`` (``out/rt/KIND``, docs/realtime.md).
"""

from __future__ import annotations

import math
import os
import re

from rich.console import Console
from typer.testing import CliRunner

from ricsmc.cli import app
from ricsmc.cli._common import PlainProgress, _claims_table

CLAIMS = [
    {"configuration": "ric-ismc-tuned / dob-smc-tuned", "key": "iae", "claim": "RIC-ISMC tracks better", "n": 32,
     "metric": "iae", "axis": "psi", "scenario": "paper-sim", "unit": "rad*s", "median_ric": 0.0612345,
     "median_dob": 0.0712345, "diff": -0.01, "lo": -0.0123, "hi": -0.0078, "verdict": "yes"},
]  # fmt: skip


def _render(renderable, width: int) -> str:
    c = Console(width=width, record=True, file=open(os.devnull, "w"))  # noqa: SIM115
    c.print(renderable)
    return c.export_text()


def test_a_wide_table_folds_into_a_vertical_form_at_80_columns_and_keeps_every_value_whole():
    narrow, wide = _render(_claims_table(CLAIMS), 80), _render(_claims_table(CLAIMS), 250)
    assert max(len(line) for line in narrow.splitlines()) <= 80
    shown = [f"{math.degrees(CLAIMS[0][k]):.3g}" for k in ("median_ric", "median_dob")]  # display unit deg·s
    for whole in ("ric-ismc-tuned / dob-smc-tuned", "paper-sim", *shown, "yes"):
        assert whole in narrow, (whole, narrow)
    assert "┃" not in narrow and "┃" in wide  # the wide terminal keeps the grid


def test_scenarios_keep_bracketed_text():
    res = CliRunner().invoke(app, ["scenarios"])
    flat = " ".join(res.output.split())  # the title may wrap
    assert res.exit_code == 0
    assert "a scenario may add [controllers.NAME])" in flat
    assert "open-loop ([openloop] schedule)" in flat


def test_plain_progress_lines_carry_done_total_elapsed_and_eta():
    lines = []

    class Out:
        def write(self, s):
            lines.append(s)

        def flush(self):
            pass

    p = PlainProgress(Console(file=Out()), every_s=0.0)
    with p:
        tid = p.add_task("study", total=4)
        for _ in range(4):
            p.advance(tid)
    text = "".join(lines)
    assert re.search(r"study: 1/4, 25 %, elapsed \d+ s, ETA \d+ s", text), text
    assert "study: 4/4, 100 %" in text and text.count("\n") == 4


def test_mc_prints_progress_lines_when_stdout_is_not_a_terminal(tmp_path):
    res = CliRunner().invoke(app, ["mc", "nominal", "--runs", "2", "--workers", "1", "--set", "duration=0.3",
                                   "--out", str(tmp_path / "mc")])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "runs: 2/2, 100 %, elapsed" in res.output


def test_rt_without_out_writes_to_a_folder_per_backend(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(app, ["rt", "nominal", "--backend", "twin", "--duration", "0.2"])
    assert (tmp_path / "out/rt/twin/nominal__ric-ismc-tuned.parquet").is_file(), res.output
