"""``ricsmc report``: rebuild a report from logs alone (no simulation)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ._common import _claims_table, _fail, _metrics_table, app, console


@app.command()
def report(
    logdir: Annotated[Path, typer.Argument(help="study folder (logs in LOGDIR/logs) or a folder of Parquet logs")],
    out: Annotated[Path | None, typer.Option("--out", "-o", help="output folder (default: LOGDIR)")] = None,
) -> None:
    """Rebuild figures, metrics.csv, claims and report.html from the files of LOGDIR (never simulates).

    A study folder (with logs/study.json) gets the paper study's report: Figs. 8-12, bands over seeds, loops,
    the map and the claims over seeds; any other folder a generic report of its logs, grouped by scenario.
    """
    from ..report.build import build_report
    from ..report.inputs import LogError
    from ..sim.result import FINISHED

    dest = logdir if out is None else out
    try:
        with console.status(f"building the report of {logdir}"):
            res = build_report(logdir, dest)
    except LogError as exc:
        raise _fail(str(exc)) from None
    console.print(_metrics_table(res.rows, f"metrics from {len(res.logs)} logs", with_run=True))
    if res.claims:
        console.print(_claims_table(res.claims))
    diverged = [f"{r['scenario']} / {r['controller']}" for r in res.runs if r["status"] not in FINISHED]
    if diverged:
        console.print(f"[yellow]runs that did not finish: {', '.join(diverged)}[/yellow]", highlight=False)
    console.print(f"report: {res.report}\nmetrics: {res.metrics_csv}", highlight=False, soft_wrap=True)
