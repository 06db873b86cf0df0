"""The report of a folder of logs without a study plan: ``metrics.csv``, five figures per scenario and
``report.html`` (template ``generic.html.j2``) of every run, grouped by scenario, without claims."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..metrics import compute_metrics
from . import html as H
from .inputs import PLAN_FILE
from .reading import read_generic, rel
from .study_figures import generic_figures
from .writers import write_metrics_csv

__all__ = ["generic_report"]


def generic_report(files: list[Path], out: Path, note: Callable[[str], Any], notify: Callable[[str], Any]) -> Any:
    """Read ``files``, write the generic report into ``out`` and return its ``ReportOutput``."""
    from .._version import __version__
    from .build import ReportOutput

    results, paths = read_generic(files)
    out.mkdir(parents=True, exist_ok=True)
    where = rel(files[0].parent, out)
    note(f"report from {len(files)} logs in {where}")
    rows: list[dict[str, Any]] = []
    runs: list[dict[str, Any]] = []
    for key, r in results.items():
        rows += compute_metrics(r)
        runs.append({"scenario": key[0], "controller": key[1], "kind": "log", "status": r.status,
                     "message": r.message, "log": rel(paths[key], out)})  # fmt: skip
    metrics_csv = write_metrics_csv(out / "metrics.csv", rows)
    figs = generic_figures(results, out)
    notify("figures written")
    every = ", ".join(sorted({str(r.log_every) for r in results.values()}, key=int))
    scenarios: dict[str, Any] = {}
    for (s, _), r in results.items():
        scenarios.setdefault(s, r.scenario.to_dict())
    notes = [
        f"No study plan ({PLAN_FILE}): a generic report of every log, grouped by scenario; no claims.",
        f"Logs are decimated by {every}; metrics use every sample.",
        f"Built from the logs alone ({where}/*.parquet).",
    ]
    report = H.write_html(
        out / "report.html", "generic.html.j2", title=f"ricsmc report: {len(results)} runs",
        meta={"version": __version__, "created": time.strftime("%Y-%m-%d %H:%M:%S")}, notes=notes,
        claims=H.claims_table([]), runs=H.runs_table(runs), metrics=H.metrics_table(rows),
        figures=[H.figure(f["file"], f["title"], f["caption"], out) for f in figs],
        scenarios=H.scenario_texts(scenarios),
    )  # fmt: skip
    notify("report written")
    return ReportOutput(out, None, files, results, rows, [], figs, runs, metrics_csv, None, report)
